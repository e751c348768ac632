# Benchmarks, built with everything else so that CI keeps them compiling; run by hand (figures are printed):
#   build/bench/umbra_bench_gnss            GNSS study, quick: Taunton, 20 m receivers, 2 h of GPS at 5 min
#   build/bench/umbra_bench_gnss --full     GNSS study, full: 5 m receivers, 24 h at 5 min, against its time targets
#   build/bench/bench_trace [--quick]       the tracer on the Taunton scene (raytrace)
# CTest runs the GNSS benchmark at its smoke size only (label "bench", seconds) to keep the program working.
add_executable(umbra_bench_gnss gnss_study.cpp)
target_link_libraries(umbra_bench_gnss PRIVATE umbra::scenarios nlohmann_json::nlohmann_json umbra::warnings)
target_compile_definitions(umbra_bench_gnss PRIVATE
  UMBRA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios"
  UMBRA_GNSS_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/shared/gnss-2012")
if(BUILD_TESTING)
  add_test(NAME bench_gnss_smoke COMMAND umbra_bench_gnss --smoke --out ${CMAKE_CURRENT_BINARY_DIR}/smoke)
  set_tests_properties(bench_gnss_smoke PROPERTIES LABELS bench TIMEOUT ${UMBRA_TEST_TIMEOUT_S})
  umbra_sanitizer_test_environment(bench_gnss_smoke)
endif()

# The tracer on the Taunton scene, with a raw-Embree baseline.
add_executable(bench_trace trace.cpp)
target_link_libraries(bench_trace PRIVATE umbra::scenarios umbra::base embree umbra::warnings)
target_compile_definitions(bench_trace PRIVATE
  UMBRA_TAUNTON_SCENARIO="${PROJECT_SOURCE_DIR}/scenarios/taunton/taunton.toml")

# Slice-contour reconstruction: prostate stack, synthetic 200 x 50 contours, volcano vs TIN.
add_executable(umbra_bench_slices slices.cpp)
target_link_libraries(umbra_bench_slices PRIVATE umbra::modeling umbra::warnings)
target_compile_definitions(umbra_bench_slices PRIVATE
  UMBRA_SLICES_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/slices"
  UMBRA_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/shared")
target_include_directories(umbra_bench_slices PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # modeling/slices_volumes.hpp

# Scene build / decimation / certificate: Taunton, synthetic cities, greedy TIN baseline.
#   build/bench/umbra_bench_scene [--quick | --full]
add_executable(umbra_bench_scene scene.cpp)
target_link_libraries(umbra_bench_scene PRIVATE umbra::modeling umbra::warnings)
target_compile_definitions(umbra_bench_scene PRIVATE UMBRA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios"
  UMBRA_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/shared")

# OSM town (issue 12): 4 x the building tiles of the Liechtenstein extract (14,892 buildings) read from the .osm as
# downloaded, 2000 x 2000 DEM at 10 m; per stage medians of N runs (wall, cpu), peak memory, baselines in the same run
# (GeoJSON and GDAL-stock reading, decimation with full re-checks).
#   build/bench/umbra_bench_buildings [--runs N] [--synthetic [--buildings N]] [--no-reference] [--keep DIR]
find_package(BZip2 REQUIRED)  # the town is cut from the .osm.bz2
add_executable(umbra_bench_buildings buildings.cpp)
target_link_libraries(umbra_bench_buildings PRIVATE umbra::modeling GDAL::GDAL BZip2::BZip2 umbra::warnings)
target_compile_definitions(umbra_bench_buildings PRIVATE UMBRA_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/shared")

# One circular footprint of 10k..160k vertices joined to flat terrain: time vs n, ratios vs n log n and n^2.
#   build/bench/umbra_bench_footprint [--quick | --n N]
add_executable(umbra_bench_footprint footprint.cpp)
target_link_libraries(umbra_bench_footprint PRIVATE umbra::modeling umbra::warnings)
target_include_directories(umbra_bench_footprint PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/circle_footprint.hpp

# Strong scaling of a distributed umbra run (docs/cluster.md): one process (baseline), mpirun -n 1, 2, 4.
#   build/bench/umbra_bench_scale [--quick] [--repeat K]
add_executable(umbra_bench_scale scale.cpp)
target_link_libraries(umbra_bench_scale PRIVATE umbra::base nlohmann_json::nlohmann_json umbra::warnings)
add_dependencies(umbra_bench_scale umbra)
target_compile_definitions(umbra_bench_scale PRIVATE
  UMBRA_TOOL_PATH="$<TARGET_FILE:umbra>"
  UMBRA_MPIEXEC="$<$<BOOL:${UMBRA_MPI}>:${MPIEXEC_EXECUTABLE}>"
  UMBRA_BENCH_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  UMBRA_TAUNTON_SCENARIO="${PROJECT_SOURCE_DIR}/scenarios/taunton/taunton.toml"
  UMBRA_SMALL_SCENARIO="${PROJECT_SOURCE_DIR}/tests/data/taunton_small/small.toml")

# Terrain from contour maps (issue 13 item 5): volcano, Luxembourg 10 m / 5 m, and the Luxembourg DEM resampled
# (gdalwarp) and contoured at 1 m (gdal_contour at run time) up to ~5,700 lines / 550k vertices; CPU medians, per-step
# times, accuracy vs the DEM next to a CDT TIN, translation by 1e6 m, growth vs n log n.
#   build/bench/umbra_bench_contour_terrain [--quick] [--no-solid] [--repeats N] [--hills]
add_executable(umbra_bench_contour_terrain contour_terrain.cpp)
target_link_libraries(umbra_bench_contour_terrain PRIVATE umbra::modeling umbra::warnings)
target_compile_definitions(umbra_bench_contour_terrain PRIVATE
  UMBRA_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/shared")
