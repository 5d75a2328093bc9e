// The double-precision reference of the joint-limit model.
//
/// Written plainly from the model's definitions (below) and Liu & Prakash,
/// sharing no code with the fast path in core/src. Trigonometry is
/// used freely; speed is not a goal. All angles are in degrees.
///
/// Model, for one joint with parent frame P and child frame C:
///   q_c = P^-1 q C, canonicalized to w >= 0 (w == 0: z >= 0);
///   q_c = swing * twist, twist = (0, 0, z, w) / sqrt(z^2 + w^2) (Jolt's
///   Quat::GetSwingTwist; identity when z = w = 0), swing = q_c twist^-1;
///   t = 2 atan2(z, w) in (-180, 180];
///   a' = R(q_c) z, psi = angle(+z, a'), alpha = atan2(a'_y, a'_x) (at psi =
///   180 from the swing axis u: alpha = atan2(u_y, u_x) - 90, the paper's
///   phi = alpha + 90);
///   valid iff psi <= f(alpha) and t in [min, max].
#ifndef JOINTLIMITS_REFERENCE_REFERENCE_H_
#define JOINTLIMITS_REFERENCE_REFERENCE_H_

#include <array>
#include <cstdint>
#include <optional>

#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"
#include "jointlimits/reference/quat.h"

namespace jointlimits::reference {

/// Everything the reference knows about one evaluated rotation.
struct Result {
  /// kStatus* bits of evaluate.h.
  uint8_t status = 0;
  /// max(0, psi - f(alpha)); 0 for an invalid input.
  double swing_excess_deg = 0.0;
  /// Smallest rotation about z bringing t into [min, max]; 0 when inside.
  double twist_excess_deg = 0.0;
  /// The clamped rotation (x, y, z, w): the input itself when valid (unit
  /// only if it was renormalized), P q_c' C^-1 when outside, P C^-1 when the
  /// input was invalid.
  std::array<double, 4> clamped_xyzw = {0.0, 0.0, 0.0, 1.0};
  double psi_deg = 0.0;
  double alpha_deg = 0.0;
  double twist_deg = 0.0;
  /// f(alpha); 180 when the swing is unlimited.
  double boundary_deg = 180.0;
  /// Signed geodesic distance from a' to the swing boundary: > 0 outside,
  /// < 0 inside, -infinity when the swing is unlimited.
  double swing_distance_deg = 0.0;
  /// Signed distance of t to the nearer end of the twist range around the
  /// circle: > 0 outside, <= 0 inside, -infinity when the twist is unlimited.
  double twist_distance_deg = 0.0;
};

/// Swing and twist of a unit q_c, canonicalized as in the model above.
struct SwingTwist {
  Quat q_c;        ///< canonical (w >= 0; w == 0: z >= 0)
  Quat swing;      ///< (x, y, 0, w), w >= 0
  Quat twist;      ///< (0, 0, z, w), w >= 0
  Vec3 direction;  ///< a' = R(q_c) z
  double psi_deg = 0.0;
  double alpha_deg = 0.0;
  double twist_deg = 0.0;
};

/// Evaluates one rotation `q_xyzw` (any scale, possibly non-finite) against
/// `limit`, and clamps it with `projection` when outside.
Result Evaluate(const JointLimitSpec& limit,
                const std::array<double, 4>& q_xyzw, Projection projection);

/// q_c = P^-1 q C for a unit q (frames normalized first).
Quat ConstraintRotation(const JointLimitSpec& limit, const Quat& q);
/// P q_c C^-1 (frames normalized first).
Quat JointRotation(const JointLimitSpec& limit, const Quat& q_c);

/// The swing-twist split of a unit q_c (see the header comment).
SwingTwist Decompose(const Quat& q_c);

/// The direct rotation (paper eq. 7) taking +z to the direction with polar
/// angle `psi_deg` and azimuth `alpha_deg`: axis (-sin alpha, cos alpha, 0).
Quat SwingFromPolar(double psi_deg, double alpha_deg);

/// f(alpha): the polar angle where the half-meridian at azimuth `alpha_deg`
/// meets the swing boundary; 180 for SwingNone.
double BoundaryPolarDeg(const SwingLimit& swing, double alpha_deg);

/// Whether direction `d` (unit) is in the allowed swing region,
/// polar(d) <= f(azimuth(d)); directions at +z are always inside.
bool SwingInside(const SwingLimit& swing, const Vec3& d);

/// Geodesic distance in degrees from unit `d` to the boundary curve of the
/// swing region (unsigned); +infinity for SwingNone.
double DistanceToBoundaryDeg(const SwingLimit& swing, const Vec3& d);

/// The point of the boundary curve geodesically closest to unit `d`; for
/// SwingNone, `d` itself.
Vec3 NearestBoundaryPoint(const SwingLimit& swing, const Vec3& d);

/// True when t (in (-180, 180]) lies in `range`; t = 180 counts as -180.
bool TwistInside(const TwistRange& range, double t_deg);
/// The smallest rotation about z taking t into `range`, measured around the
/// circle (t = 175 with [-150, 100] gives 35); 0 when inside.
double TwistExcessDeg(const TwistRange& range, double t_deg);
/// Signed distance to the nearer end around the circle (> 0 outside).
double TwistDistanceDeg(const TwistRange& range, double t_deg);
/// The end of `range` the excess measured (t itself when inside); on an
/// exact tie, the end a plain clamp of t gives.
double ClampTwistDeg(const TwistRange& range, double t_deg);

}  // namespace jointlimits::reference

#endif  // JOINTLIMITS_REFERENCE_REFERENCE_H_
