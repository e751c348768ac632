// libFuzzer harness: elevation grids as ESRI ASCII text in GDAL's in-memory file system (/vsimem/), through
// read_elevation_grid (every limit of raster.hpp) into the terrain faceting (thesis Algorithm 5), whose result must
// be a 2-manifold with boundary (terrain.hpp) whenever faceting succeeds.
#include <cstddef>
#include <cstdint>
#include <string>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_vsi.h>
#include <gdal.h>

#include "fuzz_common.hpp"
#include "umbra/geo/raster.hpp"
#include "umbra/modeling/mesh_checks.hpp"
#include "umbra/modeling/terrain.hpp"

namespace {

// Nodes beyond this are not fuzzed: the reader accepts grids up to 8 GiB (raster.hpp), which the fuzzer's
// -rss_limit_mb=2048 would report as out-of-memory; the limits themselves are covered by the reader's tests.
constexpr long long k_max_fuzz_nodes = 1 << 20;

struct VsimemFile {
    std::string path;
    VsimemFile(const std::string& p, const std::uint8_t* data, std::size_t size) : path(p) {
        // bTakeOwnership = FALSE: the buffer stays the fuzzer's.
        VSIFCloseL(VSIFileFromMemBuffer(path.c_str(), const_cast<GByte*>(data), vsi_l_offset(size), FALSE));
    }
    ~VsimemFile() { VSIUnlink(path.c_str()); }
};

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    GDALAllRegister();
    CPLSetConfigOption("CPL_DEBUG", "OFF");
    CPLPushErrorHandler(CPLQuietErrorHandler);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const VsimemFile file("/vsimem/fuzz_dem.asc", data, size);
    if (GDALDatasetH ds = GDALOpen(file.path.c_str(), GA_ReadOnly)) {
        const long long nodes = (long long)GDALGetRasterXSize(ds) * GDALGetRasterYSize(ds);
        GDALClose(ds);
        if (nodes > k_max_fuzz_nodes) return 0;
    }
    umbra::fuzz::input_errors_only([&] {
        const umbra::geo::ElevationGrid grid = umbra::geo::read_elevation_grid(file.path);
        const umbra::Vec3 origin{grid.node_x(grid.cols / 2), grid.node_y(grid.rows / 2), 0.0};
        const umbra::modeling::TerrainMesh terrain = umbra::modeling::facet_grid(grid, origin);
        const umbra::modeling::MeshReport report = umbra::modeling::check_mesh(terrain.mesh);
        if (!report.ok())
            umbra::fuzz::finding("faceted terrain is not a 2-manifold: " +
                                 (report.problems.empty() ? std::string("?") : report.problems.front()));
    });
    return 0;
}
