// jointlimits-speed-icount: the speed rule's cost in instructions, for
// bench/speed_icount.sh to count under callgrind (deterministic, unlike
// timings on a shared machine; valgrind runs AVX2, not AVX-512): the clip30
// workload (bench/clip30.h) passed through Evaluate PASSES times with or
// without the rule, after an uncounted fit and warm-up pass. Not a
// benchmark: it prints the quaternions evaluated, nothing timed.
//
//   jointlimits-speed-icount MODE SPEED [TARGET]
//   MODE: check | clamp; SPEED: 0 | 1; TARGET: a name from SimdTargetName
//   (default AVX2).
#include <cstdio>
#include <string>

#include "clip30.h"
#include "force_target.h"
#include "jointlimits/core/compiled_limit_set.h"

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#endif
#endif
#ifndef CALLGRIND_START_INSTRUMENTATION
#define CALLGRIND_START_INSTRUMENTATION
#define CALLGRIND_STOP_INSTRUMENTATION
#endif

namespace jl = jointlimits;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s check|clamp 0|1 [TARGET]\n", argv[0]);
    return 2;
  }
  const std::string mode = argv[1];
  const bool speed = std::string(argv[2]) == "1";
  const std::string target = argc > 3 ? argv[3] : "AVX2";
  if (!jl::bench::ForceSimdTargetNamed(target)) return 2;
  constexpr int kPasses = 4;
  const jl::bench::Clip30& d = jl::bench::Clip30Data();
  jl::bench::Clip30Pass pass(mode == "clamp");
  pass.Run(speed);  // warm-up: the thresholds' cache, first-use paths
  CALLGRIND_START_INSTRUMENTATION;
  for (int p = 0; p < kPasses; ++p) pass.Run(speed);
  CALLGRIND_STOP_INSTRUMENTATION;
  std::printf("clip30 %s speed=%d %s: %zu quaternions\n", mode.c_str(),
              speed ? 1 : 0, jl::ActiveSimdTarget(),
              kPasses * d.frames * jl::bench::Clip30::kJoints);
  return 0;
}
