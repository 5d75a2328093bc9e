// Unit tests of jointlimits_wire: limit-set names, the proto-to-core
// conversion, and the limit-set file codec.
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <variant>

#include "absl/strings/match.h"
#include "gtest/gtest.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"
#include "tests/support/temp_dir.h"
#include "wire/convert.h"
#include "wire/limit_set_file.h"
#include "wire/names.h"

namespace jointlimits::wire {
namespace {

using ::jointlimits::tests::TempDir;

void Write(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(NamesTest, AcceptsThePattern) {
  for (const char* name : {"a", "Z9", "a-b_c.d", "a..b", "x-"}) {
    EXPECT_TRUE(IsValidLimitSetName(name)) << name;
  }
  EXPECT_TRUE(IsValidLimitSetName(std::string(128, 'x')));
}

TEST(NamesTest, RejectsEverythingElse) {
  for (const char* name : {"", ".", "..", "../x", ".hidden", "a/b", "-a", "_a",
                           "a b", "a\\b", "caf\xc3\xa9", "a:b"}) {
    EXPECT_FALSE(IsValidLimitSetName(name)) << name;
    absl::Status s = CheckLimitSetName(name, "name");
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("name"), absl::string_view::npos);
  }
  EXPECT_FALSE(IsValidLimitSetName(std::string(129, 'x')));
  EXPECT_FALSE(IsValidLimitSetName(std::string("a\0b", 3)));
}

TEST(ConvertTest, QuaternionsKeepWireOrder) {
  v1::Quat q;
  q.set_x(1);
  q.set_y(2);
  q.set_z(3);
  q.set_w(4);
  WireQuat w = ToWireQuat(q);
  EXPECT_EQ(w.x, 1);
  EXPECT_EQ(w.y, 2);
  EXPECT_EQ(w.z, 3);
  EXPECT_EQ(w.w, 4);
}

TEST(ConvertTest, FieldByField) {
  v1::LimitSet set;
  set.set_name("s");
  v1::JointLimit* a = set.add_joints();
  a->set_joint("a");  // nothing set: identity frames, no limits
  v1::JointLimit* b = set.add_joints();
  b->set_joint("b");
  b->mutable_parent_frame()->set_x(0.6f);
  b->mutable_parent_frame()->set_w(0.8f);
  for (auto [polar, azimuth] :
       {std::pair{10.0, 0.0}, {20.0, 120.0}, {30.0, 240.0}}) {
    v1::KeyOrientation* v = b->mutable_polygon()->add_vertices();
    v->set_polar_deg(polar);
    v->set_azimuth_deg(azimuth);
  }
  b->mutable_twist()->set_min_deg(-5);
  b->mutable_twist()->set_max_deg(15);
  v1::JointLimit* c = set.add_joints();
  c->set_joint("c");
  c->mutable_ellipse()->set_half_angle_x_deg(11);
  c->mutable_ellipse()->set_half_angle_y_deg(22);
  c->set_max_speed_deg_s(720.5);

  LimitSetSpec spec = ToLimitSetSpec(set);
  ASSERT_EQ(spec.joints.size(), 3u);
  EXPECT_EQ(spec.name, "s");
  const JointLimitSpec& sa = spec.joints[0];
  EXPECT_EQ(sa.parent_frame.w, 1.0f);
  EXPECT_EQ(sa.child_frame.w, 1.0f);
  EXPECT_EQ(sa.parent_frame.x, 0.0f);
  EXPECT_TRUE(std::holds_alternative<SwingNone>(sa.swing));
  EXPECT_FALSE(sa.twist.has_value());
  const JointLimitSpec& sb = spec.joints[1];
  EXPECT_EQ(sb.parent_frame.x, 0.6f);
  EXPECT_EQ(sb.parent_frame.w, 0.8f);
  EXPECT_EQ(sb.child_frame.w, 1.0f);
  ASSERT_TRUE(std::holds_alternative<SwingPolygon>(sb.swing));
  const auto& vertices = std::get<SwingPolygon>(sb.swing).vertices;
  ASSERT_EQ(vertices.size(), 3u);
  EXPECT_EQ(vertices[2].polar_deg, 30);
  EXPECT_EQ(vertices[2].azimuth_deg, 240);
  ASSERT_TRUE(sb.twist.has_value());
  EXPECT_EQ(sb.twist->min_deg, -5);
  EXPECT_EQ(sb.twist->max_deg, 15);
  ASSERT_TRUE(std::holds_alternative<SwingEllipse>(spec.joints[2].swing));
  EXPECT_EQ(std::get<SwingEllipse>(spec.joints[2].swing).half_angle_y_deg, 22);
  EXPECT_EQ(sa.max_speed_deg_s, 0.0);  // unset: no speed limit
  EXPECT_EQ(spec.joints[2].max_speed_deg_s, 720.5);
}

// A spec made by a tool (fit) becomes a message and comes back the same.
TEST(ConvertTest, FromSpecRoundTrips) {
  LimitSetSpec spec;
  spec.name = "fitted";
  JointLimitSpec polygon;
  polygon.joint = "knee";
  polygon.parent_frame = {0.1f, 0.2f, 0.3f, 0.927362f};
  polygon.child_frame = {0.0f, 0.0f, 0.0f, 1.0f};
  polygon.swing = SwingPolygon{{{10.5, -170.0}, {20.0, -50.25}, {30.0, 60.0}}};
  polygon.twist = TwistRange{-12.5, 12.5};
  polygon.max_speed_deg_s = 720.0;
  JointLimitSpec ellipse;
  ellipse.joint = "neck";
  ellipse.swing = SwingEllipse{30.0, 45.0};
  JointLimitSpec none;
  none.joint = "free";
  spec.joints = {polygon, ellipse, none};
  const v1::LimitSet set = FromLimitSetSpec(spec);
  EXPECT_EQ(set.joints(0).polygon().vertices(1).azimuth_deg(), -50.25);
  EXPECT_TRUE(set.joints(1).has_ellipse());
  EXPECT_FALSE(set.joints(2).has_twist());
  EXPECT_EQ(set.joints(2).swing_case(), v1::JointLimit::SWING_NOT_SET);
  const LimitSetSpec back = ToLimitSetSpec(set);
  ASSERT_EQ(back.joints.size(), 3u);
  EXPECT_EQ(back.name, "fitted");
  EXPECT_EQ(back.joints[0].parent_frame.w, 0.927362f);
  EXPECT_EQ(back.joints[0].parent_frame.x, 0.1f);
  const auto& v = std::get<SwingPolygon>(back.joints[0].swing).vertices;
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[2].polar_deg, 30.0);
  EXPECT_EQ(back.joints[0].twist->min_deg, -12.5);
  EXPECT_EQ(back.joints[0].max_speed_deg_s, 720.0);
  EXPECT_EQ(back.joints[1].max_speed_deg_s, 0.0);
  EXPECT_EQ(std::get<SwingEllipse>(back.joints[1].swing).half_angle_y_deg,
            45.0);
  EXPECT_TRUE(std::holds_alternative<SwingNone>(back.joints[2].swing));
  EXPECT_FALSE(back.joints[2].twist.has_value());
}

TEST(ConvertTest, Projection) {
  EXPECT_EQ(*ToProjection(v1::PROJECTION_RADIAL), Projection::kRadial);
  EXPECT_EQ(*ToProjection(v1::PROJECTION_NEAREST), Projection::kNearest);
  EXPECT_EQ(ToProjection(5).status().code(),
            absl::StatusCode::kInvalidArgument);
}

constexpr char kElbowJson[] =
    R"({"name": "elbow", "joints": [{"joint": "r_elbow",
    "ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
    "twist": {"minDeg": -80, "maxDeg": 90}}], "version": "4"})";

