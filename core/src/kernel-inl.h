// The per-lane math of the evaluation kernel, for every Highway target: the
// functions one vector of quaternions goes through (kernel_loops-inl.h runs
// them over a batch). Every function takes the vector type D: the batch
// loops use the target's full vectors, the small-batch path 4 lanes.
//
/// Per quaternion q = (x, y, z, w), in lanes: no trigonometric call, no
/// allocation, and on the common path no division or square-root
/// instruction (hardware reciprocal estimates with a Newton step):
///  1. hygiene (CheckInput): a vector whose lanes are all within
///     kNormTolerance of unit goes on as given, since every verdict below is
///     scale-free and ClampedRotation normalizes what it builds; otherwise
///     each lane is normalized, and flagged invalid (non-finite, |q| <
///     kMinNorm: identity) or renormalized;
///  2. q_c = P^-1 q C, then q_c := -q_c if w < 0, or w = 0 and z < 0
///     (ToConstraintFrame);
///  3. swing and twist (Jolt's Quat::GetSwingTwist without its division):
///     with s^2 = z^2 + w^2, r^2 = x^2 + y^2 and h = (xz + wy, yz - wx),
///     q_c = swing twist / s^2 with twist = (0, 0, z, w) and swing =
///     (-h_y, h_x, 0, s^2), and a' = R(q_c) z = (2h, s^2 - r^2) / |q|^2 (the
///     paper's eq. 10); at a half turn (s^2 < kHalfTurnS2) the twist is
///     identity and h = (y, -x);
///  4. the verdicts: TwistInside, PolygonInside (the polygon's edge from
///     PolygonSector), EllipseInside;
///  5. the boundary on h's meridian as a half-angle swing (sin(f/2) u_perp,
///     cos(f/2)) ~ (k1 u_perp, k2), f its polar angle, u = h/|h| (or h
///     itself, where only polygons need it): PolygonBoundary,
///     EllipseInside;
///  6. ClampSwing (that swing turned kInwardBias toward z) and
///     ClampedRotation (swing' twist', twist' the nearer end kClampBiasRad
///     inside, normalized, P q_c' C^-1 in the input's hemisphere).

// Not per target: the tables and the kernel's interface.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <type_traits>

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

template <class D>
using VecF = hn::Vec<D>;
template <class D>
using MaskF = hn::Mask<D>;

/// The most float lanes of any target (AVX-512): stack buffers hold this
/// many quaternions.
constexpr size_t kMaxLanes = 16;
static_assert(HWY_MAX_BYTES / sizeof(float) <= kMaxLanes);

constexpr float kRadToDeg = 57.29577951308232f;
/// How far inside the boundary a clamp aims, in radians of swing (and of
/// twist: the clamp ends in JointTable): a few float roundings of a unit
/// quaternion, so that a clamped rotation re-checks inside.
constexpr float kInwardBias = 1e-6f;
/// Below this s^2 = z^2 + w^2 of q_c (a swing within 1e-10 rad of a half
/// turn) the twist is undefined and taken as identity; it also keeps every
/// product ClampedRotation normalizes far above FLT_MIN.
constexpr float kHalfTurnS2 = 1e-20f;

/// Newton steps after the hardware estimates of 1/x and 1/sqrt(x). x86's
/// estimates have 12 bits (AVX-512: 14): one step gives about 2e-7 relative
/// (AVX-512: 1e-8), enough for a unit output (RSqrt), two the float's
/// precision, which boundary positions need (RSqrtPrecise). Highway's
/// portable estimate (EMU128, SCALAR: about 2e-3) takes two for either.
#if HWY_TARGET == HWY_EMU128 || HWY_TARGET == HWY_SCALAR
constexpr int kNewtonSteps = 2, kPreciseNewtonSteps = 2;
#elif HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
constexpr int kNewtonSteps = 1, kPreciseNewtonSteps = 1;
#else
constexpr int kNewtonSteps = 1, kPreciseNewtonSteps = 2;
#endif

template <class D>
struct Quat4 {
  VecF<D> x, y, z, w;
};

