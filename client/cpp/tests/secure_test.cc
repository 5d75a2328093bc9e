// The C++ client library and the CLI against a secured server: TLS, mutual
// TLS, bearer tokens (good, wrong, read scope refused a Put, removed after a
// reload), and load balancing over two servers.
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "test_server.h"

namespace jointlimits::client {
namespace {

using testing::CliResult;
using testing::Describe;
using testing::RunCli;
using testing::SourceDir;
using testing::TempDir;
using testing::TestServer;
using testing::WriteFile;

constexpr char kRead[] = "read-token-0123456789abcdef";
constexpr char kAdmin[] = "admin-token-0123456789abcdef";
constexpr char kWrong[] = "wrong-token-0123456789abcdef";

/// The server tests' PKI (tests/server/jltls.py, openssl): ca signs server
/// (for 127.0.0.1 and localhost) and client; rogue signs rogue_client.
void MakePki(const std::string& dir) {
  const std::string cmd =
      absl::StrCat("PYTHONPATH=", SourceDir(),
                   "/tests/server /usr/bin/python3 -c "
                   "'import sys, jltls; jltls.make_pki(sys.argv[1])' ",
                   dir);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

void WriteTokens(const std::string& path, const std::string& text) {
  WriteFile(path + ".tmp", text);
  std::filesystem::permissions(
      path + ".tmp",
      std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::filesystem::rename(path + ".tmp", path);
}

v1::LimitSet OneJointSet(const std::string& name) {
  v1::LimitSet set;
  set.set_name(name);
  auto* joint = set.add_joints();
  joint->set_joint("j");
  joint->mutable_ellipse()->set_half_angle_x_deg(30);
  joint->mutable_ellipse()->set_half_angle_y_deg(30);
  return set;
}

const std::vector<float> kIdentity = {0, 0, 0, 1};

class SecureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    MakePki(dir_->path());
    WriteTokens(Tokens(), absl::StrCat("reader read ", kRead, "\nops admin ",
                                       kAdmin, "\n"));
    auto server =
        TestServer::Start(false,
                          {"--tls-cert", Pem("server.pem"), "--tls-key",
                           Pem("server.key"), "--tls-client-ca", Pem("ca.pem"),
                           "--tokens", Tokens(), "--reload-interval-s", "0.1"},
                          Mtls());
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete dir_;
  }

  static std::string Pem(const std::string& name) { return dir_->File(name); }
  static std::string Tokens() { return dir_->File("tokens"); }
  static TlsOptions Mtls(const std::string& client = "client") {
    return {.ca_file = Pem("ca.pem"),
            .cert_file = Pem(client + ".pem"),
            .key_file = Pem(client + ".key")};
  }
  static std::unique_ptr<Client> Connect(std::optional<TlsOptions> tls,
                                         const std::string& token) {
    ClientOptions options;
    options.address = server_->address();
    options.timeout = absl::Seconds(10);
    options.tls = std::move(tls);
    options.token = token;
    auto c = Client::Connect(options);
    EXPECT_TRUE(c.ok()) << c.status();
    return c.ok() ? *std::move(c) : nullptr;
  }
  CliResult Cli(std::vector<std::string> args) {
    std::vector<std::string> all = {
        "--addr",    server_->address(), "--timeout",  "10",
        "--tls-ca",  Pem("ca.pem"),      "--tls-cert", Pem("client.pem"),
        "--tls-key", Pem("client.key")};
    all.insert(all.end(), args.begin(), args.end());
    return RunCli(all);
  }
  static TempDir* dir_;
  static TestServer* server_;
};
TempDir* SecureTest::dir_ = nullptr;
TestServer* SecureTest::server_ = nullptr;

TEST_F(SecureTest, MutualTlsAndTokensThroughTheLibrary) {
  auto admin = Connect(Mtls(), kAdmin);
  ASSERT_TRUE(admin->Put(OneJointSet("lib")).ok());
  auto reader = Connect(Mtls(), kRead);
  auto evaluated = reader->Evaluate("lib", 1, kIdentity);
  ASSERT_TRUE(evaluated.ok()) << evaluated.status();
  EXPECT_EQ(evaluated->status(), std::string(1, '\0'));
  auto stream = reader->OpenStream();
  ASSERT_TRUE(stream.ok());
  ASSERT_TRUE((*stream)->Send(MakeBatch("lib", 1, kIdentity)).ok());
  auto result = (*stream)->Next();
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE((*stream)->Finish().ok());
  // The read scope cannot write.
  EXPECT_EQ(reader->Put(OneJointSet("lib")).status().code(),
            absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(reader->Delete("lib").status().code(),
            absl::StatusCode::kPermissionDenied);
  // No token, a wrong token: UNAUTHENTICATED, and the token is in no message.
  EXPECT_EQ(Connect(Mtls(), "")->List().status().code(),
            absl::StatusCode::kUnauthenticated);
  absl::Status wrong = Connect(Mtls(), kWrong)->List().status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_FALSE(absl::StrContains(wrong.message(), kWrong)) << wrong;
  // No client certificate, or one another CA signed: no handshake.
  EXPECT_EQ(Connect(TlsOptions{.ca_file = Pem("ca.pem")}, kAdmin)
                ->List()
                .status()
                .code(),
            absl::StatusCode::kUnavailable);
  EXPECT_EQ(Connect(Mtls("rogue_client"), kAdmin)->List().status().code(),
            absl::StatusCode::kUnavailable);
  // A server certificate another CA signed, or for another name.
  EXPECT_EQ(Connect(TlsOptions{.ca_file = Pem("rogue.pem"),
                               .cert_file = Pem("client.pem"),
                               .key_file = Pem("client.key")},
                    kAdmin)
                ->List()
                .status()
                .code(),
            absl::StatusCode::kUnavailable);
  TlsOptions other_name = Mtls();
  other_name.server_name = "wrong.example";
  EXPECT_EQ(Connect(other_name, kAdmin)->List().status().code(),
            absl::StatusCode::kUnavailable);
  TlsOptions localhost = Mtls();
  localhost.server_name = "localhost";
  EXPECT_TRUE(Connect(localhost, kAdmin)->List().ok());
}

TEST_F(SecureTest, BadOptionsAreRefusedWithoutTheToken) {
  ClientOptions options;
  options.address = server_->address();
  options.tls = TlsOptions{.ca_file = Pem("no-such.pem")};
  absl::Status s = Client::Connect(options).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(s.message(), "tls-ca: cannot read")) << s;
  options.tls = TlsOptions{.cert_file = Pem("client.pem")};
  EXPECT_EQ(Client::Connect(options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.tls.reset();
  options.token = "secret with-space";
  s = Client::Connect(options).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(absl::StrContains(s.message(), "secret")) << s;
  options.token = "";
  options.load_balancing = "random";
  EXPECT_EQ(Client::Connect(options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(SecureTest, ATokenRemovedByAReloadIsRefused) {
  auto reader = Connect(Mtls(), kRead);
  ASSERT_TRUE(reader->List().ok());
  WriteTokens(Tokens(), absl::StrCat("ops admin ", kAdmin, "\n"));
  absl::Status s;
  for (int i = 0; i < 400; ++i) {
    s = reader->List().status();
    if (!s.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  WriteTokens(Tokens(), absl::StrCat("reader read ", kRead, "\nops admin ",
                                     kAdmin, "\n"));
  EXPECT_EQ(s.code(), absl::StatusCode::kUnauthenticated) << s;
  // The reader is back once the server has reloaded the file again: wait for
  // it, so that the tests after this one find the tokens they started with.
  absl::Status back;
  for (int i = 0; i < 400; ++i) {
    back = reader->List().status();
    if (back.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(back.ok()) << back;
}

TEST_F(SecureTest, TheCli) {
  const std::string admin_file = dir_->File("admin.token");
  const std::string read_file = dir_->File("read.token");
  const std::string wrong_file = dir_->File("wrong.token");
  WriteFile(admin_file, absl::StrCat(kAdmin, "\n"));
  WriteFile(read_file, kRead);
  WriteFile(wrong_file, kWrong);
  const std::string set_file = dir_->File("cli_set.json");
  WriteFile(set_file, client::LimitSetToJson(OneJointSet("cli")));

  CliResult r = Cli({"--token-file", admin_file, "put", set_file});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  r = Cli({"--token-file", read_file, "list"});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.out, "cli")) << r.out;
  // The read scope cannot put: PERMISSION_DENIED is 100 + 7.
  r = Cli({"--token-file", read_file, "put", set_file});
  EXPECT_EQ(r.exit_code, 107) << Describe(r);
  // A wrong token: UNAUTHENTICATED (100 + 16), the token in no output.
  r = Cli({"--token-file", wrong_file, "get", "cli"});
  EXPECT_EQ(r.exit_code, 116) << Describe(r);
  EXPECT_FALSE(absl::StrContains(r.err + r.out, kWrong)) << Describe(r);
  // JOINTLIMITS_TOKEN when there is no --token-file.
  ::setenv("JOINTLIMITS_TOKEN", kRead, 1);
  r = Cli({"get", "cli"});
  ::unsetenv("JOINTLIMITS_TOKEN");
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  // No way to give the token itself as an argument (it would show in ps).
  EXPECT_EQ(Cli({"--token", kAdmin, "list"}).exit_code, 2);
  r = RunCli({"--help"});
  EXPECT_FALSE(absl::StrContains(r.out, "--token ")) << r.out;
  // A token file that cannot be read or used is an input error (exit 3,
  // not a failed call), named with its flag; the token is never shown.
  const std::string spaced_file = dir_->File("spaced.token");
  WriteFile(spaced_file, absl::StrCat(kAdmin, " ", kAdmin, "\n"));
  const std::string empty_file = dir_->File("empty.token");
  WriteFile(empty_file, " \n");
  const struct {
    std::string file;
    std::string message;
  } bad_tokens[] = {
      {dir_->File("none"),
       absl::StrCat("--token-file: cannot read ", dir_->File("none"),
                    ": No such file or directory")},
      {dir_->path().string(),
       absl::StrCat("--token-file: cannot read ", dir_->path().string(),
                    ": is a directory")},
      {empty_file, absl::StrCat("--token-file: ", empty_file, " is empty")},
      {spaced_file, "token: contains a space"},
  };
  for (const auto& bad : bad_tokens) {
    r = Cli({"--token-file", bad.file, "list"});
    EXPECT_EQ(r.exit_code, 3) << bad.file << Describe(r);
    EXPECT_TRUE(absl::StrContains(r.err, bad.message)) << r.err;
    EXPECT_FALSE(absl::StrContains(r.err + r.out, kAdmin)) << Describe(r);
  }
  ::setenv("JOINTLIMITS_TOKEN_FILE", dir_->File("none").c_str(), 1);
  r = Cli({"list"});
  ::unsetenv("JOINTLIMITS_TOKEN_FILE");
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "--token-file: cannot read")) << r.err;
  // So are the TLS files.
  r = RunCli(
      {"--addr", server_->address(), "--tls-ca", dir_->File("none"), "list"});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "tls-ca: cannot read")) << r.err;
  r = RunCli({"--addr", server_->address(), "--tls-ca", set_file, "list"});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "is not a PEM file")) << r.err;
  // Without the client certificate, or verifying with another CA.
  r = RunCli({"--addr", server_->address(), "--timeout", "30", "--tls-ca",
              Pem("ca.pem"), "--token-file", admin_file, "list"});
  EXPECT_EQ(r.exit_code, 114) << Describe(r);
  r = RunCli({"--addr", server_->address(), "--timeout", "30", "--tls-ca",
              Pem("rogue.pem"), "--tls-cert", Pem("client.pem"), "--tls-key",
              Pem("client.key"), "--token-file", admin_file, "list"});
  EXPECT_EQ(r.exit_code, 114) << Describe(r);
  // --tls-cert without --tls-key is a usage error.
  EXPECT_EQ(RunCli({"--tls-cert", Pem("client.pem"), "list"}).exit_code, 2);
  r = Cli({"--tls-server-name", "localhost", "--token-file", admin_file, "--lb",
           "round_robin", "health"});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_EQ(Cli({"--lb", "random", "health"}).exit_code, 2);
}

TEST(LoadBalancingTest, RoundRobinReachesEveryAddress) {
  auto a = TestServer::Start();
  auto b = TestServer::Start();
  ASSERT_TRUE(a.ok() && b.ok());
  {
    ClientOptions options;
    options.address = (*a)->address();
    auto c = Client::Connect(options);
    ASSERT_TRUE(c.ok() && (*c)->Put(OneJointSet("only_a")).ok());
  }
  const std::string both =
      absl::StrCat("ipv4:", (*a)->address(), ",", (*b)->address());
  for (const std::string policy : {"round_robin", "pick_first"}) {
    ClientOptions options;
    options.address = both;
    options.load_balancing = policy;
    options.wait_for_ready = true;
    options.timeout = absl::Seconds(10);
    auto c = Client::Connect(options);
    ASSERT_TRUE(c.ok());
    // round_robin uses each address once its connection is up: call until
    // both servers have answered (10 s at most); pick_first stays on one.
    int found = 0, not_found = 0, calls = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (calls < 20 ||
           (policy == "round_robin" && (found == 0 || not_found == 0) &&
            std::chrono::steady_clock::now() < deadline)) {
      absl::Status s = (*c)->Get("only_a").status();
      ++calls;
      if (s.ok()) ++found;
      if (s.code() == absl::StatusCode::kNotFound) ++not_found;
    }
    EXPECT_EQ(found + not_found, calls);
    if (policy == "round_robin") {
      EXPECT_GT(found, 0);
      EXPECT_GT(not_found, 0);
    } else {
      EXPECT_TRUE(found == calls || not_found == calls)
          << found << " " << not_found;
    }
  }
}

}  // namespace
}  // namespace jointlimits::client
