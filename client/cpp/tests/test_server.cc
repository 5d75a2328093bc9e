#include "test_server.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "absl/strings/str_cat.h"
#include "jointlimits/client/client.h"

namespace jointlimits::client::testing {
namespace {

std::string EnvOr(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : std::string(fallback);
}

// Waits for `pid` up to `timeout`; returns its wait status or -1.
int WaitFor(pid_t pid, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    int status = 0;
    pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    if (r < 0) return -1;
    if (std::chrono::steady_clock::now() > deadline) return -2;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// fork + execv with stdin/stdout/stderr redirected; returns the child's pid.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& in,
            const std::string& out, const std::string& err, bool append) {
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) {
    args.push_back(const_cast<char*>(a.c_str()));
  }
  args.push_back(nullptr);
  pid_t pid = ::fork();
  if (pid != 0) return pid;
  // Child: only async-signal-safe calls from here on.
  const int flags = O_WRONLY | O_CREAT | (append ? O_APPEND : O_TRUNC);
  int in_fd = ::open(in.empty() ? "/dev/null" : in.c_str(), O_RDONLY);
  int out_fd = ::open(out.c_str(), flags, 0644);
  int err_fd = err == out ? out_fd : ::open(err.c_str(), flags, 0644);
  if (in_fd < 0 || out_fd < 0 || err_fd < 0) ::_exit(127);
  ::dup2(in_fd, 0);
  ::dup2(out_fd, 1);
  ::dup2(err_fd, 2);
  ::execv(args[0], args.data());
  ::_exit(127);
}

}  // namespace

std::string SourceDir() {
  return EnvOr("JOINTLIMITS_SOURCE_DIR", JOINTLIMITS_TEST_SOURCE_DIR);
}
std::string ServerBin() {
  return EnvOr("JOINTLIMITS_SERVER_BIN", JOINTLIMITS_TEST_SERVER_BIN);
}
std::string CliBin() {
  return EnvOr("JOINTLIMITS_CLI_BIN", JOINTLIMITS_TEST_CLI_BIN);
}

int FreePort() {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0) {
    socklen_t len = sizeof(addr);
    if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
      port = ntohs(addr.sin_port);
    }
  }
  ::close(fd);
  return port;
}

absl::StatusOr<std::unique_ptr<TestServer>> TestServer::Start(
    bool seed_examples, std::vector<std::string> extra_args,
    const std::optional<TlsOptions>& tls) {
  std::unique_ptr<TestServer> server(new TestServer());
  server->dir_ = std::make_unique<TempDir>();
  server->data_dir_ = server->dir_->File("data");
  server->log_path_ = server->dir_->File("server.log");
  std::string last_log;
  for (int attempt = 0; attempt < 5; ++attempt) {
    const int port = FreePort();
    if (port == 0) return absl::InternalError("no free loopback port");
    server->address_ = absl::StrCat("127.0.0.1:", port);
    // No metrics port: the default one would collide with other servers.
    std::vector<std::string> argv = {
        ServerBin(),  "--listen",        server->address_,
        "--data-dir", server->data_dir_, "--metrics-listen",
        "off"};
    if (seed_examples) {
      argv.push_back("--seed-dir");
      argv.push_back(SourceDir() + "/examples");
    }
    argv.insert(argv.end(), extra_args.begin(), extra_args.end());
    server->pid_ = Spawn(argv, "", server->log_path_, server->log_path_, true);
    if (server->pid_ < 0) return absl::InternalError("fork failed");

    ClientOptions options;
    options.address = server->address_;
    options.timeout = absl::Milliseconds(500);
    options.tls = tls;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(30);
    bool exited = false;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(server->pid_, &status, WNOHANG) == server->pid_) {
        exited = true;
        server->pid_ = -1;
        break;
      }
      // A fresh channel per probe: one that was refused before the server
      // listened would wait out gRPC's reconnect backoff (1 s, then 1.6 s,
      // ...), about 5 s per server.
      auto client = Client::Connect(options);
      if (!client.ok()) return client.status();
      auto health = (*client)->Health();
      if (health.ok() && *health == ServingStatus::kServing) return server;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    last_log = server->Log();
    if (!exited) {
      return absl::DeadlineExceededError(
          absl::StrCat("server at ", server->address_,
                       " did not become SERVING in 30 s; log:\n", last_log));
    }
    // Probably lost a race for the port: try another one.
  }
  return absl::UnavailableError(
      absl::StrCat("server would not start; log:\n", last_log));
}

int TestServer::Stop() {
  if (pid_ <= 0) return -1;
  ::kill(pid_, SIGTERM);
  int status = WaitFor(pid_, std::chrono::seconds(15));
  if (status == -2) {
    ::kill(pid_, SIGKILL);
    status = WaitFor(pid_, std::chrono::seconds(5));
  }
  pid_ = -1;
  return status;
}

TestServer::~TestServer() { Stop(); }

std::string TestServer::Log() const { return ReadFile(log_path_); }

TestServer* ServerTest::server_ = nullptr;

void ServerTest::SetUpTestSuite() {
  auto server = TestServer::Start();
  ASSERT_TRUE(server.ok()) << server.status();
  server_ = server->release();
}

void ServerTest::TearDownTestSuite() {
  delete server_;
  server_ = nullptr;
}

void ServerTest::SetUp() {
  ASSERT_NE(server_, nullptr);
  auto client = Client::Connect({.address = server_->address()});
  ASSERT_TRUE(client.ok()) << client.status();
  client_ = *std::move(client);
}

std::string Describe(const CliResult& r) {
  return absl::StrCat("exit ", r.exit_code, "\nstdout:\n", r.out, "\nstderr:\n",
                      r.err);
}

CliResult RunCli(const std::vector<std::string>& args,
                 const std::string& stdin_path) {
  TempDir dir;
  std::vector<std::string> argv = {CliBin()};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string out = dir.File("stdout"), err = dir.File("stderr");
  CliResult result;
  pid_t pid = Spawn(argv, stdin_path, out, err, false);
  if (pid < 0) return result;
  int status = WaitFor(pid, std::chrono::seconds(120));
  if (status == -2) {
    ::kill(pid, SIGKILL);
    WaitFor(pid, std::chrono::seconds(5));
    result.err = "timed out";
    return result;
  }
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  result.out = ReadFile(out);
  result.err += ReadFile(err);
  return result;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

}  // namespace jointlimits::client::testing