/// The Hamilton product a b (the paper's eq. 1), as fused multiply-adds.
template <class D>
HWY_INLINE Quat4<D> QMul(const Quat4<D>& a, const Quat4<D>& b) {
  Quat4<D> r;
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

template <class D>
HWY_INLINE Quat4<D> Conj(const Quat4<D>& q) {
  return {hn::Neg(q.x), hn::Neg(q.y), hn::Neg(q.z), q.w};
}

template <class D>
HWY_INLINE VecF<D> Norm2(const Quat4<D>& q) {
  return hn::MulAdd(
      q.x, q.x, hn::MulAdd(q.y, q.y, hn::MulAdd(q.z, q.z, hn::Mul(q.w, q.w))));
}

/// 1/sqrt(x) for normal x > 0: the hardware estimate and kSteps of
/// y' = y (1.5 - 0.5 x y^2).
template <int kSteps = kNewtonSteps, class D>
HWY_INLINE VecF<D> RSqrt(D d, VecF<D> x) {
  VecF<D> y = hn::ApproximateReciprocalSqrt(x);
  const VecF<D> hx = hn::Mul(hn::Set(d, 0.5f), x);
  for (int k = 0; k < kSteps; ++k) {
    y = hn::Mul(y, hn::NegMulAdd(hx, hn::Mul(y, y), hn::Set(d, 1.5f)));
  }
  return y;
}

/// 1/sqrt(x) to the float's precision: where it places a boundary.
template <class D>
HWY_INLINE VecF<D> RSqrtPrecise(D d, VecF<D> x) {
  return RSqrt<kPreciseNewtonSteps>(d, x);
}

/// sqrt(x) to the float's precision for normal x > 0: x / sqrt(x) where
/// one Newton step suffices (AVX-512's 14-bit estimate), the square-root
/// unit (correctly rounded, otherwise idle) where it would take two.
template <class D>
HWY_INLINE VecF<D> SqrtPrecise(D d, VecF<D> x) {
  if constexpr (kPreciseNewtonSteps == 1) {
    return hn::Mul(x, RSqrtPrecise(d, x));
  } else {
    return hn::Sqrt(x);
  }
}

/// 1/x for normal x: the hardware estimate and kNewtonSteps of
/// y' = y (2 - x y).
template <class D>
HWY_INLINE VecF<D> Recip(D d, VecF<D> x) {
  VecF<D> y = hn::ApproximateReciprocal(x);
  for (int k = 0; k < kNewtonSteps; ++k) {
    y = hn::Mul(y, hn::NegMulAdd(x, y, hn::Set(d, 2.0f)));
  }
  return y;
}

/// sqrt(x) = x / sqrt(x) for x >= 0, without the (slow) square-root unit;
/// exact 0 at 0, and below FLT_MIN off by a negligible amount.
template <class D>
HWY_INLINE VecF<D> SqrtFast(D d, VecF<D> x) {
  return hn::Mul(x, RSqrt(d, hn::Max(x, hn::Set(d, 1.17549435e-38f))));
}

/// atan2(y, x) for y >= 0 via Highway's atan on [0, 1] (the excess angles
/// only).
template <class D>
HWY_INLINE VecF<D> Atan2Pos(D d, VecF<D> y, VecF<D> x) {
  const VecF<D> ax = hn::Abs(x);
  const VecF<D> mx = hn::Max(ax, y), mn = hn::Min(ax, y);
  const VecF<D> ratio = hn::Min(
      hn::Mul(mn, Recip(d, hn::Max(mx, hn::Set(d, 1e-37f)))), hn::Set(d, 1.0f));
  VecF<D> r = hn::Atan(d, ratio);
  r = hn::IfThenElse(hn::Gt(y, ax), hn::Sub(hn::Set(d, 1.5707963267948966f), r),
                     r);
  r = hn::IfThenElse(hn::Lt(x, hn::Zero(d)),
                     hn::Sub(hn::Set(d, 3.141592653589793f), r), r);
  return r;
}

/// sin(f/2) and cos(f/2) for f in [0, pi], each to about an ulp: x = f/2 in
/// [0, pi/2] is folded to y = min(x, pi/2 - x) in [0, pi/4] (pi/2 in two
/// parts, so y is exact), where Taylor polynomials through y^11 and y^10 are
/// within 2e-10; the two swap back where x > pi/4. No cancellation anywhere
/// in [0, pi]: the ellipse's verdict and its clamped swing both use them.
template <class D>
HWY_INLINE void SinCosHalf(D d, VecF<D> f, VecF<D>& s, VecF<D>& c) {
  using V = VecF<D>;
  const V x = hn::Mul(f, hn::Set(d, 0.5f));
  const MaskF<D> upper = hn::Gt(x, hn::Set(d, 0.78539816339744831f));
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

// ---------------------------------------------------------------------------
// Per-joint parameters and table reads.

/// The position of a column in kFloatColumns or kIntColumns.
template <auto kColumn>
constexpr size_t ColumnIndex() {
  if constexpr (std::is_same_v<decltype(kColumn),
                               AlignedVector<float> JointTable::*>) {
    for (size_t k = 0; k < std::size(kFloatColumns); ++k) {
      if (kFloatColumns[k] == kColumn) return k;
    }
    return std::size(kFloatColumns);
  } else {
    for (size_t k = 0; k < std::size(kIntColumns); ++k) {
      if (kIntColumns[k] == kColumn) return k;
    }
    return std::size(kIntColumns);
  }
}

/// Which joints a vector's lanes hold: one joint in every lane (kUniform),
/// its parameters read from its JointRow (one base register, and a batch's
/// loop points it at a local copy: the kernel's stores, which the compiler
/// must assume may alias any table, cannot change a local, so that its values
/// stay in registers, or one folded load away, instead of being reloaded
/// after every store); or lane l joint j0 + l (mod J), read from the
/// wrap-around copies of the table (compiled_data.h).
template <class D, bool kUniform>
struct Params {
  int32_t j0 = 0;
  const JointRow* row = nullptr;  ///< kUniform: joint j0's

  Params() = default;
  Params(const CompiledData& cd, int32_t j)
      : j0(j), row(kUniform ? &cd.rows[j] : nullptr) {}
  /// A column's value of joint j0 (when uniform, from the row).
  template <auto kColumn>
  HWY_INLINE auto Scalar(const CompiledData& cd) const {
    constexpr size_t k = ColumnIndex<kColumn>();
    if constexpr (std::is_same_v<decltype(kColumn),
                                 AlignedVector<float> JointTable::*>) {
      static_assert(k < std::size(kFloatColumns));
      if constexpr (kUniform) return row->f[k];
    } else {
      static_assert(k < std::size(kIntColumns));
      if constexpr (kUniform) return row->i[k];
    }
    return (cd.joints.*kColumn)[j0];
  }
  /// A column for every lane: broadcast when uniform, else one unaligned
  /// load (lane l: joint j0 + l (mod J)).
  template <auto kColumn>
  HWY_INLINE auto Get(const CompiledData& cd) const {
    if constexpr (std::is_same_v<decltype(kColumn),
                                 AlignedVector<float> JointTable::*>) {
      if constexpr (kUniform) return hn::Set(D(), Scalar<kColumn>(cd));
      return hn::LoadU(D(), (cd.joints.*kColumn).data() + j0);
    } else {
      const hn::RebindToSigned<D> di;
      if constexpr (kUniform) return hn::Set(di, Scalar<kColumn>(cd));
      return hn::LoadU(di, (cd.joints.*kColumn).data() + j0);
    }
  }
  /// Which parts of the kernel this vector needs: with one joint in every
  /// lane, just that joint's swing kind and frames; otherwise the set's.
  HWY_INLINE bool NeedsFrames(const CompiledData& cd) const {
    if constexpr (kUniform) return row->frames != 0;
    return cd.any_frames;
  }
  HWY_INLINE bool NeedsKind(const CompiledData& cd, int32_t kind) const {
    if constexpr (kUniform) return Scalar<&JointTable::swing_kind>(cd) == kind;
    return kind == kSwingPolygon ? cd.any_polygon : cd.any_ellipse;
  }
  /// Lanes of this kind (all or none when uniform).
  HWY_INLINE MaskF<D> IsKind(const CompiledData& cd, int32_t kind) const {
    const D d;
    const hn::RebindToSigned<D> di;
    if constexpr (kUniform) return hn::FirstN(d, hn::Lanes(d));
    return hn::RebindMask(
        d, hn::Eq(Get<&JointTable::swing_kind>(cd), hn::Set(di, kind)));
  }
};

/// A column of a vector's joints: Col<&JointTable::min_z>(cd, p).
template <auto kColumn, class D, bool kUniform>
HWY_INLINE auto Col(const CompiledData& cd, const Params<D, kUniform>& p) {
  return p.template Get<kColumn>(cd);
}

/// Tables of at most this many vectors of D are read with in-register
/// lookups, more with gathers (8-lane vectors: 3 on either target). Measured
/// (jointlimits-bench, one joint, star polygons of n edges, uniform
/// quaternions, same binary with the limit moved): AVX2's permutations beat its
/// gathers up to 24 edges (3 vectors: check 1.08x, clamp 1.14x) and lose from
/// 32 (0.84x, 0.82x; at 64 edges 0.60x); AVX-512's two-table permutations win
/// up to 128 edges (8 vectors: check 1.13x, clamp 0.99x; at 64
/// edges 1.44x, 1.16x).
template <class D>
constexpr size_t MaxTableVectors() {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  if (hn::MaxLanes(D()) == 16) return 8;
#endif
  return 3;
}

/// t[local] per lane from `ntab` consecutive full vectors at t (local in
/// [0, ntab Lanes)): one in-register permutation per vector, no gather (a
/// gather costs about a cycle per lane); on AVX-512 one two-table
/// permutation (vpermi2ps, 32 entries) per pair.
template <class D>
HWY_INLINE VecF<D> TableLookup(D d, const float* HWY_RESTRICT t, size_t ntab,
                               hn::Vec<hn::RebindToSigned<D>> local) {
  using V = VecF<D>;
  const hn::RebindToSigned<D> di;
  const size_t N = hn::Lanes(d);
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  if constexpr (hn::MaxLanes(D()) == 16) {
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
        const MaskF<D> upper = hn::RebindMask(
            d, hn::Gt(local, hn::Set(di, static_cast<int32_t>(k * N) - 1)));
        r = hn::IfThenElse(upper, part, r);
      }
      return r;
    }
  }
#endif
  const auto ix = hn::IndicesFromVec(
      d, hn::And(local, hn::Set(di, static_cast<int32_t>(N - 1))));
  V r = hn::TableLookupLanes(hn::LoadU(d, t), ix);
  for (size_t k = 1; k < ntab; ++k) {
    const MaskF<D> upper = hn::RebindMask(
        d, hn::Gt(local, hn::Set(di, static_cast<int32_t>(k * N) - 1)));
    r = hn::IfThenElse(upper, hn::TableLookupLanes(hn::LoadU(d, t + k * N), ix),
                       r);
  }
  return r;
}

