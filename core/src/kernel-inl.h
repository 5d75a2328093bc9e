// The per-lane math of the evaluation kernel: the stages one vector of
// quaternions goes through, for every Highway target (included once per
// target by each kernel_*.cc; the loops over a batch are in
// kernel_loops-inl.h).
//
/// Per quaternion q (x, y, z, w), in lanes, with no trigonometric call and no
/// allocation (the only polynomials are Highway's atan for excess angles,
/// SinCosHalf for an ellipse's verdict and Highway's sin and cos for its
/// clamp point):
///  1. hygiene: m = max|q_i|; invalid if non-finite or |q| < 1e-6, renormalized
///     if ||q| - 1| > 1e-3 (|q| = m |q/m|, so huge components do not overflow);
///  2. q_c = P^-1 q C, then q_c := -q_c if w < 0 (or w = 0 and z < 0);
///  3. twist (Jolt's GetSwingTwist): s = |(z, w)|, (t_z, t_w) = (z, w) / s
///     (identity when s = 0, a 180-degree swing); with h = t/2 in [-90, 90],
///     inside iff sin(h - min/2) >= 0 and sin(max/2 - h) >= 0;
///  4. swing direction a' = R(q_c) z = (2h, w^2 + z^2 - x^2 - y^2) with
///     h = (xz + wy, yz - wx) (the paper's eq. 10); at s = 0, h = (y, -x);
///  5. polygon: the pseudo-angle of h picks a bin, the bin its edge e (one
///     cross-product test steps to the next edge when the bin holds a vertex);
///     inside iff a' . n_e >= 0; the radial clamp point is the meridian plane
///     (normal z x h) cut with the edge plane: c ~ (n_z h, -(n_xy . h));
///     ellipse: f = (cos^2 alpha / a^2 + sin^2 alpha / b^2)^-1/2, the
///     boundary's swing at azimuth alpha; with psi = 2 atan2(|(x, y)|, s),
///     inside iff psi <= f, i.e. |(x, y)| cos(f/2) <= s sin(f/2); c at polar
///     angle f;
///  6. clamp: c turned kInwardBias toward z along its meridian, swing' = the
///     direct rotation z -> c, twist' = the nearer end moved kClampBiasRad
///     inside, q_c' = swing' twist', output P q_c' C^-1 in the input's
///     hemisphere (the aim inside makes a clamped rotation re-check inside).
///
/// Speed (bench/RESULTS.md): no divide or square-root instruction on the
/// common path (reciprocal estimates with Newton steps); a polygon whose
/// edges fit in kMaxTableVectors vectors is read by in-register permutation
/// (a gather costs about a cycle per lane), on AVX-512 two vectors per
/// permutation, and so are a joint's bins when it has at most 128.

// Not per target: the tables and the scalar NEAREST search.
#include <cstddef>
#include <cstdint>

#include "compiled_data.h"
#include "jointlimits/core/evaluate.h"
#include "kernel.h"
#include "nearest.h"

// Per target (Highway's include guard toggles for each target).
#if defined(JOINTLIMITS_CORE_SRC_KERNEL_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef JOINTLIMITS_CORE_SRC_KERNEL_INL_H_
#undef JOINTLIMITS_CORE_SRC_KERNEL_INL_H_
#else
#define JOINTLIMITS_CORE_SRC_KERNEL_INL_H_
#endif

// clang-format off
#include "hwy/highway.h"
#include "hwy/contrib/math/math-inl.h"
// clang-format on

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<D>;
using V = hn::Vec<D>;
using VI = hn::Vec<DI>;
using M = hn::Mask<D>;

constexpr float kRadToDeg = 57.29577951308232f;
/// How far inside the boundary a clamp aims, in radians of swing (and of
/// twist: the clamp ends in JointTable): a few float roundings of a unit
/// quaternion, so that a clamped rotation re-checks inside.
constexpr float kInwardBias = 1e-6f;

struct Quat4 {
  V x, y, z, w;
};

HWY_INLINE Quat4 QMul(const Quat4& a, const Quat4& b) {
  // Hamilton product (the paper's eq. 1), as fused multiply-adds.
  Quat4 r;
  r.x = hn::MulAdd(
      a.w, b.x, hn::MulAdd(a.x, b.w, hn::MulSub(a.y, b.z, hn::Mul(a.z, b.y))));
  r.y = hn::MulAdd(
      a.w, b.y, hn::MulAdd(a.y, b.w, hn::MulSub(a.z, b.x, hn::Mul(a.x, b.z))));
  r.z = hn::MulAdd(
      a.w, b.z, hn::MulAdd(a.z, b.w, hn::MulSub(a.x, b.y, hn::Mul(a.y, b.x))));
  r.w = hn::MulSub(
      a.w, b.w, hn::MulAdd(a.x, b.x, hn::MulAdd(a.y, b.y, hn::Mul(a.z, b.z))));
  return r;
}

HWY_INLINE Quat4 Conj(const Quat4& q) {
  return {hn::Neg(q.x), hn::Neg(q.y), hn::Neg(q.z), q.w};
}

