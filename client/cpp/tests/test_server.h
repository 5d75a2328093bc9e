// Test support: a real jointlimits-server child process on a free loopback
// port with a temporary data directory, the fixture of the suites that share
// one, and a way to run the CLI.
#ifndef JOINTLIMITS_CLIENT_TESTS_TEST_SERVER_H_
#define JOINTLIMITS_CLIENT_TESTS_TEST_SERVER_H_

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "tests/support/temp_dir.h"

namespace jointlimits::client::testing {

/// The repository root, the server and CLI binaries (compile definitions
/// from CMake; the environment variables JOINTLIMITS_SOURCE_DIR,
/// JOINTLIMITS_SERVER_BIN and JOINTLIMITS_CLI_BIN override them).
std::string SourceDir();
std::string ServerBin();
std::string CliBin();

using ::jointlimits::tests::TempDir;

/// A loopback port nothing listens on right now.
int FreePort();

class TestServer {
 public:
  /// Starts jointlimits-server with --listen 127.0.0.1:PORT --data-dir TMP
  /// (and --seed-dir examples/ when `seed_examples`) and waits until its
  /// health check says SERVING (over TLS with `tls`, for a TLS server).
  static absl::StatusOr<std::unique_ptr<TestServer>> Start(
      bool seed_examples = false, std::vector<std::string> extra_args = {},
      const std::optional<TlsOptions>& tls = std::nullopt);
  ~TestServer();  // SIGTERM, then SIGKILL after 15 s

  const std::string& address() const { return address_; }
  const std::string& data_dir() const { return data_dir_; }
  /// Sends SIGTERM and waits; returns the exit status (or -1).
  int Stop();
  std::string Log() const;

 private:
  TestServer() = default;
  std::unique_ptr<TempDir> dir_;
  std::string address_;
  std::string data_dir_;
  std::string log_path_;
  pid_t pid_ = -1;
};

/// One plain server for a whole suite (started before its first test,
/// stopped after its last) and a Client connected to it for each test. A
/// suite that needs more in its server (a set stored first) derives and
/// calls ServerTest::SetUpTestSuite() first in its own.
class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite();
  static void TearDownTestSuite();
  void SetUp() override;

  static TestServer* server_;
  std::unique_ptr<Client> client_;
};

struct CliResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// The exit code and both outputs, for a failed expectation's message.
std::string Describe(const CliResult& r);

/// Runs the CLI with `args`, stdin from `stdin_path` ("" for /dev/null).
CliResult RunCli(const std::vector<std::string>& args,
                 const std::string& stdin_path = "");

std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& text);

}  // namespace jointlimits::client::testing

#endif  // JOINTLIMITS_CLIENT_TESTS_TEST_SERVER_H_