/// How a polygon's tables are read: `bins` and `edges` full vectors of D by
/// permutation (0: by gathers), and its edge count without the wrap-around
/// copies. Permutation needs one joint in every lane of a vector of at least
/// 8 lanes, and tables of at most MaxTableVectors vectors.
struct PolygonTables {
  size_t bins = 0, edges = 0;
  int32_t n_edges = 0;
};

template <class D, bool kUniform>
HWY_INLINE PolygonTables TablesOf(const CompiledData& cd,
                                  const Params<D, kUniform>& p) {
  PolygonTables t;
  if constexpr (kUniform && hn::MaxLanes(D()) >= 8) {
    const size_t N = hn::Lanes(D()), most = MaxTableVectors<D>() * N;
    // The joint's bins: a power of two >= 16.
    const size_t count =
        static_cast<size_t>(p.template Scalar<&JointTable::bin_last>(cd)) + 1;
    if (count <= most) t.bins = count / N;
    // The polygon's own edges, without the wrap-around copies (the walk
    // wraps its index instead): 8 edges are one AVX2 vector, not two.
    t.n_edges = p.template Scalar<&JointTable::edge_span>(cd) - cd.max_walk;
    const size_t n = static_cast<size_t>(t.n_edges);
    if (n <= most) t.edges = (n + N - 1) / N;
  }
  return t;
}

/// The great-circle normal n of the polygon edge whose azimuth sector holds
/// h (step 5 of the method): the pseudo-angle of h (pseudo_angle.h, no
/// atan) picks a bin, the bin its first edge; one cross-product test per
/// vertex the bin holds steps on (vh_(e+1) x h >= 0: h is past the edge's
/// end). The tables are read as TablesOf says.
template <class D, bool kUniform>
HWY_INLINE void PolygonSector(const CompiledData& cd,
                              const Params<D, kUniform>& p, VecF<D> hx,
                              VecF<D> hy, VecF<D>& nx, VecF<D>& ny,
                              VecF<D>& nz) {
  using V = VecF<D>;
  const D d;
  const hn::RebindToSigned<D> di;
  const V zero = hn::Zero(d), two = hn::Set(d, 2.0f);
  const V hxa = hn::Abs(hx), hya = hn::Abs(hy);
  const V den = hn::Max(hn::Add(hxa, hya), hn::Set(d, 1e-37f));
  const V pr = hn::Mul(hy, Recip(d, den));
  const V pa = hn::IfThenElse(
      hn::Lt(hx, zero), hn::Sub(two, pr),
      hn::IfThenElse(hn::Lt(hy, zero), hn::Add(hn::Set(d, 4.0f), pr), pr));
  auto bin = hn::ConvertTo(di, hn::Mul(pa, Col<&JointTable::bin_scale>(cd, p)));
  bin = hn::Max(hn::Min(bin, Col<&JointTable::bin_last>(cd, p)), hn::Zero(di));
  const PolygonTables tables = TablesOf(cd, p);
  const size_t nbins = tables.bins, ntab = tables.edges;
  const int32_t n_edges = tables.n_edges;
  hn::Vec<hn::RebindToSigned<D>> e;
  if (nbins != 0) {
    const float* bt = reinterpret_cast<const float*>(
        cd.bins.data() + p.template Scalar<&JointTable::bin_offset>(cd));
    e = hn::BitCast(di, TableLookup(d, bt, nbins, bin));
  } else {
    e = hn::GatherIndex(di, cd.bins.data(),
                        hn::Add(bin, Col<&JointTable::bin_offset>(cd, p)));
  }
  const EdgeTable& et = cd.edges;
  const auto step_on = [&](V ex, V ey) {
    const MaskF<D> past = hn::Ge(hn::MulSub(ex, hy, hn::Mul(ey, hx)), zero);
    e = hn::Add(e,
                hn::IfThenElseZero(hn::RebindMask(di, past), hn::Set(di, 1)));
  };
  if (ntab != 0) {
    const int32_t base = p.template Scalar<&JointTable::edge_base>(cd);
    e = hn::Sub(e, hn::Set(di, base));
    const hn::RebindToUnsigned<D> du;
    const auto n = hn::Set(du, static_cast<uint32_t>(n_edges));
    for (int32_t k = 0; k < cd.max_walk; ++k) {
      step_on(TableLookup(d, et.ex.data() + base, ntab, e),
              TableLookup(d, et.ey.data() + base, ntab, e));
      // e mod n for e < 2n: as unsigned, e - n wraps above e where e < n.
      const auto eu = hn::BitCast(du, e);
      e = hn::BitCast(di, hn::Min(eu, hn::Sub(eu, n)));
    }
    nx = TableLookup(d, et.nx.data() + base, ntab, e);
    ny = TableLookup(d, et.ny.data() + base, ntab, e);
    nz = TableLookup(d, et.nz.data() + base, ntab, e);
  } else {
    for (int32_t k = 0; k < cd.max_walk; ++k) {
      step_on(hn::GatherIndex(d, et.ex.data(), e),
              hn::GatherIndex(d, et.ey.data(), e));
    }
    nx = hn::GatherIndex(d, et.nx.data(), e);
    ny = hn::GatherIndex(d, et.ny.data(), e);
    nz = hn::GatherIndex(d, et.nz.data(), e);
  }
}

// ---------------------------------------------------------------------------
// The steps of the method, per lane.

