// The speed rule's float32 filter, compiled by Highway for every x86-64
// target and dispatched at run time like the kernel.
//
/// A frame's joints are taken N at a time (N = Lanes), a group of four
/// vectors as they are in memory. The groups are taken one after the other,
/// each through a run of frames, so that the previous frame's group stays in
/// registers: per group and frame, four loads and
///   a = |f - p|^2 (four differences, four squares, their sums within each
///   quaternion's 128-bit block in six interleaves and three adds),
///   candidate iff min(a, 4.009 - a) > lo,
/// with lo = sin^2(theta_max / 2) less the norms' leeway (speed_rule.cc), so
/// that no turn above theta_max is missed; the few that pass are decided in
/// double precision. The sum of squared differences keeps its relative
/// precision however small the turn (no cancellation, unlike 1 - <p, f>^2).
/// The sums leave the quaternions permuted among the lanes (QuatOf), and
/// their thresholds are permuted alike. That bound holds for norms near 1: a
/// non-unit input (kStatusRenormalized) is the caller's to decide exactly,
/// and a non-finite one (whose test is false) gets no verdict anyway. No
/// division, square root or trigonometry.
#include <algorithm>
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
constexpr bool kBlocks = false;  // one lane: no 128-bit block to sum in
#else
constexpr bool kBlocks = true;
#endif

/// The N quaternions at q as four vectors: with kBlocks, as they are in
/// memory (vector k holding quaternions k N/4 .. k N/4 + N/4 - 1, one per
/// 128-bit block, (x, y, z, w) in each: Pass sums their components within
/// the blocks); else (one lane) their four components.
HWY_INLINE void Load4(D d, const float* HWY_RESTRICT q, V& v0, V& v1, V& v2,
                      V& v3) {
#if HWY_TARGET != HWY_SCALAR
  const size_t N = hn::Lanes(d);
  v0 = hn::LoadU(d, q);
  v1 = hn::LoadU(d, q + N);
  v2 = hn::LoadU(d, q + 2 * N);
  v3 = hn::LoadU(d, q + 3 * N);
#else
  hn::LoadInterleaved4(d, q, v0, v1, v2, v3);
#endif
}

/// The quaternion (of N) whose measure Pass puts in lane `l`.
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

/// The upper bound of |f + p|^2 = 2 (|p|^2 + |f|^2) - |f - p|^2 used below,
/// less |f - p|^2: 4 (1 + 1.01e-3)^2 = 4.00808 for norms within the
/// kernel's tolerance (1e-3, and its float32 rounding), and a margin over
/// the rounding of |f - p|^2.
constexpr float kSumBound = 4.009f;

/// The lanes whose turn from p to f may exceed their threshold (lo, in lane
/// order): min(a, kSumBound - a) > lo with a = |f - p|^2. For norms within
/// 1e-3 of 1, a turn of theta has |f -+ p|^2 >= 4 |p| |f| sin^2(alpha / 2)
/// >= |p| |f| sin^2(theta / 2) (alpha = theta / 2 or pi - theta / 2, the 4-D
/// angle between p and +-f), on both sides; a is the sum of four squared
/// differences (exact where p and f are close, Sterbenz), so it keeps its
/// relative precision however small the turn, and the other side's bound
/// kSumBound - a is exact where it is the smaller. 4.0 never passes.
HWY_INLINE M Pass(V p0, V p1, V p2, V p3, V f0, V f1, V f2, V f3, V lo,
                  V sum_bound) {
  const V e0 = hn::Sub(f0, p0), e1 = hn::Sub(f1, p1);
  const V e2 = hn::Sub(f2, p2), e3 = hn::Sub(f3, p3);
#if HWY_TARGET != HWY_SCALAR
  const D d;
  // Each quaternion's four squares summed within its 128-bit block, four
  // vectors into one in two rounds of interleaves (six shuffles where a
  // transpose takes eight): x^2 + z^2 and y^2 + w^2 of vectors 0 and 2,
  // 1 and 3, then their sums, which leaves lane 4b + k holding the
  // measure of vector k's quaternion in block b (QuatOf).
  const V s0 = hn::Mul(e0, e0), s1 = hn::Mul(e1, e1);
  const V s2 = hn::Mul(e2, e2), s3 = hn::Mul(e3, e3);
  const V h02 =
      hn::Add(hn::InterleaveLower(d, s0, s2), hn::InterleaveUpper(d, s0, s2));
  const V h13 =
      hn::Add(hn::InterleaveLower(d, s1, s3), hn::InterleaveUpper(d, s1, s3));
  const V a = hn::Add(hn::InterleaveLower(d, h02, h13),
                      hn::InterleaveUpper(d, h02, h13));
#else
  const V a = hn::MulAdd(
      e3, e3, hn::MulAdd(e2, e2, hn::MulAdd(e1, e1, hn::Mul(e0, e0))));
#endif
  return hn::Gt(hn::Min(a, hn::Sub(sum_bound, a)), lo);
}

