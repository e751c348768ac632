// Iso-altitude contour lines through OGR (see contours.hpp).
#include "umbra/geo/contours.hpp"

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <algorithm>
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

/// A geographic layer in degrees is projected to the UTM zone of its centre (as raster.cpp does for geographic DEMs:
/// EPSG 326zz / 327zz); coordinates outside [-180, 360] x [-90, 90] are not degrees (a GeoJSON in local metres
/// without a `crs` member, which GDAL reads as WGS84): the CRS is dropped and the lines are taken as they are.
void project_geographic(const std::string& path, const OGRSpatialReference& srs, ContourLines& result) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& l : result.lines)
        for (const auto& p : l.points) {
            x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
            y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
        }
    // Also not degrees: a span over 12 degrees (two UTM zones; no contour map is that large, but local metres in
    // a GeoJSON without `crs` often are).
    if (x0 < -180 || x1 > 360 || y0 < -90 || y1 > 90 || x1 - x0 > 12 || y1 - y0 > 12) {
        std::ostringstream os;
        os << "the layer's CRS is geographic but its coordinates span [" << x0 << ", " << x1 << "] x [" << y0
           << ", " << y1 << "], not degrees: taken as local metres without a CRS";
        result.crs_wkt.clear();
        result.reprojection = os.str();
        return;
    }
    OGRSpatialReference source(srs);
    source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRSpatialReference wgs84;
    wgs84.SetWellKnownGeogCS("WGS84");
    wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    double lon = 0.5 * (x0 + x1), lat = 0.5 * (y0 + y1);
    {
        std::unique_ptr<OGRCoordinateTransformation> t(OGRCreateCoordinateTransformation(&source, &wgs84));
        if (!t || !t->Transform(1, &lon, &lat)) throw InputError(path, "cannot convert the lines' centre to WGS84");
    }
    if (lon > 180) lon -= 360;
    const int zone = std::max(1, std::min(60, static_cast<int>(std::floor((lon + 180.0) / 6.0)) + 1));
    const int epsg = (lat >= 0 ? 32600 : 32700) + zone;
    OGRSpatialReference utm;
    utm.importFromEPSG(epsg);
    utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    std::unique_ptr<OGRCoordinateTransformation> t(OGRCreateCoordinateTransformation(&source, &utm));
    if (!t) throw InputError(path, "cannot set up the projection to EPSG:" + std::to_string(epsg));
    std::size_t points = 0;
    for (auto& l : result.lines) {
        for (auto& p : l.points)
            if (!t->Transform(1, &p.x, &p.y) || !std::isfinite(p.x) || !std::isfinite(p.y))
                throw InputError(path + ": feature " + l.id, "cannot project a vertex to EPSG:" + std::to_string(epsg));
        points += l.points.size();
        // Projection keeps distinct degrees distinct, but rounding may join neighbours: drop repetitions again.
        l.points.erase(std::unique(l.points.begin(), l.points.end(),
                                   [](const Vec2& a, const Vec2& b) { return a.x == b.x && a.y == b.y; }),
                       l.points.end());
    }
    char* wkt = nullptr;
    const char* options[] = {"FORMAT=WKT2_2018", nullptr};
    utm.exportToWkt(&wkt, options);
    result.crs_wkt = wkt ? wkt : "";
    CPLFree(wkt);
    std::ostringstream os;
    os << "projected from '" << (srs.GetName() ? srs.GetName() : "geographic") << "' to EPSG:" << epsg
       << " (UTM zone of the centre), " << points << " vertices";
    result.reprojection = os.str();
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
            while (end && (*end == ' ' || *end == '\t')) ++end;  // a text field may pad the number
            // The whole text must be the number: "12abc" or "12 ft" is not silently 12.
            if (end == text || *end != '\0' || !std::isfinite(elevation))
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
    if (first_srs && first_srs->IsGeographic()) project_geographic(path, *first_srs, result);
    return result;
}

}  // namespace umbra::geo
