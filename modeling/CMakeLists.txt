add_library(umbra_modeling
  src/terrain.cpp
  src/buildings.cpp
  src/mesh_checks.cpp
  src/cdt.cpp            # CGAL: constrained Delaunay triangulation (see src/internal/cdt.hpp)
  src/polygon_union.cpp  # CGAL: Boolean union of touching footprints (the expensive TU to compile)
)
add_library(umbra::modeling ALIAS umbra_modeling)
target_include_directories(umbra_modeling PUBLIC include PRIVATE src)
target_link_libraries(umbra_modeling PUBLIC umbra::geo PRIVATE umbra::warnings)
# CGAL only where it is used (cdt.cpp, polygon_union.cpp); no public header includes it.
target_link_libraries(umbra_modeling PRIVATE CGAL::CGAL)
# Slice-contour reconstruction and terrain from contours; of these sources only src/slices/delaunay.cpp uses CGAL.
target_sources(umbra_modeling PRIVATE
  src/slices/readers.cpp
  src/slices/nesting.cpp
  src/slices/mapping.cpp
  src/slices/reslice.cpp
  src/slices/mesh_file.cpp
  src/slices/reconstruct.cpp
  src/slices/delaunay.cpp  # CGAL: 3-D Delaunay tetrahedra, self-intersection check
  src/contour_terrain.cpp
)
target_link_libraries(umbra_modeling PRIVATE nlohmann_json::nlohmann_json)
# Scene decimation, evaluation, certificate and exports (issue 3); CGAL only in src/greedy_tin.cpp (Delaunay baseline).
target_sources(umbra_modeling PRIVATE
  src/decimate.cpp
  src/decimate_refine.cpp  # CGAL: refinement of terrain polygons (greedy insertion + vertex removal)
  src/greedy_tin.cpp
  src/certificate.cpp
  src/scene_export.cpp
)
target_sources(umbra_modeling PRIVATE src/primitives.cpp)   # canonical-scene primitives (physics)
