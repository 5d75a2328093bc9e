// The speed rule's cost in jointlimits-bench: a real 30-joint clip
// (data/mocap/006_02.bvh, 361 frames at 60 Hz) checked against limits fitted
// with speed limits to the other clips of its subject (006_01, 006_03), in
// batches of 64 frames as a stream sends them (the subject's history carried
// from batch to batch, the clock going on from one pass over the clip to the
// next). Each benchmark runs with and without the rule on the same data:
//
//   BM_Clip30/Check, BM_Clip30/CheckSpeed  the check, without / with the rule
//   BM_Clip30/Clamp, BM_Clip30/ClampSpeed  the clamp, without / with it
//   BM_Clip30SpeedOverhead/check|clamp     both variants interleaved pass by
//                                          pass (the fairest ratio on a busy
//                                          machine): counter speed_over_base
//
// Figures are quaternions per second (items_per_second); the counter is the
// time with the rule over the time without it, best pass against best pass.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/speed.h"
#include "jointlimits/fit/fit.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::bench {
namespace {

/// The body's main joints: spine, neck, head, jaw, arms, hands and the first
/// finger bones, legs and feet.
const char* const kJoints[] = {
    "CC_Base_Pelvis",     "CC_Base_Waist",       "CC_Base_Spine01",
    "CC_Base_Spine02",    "CC_Base_NeckTwist01", "CC_Base_NeckTwist02",
    "CC_Base_Head",       "CC_Base_JawRoot",     "CC_Base_L_Clavicle",
    "CC_Base_L_Upperarm", "CC_Base_L_Forearm",   "CC_Base_L_Hand",
    "CC_Base_L_Thumb1",   "CC_Base_L_Index1",    "CC_Base_L_Mid1",
    "CC_Base_R_Clavicle", "CC_Base_R_Upperarm",  "CC_Base_R_Forearm",
    "CC_Base_R_Hand",     "CC_Base_R_Thumb1",    "CC_Base_R_Index1",
    "CC_Base_R_Mid1",     "CC_Base_L_Thigh",     "CC_Base_L_Calf",
    "CC_Base_L_Foot",     "CC_Base_L_ToeBase",   "CC_Base_R_Thigh",
    "CC_Base_R_Calf",     "CC_Base_R_Foot",      "CC_Base_R_ToeBase"};
constexpr size_t kJ = sizeof(kJoints) / sizeof(kJoints[0]);
constexpr size_t kBatch = 64;

std::string DataDir() {
  const char* env = std::getenv("JOINTLIMITS_SOURCE_DIR");
  return std::string(env != nullptr ? env : JOINTLIMITS_BENCH_SOURCE_DIR) +
         "/data/mocap/";
}

struct Clip30 {
  std::shared_ptr<const CompiledLimitSet> set;
  std::vector<float> rotations;  // frames x 30 x 4
  size_t frames = 0;
  int64_t frame_us = 0;
};

/// Fitted once, on first use (a few seconds).
const Clip30& Data() {
  static const Clip30* data = [] {
    std::vector<motion::BvhClip> train;
    for (const char* name : {"006_01.bvh", "006_03.bvh"}) {
      auto clip = motion::ReadBvhFile(DataDir() + name);
      if (!clip.ok()) std::abort();
      train.push_back(*std::move(clip));
    }
    fit::FitOptions options;
    options.name = "clip30";
    options.joints.assign(std::begin(kJoints), std::end(kJoints));
    options.speed = true;
    auto fitted = fit::FitLimitSet(train, options);
    if (!fitted.ok()) std::abort();
    auto* d = new Clip30();
    d->set = *CompiledLimitSet::Compile(fitted->limit_set);
    auto clip = motion::ReadBvhFile(DataDir() + "006_02.bvh");
    if (!clip.ok()) std::abort();
    d->rotations =
        motion::RotationsForJoints(*clip, options.joints, /*absent=*/nullptr);
    d->frames = clip->frame_count;
    d->frame_us = std::llround(clip->frame_time_s * 1e6);
    return d;
  }();
  return *data;
}

/// One pass over the clip in batches of kBatch frames, with (`speed`) or
/// without the rule; `clock` counts the frames sent so far.
class Pass {
 public:
  explicit Pass(bool clamp) : clamp_(clamp) {
    status_.resize(kBatch * kJ);
    clamped_.resize(kBatch * kJ * 4);
    history_rot_.resize(4 * kJ);
    history_status_.resize(kJ);
    history_ = {history_rot_.data(), history_status_.data()};
    times_.resize(kBatch);
  }

  /// Quaternions too fast in the last pass.
  size_t too_fast() const { return too_fast_; }

  void Run(bool speed, bool count = false) {
    const Clip30& d = Data();
    too_fast_ = 0;
    for (size_t f0 = 0; f0 < d.frames; f0 += kBatch) {
      const size_t n = std::min(kBatch, d.frames - f0);
      for (size_t f = 0; f < n; ++f) times_[f] = int64_t(clock_++) * d.frame_us;
      SpeedInput sp{times_.data(), &history_};
      EvalInput in{d.rotations.data() + 4 * kJ * f0, n, Projection::kRadial,
                   speed ? &sp : nullptr};
      EvalOutput out{status_.data()};
      if (clamp_) out.clamped = clamped_.data();
      benchmark::DoNotOptimize(d.set->Evaluate(in, out));
      for (size_t i = 0; count && i < n * kJ; ++i) {
        too_fast_ += (status_[i] & kStatusTooFast) != 0;
      }
    }
    benchmark::ClobberMemory();
  }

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

void SetClipRate(benchmark::State& state) {
  state.SetItemsProcessed(int64_t(state.iterations()) *
                          int64_t(Data().frames * kJ));
  state.SetLabel(ActiveSimdTarget());
}

void BM_Clip30(benchmark::State& state, bool clamp, bool speed) {
  Data();  // the fit, before the timing
  Pass pass(clamp);
  for (auto _ : state) pass.Run(speed);
  SetClipRate(state);
}

void BM_Clip30SpeedOverhead(benchmark::State& state, bool clamp) {
  Data();
  Pass with(clamp), without(clamp);
  double best_with = 1e30, best_without = 1e30;
  using Clock = std::chrono::steady_clock;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    without.Run(false);
    const auto t1 = Clock::now();
    with.Run(true);
    const auto t2 = Clock::now();
    best_without =
        std::min(best_without, std::chrono::duration<double>(t1 - t0).count());
    best_with =
        std::min(best_with, std::chrono::duration<double>(t2 - t1).count());
  }
  const double quats = double(Data().frames * kJ);
  with.Run(true, /*count=*/true);  // untimed
  state.counters["speed_over_base"] = best_with / best_without;
  state.counters["ns_per_quat_base"] = best_without * 1e9 / quats;
  state.counters["ns_per_quat_speed"] = best_with * 1e9 / quats;
  state.counters["too_fast_fraction"] = double(with.too_fast()) / quats;
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(2 * quats));
  state.SetLabel(ActiveSimdTarget());
}

BENCHMARK_CAPTURE(BM_Clip30, Check, false, false)
    ->Name("BM_Clip30Check")
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Clip30, CheckSpeed, false, true)
    ->Name("BM_Clip30CheckSpeed")
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Clip30, Clamp, true, false)
    ->Name("BM_Clip30Clamp")
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Clip30, ClampSpeed, true, true)
    ->Name("BM_Clip30ClampSpeed")
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Clip30SpeedOverhead, check, false)->UseRealTime();
BENCHMARK_CAPTURE(BM_Clip30SpeedOverhead, clamp, true)->UseRealTime();

}  // namespace
}  // namespace jointlimits::bench