/// Step 1, hygiene. True when every lane is within kNormTolerance of unit
/// norm (NaN and infinities are not): q then goes on as given. Otherwise
/// each lane is scaled by its largest component (so that huge components do
/// not overflow) and normalized; `invalid` lanes (non-finite, or |q| <
/// kMinNorm) become identity, `renorm` lanes are those more than
/// kNormTolerance from unit.
template <class D>
HWY_INLINE bool CheckInput(D d, Quat4<D>& q, MaskF<D>& invalid,
                           MaskF<D>& renorm) {
  using V = VecF<D>;
  const V n2 = Norm2(q);
  // ||q| - 1| <= tol  <=>  (1 - tol)^2 <= |q|^2 <= (1 + tol)^2.
  const V lo = hn::Set(d, (1.0f - kNormTolerance) * (1.0f - kNormTolerance));
  const V hi = hn::Set(d, (1.0f + kNormTolerance) * (1.0f + kNormTolerance));
  if (HWY_LIKELY(hn::AllTrue(d, hn::And(hn::Ge(n2, lo), hn::Le(n2, hi))))) {
    invalid = renorm = hn::FirstN(d, 0);
    return true;
  }
  const V one = hn::Set(d, 1.0f);
  const MaskF<D> finite =
      hn::And(hn::And(hn::IsFinite(q.x), hn::IsFinite(q.y)),
              hn::And(hn::IsFinite(q.z), hn::IsFinite(q.w)));
  const V m = hn::Max(hn::Max(hn::Abs(q.x), hn::Abs(q.y)),
                      hn::Max(hn::Abs(q.z), hn::Abs(q.w)));
  const V safe_m =
      hn::IfThenElse(hn::And(finite, hn::Ge(m, hn::Set(d, 1e-30f))), m, one);
  const V inv_m = hn::Div(one, safe_m);
  Quat4<D> u{hn::Mul(q.x, inv_m), hn::Mul(q.y, inv_m), hn::Mul(q.z, inv_m),
             hn::Mul(q.w, inv_m)};
  const V nrm_scaled = hn::Sqrt(Norm2(u));
  const V norm = hn::Mul(nrm_scaled, safe_m);
  invalid =
      hn::Or(hn::Not(finite), hn::Not(hn::Ge(norm, hn::Set(d, kMinNorm))));
  renorm = hn::AndNot(
      invalid, hn::Gt(hn::Abs(hn::Sub(norm, one)), hn::Set(d, kNormTolerance)));
  const V inv_n = hn::Div(one, hn::IfThenElse(invalid, one, nrm_scaled));
  q.x = hn::IfThenZeroElse(invalid, hn::Mul(u.x, inv_n));
  q.y = hn::IfThenZeroElse(invalid, hn::Mul(u.y, inv_n));
  q.z = hn::IfThenZeroElse(invalid, hn::Mul(u.z, inv_n));
  q.w = hn::IfThenElse(invalid, one, hn::Mul(u.w, inv_n));
  return false;
}

/// Step 2: q_c = P^-1 q C (P, C: the joint's unit frames), in the hemisphere
/// w > 0, or w = 0 and z >= 0.
template <class D>
HWY_INLINE Quat4<D> ToConstraintFrame(D d, const Quat4<D>& q, const Quat4<D>* P,
                                      const Quat4<D>* C) {
  Quat4<D> qc = P != nullptr ? QMul(QMul(Conj(*P), q), *C) : q;
  const VecF<D> zero = hn::Zero(d);
  const MaskF<D> flip = hn::Or(hn::Lt(qc.w, zero),
                               hn::And(hn::Eq(qc.w, zero), hn::Lt(qc.z, zero)));
  const VecF<D> sign = hn::IfThenElseZero(flip, hn::Set(d, -0.0f));
  return {hn::Xor(qc.x, sign), hn::Xor(qc.y, sign), hn::Xor(qc.z, sign),
          hn::Xor(qc.w, sign)};
}

/// The twist verdict. (t_z, t_w) is the twist (sin(t/2), cos(t/2)) up to a
/// positive scale, t_w >= 0, so h = t/2 is in [-90, 90] degrees; the range's
/// ends come as (sin, cos) of their halves (min_z, min_w), (max_z, max_w).
/// h >= h_min  <=>  sin(h - h_min) = t_z min_w - t_w min_z >= 0, and
/// h <= h_max  <=>  sin(h_max - h) = max_z t_w - max_w t_z >= 0: no atan,
/// scale-free, well conditioned even near t = 180, which (t_w = 0) is also
/// -180: inside a range that starts at -180 (`at_neg180` > 0).
template <class D>
HWY_INLINE MaskF<D> TwistInside(D d, VecF<D> tz, VecF<D> tw, VecF<D> min_z,
                                VecF<D> min_w, VecF<D> max_z, VecF<D> max_w,
                                VecF<D> at_neg180) {
  const VecF<D> zero = hn::Zero(d);
  return hn::Or(
      hn::And(hn::Ge(hn::MulSub(tz, min_w, hn::Mul(tw, min_z)), zero),
              hn::Ge(hn::MulSub(max_z, tw, hn::Mul(max_w, tz)), zero)),
      hn::And(hn::Eq(tw, zero), hn::Gt(at_neg180, zero)));
}

/// The twist end a clamp goes to, the nearer around the circle: cos(t - max)
/// > cos(t - min), and as cos(t - max) - cos(t - min) =
/// 2 sin(t - mid) sin((max - min)/2) with mid = (min + max)/2 and the second
/// factor > 0, the sign of sin(t - mid) = sin t cos mid - cos t sin mid
/// ((ct, st) = (cos t, sin t) up to a positive scale); an exact tie goes
/// where `tie_to_max` > 0 says.
template <class D>
HWY_INLINE MaskF<D> TwistToMax(D d, VecF<D> ct, VecF<D> st, VecF<D> mid_c,
                               VecF<D> mid_s, VecF<D> tie_to_max) {
  const VecF<D> zero = hn::Zero(d);
  const VecF<D> side = hn::MulSub(st, mid_c, hn::Mul(ct, mid_s));
  return hn::Or(hn::Gt(side, zero),
                hn::And(hn::Eq(side, zero), hn::Gt(tie_to_max, zero)));
}

/// The polygon verdict: a' is inside iff a' . n >= 0, n the great-circle
/// normal of the edge whose sector holds a' (Liu & Prakash's spherical
/// polygon). With a'/2 = (h, az_half), az_half = (s^2 - r^2)/2 (the swing
/// quaternion's form of the 2c(s_y n_x - s_x n_y) + (c^2 - r^2) n_z):
/// the sign of a polynomial in q, no square root, no division.
template <class D>
HWY_INLINE MaskF<D> PolygonInside(D d, VecF<D> hx, VecF<D> hy, VecF<D> az_half,
                                  VecF<D> nx, VecF<D> ny, VecF<D> nz) {
  return hn::Ge(hn::MulAdd(hx, nx, hn::MulAdd(hy, ny, hn::Mul(az_half, nz))),
                hn::Zero(d));
}