/// 1/sqrt(x) from the hardware estimate and one Newton step
/// (y' = y (1.5 - 0.5 x y^2)): relative error ~1e-7 on AVX-512 (14-bit
/// estimate) and ~5e-6 where the estimate is 12-bit; a second step there.
HWY_INLINE V RSqrt(D d, V x) {
  V y = hn::ApproximateReciprocalSqrt(x);
  const V half = hn::Set(d, 0.5f), three_half = hn::Set(d, 1.5f);
  const V hx = hn::Mul(half, x);
  y = hn::Mul(y, hn::NegMulAdd(hx, hn::Mul(y, y), three_half));
#if HWY_TARGET != HWY_AVX3 && HWY_TARGET != HWY_AVX3_DL
  y = hn::Mul(y, hn::NegMulAdd(hx, hn::Mul(y, y), three_half));
#endif
  return y;
}

/// 1/x from the hardware estimate and Newton steps (y' = y (2 - x y)).
HWY_INLINE V Recip(D d, V x) {
  V y = hn::ApproximateReciprocal(x);
  const V two = hn::Set(d, 2.0f);
  y = hn::Mul(y, hn::NegMulAdd(x, y, two));
#if HWY_TARGET != HWY_AVX3 && HWY_TARGET != HWY_AVX3_DL
  y = hn::Mul(y, hn::NegMulAdd(x, y, two));
#endif
  return y;
}

/// sqrt(x) = x / sqrt(x) for x >= 0, without the (slow) square-root unit;
/// exact 0 at 0, and below FLT_MIN off by a negligible amount.
HWY_INLINE V SqrtFast(D d, V x) {
  return hn::Mul(x, RSqrt(d, hn::Max(x, hn::Set(d, 1.17549435e-38f))));
}

/// atan2(y, x) for y >= 0 via Highway's atan on [0, 1].
HWY_INLINE V Atan2Pos(D d, V y, V x) {
  const V ax = hn::Abs(x);
  const V mx = hn::Max(ax, y), mn = hn::Min(ax, y);
  const V ratio = hn::Min(
      hn::Mul(mn, Recip(d, hn::Max(mx, hn::Set(d, 1e-37f)))), hn::Set(d, 1.0f));
  V r = hn::Atan(d, ratio);
  r = hn::IfThenElse(hn::Gt(y, ax), hn::Sub(hn::Set(d, 1.5707963267948966f), r),
                     r);
  r = hn::IfThenElse(hn::Lt(x, hn::Zero(d)),
                     hn::Sub(hn::Set(d, 3.141592653589793f), r), r);
  return r;
}

/// sin(f/2) and cos(f/2) for f in [0, pi], each to about an ulp: x = f/2 in
/// [0, pi/2] is folded to y = min(x, pi/2 - x) in [0, pi/4] (pi/2 in two
/// parts, so y is exact), where Taylor polynomials through y^11 and y^10 are
/// within 2e-10; the two swap back where x > pi/4. No cancellation near
/// f = pi, where the clamp's 1 + cos f is small.
HWY_INLINE void SinCosHalf(D d, V f, V& s, V& c) {
  const V x = hn::Mul(f, hn::Set(d, 0.5f));
  const M upper = hn::Gt(x, hn::Set(d, 0.78539816339744831f));
  const V folded = hn::Add(hn::Sub(hn::Set(d, 1.5707963705062866f), x),
                           hn::Set(d, -4.3711388286737929e-8f));
  const V y = hn::IfThenElse(upper, folded, x);
  const V y2 = hn::Mul(y, y);
  V ps = hn::Set(d, -2.5052108385e-8f);                    // -1/11!
  ps = hn::MulAdd(ps, y2, hn::Set(d, 2.7557319224e-6f));   // 1/9!
  ps = hn::MulAdd(ps, y2, hn::Set(d, -1.9841269841e-4f));  // -1/7!
  ps = hn::MulAdd(ps, y2, hn::Set(d, 8.3333333333e-3f));   // 1/5!
  ps = hn::MulAdd(ps, y2, hn::Set(d, -1.6666666667e-1f));  // -1/3!
  const V sy = hn::MulAdd(hn::Mul(ps, y2), y, y);
  V pc = hn::Set(d, -2.7557319224e-7f);                    // -1/10!
  pc = hn::MulAdd(pc, y2, hn::Set(d, 2.4801587302e-5f));   // 1/8!
  pc = hn::MulAdd(pc, y2, hn::Set(d, -1.3888888889e-3f));  // -1/6!
  pc = hn::MulAdd(pc, y2, hn::Set(d, 4.1666666667e-2f));   // 1/4!
  pc = hn::MulAdd(pc, y2, hn::Set(d, -0.5f));
  const V cy = hn::MulAdd(pc, y2, hn::Set(d, 1.0f));
  s = hn::IfThenElse(upper, cy, sy);
  c = hn::IfThenElse(upper, sy, cy);
}

/// Tables of at most this many vectors are read with in-register lookups.
constexpr size_t kMaxTableVectors = 8;

