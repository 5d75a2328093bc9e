#!/usr/bin/env bash
# Instructions per quaternion of the kernel, per workload and mode, counted
# by callgrind: deterministic, unlike timings on a shared machine. valgrind
# has no AVX-512, so this counts the AVX2 path (8 lanes; the AVX-512 path
# runs 16 lanes with about the same instructions per vector).
#   batches: EvaluateDispatch (the kernel), inclusive, per quaternion;
#   one:     CompiledLimitSet::Evaluate, inclusive, per call of one
#            quaternion (the call's whole cost, poly8);
#   frame1:  CompiledLimitSet::Evaluate, inclusive, per quaternion of calls
#            of one 30-joint frame each (the service's B=1).
#
#   bench/kernel_icount.sh [TARGET]      # BUILD (default build/release)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build/release}
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
BIN=$BUILD/bench/jointlimits-kernel-icount
TARGET=${1:-AVX2}
[[ -x "$BIN" ]] || { echo "kernel_icount.sh: build $BIN first" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-8s %7s %7s   (instructions per quaternion, %s)\n' workload check clamp "$TARGET"
for shape in poly8 poly64 ellipse frame30 motion one frame1; do
  fn="::EvaluateDispatch("
  [[ $shape == one || $shape == frame1 ]] && fn="CompiledLimitSet::Evaluate("
  row=()
  for mode in check clamp; do
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$BIN" "$shape" "$mode" \
      "$TARGET" > "$tmp/out" 2> "$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
    quats=$(sed -n 's/.* \([0-9]*\) quaternions.*/\1/p' "$tmp/out")
    # awk reads to the end (grep -m1 would close the pipe: SIGPIPE, pipefail).
    ir=$(callgrind_annotate --inclusive=yes --threshold=100 "$tmp/cg" 2> /dev/null |
         awk -v fn="$fn" '!done && index($0, fn) { gsub(",", "", $1); print $1; done = 1 }')
    row+=("$(awk -v n="${ir:-0}" -v q="$quats" 'BEGIN { printf "%.1f", n / (3 * q) }')")
  done
  printf '%-8s %7s %7s\n' "$shape" "${row[0]}" "${row[1]}"
done
