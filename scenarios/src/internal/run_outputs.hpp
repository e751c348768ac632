// The outputs of one traced source of `umbra run`, shared by the single-source run (run.cpp) and each source of a
// multi-source run (multi_source.cpp), so that both write the same files the same way.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "umbra/raytrace/tracer.hpp"
#include "umbra/scenarios/run.hpp"
#include "umbra/scenarios/scene_build.hpp"

namespace umbra::scenarios::internal {

/// receivers.csv's header line (with its newline).
std::string receivers_csv_header();

/// receivers.csv's rows, without the header: of every receiver of `rs` (`which` null; results[i] is receiver i's), or
/// of the receivers `which` lists (results[k] is receiver which[k]'s; the rows keep their `rx` in the whole set), in
/// the order given. A distributed run's ranks format their tiles' rows with it (distributed.hpp).
std::string receivers_csv_rows(const ReceiverSet& rs, const std::vector<raytrace::ReceiverResult>& results,
                               const std::vector<std::size_t>* which, const Vec3& origin, const raytrace::Source& src);

/// The coverage bands of `results` into receivers.coverage (results[i] is receivers' i-th; every band is per cell,
/// so that a tile's receivers alone give the tile's cells of the whole grid), through mark_no_path, with the
/// scenario's metadata.
void fill_coverage_bands(const Scenario& sc, const raytrace::RayScene& scene, ReceiverSet& receivers,
                         const std::vector<raytrace::ReceiverResult>& results, const raytrace::Source& source,
                         const raytrace::TraceOptions& to);

/// Fills receivers.coverage with the bands of `results` (path_gain_db, los, n_paths, power_dbm, the multipath bands,
/// path_category; metadata from sc.source) and writes into `out`: with grid receivers the coverage maps
/// (write_coverage_maps) and the mechanism maps, receivers.csv, paths.csv and paths.geojson (output.paths /
/// output.geojson), cir.csv and pdp.png (output.cir). Appends every file written to rr.outputs. `distributed` (may be
/// null): its more_outputs hook is called once the coverage grid is final. Returns the receivers of cir.csv.
std::vector<std::size_t> write_trace_outputs(const std::filesystem::path& out, const Scenario& sc,
                                             const BuiltScene& built, ReceiverSet& receivers,
                                             const std::vector<raytrace::ReceiverResult>& results,
                                             const raytrace::Source& source, const raytrace::TraceOptions& to,
                                             RunResult& rr, const DistributedHooks* distributed);

}  // namespace umbra::scenarios::internal
