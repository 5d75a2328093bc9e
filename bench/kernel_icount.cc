// jointlimits-kernel-icount: evaluates 3 x 65,536 random quaternions of one
// benchmark shape (bench/sample_limits.h) with one instruction set, so that
// bench/kernel_icount.sh can count the kernel's instructions per quaternion
// under callgrind (valgrind runs AVX2, not AVX-512). Not a benchmark: it
// prints the shape, mode, target and violating frames, nothing timed.
//
//   jointlimits-kernel-icount SHAPE MODE [TARGET]
//   SHAPE: poly8 | poly64 | ellipse | frame30; MODE: check | clamp;
//   TARGET: a name from SimdTargetName (default AVX2).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"
#include "sample_limits.h"

namespace jl = jointlimits;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SHAPE MODE [TARGET]\n", argv[0]);
    return 2;
  }
  const std::string shape = argv[1], mode = argv[2];
  const std::string target = argc > 3 ? argv[3] : "AVX2";
  bool found = false;
  for (int64_t t : jl::AvailableSimdTargets()) {
    if (target == jl::SimdTargetName(t)) jl::ForceSimdTarget(t), found = true;
  }
  if (!found) {
    std::fprintf(stderr, "target %s is not available here\n", target.c_str());
    return 2;
  }
  jl::LimitSetSpec spec;
  if (shape == "frame30") {
    spec = jl::bench::Skeleton30();
  } else if (shape == "poly8" || shape == "poly64" || shape == "ellipse") {
    spec.name = shape;
    spec.joints.push_back(jl::bench::Shape(shape));
  } else {
    std::fprintf(stderr, "unknown shape %s\n", shape.c_str());
    return 2;
  }
  const auto set = jl::CompiledLimitSet::Compile(spec);
  if (!set.ok()) return 1;
  constexpr size_t kQuats = 1 << 16;
  const std::vector<float> in = jl::bench::RandomQuats(kQuats, 7);
  std::vector<float> out(4 * kQuats);
  std::vector<uint8_t> st(kQuats);
  const size_t frames = kQuats / (*set)->joint_count();
  uint32_t violating = 0;
  for (int r = 0; r < 3; ++r) {
    violating += (*set)->Evaluate(
        {in.data(), frames, jl::Projection::kRadial},
        {st.data(), nullptr, nullptr, mode == "clamp" ? out.data() : nullptr});
  }
  std::printf("%s %s %s: %u violating frames\n", shape.c_str(), mode.c_str(),
              jl::ActiveSimdTarget(), violating);
  return 0;
}