/// The polygon's boundary on the meridian of azimuth u (any length, u2 =
/// |u|^2: h itself needs no normalization), as the half-angle swing that
/// takes z there: its polar angle f solves sin f (n_xy . u/|u|) + cos f n_z
/// = 0, i.e. with b = n_xy . u and dd = sqrt(b^2 + n_z^2 u2) (the meridian
/// plane, normal z x u, meeting the edge plane),
/// tan(f/2) = (b + dd) / (n_z |u|) = n_z |u| / (dd - b).
/// Returns tan(f/2) = k1 |u| / k2 in the form without cancellation (b >= 0:
/// k1 = b + dd, k2 = n_z u2; else k1 = n_z, k2 = dd - b), with one
/// square root. n_z > 0: +z is inside every polygon.
template <class D>
HWY_INLINE void PolygonBoundary(D d, VecF<D> ux, VecF<D> uy, VecF<D> u2,
                                VecF<D> nx, VecF<D> ny, VecF<D> nz, VecF<D>& k1,
                                VecF<D>& k2) {
  const VecF<D> b = hn::MulAdd(nx, ux, hn::Mul(ny, uy));
  const VecF<D> dd =
      SqrtPrecise(d, hn::MulAdd(b, b, hn::Mul(hn::Mul(nz, nz), u2)));
  const MaskF<D> ahead = hn::Ge(b, hn::Zero(d));
  k1 = hn::IfThenElse(ahead, hn::Add(b, dd), nz);
  k2 = hn::IfThenElse(ahead, hn::Mul(nz, u2), hn::Sub(dd, b));
}

/// The ellipse verdict (half angles a, b about x and y): the boundary's polar
/// angle at the azimuth u = h/|h| is f = (u_x^2 / a^2 + u_y^2 / b^2)^-1/2,
/// and a' is inside iff psi <= f, psi = 2 atan2(r, s) its polar angle:
/// tan(psi/2) = r/s <= tan(f/2)  <=>  r^2 cos^2(f/2) <= s^2 sin^2(f/2), with
/// SinCosHalf; no atan, no square root of r or s. The boundary's half-angle
/// swing is then (k1, k2) = (sin(f/2), cos(f/2)).
template <class D>
HWY_INLINE MaskF<D> EllipseInside(D d, VecF<D> ux, VecF<D> uy, VecF<D> r2,
                                  VecF<D> s2, VecF<D> inv_a2, VecF<D> inv_b2,
                                  VecF<D>& k1, VecF<D>& k2) {
  const VecF<D> qe =
      hn::MulAdd(hn::Mul(ux, ux), inv_a2, hn::Mul(hn::Mul(uy, uy), inv_b2));
  // Lanes of other kinds have qe = 0: any f.
  const VecF<D> f = RSqrtPrecise(
      d, hn::IfThenElse(hn::Eq(qe, hn::Zero(d)), hn::Set(d, 1.0f), qe));
  SinCosHalf(d, f, k1, k2);
  return hn::Le(hn::Mul(r2, hn::Mul(k2, k2)), hn::Mul(s2, hn::Mul(k1, k1)));
}

/// The azimuth of h as a unit vector ((1, 0) where h ~ 0: a' at a pole,
/// where no azimuth is needed; below 1e-36 the reciprocal square-root
/// estimate of a denormal is not finite).
template <class D>
HWY_INLINE void UnitAzimuth(D d, VecF<D> hx, VecF<D> hy, VecF<D>& ux,
                            VecF<D>& uy) {
  const VecF<D> h2 = hn::MulAdd(hx, hx, hn::Mul(hy, hy));
  const MaskF<D> flat = hn::Lt(h2, hn::Set(d, 1e-36f));
  const VecF<D> inv =
      RSqrtPrecise(d, hn::IfThenElse(flat, hn::Set(d, 1.0f), h2));
  ux = hn::IfThenElse(flat, hn::Set(d, 1.0f), hn::Mul(hx, inv));
  uy = hn::IfThenZeroElse(flat, hn::Mul(hy, inv));
}

/// The clamped swing: the boundary's half-angle swing (k1 u_perp, k2),
/// u_perp = z x u = (-u_y, u_x) (u of any length, u2 = |u|^2: tan(f/2) =
/// k1 |u| / k2), turned kInwardBias toward z about the same axis, i.e.
/// (k1 |u|, k2) rotated by -kInwardBias/2: the limit is star-shaped about z,
/// so the meridian inside the boundary is inside, and the rounding of the
/// output cannot leave it outside. |u| of the bias is the 12-bit estimate
/// (the bias need not be exact, the azimuth and f are; a lane's formula
/// depends on its u2 alone, so that all paths round alike), and (k1, k2) are
/// first scaled by its 1/|u|^2, so that the swing's norm stays far from
/// underflow where h is tiny (near a half turn). Returns (x, y, w) of the swing
/// up to scale (z = 0). The one place the clamp's formula lives, with
/// PolygonBoundary and EllipseInside's (k1, k2).
template <class D>
HWY_INLINE void ClampSwing(D d, VecF<D> ux, VecF<D> uy, VecF<D> u2, VecF<D> k1,
                           VecF<D> k2, VecF<D>& sx, VecF<D>& sy, VecF<D>& sw) {
  const VecF<D> sb = hn::Set(d, 0.5f * kInwardBias);  // sin(b/2)
  // Unit lanes (u2 = 1 exactly: the ellipse's) take |u| = 1 itself.
  const MaskF<D> unit = hn::Eq(u2, hn::Set(d, 1.0f));
  const VecF<D> inv_len =
      hn::IfThenElse(unit, hn::Set(d, 1.0f), hn::ApproximateReciprocalSqrt(u2));
  const VecF<D> g = hn::Mul(inv_len, inv_len);
  k1 = hn::Mul(k1, g), k2 = hn::Mul(k2, g);
  const VecF<D> sb_x = hn::Mul(sb, inv_len);  // sin(b/2) / |u|
  const VecF<D> sb_w = hn::Mul(sb_x, u2);     // sin(b/2) |u|
  const VecF<D> k1b = hn::NegMulAdd(k2, sb_x, k1);
  sw = hn::MulAdd(k1, sb_w, k2);
  sx = hn::Neg(hn::Mul(k1b, uy));
  sy = hn::Mul(k1b, ux);
}

/// Step 6: the rotation swing' twist' with swing' = (sx, sy, 0, sw) and
/// twist' = (0, 0, tz, tw), both up to scale, normalized by one reciprocal
/// square root of |swing'|^2 |twist'|^2, out of the constraint frame
/// (P q_c' C^-1) and into the hemisphere of `q`.
template <class D>
HWY_INLINE Quat4<D> ClampedRotation(D d, VecF<D> sx, VecF<D> sy, VecF<D> sw,
                                    VecF<D> tz, VecF<D> tw, const Quat4<D>* P,
                                    const Quat4<D>* C, const Quat4<D>& q) {
  Quat4<D> r{hn::MulAdd(sx, tw, hn::Mul(sy, tz)),
             hn::MulSub(sy, tw, hn::Mul(sx, tz)), hn::Mul(sw, tz),
             hn::Mul(sw, tw)};
  const VecF<D> n2 =
      hn::Mul(hn::MulAdd(sx, sx, hn::MulAdd(sy, sy, hn::Mul(sw, sw))),
              hn::MulAdd(tz, tz, hn::Mul(tw, tw)));
  if (P != nullptr) r = QMul(QMul(*P, r), Conj(*C));
  // The input's hemisphere: the scale takes the sign of r . q.
  const VecF<D> dq = hn::MulAdd(
      r.x, q.x, hn::MulAdd(r.y, q.y, hn::MulAdd(r.z, q.z, hn::Mul(r.w, q.w))));
  const VecF<D> scale = hn::Xor(
      RSqrt(d, n2), hn::And(dq, hn::BitCast(d, hn::Set(hn::RebindToSigned<D>(),
                                                       int32_t{INT32_MIN}))));
  return {hn::Mul(r.x, scale), hn::Mul(r.y, scale), hn::Mul(r.z, scale),
          hn::Mul(r.w, scale)};
}

