// Fitting a small star-shaped spherical polygon around observed swing
// directions.
//
/// In a constraint frame (+z the reference orientation), a polygon of key
/// orientations v_0..v_{N-1} joined by minor great arcs, counter-clockwise
/// about +z with every azimuth gap below 180 degrees, bounds the region
/// psi <= f(alpha) of Liu & Prakash (section 3.2). A direction s whose
/// azimuth lies in the sector between v_k and v_{k+1} is inside exactly when
/// (v_k x v_{k+1}) . s >= 0: the great circle through the two vertices cuts
/// that sector's lune into the part holding +z and the part holding -z.
/// Raising a vertex's polar angle only grows the region (the old triangle
/// (z, v_k, v_{k+1}) lies inside the new one), so the smallest polar angle of
/// v_k that keeps a direction inside, its neighbour fixed, has a closed form
/// (MinPolarForSector).
///
/// The fit (FitSwingPolygon) minimizes the polygon's area (the sum of the
/// spherical triangles (z, v_k, v_{k+1})) subject to holding every given
/// direction with a margin:
///   1. each direction and the 12 points at angular distance `margin` around
///      it are the points to hold;
///   2. a fine polygon (one vertex every 2 degrees of azimuth) is fitted
///      tightly: each vertex at the largest polar angle nearby, a repair
///      pass raising whichever vertex of a sector is cheaper until every
///      point is inside, then every vertex lowered as far as its neighbours
///      allow;
///   3. vertices are removed one at a time, always the one whose removal
///      (with its neighbours raised just enough to hold the points of the
///      merged sector, trading between the two) adds the least area, until
///      N remain (a Visvalingam-style simplification that keeps vertices on
///      the tips of thin regions, where knees and elbows need them);
///   4. polish: each vertex's azimuth is moved in shrinking steps (4 to 0.1
///      degrees) and kept where the area drops, vertices lowered again;
///   5. a vertex that lies within `margin` of a direction (a reflex vertex
///      can reach between the ring's points) is raised along its meridian
///      out of that direction's disc.
/// So the disc of radius `margin` around every direction lies inside, up
/// to the depth of a chord between two ring points, margin (1 - cos 15 deg).
/// Every step is deterministic (no randomness, ties to the lowest index).
#ifndef JOINTLIMITS_FIT_SWING_POLYGON_H_
#define JOINTLIMITS_FIT_SWING_POLYGON_H_

#include <cstddef>
#include <span>
#include <vector>

#include "glm/vec3.hpp"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits::fit {

/// Solid angle in steradians of the spherical triangle (a, b, c) of unit
/// vectors, counter-clockwise: 2 atan2(a . (b x c), 1 + a.b + b.c + c.a)
/// (Van Oosterom & Strackee, 1983).
double TriangleArea(const glm::dvec3& a, const glm::dvec3& b,
                    const glm::dvec3& c);

/// Area in steradians of a polygon star-shaped about +z (the sum of its
/// triangles with +z).
double PolygonArea(const SwingPolygon& polygon);

/// Area in steradians of a circular cone of half angle `half_angle_rad`:
/// 2 pi (1 - cos half_angle).
double ConeArea(double half_angle_rad);

/// The smallest polar angle in [min_rad, max_rad] for the vertex at azimuth
/// `azimuth_rad` (unit meridian direction u = (cos, sin, 0)) such that
/// direction `s` lies inside the sector whose other vertex is `other`;
/// `moving_is_first` says whether the moving vertex comes first
/// (counter-clockwise) in the sector. +infinity when no polar angle up to
/// max_rad holds s. `s` must lie in the sector's azimuth range.
double MinPolarForSector(double azimuth_rad, bool moving_is_first,
                         const glm::dvec3& other, const glm::dvec3& s,
                         double min_rad, double max_rad);

struct PolygonFitOptions {
  int vertices = 16;
  /// Angular margin in radians kept around every direction.
  double margin_rad = 0.0;
  /// Polar angles of the vertices stay in [min, max]. The core needs at
  /// least 0.001 degrees and less than 180.
  double min_polar_rad = 0.01 * 3.14159265358979323846 / 180.0;
  double max_polar_rad = 179.0 * 3.14159265358979323846 / 180.0;
};

struct PolygonFit {
  SwingPolygon polygon;  ///< vertices in degrees, azimuths in (-180, 180]
  double area_sr = 0.0;
  /// Directions (with their margin) the polygon cannot hold because they
  /// lie beyond max_polar_rad: they are left out; 0 normally.
  size_t unreachable = 0;
};

/// Fits the polygon to unit `directions` in the constraint frame (see the
/// header comment). `options.vertices` must be >= 3.
PolygonFit FitSwingPolygon(std::span<const glm::dvec3> directions,
                           const PolygonFitOptions& options);

}  // namespace jointlimits::fit

#endif  // JOINTLIMITS_FIT_SWING_POLYGON_H_
