// jointlimits-bench: the core's throughput, each figure as a ratio of memcpy
// over the same bytes measured in the same run.
//
// Benchmarks (the limit shape is the argument label): BM_Memcpy, BM_Reference
// (double-precision reference, per quaternion), BM_PaperTable (the paper's
// 360-bin table, clamp), BM_ExactCheck and BM_ExactClamp (the SIMD exact
// path), BM_ExactClampScalar (the same kernel forced to the scalar target),
// and BM_Frame30PerJoint (30-joint frames, a different limit per joint).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/reference/reference.h"
#include "paper_table.h"
#include "sample_limits.h"

namespace jointlimits::bench {
namespace {

constexpr size_t kQuats = 1 << 20;

const std::vector<float>& Input() {
  static const std::vector<float> q = RandomQuats(kQuats, 2026);
  return q;
}

std::shared_ptr<const CompiledLimitSet> CompileShape(const std::string& shape) {
  LimitSetSpec s;
  s.name = shape;
  s.joints.push_back(Shape(shape));
  return *CompiledLimitSet::Compile(s);
}

void SetRate(benchmark::State& state, size_t quats_per_iter) {
  state.SetItemsProcessed(int64_t(state.iterations()) *
                          int64_t(quats_per_iter));
  state.SetBytesProcessed(int64_t(state.iterations()) *
                          int64_t(quats_per_iter) * 16);
}

void BM_Memcpy(benchmark::State& state, std::string shape) {
  const std::vector<float>& in = Input();
  std::vector<float> out(in.size());
  for (auto _ : state) {
    std::memcpy(out.data(), in.data(), in.size() * sizeof(float));
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  SetRate(state, kQuats);
}

void BM_Reference(benchmark::State& state, std::string shape) {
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
      for (int k = 0; k < 4; ++k) out[4 * i + k] = float(r.clamped_xyzw[k]);
    }
    benchmark::DoNotOptimize(out.data());
  }
  SetRate(state, n);
}

void BM_PaperTable(benchmark::State& state, std::string shape) {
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

void RunExact(benchmark::State& state, const std::string& shape, bool clamp,
              SimdMode mode) {
  const auto set = CompileShape(shape);
  const std::vector<float>& in = Input();
  std::vector<float> out(in.size());
  std::vector<uint8_t> st(kQuats);
  SetSimdMode(mode);
  for (auto _ : state) {
    set->Evaluate({in.data(), kQuats, Projection::kRadial},
                  {st.data(), nullptr, nullptr, clamp ? out.data() : nullptr});
    benchmark::DoNotOptimize(st.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(ActiveSimdTarget());
  SetSimdMode(SimdMode::kBest);
  SetRate(state, kQuats);
}

void BM_ExactCheck(benchmark::State& state, std::string shape) {
  RunExact(state, shape, false, SimdMode::kBest);
}
void BM_ExactClamp(benchmark::State& state, std::string shape) {
  RunExact(state, shape, true, SimdMode::kBest);
}
void BM_ExactClampScalar(benchmark::State& state, std::string shape) {
  RunExact(state, shape, true, SimdMode::kScalar);
}

/// 30-joint frames with a different limit per joint: the whole batch in one
/// call, or (`one_by_one`) one call per frame, as the service's B = 1, where
/// the lanes hold different joints (per-lane parameters).
void RunFrame30(benchmark::State& state, bool one_by_one) {
  const auto set = *CompiledLimitSet::Compile(Skeleton30());
  const size_t frames = kQuats / 30;
  const std::vector<float>& in = Input();
  std::vector<float> out(frames * 30 * 4);
  std::vector<uint8_t> st(frames * 30);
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

void BM_Frame30PerJoint(benchmark::State& state) { RunFrame30(state, false); }
void BM_Frame30OneByOne(benchmark::State& state) { RunFrame30(state, true); }

/// Prints, after the normal report, each benchmark's quaternions per second
/// as a ratio of memcpy's for the same shape, and the boundary error of the
/// paper's table at 360 and 4096 bins.
template <typename Base>
class RatioReporter : public Base {
 public:
  using Base::Base;
  void ReportRuns(
      const std::vector<benchmark::BenchmarkReporter::Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type != benchmark::BenchmarkReporter::Run::RT_Iteration)
        continue;
      const auto it = r.counters.find("items_per_second");
      if (it != r.counters.end()) {
        // Without the "/real_time" suffix: the names looked up below.
        std::string name = r.benchmark_name();
        const std::string suffix = "/real_time";
        if (name.size() > suffix.size() &&
            name.compare(name.size() - suffix.size(), suffix.size(), suffix) ==
                0) {
          name.resize(name.size() - suffix.size());
        }
        rates_.emplace_back(name, double(it->second));
      }
    }
    Base::ReportRuns(runs);
  }
  void Finalize() override {
    Base::Finalize();
    std::map<std::string, double> memcpy_rate;
    for (const auto& [name, rate] : rates_) {
      if (name.rfind("BM_Memcpy/", 0) == 0) memcpy_rate[name.substr(10)] = rate;
    }
    std::FILE* o = stderr;
    std::fprintf(o, "\n%-34s %14s %10s\n", "benchmark", "quats/s", "x memcpy");
    double fallback = memcpy_rate.empty() ? 0.0 : memcpy_rate.begin()->second;
    std::map<std::string, double> by_name(rates_.begin(), rates_.end());
    for (const auto& [name, rate] : rates_) {
      const auto slash = name.find('/');
      const std::string shape =
          slash == std::string::npos ? "" : name.substr(slash + 1);
      const double m = memcpy_rate.count(shape) ? memcpy_rate[shape] : fallback;
      std::fprintf(o, "%-34s %14.4g %10.3f\n", name.c_str(), rate,
                   m > 0 ? rate / m : 0.0);
    }
    for (const char* shape : {"poly8", "poly64", "ellipse"}) {
      const std::string s(shape);
      auto get = [&](const std::string& n) {
        return by_name.count(n) ? by_name[n] : 0.0;
      };
      const double paper = get("BM_PaperTable/" + s),
                   clamp = get("BM_ExactClamp/" + s);
      if (paper > 0)
        std::fprintf(o, "exact clamp / paper table (%s): %.2fx\n", shape,
                     clamp / paper);
    }
    if (by_name.count("BM_Frame30PerJoint")) {
      std::fprintf(
          o, "30-joint frames, per-joint limits: %.2f ns per quaternion\n",
          1e9 / by_name["BM_Frame30PerJoint"]);
    }
    if (by_name.count("BM_Frame30OneByOne")) {
      std::fprintf(o, "30-joint frames one call each: %.2f ns per quaternion\n",
                   1e9 / by_name["BM_Frame30OneByOne"]);
    }
    for (const char* shape : {"poly8", "poly64", "ellipse"}) {
      for (int bins : {360, 4096}) {
        const PaperTable t = *PaperTable::Build(Shape(shape), bins);
        std::fprintf(o, "paper table boundary error, %s, %d bins: %.4g deg\n",
                     shape, bins, t.MaxBoundaryErrorDeg(100000));
      }
    }
  }

 private:
  std::vector<std::pair<std::string, double>> rates_;
};

}  // namespace
}  // namespace jointlimits::bench

int main(int argc, char** argv) {
  using namespace jointlimits::bench;
  for (const char* shape : {"poly8", "poly64", "ellipse"}) {
    const std::string s(shape);
    benchmark::RegisterBenchmark(("BM_Memcpy/" + s).c_str(), BM_Memcpy, s)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("BM_Reference/" + s).c_str(), BM_Reference, s)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("BM_PaperTable/" + s).c_str(), BM_PaperTable,
                                 s)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("BM_ExactCheck/" + s).c_str(), BM_ExactCheck,
                                 s)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("BM_ExactClamp/" + s).c_str(), BM_ExactClamp,
                                 s)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("BM_ExactClampScalar/" + s).c_str(),
                                 BM_ExactClampScalar, s)
        ->UseRealTime();
  }
  benchmark::RegisterBenchmark("BM_Frame30PerJoint", BM_Frame30PerJoint)
      ->UseRealTime();
  benchmark::RegisterBenchmark("BM_Frame30OneByOne", BM_Frame30OneByOne)
      ->UseRealTime();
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