TEST(LimitSetFileTest, ParsesBothFieldNamesAndRejectsUnknownOnes) {
  auto camel = ParseLimitSetJson(kElbowJson);
  ASSERT_TRUE(camel.ok()) << camel.status();
  EXPECT_EQ(camel->joints(0).ellipse().half_angle_y_deg(), 145);
  EXPECT_EQ(camel->version(), 4u);
  auto snake = ParseLimitSetJson(
      R"({"name": "s", "joints": [{"joint": "j", "parent_frame": {"w": 1},
          "ellipse": {"half_angle_x_deg": 5, "half_angle_y_deg": 6}}]})");
  ASSERT_TRUE(snake.ok()) << snake.status();
  EXPECT_EQ(snake->joints(0).ellipse().half_angle_x_deg(), 5);
  EXPECT_TRUE(snake->joints(0).has_parent_frame());

  auto unknown = ParseLimitSetJson(R"({"name": "x", "jionts": []})");
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(unknown.status().message(), "LimitSet"));
  EXPECT_FALSE(ParseLimitSetJson("{ truncated").ok());
}

TEST(LimitSetFileTest, PrintsIndentedCamelCaseWithANewlineAndRoundTrips) {
  auto set = ParseLimitSetJson(kElbowJson);
  ASSERT_TRUE(set.ok());
  const std::string json = LimitSetToJson(*set);
  ASSERT_FALSE(json.empty());
  EXPECT_EQ(json.back(), '\n');
  EXPECT_TRUE(absl::StrContains(json, "\"halfAngleXDeg\""));
  EXPECT_TRUE(absl::StrContains(json, "\n "));
  auto again = ParseLimitSetJson(json);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->SerializeAsString(), set->SerializeAsString());
}

