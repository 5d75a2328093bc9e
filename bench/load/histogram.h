// A log-linear latency histogram (HdrHistogram-like): values in nanoseconds,
// exact below 256 ns, then 128 buckets per power of two, so any recorded
// value is known to within 1/128 (< 0.8%). Fixed size, no allocation after
// construction; one per stream, merged at the end.
#ifndef JOINTLIMITS_BENCH_LOAD_HISTOGRAM_H_
#define JOINTLIMITS_BENCH_LOAD_HISTOGRAM_H_

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace jointlimits::load {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 7;  // 128 buckets per octave
  static constexpr uint64_t kHalf = 1u << kSubBits;
  static constexpr uint64_t kLinear = kHalf * 2;  // exact below this
  static constexpr int kBuckets =
      (64 - kSubBits) * static_cast<int>(kHalf) + static_cast<int>(kHalf);

  LatencyHistogram() : counts_(kBuckets, 0) {}

  static int Index(uint64_t v) {
    if (v < kLinear) return static_cast<int>(v);
    const int msb = 63 - std::countl_zero(v);
    const int shift = msb - kSubBits;
    return (shift + 1) * static_cast<int>(kHalf) +
           static_cast<int>(v >> shift) - static_cast<int>(kHalf);
  }
  /// The values [Low(i), High(i)) fall in bucket i.
  static uint64_t Low(int i) {
    if (static_cast<uint64_t>(i) < kLinear) return static_cast<uint64_t>(i);
    const int shift = i / static_cast<int>(kHalf) - 1;
    const uint64_t m =
        static_cast<uint64_t>(i % static_cast<int>(kHalf)) + kHalf;
    return m << shift;
  }
  static uint64_t High(int i) {
    if (static_cast<uint64_t>(i) < kLinear) return static_cast<uint64_t>(i) + 1;
    const int shift = i / static_cast<int>(kHalf) - 1;
    const uint64_t m =
        static_cast<uint64_t>(i % static_cast<int>(kHalf)) + kHalf;
    return (m + 1) << shift;
  }

  void Record(uint64_t ns) {
    ++counts_[Index(ns)];
    ++count_;
    sum_ += static_cast<double>(ns);
    min_ = std::min(min_, ns);
    max_ = std::max(max_, ns);
  }

  void Merge(const LatencyHistogram& o) {
    for (int i = 0; i < kBuckets; ++i) counts_[i] += o.counts_[i];
    count_ += o.count_;
    sum_ += o.sum_;
    min_ = std::min(min_, o.min_);
    max_ = std::max(max_, o.max_);
  }

  uint64_t count() const { return count_; }
  uint64_t min() const { return count_ ? min_ : 0; }
  uint64_t max() const { return max_; }
  double mean() const {
    return count_ ? sum_ / static_cast<double>(count_) : 0.0;
  }

  /// The value at percentile p (0..100), in ns: the middle of the bucket
  /// holding the ceil(p/100 * count)-th smallest value, within [min, max].
  double Percentile(double p) const {
    if (count_ == 0) return 0.0;
    uint64_t rank = static_cast<uint64_t>(
        std::ceil(p / 100.0 * static_cast<double>(count_)));
    rank = std::clamp<uint64_t>(rank, 1, count_);
    uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += counts_[i];
      if (seen >= rank) {
        const double mid = 0.5 * static_cast<double>(Low(i) + High(i) - 1);
        return std::clamp(mid, static_cast<double>(min()),
                          static_cast<double>(max_));
      }
    }
    return static_cast<double>(max_);
  }

  /// Non-empty buckets as (low ns, high ns, count).
  template <typename F>
  void ForEachBucket(F&& f) const {
    for (int i = 0; i < kBuckets; ++i) {
      if (counts_[i]) f(Low(i), High(i), counts_[i]);
    }
  }

 private:
  std::vector<uint64_t> counts_;
  uint64_t count_ = 0;
  double sum_ = 0.0;
  uint64_t min_ = std::numeric_limits<uint64_t>::max();
  uint64_t max_ = 0;
};

}  // namespace jointlimits::load

#endif  // JOINTLIMITS_BENCH_LOAD_HISTOGRAM_H_
