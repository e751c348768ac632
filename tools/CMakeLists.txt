# One .cpp per command; umbra.cpp only dispatches and reports errors.
add_executable(umbra
  umbra.cpp
  cmd_run.cpp
  cmd_reconstruct.cpp
  cmd_sky.cpp
  cmd_scene.cpp
  version.cpp        # umbra --version
  suggest_args.cpp   # did-you-mean for subcommands and options
)
target_link_libraries(umbra PRIVATE umbra::scenarios CLI11::CLI11 nlohmann_json::nlohmann_json umbra::warnings)
# version.cpp reads the libraries' version headers (and asks GDAL and oneTBB for their runtime versions).
target_link_libraries(umbra PRIVATE GDAL::GDAL TBB::tbb embree umbra_ext::GeographicLib)
target_include_directories(umbra PRIVATE ${CGAL_INCLUDE_DIRS})
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS "UMBRA_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")
