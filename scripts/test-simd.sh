#!/usr/bin/env bash
# The test suite as machines with less SIMD run it (`make test-simd`): for
# each cap, ctest in the release build with
#   JOINTLIMITS_SIMD=CAP         the core, so every server, client and CLI the
#                                tests start evaluates with the best target
#                                up to CAP (the core's own GoogleTests, one
#                                per compiled target on every machine, skip
#                                those above it, and say so);
#   NPY_DISABLE_CPU_FEATURES     numpy's dispatched kernels above it off, and
#   OPENBLAS_CORETYPE            OpenBLAS's kernels of such a machine, so the
#                                Python side (the numpy reference that
#                                regenerates the vectors, the clients' tests)
#                                rounds as there;
#   GLIBC_TUNABLES               for sse4 and below, glibc's libm without its
#                                AVX2/FMA variants.
# The same binaries run under every cap: no rebuild.
#
#   scripts/test-simd.sh [CAP...]   caps (default: avx2 scalar); `best` is
#                                   what `make test` runs
# Environment: BUILD (build/release), JOBS (2), SIMD_CTEST_ARGS (more ctest
# arguments, e.g. -E '^AllPaths/' to leave out the core tests that already
# run every target in-process).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build/release}
JOBS=${JOBS:-2}
caps=("$@")
[ ${#caps[@]} -eq 0 ] && caps=(avx2 scalar)
read -r -a extra <<<"${SIMD_CTEST_ARGS:-}"

npy_avx512="AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL"
npy_avx="AVX F16C FMA3 AVX2"
npy_sse4="SSE41 POPCNT SSE42"
no_avx="glibc.cpu.hwcaps=-AVX512F,-AVX512VL,-AVX2,-FMA,-AVX"

summary=()
failed=0
for cap in "${caps[@]}"; do
  # The environment of a machine whose best is CAP (numpy's names; numpy
  # 1.24 needs every AVX-512 group named: AVX512F alone leaves AVX512_SKX on).
  envs=(JOINTLIMITS_SIMD="$cap")
  case $cap in
    best | avx512 | avx3) ;;
    avx2) envs+=(NPY_DISABLE_CPU_FEATURES="$npy_avx512" OPENBLAS_CORETYPE=Haswell) ;;
    sse4) envs+=(NPY_DISABLE_CPU_FEATURES="$npy_avx512 $npy_avx" OPENBLAS_CORETYPE=Nehalem
                 GLIBC_TUNABLES="$no_avx") ;;
    ssse3 | scalar)
      envs+=(NPY_DISABLE_CPU_FEATURES="$npy_avx512 $npy_avx $npy_sse4 SSSE3"
             OPENBLAS_CORETYPE=Prescott GLIBC_TUNABLES="$no_avx") ;;
    *) echo "test-simd: unknown cap '$cap' (best, avx512, avx3, avx2, sse4, ssse3, scalar)" >&2
       exit 2 ;;
  esac
  printf '\n=== test-simd: %s: %s\n' "$(date +%T)" "${envs[*]}"
  t0=$SECONDS
  rc=0
  env "${envs[@]}" ctest --test-dir "$BUILD" -j "$JOBS" --output-on-failure \
    "${extra[@]}" || rc=$?
  took=$((SECONDS - t0))
  result=ok
  if [ "$rc" -ne 0 ]; then result="FAILED (ctest exit $rc)"; failed=1; fi
  summary+=("$(printf '%-8s %5ds  %s' "$cap" "$took" "$result")")
done
printf '\n=== test-simd: summary\n'
printf '  %s\n' "${summary[@]}"
exit $failed
