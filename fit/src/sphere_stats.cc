// SmallestCapCentre and ShortestArc (fit/sphere_stats.h).
#include "jointlimits/fit/sphere_stats.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include "glm/glm.hpp"

namespace jointlimits::fit {

glm::dvec3 SmallestCapCentre(std::span<const glm::dvec3> directions) {
  const glm::dvec3 z(0.0, 0.0, 1.0);
  if (directions.empty()) return z;
  glm::dvec3 mean(0.0);
  for (const glm::dvec3& d : directions) mean += d;
  const glm::dvec3 fallback =
      glm::length(mean) > 1e-9 * directions.size() ? glm::normalize(mean) : z;
  // Gilbert: x moves toward the hull point s minimizing s . x, by the exact
  // line search on the segment; |x| falls to the hull's distance from 0.
  glm::dvec3 x = directions[0];
  for (int iteration = 0; iteration < 500; ++iteration) {
    size_t best = 0;
    double lowest = glm::dot(directions[0], x);
    for (size_t i = 1; i < directions.size(); ++i) {
      const double v = glm::dot(directions[i], x);
      if (v < lowest) {
        lowest = v;
        best = i;
      }
    }
    const double xx = glm::dot(x, x);
    // Duality gap: |x|^2 - min s.x bounds how far x is from the optimum.
    if (xx - lowest <= 1e-12 * std::max(xx, 1e-300)) break;
    const glm::dvec3 d = x - directions[best];
    const double dd = glm::dot(d, d);
    if (dd <= 0.0) break;
    const double t = std::clamp(glm::dot(x, d) / dd, 0.0, 1.0);
    x -= t * d;
    if (glm::dot(x, x) < 1e-18) return fallback;
  }
  // The hull holds the origin (within the tolerance) when no direction has
  // a positive component along x.
  double lowest = 1.0;
  for (const glm::dvec3& d : directions) {
    lowest = std::min(lowest, glm::dot(d, x));
  }
  if (!(lowest > 0.0)) return fallback;
  return glm::normalize(x);
}

Arc ShortestArc(std::span<const double> angles_rad, double coverage) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  Arc arc;
  const size_t n = angles_rad.size();
  if (n == 0) return arc;
  std::vector<double> a;
  a.reserve(n);
  for (double t : angles_rad) {
    double w = std::fmod(t, kTwoPi);
    if (w < 0.0) w += kTwoPi;
    a.push_back(w);
  }
  std::sort(a.begin(), a.end());
  const size_t m = std::clamp<size_t>(
      static_cast<size_t>(std::ceil(coverage * static_cast<double>(n) - 1e-9)),
      1, n);
  // Window of m consecutive sorted angles starting at i, around the circle.
  size_t best = 0;
  double best_width = kTwoPi;
  for (size_t i = 0; i < n; ++i) {
    const size_t j = i + m - 1;
    const double width = j < n ? a[j] - a[i] : a[j - n] + kTwoPi - a[i];
    if (width < best_width) {
      best_width = width;
      best = i;
    }
  }
  double centre = a[best] + 0.5 * best_width;
  centre = std::remainder(centre, kTwoPi);
  if (centre <= -std::numbers::pi) centre += kTwoPi;
  arc.centre_rad = centre;
  arc.width_rad = best_width;
  arc.held = m;
  return arc;
}

}  // namespace jointlimits::fit