/// t[local] per lane from `ntab` consecutive vectors at t (local in
/// [0, ntab Lanes)): one in-register permutation per vector, no gather; on
/// AVX-512 one two-table permutation (vpermi2ps, 32 entries) per pair.
HWY_INLINE V TableLookup(D d, const float* HWY_RESTRICT t, size_t ntab,
                         VI local) {
  const DI di;
  const size_t N = hn::Lanes(d);
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  // The permutation reads the low 5 bits of `local`: bit 4 picks the table.
  const auto pair = [&](size_t k) {
    return V{_mm512_permutex2var_ps(hn::LoadU(d, t + k * N).raw, local.raw,
                                    hn::LoadU(d, t + (k + 1) * N).raw)};
  };
  if (ntab >= 2) {
    V r = pair(0);
    for (size_t k = 2; k < ntab; k += 2) {
      const V part = k + 1 < ntab
                         ? pair(k)
                         : V{_mm512_permutexvar_ps(
                               local.raw, hn::LoadU(d, t + k * N).raw)};
      const M upper = hn::RebindMask(
          d, hn::Gt(local, hn::Set(di, static_cast<int32_t>(k * N) - 1)));
      r = hn::IfThenElse(upper, part, r);
    }
    return r;
  }
#endif
  const auto ix = hn::IndicesFromVec(
      d, hn::And(local, hn::Set(di, static_cast<int32_t>(N - 1))));
  V r = hn::TableLookupLanes(hn::LoadU(d, t), ix);
  for (size_t k = 1; k < ntab; ++k) {
    const M upper = hn::RebindMask(
        d, hn::Gt(local, hn::Set(di, static_cast<int32_t>(k * N) - 1)));
    r = hn::IfThenElse(upper, hn::TableLookupLanes(hn::LoadU(d, t + k * N), ix),
                       r);
  }
  return r;
}

/// Loads one per-joint parameter: broadcast when every lane has the same
/// joint; otherwise lane l holds joint j0 + l (mod J), one unaligned load
/// from the wrap-around copies (compiled_data.h).
template <bool kUniform>
struct Params {
  D d;
  DI di;
  int32_t j0;
  HWY_INLINE V F(const AlignedVector<float>& a) const {
    if constexpr (kUniform) return hn::Set(d, a[j0]);
    return hn::LoadU(d, a.data() + j0);  // lane l: joint j0 + l (mod J)
  }
  /// Which parts of the kernel this vector needs: with one joint in every
  /// lane, just that joint's swing kind and frames; otherwise the set's.
  HWY_INLINE bool NeedsFrames(const CompiledData& cd) const {
    if constexpr (kUniform) return cd.joint_has_frames[j0] != 0;
    return cd.any_frames;
  }
  HWY_INLINE bool NeedsKind(const CompiledData& cd, int32_t kind) const {
    if constexpr (kUniform) return cd.joints.swing_kind[j0] == kind;
    return kind == kSwingPolygon ? cd.any_polygon : cd.any_ellipse;
  }
  HWY_INLINE VI I(const AlignedVector<int32_t>& a) const {
    if constexpr (kUniform) return hn::Set(di, a[j0]);
    return hn::LoadU(di, a.data() + j0);
  }
};

/// Which outputs a call asks for, fixed at compile time for the two common
/// calls so that their loops carry no test of the other outputs: status only
/// (check), status and clamped rotation (clamp), or any (kAny: tested per
/// vector).
enum OutputMode { kCheckOnly, kClampOnly, kAny };

/// Where one vector of results goes: consecutive quaternions from `offset`.
template <OutputMode kMode>
struct ContiguousSink {
  const KernelOutputs* outp;
  size_t offset;
  bool swing_excess() const {
    return kMode == kAny && outp->swing_excess != nullptr;
  }
  bool twist_excess() const {
    return kMode == kAny && outp->twist_excess != nullptr;
  }
  bool clamped() const {
    if constexpr (kMode == kAny) return outp->clamped != nullptr;
    return kMode == kClampOnly;
  }
  HWY_INLINE void Status(VI bits) const {
    const hn::Rebind<uint8_t, DI> du8;
    hn::StoreU(hn::DemoteTo(du8, bits), du8, outp->status + offset);
  }
  HWY_INLINE void SwingExcess(V v) const {
    hn::StoreU(v, D(), outp->swing_excess + offset);
  }
  HWY_INLINE void TwistExcess(V v) const {
    hn::StoreU(v, D(), outp->twist_excess + offset);
  }
  HWY_INLINE void Clamped(const Quat4& q) const {
    hn::StoreInterleaved4(q.x, q.y, q.z, q.w, D(), outp->clamped + 4 * offset);
  }
};

/// The values one vector carries from stage to stage. The kernel runs each
/// stage over a block of vectors before the next (EvaluateBlock), so that the
/// long dependency chains of one vector (reciprocal square roots, then the
/// three dependent table lookups of a polygon) overlap with those of the
/// others instead of stalling the core.
struct State {
  Quat4 q_raw;  ///< the input as given
  Quat4 qin;    ///< normalized (identity where invalid)
  Quat4 qc;     ///< in the constraint frame, w >= 0
  M invalid, renorm;
  V s, r2;   ///< |(z, w)| and |(x, y)|^2 of q_c
  V tz, tw;  ///< the twist quaternion (z, w)
  M twist_out;
  V hx, hy;        ///< meridian direction of a' (h, or (y, -x) at a half turn)
  V ax2, ay2, az;  ///< a'
  M swing_out;
  V cx, cy, cz;  ///< the swing clamp point
  V swing_excess_deg;
};

