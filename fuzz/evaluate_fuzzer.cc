// Frame batches into evaluation: arbitrary float bit patterns (NaN, Inf,
// denormals, huge, zero) against a fixed 5-joint set with every swing kind,
// twist ranges and frames.
#include <memory>

#include "byte_reader.h"
#include "fuzz_support.h"

namespace jointlimits {
namespace {

std::shared_ptr<const CompiledLimitSet> MakeSet() {
  LimitSetSpec s;
  s.name = "fuzz";
  JointLimitSpec a{.joint = "poly"};
  a.swing = SwingPolygon{{{40, 0}, {80, 70}, {30, 150}, {120, 200}, {60, 290}}};
  a.twist = TwistRange{-170, 170};
  JointLimitSpec b{.joint = "ellipse"};
  b.swing = SwingEllipse{100, 20};
  b.parent_frame = {0.5f, 0.5f, 0.5f, 0.5f};
  JointLimitSpec c{.joint = "none"};
  c.twist = TwistRange{-10, 10};
  c.child_frame = {0, 0.70710678f, 0, 0.70710678f};
  JointLimitSpec d{.joint = "tight"};
  d.swing = SwingPolygon{{{1, 10}, {179, 130}, {1, 250}}};
  d.twist = TwistRange{180, 180};
  JointLimitSpec e{.joint = "wide"};
  e.swing = SwingEllipse{179.9, 179.9};
  e.twist = TwistRange{-180, -179};
  s.joints = {a, b, c, d, e};
  return *CompiledLimitSet::Compile(s);
}

}  // namespace
}  // namespace jointlimits

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const auto set = jointlimits::MakeSet();
  jointlimits::fuzz::ByteReader r(data, size);
  const size_t frames = 1 + r.Byte() % 40;
  std::vector<float> q(4 * frames * set->joint_count());
  for (float& v : q) v = r.Float();
  jointlimits::fuzz::EvaluateAndCheck(*set, q, frames);
  return 0;
}
