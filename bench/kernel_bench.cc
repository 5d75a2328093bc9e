// jointlimits-bench: the core's throughput, each figure as a ratio of memcpy
// over the same bytes measured in the same run, for the best SIMD target the
// machine has and, where that is AVX-512, for AVX2 forced as well.
//
// Benchmarks (workload, then SIMD target):
//   BM_Memcpy/W            memcpy of the workload's quaternions
//   BM_Reference/W         the double-precision reference, per quaternion
//   BM_PaperTable/W        the paper's 360-bin table, clamp (scalar)
//   BM_ExactCheck/W/T      the exact kernel, status only
//   BM_ExactClamp/W/T      the exact kernel, status and clamped rotation
//   BM_ExactClampScalar/W  the same, forced to the scalar path
//   BM_OnePerCall/W/T      clamp, one quaternion per Evaluate call (items:
//                          calls), as engines and IK solvers call it
//   BM_Frame30PerJoint/T   30-joint frames, a different limit per joint
//   BM_Frame30OneByOne/T   the same, one frame per call (the service's B=1)
// Workloads W: poly8, poly64, ellipse (one joint, 1M uniform random
// rotations, bench/sample_limits.h) and motion (the data/mocap clips with a
// limit set fitted to their walks, bench/motion_workload.h).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/reference/reference.h"
#include "motion_workload.h"
#include "paper_table.h"
#include "sample_limits.h"

