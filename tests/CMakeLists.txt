include(Catch)
find_package(ZLIB REQUIRED)  # decoding the report's screenshot (tools/test_report.cpp)

# Data locations are passed in, never found relative to the working directory.
set(UMBRA_TEST_DEFINITIONS
  UMBRA_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  UMBRA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios"
  UMBRA_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/shared"
  UMBRA_BINARY_DIR="${PROJECT_BINARY_DIR}"
  UMBRA_TOOL_PATH="$<TARGET_FILE:umbra>"
)

# Per-test time limit: UMBRA_TEST_TIMEOUT_S (the top-level CMakeLists.txt).

function(umbra_test_binary name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} Catch2::Catch2WithMain umbra::warnings)
  target_compile_definitions(${name} PRIVATE ${UMBRA_TEST_DEFINITIONS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  catch_discover_tests(${name} PROPERTIES TIMEOUT ${UMBRA_TEST_TIMEOUT_S})
endfunction()

umbra_test_binary(test_base SOURCES
  base/test_base.cpp
  base/test_memory_budget.cpp
  LIBS umbra::base)
umbra_test_binary(test_geo SOURCES
  geo/test_raster.cpp
  geo/test_geographic_dem.cpp
  geo/test_time.cpp
  geo/test_sgp4.cpp
  geo/test_rinex.cpp
  geo/test_multi_gnss.cpp
  geo/test_sp3.cpp
  geo/test_ephemeris.cpp
  geo/test_tle_catalog.cpp
  geo/test_fixed_sources.cpp
  geo/test_inputs.cpp
  geo/test_footprints.cpp
  LIBS umbra::geo GDAL::GDAL)
umbra_test_binary(test_modeling SOURCES
  modeling/test_terrain.cpp
  modeling/test_buildings.cpp
  modeling/test_mesh_checks.cpp
  modeling/test_decimate.cpp
  modeling/test_decimate_osm.cpp
  modeling/test_certificate.cpp
  modeling/test_sionna_export.cpp
  modeling/test_broken.cpp
  modeling/test_slices.cpp
  modeling/test_slices_terrain.cpp
  modeling/test_slices_volume.cpp
  modeling/test_contour_terrain.cpp
  modeling/test_osm_buildings.cpp
  modeling/test_footprint_scale.cpp
  modeling/test_incremental_checks.cpp
  LIBS umbra::modeling nlohmann_json::nlohmann_json GDAL::GDAL)
# test_footprint_scale checks modeling's private spatial indexes against the all-pairs loops.
target_include_directories(test_modeling PRIVATE ${PROJECT_SOURCE_DIR}/modeling/src)
umbra_test_binary(test_raytrace SOURCES
  raytrace/test_materials.cpp
  raytrace/test_materials_p527.cpp
  raytrace/test_materials_vacuum.cpp
  raytrace/test_slab.cpp
  raytrace/test_tracer.cpp
  raytrace/test_propagation.cpp
  raytrace/test_canonical.cpp
  raytrace/test_float_frame.cpp
  raytrace/test_stages.cpp
  raytrace/test_antenna.cpp
  raytrace/test_antenna_trace.cpp
  raytrace/test_antenna_scenario.cpp
  raytrace/test_transmission.cpp
  raytrace/test_transmission_scenario.cpp
  raytrace/test_transmission_defaults.cpp
  raytrace/test_scattering.cpp
  raytrace/test_scattering_trace.cpp
  raytrace/test_double_diffraction.cpp
  raytrace/test_terrain_profile.cpp
  LIBS umbra::raytrace umbra::scenarios)
umbra_test_binary(test_scenarios SOURCES
  scenarios/test_scenario.cpp
  scenarios/test_scenario_materials.cpp
  scenarios/test_outputs.cpp
  scenarios/test_gis_outputs.cpp
  scenarios/test_study.cpp
  scenarios/test_study_multi.cpp
  scenarios/test_gnss_speed.cpp
  scenarios/test_gnss_speed_reuse.cpp
  scenarios/test_summary.cpp
  scenarios/test_trajectory.cpp
  scenarios/test_multi_source.cpp
  scenarios/test_work_unit_files.cpp
  LIBS umbra::scenarios)
# The study unit decoder is private to umbra_scenarios (test_work_unit_files.cpp: internal/distributed_study.hpp).
target_include_directories(test_scenarios PRIVATE ${PROJECT_SOURCE_DIR}/scenarios/src)
umbra_test_binary(test_tools SOURCES
  tools/test_cli.cpp
  tools/test_sky.cpp
  tools/test_reconstruct.cpp
  tools/test_scene.cpp
  tools/test_summary.cpp
  tools/test_readme.cpp
  tools/test_report.cpp
  tools/test_scene_buildings.cpp
  tools/test_broken_inputs.cpp
  LIBS umbra::scenarios ZLIB::ZLIB nlohmann_json::nlohmann_json)
add_dependencies(test_tools umbra)

# Distributed runs (tools/test_mpi.cpp): tiled and mpirun -n 1..4 against one process, bit for bit; kill -9 and
# --resume; errors. Needs the launcher FindMPI found (skipped with a warning without MPI).
umbra_test_binary(test_mpi SOURCES tools/test_mpi.cpp LIBS umbra::scenarios GDAL::GDAL nlohmann_json::nlohmann_json)
add_dependencies(test_mpi umbra)
target_compile_definitions(test_mpi PRIVATE UMBRA_MPIEXEC="$<$<BOOL:${UMBRA_MPI}>:${MPIEXEC_EXECUTABLE}>")

# Byte-identity of the end-to-end outputs (tests/golden/cases.txt) against tests/golden/manifest.txt.
# Regenerate after an intended change of results: build/tests/umbra_golden ... --update (see tests/golden/README.md).
add_executable(umbra_golden golden/golden.cpp)
target_link_libraries(umbra_golden PRIVATE nlohmann_json::nlohmann_json umbra::warnings)
add_test(NAME golden_outputs COMMAND umbra_golden --tool $<TARGET_FILE:umbra> --src ${PROJECT_SOURCE_DIR}
         --cases ${CMAKE_CURRENT_SOURCE_DIR}/golden/cases.txt --manifest ${CMAKE_CURRENT_SOURCE_DIR}/golden/manifest.txt
         --work ${CMAKE_CURRENT_BINARY_DIR}/golden)
math(EXPR umbra_golden_timeout_s "2 * ${UMBRA_TEST_TIMEOUT_S}")
set_tests_properties(golden_outputs PROPERTIES TIMEOUT ${umbra_golden_timeout_s} LABELS golden)
# The staged tracer against the reference: each canonical scene's outputs equal the manifest's hashes, case by case
# (a quick subset of golden_outputs, labelled raytrace).
foreach(case knife_edge street_canyon two_ray_ground_h two_ray_ground_v two_ray_pec_h two_ray_pec_v wall_reflection
        wedge_90)
  add_test(NAME golden_canonical_${case} COMMAND umbra_golden --tool $<TARGET_FILE:umbra> --src ${PROJECT_SOURCE_DIR}
           --cases ${CMAKE_CURRENT_SOURCE_DIR}/golden/cases.txt --manifest ${CMAKE_CURRENT_SOURCE_DIR}/golden/manifest.txt
           --work ${CMAKE_CURRENT_BINARY_DIR}/golden_canonical_${case} --only canonical_${case})
  set_tests_properties(golden_canonical_${case} PROPERTIES TIMEOUT ${UMBRA_TEST_TIMEOUT_S} LABELS "golden;raytrace")
endforeach()

# Under UMBRA_SANITIZE: the sanitizers' runtime options on every test (tests/sanitizers/sanitizers.cmake).
umbra_sanitizer_catch_environment(test_base test_geo test_modeling test_raytrace test_scenarios test_tools MPI test_mpi)
umbra_sanitizer_test_environment(golden_outputs)
