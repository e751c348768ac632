# umbra_base: the vocabulary every module shares (vectors, the mesh, errors, plane geometry, union-find, the one
# parallel_for, atomic files, constants). No GIS or geometry-kernel dependency; oneTBB stays in parallel.cpp.
add_library(umbra_base
  src/error.cpp
  src/mesh.cpp
  src/geometry2d.cpp
  src/parallel.cpp
  src/files.cpp
  src/output_dir.cpp
  src/memory_budget.cpp
  src/constants.cpp
)
add_library(umbra::base ALIAS umbra_base)
target_include_directories(umbra_base PUBLIC include)
target_link_libraries(umbra_base PRIVATE TBB::tbb nlohmann_json::nlohmann_json umbra::warnings)

# umbra/base/version.hpp, from project(VERSION ...): the one place the version is written.
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/umbra/base/version.hpp @ONLY)
target_include_directories(umbra_base PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