namespace jointlimits::bench {
namespace {

constexpr size_t kQuats = 1 << 20;
constexpr const char* kShapes[] = {"poly8", "poly64", "ellipse"};

const std::vector<float>& Input() {
  static const std::vector<float> q = RandomQuats(kQuats, 2026);
  return q;
}

/// A batch to evaluate: its limits, rotations and frames.
struct Workload {
  std::shared_ptr<const CompiledLimitSet> set;
  const std::vector<float>* rotations = nullptr;
  size_t frames = 0;
  size_t quats() const { return frames * set->joint_count(); }
};

const MotionWorkload* Motion() {
  static const MotionWorkload* w = [] {
    absl::StatusOr<MotionWorkload> m = LoadMotionWorkload(kQuats);
    if (!m.ok()) {
      std::fprintf(stderr, "no real-motion benchmarks: %s\n",
                   m.status().ToString().c_str());
      return static_cast<MotionWorkload*>(nullptr);
    }
    return new MotionWorkload(*std::move(m));
  }();
  return w;
}

Workload GetWorkload(const std::string& name) {
  if (name == "motion") {
    static const auto set = *CompiledLimitSet::Compile(Motion()->limits);
    return {set, &Motion()->rotations, Motion()->frames};
  }
  return {CompileShape(name), &Input(), kQuats};
}

void SetRate(benchmark::State& state, size_t items_per_iter) {
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(items_per_iter));
}

/// Runs the benchmark on target `target` (0: the best), restoring it after.
class ScopedTarget {
 public:
  explicit ScopedTarget(int64_t target) { ForceSimdTarget(target); }
  ~ScopedTarget() { ForceSimdTarget(0); }
};

void BM_Memcpy(benchmark::State& state, const std::string& w) {
  const Workload wl = GetWorkload(w);
  const std::vector<float>& in = *wl.rotations;
  std::vector<float> out(4 * wl.quats());
  for (auto _ : state) {
    std::memcpy(out.data(), in.data(), out.size() * sizeof(float));
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  SetRate(state, wl.quats());
}

void BM_Reference(benchmark::State& state, const std::string& shape) {
  const JointLimitSpec j = Shape(shape);
  const std::vector<float>& in = Input();
  // 1/64 of the batch: the reference is slow; the rate is per quaternion.
  const size_t n = kQuats / 64;
  std::vector<float> out(4 * n);
  for (auto _ : state) {
    for (size_t i = 0; i < n; ++i) {
      const auto r = reference::Evaluate(
          j, {in[4 * i], in[4 * i + 1], in[4 * i + 2], in[4 * i + 3]},
          Projection::kRadial);
      for (int k = 0; k < 4; ++k) {
        out[4 * i + k] = static_cast<float>(r.clamped_xyzw[k]);
      }
    }
    benchmark::DoNotOptimize(out.data());
  }
  SetRate(state, n);
}

void BM_PaperTable(benchmark::State& state, const std::string& shape) {
  const PaperTable t = *PaperTable::Build(Shape(shape), 360);
  const std::vector<float>& in = Input();
  std::vector<float> out(in.size());
  std::vector<uint8_t> st(kQuats);
  for (auto _ : state) {
    t.Evaluate(in.data(), kQuats, st.data(), out.data());
    benchmark::DoNotOptimize(out.data());
  }
  SetRate(state, kQuats);
}

void RunExact(benchmark::State& state, const std::string& w, bool clamp,
              int64_t target, bool scalar) {
  const Workload wl = GetWorkload(w);
  const std::vector<float>& in = *wl.rotations;
  std::vector<float> out(4 * wl.quats());
  std::vector<uint8_t> st(wl.quats());
  ScopedTarget t(target);
  if (scalar) SetSimdMode(SimdMode::kScalar);
  uint32_t violating = 0;
  for (auto _ : state) {
    violating = wl.set->Evaluate(
        {in.data(), wl.frames, Projection::kRadial},
        {st.data(), nullptr, nullptr, clamp ? out.data() : nullptr});
    benchmark::DoNotOptimize(st.data());
    benchmark::DoNotOptimize(out.data());
  }
  size_t outside = 0;
  for (uint8_t s : st) outside += (s & kStatusOutside) != 0;
  state.counters["outside"] =
      static_cast<double>(outside) / static_cast<double>(st.size());
  state.counters["violating_frames"] =
      static_cast<double>(violating) / static_cast<double>(wl.frames);
  state.SetLabel(ActiveSimdTarget());
  SetSimdMode(SimdMode::kBest);
  SetRate(state, wl.quats());
}

/// Clamp, one quaternion per call: the call's fixed cost.
void BM_OnePerCall(benchmark::State& state, const std::string& shape,
                   int64_t target) {
  const auto set = CompileShape(shape);
  const std::vector<float>& in = Input();
  constexpr size_t kCalls = 4096;
  std::vector<float> out(4 * kCalls);
  std::vector<uint8_t> st(kCalls);
  ScopedTarget t(target);
  for (auto _ : state) {
    for (size_t i = 0; i < kCalls; ++i) {
      set->Evaluate({in.data() + 4 * i, 1, Projection::kRadial},
                    {st.data() + i, nullptr, nullptr, out.data() + 4 * i});
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(ActiveSimdTarget());
  SetRate(state, kCalls);
}

/// 30-joint frames with a different limit per joint: the whole batch in one
/// call, or (`one_by_one`) one call per frame, as the service's B = 1, where
/// the lanes hold different joints (per-lane parameters).
void RunFrame30(benchmark::State& state, bool one_by_one, int64_t target) {
  const auto set = *CompiledLimitSet::Compile(Skeleton30());
  const size_t frames = kQuats / 30;
  const std::vector<float>& in = Input();
  std::vector<float> out(frames * 30 * 4);
  std::vector<uint8_t> st(frames * 30);
  ScopedTarget t(target);
  for (auto _ : state) {
    const size_t calls = one_by_one ? frames : 1,
                 per_call = one_by_one ? 1 : frames;
    for (size_t f = 0; f < calls; ++f) {
      set->Evaluate(
          {in.data() + 120 * f, per_call, Projection::kRadial},
          {st.data() + 30 * f, nullptr, nullptr, out.data() + 120 * f});
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(ActiveSimdTarget());
  SetRate(state, frames * 30);
}

/// The targets measured: the best, and AVX2 where the best is wider.
std::vector<std::pair<std::string, int64_t>> Targets() {
  std::vector<std::pair<std::string, int64_t>> t;
  const std::vector<int64_t> avail = AvailableSimdTargets();
  if (avail.empty()) return t;
  t.emplace_back(SimdTargetName(avail[0]), avail[0]);
  for (int64_t a : avail) {
    if (a != avail[0] && std::string(SimdTargetName(a)) == "AVX2") {
      t.emplace_back("AVX2", a);
    }
  }
  return t;
}

/// A benchmark's name split at '/': kind, workload (may be empty), target
/// (may be empty).
struct Name {
  std::string kind, workload, target;
};
Name Split(const std::string& full) {
  Name n;
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t k = 0; k <= full.size(); ++k) {
    if (k == full.size() || full[k] == '/') {
      parts.push_back(full.substr(start, k - start));
      start = k + 1;
    }
  }
  n.kind = parts[0];
  if (n.kind.rfind("BM_Frame30", 0) == 0) {
    if (parts.size() > 1) n.target = parts[1];
    return n;
  }
  if (parts.size() > 1) n.workload = parts[1];
  if (parts.size() > 2) n.target = parts[2];
  return n;
}

/// Prints, after the normal report, each benchmark's best rate (of its
/// repetitions) as a ratio of memcpy's for the same workload, then the
/// figures per target, and the boundary error of the paper's table.
template <typename Base>
class RatioReporter : public Base {
 public:
  using Base::Base;
  void ReportRuns(
      const std::vector<benchmark::BenchmarkReporter::Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type != benchmark::BenchmarkReporter::Run::RT_Iteration) {
        continue;
      }
      const auto it = r.counters.find("items_per_second");
      if (it == r.counters.end()) continue;
      std::string name = r.benchmark_name();
      const std::string suffix = "/real_time";
      if (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) ==
              0) {
        name.resize(name.size() - suffix.size());
      }
      if (!best_.count(name)) order_.push_back(name);
      best_[name] = std::max(best_[name], static_cast<double>(it->second));
      const auto out = r.counters.find("outside");
      if (out != r.counters.end()) {
        outside_[name.substr(0, name.rfind('/'))] =
            static_cast<double>(out->second);
      }
    }
    Base::ReportRuns(runs);
  }

  void Finalize() override {
    Base::Finalize();
    std::FILE* o = stderr;
    const auto rate = [&](const std::string& n) {
      return best_.count(n) ? best_[n] : 0.0;
    };
    std::fprintf(o, "\nbest of the repetitions\n%-36s %14s %10s\n", "benchmark",
                 "items/s", "x memcpy");
    for (const std::string& name : order_) {
      const Name n = Split(name);
      const double m = rate("BM_Memcpy/" + n.workload);
      char ratio[32] = "";
      if (m > 0 && n.kind != "BM_OnePerCall") {
        std::snprintf(ratio, sizeof ratio, "%.3f", best_[name] / m);
      }
      std::fprintf(o, "%-36s %14.4g %10s\n", name.c_str(), best_[name], ratio);
    }
    for (const auto& [tname, target] : Targets()) {
      std::fprintf(o, "\n%s:\n", tname.c_str());
      double worst_check = 1e300, worst_clamp = 1e300, worst_paper = 1e300;
      std::string wc, wl, wp;
      for (const char* s : kShapes) {
        const double m = rate(std::string("BM_Memcpy/") + s);
        const double ch = rate(
            std::string("BM_ExactCheck/").append(s).append("/").append(tname));
        const double cl = rate(
            std::string("BM_ExactClamp/").append(s).append("/").append(tname));
        const double pt = rate(std::string("BM_PaperTable/") + s);
        if (m <= 0 || ch <= 0 || cl <= 0) continue;
        if (ch / m < worst_check) worst_check = ch / m, wc = s;
        if (cl / m < worst_clamp) worst_clamp = cl / m, wl = s;
        if (pt > 0 && cl / pt < worst_paper) worst_paper = cl / pt, wp = s;
      }
      if (!wc.empty()) {
        std::fprintf(o, "  exact check, worst shape (%s): %.3fx memcpy\n",
                     wc.c_str(), worst_check);
        std::fprintf(o, "  exact clamp, worst shape (%s): %.3fx memcpy\n",
                     wl.c_str(), worst_clamp);
      }
      if (!wp.empty()) {
        std::fprintf(o, "  exact clamp / paper table, worst (%s): %.1fx\n",
                     wp.c_str(), worst_paper);
      }
      const double mm = rate("BM_Memcpy/motion");
      if (mm > 0) {
        std::fprintf(
            o,
            "  real motion (%zu joints, %.1f%% outside): check %.3fx, clamp "
            "%.3fx memcpy\n",
            Motion()->limits.joints.size(),
            100.0 * outside_["BM_ExactClamp/motion"],
            rate("BM_ExactCheck/motion/" + tname) / mm,
            rate("BM_ExactClamp/motion/" + tname) / mm);
      }
      const double f30 = rate("BM_Frame30PerJoint/" + tname);
      const double f30b = rate("BM_Frame30OneByOne/" + tname);
      if (f30 > 0) {
        std::fprintf(o,
                     "  30-joint frames, per-joint limits: %.2f ns per "
                     "quaternion (%.2fM frames/s)\n",
                     1e9 / f30, f30 / 30 / 1e6);
      }
      if (f30b > 0) {
        std::fprintf(o,
                     "  30-joint frames, one frame per call: %.2f ns per "
                     "quaternion\n",
                     1e9 / f30b);
      }
      for (const char* s : kShapes) {
        const double c = rate(
            std::string("BM_OnePerCall/").append(s).append("/").append(tname));
        if (c > 0) {
          std::fprintf(o, "  one quaternion per call (%s, clamp): %.1f ns\n", s,
                       1e9 / c);
        }
      }
    }
    std::fprintf(o, "\n");
    for (const char* shape : kShapes) {
      for (int bins : {360, 4096}) {
        const PaperTable t = *PaperTable::Build(Shape(shape), bins);
        std::fprintf(o, "paper table boundary error, %s, %d bins: %.4g deg\n",
                     shape, bins, t.MaxBoundaryErrorDeg(100000));
      }
    }
  }

 private:
  std::vector<std::string> order_;
  std::map<std::string, double> best_, outside_;
};

void RegisterAll() {
  const auto reg = [](const std::string& name, auto fn) {
    benchmark::RegisterBenchmark(name.c_str(), fn)->UseRealTime();
  };
  std::vector<std::string> workloads(std::begin(kShapes), std::end(kShapes));
  if (Motion() != nullptr) workloads.push_back("motion");
  for (const std::string& w : workloads) {
    const bool uniform = w != "motion";
    reg("BM_Memcpy/" + w, [w](benchmark::State& s) { BM_Memcpy(s, w); });
    if (uniform) {
      reg("BM_Reference/" + w,
          [w](benchmark::State& s) { BM_Reference(s, w); });
      reg("BM_PaperTable/" + w,
          [w](benchmark::State& s) { BM_PaperTable(s, w); });
    }
    for (const auto& [tname, t] : Targets()) {
      const int64_t target = t;
      reg(std::string("BM_ExactCheck/").append(w).append("/").append(tname),
          [w, target](benchmark::State& s) {
            RunExact(s, w, false, target, false);
          });
      reg(std::string("BM_ExactClamp/").append(w).append("/").append(tname),
          [w, target](benchmark::State& s) {
            RunExact(s, w, true, target, false);
          });
    }
    if (uniform) {
      reg("BM_ExactClampScalar/" + w,
          [w](benchmark::State& s) { RunExact(s, w, true, 0, true); });
    }
  }
  for (const auto& [tname, t] : Targets()) {
    const int64_t target = t;
    for (const char* shape : kShapes) {
      const std::string sh = shape;
      reg(std::string("BM_OnePerCall/").append(sh).append("/").append(tname),
          [sh, target](benchmark::State& s) { BM_OnePerCall(s, sh, target); });
    }
    reg("BM_Frame30PerJoint/" + tname,
        [target](benchmark::State& s) { RunFrame30(s, false, target); });
    reg("BM_Frame30OneByOne/" + tname,
        [target](benchmark::State& s) { RunFrame30(s, true, target); });
  }
}

}  // namespace
}  // namespace jointlimits::bench

int main(int argc, char** argv) {
  using jointlimits::bench::RatioReporter;
  using jointlimits::bench::RegisterAll;
  RegisterAll();
  // Before Initialize, which removes the flags it knows from argv.
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strstr(argv[i], "--benchmark_format=json")) json = true;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (json) {
    RatioReporter<benchmark::JSONReporter> r;
    benchmark::RunSpecifiedBenchmarks(&r);
  } else {
    RatioReporter<benchmark::ConsoleReporter> r;
    benchmark::RunSpecifiedBenchmarks(&r);
  }
  benchmark::Shutdown();
  return 0;
}