// ---------------------------------------------------------------------------
// The stages one vector goes through, and where its results go.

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
  template <class D>
  HWY_INLINE void Status(D d, hn::Vec<hn::RebindToSigned<D>> bits) const {
    const hn::Rebind<uint8_t, D> du8;
    hn::StoreU(hn::DemoteTo(du8, bits), du8, outp->status + offset);
  }
  template <class D>
  HWY_INLINE void SwingExcess(D d, VecF<D> v) const {
    hn::StoreU(v, d, outp->swing_excess + offset);
  }
  template <class D>
  HWY_INLINE void TwistExcess(D d, VecF<D> v) const {
    hn::StoreU(v, d, outp->twist_excess + offset);
  }
  template <class D>
  HWY_INLINE void Clamped(D d, const Quat4<D>& q) const {
    hn::StoreInterleaved4(q.x, q.y, q.z, q.w, d, outp->clamped + 4 * offset);
  }
};

/// The values one vector carries from stage to stage. The kernel runs each
/// stage over a block of vectors before the next (EvaluateBlock), so that the
/// long dependency chains of one vector (reciprocal square roots, then the
/// dependent table lookups of a polygon) overlap with those of the others
/// instead of stalling the core.
template <class D>
struct State {
  Quat4<D> q_raw;  ///< the input as given
  Quat4<D> q;      ///< q_raw, or normalized (identity where invalid)
  bool plain;      ///< every lane within kNormTolerance of unit: q = q_raw
  MaskF<D> invalid, renorm;
  VecF<D> s2, r2;  ///< z^2 + w^2 and x^2 + y^2 of q_c
  VecF<D> tz, tw;  ///< the twist (0, 0, t_z, t_w) up to scale
  /// The meridian's direction h (a' = (2h, s^2 - r^2) up to scale); at a
  /// half turn, where a' = -z has none, (y, -x) from the swing axis.
  VecF<D> hx, hy;
  MaskF<D> half_turn;  ///< s^2 < kHalfTurnS2: h is (y, -x), a' is -z
  VecF<D> sw_in;       ///< w of the input's swing (-h_y, h_x, 0, sw_in)
  MaskF<D> twist_out, swing_out;
  /// The clamped swing's azimuth u: unit, or h itself where only polygons
  /// need it; u2 = |u|^2.
  VecF<D> ux, uy, u2;
  VecF<D> k1, k2;  ///< its boundary's half angle: tan(f/2) = k1 |u| / k2
  VecF<D> swing_excess_deg;
};

/// Stage 1: hygiene, the constraint frame, the twist verdict and a'.
template <class D, bool kUniform>
HWY_INLINE void StageInput(const CompiledData& cd, const Params<D, kUniform>& p,
                           const Quat4<D>& q, State<D>& st) {
  using V = VecF<D>;
  const D d;
  st.q_raw = q;
  st.q = q;
  st.plain = CheckInput(d, st.q, st.invalid, st.renorm);
  Quat4<D> qc;
  if (p.NeedsFrames(cd)) {
    const Quat4<D> P{Col<&JointTable::px>(cd, p), Col<&JointTable::py>(cd, p),
                     Col<&JointTable::pz>(cd, p), Col<&JointTable::pw>(cd, p)};
    const Quat4<D> C{Col<&JointTable::cx>(cd, p), Col<&JointTable::cy>(cd, p),
                     Col<&JointTable::cz>(cd, p), Col<&JointTable::cw>(cd, p)};
    qc = ToConstraintFrame(d, st.q, &P, &C);
  } else {
    qc = ToConstraintFrame<D>(d, st.q, nullptr, nullptr);
  }
  st.s2 = hn::MulAdd(qc.z, qc.z, hn::Mul(qc.w, qc.w));
  st.r2 = hn::MulAdd(qc.x, qc.x, hn::Mul(qc.y, qc.y));
  const MaskF<D> half_turn = hn::Lt(st.s2, hn::Set(d, kHalfTurnS2));
  st.half_turn = half_turn;
  st.sw_in = hn::IfThenElse(half_turn, qc.w, st.s2);
  st.tz = hn::IfThenZeroElse(half_turn, qc.z);
  st.tw = hn::IfThenElse(half_turn, hn::Set(d, 1.0f), qc.w);
  const MaskF<D> twist_in = TwistInside(
      d, st.tz, st.tw, Col<&JointTable::min_z>(cd, p),
      Col<&JointTable::min_w>(cd, p), Col<&JointTable::max_z>(cd, p),
      Col<&JointTable::max_w>(cd, p), Col<&JointTable::min_at_neg180>(cd, p));
  st.twist_out = hn::AndNot(st.invalid, hn::Not(twist_in));
  // h is the meridian's direction: at a half turn a' = -z has none, and the
  // swing axis (x, y) gives it, h = (y, -x).
  const V hx = hn::MulAdd(qc.x, qc.z, hn::Mul(qc.w, qc.y));
  const V hy = hn::MulSub(qc.y, qc.z, hn::Mul(qc.w, qc.x));
  st.hx = hn::IfThenElse(half_turn, qc.y, hx);
  st.hy = hn::IfThenElse(half_turn, hn::Neg(qc.x), hy);
}

/// The swing excess, psi - f(alpha) for either projection (NEAREST's
/// distance is not the product's excess): with tan(psi/2) = r/s and
/// tan(f/2) = k1/k2, psi - f = 2 atan2(r k2 - s k1, s k2 + r k1).
template <class D>
HWY_INLINE VecF<D> SwingExcessDeg(D d, const State<D>& st, VecF<D> k1,
                                  VecF<D> k2) {
  const VecF<D> r = SqrtFast(d, st.r2), s = SqrtFast(d, st.s2);
  const VecF<D> y = hn::Max(hn::MulSub(r, k2, hn::Mul(s, k1)), hn::Zero(d));
  const VecF<D> x = hn::MulAdd(s, k2, hn::Mul(r, k1));
  return hn::Mul(Atan2Pos(d, y, x), hn::Set(d, 2.0f * kRadToDeg));
}

