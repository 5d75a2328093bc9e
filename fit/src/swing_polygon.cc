// FitSwingPolygon: the smallest star-shaped polygon of N vertices holding a
// set of directions with a margin (fit/swing_polygon.h gives the method).
#include "jointlimits/fit/swing_polygon.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <deque>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

#include "glm/glm.hpp"

namespace jointlimits::fit {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRadPerDeg = kPi / 180.0;
/// Azimuth gaps stay at most this (the core needs < 180 degrees).
constexpr double kMaxGap = 179.0 * kRadPerDeg;
/// Points closer to +z than this are inside any polygon around +z.
constexpr double kPolarAtZ = 1e-9;
/// Points of the margin ring around every direction.
constexpr int kRingPoints = 12;

double Wrap(double az) {
  az = std::fmod(az, kTwoPi);
  return az < 0.0 ? az + kTwoPi : az;
}

glm::dvec3 Direction(double polar, double azimuth) {
  return {std::sin(polar) * std::cos(azimuth),
          std::sin(polar) * std::sin(azimuth), std::cos(polar)};
}

double Polar(const glm::dvec3& d) {
  return std::atan2(std::hypot(d.x, d.y), d.z);
}

struct Point {
  double azimuth;  // [0, 2 pi)
  glm::dvec3 v;
};

struct Vertex {
  double azimuth = 0.0;  // [0, 2 pi)
  double polar = 0.0;
  glm::dvec3 v{0.0, 0.0, 1.0};
  glm::dvec3 u{1.0, 0.0, 0.0};  // (cos azimuth, sin azimuth, 0)
  void SetAzimuth(double a) {
    azimuth = a;
    u = {std::cos(a), std::sin(a), 0.0};
  }
  void Set(double p) {
    polar = p;
    const double sp = std::sin(p);
    v = {sp * u.x, sp * u.y, std::cos(p)};
  }
};

/// The smallest p in (min, max] with A sin p + B cos p >= 0, given that it
/// fails at min and, the set being [p*, pi), holds from p* on; +infinity
/// when it fails at max too.
double SectorRoot(double a, double b, double min_rad, double max_rad,
                  double sin_max, double cos_max) {
  auto f = [&](double p) { return a * std::sin(p) + b * std::cos(p); };
  if (a * sin_max + b * cos_max < 0.0) return kInf;
  double root = std::atan2(-b, a);
  if (root < 0.0) root += kPi;
  if (!(root > min_rad && root <= max_rad)) {
    // Rounding at the ends of the interval: bisect instead.
    double lo = min_rad, hi = max_rad;
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (f(mid) >= 0.0 ? hi : lo) = mid;
    }
    return hi;
  }
  // Just past the root, so that the point tests inside after rounding.
  return std::min(root + 1e-12, max_rad);
}

/// The margin means the disc of radius r around every direction lies in the
/// polygon. Its 12 ring points being inside leaves two ways in: an edge's
/// chord between two ring points (at most r (1 - cos 15 deg) deep) and a
/// reflex vertex, which can reach far into the disc between them. Every
/// vertex inside a disc is raised along its meridian to where it leaves
/// it; raising only grows the region, so every disc already inside stays.
void RaiseVerticesOutOfDiscs(std::vector<Vertex>* vs,
                             std::span<const glm::dvec3> centres, double r,
                             double max_polar) {
  if (r <= 0.0) return;
  const double cos_r = std::cos(r);
  for (Vertex& v : *vs) {
    double polar = v.polar;
    for (const glm::dvec3& s : centres) {
      // m(p) . s = A sin p + B cos p = R cos(p - phi) > cos r inside.
      const double a = glm::dot(v.u, s), b = s.z;
      const double h = std::sqrt(a * a + b * b);
      if (h <= cos_r) continue;  // the meridian misses the disc
      const double phi = std::atan2(a, b);
      const double half = std::acos(std::min(1.0, cos_r / h));
      if (polar > phi - half && polar < phi + half) polar = phi + half + 1e-9;
    }
    if (polar > v.polar) v.Set(std::min(polar, max_polar));
  }
}

