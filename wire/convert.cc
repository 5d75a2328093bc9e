#include "wire/convert.h"

#include <variant>

#include "absl/strings/str_cat.h"

namespace jointlimits::wire {

// The server sends the core's status bytes as they are: the core's bits are
// the wire's StatusBit values.
static_assert(kStatusSwingOutside == v1::STATUS_BIT_SWING_OUTSIDE);
static_assert(kStatusTwistOutside == v1::STATUS_BIT_TWIST_OUTSIDE);
static_assert(kStatusRenormalized == v1::STATUS_BIT_RENORMALIZED);
static_assert(kStatusInvalidInput == v1::STATUS_BIT_INVALID_INPUT);
static_assert(kStatusTooFast == v1::STATUS_BIT_TOO_FAST);

WireQuat ToWireQuat(const v1::Quat& q) {
  return WireQuat{q.x(), q.y(), q.z(), q.w()};
}

WireQuat FrameOrIdentity(bool has_frame, const v1::Quat& frame) {
  return has_frame ? ToWireQuat(frame) : WireQuat{};
}

LimitSetSpec ToLimitSetSpec(const v1::LimitSet& set) {
  LimitSetSpec spec;
  spec.name = set.name();
  spec.joints.reserve(set.joints_size());
  for (const v1::JointLimit& in : set.joints()) {
    JointLimitSpec& out = spec.joints.emplace_back();
    out.joint = in.joint();
    out.parent_frame =
        FrameOrIdentity(in.has_parent_frame(), in.parent_frame());
    out.child_frame = FrameOrIdentity(in.has_child_frame(), in.child_frame());
    switch (in.swing_case()) {
      case v1::JointLimit::kPolygon: {
        SwingPolygon polygon;
        polygon.vertices.reserve(in.polygon().vertices_size());
        for (const v1::KeyOrientation& v : in.polygon().vertices()) {
          polygon.vertices.push_back(
              KeyOrientation{v.polar_deg(), v.azimuth_deg()});
        }
        out.swing = std::move(polygon);
        break;
      }
      case v1::JointLimit::kEllipse:
        out.swing = SwingEllipse{in.ellipse().half_angle_x_deg(),
                                 in.ellipse().half_angle_y_deg()};
        break;
      case v1::JointLimit::SWING_NOT_SET:
        out.swing = SwingNone{};
        break;
    }
    if (in.has_twist()) {
      out.twist = TwistRange{in.twist().min_deg(), in.twist().max_deg()};
    }
    out.max_speed_deg_s = in.max_speed_deg_s();
  }
  return spec;
}

namespace {

void SetQuat(const WireQuat& q, v1::Quat* out) {
  out->set_x(q.x);
  out->set_y(q.y);
  out->set_z(q.z);
  out->set_w(q.w);
}

}  // namespace

v1::LimitSet FromLimitSetSpec(const LimitSetSpec& spec) {
  v1::LimitSet set;
  set.set_name(spec.name);
  for (const JointLimitSpec& in : spec.joints) {
    v1::JointLimit* out = set.add_joints();
    out->set_joint(in.joint);
    SetQuat(in.parent_frame, out->mutable_parent_frame());
    SetQuat(in.child_frame, out->mutable_child_frame());
    if (const auto* polygon = std::get_if<SwingPolygon>(&in.swing)) {
      v1::SwingPolygon* p = out->mutable_polygon();
      for (const KeyOrientation& v : polygon->vertices) {
        v1::KeyOrientation* k = p->add_vertices();
        k->set_polar_deg(v.polar_deg);
        k->set_azimuth_deg(v.azimuth_deg);
      }
    } else if (const auto* ellipse = std::get_if<SwingEllipse>(&in.swing)) {
      out->mutable_ellipse()->set_half_angle_x_deg(ellipse->half_angle_x_deg);
      out->mutable_ellipse()->set_half_angle_y_deg(ellipse->half_angle_y_deg);
    }
    if (in.twist) {
      out->mutable_twist()->set_min_deg(in.twist->min_deg);
      out->mutable_twist()->set_max_deg(in.twist->max_deg);
    }
    out->set_max_speed_deg_s(in.max_speed_deg_s);
  }
  return set;
}

absl::StatusOr<Projection> ToProjection(int projection) {
  switch (projection) {
    case v1::PROJECTION_RADIAL:
      return Projection::kRadial;
    case v1::PROJECTION_NEAREST:
      return Projection::kNearest;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "projection: unknown value ", projection,
          " (want PROJECTION_RADIAL = 0 or PROJECTION_NEAREST = 1)"));
  }
}

}  // namespace jointlimits::wire
