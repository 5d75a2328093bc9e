#!/usr/bin/env bash
# The sanitizer runs, for CI (after `make test`) or by hand:
#
#   1. AddressSanitizer + UndefinedBehaviorSanitizer: builds the `asan`
#      preset (build/asan) and runs the whole ctest suite in it, but for
#      two pure-Python tests (below).
#   2. ThreadSanitizer: builds the `tsan` preset (build/tsan) for the server
#      and its tests only, with tests/reliability/sanitizers/
#      tsan_annotations.cc linked in (Debian's abseil and gRPC are not built
#      with TSan; see that file and tsan.supp), self-tests those
#      annotations, then runs the server tests (server.*) and the
#      concurrency test (reliability.concurrency).
#
# Exits non-zero when a build or a test fails, or when any process wrote a
# sanitizer report: every sanitized process (test binaries, servers the
# tests start, the CLI) writes its reports to build/sanitizer-reports/
# (ASAN/UBSAN/TSAN_OPTIONS log_path), whether or not a test noticed.
#
# Usage: scripts/sanitizers.sh [asan] [tsan]   (both by default)
# Environment: JOBS (2): build and ctest parallelism; TEST_ATTEMPTS (2): runs
# of a failing test before it fails the phase (as in make test).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
JOBS=${JOBS:-2}
PHASES=("$@")
[ ${#PHASES[@]} -eq 0 ] && PHASES=(asan tsan)
REPORTS=$ROOT/build/sanitizer-reports
SUPP_DIR=$ROOT/tests/reliability/sanitizers
failed=()
timings=()

log() { printf '\n=== %s: %s\n' "$(date +%T)" "$*"; }

# CPU seconds (user + sys) of this script's finished children so far, in
# $cpu (`times` must run in this shell, not in a $(...)).
times_file=$(mktemp)
cpu_now() {
  times >"$times_file"
  cpu=$(awk 'NR == 2 { s = 0; for (i = 1; i <= NF; i++) { split($i, p, "m"); s += p[1] * 60 + p[2] }
                       printf "%d", s }' "$times_file")
}
cpu=0
cpu_mark=0

phase_time() {  # name start: wall time since start, CPU since the last call
  cpu_now
  timings+=("$(printf '%-28s %4ds  CPU %5ds' "$1" $(( $(date +%s) - $2 )) $((cpu - cpu_mark)))")
  cpu_mark=$cpu
}

# Prints the reports in $1 (if any) and records a failure.
check_reports() {
  local dir=$1 name=$2 files
  files=$(find "$dir" -type f 2>/dev/null | sort)
  if [ -n "$files" ]; then
    echo "!!! $name: $(echo "$files" | wc -l) process(es) wrote sanitizer reports:"
    for f in $files; do
      echo "----- $f"
      head -c 20000 "$f"
    done
    failed+=("$name: sanitizer reports in $dir")
  else
    echo "$name: no sanitizer report"
  fi
}

scripts/install-deps.sh

# -- AddressSanitizer + UBSan -------------------------------------------------
run_asan() {
  local t0 dir=$REPORTS/asan
  t0=$(date +%s)
  log "asan: configure and build (build/asan)"
  cmake --preset asan >/dev/null
  cmake --build build/asan -j "$JOBS"
  phase_time "asan build" "$t0"

  rm -rf "$dir" && mkdir -p "$dir"
  t0=$(date +%s)
  log "asan: ctest"
  # Not run here, because nothing instrumented runs in them (they already
  # run in `make test`):
  #   conformance.vectors_up_to_date   regenerates the vectors with the numpy
  #                                    reference (Python only, ~25 s)
  #   conformance.reference_selftest   the numpy reference's own tests
  # The soak runs for 30 s instead of 60: its memory bound is not applied
  # under ASan (the quarantine grows by design); what it checks here is
  # errors and LeakSanitizer's report when the server exits.
  local rc=0
  ASAN_OPTIONS="log_path=$dir/asan:detect_leaks=1:check_initialization_order=1:detect_stack_use_after_return=1:strict_string_checks=1" \
  UBSAN_OPTIONS="log_path=$dir/ubsan:print_stacktrace=1:halt_on_error=1" \
  LSAN_OPTIONS="suppressions=$SUPP_DIR/lsan.supp:print_suppressions=0" \
  JOINTLIMITS_SOAK_SECONDS=30 JOINTLIMITS_TEST_TIMEOUT_SCALE=2 \
    ctest --test-dir build/asan -j "$JOBS" --output-on-failure \
      --repeat until-pass:"${TEST_ATTEMPTS:-2}" \
      -E '^conformance\.(vectors_up_to_date|reference_selftest)$' || rc=$?
  scripts/retried-tests.sh build/asan/Testing/Temporary/LastTest.log
  [ "$rc" -eq 0 ] || failed+=("asan: ctest exit $rc")
  phase_time "asan tests" "$t0"
  check_reports "$dir" asan
}

# -- ThreadSanitizer ----------------------------------------------------------
run_tsan() {
  local t0 dir=$REPORTS/tsan ann=$ROOT/build/tsan-annotations
  local shim=$ann/libjl_tsan_annotations.so
  t0=$(date +%s)
  log "tsan: annotations for abseil and gRPC, and their self-test"
  mkdir -p "$ann"
  g++ -std=c++20 -O1 -g -fPIC -shared -fsanitize=thread -Wall -Wextra \
    -o "$shim.tmp" "$SUPP_DIR/tsan_annotations.cc" -ldl
  mv "$shim.tmp" "$shim"
  # shellcheck disable=SC2046  # pkg-config's word list
  g++ -std=c++20 -O1 -g -fsanitize=thread -o "$ann/tsan_selftest" \
    "$SUPP_DIR/tsan_selftest.cc" \
    -Wl,--push-state,--no-as-needed "$shim" -Wl,--pop-state \
    $(pkg-config --libs absl_synchronization)
  local mode code selftest=ok
  for mode in mutex await condvar racy; do
    code=0
    TSAN_OPTIONS="exitcode=66 log_path=$ann/selftest-$mode" \
      setarch "$(uname -m)" -R "$ann/tsan_selftest" "$mode" >/dev/null || code=$?
    if { [ "$mode" = racy ] && [ "$code" -ne 66 ]; } ||
       { [ "$mode" != racy ] && [ "$code" -ne 0 ]; }; then
      failed+=("tsan self-test '$mode': exit $code (want $([ "$mode" = racy ] && echo 66 || echo 0))")
      selftest=FAILED
      cat "$ann"/selftest-"$mode".* 2>/dev/null | head -50 || true
    fi
    rm -f "$ann"/selftest-"$mode".*
  done
  echo "self-test (locked access silent, racy access reported): $selftest"

  log "tsan: configure and build the server and its tests (build/tsan)"
  # The annotations go first among the libraries of every executable, so
  # that the dynamic linker binds absl's and gRPC's entry points to them.
  cmake --preset tsan \
    "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -Wl,--push-state,--no-as-needed $shim -Wl,--pop-state" \
    >/dev/null
  cmake --build build/tsan -j "$JOBS" --target server/all tests/server/all
  phase_time "tsan build" "$t0"

  rm -rf "$dir" && mkdir -p "$dir"
  t0=$(date +%s)
  log "tsan: ctest (server.*, reliability.concurrency)"
  local rc=0
  # setarch -R: TSan maps its shadow at fixed addresses; without ASLR a
  # kernel with more mmap randomization than GCC 12's TSan expects
  # (vm.mmap_rnd_bits > 28) cannot make it fail to start.
  TSAN_OPTIONS="log_path=$dir/tsan suppressions=$SUPP_DIR/tsan.supp history_size=7 second_deadlock_stack=1 halt_on_error=0" \
  JOINTLIMITS_TEST_TIMEOUT_SCALE=6 \
    setarch "$(uname -m)" -R \
    ctest --test-dir build/tsan -j "$JOBS" --output-on-failure \
      --repeat until-pass:"${TEST_ATTEMPTS:-2}" \
      -R '^(server\..*|reliability\.concurrency)$' || rc=$?
  scripts/retried-tests.sh build/tsan/Testing/Temporary/LastTest.log
  [ "$rc" -eq 0 ] || failed+=("tsan: ctest exit $rc")
  phase_time "tsan tests" "$t0"
  check_reports "$dir" tsan
}

start=$(date +%s)
for phase in "${PHASES[@]}"; do
  case $phase in
    asan) run_asan ;;
    tsan) run_tsan ;;
    *) echo "unknown phase: $phase (asan, tsan)" >&2; exit 2 ;;
  esac
done
cpu_mark=0
phase_time total "$start"

log "summary"
printf '  %s\n' "${timings[@]}"
if [ ${#failed[@]} -ne 0 ]; then
  printf 'FAILED:\n'
  printf '  %s\n' "${failed[@]}"
  exit 1
fi
echo "all sanitizer runs clean"