/// Stage 1: hygiene, the constraint frame, the twist verdict and a'.
template <bool kUniform>
HWY_INLINE void StageInput(const CompiledData& cd, const Params<kUniform>& p,
                           Quat4 q, State& st) {
  const D d;
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0f), two = hn::Set(d, 2.0f);
  const JointTable& jt = cd.joints;

  // 1. Hygiene. Fast path: every lane finite with a norm^2 far from
  // overflow and underflow; otherwise scale by the largest component first.
  st.q_raw = q;
  V n2 = hn::MulAdd(
      q.x, q.x, hn::MulAdd(q.y, q.y, hn::MulAdd(q.z, q.z, hn::Mul(q.w, q.w))));
  M invalid, renorm;
  V inv_n;    // 1 / |q|, 1 where invalid
  Quat4 qin;  // the normalized input (identity where invalid)
  const M plain = hn::And(hn::Gt(n2, hn::Set(d, kMinNorm * kMinNorm)),
                          hn::Lt(n2, hn::Set(d, 1e30f)));
  if (HWY_LIKELY(hn::AllTrue(d, plain))) {
    invalid = hn::Not(plain);  // all false
    inv_n = RSqrt(d, n2);
    // ||q| - 1| > tol  <=>  |n2 - 1| > tol (2 + tol) for n2 > 0, |q| =
    // sqrt(n2).
    const V lo = hn::Set(d, (1.0f - kNormTolerance) * (1.0f - kNormTolerance));
    const V hi = hn::Set(d, (1.0f + kNormTolerance) * (1.0f + kNormTolerance));
    renorm = hn::Or(hn::Lt(n2, lo), hn::Gt(n2, hi));
    qin = {hn::Mul(q.x, inv_n), hn::Mul(q.y, inv_n), hn::Mul(q.z, inv_n),
           hn::Mul(q.w, inv_n)};
  } else {
    const M finite = hn::And(hn::And(hn::IsFinite(q.x), hn::IsFinite(q.y)),
                             hn::And(hn::IsFinite(q.z), hn::IsFinite(q.w)));
    const V m = hn::Max(hn::Max(hn::Abs(q.x), hn::Abs(q.y)),
                        hn::Max(hn::Abs(q.z), hn::Abs(q.w)));
    const V safe_m =
        hn::IfThenElse(hn::And(finite, hn::Ge(m, hn::Set(d, 1e-30f))), m, one);
    const V inv_m = hn::Div(one, safe_m);
    q = {hn::Mul(q.x, inv_m), hn::Mul(q.y, inv_m), hn::Mul(q.z, inv_m),
         hn::Mul(q.w, inv_m)};
    n2 = hn::MulAdd(
        q.x, q.x,
        hn::MulAdd(q.y, q.y, hn::MulAdd(q.z, q.z, hn::Mul(q.w, q.w))));
    const V nrm_scaled = hn::Sqrt(n2);
    const V norm = hn::Mul(nrm_scaled, safe_m);
    invalid =
        hn::Or(hn::Not(finite), hn::Not(hn::Ge(norm, hn::Set(d, kMinNorm))));
    renorm = hn::AndNot(invalid, hn::Gt(hn::Abs(hn::Sub(norm, one)),
                                        hn::Set(d, kNormTolerance)));
    inv_n = hn::Div(one, hn::IfThenElse(invalid, one, nrm_scaled));
    qin.x = hn::IfThenZeroElse(invalid, hn::Mul(q.x, inv_n));
    qin.y = hn::IfThenZeroElse(invalid, hn::Mul(q.y, inv_n));
    qin.z = hn::IfThenZeroElse(invalid, hn::Mul(q.z, inv_n));
    qin.w = hn::IfThenElse(invalid, one, hn::Mul(q.w, inv_n));
  }
  st.qin = qin;
  st.invalid = invalid;
  st.renorm = renorm;

  // 2. Into the constraint frame.
  Quat4 qc = qin;
  if (p.NeedsFrames(cd)) {
    const Quat4 P{p.F(jt.px), p.F(jt.py), p.F(jt.pz), p.F(jt.pw)};
    const Quat4 C{p.F(jt.cx), p.F(jt.cy), p.F(jt.cz), p.F(jt.cw)};
    qc = QMul(QMul(Conj(P), qin), C);
  }
  const M flip = hn::Or(hn::Lt(qc.w, zero),
                        hn::And(hn::Eq(qc.w, zero), hn::Lt(qc.z, zero)));
  const V sign = hn::IfThenElseZero(flip, hn::Set(d, -0.0f));
  qc = {hn::Xor(qc.x, sign), hn::Xor(qc.y, sign), hn::Xor(qc.z, sign),
        hn::Xor(qc.w, sign)};
  st.qc = qc;

  // 3. Twist.
  const V s2 = hn::MulAdd(qc.z, qc.z, hn::Mul(qc.w, qc.w));
  const M degenerate = hn::Lt(s2, hn::Set(d, 1e-36f));
  const V inv_s = RSqrt(d, hn::IfThenElse(degenerate, one, s2));
  const V tz = hn::IfThenZeroElse(degenerate, hn::Mul(qc.z, inv_s));
  const V tw = hn::IfThenElse(degenerate, one, hn::Mul(qc.w, inv_s));
  // h = t/2 in [-90, 90]: h >= h_min <=> sin(h - h_min) >= 0 and
  // h <= h_max <=> sin(h_max - h) >= 0; well conditioned even near t = 180.
  const V min_z = p.F(jt.min_z), min_w = p.F(jt.min_w);
  const V max_z = p.F(jt.max_z), max_w = p.F(jt.max_w);
  // t = 180 (t_w = 0) is also -180: inside a range that starts at -180.
  const M twist_in =
      hn::Or(hn::And(hn::Ge(hn::MulSub(tz, min_w, hn::Mul(tw, min_z)), zero),
                     hn::Ge(hn::MulSub(max_z, tw, hn::Mul(max_w, tz)), zero)),
             hn::And(hn::Eq(tw, zero), hn::Gt(p.F(jt.min_at_neg180), zero)));
  st.twist_out = hn::AndNot(invalid, hn::Not(twist_in));
  st.s = hn::Mul(s2, inv_s);
  st.tz = tz;
  st.tw = tw;

  // 4. Swing direction a' = (2h, az).
  const V r2 = hn::MulAdd(qc.x, qc.x, hn::Mul(qc.y, qc.y));
  V hx = hn::MulAdd(qc.x, qc.z, hn::Mul(qc.w, qc.y));
  V hy = hn::MulSub(qc.y, qc.z, hn::Mul(qc.w, qc.x));
  st.r2 = r2;
  st.az = hn::Sub(s2, r2);
  st.ax2 = hn::Mul(two, hx);
  st.ay2 = hn::Mul(two, hy);
  // h is the meridian's direction: at a half turn a' = -z has none, and the
  // swing axis (x, y) gives it, h = (y, -x).
  st.hx = hn::IfThenElse(degenerate, qc.y, hx);
  st.hy = hn::IfThenElse(degenerate, hn::Neg(qc.x), hy);
}

