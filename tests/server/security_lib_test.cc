// Unit tests of the security and read-only parts of jointlimits_server_lib:
// the token file and token checks, the loopback rule, resource limits, the
// read-only catalog and the read-only directory's reloads and versions.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "server/auth.h"
#include "server/batch_evaluator.h"
#include "server/catalog.h"
#include "server/read_only_dir.h"
#include "server/registry.h"
#include "server/transport.h"
#include "tests/support/temp_dir.h"

namespace jointlimits::server {
namespace {

namespace fs = std::filesystem;

constexpr char kReadToken[] = "read-token-0123456789abcdef";
constexpr char kAdminToken[] = "admin-token-0123456789abcdef";

using ::jointlimits::tests::TempDir;

void WriteFile(const fs::path& path, const std::string& text) {
  // A new file renamed over the old one: a new inode, as a ConfigMap update.
  const fs::path temp = path.parent_path() / ("." + path.filename().string());
  std::ofstream(temp) << text;
  fs::rename(temp, path);
}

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

std::string EllipseJson(double half_angle, uint64_t version = 0) {
  std::string json = absl::StrCat(
      R"({"joints": [{"joint": "j", "ellipse": {"halfAngleXDeg": )", half_angle,
      R"(, "halfAngleYDeg": )", half_angle, "}}]");
  if (version != 0) absl::StrAppend(&json, R"(, "version": ")", version, "\"");
  return json + "}\n";
}

// -- the token file ---------------------------------------------------------

TEST(TokenFileTest, ParsesNamesScopesAndComments) {
  absl::StatusOr<TokenSet> set = ParseTokenFile(
      absl::StrCat("# comment\n\n  game-servers  read ", kReadToken, "  \n",
                   "ops@example.com\tadmin\t", kAdminToken, "\n"));
  ASSERT_TRUE(set.ok()) << set.status();
  ASSERT_EQ(set->entries.size(), 2u);
  EXPECT_EQ(set->entries[0].name, "game-servers");
  EXPECT_EQ(set->entries[0].scope, Scope::kRead);
  EXPECT_EQ(set->entries[1].name, "ops@example.com");
  EXPECT_EQ(set->entries[1].scope, Scope::kAdmin);
  EXPECT_TRUE(ParseTokenFile("").ok());  // nobody may call
}

TEST(TokenFileTest, RejectsBadLinesWithoutQuotingThem) {
  const std::string secret = "s3cret-s3cret-s3cret";
  const std::string lines[] = {
      absl::StrCat("a read"),                           // two fields
      absl::StrCat("a read ", secret, " extra"),        // four
      absl::StrCat("a ", secret, " read"),              // token as scope
      absl::StrCat("a write ", secret),                 // unknown scope
      absl::StrCat("a read short"),                     // under 16 characters
      absl::StrCat("a read ", std::string(1025, 'x')),  // over 1024
      absl::StrCat("a read ", secret, "\"quote"),       // not a b64token
      absl::StrCat("a read ", secret, "=x"),            // = only at the end
      absl::StrCat("bad/name read ", secret),           // name characters
      absl::StrCat("a read ", secret, "\na admin ", secret, "2"),  // name twice
      absl::StrCat("a read ", secret, "\nb admin ", secret),  // token twice
  };
  for (const std::string& text : lines) {
    absl::StatusOr<TokenSet> set = ParseTokenFile("# header\n" + text);
    ASSERT_FALSE(set.ok()) << text;
    EXPECT_EQ(set.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(set.status().message().find("line "), absl::string_view::npos);
    EXPECT_EQ(set.status().message().find(secret), absl::string_view::npos)
        << set.status().message();
  }
  EXPECT_TRUE(ParseTokenFile(absl::StrCat("a read ", secret, "==")).ok());
}

// -- token checks -------------------------------------------------------------

Authorizer TestAuthorizer() {
  absl::StatusOr<TokenSet> set = ParseTokenFile(absl::StrCat(
      "reader read ", kReadToken, "\nops admin ", kAdminToken, "\n"));
  return Authorizer(*std::move(set));
}

TEST(AuthorizerTest, CodesForEveryCase) {
  Authorizer auth = TestAuthorizer();
  auto check = [&](const std::optional<std::string>& header, Scope scope) {
    return auth.Check(header, scope, "/m").status().code();
  };
  using absl::StatusCode;
  const std::string read = absl::StrCat("Bearer ", kReadToken);
  const std::string admin = absl::StrCat("Bearer ", kAdminToken);
  EXPECT_EQ(check(read, Scope::kRead), StatusCode::kOk);
  EXPECT_EQ(check(read, Scope::kAdmin), StatusCode::kPermissionDenied);
  EXPECT_EQ(check(admin, Scope::kRead), StatusCode::kOk);
  EXPECT_EQ(check(admin, Scope::kAdmin), StatusCode::kOk);
  EXPECT_EQ(check(absl::StrCat("bearer ", kAdminToken), Scope::kAdmin),
            StatusCode::kOk);  // the scheme is case-insensitive
  EXPECT_EQ(check(std::nullopt, Scope::kRead), StatusCode::kUnauthenticated);
  EXPECT_EQ(check("", Scope::kRead), StatusCode::kUnauthenticated);
  EXPECT_EQ(check("Bearer", Scope::kRead), StatusCode::kUnauthenticated);
  EXPECT_EQ(check("Bearer ", Scope::kRead), StatusCode::kUnauthenticated);
  EXPECT_EQ(check(kReadToken, Scope::kRead), StatusCode::kUnauthenticated);
  EXPECT_EQ(check(absl::StrCat("Basic ", kReadToken), Scope::kRead),
            StatusCode::kUnauthenticated);
  EXPECT_EQ(check(read + "x", Scope::kRead), StatusCode::kUnauthenticated);
  EXPECT_EQ(check(read.substr(0, read.size() - 1), Scope::kRead),
            StatusCode::kUnauthenticated);

  absl::StatusOr<Principal> who = auth.Check(read, Scope::kRead, "/m");
  ASSERT_TRUE(who.ok());
  EXPECT_EQ(who->name, "reader");
  absl::Status denied = auth.Check(read, Scope::kAdmin, "/x.Y/Put").status();
  EXPECT_NE(denied.message().find("/x.Y/Put"), absl::string_view::npos);
  EXPECT_NE(denied.message().find("admin"), absl::string_view::npos);
  EXPECT_EQ(denied.message().find(kReadToken), absl::string_view::npos);
}

TEST(AuthorizerTest, ReloadsTheFileAndKeepsTokensOnABadOne) {
  TempDir dir;
  const fs::path path = dir.path() / "tokens";
  WriteFile(path, absl::StrCat("reader read ", kReadToken, "\n"));
  absl::StatusOr<std::unique_ptr<Authorizer>> auth =
      Authorizer::Open(path.string());
  ASSERT_TRUE(auth.ok()) << auth.status();
  const std::string read = absl::StrCat("Bearer ", kReadToken);
  const std::string admin = absl::StrCat("Bearer ", kAdminToken);
  EXPECT_TRUE((*auth)->Check(read, Scope::kRead, "/m").ok());
  EXPECT_FALSE((*auth)->Reload());  // unchanged
  const uint64_t generation = (*auth)->generation();

  WriteFile(path, absl::StrCat("ops admin ", kAdminToken, "\n"));
  EXPECT_TRUE((*auth)->Reload());
  EXPECT_GT((*auth)->generation(), generation);
  EXPECT_EQ((*auth)->Check(read, Scope::kRead, "/m").status().code(),
            absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE((*auth)->Check(admin, Scope::kAdmin, "/m").ok());

  // A broken file, then no file: the admin token stays.
  WriteFile(path, "ops admin short\n");
  EXPECT_FALSE((*auth)->Reload());
  fs::remove(path);
  EXPECT_FALSE((*auth)->Reload());
  EXPECT_TRUE((*auth)->Check(admin, Scope::kAdmin, "/m").ok());

  EXPECT_FALSE(Authorizer::Open((dir.path() / "missing").string()).ok());
  WriteFile(path, "x y z\n");
  EXPECT_EQ(Authorizer::Open(path.string()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// -- the transport rule -------------------------------------------------------

TEST(TransportTest, LoopbackAddresses) {
  for (const char* a : {"127.0.0.1:50051", "127.1.2.3:1", "localhost:50051",
                        "LOCALHOST:1", "[::1]:50051", "[::ffff:127.0.0.1]:5",
                        "unix:/tmp/s", "ipv4:127.0.0.1:1", "unix-abstract:x"}) {
    EXPECT_TRUE(IsLoopbackAddress(a)) << a;
  }
  for (const char* a :
       {"0.0.0.0:50051", "[::]:50051", ":50051", "10.0.0.1:50051",
        "example.com:50051", "localhost.example.com:1", "128.0.0.1:1",
        "[::2]:1", "127.0.0.1", "[::1", "*:50051"}) {
    EXPECT_FALSE(IsLoopbackAddress(a)) << a;
  }
}

TEST(TransportTest, PlaintextOnlyWhereAllowed) {
  ServerFlags flags;
  flags.listen = "127.0.0.1:1";
  EXPECT_TRUE(CheckTransportFlags(flags).ok());
  flags.listen = "0.0.0.0:1";
  absl::Status refused = CheckTransportFlags(flags);
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("--plaintext"), absl::string_view::npos);
  flags.plaintext = true;
  EXPECT_TRUE(CheckTransportFlags(flags).ok());
  flags.plaintext = false;
  flags.tls_cert = "cert.pem";
  EXPECT_TRUE(CheckTransportFlags(flags).ok());
  flags.plaintext = true;  // both: a contradiction, not a choice
  EXPECT_EQ(CheckTransportFlags(flags).code(),
            absl::StatusCode::kInvalidArgument);
}

// -- limits -------------------------------------------------------------------

TEST(LimitsTest, JointsAndVertices) {
  ServerLimits limits;
  limits.max_joints_per_set = 2;
  limits.max_polygon_vertices = 4;
  EXPECT_TRUE(CompileEntry(EllipseSet("s", 30, 2), limits).ok());
  absl::Status joints = CompileEntry(EllipseSet("s", 30, 3), limits).status();
  EXPECT_EQ(joints.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(joints.message().find("--max-joints-per-set"),
            absl::string_view::npos);

  v1::LimitSet polygon;
  polygon.set_name("p");
  v1::JointLimit* j = polygon.add_joints();
  j->set_joint("knee");
  for (int i = 0; i < 5; ++i) {
    v1::KeyOrientation* v = j->mutable_polygon()->add_vertices();
    v->set_polar_deg(30);
    v->set_azimuth_deg(72.0 * i);
  }
  absl::Status vertices = CompileEntry(polygon, limits).status();
  EXPECT_EQ(vertices.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(vertices.message().find("--max-polygon-vertices"),
            absl::string_view::npos);
  EXPECT_NE(vertices.message().find("knee"), absl::string_view::npos);
  limits.max_polygon_vertices = 5;
  EXPECT_TRUE(CompileEntry(polygon, limits).ok());
}

TEST(LimitsTest, FramesPerBatch) {
  Registry registry;
  registry.Upsert(*CompileEntry(EllipseSet("s", 30)));
  ServerLimits limits;
  limits.max_frames_per_batch = 2;
  v1::FrameBatch batch;
  batch.set_limit_set("s");
  batch.set_frame_count(2);
  for (int i = 0; i < 2; ++i) {
    for (float f : {0.f, 0.f, 0.f, 1.f}) batch.add_rotations(f);
  }
  v1::FrameResult result;
  EXPECT_TRUE(EvaluateBatch(*registry.Current(), batch, &result, limits).ok());
  batch.set_frame_count(3);
  for (float f : {0.f, 0.f, 0.f, 1.f}) batch.add_rotations(f);
  absl::Status s = EvaluateBatch(*registry.Current(), batch, &result, limits);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--max-frames-per-batch"),
            absl::string_view::npos);
  EXPECT_TRUE(EvaluateBatch(*registry.Current(), batch, &result).ok());
}

TEST(LimitsTest, SetsInTheStore) {
  TempDir dir;
  auto store = Store::Open(dir.path().string());
  ASSERT_TRUE(store.ok());
  Registry registry;
  ServerLimits limits;
  limits.max_limit_sets = 2;
  Catalog catalog(store->get(), &registry, limits);
  ASSERT_TRUE(catalog.LoadAtStartup("").ok());
  ASSERT_TRUE(catalog.Put(EllipseSet("a", 30), 0).ok());
  ASSERT_TRUE(catalog.Put(EllipseSet("b", 30), 0).ok());
  absl::Status full = catalog.Put(EllipseSet("c", 30), 0).status();
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(full.message().find("--max-limit-sets"), absl::string_view::npos);
  EXPECT_FALSE(fs::exists(dir.path() / "c.json"));
  EXPECT_EQ(catalog.Put(EllipseSet("b", 35), 0)->version(), 2u);  // replace
  ASSERT_TRUE(catalog.Delete("a", 0).ok());
  EXPECT_TRUE(catalog.Put(EllipseSet("c", 30), 0).ok());
}

// -- read-only ----------------------------------------------------------------

TEST(ReadOnlyCatalogTest, RefusesWrites) {
  Registry registry;
  Catalog catalog(nullptr, &registry, {}, "/etc/limits");
  absl::Status put = catalog.Put(EllipseSet("a", 30), 0).status();
  EXPECT_EQ(put.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(put.message().find("/etc/limits"), absl::string_view::npos);
  EXPECT_EQ(catalog.Delete("a", 0).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(registry.Current()->sets.size(), 0u);
}

TEST(ReadOnlyDirTest, LoadsReloadsAndVersions) {
  TempDir dir;
  WriteFile(dir.path() / "a.json", EllipseJson(30));
  WriteFile(dir.path() / "b.json", EllipseJson(40, 7));
  WriteFile(dir.path() / "notes.txt", "not a set");
  WriteFile(dir.path() / ".hidden.json", EllipseJson(50));
  Registry registry;
  ReadOnlyDir watched(dir.path().string(), &registry, {});
  ASSERT_TRUE(watched.Load().ok());
  auto version = [&](const char* name) -> uint64_t {
    const LimitSetEntry* e = registry.Current()->Find(name);
    return e == nullptr ? 0 : e->version();
  };
  EXPECT_EQ(registry.Current()->sets.size(), 2u);
  EXPECT_EQ(version("a"), 1u);
  EXPECT_EQ(version("b"), 7u);  // the file's own version

  // Nothing changed: no new snapshot.
  const uint64_t generation = registry.generation();
  EXPECT_EQ(watched.Poll(), 0u);
  EXPECT_EQ(registry.generation(), generation);
  // The same content in a new file: still version 1.
  WriteFile(dir.path() / "a.json", EllipseJson(30));
  EXPECT_EQ(watched.Poll(), 0u);
  EXPECT_EQ(version("a"), 1u);

  // New content: +1; the snapshot the evaluation reads has the new limits.
  WriteFile(dir.path() / "a.json", EllipseJson(35));
  EXPECT_EQ(watched.Poll(), 1u);
  EXPECT_EQ(version("a"), 2u);
  EXPECT_EQ(registry.Current()
                ->Find("a")
                ->proto.joints(0)
                .ellipse()
                .half_angle_x_deg(),
            35);

  // Invalid content, then an invalid limit set: version 2 stays.
  WriteFile(dir.path() / "a.json", "{ not json");
  EXPECT_EQ(watched.Poll(), 0u);
  WriteFile(dir.path() / "a.json", EllipseJson(0));
  EXPECT_EQ(watched.Poll(), 0u);
  EXPECT_EQ(version("a"), 2u);
  WriteFile(dir.path() / "a.json", EllipseJson(36));
  EXPECT_EQ(watched.Poll(), 1u);
  EXPECT_EQ(version("a"), 3u);

  // A file with a version must raise it when its content changes.
  WriteFile(dir.path() / "b.json", EllipseJson(41, 7));
  EXPECT_EQ(watched.Poll(), 0u);
  EXPECT_EQ(registry.Current()
                ->Find("b")
                ->proto.joints(0)
                .ellipse()
                .half_angle_x_deg(),
            40);
  WriteFile(dir.path() / "b.json", EllipseJson(41, 8));
  EXPECT_EQ(watched.Poll(), 1u);
  EXPECT_EQ(version("b"), 8u);

  // A name that disagrees with the file name is skipped; a new file is added;
  // a removed file takes its set; all in one snapshot.
  WriteFile(dir.path() / "c.json", R"({"name": "other", "joints": []})");
  WriteFile(dir.path() / "d.json", EllipseJson(20));
  fs::remove(dir.path() / "b.json");
  const uint64_t before = registry.generation();
  EXPECT_EQ(watched.Poll(), 2u);
  EXPECT_EQ(registry.generation(), before + 1);
  EXPECT_EQ(version("b"), 0u);
  EXPECT_EQ(version("c"), 0u);
  EXPECT_EQ(version("d"), 1u);
  EXPECT_EQ(registry.Current()->sets.size(), 2u);
}

TEST(ReadOnlyDirTest, FollowsAConfigMapSymlinkSwap) {
  TempDir dir;
  const fs::path v1 = dir.path() / "..2024_01_01";
  const fs::path v2 = dir.path() / "..2024_01_02";
  fs::create_directory(v1);
  fs::create_directory(v2);
  WriteFile(v1 / "arm.json", EllipseJson(30));
  WriteFile(v1 / "leg.json", EllipseJson(20));
  WriteFile(v2 / "arm.json", EllipseJson(45));
  fs::create_directory_symlink(v1.filename(), dir.path() / "..data");
  fs::create_symlink("..data/arm.json", dir.path() / "arm.json");
  fs::create_symlink("..data/leg.json", dir.path() / "leg.json");
  Registry registry;
  ReadOnlyDir watched(dir.path().string(), &registry, {});
  ASSERT_TRUE(watched.Load().ok());
  EXPECT_EQ(registry.Current()->sets.size(), 2u);

  // The kubelet's update: a new ..data symlink renamed over the old one;
  // leg.json now dangles (its key was removed) until its link is removed.
  fs::create_directory_symlink(v2.filename(), dir.path() / "..data_tmp");
  fs::rename(dir.path() / "..data_tmp", dir.path() / "..data");
  EXPECT_EQ(watched.Poll(), 1u);
  const LimitSetEntry* arm = registry.Current()->Find("arm");
  ASSERT_NE(arm, nullptr);
  EXPECT_EQ(arm->version(), 2u);
  EXPECT_EQ(arm->proto.joints(0).ellipse().half_angle_x_deg(), 45);
  EXPECT_NE(registry.Current()->Find("leg"), nullptr);  // dangling: kept
  fs::remove(dir.path() / "leg.json");
  EXPECT_EQ(watched.Poll(), 1u);
  EXPECT_EQ(registry.Current()->Find("leg"), nullptr);
}

TEST(ReadOnlyDirTest, MaxLimitSetsAndUnreadableDirectory) {
  TempDir dir;
  for (const char* name : {"a", "b", "c"}) {
    WriteFile(dir.path() / absl::StrCat(name, ".json"), EllipseJson(30));
  }
  Registry registry;
  ServerLimits limits;
  limits.max_limit_sets = 2;
  ReadOnlyDir watched(dir.path().string(), &registry, limits);
  ASSERT_TRUE(watched.Load().ok());
  EXPECT_EQ(registry.Current()->sets.size(), 2u);
  EXPECT_EQ(registry.Current()->Find("c"), nullptr);

  ReadOnlyDir missing((dir.path() / "missing").string(), &registry, limits);
  EXPECT_EQ(missing.Load().code(), absl::StatusCode::kFailedPrecondition);
  // A directory that cannot be listed any more changes nothing.
  fs::rename(dir.path(), dir.path().string() + "-moved");
  EXPECT_EQ(watched.Poll(), 0u);
  EXPECT_EQ(registry.Current()->sets.size(), 2u);
  fs::rename(dir.path().string() + "-moved", dir.path());
}

}  // namespace
}  // namespace jointlimits::server
