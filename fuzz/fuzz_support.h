// Shared checks of the fuzz targets: what must hold for any input.
#ifndef JOINTLIMITS_FUZZ_FUZZ_SUPPORT_H_
#define JOINTLIMITS_FUZZ_FUZZ_SUPPORT_H_

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"

namespace jointlimits::fuzz {

/// Aborts (a fuzzer finding) with a message.
[[noreturn]] inline void Fail(const char* what, size_t i) {
  std::fprintf(stderr, "fuzz invariant broken: %s at element %zu\n", what, i);
  std::abort();
}

/// Evaluates `frames` frames with every projection and output combination and
/// checks: status uses only the four defined bits, an invalid input has no
/// other bit and no excess, excess is finite and >= 0, clamped outputs are
/// finite and unit, and an inside input comes back as given.
inline void EvaluateAndCheck(const CompiledLimitSet& set,
                             const std::vector<float>& q, size_t frames) {
  const size_t n = frames * set.joint_count();
  std::vector<uint8_t> st(n);
  std::vector<float> se(n), te(n), out(4 * n);
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    const uint32_t violating = set.Evaluate(
        {q.data(), frames, p}, {st.data(), se.data(), te.data(), out.data()});
    if (violating > frames) Fail("violating frames > frames", 0);
    for (size_t i = 0; i < n; ++i) {
      if (st[i] & ~0x0f) Fail("undefined status bit", i);
      if ((st[i] & kStatusInvalidInput) && (st[i] != kStatusInvalidInput)) {
        Fail("invalid input with other bits", i);
      }
      if (!std::isfinite(se[i]) || se[i] < 0 || !std::isfinite(te[i]) ||
          te[i] < 0) {
        Fail("excess not finite or negative", i);
      }
      if (!(st[i] & kStatusSwingOutside) && se[i] != 0) {
        Fail("swing excess while inside", i);
      }
      if (!(st[i] & kStatusTwistOutside) && te[i] != 0) {
        Fail("twist excess while inside", i);
      }
      double n2 = 0;
      for (int k = 0; k < 4; ++k) {
        if (!std::isfinite(out[4 * i + k])) {
          Fail("clamped output not finite", i);
        }
        n2 += static_cast<double>(out[4 * i + k]) * out[4 * i + k];
      }
      const bool as_given = st[i] == 0;
      if (!as_given && std::abs(std::sqrt(n2) - 1.0) > 1e-4) {
        Fail("clamped output not unit", i);
      }
      if (as_given) {
        for (int k = 0; k < 4; ++k) {
          if (out[4 * i + k] != q[4 * i + k]) Fail("inside input changed", i);
        }
      }
    }
    // Status only: must agree with the full call.
    std::vector<uint8_t> st2(n);
    set.Evaluate({q.data(), frames, p},
                 {st2.data(), nullptr, nullptr, nullptr});
    if (st2 != st) Fail("status differs without optional outputs", 0);
  }
}

}  // namespace jointlimits::fuzz

#endif  // JOINTLIMITS_FUZZ_FUZZ_SUPPORT_H_
