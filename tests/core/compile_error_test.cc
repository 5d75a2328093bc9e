// Every compile error of the limit rules (core/src/validate.h), each checked to
// be INVALID_ARGUMENT with a message naming the joint and the field (the form
// is `joint "NAME": FIELD: PROBLEM`; only the joint and field are matched, as
// substrings), and the accepted limits right at each rule's edge.
#include <cmath>
#include <limits>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"

namespace jointlimits {
namespace {

using ::testing::AllOf;
using ::testing::AnyOf;
using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

SwingPolygon Pentagon() {
  return SwingPolygon{{{40, 0}, {50, 72}, {60, 144}, {50, 216}, {45, 288}}};
}

JointLimitSpec Joint(const std::string& name, SwingLimit swing,
                     std::optional<TwistRange> twist = {}) {
  JointLimitSpec j;
  j.joint = name;
  j.swing = std::move(swing);
  j.twist = twist;
  return j;
}

/// A set of a valid "hip" joint followed by `j`.
LimitSetSpec SetWith(const JointLimitSpec& j) {
  LimitSetSpec s;
  s.name = "body";
  s.joints.push_back(Joint("hip", SwingEllipse{30, 40}, TwistRange{-10, 10}));
  s.joints.push_back(j);
  return s;
}

/// Compiling `spec` fails with INVALID_ARGUMENT and a message containing
/// `joint "NAME"` and every one of `fields`.
void ExpectError(const LimitSetSpec& spec, const std::string& joint,
                 const std::vector<::testing::Matcher<std::string>>& fields) {
  auto r = CompiledLimitSet::Compile(spec);
  ASSERT_FALSE(r.ok()) << "compiled although joint \"" << joint
                       << "\" is invalid";
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string message(r.status().message());
  EXPECT_THAT(message, HasSubstr("joint \"" + joint + "\""));
  for (const auto& f : fields) EXPECT_THAT(message, f);
}

void ExpectCompiles(const LimitSetSpec& spec) {
  auto r = CompiledLimitSet::Compile(spec);
  EXPECT_TRUE(r.ok()) << r.status();
}

// Field names as in limit_spec.h, with a space allowed for the underscore.
::testing::Matcher<std::string> Field(const std::string& f) {
  std::string spaced = f;
  for (char& c : spaced) c = c == '_' ? ' ' : c;
  return AnyOf(HasSubstr(f), HasSubstr(spaced));
}

TEST(CompileErrors, PolygonWithFewerThanThreeVertices) {
  ExpectError(SetWith(Joint("l_wrist", SwingPolygon{{{40, 0}, {40, 120}}})),
              "l_wrist", {HasSubstr("vert")});
  ExpectError(SetWith(Joint("l_wrist", SwingPolygon{})), "l_wrist",
              {HasSubstr("vert")});
}

TEST(CompileErrors, PolygonWithMoreThan1024Vertices) {
  SwingPolygon p;
  for (int i = 0; i < 1025; ++i) p.vertices.push_back({40, i * 360.0 / 1025});
  ExpectError(SetWith(Joint("spine", p)), "spine",
              {HasSubstr("vert"), HasSubstr("1024")});
}

TEST(CompileErrors, PolarAngleOutsideOpenInterval) {
  // Below 0.001 deg a float32 polygon degenerates (fuzz finding 2026-12-12:
  // polar 1e-193 gave non-finite clamps).
  for (double polar : {0.0, 180.0, -5.0, 190.0, 1e-193, 0.000999}) {
    SwingPolygon p = Pentagon();
    p.vertices[2].polar_deg = polar;
    ExpectError(SetWith(Joint("neck", p)), "neck",
                {HasSubstr("vertex 2"), HasSubstr("polar")});
  }
}

TEST(CompileErrors, AzimuthGapOf190Degrees) {
  // A gap past 180 degrees: gaps 50, 50, 50, 190, 20.
  SwingPolygon p{{{40, 0}, {40, 50}, {40, 100}, {40, 150}, {40, 340}}};
  ExpectError(
      SetWith(Joint("l_shoulder", p)), "l_shoulder",
      {HasSubstr("vertex 3"), HasSubstr("azimuth"), HasSubstr("vertex 4")});
}

TEST(CompileErrors, AzimuthGapOfExactly180OrZero) {
  SwingPolygon half{{{40, 0}, {40, 90}, {40, 180}, {40, 270}}};
  half.vertices[2].azimuth_deg = 270;  // gap 1 -> 2 is 180
  half.vertices[3].azimuth_deg = 300;
  ExpectError(SetWith(Joint("r_hip", half)), "r_hip",
              {HasSubstr("vertex 1"), HasSubstr("azimuth")});
  SwingPolygon dup = Pentagon();
  dup.vertices[1].azimuth_deg = dup.vertices[0].azimuth_deg;  // gap 0
  ExpectError(SetWith(Joint("r_hip", dup)), "r_hip",
              {HasSubstr("vertex 0"), HasSubstr("azimuth")});
}

TEST(CompileErrors, ClockwisePolygon) {
  // Listed clockwise: every counter-clockwise gap is 288 > 180.
  SwingPolygon p{{{40, 288}, {40, 216}, {40, 144}, {40, 72}, {40, 0}}};
  ExpectError(SetWith(Joint("r_knee", p)), "r_knee",
              {HasSubstr("vertex 0"), HasSubstr("azimuth")});
}

TEST(CompileErrors, PolygonWindingTwice) {
  // Gaps 100 x 7 + 20 = 720: every gap is fine, but it winds twice.
  SwingPolygon p;
  const double az[] = {0, 100, 200, 300, 40, 140, 240, 340};
  for (int i = 0; i < 8; ++i) p.vertices.push_back({30.0 + 5 * (i % 2), az[i]});
  ExpectError(SetWith(Joint("tail", p)), "tail", {HasSubstr("vert")});
}

TEST(CompileErrors, NonFinitePolygonValues) {
  for (double bad : {kNaN, kInf, -kInf}) {
    SwingPolygon p = Pentagon();
    p.vertices[1].polar_deg = bad;
    ExpectError(SetWith(Joint("jaw", p)), "jaw",
                {HasSubstr("vertex 1"), HasSubstr("polar")});
    p = Pentagon();
    p.vertices[4].azimuth_deg = bad;
    ExpectError(SetWith(Joint("jaw", p)), "jaw",
                {HasSubstr("vertex 4"), HasSubstr("azimuth")});
  }
}

TEST(CompileErrors, EllipseHalfAnglesOutsideOpenInterval) {
  // Below 0.001 deg 1/a^2 overflows float32 (fuzz finding 2026-12-12: half
  // angles near 1e-193 gave non-finite clamps).
  for (double bad :
       {0.0, 180.0, -10.0, 200.0, kNaN, kInf, 1e-193, 1e-30, 0.000999}) {
    ExpectError(SetWith(Joint("l_hip", SwingEllipse{bad, 30})), "l_hip",
                {Field("half_angle_x")});
    ExpectError(SetWith(Joint("l_hip", SwingEllipse{30, bad})), "l_hip",
                {Field("half_angle_y")});
  }
}

TEST(CompileErrors, TwistMinGreaterThanMax) {
  ExpectError(SetWith(Joint("l_elbow", SwingNone{}, TwistRange{20, 10})),
              "l_elbow", {HasSubstr("twist"), Field("min_deg")});
}

TEST(CompileErrors, TwistOutsideMinus180To180) {
  ExpectError(SetWith(Joint("l_elbow", SwingNone{}, TwistRange{-181, 0})),
              "l_elbow", {HasSubstr("twist"), Field("min_deg")});
  ExpectError(SetWith(Joint("l_elbow", SwingNone{}, TwistRange{0, 180.5})),
              "l_elbow", {HasSubstr("twist"), Field("max_deg")});
}

TEST(CompileErrors, NonFiniteTwist) {
  for (double bad : {kNaN, kInf, -kInf}) {
    ExpectError(SetWith(Joint("r_ankle", SwingNone{}, TwistRange{bad, 10})),
                "r_ankle", {HasSubstr("twist"), Field("min_deg")});
    ExpectError(SetWith(Joint("r_ankle", SwingNone{}, TwistRange{-10, bad})),
                "r_ankle", {HasSubstr("twist"), Field("max_deg")});
  }
}

TEST(CompileErrors, NonUnitZeroOrNonFiniteFrames) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const WireQuat bad[] = {{0, 0, 0, 2},
                          {0, 0, 0, 0},
                          {0.1f, 0, 0, 1},
                          {nan, 0, 0, 1},
                          {0, 0, 0, INFINITY}};
  for (const WireQuat& q : bad) {
    JointLimitSpec j = Joint("r_shoulder", SwingEllipse{30, 30});
    j.parent_frame = q;
    ExpectError(SetWith(j), "r_shoulder", {Field("parent_frame")});
    j = Joint("r_shoulder", SwingEllipse{30, 30});
    j.child_frame = q;
    ExpectError(SetWith(j), "r_shoulder", {Field("child_frame")});
  }
}

TEST(CompileErrors, EmptyJointName) {
  auto r = CompiledLimitSet::Compile(SetWith(Joint("", SwingNone{})));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()),
              AllOf(HasSubstr("name"), HasSubstr("empty")));
}

