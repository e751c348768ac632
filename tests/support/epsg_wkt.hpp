// The WKT of an EPSG CRS, through GDAL/OGR (tests that read real GIS files into a given scene CRS).
#pragma once
#include <cpl_conv.h>
#include <ogr_spatialref.h>

#include <string>

namespace umbra::test {

inline std::string wkt_of_epsg(int code) {
    OGRSpatialReference srs;
    srs.importFromEPSG(code);
    char* text = nullptr;
    srs.exportToWkt(&text);
    std::string out = text ? text : "";
    CPLFree(text);
    return out;
}

}  // namespace umbra::test
