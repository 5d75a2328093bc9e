#!/usr/bin/env bash
# The speed rule's instructions per quaternion on the clip30 workload
# (bench/clip30.h), counted by callgrind (deterministic; valgrind has no
# AVX-512, so this counts the AVX2 path): Evaluate's passes without and with
# the rule, for the check and the clamp, and their ratio (the instruction
# counterpart of jointlimits-bench's speed_over_base).
#
#   bench/speed_icount.sh [TARGET]      # BUILD (default build/release)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build/release}
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
BIN=$BUILD/bench/jointlimits-speed-icount
TARGET=${1:-AVX2}
[[ -x "$BIN" ]] || { echo "speed_icount.sh: build $BIN first" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-6s %9s %9s %7s   (instructions per quaternion, %s)\n' mode base speed ratio "$TARGET"
for mode in check clamp; do
  row=()
  for speed in 0 1; do
    valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file="$tmp/cg" \
      "$BIN" "$mode" "$speed" "$TARGET" > "$tmp/out" 2> "$tmp/err" ||
      { cat "$tmp/err" >&2; exit 1; }
    quats=$(sed -n 's/.* \([0-9]*\) quaternions.*/\1/p' "$tmp/out")
    ir=$(sed -n 's/^totals: \([0-9]*\).*/\1/p' "$tmp/cg")
    row+=("$(awk -v n="${ir:-0}" -v q="$quats" 'BEGIN { printf "%.2f", n / q }')")
  done
  printf '%-6s %9s %9s %7s\n' "$mode" "${row[0]}" "${row[1]}" \
    "$(awk -v a="${row[0]}" -v b="${row[1]}" 'BEGIN { printf "%.3f", b / a }')"
done
