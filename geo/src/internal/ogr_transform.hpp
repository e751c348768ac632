// An owned OGR coordinate transformation (OGR's own destructor), shared by the CRS and footprint code.
#pragma once
#include <memory>

#include <ogr_spatialref.h>

namespace umbra::geo::internal {

struct TransformDeleter {
    void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};
using TransformPtr = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

}  // namespace umbra::geo::internal
