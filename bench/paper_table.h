// The paper's lookup table, as written: the baseline the benchmark measures
// the exact path against (not part of the product's library).
#ifndef JOINTLIMITS_BENCH_PAPER_TABLE_H_
#define JOINTLIMITS_BENCH_PAPER_TABLE_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits::bench {

/// f(alpha), the polar angle in degrees at which the half-meridian at azimuth
/// `alpha_deg` meets the swing boundary, in double precision (180 for none).
/// Polygon: the meridian plane cut with the great circle of the edge whose
/// azimuth sector holds alpha. Ellipse: a b / sqrt((b cos)^2 + (a sin)^2).
double ExactBoundaryPolarDeg(const SwingLimit& swing, double alpha_deg);

/// Liu & Prakash, section 3.3: g(phi) = cos f(phi - 90 deg) sampled at `bins`
/// equal steps of the swing axis angle phi, linearly interpolated (Fig. 4);
/// a rotation is valid when k = a . a' >= g(phi), and clamped by setting
/// k = g(phi) (step 4). Scalar float32 with atan2 per quaternion, as the paper
/// does it; the twist range is checked with t = 2 atan2(z, w). Frames P and C
/// are ignored (the baseline is for joints with identity frames).
class PaperTable {
 public:
  static absl::StatusOr<PaperTable> Build(const JointLimitSpec& joint,
                                          int bins);

  /// Status bits as in evaluate.h (swing, twist); `clamped` may be null.
  void Evaluate(const float* in, size_t count, uint8_t* status,
                float* clamped) const;

  /// The boundary polar angle the table implies at azimuth alpha, degrees.
  double BoundaryPolarDeg(double alpha_deg) const;

  /// max over `samples` azimuths of |table boundary - exact boundary|, deg.
  double MaxBoundaryErrorDeg(int samples) const;

  int bins() const { return static_cast<int>(g_.size()) - 1; }

 private:
  SwingLimit swing_;
  std::vector<float> g_;  // bins + 1 entries, g_[bins] == g_[0]
  bool has_twist_ = false;
  float twist_min_rad_ = 0, twist_max_rad_ = 0;
};

}  // namespace jointlimits::bench

#endif  // JOINTLIMITS_BENCH_PAPER_TABLE_H_