class Fitter {
 public:
  Fitter(std::vector<Point> points, const PolygonFitOptions& options)
      : points_(std::move(points)), options_(options) {
    std::sort(points_.begin(), points_.end(),
              [](const Point& a, const Point& b) {
                if (a.azimuth != b.azimuth) return a.azimuth < b.azimuth;
                if (a.v.z != b.v.z) return a.v.z < b.v.z;
                if (a.v.x != b.v.x) return a.v.x < b.v.x;
                return a.v.y < b.v.y;
              });
    azimuths_.reserve(points_.size());
    for (const Point& p : points_) azimuths_.push_back(p.azimuth);
  }

  std::vector<Vertex> Run() {
    const int n = std::max(3, options_.vertices);
    const int fine = std::max(180, 3 * n);
    // The first vertex on the farthest point's azimuth.
    double start = 0.0, farthest = -1.0;
    for (const Point& p : points_) {
      const double polar = Polar(p.v);
      if (polar > farthest) {
        farthest = polar;
        start = p.azimuth;
      }
    }
    std::vector<Vertex> vs = Uniform(fine, start, /*envelope=*/true);
    Repair(&vs);
    LowerAll(&vs);
    Simplify(&vs, n);
    if (static_cast<int>(vs.size()) != n) {
      // The removals got stuck on the gap rule: start again from N uniform
      // vertices.
      vs = Uniform(n, start, /*envelope=*/true);
      Repair(&vs);
      LowerAll(&vs);
    }
    Polish(&vs);
    return vs;
  }

  double Area(const std::vector<Vertex>& vs) const {
    double area = 0.0;
    for (size_t i = 0; i < vs.size(); ++i) {
      area += Tri(vs[i], vs[(i + 1) % vs.size()]);
    }
    return area;
  }

 private:
  static double Tri(const Vertex& a, const Vertex& b) {
    return TriangleArea(glm::dvec3(0.0, 0.0, 1.0), a.v, b.v);
  }
  static double Gap(double from, double to) { return Wrap(to - from); }

  /// Calls f(point) for every point with azimuth in [from, from + gap).
  template <typename F>
  void ForEachIn(double from, double gap, F&& f) const {
    const double to = from + gap;
    auto scan = [&](double lo, double hi) {
      auto it = std::lower_bound(azimuths_.begin(), azimuths_.end(), lo);
      auto end = std::lower_bound(it, azimuths_.end(), hi);
      for (; it != end; ++it) f(points_[it - azimuths_.begin()]);
    };
    if (to <= kTwoPi) {
      scan(from, to);
    } else {
      scan(from, kTwoPi);
      scan(0.0, to - kTwoPi);
    }
  }

  /// Smallest polar angle of vertex `a` (first of the sector, at its
  /// azimuth) that holds the points of [a, b) with `b` fixed.
  double NeedFirst(const Vertex& a, const Vertex& b) const {
    return Need(a.u, true, b.v, a.azimuth, Gap(a.azimuth, b.azimuth));
  }
  /// Smallest polar angle of vertex `b` (second of the sector), `a` fixed.
  double NeedSecond(const Vertex& a, const Vertex& b) const {
    return Need(b.u, false, a.v, a.azimuth, Gap(a.azimuth, b.azimuth));
  }
  /// The largest of MinPolarForSector over the points of the sector. The
  /// running maximum is kept as (sin, cos): a point outside at it moves it
  /// to its own root, (sin, cos) proportional to (-B, A), so the scan needs
  /// no trigonometry; one atan2 at the end.
  double Need(const glm::dvec3& u, bool moving_is_first,
              const glm::dvec3& other, double from, double gap) const {
    double sn = sin_min_, cn = cos_min_;
    bool raised = false, unreachable = false;
    ForEachIn(from, gap, [&](const Point& p) {
      if (unreachable) return;
      const glm::dvec3 w =
          moving_is_first ? glm::cross(other, p.v) : glm::cross(p.v, other);
      const double a = glm::dot(u, w), b = w.z;
      if (a * sn + b * cn >= 0.0) return;
      if (a * sin_max_ + b * cos_max_ < 0.0) {
        unreachable = true;
        return;
      }
      const double h = std::sqrt(a * a + b * b);
      sn = -b / h;
      cn = a / h;
      if (sn < 0.0) {
        sn = -sn;
        cn = -cn;
      }
      raised = true;
    });
    if (unreachable) return kInf;
    if (!raised) return options_.min_polar_rad;
    // Just past the root, so that the point tests inside after rounding.
    return std::clamp(std::atan2(sn, cn) + 1e-12, options_.min_polar_rad,
                      options_.max_polar_rad);
  }

