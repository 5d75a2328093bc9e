// The speed rule's benchmark workload: a real 30-joint clip
// (data/mocap/006_02.bvh, 361 frames at 60 Hz) and limits fitted with speed
// limits to the other clips of its subject (006_01, 006_03), streamed in
// batches of 64 frames with the subject's history carried from batch to
// batch (clip30.cc). Used by jointlimits-bench (speed_bench.cc) and
// jointlimits-speed-icount (speed_icount.cc).
#ifndef JOINTLIMITS_BENCH_CLIP30_H_
#define JOINTLIMITS_BENCH_CLIP30_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/speed.h"

namespace jointlimits::bench {

struct Clip30 {
  static constexpr size_t kJoints = 30;
  static constexpr size_t kBatch = 64;  ///< frames per batch
  std::shared_ptr<const CompiledLimitSet> set;
  std::vector<float> rotations;  ///< frames x 30 x 4
  size_t frames = 0;
  int64_t frame_us = 0;
};

/// Fitted once, on first use (a few seconds); aborts when the clips are
/// missing.
const Clip30& Clip30Data();

/// One pass over the clip in batches of kBatch frames, with (`speed`) or
/// without the rule; the clock goes on from one pass to the next.
class Clip30Pass {
 public:
  explicit Clip30Pass(bool clamp);

  void Run(bool speed, bool count = false);
  /// Quaternions too fast in the last pass run with `count`.
  size_t too_fast() const { return too_fast_; }

 private:
  const bool clamp_;
  uint64_t clock_ = 0;
  size_t too_fast_ = 0;
  std::vector<uint8_t> status_;
  std::vector<float> clamped_, history_rot_;
  std::vector<uint8_t> history_status_;
  SpeedHistory history_;
  std::vector<int64_t> times_;
};

}  // namespace jointlimits::bench

#endif  // JOINTLIMITS_BENCH_CLIP30_H_
