// The speed rule's float32 filter, compiled by Highway for every x86-64
// target and dispatched at run time like the kernel.
//
/// A frame's joints are taken N at a time (N = Lanes), their components
/// split from (x, y, z, w) order by a 4 x 4 transpose inside each 128-bit
/// block (eight shuffles per N quaternions, half of a full deinterleave on
/// AVX-512; it permutes the quaternions among the lanes, and their
/// thresholds are permuted alike), and each frame's transposed groups are
/// kept for the next frame's test, so a batch is transposed once. Per lane:
/// six 2 x 2 determinants p_i f_k - p_k f_i (a multiply and a fused
/// multiply-subtract each), their squares summed into w, and w > lo with
/// lo = sin^2(theta_max / 2) less a margin over the float32 rounding and the
/// norms' leeway (speed_rule.cc), so that no turn above theta_max is
/// missed; the few that pass are decided in double precision. That float32
/// bound holds for norms near 1: a non-unit input (kStatusRenormalized) is the
/// caller's to decide exactly, and a non-finite one (whose test is false) gets
/// no verdict anyway. No division, square root or trigonometry.
#include <cstring>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "speed_filter.cc"
// foreach_target.h first, then highway.h, then the rest (not sorted).
// clang-format off
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"
// clang-format on
#include "jointlimits/core/limit_spec.h"
#include "speed_filter.h"

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<float>;
using V = hn::Vec<D>;

#if HWY_TARGET == HWY_SCALAR
constexpr bool kBlocks = false;  // one lane: no 128-bit block to transpose
#else
constexpr bool kBlocks = true;
#endif

/// The four components of the N quaternions at q (N = Lanes): with
/// kBlocks, by a 4 x 4 transpose inside each 128-bit block (eight
/// shuffles, where a full deinterleave takes sixteen on AVX-512), which
/// leaves lane 4b + k holding quaternion k N/4 + b; else in order.
HWY_INLINE void Load4(D d, const float* HWY_RESTRICT q, V& x, V& y, V& z,
                      V& w) {
#if HWY_TARGET != HWY_SCALAR
  const size_t N = hn::Lanes(d);
  const V v0 = hn::LoadU(d, q), v1 = hn::LoadU(d, q + N);
  const V v2 = hn::LoadU(d, q + 2 * N), v3 = hn::LoadU(d, q + 3 * N);
  const hn::Repartition<double, D> dd;
  const auto t0 = hn::BitCast(dd, hn::InterleaveLower(d, v0, v1));
  const auto t1 = hn::BitCast(dd, hn::InterleaveLower(d, v2, v3));
  const auto t2 = hn::BitCast(dd, hn::InterleaveUpper(d, v0, v1));
  const auto t3 = hn::BitCast(dd, hn::InterleaveUpper(d, v2, v3));
  x = hn::BitCast(d, hn::InterleaveLower(dd, t0, t1));
  y = hn::BitCast(d, hn::InterleaveUpper(dd, t0, t1));
  z = hn::BitCast(d, hn::InterleaveLower(dd, t2, t3));
  w = hn::BitCast(d, hn::InterleaveUpper(dd, t2, t3));
#else
  hn::LoadInterleaved4(d, q, x, y, z, w);
#endif
}

/// The lane Load4 puts quaternion `i` (of N) in, and the quaternion in
/// lane `l`.
HWY_INLINE size_t LaneOf(size_t i, size_t N) {
  if constexpr (kBlocks) {
    const size_t blocks = N / 4;
    return 4 * (i % blocks) + i / blocks;
  } else {
    return i;
  }
}
HWY_INLINE size_t QuatOf(size_t l, size_t N) {
  if constexpr (kBlocks) {
    return (l % 4) * (N / 4) + l / 4;
  } else {
    return l;
  }
}

using M = hn::Mask<D>;

/// Load4 of the N quaternions at q, of which only `avail` may be read (the
/// rest padded with identities).
HWY_INLINE void LoadGroup(D d, const float* q, size_t avail, V& x, V& y, V& z,
                          V& w) {
  const size_t N = hn::Lanes(d);
  if (HWY_LIKELY(avail >= N)) {
    Load4(d, q, x, y, z, w);
    return;
  }
  HWY_ALIGN float buf[4 * HWY_LANES(float)];
  for (size_t l = 0; l < N; ++l) {
    buf[4 * l] = buf[4 * l + 1] = buf[4 * l + 2] = 0.0f;
    buf[4 * l + 3] = 1.0f;
  }
  std::memcpy(buf, q, avail * 4 * sizeof(float));
  Load4(d, buf, x, y, z, w);
}

