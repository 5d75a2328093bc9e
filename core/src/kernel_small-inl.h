// The small-call path of the evaluation kernel, for every Highway target:
// calls of at most kSmallQuats quaternions (a call per joint, as engines and
// IK solvers make, or one frame of a few joints) in one vector of at most 4
// lanes (AVX2: one quaternion in a full vector, EvaluateOne), through the
// same per-lane stages as the batch loops (kernel-inl.h).
//
/// What a batch needs and one quaternion does not is left out: no stack
/// buffers padded to a full vector, no prefetch, no block of vectors. A call
/// of n < 4 quaternions loads each into a register of its own (the last one
/// repeated into the unused lanes: their results are computed and dropped)
/// and transposes them there; its results leave the same way, lane by lane.
#include <cstddef>
#include <cstdint>

#include "compiled_data.h"
#include "jointlimits/core/evaluate.h"
#include "kernel.h"

#if defined(JOINTLIMITS_CORE_SRC_KERNEL_SMALL_INL_H_) == \
    defined(HWY_TARGET_TOGGLE)
#ifdef JOINTLIMITS_CORE_SRC_KERNEL_SMALL_INL_H_
#undef JOINTLIMITS_CORE_SRC_KERNEL_SMALL_INL_H_
#else
#define JOINTLIMITS_CORE_SRC_KERNEL_SMALL_INL_H_
#endif