/// NEAREST: the closest allowed direction c of every outside lane
/// (NearestAllowedDirection, scalar, from the radial point) replaces the
/// boundary: u = c_xy / |c_xy|, tan(f/2) = |c_xy| / (1 + c_z) =
/// (1 - c_z) / |c_xy|.
template <class D, bool kUniform>
HWY_NOINLINE void NearestBoundary(const CompiledData& cd, int32_t j0,
                                  State<D>& st) {
  const D d;
  HWY_ALIGN float hx[kMaxLanes], hy[kMaxLanes], az[kMaxLanes];
  HWY_ALIGN float ux[kMaxLanes], uy[kMaxLanes], u2[kMaxLanes];
  HWY_ALIGN float k1[kMaxLanes], k2[kMaxLanes];
  hn::Store(st.hx, d, hx), hn::Store(st.hy, d, hy);
  hn::Store(hn::Sub(st.s2, st.r2), d, az);
  hn::Store(st.ux, d, ux), hn::Store(st.uy, d, uy), hn::Store(st.u2, d, u2);
  hn::Store(st.k1, d, k1), hn::Store(st.k2, d, k2);
  uint64_t bits = 0, half_bits = 0;
  hn::StoreMaskBits(d, st.swing_out, reinterpret_cast<uint8_t*>(&bits));
  hn::StoreMaskBits(d, st.half_turn, reinterpret_cast<uint8_t*>(&half_bits));
  for (size_t l = 0; l < hn::Lanes(d); ++l) {
    if (((bits >> l) & 1) == 0) continue;
    const bool half = ((half_bits >> l) & 1) != 0;
    const int32_t j =
        kUniform ? j0 : static_cast<int32_t>((j0 + l) % cd.joint_count);
    // a' (at a half turn -z: h is then the meridian's direction only).
    const float a[3] = {half ? 0.0f : 2.0f * hx[l], half ? 0.0f : 2.0f * hy[l],
                        az[l]};
    // The radial point: polar angle f at azimuth u (made unit).
    const float len = std::sqrt(u2[l]);
    const float kk1 = k1[l] * len;
    const float n = kk1 * kk1 + k2[l] * k2[l];
    const float sf = 2.0f * kk1 * k2[l] / (n * len);
    float c[3] = {sf * ux[l], sf * uy[l], (k2[l] * k2[l] - kk1 * kk1) / n};
    NearestAllowedDirection(cd, j, a, c);
    const float rho = std::sqrt(c[0] * c[0] + c[1] * c[1]);
    ux[l] = rho > 1e-30f ? c[0] / rho : 1.0f;
    uy[l] = rho > 1e-30f ? c[1] / rho : 0.0f;
    k1[l] = c[2] >= 0.0f ? rho : 1.0f - c[2];
    k2[l] = c[2] >= 0.0f ? 1.0f + c[2] : rho;
    u2[l] = 1.0f;
  }
  st.ux = hn::Load(d, ux), st.uy = hn::Load(d, uy), st.u2 = hn::Load(d, u2);
  st.k1 = hn::Load(d, k1), st.k2 = hn::Load(d, k2);
}

/// Stage 2: the swing verdict, and where some output needs it
/// (`need_boundary`: the clamped rotation or the excess) and some lane is
/// outside, the boundary on h's meridian and the swing excess; NEAREST then
/// moves the boundary to the closest allowed direction.
template <class D, bool kUniform>
HWY_INLINE void StageSwing(const CompiledData& cd, const Params<D, kUniform>& p,
                           Projection proj, bool need_boundary,
                           bool need_excess, State<D>& st) {
  using V = VecF<D>;
  const D d;
  const V hx = st.hx, hy = st.hy;
  MaskF<D> swing_in = hn::FirstN(d, hn::Lanes(d));  // none: all inside
  st.ux = st.uy = st.k1 = st.k2 = hn::Zero(d);
  V nx = hn::Zero(d), ny = nx, nz = nx;
  const bool polygon = p.NeedsKind(cd, kSwingPolygon);
  const bool ellipse = p.NeedsKind(cd, kSwingEllipse);
  st.u2 = hn::Set(d, 1.0f);
  MaskF<D> is_poly = hn::FirstN(d, 0), is_ell = hn::FirstN(d, 0);
  if (polygon) {
    PolygonSector(cd, p, hx, hy, nx, ny, nz);
    // a'/2 = (h, (s^2 - r^2)/2), at a half turn -z/2.
    const V az_half = hn::Mul(hn::Sub(st.s2, st.r2), hn::Set(d, 0.5f));
    const MaskF<D> in = PolygonInside(d, hn::IfThenZeroElse(st.half_turn, hx),
                                      hn::IfThenZeroElse(st.half_turn, hy),
                                      az_half, nx, ny, nz);
    is_poly = p.IsKind(cd, kSwingPolygon);
    swing_in = kUniform ? in : hn::Or(in, hn::Not(is_poly));
  }
  V ek1 = hn::Zero(d), ek2 = hn::Zero(d);
  if (ellipse) {
    UnitAzimuth(d, hx, hy, st.ux, st.uy);
    const MaskF<D> in = EllipseInside(
        d, st.ux, st.uy, st.r2, st.s2, Col<&JointTable::inv_a2>(cd, p),
        Col<&JointTable::inv_b2>(cd, p), ek1, ek2);
    is_ell = p.IsKind(cd, kSwingEllipse);
    swing_in = kUniform ? in : hn::And(swing_in, hn::Or(in, hn::Not(is_ell)));
  }
  st.swing_out = hn::AndNot(st.invalid, hn::Not(swing_in));
  st.swing_excess_deg = hn::Zero(d);
  if (!need_boundary || hn::AllFalse(d, st.swing_out)) return;
  if (polygon) {
    // The polygon's lanes take h itself as u, whatever else the vector
    // holds (every path rounds them alike); the floor keeps ClampSwing's
    // estimate finite where h = 0, a lane inside.
    const V h2 =
        hn::Max(hn::MulAdd(hx, hx, hn::Mul(hy, hy)), hn::Set(d, 1e-30f));
    PolygonBoundary(d, hx, hy, h2, nx, ny, nz, st.k1, st.k2);
    if (ellipse) {
      st.ux = hn::IfThenElse(is_ell, st.ux, hx);
      st.uy = hn::IfThenElse(is_ell, st.uy, hy);
      st.u2 = hn::IfThenElse(is_ell, st.u2, h2);
    } else {
      st.ux = hx, st.uy = hy, st.u2 = h2;
    }
  }
  if (ellipse) {
    st.k1 = polygon ? hn::IfThenElse(is_ell, ek1, st.k1) : ek1;
    st.k2 = polygon ? hn::IfThenElse(is_ell, ek2, st.k2) : ek2;
  }
  if (need_excess) {
    const V k1_unit = hn::Mul(st.k1, hn::Sqrt(st.u2));
    st.swing_excess_deg =
        hn::IfThenElseZero(st.swing_out, SwingExcessDeg(d, st, k1_unit, st.k2));
  }
  if (proj == Projection::kNearest) {
    // Through a copy: were the state's address to escape into the call, the
    // whole state would live in memory on every path.
    State<D> nearest = st;
    // The joint index only: the row's address must not escape (Params).
    NearestBoundary<D, kUniform>(cd, p.j0, nearest);
    st.ux = nearest.ux, st.uy = nearest.uy, st.u2 = nearest.u2;
    st.k1 = nearest.k1, st.k2 = nearest.k2;
  }
}