  std::vector<Vertex> Uniform(int count, double start, bool envelope) const {
    std::vector<Vertex> vs(count);
    const double step = kTwoPi / count;
    for (int k = 0; k < count; ++k) {
      vs[k].SetAzimuth(Wrap(start + k * step));
      double polar = options_.min_polar_rad;
      if (envelope) {
        ForEachIn(Wrap(vs[k].azimuth - 0.5 * step), step,
                  [&](const Point& p) { polar = std::max(polar, Polar(p.v)); });
      }
      vs[k].Set(std::min(polar, options_.max_polar_rad));
    }
    // Sorted by azimuth, the first vertex the one at `start`.
    std::rotate(vs.begin(),
                std::min_element(vs.begin(), vs.end(),
                                 [](const Vertex& a, const Vertex& b) {
                                   return a.azimuth < b.azimuth;
                                 }),
                vs.end());
    return vs;
  }

  /// One pass over the sectors; each that leaves a point outside gets its
  /// cheaper vertex raised just enough. Raising never pushes a point of
  /// another sector out, so one pass makes every sector hold its points.
  void Repair(std::vector<Vertex>* vs_ptr) const {
    std::vector<Vertex>& vs = *vs_ptr;
    const size_t n = vs.size();
    for (size_t k = 0; k < n; ++k) {
      Vertex& a = vs[k];
      Vertex& b = vs[(k + 1) % n];
      const double need_a = NeedFirst(a, b);
      if (need_a <= a.polar) continue;
      const double need_b = NeedSecond(a, b);
      const Vertex& before = vs[(k + n - 1) % n];
      const Vertex& after = vs[(k + 2) % n];
      double cost_a = kInf, cost_b = kInf;
      if (std::isfinite(need_a)) {
        Vertex a2 = a;
        a2.Set(need_a);
        cost_a = Tri(before, a2) + Tri(a2, b) - Tri(before, a) - Tri(a, b);
      }
      if (std::isfinite(need_b) && need_b > b.polar) {
        Vertex b2 = b;
        b2.Set(need_b);
        cost_b = Tri(a, b2) + Tri(b2, after) - Tri(a, b) - Tri(b, after);
      }
      if (cost_a <= cost_b && std::isfinite(cost_a)) {
        a.Set(need_a);
      } else if (std::isfinite(cost_b)) {
        b.Set(need_b);
      } else {
        // Neither alone suffices: the first to the top, then the second.
        a.Set(options_.max_polar_rad);
        const double again = NeedSecond(a, b);
        b.Set(std::isfinite(again) ? std::max(b.polar, again)
                                   : options_.max_polar_rad);
      }
    }
  }

  /// The smallest polar angle of vertex k its two sectors allow.
  double LowestFor(const std::vector<Vertex>& vs, size_t k) const {
    const size_t n = vs.size();
    return std::max(NeedSecond(vs[(k + n - 1) % n], vs[k]),
                    NeedFirst(vs[k], vs[(k + 1) % n]));
  }

