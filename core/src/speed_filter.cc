// The speed rule's float32 filter, compiled by Highway for every x86-64
// target and dispatched at run time like the kernel.
//
/// One frame at a time: lanes hold joints, the quaternions deinterleaved
/// from (x, y, z, w) order. Per lane, six 2 x 2 determinants
/// p_i f_k - p_k f_i (a multiply and a fused multiply-subtract each), their
/// squares summed into w, the two squared norms, and one comparison: about 30
/// vector operations per Lanes joints, no division, no square root, no
/// trigonometry. The determinants are where the precision is: for a small
/// turn they are small and computed to a few ulps of |p| |f|, whereas
/// 1 - <p, f>^2 would lose everything to cancellation.
#include <cstring>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "speed_filter.cc"
// foreach_target.h first, then highway.h, then the rest (not sorted).
// clang-format off
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"
// clang-format on
#include "speed_filter.h"

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<float>;
using V = hn::Vec<D>;

/// The lowest and highest |p|^2 |f|^2 the float32 test is trusted with.
constexpr float kMinProduct = 1e-20f;
constexpr float kMaxProduct = 1e30f;

/// Tests Lanes joints from j0; appends the first `valid` lanes that pass.
HWY_INLINE size_t TestLanes(D d, const float* p, const float* f,
                            const float* lo, size_t j0, size_t valid,
                            uint16_t* out, size_t n) {
  V px, py, pz, pw, fx, fy, fz, fw;
  hn::LoadInterleaved4(d, p, px, py, pz, pw);
  hn::LoadInterleaved4(d, f, fx, fy, fz, fw);
  const V dxy = hn::MulSub(px, fy, hn::Mul(py, fx));
  const V dxz = hn::MulSub(px, fz, hn::Mul(pz, fx));
  const V dxw = hn::MulSub(px, fw, hn::Mul(pw, fx));
  const V dyz = hn::MulSub(py, fz, hn::Mul(pz, fy));
  const V dyw = hn::MulSub(py, fw, hn::Mul(pw, fy));
  const V dzw = hn::MulSub(pz, fw, hn::Mul(pw, fz));
  V w = hn::Mul(dxy, dxy);
  w = hn::MulAdd(dxz, dxz, w);
  w = hn::MulAdd(dxw, dxw, w);
  w = hn::MulAdd(dyz, dyz, w);
  w = hn::MulAdd(dyw, dyw, w);
  w = hn::MulAdd(dzw, dzw, w);
  V np = hn::Mul(px, px);
  np = hn::MulAdd(py, py, np);
  np = hn::MulAdd(pz, pz, np);
  np = hn::MulAdd(pw, pw, np);
  V nf = hn::Mul(fx, fx);
  nf = hn::MulAdd(fy, fy, nf);
  nf = hn::MulAdd(fz, fz, nf);
  nf = hn::MulAdd(fw, fw, nf);
  const V prod = hn::Mul(np, nf);
  const auto fast = hn::Gt(w, hn::Mul(hn::LoadU(d, lo), prod));
  // NaN fails both comparisons, so non-finite inputs land here too.
  const auto trusted = hn::And(hn::Ge(prod, hn::Set(d, kMinProduct)),
                               hn::Le(prod, hn::Set(d, kMaxProduct)));
  const auto pass = hn::Or(fast, hn::Not(trusted));
  if (HWY_LIKELY(hn::AllFalse(d, pass))) return n;
  uint8_t bits[HWY_MAX_BYTES / 8 + 8] = {};
  hn::StoreMaskBits(d, pass, bits);
  for (size_t l = 0; l < valid; ++l) {
    if ((bits[l >> 3] >> (l & 7)) & 1) out[n++] = static_cast<uint16_t>(j0 + l);
  }
  return n;
}

size_t SpeedCandidatesKernel(const float* prev, const float* cur,
                             const float* lo, size_t joint_count,
                             uint16_t* out) {
  const D d;
  const size_t N = hn::Lanes(d);
  size_t n = 0;
  size_t j = 0;
  for (; j + N <= joint_count; j += N) {
    n = TestLanes(d, prev + 4 * j, cur + 4 * j, lo + j, j, N, out, n);
  }
  if (j == joint_count) return n;
  // The tail through buffers padded with identities (w = 0: never passes).
  HWY_ALIGN float pbuf[4 * HWY_LANES(float)];
  HWY_ALIGN float fbuf[4 * HWY_LANES(float)];
  HWY_ALIGN float lbuf[HWY_LANES(float)];
  for (size_t l = 0; l < N; ++l) {
    pbuf[4 * l] = pbuf[4 * l + 1] = pbuf[4 * l + 2] = 0.0f;
    fbuf[4 * l] = fbuf[4 * l + 1] = fbuf[4 * l + 2] = 0.0f;
    pbuf[4 * l + 3] = fbuf[4 * l + 3] = 1.0f;
    lbuf[l] = 4.0f;
  }
  const size_t rem = joint_count - j;
  std::memcpy(pbuf, prev + 4 * j, rem * 4 * sizeof(float));
  std::memcpy(fbuf, cur + 4 * j, rem * 4 * sizeof(float));
  std::memcpy(lbuf, lo + j, rem * sizeof(float));
  return TestLanes(d, pbuf, fbuf, lbuf, j, rem, out, n);
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace jointlimits::internal {

HWY_EXPORT(SpeedCandidatesKernel);

size_t SpeedCandidates(const float* prev, const float* cur, const float* lo,
                       size_t joint_count, uint16_t* out) {
  return HWY_DYNAMIC_DISPATCH(SpeedCandidatesKernel)(prev, cur, lo, joint_count,
                                                     out);
}

}  // namespace jointlimits::internal
#endif  // HWY_ONCE
