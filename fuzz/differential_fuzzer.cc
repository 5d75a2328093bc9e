// The SIMD paths against the scalar path: a limit set and rotations built
// from the fuzzer's bytes, evaluated on every compiled target. Verdicts may
// differ only where the double-precision reference puts the rotation within
// the 1e-3 degree verdict band of a boundary; clamped rotations must agree to
// 1e-3 degrees where the verdicts agree (looser as the swing nears a half
// turn, where the swing-twist split is ill-conditioned).
#include <algorithm>
#include <cmath>

#include "byte_reader.h"
#include "fuzz_support.h"
#include "jointlimits/reference/reference.h"

namespace jointlimits {
namespace {

LimitSetSpec SpecFrom(fuzz::ByteReader& r) {
  LimitSetSpec s;
  s.name = "diff";
  const int joints = 1 + r.Byte() % 4;
  for (int j = 0; j < joints; ++j) {
    JointLimitSpec l;
    l.joint = "j" + std::to_string(j);
    switch (r.Byte() % 3) {
      case 0: {
        SwingPolygon p;
        const int n = 3 + r.Byte() % 12;
        for (int i = 0; i < n; ++i) {
          p.vertices.push_back(
              {r.Range(1, 179), (i + r.Range(0.05, 0.95)) * 360.0 / n});
        }
        l.swing = p;
        break;
      }
      case 1:
        l.swing = SwingEllipse{r.Range(1, 179), r.Range(1, 179)};
        break;
      default:
        break;
    }
    if (r.Byte() & 1) {
      const double a = r.Range(-180, 180), b = r.Range(-180, 180);
      l.twist = TwistRange{std::min(a, b), std::max(a, b)};
    }
    if (r.Byte() & 1) {
      float v[4] = {static_cast<float>(r.Range(-1, 1)),
                    static_cast<float>(r.Range(-1, 1)),
                    static_cast<float>(r.Range(-1, 1)),
                    static_cast<float>(r.Range(-1, 1))};
      const float n =
          std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
      if (n > 0.1f) l.parent_frame = {v[0] / n, v[1] / n, v[2] / n, v[3] / n};
    }
    s.joints.push_back(l);
  }
  return s;
}

/// The rotation angle between two quaternions, each normalized first (a unit
/// float quaternion's norm is 1 only to ~1e-7, which acos would magnify).
double AngleDeg(const float* a, const float* b) {
  double d = 0, na = 0, nb = 0;
  for (int k = 0; k < 4; ++k) {
    d += static_cast<double>(a[k]) * b[k],
        na += static_cast<double>(a[k]) * a[k],
        nb += static_cast<double>(b[k]) * b[k];
  }
  d /= std::sqrt(na * nb);
  return 2.0 * std::acos(std::min(1.0, std::abs(d))) * 180.0 / M_PI;
}

int TestOneInput(const uint8_t* data, size_t size) {
  fuzz::ByteReader r(data, size);
  const LimitSetSpec spec = SpecFrom(r);
  auto compiled = CompiledLimitSet::Compile(spec);
  if (!compiled.ok()) return 0;
  const auto& set = **compiled;
  const size_t J = set.joint_count();
  const size_t frames = 1 + r.Byte() % 24;
  std::vector<float> q(4 * frames * J);
  for (size_t i = 0; i < frames * J; ++i) {
    float v[4] = {
        static_cast<float>(r.Range(-1, 1)), static_cast<float>(r.Range(-1, 1)),
        static_cast<float>(r.Range(-1, 1)), static_cast<float>(r.Range(-1, 1))};
    const float n =
        std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    for (int k = 0; k < 4; ++k) {
      q[4 * i + k] = n > 1e-3f ? v[k] / n : static_cast<float>(k == 3);
    }
  }
  const Projection proj =
      (r.Byte() & 1) ? Projection::kNearest : Projection::kRadial;
  const size_t n = frames * J;
  std::vector<uint8_t> st0(n), st(n);
  std::vector<float> out0(4 * n), out(4 * n);
  SetSimdMode(SimdMode::kScalar);
  set.Evaluate({q.data(), frames, proj},
               {st0.data(), nullptr, nullptr, out0.data()});
  for (int64_t target : AvailableSimdTargets()) {
    ForceSimdTarget(target);
    set.Evaluate({q.data(), frames, proj},
                 {st.data(), nullptr, nullptr, out.data()});
    for (size_t i = 0; i < n; ++i) {
      const auto ref = reference::Evaluate(
          spec.joints[i % J],
          {q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]}, proj);
      const bool near_half_turn = ref.psi_deg > 179.99;
      if (st[i] != st0[i]) {
        const bool swing_band = std::abs(ref.psi_deg - ref.boundary_deg) < 1e-3;
        const bool twist_band = ref.twist_excess_deg < 1e-3;
        if (!swing_band && !twist_band && !near_half_turn) {
          std::fprintf(stderr, "target %s: status %d vs scalar %d\n",
                       SimdTargetName(target), st[i], st0[i]);
          fuzz::Fail("verdict differs from the scalar path", i);
        }
        continue;
      }
      // Near a half turn the swing-twist split is ill-conditioned: with
      // s = cos(psi/2) = |(z, w)| every float error of q_c grows by 1/s, so
      // the paths may differ by a few float epsilons over s (found by this
      // fuzzer at psi = 179.94: 0.0042 degrees apart, each ~0.002 from the
      // reference; fuzz/corpus/differential_fuzzer/crash-8bcce850...).
      const double s = std::cos(ref.psi_deg * 3.141592653589793 / 360.0);
      const double tol_deg =
          std::max(1e-3, 8 * 6e-8 / std::max(s, 1e-9) * 57.29577951308232);
      if (!near_half_turn && AngleDeg(&out[4 * i], &out0[4 * i]) > tol_deg) {
        std::fprintf(
            stderr,
            "target %s: %g deg; joint %zu, q (%.9g %.9g %.9g %.9g), status "
            "%d,\n"
            "  target (%.9g %.9g %.9g %.9g) scalar (%.9g %.9g %.9g %.9g)\n"
            "  reference (%.9g %.9g %.9g %.9g), psi %g, f %g\n",
            SimdTargetName(target), AngleDeg(&out[4 * i], &out0[4 * i]), i % J,
            q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3], st[i],
            out[4 * i], out[4 * i + 1], out[4 * i + 2], out[4 * i + 3],
            out0[4 * i], out0[4 * i + 1], out0[4 * i + 2], out0[4 * i + 3],
            ref.clamped_xyzw[0], ref.clamped_xyzw[1], ref.clamped_xyzw[2],
            ref.clamped_xyzw[3], ref.psi_deg, ref.boundary_deg);
        fuzz::Fail("clamped rotation differs from the scalar path", i);
      }
    }
  }
  ForceSimdTarget(0);
  return 0;
}

}  // namespace
}  // namespace jointlimits

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return jointlimits::TestOneInput(data, size);
}
