// Iso-altitude contour lines through OGR (see contours.hpp).
#include "umbra/geo/contours.hpp"

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <sstream>

#include "umbra/base/error.hpp"
#include "umbra/geo/gdal.hpp"
#include "internal/input_file.hpp"

namespace umbra::geo {
namespace {

std::string number_text(double v) {
    std::ostringstream os;
    os.precision(10);
    os << v;
    return os.str();
}

/// Appends the vertices of a curve, dropping consecutive duplicates and a closing repetition.
void add_curve(const OGRSimpleCurve& curve, double elevation, const std::string& id, const std::string& where,
               std::vector<ContourLine>& out) {
    ContourLine line;
    line.elevation_m = elevation;
    line.id = id;
    for (int i = 0; i < curve.getNumPoints(); ++i) {
        const Vec2 p{curve.getX(i), curve.getY(i)};
        if (!std::isfinite(p.x) || !std::isfinite(p.y))
            throw InputError(where, "vertex " + std::to_string(i) + " is not finite");
        if (curve.getCoordinateDimension() == 3 && std::abs(curve.getZ(i) - elevation) > 1e-6)
            throw InputError(where, "vertex " + std::to_string(i) + " has z = " + number_text(curve.getZ(i)) +
                                        " but the elevation attribute says " + number_text(elevation));
        if (!line.points.empty() && line.points.back().x == p.x && line.points.back().y == p.y) continue;
        line.points.push_back(p);
    }
    if (line.points.size() >= 3 && line.points.front().x == line.points.back().x &&
        line.points.front().y == line.points.back().y) {
        line.points.pop_back();
        line.closed = true;
    }
    if (line.points.empty()) return;
    if (line.points.size() == 1) line.closed = true;  // a ring traced around one node: a spot height
    out.push_back(std::move(line));
}

}  // namespace

ContourLines read_contour_lines(const std::string& path, const std::string& elevation_attribute) {
    internal::check_regular_file(path, "contour file", internal::k_max_vector_bytes, true);
    ensure_gdal_registered();
    const GdalErrorScope errors;
    std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
    if (!ds) throw InputError(path, "cannot open as an OGR vector file (" + errors.last_message() + ")");
    ContourLines result;
    std::unique_ptr<OGRSpatialReference> first_srs;
    bool first_layer = true;
    for (OGRLayer* layer : ds->GetLayers()) {
        const std::string lname = layer->GetName();
        const OGRSpatialReference* srs = layer->GetSpatialRef();
        if (first_layer) {
            if (srs) {
                first_srs = std::make_unique<OGRSpatialReference>(*srs);
                char* wkt = nullptr;
                if (srs->exportToWkt(&wkt) == OGRERR_NONE && wkt) result.crs_wkt = wkt;
                CPLFree(wkt);
            }
            first_layer = false;
        } else if (static_cast<bool>(srs) != static_cast<bool>(first_srs) ||
                   (srs && !srs->IsSame(first_srs.get()))) {
            throw InputError(path, "layer '" + lname + "' has another CRS than the first layer; expected one CRS");
        }
        const int field = layer->GetLayerDefn()->GetFieldIndex(elevation_attribute.c_str());
        if (field < 0)
            throw InputError(path, "layer '" + lname + "' has no attribute '" + elevation_attribute +
                                       "' (the elevation of each contour)");
        layer->ResetReading();
        for (auto& feature : *layer) {
            const std::string fid = lname + ":" + std::to_string(feature->GetFID());
            const std::string where = path + ": feature " + fid;
            if (!feature->IsFieldSetAndNotNull(field))
                throw InputError(where, "attribute '" + elevation_attribute + "' is not set");
            const char* text = feature->GetFieldAsString(field);
            char* end = nullptr;
            const double elevation = std::strtod(text, &end);
            if (end == text || !std::isfinite(elevation))
                throw InputError(where, "attribute '" + elevation_attribute + "' = '" + text +
                                            "' is not a finite number");
            const OGRGeometry* g = feature->GetGeometryRef();
            if (!g) continue;
            const auto type = wkbFlatten(g->getGeometryType());
            if (type == wkbLineString) {
                add_curve(*g->toLineString(), elevation, fid, where, result.lines);
            } else if (type == wkbMultiLineString) {
                const auto* m = g->toMultiLineString();
                for (int k = 0; k < m->getNumGeometries(); ++k)
                    add_curve(*m->getGeometryRef(k), elevation, fid + "." + std::to_string(k), where, result.lines);
            } else if (type == wkbPolygon) {
                const auto* p = g->toPolygon();
                if (p->getExteriorRing()) add_curve(*p->getExteriorRing(), elevation, fid, where, result.lines);
                for (int k = 0; k < p->getNumInteriorRings(); ++k)
                    add_curve(*p->getInteriorRing(k), elevation, fid + "." + std::to_string(k + 1), where,
                              result.lines);
            } else {
                throw InputError(where, std::string("geometry ") + g->getGeometryName() +
                                            " is not a LineString, MultiLineString or Polygon");
            }
        }
    }
    if (result.lines.empty()) throw InputError(path, "no contour line found");
    return result;
}

}  // namespace umbra::geo
