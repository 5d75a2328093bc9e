// The precomputed, flat tables a compiled limit set is evaluated from.
//
/// Everything is structure-of-arrays over joints (index j) so that a SIMD lane
/// can gather the parameters of its own joint, and float32 so that the kernel
/// never converts. All angles that the kernel compares are stored as the
/// sines and cosines it needs, so evaluation needs no trigonometry:
///   - twist: t in [min, max]  <=>  sin(t/2 - min/2) >= 0 and
///     sin(max/2 - t/2) >= 0, from (t_z, t_w) = (sin(t/2), cos(t/2)), the twist
///     quaternion with t_w >= 0 (half angles within [-90, 90] degrees);
///   - polygon: a' is inside  <=>  a' . n_e >= 0, n_e = v_e x v_(e+1) the
///     great-circle normal of the edge e whose azimuth sector holds a';
///   - ellipse: inside  <=>  psi^2 (cos^2(alpha)/a^2 + sin^2(alpha)/b^2) <= 1.
#ifndef JOINTLIMITS_CORE_SRC_COMPILED_DATA_H_
#define JOINTLIMITS_CORE_SRC_COMPILED_DATA_H_

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <vector>

namespace jointlimits::internal {

enum SwingKind : int32_t {
  kSwingNone = 0,
  kSwingPolygon = 1,
  kSwingEllipse = 2
};

/// Plain vectors: gathers and broadcasts need no alignment.
template <typename T>
using AlignedVector = std::vector<T>;

/// Per-joint parameters, one entry per joint, then wrap-around copies
/// (entry k = entry k mod J) up to at least J + 16: lanes l = 0..15 holding
/// joints j0 + l (mod J) load theirs as one vector from entry j0.
struct JointTable {
  // Frames P and C, and the rest pose P C^-1, (x, y, z, w).
  AlignedVector<float> px, py, pz, pw, cx, cy, cz, cw, rx, ry, rz, rw;
  AlignedVector<int32_t> swing_kind;
  // Ellipse: 1/a^2 and 1/b^2, a and b in radians.
  AlignedVector<float> inv_a2, inv_b2;
  // Polygon: offset of the joint's bin table in `bins`, and bins / 4 (the
  // pseudo-angle spans [0, 4)), and the last bin index.
  AlignedVector<int32_t> bin_offset, bin_last;
  AlignedVector<float> bin_scale;
  /// Polygon: the joint's first edge in EdgeTable and its edge count with
  /// the wrap-around copies (n + max_walk); the kernel reads that range as
  /// vectors (EdgeTable is padded by kEdgePadding).
  AlignedVector<int32_t> edge_base, edge_span;
  // Twist: 1 when the range starts at -180; the twist quaternions (z, w) =
  // (sin, cos) of half of each end (unlimited: the ends -180 and 180); (cos,
  // sin) of each end's full angle and of the range's middle (min + max)/2
  // (unlimited: 0); 1 when an exact tie between both ends goes to max.
  AlignedVector<float> min_at_neg180;
  AlignedVector<float> min_z, min_w, max_z, max_w;
  AlignedVector<float> min_c, min_s, max_c, max_s, mid_c, mid_s;
  /// The ends a twist clamp goes to: kClampBiasRad inside each end (at most
  /// a quarter of the range), so that the clamped twist re-checks inside.
  AlignedVector<float> clamp_min_z, clamp_min_w, clamp_max_z, clamp_max_w;
  AlignedVector<float> tie_to_max;
};

/// JointTable's per-joint columns, one list per type: compile.cc extends
/// each with its wrap-around copies, and keeps each joint's values of them
/// as one row too (CompiledData::rows).
inline constexpr AlignedVector<float> JointTable::*kFloatColumns[] = {
    &JointTable::px,          &JointTable::py,
    &JointTable::pz,          &JointTable::pw,
    &JointTable::cx,          &JointTable::cy,
    &JointTable::cz,          &JointTable::cw,
    &JointTable::rx,          &JointTable::ry,
    &JointTable::rz,          &JointTable::rw,
    &JointTable::inv_a2,      &JointTable::inv_b2,
    &JointTable::bin_scale,   &JointTable::min_at_neg180,
    &JointTable::min_z,       &JointTable::min_w,
    &JointTable::max_z,       &JointTable::max_w,
    &JointTable::min_c,       &JointTable::min_s,
    &JointTable::max_c,       &JointTable::max_s,
    &JointTable::mid_c,       &JointTable::mid_s,
    &JointTable::tie_to_max,  &JointTable::clamp_min_z,
    &JointTable::clamp_min_w, &JointTable::clamp_max_z,
    &JointTable::clamp_max_w};
inline constexpr AlignedVector<int32_t> JointTable::*kIntColumns[] = {
    &JointTable::swing_kind, &JointTable::bin_offset, &JointTable::bin_last,
    &JointTable::edge_base, &JointTable::edge_span};

/// One joint's columns as one row, by their index in kFloatColumns and
/// kIntColumns: what the kernel reads when every lane holds the same joint.
struct JointRow {
  float f[std::size(kFloatColumns)];
  int32_t i[std::size(kIntColumns)];
  int32_t frames;  ///< 1: P or C not identity
};

static_assert(sizeof(JointTable) ==
                  (std::size(kFloatColumns) + std::size(kIntColumns)) *
                      sizeof(AlignedVector<float>),
              "every JointTable column is in kFloatColumns or kIntColumns");

/// Polygon edges of every joint, concatenated; edge e goes from vertex e to
/// vertex e + 1 (with wrap-around copies appended per polygon, so e + k never
/// needs a modulo within one bin's walk).
/// How far inside its range a twist clamp aims (radians of twist); the
/// kernel's kInwardBias does the same for the swing.
inline constexpr double kClampBiasRad = 1e-6;

/// Entries after the last edge, so that the kernel may load whole vectors
/// (up to 8 x 16 floats) from any joint's first edge.
inline constexpr size_t kEdgePadding = 128;

struct EdgeTable {
  AlignedVector<float> nx, ny, nz;  ///< unit great-circle normal v_e x v_e+1
  /// Horizontal direction of vertex e + 1 (the end of edge e): a' lies in
  /// edge e + 1's sector iff vh_e+1 x h >= 0.
  AlignedVector<float> ex, ey;
};

/// One polygon, in double precision, for the NEAREST projection.
struct PolygonGeometry {
  std::vector<double> vx, vy, vz;  ///< unit vertices
  std::vector<double> nx, ny, nz;  ///< unit edge normals
};

struct CompiledData {
  size_t joint_count = 0;
  bool any_frames = false;  ///< some joint has P or C not identity
  std::vector<uint8_t> joint_has_frames;  ///< per joint: P or C not identity
  bool any_polygon = false;
  bool any_ellipse = false;
  int32_t max_walk = 1;  ///< most sector steps one bin needs (>= 1)
  JointTable joints;
  std::vector<JointRow> rows;  ///< per joint, the same columns as rows
  EdgeTable edges;
  AlignedVector<int32_t> bins;  ///< absolute index of a bin's first edge
  std::vector<PolygonGeometry> polygons;  ///< per joint (empty if none)
  /// Ellipse half angles in radians per joint (0 if none).
  std::vector<float> ellipse_a, ellipse_b;
  /// The speed rule: max_speed_deg_s per joint (0: none), and whether any
  /// joint has one.
  std::vector<double> max_speed_deg_s;
  bool any_speed_limit = false;
  /// Unique among the sets compiled by this process (the speed rule's
  /// per-thread cache of thresholds is keyed by it).
  uint64_t serial = 0;
};

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_COMPILED_DATA_H_
