#!/usr/bin/env bash
# Fuzzes each harness for a fixed time, starting from its committed corpus (tests/fuzz/corpus/<harness>/, only read:
# new inputs go to a scratch folder). Any finding (crash, sanitizer report, other exception than InputError,
# timeout of one input, more than 2 GiB) fails the script; the reproducer is kept as <work>/<harness>/crash-* (etc.).
#   bash tests/fuzz/run_fuzz.sh BUILD_DIR SECONDS [HARNESS...]     (default: every harness)
# UMBRA_FUZZ_SEED=N: libFuzzer's -seed (default 0: a fresh random seed each run).
# Prints, per harness, libFuzzer's final figures: executions, cov: (edges) and ft: (features).
set -uo pipefail
cd "$(dirname "$0")/../.."
build=${1:?build folder (configured with -DUMBRA_FUZZ=ON)}
seconds=${2:?seconds per harness}
shift 2
harnesses=("$@")
((${#harnesses[@]})) || harnesses=(fuzz_scenario fuzz_tle fuzz_rinex fuzz_sp3 fuzz_slices fuzz_footprints fuzz_dem fuzz_antenna
                                   fuzz_trajectory fuzz_osm_tags fuzz_work_units fuzz_options)
work=${UMBRA_FUZZ_WORK:-$build/fuzz-work}
# The same runtime options as the tests (tests/sanitizers/sanitizers.cmake).
supp=$(pwd)/tests/sanitizers
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:check_initialization_order=1:strict_init_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1:suppressions=$supp/ubsan.supp}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$supp/lsan.supp:print_suppressions=0}
status=0
for h in "${harnesses[@]}"; do
  bin=$build/tests/fuzz/$h
  [ -x "$bin" ] || { echo "[fuzz] $bin is missing (build target umbra_fuzz)" >&2; exit 2; }
  rm -rf "$work/$h" && mkdir -p "$work/$h/new"
  log=$work/$h/fuzz.log
  # -timeout: one input running longer is a hang; -rss_limit_mb: more memory is a finding (sized errors must come
  # first); -max_len: the seeds' size class (the scenario and DEM seeds are up to ~12 kB).
  # -seed: UMBRA_FUZZ_SEED (CI sets 1, so that its short runs repeat the same inputs); 0 or unset: a fresh seed.
  nice -n 10 "$bin" -seed="${UMBRA_FUZZ_SEED:-0}" -max_total_time="$seconds" -timeout=25 -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 \
       -artifact_prefix="$work/$h/" "$work/$h/new" "tests/fuzz/corpus/$h" >"$log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(echo "$last" | grep -o 'cov: [0-9]*')
  ft=$(echo "$last" | grep -o 'ft: [0-9]*')
  if [ $rc -eq 0 ]; then
    echo "[fuzz] $h: ${seconds}s, ${execs:-?} executions, ${cov:-cov: ?}, ${ft:-ft: ?}, no finding"
  else
    status=1
    echo "[fuzz] $h: FINDING (exit $rc) after ${execs:-?} executions; log $log; reproducer(s):" \
         $(ls "$work/$h"/crash-* "$work/$h"/timeout-* "$work/$h"/oom-* "$work/$h"/leak-* 2>/dev/null) >&2
    grep -E 'ERROR|SUMMARY|runtime error|umbra fuzz finding' "$log" | head -5 >&2
  fi
done
exit $status