TEST(CompileErrors, DuplicateJointName) {
  ExpectError(SetWith(Joint("hip", SwingNone{})), "hip", {HasSubstr("name")});
}

TEST(CompileErrors, MoreThan256Joints) {
  LimitSetSpec s;
  s.name = "crowd";
  for (int i = 0; i < 257; ++i) {
    s.joints.push_back(Joint(absl::StrCat("j", i), SwingNone{}));
  }
  auto r = CompiledLimitSet::Compile(s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()),
              AllOf(HasSubstr("joints"), HasSubstr("256")));
}

TEST(CompileErrors, TheFirstInvalidJointIsTheOneNamed) {
  LimitSetSpec s = SetWith(Joint("ok", SwingEllipse{10, 10}));
  s.joints.push_back(Joint("bad", SwingEllipse{0, 10}));
  ExpectError(s, "bad", {Field("half_angle_x")});
}

// Right at the edge of every rule: accepted.

TEST(CompileAccepts, LimitsAtTheEdgeOfEveryRule) {
  // Gaps 179.9, 179.9, 0.2; polar at the ends of [0.001, 180); listed across 0.
  ExpectCompiles(SetWith(
      Joint("a", SwingPolygon{{{0.001, 350}, {179.999, 169.9}, {90, 349.8}}})));
  ExpectCompiles(SetWith(Joint("b", SwingEllipse{179.9, 0.1})));
  ExpectCompiles(SetWith(Joint("b", SwingEllipse{0.001, 179.999})));
  ExpectCompiles(SetWith(Joint("c", SwingNone{}, TwistRange{-180, 180})));
  ExpectCompiles(SetWith(Joint("d", SwingNone{}, TwistRange{25, 25})));
  // Frames rounded to float from a unit quaternion.
  JointLimitSpec f = Joint("e", SwingEllipse{30, 30});
  f.parent_frame = {0.18257418f, 0.36514837f, 0.54772256f, 0.73029674f};
  f.child_frame = {0.0f, 0.70710677f, 0.0f, 0.70710677f};
  ExpectCompiles(SetWith(f));
}

TEST(CompileAccepts, Exactly256JointsAnd1024Vertices) {
  LimitSetSpec s;
  s.name = "full";
  SwingPolygon p;
  for (int i = 0; i < 1024; ++i) {
    p.vertices.push_back({40 + 20 * std::sin(i * 0.1), i * 360.0 / 1024});
  }
  for (int i = 0; i < 256; ++i) {
    s.joints.push_back(Joint(absl::StrCat("j", i),
                             i == 0 ? SwingLimit{p} : SwingLimit{SwingNone{}}));
  }
  auto r = CompiledLimitSet::Compile(s);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ((*r)->joint_count(), 256u);
  EXPECT_EQ((*r)->joint_names()[255], "j255");
  EXPECT_EQ((*r)->name(), "full");
}

}  // namespace
}  // namespace jointlimits