  /// Lowers each vertex as far as its neighbours allow, until nothing moves
  /// (a work list: a vertex that moved lets its neighbours try again).
  void LowerAll(std::vector<Vertex>* vs_ptr) const {
    std::vector<Vertex>& vs = *vs_ptr;
    const size_t n = vs.size();
    std::deque<size_t> work;
    std::vector<char> queued(n, 1);
    for (size_t k = 0; k < n; ++k) work.push_back(k);
    while (!work.empty()) {
      const size_t k = work.front();
      work.pop_front();
      queued[k] = 0;
      const double low = LowestFor(vs, k);
      if (low < vs[k].polar - 1e-12) {
        vs[k].Set(low);
        for (size_t j : {(k + n - 1) % n, (k + 1) % n}) {
          if (!queued[j]) {
            queued[j] = 1;
            work.push_back(j);
          }
        }
      }
    }
  }

  struct Removal {
    double cost = kInf;
    double polar_a = 0.0, polar_b = 0.0;
  };

  /// The cheapest way to remove vertex k: its neighbours a and b raised
  /// along the frontier of polar pairs that hold the merged sector.
  Removal RemovalOf(const std::vector<Vertex>& vs, size_t k) const {
    const size_t n = vs.size();
    const Vertex& before = vs[(k + n - 2) % n];
    const Vertex& a = vs[(k + n - 1) % n];
    const Vertex& v = vs[k];
    const Vertex& b = vs[(k + 1) % n];
    const Vertex& after = vs[(k + 2) % n];
    Removal best;
    if (n <= 3 || Gap(a.azimuth, b.azimuth) > kMaxGap) return best;
    const double old_area =
        Tri(before, a) + Tri(a, v) + Tri(v, b) + Tri(b, after);
    auto consider = [&](double pa, double pb) {
      Vertex a2 = a, b2 = b;
      a2.Set(pa);
      b2.Set(pb);
      const double cost =
          Tri(before, a2) + Tri(a2, b2) + Tri(b2, after) - old_area;
      if (cost < best.cost) best = {cost, pa, pb};
    };
    const double need_a = NeedFirst(a, b);
    if (need_a <= a.polar) {
      consider(a.polar, b.polar);
      return best;
    }
    if (std::isfinite(need_a)) consider(need_a, b.polar);
    const double need_b = NeedSecond(a, b);
    if (std::isfinite(need_b)) consider(a.polar, std::max(b.polar, need_b));
    if (std::isfinite(need_a)) {
      for (double t : {0.25, 0.5, 0.75}) {
        Vertex a2 = a;
        a2.Set(a.polar + t * (need_a - a.polar));
        const double nb = NeedSecond(a2, b);
        if (std::isfinite(nb)) consider(a2.polar, std::max(b.polar, nb));
      }
    }
    return best;
  }

  void Simplify(std::vector<Vertex>* vs_ptr, int target) const {
    std::vector<Vertex>& vs = *vs_ptr;
    // RemovalOf(k) depends on vertices k-2..k+2 only: after each removal
    // the costs near it are recomputed, the others kept.
    std::vector<Removal> costs(vs.size());
    for (size_t k = 0; k < vs.size(); ++k) costs[k] = RemovalOf(vs, k);
    while (static_cast<int>(vs.size()) > target) {
      size_t best_k = 0;
      for (size_t k = 1; k < vs.size(); ++k) {
        if (costs[k].cost < costs[best_k].cost) best_k = k;
      }
      const Removal best = costs[best_k];
      if (!std::isfinite(best.cost)) return;  // stuck on the gap rule
      const size_t n = vs.size();
      vs[(best_k + n - 1) % n].Set(best.polar_a);
      vs[(best_k + 1) % n].Set(best.polar_b);
      vs.erase(vs.begin() + best_k);
      costs.erase(costs.begin() + best_k);
      // Lower the neighbourhood of the merged sector (new indices
      // best_k - 2 .. best_k + 1).
      const size_t m = vs.size();
      for (size_t d = 0; d < 4; ++d) {
        const size_t k = (best_k + m - 2 + d) % m;
        const double low = LowestFor(vs, k);
        if (low < vs[k].polar) vs[k].Set(low);
      }
      // Vertices best_k - 3 .. best_k + 2 may have changed; costs depend on
      // two neighbours each side.
      if (m <= 10) {
        for (size_t k = 0; k < m; ++k) costs[k] = RemovalOf(vs, k);
      } else {
        for (size_t d = 0; d < 10; ++d) {
          const size_t k = (best_k + m - 5 + d) % m;
          costs[k] = RemovalOf(vs, k);
        }
      }
    }
  }

