#!/usr/bin/env bash
# Instructions per quaternion of the kernel (EvaluateDispatch, inclusive), per
# shape and mode, counted by callgrind: deterministic, unlike timings on a
# shared machine. valgrind has no AVX-512, so this counts the AVX2 path (8
# lanes; the AVX-512 path runs 16 lanes with about the same instructions per
# vector).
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
printf '%-8s %7s %7s   (instructions per quaternion, %s)\n' shape check clamp "$TARGET"
for shape in poly8 poly64 ellipse frame30; do
  row=()
  for mode in check clamp; do
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$BIN" "$shape" "$mode" \
      "$TARGET" > /dev/null 2> "$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
    ir=$(callgrind_annotate --inclusive=yes "$tmp/cg" 2> /dev/null |
         grep -m1 "::EvaluateDispatch(" | awk '{gsub(",", "", $1); print $1}')
    row+=("$(awk -v n="${ir:-0}" 'BEGIN { printf "%.1f", n / (3 * 65536) }')")
  done
  printf '%-8s %7s %7s\n' "$shape" "${row[0]}" "${row[1]}"
done
