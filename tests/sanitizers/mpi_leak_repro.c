// Why test_mpi has its own LeakSanitizer set-up (sanitizers.cmake, lsan_mpi.supp): this program does nothing but
// MPI_Init, one MPI_Allreduce and MPI_Finalize, and under OpenMPI 4.1 (Debian 12) LeakSanitizer reports thousands of
// allocations in every rank. Not built by CMake; run it by hand:
//
//   clang-15 -fsanitize=address mpi_leak_repro.c $(mpicc --showme:compile) $(mpicc --showme:link) -o repro
//   export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
//   ASAN_OPTIONS=detect_leaks=1 mpirun --oversubscribe -n 2 ./repro
//       -> ~3,340 leaked allocations per rank, stacks of two frames ending in "<unknown module>"
//   LSAN_OPTIONS=suppressions=lsan_mpi.supp ASAN_OPTIONS=detect_leaks=1:fast_unwind_on_malloc=0 \
//       mpirun --oversubscribe -n 2 ./repro
//       -> no report (every stack passes through libmpi / libopen-rte / libopen-pal / libevent_core)
#include <mpi.h>
#include <stdio.h>

int main(int argc, char** argv) {
    MPI_Init(&argc, &argv);
    int rank = 0, sum = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Allreduce(&rank, &sum, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    MPI_Finalize();
    printf("rank %d: sum %d\n", rank, sum);
    return 0;
}