/// Stage 2: the swing verdict and the radial clamp point c (step 5), the
/// swing excess, and NEAREST's replacement of c. `need_c`: some output
/// (clamped rotation or excess) uses c.
template <bool kUniform>
HWY_INLINE void StageSwing(const CompiledData& cd, const Params<kUniform>& p,
                           Projection proj, bool need_c, bool need_excess,
                           State& st) {
  const D d;
  const DI di;
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0f), two = hn::Set(d, 2.0f);
  const JointTable& jt = cd.joints;
  const V hx = st.hx, hy = st.hy, ax2 = st.ax2, ay2 = st.ay2, az = st.az;

  M swing_in = hn::FirstN(d, Lanes(d));  // none: all inside
  V cx = ax2, cy = ay2, cz = az;

  const VI kind = p.I(jt.swing_kind);
  if (p.NeedsKind(cd, kSwingPolygon)) {
    const V hxa = hn::Abs(hx), hya = hn::Abs(hy);
    const V den = hn::Max(hn::Add(hxa, hya), hn::Set(d, 1e-37f));
    const V pr = hn::Mul(hy, Recip(d, den));
    const V pa = hn::IfThenElse(
        hn::Lt(hx, zero), hn::Sub(two, pr),
        hn::IfThenElse(hn::Lt(hy, zero), hn::Add(hn::Set(d, 4.0f), pr), pr));
    VI bin = hn::ConvertTo(di, hn::Mul(pa, p.F(jt.bin_scale)));
    bin = hn::Max(hn::Min(bin, p.I(jt.bin_last)), hn::Zero(di));
    // With AVX-512, one joint's bins (a power of two >= 64 entries) of at
    // most kMaxTableVectors vectors are read by permutation, as its edges.
    size_t nbins = 0;
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
    if constexpr (kUniform) {
      const size_t count = static_cast<size_t>(jt.bin_last[p.j0]) + 1;
      if (count <= kMaxTableVectors * Lanes(d)) nbins = count / Lanes(d);
    }
#endif
    VI e;
    if (nbins != 0) {
      const float* bt =
          reinterpret_cast<const float*>(cd.bins.data() + jt.bin_offset[p.j0]);
      e = hn::BitCast(di, TableLookup(d, bt, nbins, bin));
    } else {
      e = hn::GatherIndex(di, cd.bins.data(), hn::Add(bin, p.I(jt.bin_offset)));
    }
    V nx, ny, nz;
    // One joint whose edges fit in a few vectors: the edge tables are read
    // with in-register lookups (a gather costs about one cycle per lane).
    size_t ntab = 0;
    if constexpr (kUniform) {
      const size_t span = static_cast<size_t>(jt.edge_span[p.j0]);
      if (span <= kMaxTableVectors * Lanes(d))
        ntab = (span + Lanes(d) - 1) / Lanes(d);
    }
    if (ntab != 0) {
      const int32_t base = jt.edge_base[p.j0];
      e = hn::Sub(e, hn::Set(di, base));
      const EdgeTable& et = cd.edges;
      for (int32_t k = 0; k < cd.max_walk; ++k) {
        const V ex = TableLookup(d, et.ex.data() + base, ntab, e);
        const V ey = TableLookup(d, et.ey.data() + base, ntab, e);
        const M step = hn::Ge(hn::MulSub(ex, hy, hn::Mul(ey, hx)), zero);
        e = hn::Add(
            e, hn::IfThenElseZero(hn::RebindMask(di, step), hn::Set(di, 1)));
      }
      nx = TableLookup(d, et.nx.data() + base, ntab, e);
      ny = TableLookup(d, et.ny.data() + base, ntab, e);
      nz = TableLookup(d, et.nz.data() + base, ntab, e);
    } else {
      for (int32_t k = 0; k < cd.max_walk; ++k) {
        const V ex = hn::GatherIndex(d, cd.edges.ex.data(), e);
        const V ey = hn::GatherIndex(d, cd.edges.ey.data(), e);
        const M step = hn::Ge(hn::MulSub(ex, hy, hn::Mul(ey, hx)), zero);
        e = hn::Add(
            e, hn::IfThenElseZero(hn::RebindMask(di, step), hn::Set(di, 1)));
      }
      nx = hn::GatherIndex(d, cd.edges.nx.data(), e);
      ny = hn::GatherIndex(d, cd.edges.ny.data(), e);
      nz = hn::GatherIndex(d, cd.edges.nz.data(), e);
    }
    const V dotn = hn::MulAdd(ax2, nx, hn::MulAdd(ay2, ny, hn::Mul(az, nz)));
    const M poly_in = hn::Ge(dotn, zero);
    const M is_poly =
        hn::RebindMask(d, hn::Eq(kind, hn::Set(di, kSwingPolygon)));
    swing_in = hn::Or(hn::And(is_poly, poly_in), hn::AndNot(is_poly, swing_in));
    if (need_c) {
      V px = hn::Mul(nz, hx), py = hn::Mul(nz, hy);
      V pz = hn::Neg(hn::MulAdd(nx, hx, hn::Mul(ny, hy)));
      const V pinv = RSqrt(
          d, hn::Max(hn::MulAdd(px, px, hn::MulAdd(py, py, hn::Mul(pz, pz))),
                     hn::Set(d, 1e-30f)));
      cx = hn::IfThenElse(is_poly, hn::Mul(px, pinv), cx);
      cy = hn::IfThenElse(is_poly, hn::Mul(py, pinv), cy);
      cz = hn::IfThenElse(is_poly, hn::Mul(pz, pinv), cz);
    }
  }
  if (p.NeedsKind(cd, kSwingEllipse)) {
    const V hn2 = hn::MulAdd(hx, hx, hn::Mul(hy, hy));
    // |h| ~ 0 (a' at a pole): no azimuth; below 1e-36 the reciprocal
    // square-root estimate is not finite (denormals), so that counts too.
    const M flat = hn::Lt(hn2, hn::Set(d, 1e-36f));
    const V hinv = RSqrt(d, hn::IfThenElse(flat, one, hn2));
    const V ca = hn::IfThenElse(flat, one, hn::Mul(hx, hinv));
    const V sa = hn::IfThenZeroElse(flat, hn::Mul(hy, hinv));
    const V qe = hn::MulAdd(hn::Mul(ca, ca), p.F(jt.inv_a2),
                            hn::Mul(hn::Mul(sa, sa), p.F(jt.inv_b2)));
    // f = 1 / sqrt(qe) is the boundary's swing at this azimuth, in (0, pi)
    // (lanes of other kinds have qe = 0: any f). psi <= f  <=>
    // tan(psi/2) = |(x, y)| / s <= tan(f/2), without the atan of psi.
    const V f = RSqrt(d, hn::IfThenElse(hn::Eq(qe, zero), one, qe));
    V sh, ch;
    SinCosHalf(d, f, sh, ch);
    const M ell_in = hn::Le(hn::Mul(SqrtFast(d, st.r2), ch), hn::Mul(st.s, sh));
    const M is_ell =
        hn::RebindMask(d, hn::Eq(kind, hn::Set(di, kSwingEllipse)));
    swing_in = hn::Or(hn::And(is_ell, ell_in), hn::AndNot(is_ell, swing_in));
    if (need_c) {
      // Highway's sin and cos of f: cos f from (cos^2 - sin^2)(f/2) is as
      // close, but the clamp's swing takes 1 + cos f, small near f = pi, and
      // that form's rounding there moved a conformance vector 1.2e-4 deg
      // (tol 1e-4). A swing from sin(f/2), cos(f/2) directly would avoid it.
      const V sf = hn::Sin(d, f), cf = hn::Cos(d, f);
      cx = hn::IfThenElse(is_ell, hn::Mul(sf, ca), cx);
      cy = hn::IfThenElse(is_ell, hn::Mul(sf, sa), cy);
      cz = hn::IfThenElse(is_ell, cf, cz);
    }
  }
  const M swing_out = hn::AndNot(st.invalid, hn::Not(swing_in));
  st.swing_out = swing_out;

  // The excess is psi - f(alpha) for either projection: the angle from a'
  // to the radial point, computed before NEAREST moves c.
  st.swing_excess_deg = zero;
  if (need_excess) {
    // Angle between a' and c: atan2(|a' x c|, a' . c).
    const V kx = hn::MulSub(ay2, cz, hn::Mul(az, cy));
    const V ky = hn::MulSub(az, cx, hn::Mul(ax2, cz));
    const V kz = hn::MulSub(ax2, cy, hn::Mul(ay2, cx));
    const V cr =
        SqrtFast(d, hn::MulAdd(kx, kx, hn::MulAdd(ky, ky, hn::Mul(kz, kz))));
    const V dt = hn::MulAdd(ax2, cx, hn::MulAdd(ay2, cy, hn::Mul(az, cz)));
    st.swing_excess_deg = hn::Mul(Atan2Pos(d, cr, dt), hn::Set(d, kRadToDeg));
  }

  // NEAREST: the closest allowed direction replaces c (scalar, outside lanes).
  if (need_c && proj == Projection::kNearest && !hn::AllFalse(d, swing_out)) {
    constexpr size_t kMax = 16;
    HWY_ALIGN float bx[kMax], by[kMax], bz[kMax], ox[kMax], oy[kMax], oz[kMax];
    HWY_ALIGN int32_t jj[kMax];
    hn::Store(ax2, d, bx), hn::Store(ay2, d, by), hn::Store(az, d, bz);
    hn::Store(cx, d, ox), hn::Store(cy, d, oy), hn::Store(cz, d, oz);
    const size_t N = hn::Lanes(d);
    for (size_t l = 0; l < N; ++l) {
      jj[l] =
          kUniform ? p.j0 : static_cast<int32_t>((p.j0 + l) % cd.joint_count);
    }
    uint64_t bits[1] = {0};
    hn::StoreMaskBits(d, swing_out, reinterpret_cast<uint8_t*>(bits));
    for (size_t l = 0; l < N; ++l) {
      if ((bits[0] >> l) & 1) {
        const float a[3] = {bx[l], by[l], bz[l]};
        float c[3] = {ox[l], oy[l], oz[l]};
        NearestAllowedDirection(cd, jj[l], a, c);
        ox[l] = c[0], oy[l] = c[1], oz[l] = c[2];
      }
    }
    cx = hn::Load(d, ox), cy = hn::Load(d, oy), cz = hn::Load(d, oz);
  }
  if (need_c) {
    // Aim a hair inside: turn c toward z along its meridian by an angle b,
    // c' = (c_xy (1 - b c_z / rho), c_z + b rho), rho = |c_xy| (unit to
    // O(b^2)), so that the rounding of the output cannot leave it outside
    // (the limit is star-shaped around z, so the meridian stays inside).
    const V rho2 = hn::MulAdd(cx, cx, hn::Mul(cy, cy));
    const M far = hn::Gt(rho2, hn::Set(d, 1e-12f));
    const V inv_rho = RSqrt(d, hn::IfThenElse(far, rho2, one));
    const V rho = hn::Mul(rho2, inv_rho);
    const V b = hn::IfThenElseZero(far, hn::Set(d, kInwardBias));
    const V scale = hn::NegMulAdd(hn::Mul(b, cz), inv_rho, one);
    cx = hn::Mul(cx, scale);
    cy = hn::Mul(cy, scale);
    cz = hn::MulAdd(b, rho, cz);
  }
  st.cx = cx;
  st.cy = cy;
  st.cz = cz;
}

