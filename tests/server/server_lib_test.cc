// Unit tests of jointlimits_server_lib: log text, the registry, the store,
// the catalog and the batch evaluator, without gRPC.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/core/evaluate.h"
#include "server/batch_evaluator.h"
#include "server/catalog.h"
#include "server/log_format.h"
#include "server/registry.h"
#include "server/store.h"
#include "tests/support/temp_dir.h"

namespace jointlimits::server {
namespace {

namespace fs = std::filesystem;

v1::LimitSet EllipseSet(const std::string& name, double half_angle,
                        int joints = 1) {
  v1::LimitSet set;
  set.set_name(name);
  for (int i = 0; i < joints; ++i) {
    v1::JointLimit* j = set.add_joints();
    j->set_joint(absl::StrCat("j", i));
    j->mutable_ellipse()->set_half_angle_x_deg(half_angle);
    j->mutable_ellipse()->set_half_angle_y_deg(half_angle);
  }
  return set;
}

using ::jointlimits::tests::TempDir;

TEST(LogTextTest, OneLineEscapedAndBounded) {
  EXPECT_EQ(LogText("plain text"), "plain text");
  EXPECT_EQ(LogText(std::string("a\nb\0z\"\\", 7)), "a\\nb\\x00z\\\"\\\\");
  EXPECT_EQ(LogText("caf\xc3\xa9"), "caf\\xc3\\xa9");
  // Bounded in escaped bytes, cut between escape sequences.
  EXPECT_EQ(LogText("abcdef", 4), "abcd...");
  EXPECT_EQ(LogText("abcd", 4), "abcd");
  EXPECT_EQ(LogText("ab\x01\x02", 7), "ab\\x01...");
  EXPECT_EQ(LogText("ab\x01\x02", 5), "ab...");
  EXPECT_EQ(LogText("a\n\n", 4), "a\\n...");
  const std::string big(100000, '\x01');
  const std::string logged = LogText(big);
  EXPECT_LE(logged.size(), 512u + 3);
  EXPECT_EQ(logged.find('\x01'), std::string::npos);
  EXPECT_EQ(logged.substr(logged.size() - 3), "...");
}

TEST(RegistryTest, SnapshotsAreImmutable) {
  Registry registry;
  auto empty = registry.Current();
  auto entry = CompileEntry(EllipseSet("a", 30));
  ASSERT_TRUE(entry.ok()) << entry.status();
  registry.Upsert(*entry);
  auto one = registry.Current();
  EXPECT_EQ(empty->Find("a"), nullptr);
  ASSERT_NE(one->Find("a"), nullptr);
  EXPECT_GT(one->generation, empty->generation);
  registry.Erase("a");
  EXPECT_NE(one->Find("a"), nullptr);
  EXPECT_EQ(registry.Current()->Find("a"), nullptr);
}

TEST(RegistryTest, CacheFollowsGeneration) {
  Registry registry;
  SnapshotCache cache(&registry);
  EXPECT_EQ(cache.Get().Find("a"), nullptr);
  registry.Upsert(*CompileEntry(EllipseSet("a", 30)));
  EXPECT_NE(cache.Get().Find("a"), nullptr);
  const RegistrySnapshot* same = &cache.Get();
  EXPECT_EQ(&cache.Get(), same);  // no reload without a change
}

TEST(StoreTest, WriteLoadRemove) {
  TempDir dir;
  auto store = Store::Open(dir.path().string());
  ASSERT_TRUE(store.ok()) << store.status();
  v1::LimitSet set = EllipseSet("arm", 25, 2);
  set.set_version(3);
  ASSERT_TRUE((*store)->Write(set).ok());
  EXPECT_TRUE(fs::exists(dir.path() / "arm.json"));

  // A damaged file and a leftover temporary file.
  std::ofstream(dir.path() / "bad.json") << "{nope";
  std::ofstream(dir.path() / ".arm.json.tmp-1-1") << "{";
  wire::LimitSetDirContents contents = (*store)->LoadAll();
  ASSERT_EQ(contents.files.size(), 1u);
  EXPECT_EQ(contents.files[0].set.SerializeAsString(), set.SerializeAsString());
  EXPECT_EQ(contents.damaged.size(), 1u);
  EXPECT_EQ(contents.json_files_seen, 2u);
  EXPECT_TRUE(fs::exists(dir.path() / "bad.json"));
  EXPECT_FALSE(fs::exists(dir.path() / ".arm.json.tmp-1-1"));

  ASSERT_TRUE((*store)->Remove("arm").ok());
  EXPECT_FALSE(fs::exists(dir.path() / "arm.json"));
  EXPECT_FALSE((*store)->Write(EllipseSet("../x", 10)).ok());
}

TEST(StoreTest, OneServerPerDirectory) {
  TempDir dir;
  auto first = Store::Open(dir.path().string());
  ASSERT_TRUE(first.ok());
  auto second = Store::Open(dir.path().string());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  first->reset();
  EXPECT_TRUE(Store::Open(dir.path().string()).ok());
}

TEST(CatalogTest, VersionsAndCompareAndSwap) {
  TempDir dir;
  auto store = Store::Open(dir.path().string());
  ASSERT_TRUE(store.ok());
  Registry registry;
  Catalog catalog(store->get(), &registry);
  ASSERT_TRUE(catalog.LoadAtStartup("").ok());

  auto v1 = catalog.Put(EllipseSet("s", 30), 0);
  ASSERT_TRUE(v1.ok()) << v1.status();
  EXPECT_EQ(v1->version(), 1u);
  EXPECT_EQ(catalog.Put(EllipseSet("s", 31), 1)->version(), 2u);
  EXPECT_EQ(catalog.Put(EllipseSet("s", 32), 1).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(registry.Current()->Find("s")->version(), 2u);
  EXPECT_EQ(catalog.Put(EllipseSet("s", 0), 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(catalog.Delete("s", 1).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(*catalog.Delete("s", 2), 2u);
  EXPECT_EQ(catalog.Delete("s", 0).status().code(),
            absl::StatusCode::kNotFound);

  // A second catalog on the same directory loads what the first stored.
  ASSERT_TRUE(catalog.Put(EllipseSet("t", 30), 0).ok());
  ASSERT_TRUE(catalog.Put(EllipseSet("t", 35), 0).ok());
  store->reset();
  auto reopened = Store::Open(dir.path().string());
  ASSERT_TRUE(reopened.ok());
  Registry registry2;
  Catalog catalog2(reopened->get(), &registry2);
  ASSERT_TRUE(catalog2.LoadAtStartup("").ok());
  ASSERT_NE(registry2.Current()->Find("t"), nullptr);
  EXPECT_EQ(registry2.Current()->Find("t")->version(), 2u);
  EXPECT_EQ(registry2.Current()->sets.size(), 1u);
}

TEST(BatchEvaluatorTest, ResultsAndErrors) {
  Registry registry;
  registry.Upsert(*CompileEntry(EllipseSet("s", 30, 2)));
  auto snapshot = registry.Current();

  v1::FrameBatch batch;
  batch.set_seq(9);
  batch.set_limit_set("s");
  batch.set_frame_count(1);
  for (float f : {0.f, 0.f, 0.f, 1.f, 0.7071068f, 0.f, 0.f, 0.7071068f}) {
    batch.add_rotations(f);
  }
  v1::FrameResult result;
  ASSERT_TRUE(EvaluateBatch(*snapshot, batch, &result).ok());
  EXPECT_EQ(result.seq(), 9u);
  EXPECT_EQ(result.limit_set_version(), 0u);  // not stored: version 0
  ASSERT_EQ(result.status().size(), 2u);
  EXPECT_EQ(result.status()[0], 0);
  EXPECT_EQ(result.status()[1], kStatusSwingOutside);
  EXPECT_EQ(result.violating_frames(), 1u);
  EXPECT_EQ(result.rotations_size(), 0);
  EXPECT_EQ(result.swing_excess_deg_size(), 0);

  batch.set_clamp(true);
  batch.set_report_excess(true);
  ASSERT_TRUE(EvaluateBatch(*snapshot, batch, &result).ok());
  EXPECT_EQ(result.rotations_size(), 8);
  EXPECT_NEAR(result.swing_excess_deg(1), 60.0f, 1e-3);
  // The buffers are reused from one batch to the next.
  const float* rotations = result.rotations().data();
  const char* status = result.status().data();
  ASSERT_TRUE(EvaluateBatch(*snapshot, batch, &result).ok());
  EXPECT_EQ(result.rotations().data(), rotations);
  EXPECT_EQ(result.status().data(), status);

  batch.set_frame_count(2);
  EXPECT_EQ(EvaluateBatch(*snapshot, batch, &result).code(),
            absl::StatusCode::kInvalidArgument);
  batch.set_limit_set("missing");
  EXPECT_EQ(EvaluateBatch(*snapshot, batch, &result).code(),
            absl::StatusCode::kNotFound);
  batch.set_limit_set("../s");
  EXPECT_EQ(EvaluateBatch(*snapshot, batch, &result).code(),
            absl::StatusCode::kInvalidArgument);

  SetBatchError(4, absl::NotFoundError("gone"), &result);
  EXPECT_EQ(result.seq(), 4u);
  EXPECT_EQ(result.error().code(), 5);
  EXPECT_EQ(result.error().message(), "gone");
  EXPECT_TRUE(result.status().empty());
}

}  // namespace
}  // namespace jointlimits::server
