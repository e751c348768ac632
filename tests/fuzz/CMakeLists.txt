# libFuzzer harnesses (UMBRA_FUZZ=ON, clang): one per parser umbra owns. Each links -fsanitize=fuzzer on top of
# umbra::sanitize (ASan + UBSan, and coverage instrumentation of umbra's own code). See tests/fuzz/README.md.
#
# CTest replays every committed corpus (corpus/<harness>/: minimized seeds and every fixed finding's reproducer):
# `-runs=0 DIR` executes each file of DIR once and fuzzes nothing, so a reproducer that crashes again fails the test.
function(umbra_fuzz_harness name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} umbra::warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE UMBRA_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  add_test(NAME fuzz_replay_${name}
           COMMAND ${name} -runs=0 -timeout=60 -rss_limit_mb=2048 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT ${UMBRA_TEST_TIMEOUT_S} LABELS fuzz)
  set(UMBRA_FUZZ_HARNESSES ${UMBRA_FUZZ_HARNESSES} ${name} PARENT_SCOPE)
  set(UMBRA_FUZZ_TESTS ${UMBRA_FUZZ_TESTS} fuzz_replay_${name} PARENT_SCOPE)
endfunction()

umbra_fuzz_harness(fuzz_scenario LIBS umbra::scenarios)
umbra_fuzz_harness(fuzz_tle LIBS umbra::geo)
umbra_fuzz_harness(fuzz_rinex LIBS umbra::geo)
umbra_fuzz_harness(fuzz_sp3 LIBS umbra::geo)
umbra_fuzz_harness(fuzz_slices LIBS umbra::modeling)
umbra_fuzz_harness(fuzz_footprints LIBS umbra::modeling)
umbra_fuzz_harness(fuzz_dem LIBS umbra::modeling GDAL::GDAL)
# Parsers added after the first harnesses (session 7).
umbra_fuzz_harness(fuzz_antenna LIBS umbra::raytrace umbra::geo)
umbra_fuzz_harness(fuzz_trajectory LIBS umbra::scenarios)
umbra_fuzz_harness(fuzz_osm_tags LIBS umbra::geo GDAL::GDAL)
umbra_fuzz_harness(fuzz_work_units LIBS umbra::scenarios)
# The study unit decoder is private to umbra_scenarios (scenarios/src/internal/distributed_study.hpp).
target_include_directories(fuzz_work_units PRIVATE ${PROJECT_SOURCE_DIR}/scenarios/src)
umbra_fuzz_harness(fuzz_options LIBS umbra::geo)

# Every harness at once, for `cmake --build ... --target umbra_fuzz`.
add_custom_target(umbra_fuzz DEPENDS ${UMBRA_FUZZ_HARNESSES})
umbra_sanitizer_test_environment(${UMBRA_FUZZ_TESTS})
