// The evaluation kernel's loops over a batch, for every Highway target: the
// contiguous loop (one joint, or per-lane joints), the joint-major
// transposition of many-joint frames, the tails and the prefetches (the
// small-call path: kernel_small-inl.h). Templated on the output mode;
// kernel_check.cc, kernel_clamp.cc and kernel_any.cc each compile one mode, so
// that the three compile in parallel.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "compiled_data.h"
#include "jointlimits/core/evaluate.h"
#include "kernel.h"

#if defined(JOINTLIMITS_CORE_SRC_KERNEL_LOOPS_INL_H_) == \
    defined(HWY_TARGET_TOGGLE)
#ifdef JOINTLIMITS_CORE_SRC_KERNEL_LOOPS_INL_H_
#undef JOINTLIMITS_CORE_SRC_KERNEL_LOOPS_INL_H_
#else
#define JOINTLIMITS_CORE_SRC_KERNEL_LOOPS_INL_H_
#endif

#include "hwy/highway.h"
#include "kernel-inl.h"

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {

/// How far ahead of the kernel the input is prefetched.
constexpr size_t kPrefetchBytes = 2048;
/// Vectors per block: each stage runs over a block before the next.
constexpr size_t kBlock = 3;

/// One vector of quaternions from `in` (interleaved), results to `offset`.
template <class D, bool kUniform, OutputMode kMode>
HWY_INLINE void EvaluateContiguous(const CompiledData& cd,
                                   const Params<D, kUniform>& p,
                                   const float* HWY_RESTRICT in,
                                   Projection proj, const KernelOutputs& out,
                                   size_t offset) {
  const D d;
  Quat4<D> q;
  hn::LoadInterleaved4(d, in, q.x, q.y, q.z, q.w);
  const ContiguousSink<kMode> sink{&out, offset};
  EvaluateBlock<1>(cd, &p, &q, proj, &sink);
}

/// The last `count` < Lanes(d) quaternions: through stack buffers padded
/// with identity quaternions.
template <class D, bool kUniform, OutputMode kMode>
HWY_INLINE void EvaluatePadded(const CompiledData& cd,
                               const Params<D, kUniform>& p,
                               const float* HWY_RESTRICT in, size_t count,
                               Projection proj, const KernelOutputs& out) {
  const D d;
  HWY_ALIGN float qbuf[4 * kMaxLanes];
  HWY_ALIGN float cbuf[4 * kMaxLanes];
  HWY_ALIGN float sbuf[kMaxLanes], tbuf[kMaxLanes];
  HWY_ALIGN uint8_t stbuf[kMaxLanes];
  // Copies of one quaternion (16 bytes) each, not memcpy calls of a
  // variable length: a call of one quaternion pays for its own copies only.
  for (size_t l = 0; l < count; ++l) {
    std::memcpy(qbuf + 4 * l, in + 4 * l, 4 * sizeof(float));
  }
  for (size_t l = count; l < hn::Lanes(d); ++l) {
    qbuf[4 * l] = qbuf[4 * l + 1] = qbuf[4 * l + 2] = 0.0f;
    qbuf[4 * l + 3] = 1.0f;
  }
  const KernelOutputs tail{stbuf, out.swing_excess ? sbuf : nullptr,
                           out.twist_excess ? tbuf : nullptr,
                           out.clamped ? cbuf : nullptr};
  EvaluateContiguous<D, kUniform, kMode>(cd, p, qbuf, proj, tail, 0);
  for (size_t l = 0; l < count; ++l) out.status[l] = stbuf[l];
  if (kMode == kAny && out.swing_excess) {
    for (size_t l = 0; l < count; ++l) out.swing_excess[l] = sbuf[l];
  }
  if (kMode == kAny && out.twist_excess) {
    for (size_t l = 0; l < count; ++l) out.twist_excess[l] = tbuf[l];
  }
  if (kMode != kCheckOnly && out.clamped) {
    for (size_t l = 0; l < count; ++l) {
      std::memcpy(out.clamped + 4 * l, cbuf + 4 * l, 4 * sizeof(float));
    }
  }
}

/// Frames f0 .. f0 + Lanes - 1, joint by joint: every lane shares its
/// joint's limit (broadcast, no parameter gathers). The quaternions are
/// transposed through a stack buffer, kJointChunk joints at a time: frame l
/// joint j goes to slot j Lanes + l with one 16-byte copy, so that each
/// joint's vector loads contiguously (a gather costs about one cycle per
/// lane, a copy a fraction); the results go back the same way.
constexpr size_t kJointChunk = 32;

template <OutputMode kMode>
void EvaluateJointMajor(const CompiledData& cd, const float* HWY_RESTRICT in,
                        size_t f0, Projection proj, const KernelOutputs& out) {
  using D = hn::ScalableTag<float>;
  using Sink = ContiguousSink<kMode>;
  const D d;
  const size_t N = hn::Lanes(d);
  const size_t J = cd.joint_count;
  HWY_ALIGN float qbuf[kJointChunk * kMaxLanes * 4];
  HWY_ALIGN float cbuf[kJointChunk * kMaxLanes * 4];
  HWY_ALIGN float sbuf[kJointChunk * kMaxLanes], tbuf[kJointChunk * kMaxLanes];
  HWY_ALIGN uint8_t stbuf[kJointChunk * kMaxLanes];
  // Local copies: the compiler cannot know that the stores below leave `out`
  // itself unchanged. (A check-only call has no clamped output: saying so
  // here lets the compiler drop the copies.)
  uint8_t* const status = out.status;
  float* const clamped = kMode == kCheckOnly ? nullptr : out.clamped;
  const KernelOutputs scratch{stbuf, out.swing_excess ? sbuf : nullptr,
                              out.twist_excess ? tbuf : nullptr,
                              clamped ? cbuf : nullptr};
  for (size_t j0 = 0; j0 < J; j0 += kJointChunk) {
    const size_t nj = J - j0 < kJointChunk ? J - j0 : kJointChunk;
    // The same rows of the next block of frames are prefetched meanwhile
    // (input for reading, output for writing): the copies otherwise wait on
    // memory.
    const size_t ahead = 4 * N * J;
    for (size_t l = 0; l < N; ++l) {
      const float* src = in + 4 * ((f0 + l) * J + j0);
      for (size_t k = 0; k < 16 * nj; k += 64) {
        __builtin_prefetch(reinterpret_cast<const char*>(src + ahead) + k);
        if (clamped != nullptr) {
          __builtin_prefetch(
              reinterpret_cast<char*>(clamped + (src - in) + ahead) + k, 1);
        }
      }
#pragma GCC unroll 8
      for (size_t j = 0; j < nj; ++j) {
        std::memcpy(qbuf + 4 * (j * N + l), src + 4 * j, 16);
      }
    }
    const auto load = [&](size_t j, Params<D, true>& p, Quat4<D>& q,
                          Sink& sink) {
      p = Params<D, true>(cd, static_cast<int32_t>(j0 + j));
      hn::LoadInterleaved4(d, qbuf + 4 * N * j, q.x, q.y, q.z, q.w);
      sink = Sink{&scratch, j * N};
    };
    size_t j = 0;
    for (; j + kBlock <= nj; j += kBlock) {
      Params<D, true> p[kBlock];
      Quat4<D> q[kBlock];
      Sink sink[kBlock] = {};
      for (size_t b = 0; b < kBlock; ++b) load(j + b, p[b], q[b], sink[b]);
      EvaluateBlock<kBlock>(cd, p, q, proj, sink);
    }
    for (; j < nj; ++j) {
      Params<D, true> p;
      Quat4<D> q;
      Sink sink{&scratch, 0};
      load(j, p, q, sink);
      EvaluateBlock<1>(cd, &p, &q, proj, &sink);
    }
    for (size_t l = 0; l < N; ++l) {
      const size_t o = (f0 + l) * J + j0;
#pragma GCC unroll 8
      for (size_t k = 0; k < nj; ++k) status[o + k] = stbuf[k * N + l];
      if (clamped != nullptr) {
#pragma GCC unroll 8
        for (size_t k = 0; k < nj; ++k) {
          std::memcpy(clamped + 4 * (o + k), cbuf + 4 * (k * N + l), 16);
        }
      }
      if (kMode == kAny && out.swing_excess) {
        for (size_t k = 0; k < nj; ++k) {
          out.swing_excess[o + k] = sbuf[k * N + l];
        }
      }
      if (kMode == kAny && out.twist_excess) {
        for (size_t k = 0; k < nj; ++k) {
          out.twist_excess[o + k] = tbuf[k * N + l];
        }
      }
    }
  }
}

/// `count` consecutive quaternions, quaternion i of joint i mod J, in
/// vectors of D: one joint in every lane (kUniform, J = 1), or lane l of
/// joint j0 + l (mod J).
template <class D, bool kUniform, OutputMode kMode>
void EvaluateAll(const CompiledData& cd, const float* HWY_RESTRICT in,
                 size_t count, Projection proj, const KernelOutputs& out) {
  using Sink = ContiguousSink<kMode>;
  const D d;
  const size_t N = hn::Lanes(d);
  const int32_t J = static_cast<int32_t>(cd.joint_count);
  Params<D, kUniform> p(cd, 0);
  // One joint: its row copied to a local (Params), once per call.
  JointRow local_row;
  if constexpr (kUniform) {
    local_row = cd.rows[0];
    p.row = &local_row;
  }
  const int32_t step = static_cast<int32_t>(N % J);
  const auto advance_joints = [&] {
    if constexpr (!kUniform) {
      p.j0 += step;
      if (p.j0 >= J) p.j0 -= J;
    }
  };
  size_t i = 0;
  for (; i + kBlock * N <= count; i += kBlock * N) {
    // The hardware prefetcher alone leaves the loads of a long batch
    // waiting on memory: ask for the input kPrefetchBytes ahead.
    for (size_t k = 0; k < kBlock * N * 16; k += 64) {
      __builtin_prefetch(reinterpret_cast<const char*>(in + 4 * i) +
                         kPrefetchBytes + k);
    }
    Params<D, kUniform> pb[kBlock];
    Quat4<D> q[kBlock];
    Sink sink[kBlock] = {};
    for (size_t b = 0; b < kBlock; ++b) {
      if constexpr (!kUniform) pb[b] = p;
      advance_joints();
      hn::LoadInterleaved4(d, in + 4 * (i + b * N), q[b].x, q[b].y, q[b].z,
                           q[b].w);
      sink[b] = Sink{&out, i + b * N};
    }
    // One joint: every vector shares p (no copies of its row).
    if constexpr (kUniform) {
      EvaluateBlock<kBlock>(cd, &p, q, proj, sink, 0);
    } else {
      EvaluateBlock<kBlock>(cd, pb, q, proj, sink);
    }
  }
  for (; i + N <= count; i += N) {
    EvaluateContiguous<D, kUniform, kMode>(cd, p, in + 4 * i, proj, out, i);
    advance_joints();
  }
  if (i == count) return;
  const KernelOutputs rest{out.status + i,
                           out.swing_excess ? out.swing_excess + i : nullptr,
                           out.twist_excess ? out.twist_excess + i : nullptr,
                           out.clamped ? out.clamped + 4 * i : nullptr};
  EvaluatePadded<D, kUniform, kMode>(cd, p, in + 4 * i, count - i, proj, rest);
}

template <OutputMode kMode>
void EvaluateMode(const CompiledData& cd, const float* in, size_t count,
                  Projection proj, const KernelOutputs& out) {
  using D = hn::ScalableTag<float>;
  const size_t J = cd.joint_count;
  const size_t N = hn::Lanes(D());
  if (J == 1) {
    EvaluateAll<D, true, kMode>(cd, in, count, proj, out);
    return;
  }
  // Many frames: joint-major blocks of Lanes frames; the remaining frames
  // (and single-frame batches) load each lane's own joint parameters.
  const size_t frames = count / J;
  size_t f = 0;
  if (N > 1) {
    for (; f + N <= frames; f += N) {
      EvaluateJointMajor<kMode>(cd, in, f, proj, out);
    }
  }
  if (f < frames) {
    const KernelOutputs rest{
        out.status + f * J,
        out.swing_excess ? out.swing_excess + f * J : nullptr,
        out.twist_excess ? out.twist_excess + f * J : nullptr,
        out.clamped ? out.clamped + 4 * f * J : nullptr};
    EvaluateAll<D, false, kMode>(cd, in + 4 * f * J, (frames - f) * J, proj,
                                 rest);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#endif  // JOINTLIMITS_CORE_SRC_KERNEL_LOOPS_INL_H_ (per target)