/// The lanes whose turn from p to f may exceed their threshold (lo, in lane
/// order): w > lo with w = sum_{i<k} (p_i f_k - p_k f_i)^2 =
/// |p|^2 |f|^2 - <p, f>^2 (Lagrange's identity), whose six 2 x 2
/// determinants keep their precision for small turns where <p, f>^2 against
/// |p|^2 |f|^2 would cancel. (The norms are within 1e-3 of 1: lo allows for
/// them.)
HWY_INLINE M Pass(V px, V py, V pz, V pw, V fx, V fy, V fz, V fw, V lo) {
  const V dxy = hn::MulSub(px, fy, hn::Mul(py, fx));
  const V dxz = hn::MulSub(px, fz, hn::Mul(pz, fx));
  const V dxw = hn::MulSub(px, fw, hn::Mul(pw, fx));
  const V dyz = hn::MulSub(py, fz, hn::Mul(pz, fy));
  const V dyw = hn::MulSub(py, fw, hn::Mul(pw, fy));
  const V dzw = hn::MulSub(pz, fw, hn::Mul(pw, fz));
  // Summed as a tree: three short chains instead of one of six.
  const V w1 = hn::MulAdd(dxz, dxz, hn::Mul(dxy, dxy));
  const V w2 = hn::MulAdd(dyz, dyz, hn::Mul(dxw, dxw));
  const V w3 = hn::MulAdd(dzw, dzw, hn::Mul(dyw, dyw));
  const V w = hn::Add(hn::Add(w1, w2), w3);
  return hn::Gt(w, lo);
}

/// Appends base + i for the quaternions i of a group whose lanes are in
/// `pass`, ascending.
HWY_INLINE size_t Emit(D d, M pass, size_t base, uint32_t* out, size_t n) {
  uint8_t bits[HWY_MAX_BYTES / 8 + 8] = {};
  hn::StoreMaskBits(d, pass, bits);
  const size_t N = hn::Lanes(d);
  for (size_t i = 0; i < N; ++i) {
    const size_t l = LaneOf(i, N);
    if ((bits[l >> 3] >> (l & 7)) & 1)
      out[n++] = static_cast<uint32_t>(base + i);
  }
  return n;
}

size_t SpeedCandidatesKernel(const float* first_prev, const float* prev_frames,
                             const float* frames, size_t frame_count,
                             size_t joint_count, const float* lo,
                             uint32_t* out) {
  const D d;
  const size_t N = hn::Lanes(d);
  const size_t J = joint_count;
  // A frame is G groups of N quaternions (the last one partial), each
  // transposed on its own: a frame's groups and the previous frame's line
  // up, and the previous frame's transposed groups are kept for the next.
  const size_t G = (J + N - 1) / N;
  constexpr size_t kSlots = kMaxJointsPerSet + HWY_LANES(float);
  HWY_ALIGN float lol[kSlots];  // thresholds in lane order, 4: padding
  for (size_t g = 0; g < G; ++g) {
    for (size_t l = 0; l < N; ++l) {
      const size_t q = g * N + QuatOf(l, N);
      lol[g * N + l] = q < J ? lo[q] : 4.0f;
    }
  }
  // Lanes of the last group that hold a joint.
  HWY_ALIGN float lane_quat[HWY_LANES(float)];
  for (size_t l = 0; l < N; ++l)
    lane_quat[l] = static_cast<float>(QuatOf(l, N));
  const M last_real = hn::Lt(hn::Load(d, lane_quat),
                             hn::Set(d, static_cast<float>(J - (G - 1) * N)));
  // The previous frame's groups, transposed.
  HWY_ALIGN float prev_t[4 * kSlots];
  V x, y, z, w;
  if (prev_frames == nullptr) {
    for (size_t g = 0; g < G; ++g) {
      LoadGroup(d, first_prev + 4 * g * N, J - g * N, x, y, z, w);
      float* t = prev_t + 4 * g * N;
      hn::Store(x, d, t);
      hn::Store(y, d, t + N);
      hn::Store(z, d, t + 2 * N);
      hn::Store(w, d, t + 3 * N);
    }
  }
  size_t n = 0;
  for (size_t k = 0; k < frame_count; ++k) {
    const float* fk = frames + 4 * J * k;
    const size_t avail = (frame_count - k) * J;
    for (size_t g = 0; g < G; ++g) {
      V fx, fy, fz, fw, px, py, pz, pw;
      LoadGroup(d, fk + 4 * g * N, avail - g * N, fx, fy, fz, fw);
      if (prev_frames != nullptr) {
        LoadGroup(d, prev_frames + 4 * (J * k + g * N), avail - g * N, px, py,
                  pz, pw);
      } else {
        float* t = prev_t + 4 * g * N;
        px = hn::Load(d, t);
        py = hn::Load(d, t + N);
        pz = hn::Load(d, t + 2 * N);
        pw = hn::Load(d, t + 3 * N);
        hn::Store(fx, d, t);
        hn::Store(fy, d, t + N);
        hn::Store(fz, d, t + 2 * N);
        hn::Store(fw, d, t + 3 * N);
      }
      M pass = Pass(px, py, pz, pw, fx, fy, fz, fw, hn::Load(d, lol + g * N));
      if (g + 1 == G) pass = hn::And(pass, last_real);
      if (HWY_UNLIKELY(!hn::AllFalse(d, pass))) {
        n = Emit(d, pass, J * k + g * N, out, n);
      }
    }
  }
  return n;
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace jointlimits::internal {

HWY_EXPORT(SpeedCandidatesKernel);

size_t SpeedCandidates(const float* first_prev, const float* prev_frames,
                       const float* frames, size_t frame_count,
                       size_t joint_count, const float* lo, uint32_t* out) {
  return HWY_DYNAMIC_DISPATCH(SpeedCandidatesKernel)(
      first_prev, prev_frames, frames, frame_count, joint_count, lo, out);
}

}  // namespace jointlimits::internal
#endif  // HWY_ONCE