TEST(LimitSetFileTest, ContentOnlyTakesAnyFileAsWritten) {
  TempDir dir;
  Write(dir.File("limits.txt"), R"({"joints": [{"joint": "a"}]})");
  auto set = ReadLimitSetFile(dir.File("limits.txt"), FileNaming::kContentOnly);
  ASSERT_TRUE(set.ok()) << set.status();
  EXPECT_EQ(set->name(), "");  // not filled in
  EXPECT_EQ(set->joints_size(), 1);

  auto missing =
      ReadLimitSetFile(dir.File("missing.json"), FileNaming::kContentOnly);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  Write(dir.File("broken.json"), R"({"name": "x", "joints": [)");
  auto broken =
      ReadLimitSetFile(dir.File("broken.json"), FileNaming::kContentOnly);
  EXPECT_EQ(broken.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(LimitSetFileTest, FileNamesFillOrMustMatchTheSetName) {
  TempDir dir;
  Write(dir.File("arm.json"), R"({"joints": []})");
  Write(dir.File("leg.json"), R"({"name": "other", "joints": []})");
  Write(dir.File("bad name.json"), R"({"joints": []})");
  Write(dir.File("arm.txt"), R"({"name": "arm"})");

  auto filled =
      ReadLimitSetFile(dir.File("arm.json"), FileNaming::kNamesTheSet);
  ASSERT_TRUE(filled.ok()) << filled.status();
  EXPECT_EQ(filled->name(), "arm");
  auto seeded =
      ReadLimitSetFile(dir.File("arm.json"), FileNaming::kFillsEmptyName);
  ASSERT_TRUE(seeded.ok()) << seeded.status();
  EXPECT_EQ(seeded->name(), "arm");

  // The set's own name: kept by a seed file, a mismatch in the store.
  auto own =
      ReadLimitSetFile(dir.File("leg.json"), FileNaming::kFillsEmptyName);
  ASSERT_TRUE(own.ok()) << own.status();
  EXPECT_EQ(own->name(), "other");
  auto mismatch =
      ReadLimitSetFile(dir.File("leg.json"), FileNaming::kNamesTheSet);
  EXPECT_EQ(mismatch.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(mismatch.status().message(), "other"));

  EXPECT_FALSE(
      ReadLimitSetFile(dir.File("bad name.json"), FileNaming::kNamesTheSet)
          .ok());
  EXPECT_FALSE(
      ReadLimitSetFile(dir.File("bad name.json"), FileNaming::kFillsEmptyName)
          .ok());
  EXPECT_FALSE(
      ReadLimitSetFile(dir.File("arm.txt"), FileNaming::kNamesTheSet).ok());
  ASSERT_EQ(::mkfifo(dir.File("fifo.json").c_str(), 0600), 0);
  auto fifo = ReadLimitSetFile(dir.File("fifo.json"), FileNaming::kNamesTheSet);
  EXPECT_EQ(fifo.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(LimitSetFileTest, DirectoryScanSortsSkipsAndReportsDamage) {
  TempDir dir;
  Write(dir.File("b.json"), R"({"joints": []})");
  Write(dir.File("a.json"), R"({"name": "a", "joints": []})");
  Write(dir.File("c.json"), "{nope");
  Write(dir.File(".a.json.tmp-1-1"), "{");
  Write(dir.File("notes.txt"), "not a set");
  LimitSetDirContents contents =
      ReadLimitSetDir(dir.path().string(), FileNaming::kNamesTheSet);
  EXPECT_TRUE(contents.readable);
  EXPECT_EQ(contents.json_files_seen, 3u);
  ASSERT_EQ(contents.files.size(), 2u);
  EXPECT_EQ(contents.files[0].set.name(), "a");
  EXPECT_EQ(contents.files[1].set.name(), "b");
  ASSERT_EQ(contents.damaged.size(), 1u);
  EXPECT_EQ(contents.damaged[0].path, dir.File("c.json"));
  EXPECT_EQ(contents.damaged[0].status.code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(std::filesystem::exists(dir.File("c.json")));  // untouched

  LimitSetDirContents none =
      ReadLimitSetDir(dir.File("missing"), FileNaming::kNamesTheSet);
  EXPECT_FALSE(none.readable);
  EXPECT_TRUE(absl::StrContains(none.error, "missing")) << none.error;
}

}  // namespace
}  // namespace jointlimits::wire
