cmake_minimum_required(VERSION 3.18)
project(umbra VERSION 0.1.0 DESCRIPTION "Ray-tracing propagation workbench" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# ccache, when installed, for every compile; CCACHE_BASEDIR makes paths relative to the source tree, so that every
# clone on one machine shares the cache. CCACHE_NOHASHDIR: builds with debug info (the sanitized build's
# -gline-tables-only) would otherwise hash the build directory and miss in every other clone (only the debug info's
# compilation directory can then be another clone's). An explicit -DCMAKE_CXX_COMPILER_LAUNCHER wins.
find_program(UMBRA_CCACHE ccache)
if(UMBRA_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
      ${UMBRA_CCACHE})
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# CTest must come before CGAL: CGAL's config turns BUILD_TESTING off otherwise.
include(CTest)
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)   # Debian's FindGeographicLib.cmake

find_package(GDAL REQUIRED)                 # CMake's module: target GDAL::GDAL
find_package(GeographicLib REQUIRED)        # Debian ships only the Find module: make a target
if(NOT TARGET umbra_ext::GeographicLib)
  add_library(umbra_ext::GeographicLib INTERFACE IMPORTED)
  set_target_properties(umbra_ext::GeographicLib PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${GeographicLib_LIBRARIES}")
endif()
find_package(CGAL REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# MPI (distributed runs over tiles, docs/cluster.md): FindMPI (Debian's OpenMPI or MPICH); only MPI's C API is used,
# from C++ (MPI_CXX_SKIP_MPICXX: no C++ bindings). UMBRA_MPI defaults to ON when MPI is found; OFF (or no MPI
# installed) builds without it, and `umbra --version` says "MPI: not built".
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI COMPONENTS CXX QUIET)
option(UMBRA_MPI "Build the MPI decomposition of umbra run (mpirun -n N umbra run ...)" ${MPI_CXX_FOUND})
if(UMBRA_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "UMBRA_MPI=ON but FindMPI found no MPI (install libopenmpi-dev openmpi-bin, or mpich)")
endif()
message(STATUS "umbra: MPI ${UMBRA_MPI} (FindMPI: MPI ${MPI_CXX_VERSION}, launcher ${MPIEXEC_EXECUTABLE})")

# Shared compiler settings as INTERFACE targets (as pbrt-v4 does).
add_library(umbra_warnings INTERFACE)
add_library(umbra::warnings ALIAS umbra_warnings)
target_compile_options(umbra_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)

# Sanitizers and fuzzing (tests/fuzz, tests/sanitizers; `bash tools/quickstart.sh sanitize`).
# UMBRA_SANITIZE: a -fsanitize= list such as "address,undefined" (empty: off). Every umbra target links
# umbra::warnings, which carries umbra::sanitize, so libraries, tools, tests and benches are all instrumented.
# UBSan findings abort (-fno-sanitize-recover=undefined) so that a finding fails its test; vptr alone stays
# recoverable because UBSan suppressions (tests/sanitizers/ubsan.supp, CGAL's known reports) only apply to
# recoverable checks, and UBSAN_OPTIONS=halt_on_error=1 (set on every test) still stops at any unsuppressed one.
# UMBRA_FUZZ (clang only): the libFuzzer harnesses of tests/fuzz; umbra's own code gets coverage
# instrumentation (-fsanitize=fuzzer-no-link) and the harnesses link -fsanitize=fuzzer. It implies ASan+UBSan.
set(UMBRA_SANITIZE "" CACHE STRING "Sanitizers for every umbra target, e.g. address,undefined (empty: none)")
option(UMBRA_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang; implies UMBRA_SANITIZE=address,undefined)" OFF)
if(UMBRA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "UMBRA_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-15")
  endif()
  if(UMBRA_SANITIZE STREQUAL "")
    set(UMBRA_SANITIZE "address,undefined" CACHE STRING "" FORCE)
  endif()
endif()
add_library(umbra_sanitize INTERFACE)
add_library(umbra::sanitize ALIAS umbra_sanitize)
if(NOT UMBRA_SANITIZE STREQUAL "")
  set(umbra_sanitize_flags -fsanitize=${UMBRA_SANITIZE} -fno-omit-frame-pointer)
  if(UMBRA_SANITIZE MATCHES "undefined")
    list(APPEND umbra_sanitize_flags -fno-sanitize-recover=undefined -fsanitize-recover=vptr)
  endif()
  # Line tables only: symbolized stack traces at a small cost in compile time and memory.
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    list(APPEND umbra_sanitize_flags -gline-tables-only)
  else()
    list(APPEND umbra_sanitize_flags -g1)
  endif()
  target_compile_options(umbra_sanitize INTERFACE ${umbra_sanitize_flags})
  target_link_options(umbra_sanitize INTERFACE -fsanitize=${UMBRA_SANITIZE})
endif()
if(UMBRA_FUZZ)
  target_compile_options(umbra_sanitize INTERFACE -fsanitize=fuzzer-no-link)
endif()
target_link_libraries(umbra_warnings INTERFACE umbra::sanitize)
include(tests/sanitizers/sanitizers.cmake)   # the sanitizers' runtime options for every test

# Per-test time limit (CTest TIMEOUT of the tests and the smoke benchmarks): 600 s; under the sanitizers (2–5×
# slower) 1800 s.
if(UMBRA_SANITIZE STREQUAL "")
  set(UMBRA_TEST_TIMEOUT_S 600)
else()
  set(UMBRA_TEST_TIMEOUT_S 1800)
endif()

add_subdirectory(base)
add_subdirectory(geo)
add_subdirectory(modeling)
add_subdirectory(raytrace)
add_subdirectory(scenarios)
add_subdirectory(tools)
add_subdirectory(bench)
# Python bindings (python/): built when pybind11 and a Python 3 with numpy are found.
include(python/select_python.cmake)
if(UMBRA_PYTHON_OK)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(UMBRA_PYTHON_OK AND pybind11_FOUND)
  add_subdirectory(python)
else()
  message(STATUS "umbra: Python bindings not built (needs pybind11-dev, python3-dev and python3-numpy)")
endif()
if(BUILD_TESTING)
  find_package(Catch2 2 REQUIRED)
  add_subdirectory(tests)
endif()
if(UMBRA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