/// Stage 3: the twist end and excess, the status byte, and the clamped
/// rotation (step 6): a vector whose lanes are all inside skips the clamp.
template <class D, bool kUniform, class Sink>
HWY_INLINE void StageOutput(const CompiledData& cd,
                            const Params<D, kUniform>& p, const State<D>& st,
                            const Sink& out) {
  using V = VecF<D>;
  const D d;
  const hn::RebindToSigned<D> di;
  const V zero = hn::Zero(d);
  const V tz = st.tz, tw = st.tw;
  const MaskF<D> twist_out = st.twist_out, swing_out = st.swing_out;
  const MaskF<D> any_out = hn::Or(swing_out, twist_out);
  const bool some_out = !hn::AllFalse(d, any_out);
  const bool some_twist_out = !hn::AllFalse(d, twist_out);

  // (cos t, sin t) = (t_w^2 - t_z^2, 2 t_w t_z) up to scale.
  MaskF<D> to_max = hn::FirstN(d, 0);
  V ct = zero, st2 = zero;
  if (out.twist_excess() || (out.clamped() && some_twist_out)) {
    ct = hn::MulSub(tw, tw, hn::Mul(tz, tz));
    st2 = hn::Mul(hn::Add(tw, tw), tz);
    to_max = TwistToMax(d, ct, st2, Col<&JointTable::mid_c>(cd, p),
                        Col<&JointTable::mid_s>(cd, p),
                        Col<&JointTable::tie_to_max>(cd, p));
  }
  if (out.twist_excess()) {
    const V end_c = hn::IfThenElse(to_max, Col<&JointTable::max_c>(cd, p),
                                   Col<&JointTable::min_c>(cd, p));
    const V end_s = hn::IfThenElse(to_max, Col<&JointTable::max_s>(cd, p),
                                   Col<&JointTable::min_s>(cd, p));
    const V cr = hn::Abs(hn::MulSub(ct, end_s, hn::Mul(st2, end_c)));
    const V dt = hn::MulAdd(ct, end_c, hn::Mul(st2, end_s));
    const V ang = hn::Mul(Atan2Pos(d, cr, dt), hn::Set(d, kRadToDeg));
    out.TwistExcess(d, hn::IfThenElseZero(twist_out, ang));
  }
  if (out.swing_excess()) out.SwingExcess(d, st.swing_excess_deg);

  // Status byte.
  const auto bit = [&](MaskF<D> m, uint8_t b) {
    return hn::IfThenElseZero(hn::RebindMask(di, m), hn::Set(di, b));
  };
  auto st_bits = hn::Or(bit(swing_out, kStatusSwingOutside),
                        bit(twist_out, kStatusTwistOutside));
  if (!st.plain) {
    st_bits = hn::Or(st_bits, hn::Or(bit(st.renorm, kStatusRenormalized),
                                     bit(st.invalid, kStatusInvalidInput)));
  }
  out.Status(d, st_bits);

  if (!out.clamped()) return;
  // Inside: the input itself, renormalized only when flagged.
  Quat4<D> res = st.q_raw;
  if (!st.plain) {
    res = {hn::IfThenElse(st.renorm, st.q.x, res.x),
           hn::IfThenElse(st.renorm, st.q.y, res.y),
           hn::IfThenElse(st.renorm, st.q.z, res.z),
           hn::IfThenElse(st.renorm, st.q.w, res.w)};
  }
  if (some_out) {
    // swing' = the clamped swing, or the input's (-h_y, h_x, 0, s^2);
    // twist' = the twist end, or the input's.
    V sx = hn::Neg(st.hy), sy = st.hx, sw = st.sw_in;
    if (!hn::AllFalse(d, swing_out)) {
      V cx, cy, cw;
      ClampSwing(d, st.ux, st.uy, st.u2, st.k1, st.k2, cx, cy, cw);
      sx = hn::IfThenElse(swing_out, cx, sx);
      sy = hn::IfThenElse(swing_out, cy, sy);
      sw = hn::IfThenElse(swing_out, cw, sw);
    }
    V tz2 = tz, tw2 = tw;
    if (some_twist_out) {
      tz2 = hn::IfThenElse(
          twist_out,
          hn::IfThenElse(to_max, Col<&JointTable::clamp_max_z>(cd, p),
                         Col<&JointTable::clamp_min_z>(cd, p)),
          tz);
      tw2 = hn::IfThenElse(
          twist_out,
          hn::IfThenElse(to_max, Col<&JointTable::clamp_max_w>(cd, p),
                         Col<&JointTable::clamp_min_w>(cd, p)),
          tw);
    }
    Quat4<D> r;
    if (p.NeedsFrames(cd)) {
      const Quat4<D> P{Col<&JointTable::px>(cd, p), Col<&JointTable::py>(cd, p),
                       Col<&JointTable::pz>(cd, p),
                       Col<&JointTable::pw>(cd, p)};
      const Quat4<D> C{Col<&JointTable::cx>(cd, p), Col<&JointTable::cy>(cd, p),
                       Col<&JointTable::cz>(cd, p),
                       Col<&JointTable::cw>(cd, p)};
      r = ClampedRotation(d, sx, sy, sw, tz2, tw2, &P, &C, st.q);
    } else {
      r = ClampedRotation<D>(d, sx, sy, sw, tz2, tw2, nullptr, nullptr, st.q);
    }
    res = {hn::IfThenElse(any_out, r.x, res.x),
           hn::IfThenElse(any_out, r.y, res.y),
           hn::IfThenElse(any_out, r.z, res.z),
           hn::IfThenElse(any_out, r.w, res.w)};
  }
  if (!st.plain && !hn::AllFalse(d, st.invalid)) {
    res.x = hn::IfThenElse(st.invalid, Col<&JointTable::rx>(cd, p), res.x);
    res.y = hn::IfThenElse(st.invalid, Col<&JointTable::ry>(cd, p), res.y);
    res.z = hn::IfThenElse(st.invalid, Col<&JointTable::rz>(cd, p), res.z);
    res.w = hn::IfThenElse(st.invalid, Col<&JointTable::rw>(cd, p), res.w);
  }
  out.Clamped(d, res);
}

/// Evaluates kB vectors, stage by stage: vector b is quaternions `q[b]` of
/// joints `p[b]`, its results go to `out[b]`.
template <size_t kB, class D, bool kUniform, class Sink>
HWY_INLINE void EvaluateBlock(const CompiledData& cd,
                              const Params<D, kUniform>* p, const Quat4<D>* q,
                              Projection proj, const Sink* out,
                              size_t p_stride = 1) {
  State<D> st[kB];
  const bool need_excess = out[0].swing_excess();
  const bool need_boundary = need_excess || out[0].clamped();
#pragma GCC unroll 4
  for (size_t b = 0; b < kB; ++b) StageInput(cd, p[b * p_stride], q[b], st[b]);
#pragma GCC unroll 4
  for (size_t b = 0; b < kB; ++b) {
    StageSwing(cd, p[b * p_stride], proj, need_boundary, need_excess, st[b]);
  }
#pragma GCC unroll 4
  for (size_t b = 0; b < kB; ++b) {
    StageOutput(cd, p[b * p_stride], st[b], out[b]);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#endif  // JOINTLIMITS_CORE_SRC_KERNEL_INL_H_ (per target)