  /// Moves vertex k to azimuth `az` (at the lowest polar angle its sectors
  /// allow, its neighbours lowered where they then can) if that shrinks the
  /// polygon.
  bool TryMove(std::vector<Vertex>* vs_ptr, size_t k, double az) const {
    std::vector<Vertex>& vs = *vs_ptr;
    const size_t n = vs.size();
    const size_t ip = (k + n - 1) % n, in = (k + 1) % n;
    const Vertex& prev = vs[ip];
    const Vertex& next = vs[in];
    const double g1 = Gap(prev.azimuth, az), g2 = Gap(az, next.azimuth);
    if (g1 <= 1e-9 || g2 <= 1e-9 || g1 > kMaxGap || g2 > kMaxGap ||
        g1 + g2 > Gap(prev.azimuth, next.azimuth) + 1e-12) {
      return false;
    }
    Vertex moved;
    moved.SetAzimuth(az);
    const double polar =
        std::max(NeedSecond(prev, moved), NeedFirst(moved, next));
    if (!std::isfinite(polar)) return false;
    moved.Set(polar);
    std::vector<Vertex> trial = vs;
    trial[k] = moved;
    for (size_t j : {ip, in}) {
      const double low = LowestFor(trial, j);
      if (low < trial[j].polar) trial[j].Set(low);
    }
    const size_t lo = (k + n - 2) % n;
    double before = 0.0, after = 0.0;
    for (size_t d = 0; d < 4; ++d) {
      const size_t i = (lo + d) % n;
      before += Tri(vs[i], vs[(i + 1) % n]);
      after += Tri(trial[i], trial[(i + 1) % n]);
    }
    if (after < before - 1e-15) {
      vs = std::move(trial);
      return true;
    }
    return false;
  }

  void Polish(std::vector<Vertex>* vs) const {
    for (double step_deg : {4.0, 2.0, 1.0, 0.5, 0.25, 0.1}) {
      const double step = step_deg * kRadPerDeg;
      for (int sweep = 0; sweep < 20; ++sweep) {
        bool improved = false;
        for (size_t k = 0; k < vs->size(); ++k) {
          const double az = (*vs)[k].azimuth;
          if (TryMove(vs, k, Wrap(az + step)) ||
              TryMove(vs, k, Wrap(az - step))) {
            improved = true;
          }
        }
        if (!improved) break;
      }
    }
    LowerAll(vs);
  }

  std::vector<Point> points_;
  std::vector<double> azimuths_;
  PolygonFitOptions options_;
  double sin_min_ = std::sin(options_.min_polar_rad);
  double cos_min_ = std::cos(options_.min_polar_rad);
  double sin_max_ = std::sin(options_.max_polar_rad);
  double cos_max_ = std::cos(options_.max_polar_rad);
};

}  // namespace

double TriangleArea(const glm::dvec3& a, const glm::dvec3& b,
                    const glm::dvec3& c) {
  const double det = glm::dot(a, glm::cross(b, c));
  const double den = 1.0 + glm::dot(a, b) + glm::dot(b, c) + glm::dot(c, a);
  return 2.0 * std::atan2(det, den);
}

double PolygonArea(const SwingPolygon& polygon) {
  const glm::dvec3 z(0.0, 0.0, 1.0);
  double area = 0.0;
  const size_t n = polygon.vertices.size();
  for (size_t i = 0; i < n; ++i) {
    const KeyOrientation& a = polygon.vertices[i];
    const KeyOrientation& b = polygon.vertices[(i + 1) % n];
    area += TriangleArea(
        z, Direction(a.polar_deg * kRadPerDeg, a.azimuth_deg * kRadPerDeg),
        Direction(b.polar_deg * kRadPerDeg, b.azimuth_deg * kRadPerDeg));
  }
  return area;
}

