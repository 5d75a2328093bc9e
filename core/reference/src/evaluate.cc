// Evaluation of one rotation by the reference: hygiene, swing-twist split,
// verdict, excess and clamp, exactly as the model's definitions (reference.h).
#include <cmath>
#include <limits>

#include "jointlimits/reference/reference.h"

namespace jointlimits::reference {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Quat FromWire(const WireQuat& q) {
  return Normalized(Quat{q.x, q.y, q.z, q.w});
}

bool AllFinite(const Quat& q) {
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) &&
         std::isfinite(q.w);
}

/// (0, 0, sin(t/2), cos(t/2)): the rotation by t about +z.
Quat TwistFromDeg(double t_deg) {
  return FromAxisAngleDeg(Vec3{0.0, 0.0, 1.0}, t_deg);
}

}  // namespace

Quat ConstraintRotation(const JointLimitSpec& limit, const Quat& q) {
  const Quat p = FromWire(limit.parent_frame);
  const Quat c = FromWire(limit.child_frame);
  return Multiply(Multiply(Conjugate(p), q), c);
}

Quat JointRotation(const JointLimitSpec& limit, const Quat& q_c) {
  const Quat p = FromWire(limit.parent_frame);
  const Quat c = FromWire(limit.child_frame);
  return Multiply(Multiply(p, q_c), Conjugate(c));
}

/// Jolt's Quat::GetSwingTwist on a canonical q_c (w >= 0; w == 0: z >= 0):
/// twist = (0, 0, z, w) / sqrt(z^2 + w^2) (identity when z = w = 0), swing =
/// q_c twist^-1, which has zero z component. t = 2 atan2(z, w): with w >= 0
/// it lies in [-180, 180], and -180 would need w = 0 and z < 0, which the
/// canonical sign excludes, so t is in (-180, 180].
///
/// a' = R(q_c) z = R(swing) z because the twist fixes z. For swing (x, y, 0,
/// w) the third column of its rotation matrix gives a' = (2wy, -2wx, 1 -
/// 2(x^2 + y^2)), so with w >= 0 the azimuth of a' is atan2(-x, y): the swing
/// axis angle phi = atan2(y, x) minus 90 degrees. This also is the model's
/// rule at psi = 180 (w = 0, a' = -z), and it keeps full precision near 180
/// where a'_x and a'_y vanish.
SwingTwist Decompose(const Quat& q_c) {
  SwingTwist st;
  Quat q = q_c;
  if (q.w < 0.0 || (q.w == 0.0 && q.z < 0.0)) q = Negated(q);
  q.w += 0.0;  // -0 -> +0, so that atan2(z, w) never sees a negative zero
  st.q_c = q;
  const double r = std::hypot(q.z, q.w);
  if (r == 0.0) {
    st.twist = Quat{};
    st.twist_deg = 0.0;
  } else {
    st.twist = Quat{0.0, 0.0, q.z / r, q.w / r};
    st.twist_deg = 2.0 * std::atan2(q.z, q.w) * kDegPerRad;
  }
  st.swing = Multiply(q, Conjugate(st.twist));
  st.swing.z = 0.0;  // exactly zero in exact arithmetic
  st.direction = Rotate(q, Vec3{0.0, 0.0, 1.0});
  st.psi_deg = PolarDeg(st.direction);
  st.alpha_deg = std::atan2(-st.swing.x, st.swing.y) * kDegPerRad;
  return st;
}

Quat SwingFromPolar(double psi_deg, double alpha_deg) {
  const double a = alpha_deg * kRadPerDeg;
  return FromAxisAngleDeg(Vec3{-std::sin(a), std::cos(a), 0.0}, psi_deg);
}

Result Evaluate(const JointLimitSpec& limit,
                const std::array<double, 4>& q_xyzw, Projection projection) {
  Result r;
  const Quat q = FromXyzw(q_xyzw);

  // Hygiene first: non-finite or (nearly) zero inputs get the rest pose.
  const double norm = AllFinite(q) ? RobustNorm(q) : kNaN;
  if (!(norm >= static_cast<double>(kMinNorm))) {
    r.status = kStatusInvalidInput;
    r.clamped_xyzw = ToXyzw(JointRotation(limit, Quat{}));
    r.swing_distance_deg = r.twist_distance_deg = kNaN;
    r.psi_deg = r.alpha_deg = r.twist_deg = r.boundary_deg = kNaN;
    return r;
  }
  if (std::abs(norm - 1.0) > static_cast<double>(kNormTolerance)) {
    r.status |= kStatusRenormalized;
  }
  const Quat qn = Normalized(q);

  const SwingTwist st = Decompose(ConstraintRotation(limit, qn));
  r.psi_deg = st.psi_deg;
  r.alpha_deg = st.alpha_deg;
  r.twist_deg = st.twist_deg;
  r.boundary_deg = BoundaryPolarDeg(limit.swing, st.alpha_deg);

  // Swing: valid iff psi <= f(alpha).
  const bool swing_out = st.psi_deg > r.boundary_deg;
  if (swing_out) r.status |= kStatusSwingOutside;
  r.swing_excess_deg = swing_out ? st.psi_deg - r.boundary_deg : 0.0;
  const double to_boundary = DistanceToBoundaryDeg(limit.swing, st.direction);
  r.swing_distance_deg = swing_out ? to_boundary : -to_boundary;

  // Twist: valid iff min <= t <= max.
  bool twist_out = false;
  if (limit.twist.has_value()) {
    twist_out = !TwistInside(*limit.twist, st.twist_deg);
    r.twist_excess_deg = TwistExcessDeg(*limit.twist, st.twist_deg);
    r.twist_distance_deg = TwistDistanceDeg(*limit.twist, st.twist_deg);
  } else {
    r.twist_distance_deg = -kInf;
  }
  if (twist_out) r.status |= kStatusTwistOutside;

  if (!swing_out && !twist_out) {
    r.clamped_xyzw = ToXyzw((r.status & kStatusRenormalized) ? qn : q);
    return r;
  }

  Quat swing = st.swing;
  if (swing_out && projection == Projection::kRadial) {
    // The paper's step 4: keep alpha (the axis u), set psi = f(alpha).
    swing = SwingFromPolar(r.boundary_deg, st.alpha_deg);
  } else if (swing_out) {
    // Nearest: the geodesically closest point of the region, which for a
    // point outside a closed region lies on its boundary.
    const Vec3 b = NearestBoundaryPoint(limit.swing, st.direction);
    swing = SwingFromPolar(PolarDeg(b), std::atan2(b.y, b.x) * kDegPerRad);
  }
  Quat twist = st.twist;
  if (twist_out) {
    twist = TwistFromDeg(ClampTwistDeg(*limit.twist, st.twist_deg));
  }

  Quat out = Normalized(JointRotation(limit, Multiply(swing, twist)));
  if (Dot(out, qn) < 0.0) out = Negated(out);  // the input's hemisphere
  r.clamped_xyzw = ToXyzw(out);
  return r;
}

}  // namespace jointlimits::reference