/// Candidates are marked in a bitmap of one bit per quaternion of a run of
/// frames (bit k J + j: frame k of the run, joint j), then listed in
/// ascending order; a run is at most kRunBits quaternions (whole frames).
constexpr size_t kRunBits = 1024;
static_assert(kRunBits >= kMaxJointsPerSet, "a frame fits a run");

/// Marks in `bits` base + i for the quaternions i of a group whose lanes are
/// in `pass`.
HWY_INLINE void Mark(D d, M pass, size_t base, uint64_t* bits) {
  uint8_t lanes[HWY_MAX_BYTES / 8 + 8] = {};
  hn::StoreMaskBits(d, pass, lanes);
  const size_t N = hn::Lanes(d);
  for (size_t l = 0; l < N; ++l) {
    if ((lanes[l >> 3] >> (l & 7)) & 1) {
      const size_t b = base + QuatOf(l, N);
      bits[b >> 6] |= uint64_t{1} << (b & 63);
    }
  }
}

/// Appends base + b for the bits b set in the `words` words of `bits`,
/// ascending.
HWY_INLINE size_t List(const uint64_t* bits, size_t words, size_t base,
                       uint32_t* out, size_t n) {
  for (size_t i = 0; i < words; ++i) {
    for (uint64_t w = bits[i]; w != 0; w &= w - 1) {
      out[n++] = static_cast<uint32_t>(base + 64 * i +
                                       hwy::Num0BitsBelowLS1Bit_Nonzero64(w));
    }
  }
  return n;
}

/// One group (joints q0 .. q0 + N - 1) through frames k0 .. k1 - 1 of
/// `frames` (frame_count frames of J joints), each frame against the one
/// before, the first against p (as Load4 gives it): marks the candidates in
/// `bits` (bit (k - k0) J + q0 + i) and returns whether there was any. Two
/// frames at a time where whole groups may be read (no register copies, one
/// test for both), then one at a time.
HWY_INLINE bool GroupThroughFrames(D d, const float* frames, size_t frame_count,
                                   size_t J, size_t q0, size_t k0, size_t k1,
                                   V px, V py, V pz, V pw, V lo, V sum_bound,
                                   uint64_t* bits) {
  const size_t N = hn::Lanes(d);
  // Frame k's group may be read whole while (frame_count - k) J >= q0 + N.
  const size_t frames_needed = (q0 + N + J - 1) / J;
  const size_t whole_end = std::min(k1, frame_count + 1 > frames_needed
                                            ? frame_count + 1 - frames_needed
                                            : size_t{0});
  bool any = false;
  size_t k = k0;
  for (; k + 2 <= whole_end; k += 2) {
    V ax, ay, az, aw, bx, by, bz, bw;
    Load4(d, frames + 4 * (J * k + q0), ax, ay, az, aw);
    Load4(d, frames + 4 * (J * (k + 1) + q0), bx, by, bz, bw);
    const M m0 = Pass(px, py, pz, pw, ax, ay, az, aw, lo, sum_bound);
    const M m1 = Pass(ax, ay, az, aw, bx, by, bz, bw, lo, sum_bound);
    if (HWY_UNLIKELY(!hn::AllFalse(d, hn::Or(m0, m1)))) {
      Mark(d, m0, (k - k0) * J + q0, bits);
      Mark(d, m1, (k + 1 - k0) * J + q0, bits);
      any = true;
    }
    px = bx;
    py = by;
    pz = bz;
    pw = bw;
  }
  for (; k < k1; ++k) {
    V fx, fy, fz, fw;
    LoadGroup(d, frames + 4 * (J * k + q0), (frame_count - k) * J - q0, fx, fy,
              fz, fw);
    const M pass = Pass(px, py, pz, pw, fx, fy, fz, fw, lo, sum_bound);
    if (HWY_UNLIKELY(!hn::AllFalse(d, pass))) {
      Mark(d, pass, (k - k0) * J + q0, bits);
      any = true;
    }
    px = fx;
    py = fy;
    pz = fz;
    pw = fw;
  }
  return any;
}

