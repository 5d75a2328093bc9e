// Limit shapes and random rotations shared by the benchmarks.
#ifndef JOINTLIMITS_BENCH_SAMPLE_LIMITS_H_
#define JOINTLIMITS_BENCH_SAMPLE_LIMITS_H_

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits::bench {

/// A star-shaped polygon of n vertices: azimuths evenly spaced with jitter,
/// polar angles in [35, 95] degrees (a shoulder-like cone).
inline SwingPolygon StarPolygon(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> polar(35.0, 95.0), jit(-0.3, 0.3);
  SwingPolygon p;
  for (int i = 0; i < n; ++i) {
    p.vertices.push_back({polar(rng), (i + 0.5 + jit(rng)) * 360.0 / n});
  }
  return p;
}

/// One joint of the named shape: "poly8", "poly64" or "ellipse", all with a
/// twist range of [-60, 80] degrees and identity frames.
inline JointLimitSpec Shape(const std::string& shape) {
  JointLimitSpec j;
  j.joint = shape;
  if (shape == "poly8") j.swing = StarPolygon(8, 8);
  if (shape == "poly64") j.swing = StarPolygon(64, 64);
  if (shape == "ellipse") j.swing = SwingEllipse{70.0, 40.0};
  j.twist = TwistRange{-60.0, 80.0};
  return j;
}

/// A one-joint limit set of the named shape (Shape).
inline std::shared_ptr<const CompiledLimitSet> CompileShape(
    const std::string& shape) {
  LimitSetSpec s;
  s.name = shape;
  s.joints.push_back(Shape(shape));
  return *CompiledLimitSet::Compile(s);
}

/// n quaternions uniform on S^3 (Shoemake's method via normalized Gaussians),
/// interleaved (x, y, z, w).
inline std::vector<float> RandomQuats(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  std::vector<float> q(4 * n);
  for (size_t i = 0; i < n; ++i) {
    float v[4] = {g(rng), g(rng), g(rng), g(rng)};
    const float inv =
        1.0f / std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    for (int k = 0; k < 4; ++k) q[4 * i + k] = v[k] * inv;
  }
  return q;
}

/// 30 joints of a skeleton, each its own limit: polygons of 5 to 40
/// vertices, ellipses, unlimited swing, twist ranges, and non-identity
/// parent frames on a third of them.
inline LimitSetSpec Skeleton30() {
  LimitSetSpec s;
  s.name = "skeleton30";
  std::mt19937 rng(30);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 0; j < 30; ++j) {
    JointLimitSpec l;
    l.joint = "joint" + std::to_string(j);
    switch (j % 3) {
      case 0:
        l.swing = StarPolygon(5 + j, 100 + j);
        break;
      case 1:
        l.swing = SwingEllipse{20.0 + 2 * j, 15.0 + j};
        break;
      default:
        if (j % 2) {
          l.swing = SwingNone{};
        } else {
          l.swing = StarPolygon(8, j);
        }
        break;
    }
    if (j % 4 != 3) l.twist = TwistRange{-20.0 - j, 10.0 + 2 * j};
    if (j % 3 == 0) {
      float v[4] = {static_cast<float>(u(rng)), static_cast<float>(u(rng)),
                    static_cast<float>(u(rng)),
                    static_cast<float>(u(rng)) + 2.0f};
      const float inv = 1.0f / std::sqrt(v[0] * v[0] + v[1] * v[1] +
                                         v[2] * v[2] + v[3] * v[3]);
      l.parent_frame = {v[0] * inv, v[1] * inv, v[2] * inv, v[3] * inv};
    }
    s.joints.push_back(l);
  }
  return s;
}

}  // namespace jointlimits::bench

#endif  // JOINTLIMITS_BENCH_SAMPLE_LIMITS_H_