double ConeArea(double half_angle_rad) {
  return kTwoPi * (1.0 - std::cos(half_angle_rad));
}

double MinPolarForSector(double azimuth_rad, bool moving_is_first,
                         const glm::dvec3& other, const glm::dvec3& s,
                         double min_rad, double max_rad) {
  // Inside iff (v_a x v_b) . s >= 0. With the moving vertex
  // v(p) = sin p u + cos p z, that is v(p) . w >= 0 for w = v_b x s (moving
  // first) or w = s x v_a (moving second): A sin p + B cos p >= 0, which
  // holds on [p*, pi) (the region grows with p).
  const glm::dvec3 u(std::cos(azimuth_rad), std::sin(azimuth_rad), 0.0);
  const glm::dvec3 w =
      moving_is_first ? glm::cross(other, s) : glm::cross(s, other);
  const double a = glm::dot(u, w), b = w.z;
  if (a * std::sin(min_rad) + b * std::cos(min_rad) >= 0.0) return min_rad;
  return SectorRoot(a, b, min_rad, max_rad, std::sin(max_rad),
                    std::cos(max_rad));
}

PolygonFit FitSwingPolygon(std::span<const glm::dvec3> directions,
                           const PolygonFitOptions& options) {
  PolygonFit result;
  std::vector<Point> points;
  std::vector<glm::dvec3> centres;
  points.reserve(directions.size() * (kRingPoints + 1));
  const double r = options.margin_rad;
  const double limit = options.max_polar_rad - 1e-9;
  for (const glm::dvec3& d0 : directions) {
    const glm::dvec3 d = glm::normalize(d0);
    const double polar = Polar(d);
    const double az = std::atan2(d.y, d.x);
    glm::dvec3 e1(1.0, 0.0, 0.0), e2(0.0, 1.0, 0.0);
    if (std::sin(polar) > 1e-9) {
      e1 = {std::cos(polar) * std::cos(az), std::cos(polar) * std::sin(az),
            -std::sin(polar)};
      e2 = {-std::sin(az), std::cos(az), 0.0};
    }
    bool reachable = true;
    std::array<glm::dvec3, kRingPoints + 1> ring;
    ring[0] = d;
    for (int j = 0; j < kRingPoints; ++j) {
      const double beta = kTwoPi * j / kRingPoints;
      ring[j + 1] =
          glm::normalize(std::cos(r) * d + std::sin(r) * (std::cos(beta) * e1 +
                                                          std::sin(beta) * e2));
    }
    const int count = r > 0.0 ? kRingPoints + 1 : 1;
    for (int j = 0; j < count; ++j) {
      if (Polar(ring[j]) > limit) reachable = false;
    }
    if (!reachable) {
      ++result.unreachable;
      continue;
    }
    centres.push_back(d);
    for (int j = 0; j < count; ++j) {
      if (Polar(ring[j]) < kPolarAtZ) continue;
      points.push_back({Wrap(std::atan2(ring[j].y, ring[j].x)), ring[j]});
    }
  }
  Fitter fitter(std::move(points), options);
  std::vector<Vertex> vs = fitter.Run();
  RaiseVerticesOutOfDiscs(&vs, centres, r, options.max_polar_rad);
  result.area_sr = fitter.Area(vs);
  // Degrees, azimuths in (-180, 180], starting from the smallest azimuth.
  std::vector<KeyOrientation> out;
  for (const Vertex& v : vs) {
    double az = v.azimuth / kRadPerDeg;
    if (az > 180.0) az -= 360.0;
    out.push_back({v.polar / kRadPerDeg, az});
  }
  std::rotate(
      out.begin(),
      std::min_element(out.begin(), out.end(),
                       [](const KeyOrientation& a, const KeyOrientation& b) {
                         return a.azimuth_deg < b.azimuth_deg;
                       }),
      out.end());
  result.polygon.vertices = std::move(out);
  return result;
}

}  // namespace jointlimits::fit
