// The speed rule's cost in jointlimits-bench: a real 30-joint clip
// (data/mocap/006_02.bvh, 361 frames at 60 Hz) checked against limits fitted
// with speed limits to the other clips of its subject (006_01, 006_03), in
// batches of 64 frames as a stream sends them (the subject's history carried
// from batch to batch, the clock going on from one pass over the clip to the
// next; bench/clip30.h). Each benchmark runs with and without the rule on
// the same data:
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
#include <cstdint>
#include <string>

#include "clip30.h"
#include "jointlimits/core/compiled_limit_set.h"

namespace jointlimits::bench {
namespace {

constexpr size_t kJ = Clip30::kJoints;

/// One pass as a benchmark runs it: its results kept from the optimizer.
class Pass {
 public:
  explicit Pass(bool clamp) : pass_(clamp) {}
  void Run(bool speed, bool count = false) {
    pass_.Run(speed, count);
    benchmark::ClobberMemory();
  }
  size_t too_fast() const { return pass_.too_fast(); }

 private:
  Clip30Pass pass_;
};

const Clip30& Data() { return Clip30Data(); }

void SetClipRate(benchmark::State& state) {
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(Data().frames * kJ));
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
  const double quats = static_cast<double>(Data().frames * kJ);
  with.Run(true, /*count=*/true);  // untimed
  state.counters["speed_over_base"] = best_with / best_without;
  state.counters["ns_per_quat_base"] = best_without * 1e9 / quats;
  state.counters["ns_per_quat_speed"] = best_with * 1e9 / quats;
  state.counters["too_fast_fraction"] =
      static_cast<double>(with.too_fast()) / quats;
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(2 * quats));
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