/// Stage 3: the twist end and excess, the status byte, and the clamped
/// rotation (step 6).
template <bool kUniform, class Sink>
HWY_INLINE void StageOutput(const CompiledData& cd, const Params<kUniform>& p,
                            const State& st, const Sink& out) {
  const D d;
  const DI di;
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0f), two = hn::Set(d, 2.0f);
  const JointTable& jt = cd.joints;
  const V tz = st.tz, tw = st.tw;
  const M twist_out = st.twist_out, swing_out = st.swing_out;
  const M invalid = st.invalid, renorm = st.renorm;

  // Twist end and excess.
  M to_max = hn::FirstN(d, 0);
  V max_c = zero, max_s = zero, min_c = zero, min_s = zero;
  V ct = zero, st2 = zero;
  if (out.twist_excess() || out.clamped()) {
    ct = hn::MulSub(tw, tw, hn::Mul(tz, tz));
    st2 = hn::Mul(two, hn::Mul(tw, tz));
    max_c = p.F(jt.max_c), max_s = p.F(jt.max_s);
    min_c = p.F(jt.min_c), min_s = p.F(jt.min_s);
    const V dot_max = hn::MulAdd(ct, max_c, hn::Mul(st2, max_s));
    const V dot_min = hn::MulAdd(ct, min_c, hn::Mul(st2, min_s));
    to_max = hn::Or(
        hn::Gt(dot_max, dot_min),
        hn::And(hn::Eq(dot_max, dot_min), hn::Gt(p.F(jt.tie_to_max), zero)));
  }

  if (out.twist_excess()) {
    const V end_c = hn::IfThenElse(to_max, max_c, min_c);
    const V end_s = hn::IfThenElse(to_max, max_s, min_s);
    const V cr = hn::Abs(hn::MulSub(ct, end_s, hn::Mul(st2, end_c)));
    const V dt = hn::MulAdd(ct, end_c, hn::Mul(st2, end_s));
    const V ang = hn::Mul(Atan2Pos(d, cr, dt), hn::Set(d, kRadToDeg));
    out.TwistExcess(hn::IfThenElseZero(twist_out, ang));
  }
  if (out.swing_excess())
    out.SwingExcess(hn::IfThenElseZero(swing_out, st.swing_excess_deg));

  // Status byte.
  VI st_bits = hn::IfThenElseZero(hn::RebindMask(di, swing_out),
                                  hn::Set(di, kStatusSwingOutside));
  st_bits =
      hn::Or(st_bits, hn::IfThenElseZero(hn::RebindMask(di, twist_out),
                                         hn::Set(di, kStatusTwistOutside)));
  st_bits =
      hn::Or(st_bits, hn::IfThenElseZero(hn::RebindMask(di, renorm),
                                         hn::Set(di, kStatusRenormalized)));
  st_bits =
      hn::Or(st_bits, hn::IfThenElseZero(hn::RebindMask(di, invalid),
                                         hn::Set(di, kStatusInvalidInput)));
  out.Status(st_bits);

  if (!out.clamped()) return;
  const Quat4& qin = st.qin;
  const Quat4& qc = st.qc;
  const V cx = st.cx, cy = st.cy, cz = st.cz;
  // Inside: the input itself, renormalized only when flagged.
  Quat4 res{hn::IfThenElse(renorm, qin.x, st.q_raw.x),
            hn::IfThenElse(renorm, qin.y, st.q_raw.y),
            hn::IfThenElse(renorm, qin.z, st.q_raw.z),
            hn::IfThenElse(renorm, qin.w, st.q_raw.w)};
  const M any_out = hn::Or(swing_out, twist_out);
  if (!hn::AllFalse(d, any_out)) {
    // The input's swing = q_c twist^-1 = (t_w x - t_z y, t_w y + t_z x, 0, s).
    V sx = hn::MulSub(tw, qc.x, hn::Mul(tz, qc.y));
    V sy = hn::MulAdd(tw, qc.y, hn::Mul(tz, qc.x));
    V sw = hn::MulAdd(qc.w, tw, hn::Mul(qc.z, tz));
    // The clamped swing: the direct rotation z -> c, (-c_y, c_x, 0, 1 + c_z).
    const V ncw = hn::Add(one, cz);
    const V ninv = RSqrt(
        d, hn::Max(hn::MulAdd(cx, cx, hn::MulAdd(cy, cy, hn::Mul(ncw, ncw))),
                   hn::Set(d, 1e-30f)));
    sx = hn::IfThenElse(swing_out, hn::Mul(hn::Neg(cy), ninv), sx);
    sy = hn::IfThenElse(swing_out, hn::Mul(cx, ninv), sy);
    sw = hn::IfThenElse(swing_out, hn::Mul(ncw, ninv), sw);
    const V tz2 = hn::IfThenElse(
        twist_out,
        hn::IfThenElse(to_max, p.F(jt.clamp_max_z), p.F(jt.clamp_min_z)), tz);
    const V tw2 = hn::IfThenElse(
        twist_out,
        hn::IfThenElse(to_max, p.F(jt.clamp_max_w), p.F(jt.clamp_min_w)), tw);
    // swing' twist' with twist' = (0, 0, t_z', t_w').
    Quat4 r{hn::MulAdd(sx, tw2, hn::Mul(sy, tz2)),
            hn::MulSub(sy, tw2, hn::Mul(sx, tz2)), hn::Mul(sw, tz2),
            hn::Mul(sw, tw2)};
    // Both factors are unit (to ~1e-7), so r is: no renormalization.
    if (p.NeedsFrames(cd)) {
      const Quat4 P{p.F(jt.px), p.F(jt.py), p.F(jt.pz), p.F(jt.pw)};
      const Quat4 C{p.F(jt.cx), p.F(jt.cy), p.F(jt.cz), p.F(jt.cw)};
      r = QMul(QMul(P, r), Conj(C));
    }
    const V dq = hn::MulAdd(
        r.x, qin.x,
        hn::MulAdd(r.y, qin.y, hn::MulAdd(r.z, qin.z, hn::Mul(r.w, qin.w))));
    const V rs = hn::IfThenElseZero(hn::Lt(dq, zero), hn::Set(d, -0.0f));
    res.x = hn::IfThenElse(any_out, hn::Xor(r.x, rs), res.x);
    res.y = hn::IfThenElse(any_out, hn::Xor(r.y, rs), res.y);
    res.z = hn::IfThenElse(any_out, hn::Xor(r.z, rs), res.z);
    res.w = hn::IfThenElse(any_out, hn::Xor(r.w, rs), res.w);
  }
  if (!hn::AllFalse(d, invalid)) {
    res.x = hn::IfThenElse(invalid, p.F(jt.rx), res.x);
    res.y = hn::IfThenElse(invalid, p.F(jt.ry), res.y);
    res.z = hn::IfThenElse(invalid, p.F(jt.rz), res.z);
    res.w = hn::IfThenElse(invalid, p.F(jt.rw), res.w);
  }
  out.Clamped(res);
}