size_t SpeedCandidatesKernel(const float* first_prev, const float* prev_frames,
                             const float* frames, size_t frame_count,
                             size_t joint_count, const float* lo,
                             uint32_t* out) {
  const D d;
  const size_t N = hn::Lanes(d);
  const size_t J = joint_count;
  // A frame is G groups of N quaternions (the last one partial), each
  // measured on its own, so that a frame's groups and the previous frame's
  // line up.
  const size_t G = (J + N - 1) / N;
  constexpr size_t kSlots = kMaxJointsPerSet + HWY_LANES(float);
  HWY_ALIGN float lol[kSlots];  // thresholds in lane order, 4: no joint
  for (size_t g = 0; g < G; ++g) {
    for (size_t l = 0; l < N; ++l) {
      const size_t q = g * N + QuatOf(l, N);
      lol[g * N + l] = q < J ? lo[q] : 4.0f;
    }
  }
  const V sum_bound = hn::Set(d, kSumBound);
  const size_t run = kRunBits / J;
  size_t n = 0;
  for (size_t k0 = 0; k0 < frame_count; k0 += run) {
    const size_t run_frames = std::min(run, frame_count - k0);
    uint64_t bits[kRunBits / 64];
    const size_t words = (run_frames * J + 63) / 64;
    std::memset(bits, 0, words * sizeof(uint64_t));
    bool any = false;
    for (size_t g = 0; g < G; ++g) {
      const size_t q0 = g * N;  // the group's first joint
      const V lo_g = hn::Load(d, lol + q0);
      V px, py, pz, pw;
      if (prev_frames == nullptr) {
        // Frame k0's previous rotations: first_prev, or frame k0 - 1; then
        // each frame's the one before it, kept in registers.
        if (k0 == 0) {
          LoadGroup(d, first_prev + 4 * q0, J - q0, px, py, pz, pw);
        } else {
          LoadGroup(d, frames + 4 * (J * (k0 - 1) + q0),
                    (frame_count - k0 + 1) * J - q0, px, py, pz, pw);
        }
        any |= GroupThroughFrames(d, frames, frame_count, J, q0, k0,
                                  k0 + run_frames, px, py, pz, pw, lo_g,
                                  sum_bound, bits);
        continue;
      }
      for (size_t k = k0; k < k0 + run_frames; ++k) {
        // Quaternions that may be read from the group's first on.
        const size_t avail = (frame_count - k) * J - q0;
        V fx, fy, fz, fw;
        LoadGroup(d, frames + 4 * (J * k + q0), avail, fx, fy, fz, fw);
        LoadGroup(d, prev_frames + 4 * (J * k + q0), avail, px, py, pz, pw);
        const M pass = Pass(px, py, pz, pw, fx, fy, fz, fw, lo_g, sum_bound);
        if (HWY_UNLIKELY(!hn::AllFalse(d, pass))) {
          Mark(d, pass, (k - k0) * J + q0, bits);
          any = true;
        }
      }
    }
    if (any) n = List(bits, words, k0 * J, out, n);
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
