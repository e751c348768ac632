add_library(umbra_modeling
  src/mesh.cpp
  src/terrain.cpp
  src/buildings.cpp
  src/mesh_checks.cpp
  src/cdt.cpp            # the only CGAL translation unit of the module (see src/internal/cdt.hpp)
)
add_library(umbra::modeling ALIAS umbra_modeling)
target_include_directories(umbra_modeling PUBLIC include PRIVATE src)
target_link_libraries(umbra_modeling PUBLIC umbra::geo PRIVATE umbra::warnings)
# CGAL only where it is used, so -frounding-math and its compile cost stay in one file.
target_link_libraries(umbra_modeling PRIVATE CGAL::CGAL)
