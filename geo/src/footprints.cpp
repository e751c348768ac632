// Building footprints through OGR, reprojected to the scene CRS.
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <sstream>

#include "internal/gdal_init.hpp"
#include "umbra/geo/error.hpp"
#include "umbra/geo/raster.hpp"

namespace umbra::geo {
namespace {

struct TransformDeleter {
    void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};
using TransformPtr = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

/// Parses the leading number of an attribute value ("12", "12.5", "12 m"); false when there is none.
bool parse_leading_number(const char* text, double& value) {
    if (!text) return false;
    char* end = nullptr;
    value = std::strtod(text, &end);
    return end != text && std::isfinite(value);
}

/// The feature's height and where it came from; sets `problem` for unusable values.
void resolve_height(OGRFeature& feature, const FootprintReadOptions& options, Footprint& fp) {
    auto field_value = [&](const std::string& name, double& value, bool& present) {
        present = false;
        if (name.empty()) return true;
        const int index = feature.GetFieldIndex(name.c_str());
        if (index < 0 || !feature.IsFieldSetAndNotNull(index)) return true;
        present = true;
        const char* text = feature.GetFieldAsString(index);
        if (!parse_leading_number(text, value)) {
            fp.problem = "attribute '" + name + "' = '" + text + "' is not a number";
            return false;
        }
        return true;
    };
    double value = 0;
    bool present = false;
    if (!field_value(options.height_attribute, value, present)) return;
    if (present) {
        if (!(value > 0)) {
            std::ostringstream os;
            os << "attribute '" << options.height_attribute << "' = " << value << " m; a height > 0 is expected";
            fp.problem = os.str();
            return;
        }
        fp.height_m = value;
        fp.height_source = "attribute " + options.height_attribute;
        return;
    }
    if (!field_value(options.levels_attribute, value, present)) return;
    if (present) {
        if (!(value > 0)) {
            std::ostringstream os;
            os << "attribute '" << options.levels_attribute << "' = " << value << "; a level count > 0 is expected";
            fp.problem = os.str();
            return;
        }
        fp.height_m = value * options.storey_height_m;
        std::ostringstream os;
        os << options.levels_attribute << " x " << options.storey_height_m << " m";
        fp.height_source = os.str();
        return;
    }
    fp.height_m = options.default_height_m;
    fp.height_source = "default";
}

/// Copies a ring, checking that it is closed as written (first vertex repeated at the end).
Ring read_ring(const OGRLinearRing& ring, OGRCoordinateTransformation* transform, Footprint& fp, int ring_index) {
    Ring out;
    const int n = ring.getNumPoints();
    if (n < 4) {
        std::ostringstream os;
        os << "ring " << ring_index << " has " << n << " points; a closed ring needs at least 4 (3 distinct + closing)";
        if (fp.problem.empty()) fp.problem = os.str();
        return out;
    }
    const bool closed = ring.getX(0) == ring.getX(n - 1) && ring.getY(0) == ring.getY(n - 1);
    if (!closed && fp.problem.empty()) {
        std::ostringstream os;
        os.precision(10);
        os << "ring " << ring_index << " is not closed: first point (" << ring.getX(0) << ", " << ring.getY(0)
           << ") differs from last point (" << ring.getX(n - 1) << ", " << ring.getY(n - 1) << ")";
        fp.problem = os.str();
    }
    out.reserve(std::size_t(n));
    for (int i = 0; i < (closed ? n - 1 : n); ++i) {
        double x = ring.getX(i), y = ring.getY(i);
        if (transform && !transform->Transform(1, &x, &y)) {
            if (fp.problem.empty()) fp.problem = "coordinate transform failed for a vertex";
            return {};
        }
        out.push_back({x, y});
    }
    return out;
}

}  // namespace

std::vector<Footprint> read_footprints(const std::string& path, const FootprintReadOptions& options) {
    internal::ensure_gdal_registered();
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
    if (!ds) throw InputError(path, "cannot open as a vector file of footprints (" + internal::last_gdal_error() + ")");

    OGRSpatialReference target;
    const bool has_target = !options.target_crs_wkt.empty();
    if (has_target) {
        target.importFromWkt(options.target_crs_wkt.c_str());
        target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    }
    std::vector<Footprint> out;
    for (OGRLayer* layer : ds->GetLayers()) {
        const OGRSpatialReference* layer_srs = layer->GetSpatialRef();
        TransformPtr transform;
        if (has_target && !layer_srs) {
            throw InputError(path, "layer '" + std::string(layer->GetName()) +
                                       "' has no CRS (missing .prj?) while the terrain is in '" +
                                       (target.GetName() ? target.GetName() : "?") +
                                       "'; add the CRS to the footprints");
        }
        if (!has_target && layer_srs) {
            throw InputError(path, "footprints are in '" + std::string(layer_srs->GetName() ? layer_srs->GetName() : "?") +
                                       "' but the terrain grid has no CRS; give the grid a CRS (e.g. gdal_edit.py "
                                       "-a_srs) or remove it from the footprints");
        }
        if (has_target && layer_srs) {
            OGRSpatialReference source(*layer_srs);
            source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
            if (!source.IsSame(&target)) {
                transform.reset(OGRCreateCoordinateTransformation(&source, &target));
                if (!transform) {
                    throw InputError(path, std::string("cannot transform from '") + source.GetName() + "' to '" +
                                               target.GetName() + "' (" + internal::last_gdal_error() + ")");
                }
            }
        }
        const int id_index =
            options.id_attribute.empty() ? -1 : layer->GetLayerDefn()->GetFieldIndex(options.id_attribute.c_str());
        if (!options.id_attribute.empty() && id_index < 0) {
            throw InputError(path, "layer '" + std::string(layer->GetName()) + "' has no attribute '" +
                                       options.id_attribute + "' (buildings.id_attribute)");
        }
        layer->ResetReading();
        while (std::unique_ptr<OGRFeature> feature{layer->GetNextFeature()}) {
            std::string id = id_index >= 0 ? feature->GetFieldAsString(id_index)
                                           : std::to_string(static_cast<long long>(feature->GetFID()));
            const OGRGeometry* geometry = feature->GetGeometryRef();
            std::vector<const OGRPolygon*> polygons;
            std::string type_problem;
            if (!geometry) {
                type_problem = "feature has no geometry";
            } else if (wkbFlatten(geometry->getGeometryType()) == wkbPolygon) {
                polygons.push_back(geometry->toPolygon());
            } else if (wkbFlatten(geometry->getGeometryType()) == wkbMultiPolygon) {
                for (const OGRPolygon* p : geometry->toMultiPolygon()) polygons.push_back(p);
            } else {
                type_problem = std::string("geometry is a ") + geometry->getGeometryName() + "; a polygon is expected";
            }
            if (polygons.empty()) {
                Footprint fp;
                fp.id = id;
                fp.problem = type_problem.empty() ? "empty multipolygon" : type_problem;
                out.push_back(std::move(fp));
                continue;
            }
            for (std::size_t part = 0; part < polygons.size(); ++part) {
                Footprint fp;
                fp.id = polygons.size() > 1 ? id + "." + std::to_string(part) : id;
                resolve_height(*feature, options, fp);
                const OGRPolygon& polygon = *polygons[part];
                if (const OGRLinearRing* shell = polygon.getExteriorRing()) {
                    fp.rings.push_back(read_ring(*shell, transform.get(), fp, 0));
                    for (int h = 0; h < polygon.getNumInteriorRings(); ++h)
                        fp.rings.push_back(read_ring(*polygon.getInteriorRing(h), transform.get(), fp, h + 1));
                } else if (fp.problem.empty()) {
                    fp.problem = "polygon has no exterior ring";
                }
                out.push_back(std::move(fp));
            }
        }
    }
    return out;
}

}  // namespace umbra::geo
