// The icount drivers' TARGET argument: the kernel forced onto one SIMD
// target by its name.
#ifndef JOINTLIMITS_BENCH_FORCE_TARGET_H_
#define JOINTLIMITS_BENCH_FORCE_TARGET_H_

#include <cstdint>
#include <cstdio>
#include <string>

#include "jointlimits/core/compiled_limit_set.h"

namespace jointlimits::bench {

/// Forces the kernel onto the target called `name` (a SimdTargetName:
/// "AVX2", "AVX3", ...), as ForceSimdTarget does; false, said on stderr,
/// when this machine does not run it.
inline bool ForceSimdTargetNamed(const std::string& name) {
  for (int64_t t : AvailableSimdTargets()) {
    if (name == SimdTargetName(t)) {
      ForceSimdTarget(t);
      return true;
    }
  }
  std::fprintf(stderr, "target %s is not available here\n", name.c_str());
  return false;
}

}  // namespace jointlimits::bench

#endif  // JOINTLIMITS_BENCH_FORCE_TARGET_H_
