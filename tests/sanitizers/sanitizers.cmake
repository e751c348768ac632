# Runtime options of the sanitizers (UMBRA_SANITIZE, top-level CMakeLists.txt), given to every test as CTest
# ENVIRONMENT so that nobody has to export them by hand; processes a test starts (the `umbra` tool run by the tools
# and golden tests) inherit them.
#  - ASan: leaks included (LeakSanitizer, on by default on Linux x86-64, named here so that it stays on); the first
#    error stops the process; global initialisation order checked.
#  - UBSan: every finding stops the process (halt_on_error also covers vptr, the one check compiled recoverable so
#    that ubsan.supp can apply); only the suppressions in ubsan.supp, each with its reason.
#  - LSan: lsan.supp, each entry a proven third-party leak with its reason.
set(UMBRA_SANITIZER_SUPPRESSIONS_DIR ${CMAKE_CURRENT_LIST_DIR})
set(UMBRA_SANITIZER_ENVIRONMENT
  "ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:check_initialization_order=1:strict_init_order=1"
  "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=${UMBRA_SANITIZER_SUPPRESSIONS_DIR}/ubsan.supp"
  "LSAN_OPTIONS=suppressions=${UMBRA_SANITIZER_SUPPRESSIONS_DIR}/lsan.supp:print_suppressions=0")

# The MPI tests (tests/tools/test_mpi.cpp) start `umbra` under mpirun. OpenMPI 4.1 leaves thousands of allocations
# unfreed at MPI_Finalize (its run-time, PMIx and progress-thread state) and dlcloses its components (mca_*.so,
# libpmix.so.2) before LeakSanitizer runs. With ASan's fast frame-pointer unwinder the stacks of those allocations
# stop after one or two frames in the unloaded modules ("<unknown module>"), so no suppression can name them. These
# tests therefore record full stacks (fast_unwind_on_malloc=0: slower mallocs; tests/sanitizers/mpi_leak_repro.c):
# every such stack then passes through OpenMPI's own libraries, which lsan_mpi.supp names — and only those. A leak
# in umbra's code has no OpenMPI frame and is still reported.
set(UMBRA_SANITIZER_ENVIRONMENT_MPI
  "ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:check_initialization_order=1:strict_init_order=1:fast_unwind_on_malloc=0"
  "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=${UMBRA_SANITIZER_SUPPRESSIONS_DIR}/ubsan.supp"
  "LSAN_OPTIONS=suppressions=${UMBRA_SANITIZER_SUPPRESSIONS_DIR}/lsan_mpi.supp:print_suppressions=0")

# Sets the environment on tests known at configure time (add_test names).
function(umbra_sanitizer_test_environment)
  if(NOT UMBRA_SANITIZE STREQUAL "" AND ARGN)
    set_tests_properties(${ARGN} PROPERTIES ENVIRONMENT "${UMBRA_SANITIZER_ENVIRONMENT}")
  endif()
endfunction()

# The same for the tests catch_discover_tests finds at build time: a CTest include file, read after Catch's own
# (TEST_INCLUDE_FILES keeps the order of appending), sets it on each target's <target>_TESTS list.
# Targets named after MPI get UMBRA_SANITIZER_ENVIRONMENT_MPI instead (umbra_sanitizer_catch_environment(... MPI t)).
function(umbra_sanitizer_catch_environment)
  if(UMBRA_SANITIZE STREQUAL "")
    return()
  endif()
  set(script "")
  set(environment "${UMBRA_SANITIZER_ENVIRONMENT}")
  foreach(target ${ARGN})
    if(target STREQUAL "MPI")
      set(environment "${UMBRA_SANITIZER_ENVIRONMENT_MPI}")
      continue()
    endif()
    string(APPEND script "if(DEFINED ${target}_TESTS)\n"
                         "  set_tests_properties(\${${target}_TESTS} PROPERTIES ENVIRONMENT [==[${environment}]==])\n"
                         "endif()\n")
  endforeach()
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/umbra_sanitizer_environment.cmake "${script}")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/umbra_sanitizer_environment.cmake)
endfunction()
