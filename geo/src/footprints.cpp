// Building footprints through OGR, reprojected to the scene CRS (footprints.hpp).
#include "umbra/geo/footprints.hpp"

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <sstream>

#include "umbra/base/error.hpp"
#include "internal/ogr_transform.hpp"
#include "umbra/geo/gdal.hpp"
#include "internal/input_file.hpp"

namespace umbra::geo {
namespace {

using internal::TransformPtr;

/// Parses a height-like attribute value: a number, optionally followed by a unit "m" (metres) or "ft"/"'" (feet,
/// × 0.3048, as OSM's height key allows), surrounding blanks allowed. False for anything else (text, NaN, "12 m3").
bool parse_measure(const char* text, double& value, bool allow_unit) {
    if (!text) return false;
    char* end = nullptr;
    value = std::strtod(text, &end);
    if (end == text || !std::isfinite(value)) return false;
    while (*end == ' ' || *end == '\t') ++end;
    if (allow_unit) {
        if (*end == 'm' && (end[1] == 0 || end[1] == ' ')) ++end;
        else if (end[0] == 'f' && end[1] == 't') end += 2, value *= 0.3048;
        else if (*end == '\'') ++end, value *= 0.3048;
    }
    while (*end == ' ' || *end == '\t') ++end;
    return *end == 0;
}

/// Index of attribute `name` in the feature, or −1. A Shapefile's DBF keeps 10 characters of a field name and
/// GDAL may write ':' as '_': when `name` itself is absent, its first 10 characters are tried, as written and with
/// ':' → '_' (so "building:levels" is also found as "building:l" or "building_l", "roof:height" as "roof_heigh").
int find_field(OGRFeature& feature, const std::string& name) {
    if (name.empty()) return -1;
    int index = feature.GetFieldIndex(name.c_str());
    if (index >= 0) return index;
    std::string cut = name.substr(0, 10);
    if (cut != name && (index = feature.GetFieldIndex(cut.c_str())) >= 0) return index;
    for (char& ch : cut)
        if (ch == ':') ch = '_';
    std::string underscored = name;
    for (char& ch : underscored)
        if (ch == ':') ch = '_';
    if ((index = feature.GetFieldIndex(underscored.c_str())) >= 0) return index;
    if (cut != name && (index = feature.GetFieldIndex(cut.c_str())) >= 0) return index;
    return -1;
}

/// The feature's height and where it came from; sets `problem` for unusable values. Precedence (documented with
/// FootprintReadOptions): height, building:height, building:levels × storey height (+ roof:height), default.
void resolve_height(OGRFeature& feature, const FootprintReadOptions& options, Footprint& fp) {
    // One attribute: absent/null → false; present → true with `value`, or `problem` set when it is not a number.
    auto field_value = [&](const std::string& name, double& value, bool allow_unit, std::string& field_name) {
        const int index = find_field(feature, name);
        if (index < 0 || !feature.IsFieldSetAndNotNull(index)) return false;
        field_name = feature.GetFieldDefnRef(index)->GetNameRef();
        const char* text = feature.GetFieldAsString(index);
        if (!parse_measure(text, value, allow_unit)) {
            fp.problem = "attribute '" + field_name + "' = '" + text + "' is not a number" +
                         (allow_unit ? " (metres, or with unit m, ft)" : "");
            value = 0;
        }
        return true;
    };
    auto positive = [&](const std::string& field_name, double value, const char* unit, const char* what) {
        if (value > 0) return true;
        std::ostringstream os;
        os << "attribute '" << field_name << "' = " << value << unit << "; " << what << " > 0 is expected";
        fp.problem = os.str();
        return false;
    };
    double value = 0;
    std::string field_name;
    // 1., 2.: total height, ground to the top of the roof (OSM Simple 3D Buildings: `height` includes the roof, so a
    // flat roof is put at this height and roof:height is not added).
    for (const std::string* name : {&options.height_attribute, &options.building_height_attribute}) {
        if (!field_value(*name, value, true, field_name)) continue;
        if (!fp.problem.empty() || !positive(field_name, value, " m", "a height")) return;
        fp.height_m = value;
        fp.height_source = "attribute " + field_name;
        return;
    }
    // 3.: levels below the roof × storey height, plus the roof's own height when given (S3DB: roof:height is the
    // roof's height above the top level; a flat roof is put at the top of it).
    if (field_value(options.levels_attribute, value, false, field_name)) {
        if (!fp.problem.empty()) return;
        const std::string levels_name = field_name;
        if (!(value >= 0)) {
            positive(levels_name, value, "", "a level count");
            return;
        }
        double roof = 0;
        std::string roof_name;
        const bool has_roof = field_value(options.roof_height_attribute, roof, true, roof_name);
        if (!fp.problem.empty()) return;
        if (has_roof && !(roof >= 0)) {
            std::ostringstream os;
            os << "attribute '" << roof_name << "' = " << roof << " m; a roof height >= 0 is expected";
            fp.problem = os.str();
            return;
        }
        std::ostringstream os;
        os << levels_name << " x " << options.storey_height_m << " m";
        if (has_roof) os << " + " << roof_name;
        fp.height_m = value * options.storey_height_m + roof;
        if (!(fp.height_m > 0)) {
            std::ostringstream why;
            why << "attribute '" << levels_name << "' = " << value << (has_roof ? " and '" + roof_name + "' = 0" : "")
                << " give no height; a level count > 0 is expected";
            fp.problem = why.str();
            return;
        }
        fp.height_source = os.str();
        return;
    }
    // 4.: nothing usable; roof:height alone does not make a height (the default is a whole building's).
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
    internal::check_regular_file(path, "footprint file", internal::k_max_vector_bytes, true);
    ensure_gdal_registered();
    const GdalErrorScope errors;
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
    if (!ds) throw InputError(path, "cannot open as a vector file of footprints (" + errors.last_message() + ")");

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
                                               target.GetName() + "' (" + errors.last_message() + ")");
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
                fp.source = path;
                fp.problem = type_problem.empty() ? "empty multipolygon" : type_problem;
                out.push_back(std::move(fp));
                continue;
            }
            for (std::size_t part = 0; part < polygons.size(); ++part) {
                Footprint fp;
                fp.id = polygons.size() > 1 ? id + "." + std::to_string(part) : id;
                fp.source = path;
                resolve_height(*feature, options, fp);
                if (fp.problem.empty() && !(fp.height_m <= k_max_building_height_m)) {
                    std::ostringstream os;
                    os << "height " << fp.height_m << " m (from " << fp.height_source << ") is above "
                       << k_max_building_height_m << " m; a building height in (0, " << k_max_building_height_m
                       << "] m is expected (the tallest building is 828 m)";
                    fp.problem = os.str();
                }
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