#include "hwy/highway.h"
#include "kernel-inl.h"

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {

/// The small path's vectors: 4 lanes (128 bits), or the target's one lane.
using SmallTag = hn::CappedTag<float, kSmallQuats>;

// HWY_SCALAR's vectors have one lane, hence no partial vector and no
// swizzles there.
#if HWY_TARGET != HWY_SCALAR
/// The 4 x 4 transposition between four quaternions (x, y, z, w), one per
/// register, and the four lanes of x, y, z and w: its own inverse.
template <class D>
HWY_INLINE void Transpose4(D d, VecF<D> a, VecF<D> b, VecF<D> c, VecF<D> e,
                           VecF<D>& x, VecF<D>& y, VecF<D>& z, VecF<D>& w) {
  const VecF<D> ab_lo = hn::InterleaveLower(d, a, b);  // a0 b0 a1 b1
  const VecF<D> ce_lo = hn::InterleaveLower(d, c, e);
  const VecF<D> ab_hi = hn::InterleaveUpper(d, a, b);  // a2 b2 a3 b3
  const VecF<D> ce_hi = hn::InterleaveUpper(d, c, e);
  x = hn::ConcatLowerLower(d, ce_lo, ab_lo);  // a0 b0 c0 e0
  y = hn::ConcatUpperUpper(d, ce_lo, ab_lo);
  z = hn::ConcatLowerLower(d, ce_hi, ab_hi);
  w = hn::ConcatUpperUpper(d, ce_hi, ab_hi);
}
#endif  // HWY_TARGET != HWY_SCALAR

/// Which outputs a call asks for (ContiguousSink's predicates), on the
/// caller's EvalOutput.
template <OutputMode kMode>
struct SmallOutputs {
  const EvalOutput* outp;
  bool swing_excess() const {
    return kMode == kAny && outp->swing_excess_deg != nullptr;
  }
  bool twist_excess() const {
    return kMode == kAny && outp->twist_excess_deg != nullptr;
  }
  bool clamped() const {
    if constexpr (kMode == kAny) return outp->clamped != nullptr;
    return kMode == kClampOnly;
  }
};

/// Where the results of one vector go, quaternions from `offset`: every
/// lane, or (n < Lanes) the first n, the others dropped.
template <OutputMode kMode>
struct SmallSink : SmallOutputs<kMode> {
  size_t offset;
  size_t n;
  template <class D>
  HWY_INLINE void Status(D d, hn::Vec<hn::RebindToSigned<D>> bits) const {
    const hn::Rebind<uint8_t, D> du8;
    uint8_t* const st = this->outp->status + offset;
#if HWY_TARGET != HWY_SCALAR
    if (n < hn::Lanes(d)) {
      const hn::Repartition<uint32_t, decltype(du8)> du32;
      const uint32_t word =
          hn::GetLane(hn::BitCast(du32, hn::DemoteTo(du8, bits)));
      for (size_t l = 0; l < n; ++l) {
        st[l] = static_cast<uint8_t>(word >> (8 * l));
      }
      return;
    }
#endif
    hn::StoreU(hn::DemoteTo(du8, bits), du8, st);
  }
  template <class D>
  HWY_INLINE void SwingExcess(D d, VecF<D> v) const {
    Floats(d, v, this->outp->swing_excess_deg + offset);
  }
  template <class D>
  HWY_INLINE void TwistExcess(D d, VecF<D> v) const {
    Floats(d, v, this->outp->twist_excess_deg + offset);
  }
  template <class D>
  HWY_INLINE void Clamped(D d, const Quat4<D>& q) const {
    float* const c = this->outp->clamped + 4 * offset;
#if HWY_TARGET != HWY_SCALAR
    if (n == 1) {
      // Lane 0 of the transposition: (x0, y0, z0, w0).
      const VecF<D> xz = hn::InterleaveLower(d, q.x, q.z);
      const VecF<D> yw = hn::InterleaveLower(d, q.y, q.w);
      hn::StoreU(hn::InterleaveLower(d, xz, yw), d, c);
      return;
    }
    if (n < hn::Lanes(d)) {
      VecF<D> q0, q1, q2, q3;
      Transpose4(d, q.x, q.y, q.z, q.w, q0, q1, q2, q3);
      hn::StoreU(q0, d, c);
      hn::StoreU(q1, d, c + 4);
      if (n > 2) hn::StoreU(q2, d, c + 8);
      return;
    }
#endif
    hn::StoreInterleaved4(q.x, q.y, q.z, q.w, d, c);
  }
  template <class D>
  HWY_INLINE void Floats(D d, VecF<D> v, float* to) const {
#if HWY_TARGET != HWY_SCALAR
    if (n < hn::Lanes(d)) {
      for (size_t l = 0; l < n; ++l) to[l] = hn::ExtractLane(v, l);
      return;
    }
#endif
    hn::StoreU(v, d, to);
  }
};

#if HWY_TARGET == HWY_AVX2 || HWY_TARGET == HWY_AVX3 || \
    HWY_TARGET == HWY_AVX3_DL
/// Where the results of one quaternion in every lane go: lane 0's.
template <OutputMode kMode>
struct OneSink : SmallOutputs<kMode> {
  template <class D>
  HWY_INLINE void Status(D /*d*/, hn::Vec<hn::RebindToSigned<D>> bits) const {
    this->outp->status[0] = static_cast<uint8_t>(hn::GetLane(bits));
  }
  template <class D>
  HWY_INLINE void SwingExcess(D /*d*/, VecF<D> v) const {
    this->outp->swing_excess_deg[0] = hn::GetLane(v);
  }
  template <class D>
  HWY_INLINE void TwistExcess(D /*d*/, VecF<D> v) const {
    this->outp->twist_excess_deg[0] = hn::GetLane(v);
  }
  template <class D>
  HWY_INLINE void Clamped(D /*d*/, const Quat4<D>& q) const {
    float* const c = this->outp->clamped;
    c[0] = hn::GetLane(q.x), c[1] = hn::GetLane(q.y);
    c[2] = hn::GetLane(q.z), c[3] = hn::GetLane(q.w);
  }
};

/// AVX-512: whether one quaternion of a one-joint set goes to 8 lanes (no
/// polygon, or its tables read by permutation there), not 4.
HWY_INLINE bool OneFitsEightLanes(const CompiledData& cd) {
  using D = hn::CappedTag<float, 8>;
  const Params<D, true> p(cd, 0);
  if (p.Scalar<&JointTable::swing_kind>(cd) != kSwingPolygon) return true;
  const PolygonTables t = TablesOf(cd, p);
  return t.bins != 0 && t.edges != 0;
}

/// AVX2 and AVX-512: one quaternion of a one-joint set in every lane of an
/// 8-lane vector, where PolygonSector reads a polygon's tables of up to 24
/// bins and edges by permutation instead of gathers (slow on AVX2 machines,
/// most on AMD's). Measured interleaved, one quaternion per call: on AVX2
/// poly8 0.86x the 4-lane path's time (by CPU time), poly64 (gathers either
/// way) and the ellipse about 1x; on AVX-512 (Intel Xeon, real time) poly8
/// 0.76x and the ellipse 0.97x, poly64 (whose tables need gathers at 8
/// lanes) 1.04x, so that AVX-512 takes 8 lanes only where OneFitsEightLanes
/// (a full 16-lane vector cost 1.15x to 1.2x on poly64 and the ellipse).
template <OutputMode kMode>
HWY_INLINE uint32_t EvaluateOne(const CompiledData& cd,
                                const float* HWY_RESTRICT in, Projection proj,
                                const EvalOutput& out) {
  using D = hn::CappedTag<float, 8>;
  const D d;
  const Params<D, true> p(cd, 0);
  const Quat4<D> q{hn::Set(d, in[0]), hn::Set(d, in[1]), hn::Set(d, in[2]),
                   hn::Set(d, in[3])};
  const OneSink<kMode> sink{{&out}};
  EvaluateBlock<1>(cd, &p, &q, proj, &sink);
  return (out.status[0] & kStatusOutside) != 0;
}
#endif  // HWY_TARGET == HWY_AVX2 || AVX3

/// `count` <= kSmallQuats consecutive quaternions, quaternion i of joint
/// i mod J: one joint in every lane (kUniform, J = 1), or lane l of joint l
/// (mod J). Returns the violating frames (J quaternions each).
template <bool kUniform, OutputMode kMode>
HWY_NOINLINE uint32_t EvaluateSmall(const CompiledData& cd,
                                    const float* HWY_RESTRICT in, size_t count,
                                    Projection proj, const EvalOutput& out) {
  using D = SmallTag;
  const D d;
  const size_t N = hn::Lanes(d);
  const size_t J = cd.joint_count;
  Params<D, kUniform> p(cd, 0);
  Quat4<D> q;
#if HWY_TARGET != HWY_SCALAR
  static_assert(hn::MaxLanes(D()) == kSmallQuats);
  if (count == 1) {
#if HWY_TARGET == HWY_AVX2
    if constexpr (kUniform) return EvaluateOne<kMode>(cd, in, proj, out);
#elif HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
    if constexpr (kUniform) {
      if (OneFitsEightLanes(cd)) return EvaluateOne<kMode>(cd, in, proj, out);
    }
#endif
    q = {hn::Set(d, in[0]), hn::Set(d, in[1]), hn::Set(d, in[2]),
         hn::Set(d, in[3])};
  } else if (count < kSmallQuats) {
    const VecF<D> a = hn::LoadU(d, in), b = hn::LoadU(d, in + 4);
    const VecF<D> c = count > 2 ? hn::LoadU(d, in + 8) : b;
    Transpose4(d, a, b, c, c, q.x, q.y, q.z, q.w);
  } else {
    hn::LoadInterleaved4(d, in, q.x, q.y, q.z, q.w);
  }
  const SmallSink<kMode> sink{{&out}, 0, count};
  EvaluateBlock<1>(cd, &p, &q, proj, &sink);
#else
  // One lane: one quaternion at a time.
  for (size_t i = 0; i < count; i += N) {
    hn::LoadInterleaved4(d, in + 4 * i, q.x, q.y, q.z, q.w);
    const SmallSink<kMode> sink{{&out}, i, N};
    EvaluateBlock<1>(cd, &p, &q, proj, &sink);
    if constexpr (!kUniform) p.j0 = (p.j0 + 1) % static_cast<int32_t>(J);
  }
#endif
  uint32_t violating = 0;
  if constexpr (kUniform) {
    for (size_t i = 0; i < count; ++i) {
      violating += (out.status[i] & kStatusOutside) != 0;
    }
  } else {
    for (size_t i = 0; i < count; i += J) {
      uint8_t any = 0;
      for (size_t j = 0; j < J && j < kSmallQuats; ++j) {
        any |= out.status[i + j];
      }
      violating += (any & kStatusOutside) != 0;
    }
  }
  return violating;
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#endif  // JOINTLIMITS_CORE_SRC_KERNEL_SMALL_INL_H_ (per target)
