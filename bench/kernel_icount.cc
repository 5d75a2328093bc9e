// jointlimits-kernel-icount: evaluates 3 x 65,536 quaternions of one
// benchmark workload with one instruction set, so that bench/kernel_icount.sh
// can count the kernel's instructions per quaternion under callgrind
// (valgrind runs AVX2, not AVX-512). Not a benchmark: it prints the
// workload, mode, target and violating frames, nothing timed.
//
//   jointlimits-kernel-icount WORKLOAD MODE [TARGET]
//   WORKLOAD: poly8 | poly64 | ellipse (random rotations, one joint,
//   bench/sample_limits.h) | frame30 (30 joints) | frame1 (the same, one
//   frame per call) | motion (the data/mocap clips,
//   bench/motion_workload.h) | one (poly8, one quaternion per call);
//   MODE: check | clamp; TARGET: a name from SimdTargetName (default AVX2).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "force_target.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "motion_workload.h"
#include "sample_limits.h"

namespace jl = jointlimits;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SHAPE MODE [TARGET]\n", argv[0]);
    return 2;
  }
  const std::string shape = argv[1], mode = argv[2];
  const std::string target = argc > 3 ? argv[3] : "AVX2";
  if (!jl::bench::ForceSimdTargetNamed(target)) return 2;
  constexpr size_t kQuats = 1 << 16;
  std::shared_ptr<const jl::CompiledLimitSet> set;
  std::vector<float> in;
  if (shape == "frame30" || shape == "frame1") {
    set = *jl::CompiledLimitSet::Compile(jl::bench::Skeleton30());
  } else if (shape == "motion") {
    absl::StatusOr<jl::bench::MotionWorkload> w =
        jl::bench::LoadMotionWorkload(kQuats);
    if (!w.ok()) {
      std::fprintf(stderr, "%s\n", w.status().ToString().c_str());
      return 1;
    }
    set = *jl::CompiledLimitSet::Compile(w->limits);
    in.assign(w->rotations.begin(),
              w->rotations.begin() +
                  4 * kQuats / set->joint_count() * set->joint_count());
  } else if (shape == "poly8" || shape == "poly64" || shape == "ellipse" ||
             shape == "one") {
    set = jl::bench::CompileShape(shape == "one" ? "poly8" : shape);
  } else {
    std::fprintf(stderr, "unknown workload %s\n", shape.c_str());
    return 2;
  }
  if (in.empty()) in = jl::bench::RandomQuats(kQuats, 7);
  const size_t quats = in.size() / 4;
  std::vector<float> out(4 * quats);
  std::vector<uint8_t> st(quats);
  float* const clamped = mode == "clamp" ? out.data() : nullptr;
  const size_t frames = quats / set->joint_count();
  uint32_t violating = 0;
  for (int r = 0; r < 3; ++r) {
    if (shape == "one" || shape == "frame1") {
      const size_t J = set->joint_count();
      for (size_t i = 0; i + J <= quats; i += J) {
        violating +=
            set->Evaluate({in.data() + 4 * i, 1, jl::Projection::kRadial},
                          {st.data() + i, nullptr, nullptr,
                           clamped ? clamped + 4 * i : nullptr});
      }
    } else {
      violating += set->Evaluate({in.data(), frames, jl::Projection::kRadial},
                                 {st.data(), nullptr, nullptr, clamped});
    }
  }
  std::printf("%s %s %s: %zu quaternions, %u violating frames\n", shape.c_str(),
              mode.c_str(), jl::ActiveSimdTarget(), frames * set->joint_count(),
              violating);
  return 0;
}
