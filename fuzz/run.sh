#!/usr/bin/env bash
# Builds the libFuzzer targets (cmake --preset fuzz) and runs each from its
# corpus in fuzz/corpus/NAME (the seeds and every crasher found so far,
# replayed first as regression tests) for a bounded number of executions with a
# fixed seed (FUZZ_SEED, default 1), so that CI's run is reproducible, capped at
# FUZZ_SECONDS (default 120) each. FUZZ_SEED=0 picks a random seed for longer
# exploratory runs; FUZZ_RUNS overrides every target's number of executions.
# Prints the executions and wall time per target and a summary; non-zero on
# any finding. A finding's input (crash-*, leak-*, timeout-*, oom-*) is kept
# in build/fuzz/artifacts/NAME/: once fixed, commit it to fuzz/corpus/NAME/.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-120}
seed=${FUZZ_SEED:-1}
targets=(limit_set_json_fuzzer limit_set_proto_fuzzer evaluate_fuzzer differential_fuzzer)
# Executions per target: about a minute each on one free core of the CI
# machine (2026-12-12: json ~10k/s, proto ~100k/s, evaluate ~5k/s,
# differential ~80/s), so the four take ~5 CPU minutes, at most 4 x
# FUZZ_SECONDS, two at a time (JOBS).
declare -A runs=([limit_set_json_fuzzer]=500000 [limit_set_proto_fuzzer]=3000000
                 [evaluate_fuzzer]=300000 [differential_fuzzer]=5000)
summary=()
start=$SECONDS

t0=$SECONDS
cmake --preset fuzz >/dev/null
cmake --build build/fuzz -j "${JOBS:-2}" --target "${targets[@]}"
summary+=("$(printf '%-24s %5ds' build $((SECONDS - t0)))")

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
artifacts=build/fuzz/artifacts
# One target: replays its committed corpus (regressions), then fuzzes into a
# scratch copy. Its messages go to $work/NAME.out, its summary line to
# $work/NAME.summary, and $work/NAME.failed exists when it failed.
fuzz_one() {  # name
  local name=$1 t0=$SECONDS corpus="fuzz/corpus/$1" extra=() files result execs cov took
  mkdir -p "$work/$name" "$artifacts/$name"
  [[ -f "fuzz/dict/${name}.dict" ]] && extra+=("-dict=fuzz/dict/${name}.dict")
  files=$(find "$corpus" -type f | wc -l)
  if ! build/fuzz/fuzz/$name -runs=0 "$corpus" >"$work/$name.replay.log" 2>&1; then
    echo "fuzz: $name: a committed corpus file fails:"; tail -30 "$work/$name.replay.log"
    touch "$work/$name.failed"
    printf '%-24s %5ds  FAILED: corpus replay\n' "$name" $((SECONDS - t0)) >"$work/$name.summary"
    return
  fi
  result=clean
  if ! build/fuzz/fuzz/$name -seed="$seed" -runs="${FUZZ_RUNS:-${runs[$name]}}" \
      -max_total_time="$seconds" -max_len=4096 -timeout=10 -print_final_stats=1 \
      -artifact_prefix="$artifacts/$name/" "${extra[@]}" "$work/$name" "$corpus" \
      >"$work/$name.log" 2>&1; then
    echo "fuzz: $name found a failure:"; tail -60 "$work/$name.log"
    cp "$work/$name.log" "$artifacts/$name/last-run.log"
    ls -l "$artifacts/$name"/{crash,leak,timeout,oom,slow-unit}-* 2>/dev/null || true
    touch "$work/$name.failed"
    result=FAILED
  fi
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/$name.log" |
          awk '{print $2}' | tail -1 || true)
  [[ -z "$execs" ]] && execs=$(grep -Eo '^#[0-9]+' "$work/$name.log" | tail -1 | tr -d '#' || true)
  cov=$(grep -Eo 'cov: [0-9]+' "$work/$name.log" | tail -1 | awk '{print $2}' || true)
  took=$((SECONDS - t0))
  echo "fuzz: $name: ${execs:-?} executions in ${took}s (seed $seed, corpus of $files replayed, coverage ${cov:-?}): $result"
  printf '%-24s %5ds  %s executions, seed %s, %s corpus files, cov %s: %s\n' \
    "$name" "$took" "${execs:-?}" "$seed" "$files" "${cov:-?}" "$result" >"$work/$name.summary"
}

# Each fuzzer runs on one core: JOBS (2) of them at once. Their runs are
# fixed numbers of executions from a fixed seed, so running side by side
# changes no result (only the time cap, on a loaded machine, as before).
status=0
for name in "${targets[@]}"; do
  while (($(jobs -rp | wc -l) >= ${JOBS:-2})); do wait -n || true; done
  fuzz_one "$name" >"$work/$name.out" 2>&1 &
done
wait
for name in "${targets[@]}"; do
  cat "$work/$name.out"
  if [[ -f "$work/$name.summary" ]]; then
    summary+=("$(cat "$work/$name.summary")")
  else
    summary+=("$(printf '%-24s        FAILED: the run stopped early' "$name")")
    status=1
  fi
  if [[ -e "$work/$name.failed" ]]; then status=1; fi
done
summary+=("$(printf '%-24s %5ds' total $((SECONDS - start)))")
printf '\nfuzz: summary\n'
printf '  %s\n' "${summary[@]}"
exit $status
