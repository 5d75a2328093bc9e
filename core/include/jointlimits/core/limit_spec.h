// Plain descriptions of joint limits, before validation and compilation.
//
/// The model is Liu & Prakash, "The Parameterization of Joint Rotation with the
/// Unit Quaternion": in a joint's constraint frame +z is the
/// reference orientation a; a rotation q_c splits into swing (the direct
/// rotation of a to a' = q_c a q_c^-1) and twist about z. The swing limit is a
/// spherical polygon of key orientations joined by minor great arcs, or an
/// ellipse in (psi, alpha), or none; the twist limit is an angle range.
#ifndef JOINTLIMITS_CORE_LIMIT_SPEC_H_
#define JOINTLIMITS_CORE_LIMIT_SPEC_H_

#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace jointlimits {

/// A quaternion in wire order (x, y, z, w), scalar last.
struct WireQuat {
  float x = 0.0f;
  float y = 0.0f;
  float z = 0.0f;
  float w = 1.0f;
};

/// A key orientation of the swing boundary: the direction of a' given by its
/// polar angle from +z and its azimuth from +x toward +y, in degrees.
struct KeyOrientation {
  double polar_deg = 0.0;
  double azimuth_deg = 0.0;
};

/// Key orientations joined by minor great arcs, counter-clockwise seen from
/// +z (increasing azimuth, winding once around +z), each azimuth gap in
/// (0, 180) degrees and each polar angle in [0.001, 180) degrees: exactly the
/// spherical polygons star-shaped about +z, for which the paper's g(phi) is a
/// function.
struct SwingPolygon {
  std::vector<KeyOrientation> vertices;
};

/// f(alpha) = a*b / sqrt((b cos alpha)^2 + (a sin alpha)^2), with a the
/// largest swing toward +-x and b toward +-y, both in [0.001, 180) degrees.
struct SwingEllipse {
  double half_angle_x_deg = 0.0;
  double half_angle_y_deg = 0.0;
};

/// Swing unlimited.
struct SwingNone {};

using SwingLimit = std::variant<SwingNone, SwingPolygon, SwingEllipse>;

/// Twist angle range about +z, inside [-180, 180] degrees, min <= max.
struct TwistRange {
  double min_deg = -180.0;
  double max_deg = 180.0;
};

/// One joint's limit. The rotation evaluated is q_c = P^-1 q C (P the parent
/// frame, C the child frame, as PhysX's D6 joint frames); a clamped q_c' is
/// returned as P q_c' C^-1.
struct JointLimitSpec {
  std::string joint;
  WireQuat parent_frame;
  WireQuat child_frame;
  SwingLimit swing;
  std::optional<TwistRange> twist;  ///< absent: twist unlimited
  /// The largest angular speed of the joint's rotation, degrees per second,
  /// checked from one frame of a subject to the next (speed.h); finite and
  /// >= 0, 0 = no speed limit.
  double max_speed_deg_s = 0.0;
};

/// A named, ordered set of joint limits; rotations in a batch follow this
/// order.
struct LimitSetSpec {
  std::string name;
  std::vector<JointLimitSpec> joints;
};

/// Hard caps enforced by compilation.
inline constexpr size_t kMaxJointsPerSet = 256;
inline constexpr size_t kMaxPolygonVertices = 1024;

}  // namespace jointlimits

#endif  // JOINTLIMITS_CORE_LIMIT_SPEC_H_
