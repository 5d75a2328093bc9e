#!/usr/bin/env bash
# Builds the libFuzzer targets (cmake --preset fuzz) and runs each from its
# corpus in fuzz/corpus/NAME (the seeds and every crasher found so far,
# replayed first as regression tests) for a bounded number of executions with a
# fixed seed (FUZZ_SEED, default 1), so that CI's run is reproducible, capped at
# FUZZ_SECONDS (default 120) each. FUZZ_SEED=0 picks a random seed for longer
# exploratory runs. Prints the executions per target; non-zero on any finding.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-120}
seed=${FUZZ_SEED:-1}
declare -A runs=([limit_set_json_fuzzer]=100000 [limit_set_proto_fuzzer]=300000
                 [evaluate_fuzzer]=40000 [differential_fuzzer]=1500)
cmake --preset fuzz >/dev/null
cmake --build build/fuzz -j "${JOBS:-2}" --target limit_set_json_fuzzer limit_set_proto_fuzzer \
  evaluate_fuzzer differential_fuzzer
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
for name in limit_set_json_fuzzer limit_set_proto_fuzzer evaluate_fuzzer differential_fuzzer; do
  corpus="fuzz/corpus/${name}"
  mkdir -p "$work/$name"
  extra=()
  [[ -f "fuzz/dict/${name}.dict" ]] && extra+=("-dict=fuzz/dict/${name}.dict")
  # Replay the committed corpus (regressions), then fuzz into a scratch copy.
  if ! build/fuzz/fuzz/$name -runs=0 "$corpus" >"$work/$name.replay.log" 2>&1; then
    echo "fuzz: $name: a committed corpus file fails:"; tail -30 "$work/$name.replay.log"; status=1; continue
  fi
  if ! build/fuzz/fuzz/$name -seed="$seed" -runs="${FUZZ_RUNS:-${runs[$name]}}" \
      -max_total_time="$seconds" -max_len=4096 -timeout=10 \
      -artifact_prefix="$work/" "${extra[@]}" "$work/$name" "$corpus" >"$work/$name.log" 2>&1; then
    echo "fuzz: $name found a failure:"; tail -40 "$work/$name.log"
    ls "$work"/crash-* "$work"/leak-* "$work"/timeout-* 2>/dev/null || true
    status=1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/$name.log" | awk '{print $2}')
  [[ -z "$execs" ]] && execs=$(grep -Eo '#[0-9]+' "$work/$name.log" | tail -1 | tr -d '#')
  echo "fuzz: $name: ${execs:-?} executions (seed $seed)"
done
exit $status