/// Evaluates kB vectors, stage by stage: vector b is quaternions `q[b]` of
/// joints `p[b]`, its results go to `out[b]`.
template <size_t kB, bool kUniform, class Sink>
HWY_INLINE void EvaluateBlock(const CompiledData& cd, const Params<kUniform>* p,
                              const Quat4* q, Projection proj,
                              const Sink* out) {
  State st[kB];
  const bool need_excess = out[0].swing_excess();
  const bool need_c = need_excess || out[0].clamped();
#pragma GCC unroll 4
  for (size_t b = 0; b < kB; ++b) StageInput<kUniform>(cd, p[b], q[b], st[b]);
#pragma GCC unroll 4
  for (size_t b = 0; b < kB; ++b)
    StageSwing<kUniform>(cd, p[b], proj, need_c, need_excess, st[b]);
#pragma GCC unroll 4
  for (size_t b = 0; b < kB; ++b)
    StageOutput<kUniform>(cd, p[b], st[b], out[b]);
}

/// Evaluates one vector of quaternions `q`, lane l of joint p's lane l.
template <bool kUniform, class Sink>
HWY_INLINE void EvaluateVector(const CompiledData& cd,
                               const Params<kUniform>& p, Quat4 q,
                               Projection proj, const Sink& out) {
  EvaluateBlock<1, kUniform, Sink>(cd, &p, &q, proj, &out);
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#endif  // JOINTLIMITS_CORE_SRC_KERNEL_INL_H_ (per target)
