// jointlimits-load: a gRPC load generator for jointlimits.v1.Constraints.
//
// For each scenario (S streams, W batches in flight per stream, B frames of
// J joints per batch) and each server under test it runs S bidirectional
// Stream calls for a fixed duration after a warm-up, and reports batches/s,
// frames/s, quaternions/s and the per-batch round-trip latency (p50, p90,
// p99, p99.9 from a log-linear histogram), plus the server's CPU seconds
// when it started the server itself. `--json` prints one JSON object per
// line, one per (scenario, server, repeat); a summary goes to stderr.
//
// It can start the servers itself (`--spawn '[LABEL=]PATH [FLAG...]'`,
// repeatable: jointlimits-server and jointlimits-null-server take the same
// flags; words after PATH are more flags for that server, e.g.
// `--metrics-listen 127.0.0.1:0`, and without one the server gets
// `--metrics-listen off`) on a
// free loopback port with a temporary data directory, the server pinned to
// one core (--server-cpu, default 1) and the generator to another
// (--client-cpu, default 0). With several servers, each scenario runs on
// each in turn, interleaved, so their ratio is measured in the same
// conditions. `--target [LABEL=]HOST:PORT` uses a running server instead.
//
// The generator is kept cheap so that it is not what limits the figures:
// each stream serializes its batches once (the seq field is a separate
// 1-11 byte slice in front of the shared payload, which protobuf merges),
// and responses are not parsed into messages but scanned field by field
// for their shape (seq in order, status length B*J, rotations 16*B*J bytes
// when clamp, excess 4*B*J bytes when report_excess, no error). Every
// mismatch counts as an error; the exit code is 1 if any run had one.
//
// Latency is from the moment a batch is handed to gRPC (StartWrite) to the
// moment its result is read; a stream writes one message at a time, so a
// batch that finds a write pending waits for it (client-side queueing is
// part of the figure, as it is for a real client).
#include <dirent.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/synchronization/mutex.h"
#include "bench/load/histogram.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/grpcpp.h"
#include "jointlimits/v1/jointlimits.grpc.pb.h"
#include "nlohmann/json.hpp"

namespace jointlimits::load {
namespace {

namespace v1 = ::jointlimits::v1;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

constexpr const char* kStreamMethod = "/jointlimits.v1.Constraints/Stream";
constexpr const char* kEvaluateMethod = "/jointlimits.v1.Constraints/Evaluate";

// ---------------------------------------------------------------------------
// Options and scenarios.

struct Scenario {
  int S = 1;           ///< concurrent streams (unary: concurrent callers)
  int W = 1;           ///< batches in flight per stream
  int B = 1;           ///< frames per batch
  int J = 30;          ///< joints per frame
  int C = 1;           ///< channels (TCP connections); streams round-robin
  bool unary = false;  ///< Evaluate calls instead of Stream
  bool clamp = false;
  bool report_excess = false;
  v1::Projection projection = v1::PROJECTION_RADIAL;
  /// T=1: every batch names a subject (kTimedSubjects per stream, round
  /// robin) and carries frame_time_us at 60 Hz, each subject's clock going
  /// on from batch to batch: the speed rule runs (the generated set has a
  /// max_speed_deg_s on every joint).
  bool timed = false;
  /// motion=walk: each joint's rotations in a payload are a random walk of
  /// 2-degree steps (a 60 Hz clip at 120 deg/s) from its rest pose instead
  /// of independent uniform rotations; a payload's first frame jumps back
  /// to the rest pose.
  bool walk = false;
};

/// Subjects per stream in a T=1 scenario.
constexpr uint64_t kTimedSubjects = 16;
/// 60 Hz in microseconds.
constexpr int64_t kFrameUs = 16667;

struct Options {
  std::vector<std::string> spawn, target;
  std::vector<int> target_pid;  ///< CPU accounting of --target servers
  std::string scenarios;
  Scenario defaults;
  std::string projection = "radial";
  std::string limit_set;  ///< empty: Put a generated set of J joints
  double duration_s = 5.0, warmup_s = 1.0;
  int repeat = 1;
  int server_cpu = 1, client_cpu = 0;
  bool no_pin = false;
  bool json = false, histograms = false;
  int variants = 4;  ///< distinct random payloads per stream
  uint32_t seed = 2026;
  std::string server_log_level = "warn";
  std::string tag;  ///< copied into every JSON object
  std::string on_window_start, on_window_end;  ///< shell commands
};

bool ParseProjection(const std::string& s, v1::Projection* p) {
  if (s == "radial" || s == "RADIAL" || s == "0") {
    *p = v1::PROJECTION_RADIAL;
  } else if (s == "nearest" || s == "NEAREST" || s == "1") {
    *p = v1::PROJECTION_NEAREST;
  } else {
    return false;
  }
  return true;
}

bool ParseBool(const std::string& s) {
  return s == "1" || s == "true" || s == "on" || s == "yes";
}

/// "S=1,W=32,B=1,J=30;S=1,W=8,B=64,J=30" (also C, M=stream|unary, clamp,
/// excess, proj, T=0|1, motion=random|walk); keys not given keep the
/// command line's values.
std::vector<Scenario> ParseScenarios(const std::string& text,
                                     const Scenario& defaults) {
  std::vector<Scenario> out;
  std::stringstream all(text);
  std::string one;
  while (std::getline(all, one, ';')) {
    if (one.find_first_not_of(" \t\n") == std::string::npos) continue;
    Scenario s = defaults;
    std::stringstream fields(one);
    std::string kv;
    while (std::getline(fields, kv, ',')) {
      kv.erase(0, kv.find_first_not_of(" \t\n"));
      kv.erase(kv.find_last_not_of(" \t\n") + 1);
      if (kv.empty()) continue;
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        throw std::runtime_error("scenario field without '=': " + kv);
      }
      const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
      auto num = [&](int lo, int hi) {
        size_t used = 0;
        const int64_t x = std::stol(v, &used);
        if (used != v.size() || x < lo || x > hi) {
          std::string what = "scenario ";
          what.append(k).append("=").append(v).append(" out of range [");
          what.append(std::to_string(lo)).append(", ");
          what.append(std::to_string(hi)).append("]");
          throw std::runtime_error(what);
        }
        return static_cast<int>(x);
      };
      if (k == "S" || k == "s") {
        s.S = num(1, 4096);
      } else if (k == "W" || k == "w") {
        s.W = num(1, 4096);
      } else if (k == "B" || k == "b") {
        s.B = num(1, 1 << 20);
      } else if (k == "J" || k == "j") {
        s.J = num(1, 256);
      } else if (k == "C" || k == "c") {
        s.C = num(1, 256);
      } else if (k == "M" || k == "m" || k == "mode") {
        if (v != "stream" && v != "unary") {
          throw std::runtime_error("scenario M must be stream or unary: " + v);
        }
        s.unary = v == "unary";
      } else if (k == "clamp") {
        s.clamp = ParseBool(v);
      } else if (k == "excess" || k == "report_excess") {
        s.report_excess = ParseBool(v);
      } else if (k == "T" || k == "t" || k == "timed") {
        s.timed = ParseBool(v);
      } else if (k == "motion") {
        if (v != "random" && v != "walk") {
          throw std::runtime_error("scenario motion must be random or walk");
        }
        s.walk = v == "walk";
      } else if (k == "proj" || k == "projection") {
        if (!ParseProjection(v, &s.projection)) {
          throw std::runtime_error("scenario proj must be radial or nearest");
        }
      } else {
        throw std::runtime_error("unknown scenario key: " + k);
      }
    }
    out.push_back(s);
  }
  return out;
}

// ---------------------------------------------------------------------------
// Processes: pinning, spawned servers, CPU time.

bool PinSelf(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return sched_setaffinity(0, sizeof(set), &set) == 0;
}

int FreeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  close(fd);
  return port;
}

/// utime + stime of a process, in seconds (all its threads, alive or not).
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(f, line)) return 0.0;
  // Fields after the parenthesised command: state is field 3.
  const auto close_paren = line.rfind(')');
  if (close_paren == std::string::npos) return 0.0;
  std::stringstream rest(line.substr(close_paren + 2));
  std::string field;
  uint64_t utime = 0, stime = 0;
  for (int i = 3; i <= 15 && (rest >> field); ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) /
         static_cast<double>(sysconf(_SC_CLK_TCK));
}

double SelfCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

class SpawnedServer {
 public:
  SpawnedServer(std::string label, std::string path,
                std::vector<std::string> extra_args = {})
      : label_(std::move(label)),
        path_(std::move(path)),
        extra_args_(std::move(extra_args)) {}
  ~SpawnedServer() { Stop(); }

  /// Starts the server on a free loopback port, pinned to `cpu` (< 0: not
  /// pinned), with a fresh data directory; its stderr goes to a log file.
  bool Start(int cpu, const std::string& log_level) {
    char tmpl[] = "/tmp/jointlimits-load-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) return false;
    dir_ = tmpl;
    port_ = FreeLoopbackPort();
    if (port_ == 0) return false;
    address_ = "127.0.0.1:" + std::to_string(port_);
    const std::string data = dir_ + "/data";
    mkdir(data.c_str(), 0700);
    log_ = dir_ + "/server.log";
    std::vector<std::string> args = {path_,        "--listen", address_,
                                     "--data-dir", data,       "--log-level",
                                     log_level};
    // Never the default metrics port: other servers on this machine use it.
    if (std::find(extra_args_.begin(), extra_args_.end(), "--metrics-listen") ==
        extra_args_.end()) {
      args.insert(args.end(), {"--metrics-listen", "off"});
    }
    args.insert(args.end(), extra_args_.begin(), extra_args_.end());
    pid_ = fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      if (cpu >= 0 && !PinSelf(cpu)) {
        std::fprintf(
            stderr, "jointlimits-load: cannot pin the server to cpu %d\n", cpu);
      }
      const int fd = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      if (fd >= 0) {
        dup2(fd, 2);
        close(fd);
      }
      const int devnull = open("/dev/null", O_RDONLY);
      if (devnull >= 0) dup2(devnull, 0);
      // The parent may have blocked signals; the server must see SIGTERM.
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      std::vector<char*> argv;
      argv.reserve(args.size() + 1);
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(path_.c_str(), argv.data());
      std::perror("execv");
      _exit(127);
    }
    return true;
  }

  bool Alive() {
    if (pid_ <= 0) return false;
    int status = 0;
    rusage ru{};
    const pid_t r = wait4(pid_, &status, WNOHANG, &ru);
    if (r == pid_) {
      pid_ = -1;
      return false;
    }
    return true;
  }

  /// SIGTERM, then SIGKILL after 10 s. Returns the server's total CPU
  /// seconds (from wait4).
  double Stop() {
    if (pid_ <= 0) {
      Cleanup();
      return total_cpu_;
    }
    kill(pid_, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    int status = 0;
    rusage ru{};
    while (true) {
      const pid_t r = wait4(pid_, &status, WNOHANG, &ru);
      if (r == pid_) break;
      if (Clock::now() > deadline) {
        kill(pid_, SIGKILL);
        wait4(pid_, &status, 0, &ru);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    total_cpu_ =
        static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
        1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    pid_ = -1;
    Cleanup();
    return total_cpu_;
  }

  std::string LogTail() const {
    std::ifstream f(log_);
    std::stringstream ss;
    ss << f.rdbuf();
    std::string s = ss.str();
    if (s.size() > 2000) s = s.substr(s.size() - 2000);
    return s;
  }

  double CpuSeconds() const { return pid_ > 0 ? ProcessCpuSeconds(pid_) : 0.0; }
  const std::string& label() const { return label_; }
  const std::string& path() const { return path_; }
  const std::string& address() const { return address_; }
  pid_t pid() const { return pid_; }

 private:
  void Cleanup() {
    if (!dir_.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
      dir_.clear();
    }
  }

  std::string label_, path_, dir_, address_, log_;
  std::vector<std::string> extra_args_;
  int port_ = 0;
  pid_t pid_ = -1;
  double total_cpu_ = 0.0;
};

// ---------------------------------------------------------------------------
// Limit sets and payloads.

void SetUnitQuat(std::mt19937& rng, float out[4]) {
  std::normal_distribution<float> g;
  float v[4];
  float n2 = 0;
  do {
    for (float& x : v) x = g(rng);
    n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3];
  } while (n2 < 1e-6f);
  const float inv = 1.0f / std::sqrt(n2);
  for (int k = 0; k < 4; ++k) out[k] = v[k] * inv;
}

void AddStarPolygon(int n, uint32_t seed, v1::SwingPolygon* p) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> polar(35.0, 95.0), jit(-0.3, 0.3);
  for (int i = 0; i < n; ++i) {
    v1::KeyOrientation* v = p->add_vertices();
    v->set_polar_deg(polar(rng));
    v->set_azimuth_deg((i + 0.5 + jit(rng)) * 360.0 / n);
  }
}

/// J joints, each its own limit, the pattern of bench/sample_limits.h's
/// Skeleton30 (which it equals for J = 30): polygons of 5 to 5+J vertices,
/// ellipses, unlimited swing, twist ranges, non-identity parent frames on
/// a third of the joints.
v1::LimitSet GeneratedLimitSet(int J) {
  v1::LimitSet set;
  set.set_name("load-j" + std::to_string(J));
  std::mt19937 rng(30);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 0; j < J; ++j) {
    v1::JointLimit* l = set.add_joints();
    l->set_joint("joint" + std::to_string(j));
    switch (j % 3) {
      case 0:
        AddStarPolygon(5 + j, 100 + j, l->mutable_polygon());
        break;
      case 1:
        l->mutable_ellipse()->set_half_angle_x_deg(
            std::min(20.0 + 2 * j, 170.0));
        l->mutable_ellipse()->set_half_angle_y_deg(std::min(15.0 + j, 170.0));
        break;
      default:
        if (j % 2 == 0) AddStarPolygon(8, j, l->mutable_polygon());
        break;
    }
    if (j % 4 != 3) {
      l->mutable_twist()->set_min_deg(std::max(-20.0 - j, -180.0));
      l->mutable_twist()->set_max_deg(std::min(10.0 + 2 * j, 180.0));
    }
    // For the speed rule (T=1 scenarios); unused without timestamps.
    l->set_max_speed_deg_s(720.0 + 10.0 * j);
    if (j % 3 == 0) {
      float v[4] = {static_cast<float>(u(rng)), static_cast<float>(u(rng)),
                    static_cast<float>(u(rng)),
                    static_cast<float>(u(rng)) + 2.0f};
      const float inv = 1.0f / std::sqrt(v[0] * v[0] + v[1] * v[1] +
                                         v[2] * v[2] + v[3] * v[3]);
      v1::Quat* q = l->mutable_parent_frame();
      q->set_x(v[0] * inv);
      q->set_y(v[1] * inv);
      q->set_z(v[2] * inv);
      q->set_w(v[3] * inv);
    }
  }
  return set;
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address,
                                           int index) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(-1);
  // Each channel its own connection.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetInt("jointlimits.load.channel", index);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(),
                                   args);
}

/// Puts `set` (retrying while the server starts), or checks that `name`
/// exists and returns its joint count. Throws on failure.
int PrepareLimitSet(const std::shared_ptr<grpc::Channel>& channel,
                    const v1::LimitSet* set, const std::string& name) {
  auto stub = v1::LimitSets::NewStub(channel);
  const auto give_up = Clock::now() + std::chrono::seconds(30);
  while (true) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::seconds(5));
    ctx.set_wait_for_ready(true);
    v1::LimitSet got;
    grpc::Status st;
    if (set != nullptr) {
      v1::PutLimitSetRequest req;
      *req.mutable_limit_set() = *set;
      st = stub->PutLimitSet(&ctx, req, &got);
    } else {
      v1::GetLimitSetRequest req;
      req.set_name(name);
      st = stub->GetLimitSet(&ctx, req, &got);
    }
    if (st.ok()) return got.joints_size();
    const bool retry = st.error_code() == grpc::StatusCode::UNAVAILABLE ||
                       st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED;
    if (!retry || Clock::now() > give_up) {
      throw std::runtime_error(
          std::string(set ? "PutLimitSet" : "GetLimitSet") + " failed: " +
          std::to_string(st.error_code()) + " " + st.error_message());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

/// A FrameBatch without seq, serialized once.
grpc::Slice SerializedBatch(const Scenario& s, const std::string& set_name,
                            uint32_t seed,
                            const std::vector<float>* rest = nullptr) {
  v1::FrameBatch b;
  b.set_limit_set(set_name);
  b.set_frame_count(static_cast<uint32_t>(s.B));
  b.set_clamp(s.clamp);
  b.set_report_excess(s.report_excess);
  b.set_projection(s.projection);
  const size_t quats = static_cast<size_t>(s.B) * static_cast<size_t>(s.J);
  b.mutable_rotations()->Resize(static_cast<int>(quats * 4), 0.0f);
  float* r = b.mutable_rotations()->mutable_data();
  std::mt19937 rng(seed);
  if (!s.walk) {
    for (size_t i = 0; i < quats; ++i) SetUnitQuat(rng, r + 4 * i);
  } else {
    // Frame 0 at the joint's rest pose (given, else the identity), then
    // each joint turns 2 degrees per frame about a random axis:
    // q_f = (sin 1deg a, cos 1deg) q_{f-1}.
    const size_t J = static_cast<size_t>(s.J);
    for (size_t j = 0; j < J; ++j) {
      const float* p = rest != nullptr ? &(*rest)[4 * j] : nullptr;
      for (int k = 0; k < 4; ++k) {
        r[4 * j + k] = p ? p[k] : (k == 3 ? 1.0f : 0.0f);
      }
    }
    std::normal_distribution<float> g;
    const float sh = std::sin(1.0f * 3.14159265f / 180.0f);
    const float ch = std::cos(1.0f * 3.14159265f / 180.0f);
    for (size_t f = 1; f < static_cast<size_t>(s.B); ++f) {
      for (size_t j = 0; j < J; ++j) {
        float a[3] = {g(rng), g(rng), g(rng)};
        const float n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        const float k = n > 0 ? sh / n : 0.0f;
        const float dx = a[0] * k, dy = a[1] * k, dz = a[2] * k, dw = ch;
        const float* p = r + 4 * ((f - 1) * J + j);
        float* q = r + 4 * (f * J + j);
        q[0] = dw * p[0] + dx * p[3] + dy * p[2] - dz * p[1];
        q[1] = dw * p[1] + dy * p[3] + dz * p[0] - dx * p[2];
        q[2] = dw * p[2] + dz * p[3] + dx * p[1] - dy * p[0];
        q[3] = dw * p[3] - dx * p[0] - dy * p[1] - dz * p[2];
      }
    }
  }
  std::string bytes;
  b.SerializeToString(&bytes);
  return grpc::Slice(bytes);
}

/// The seq field (1, varint) as its own slice, merged by the parser.
grpc::Slice SeqSlice(uint64_t seq) {
  uint8_t buf[11];
  size_t n = 0;
  buf[n++] = 0x08;
  do {
    uint8_t b = seq & 0x7f;
    seq >>= 7;
    if (seq) b |= 0x80;
    buf[n++] = b;
  } while (seq);
  return grpc::Slice(buf, n);
}

void PutVarint(uint64_t v, std::string* out) {
  do {
    uint8_t b = v & 0x7f;
    v >>= 7;
    if (v) b |= 0x80;
    out->push_back(static_cast<char>(b));
  } while (v);
}

/// T=1: FrameBatch.subject (8) and frame_time_us (9, packed zigzag
/// varints) of the batch with this seq, as their own slice: subject
/// seq % kTimedSubjects, whose n-th batch (n = seq / kTimedSubjects) holds
/// frames n*B .. n*B + B-1 of its 60 Hz clock.
grpc::Slice TimesSlice(uint64_t seq, int frames) {
  std::string out;
  const std::string subject = "avatar-" + std::to_string(seq % kTimedSubjects);
  out.push_back(static_cast<char>(0x42));
  PutVarint(subject.size(), &out);
  out += subject;
  std::string packed;
  const int64_t first = static_cast<int64_t>(seq / kTimedSubjects) * frames;
  for (int f = 0; f < frames; ++f) {
    const int64_t t = (first + f) * kFrameUs;
    PutVarint(static_cast<uint64_t>(t) << 1 ^ static_cast<uint64_t>(t >> 63),
              &packed);
  }
  out.push_back(static_cast<char>(0x4a));
  PutVarint(packed.size(), &out);
  out += packed;
  return grpc::Slice(out);
}

// ---------------------------------------------------------------------------
// Scanning a serialized FrameResult without parsing it into a message.

class SliceReader {
 public:
  explicit SliceReader(const std::vector<grpc::Slice>& s) : s_(s) { Settle(); }
  bool AtEnd() const { return i_ >= s_.size(); }
  bool Byte(uint8_t* b) {
    if (AtEnd()) return false;
    *b = s_[i_].begin()[off_++];
    Settle();
    return true;
  }
  bool Varint(uint64_t* v) {
    *v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      uint8_t b;
      if (!Byte(&b)) return false;
      *v |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return true;
    }
    return false;
  }
  bool Skip(uint64_t n) {
    while (n > 0) {
      if (AtEnd()) return false;
      const size_t here = std::min<uint64_t>(n, s_[i_].size() - off_);
      off_ += here;
      n -= here;
      Settle();
    }
    return true;
  }

 private:
  void Settle() {
    while (i_ < s_.size() && off_ >= s_[i_].size()) {
      ++i_;
      off_ = 0;
    }
  }
  const std::vector<grpc::Slice>& s_;
  size_t i_ = 0, off_ = 0;
};

struct ResultShape {
  uint64_t seq = 0;
  uint64_t status_len = 0, swing_len = 0, twist_len = 0, rotations_len = 0;
  uint64_t speed_len = 0;
  bool has_error = false;
  bool malformed = false;
};

ResultShape Scan(const std::vector<grpc::Slice>& slices) {
  ResultShape r;
  SliceReader in(slices);
  while (!in.AtEnd()) {
    uint64_t tag, v;
    if (!in.Varint(&tag)) return r.malformed = true, r;
    const int field = static_cast<int>(tag >> 3),
              wire = static_cast<int>(tag & 7);
    if (wire == 0) {
      if (!in.Varint(&v)) return r.malformed = true, r;
      if (field == 1) r.seq = v;
    } else if (wire == 2) {
      if (!in.Varint(&v) || !in.Skip(v)) return r.malformed = true, r;
      switch (field) {
        case 3:
          r.status_len = v;
          break;
        case 4:
          r.swing_len = v;
          break;
        case 5:
          r.twist_len = v;
          break;
        case 6:
          r.rotations_len = v;
          break;
        case 7:
          r.has_error = true;
          break;
        case 9:
          r.speed_len = v;
          break;
        default:
          break;
      }
    } else if (wire == 5) {
      if (!in.Skip(4)) return r.malformed = true, r;
    } else if (wire == 1) {
      if (!in.Skip(8)) return r.malformed = true, r;
    } else {
      return r.malformed = true, r;
    }
  }
  return r;
}

// ---------------------------------------------------------------------------
// The run.

struct Window {
  Clock::time_point start, stop;  ///< completions in [start, stop) count
};

/// What every stream or caller of one run adds up.
struct Tally {
  LatencyHistogram hist;
  uint64_t completed = 0;  ///< in the window
  uint64_t all = 0;        ///< warm-up and drain included
  uint64_t errors = 0;
  std::string first_error;

  void Error(const std::string& what) {
    if (errors++ == 0) first_error = what;
  }
  void Merge(const Tally& o) {
    hist.Merge(o.hist);
    completed += o.completed;
    all += o.all;
    if (errors == 0 && o.errors) first_error = o.first_error;
    errors += o.errors;
  }
};

/// Counts the streams or callers still going; the main thread waits on it.
class Latch {
 public:
  explicit Latch(int n) : n_(n) {}
  void CountDown() {
    std::lock_guard<std::mutex> l(mu_);
    if (--n_ == 0) cv_.notify_all();
  }
  bool WaitFor(std::chrono::milliseconds t) {
    std::unique_lock<std::mutex> l(mu_);
    return cv_.wait_for(l, t, [&] { return n_ == 0; });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int n_;
};

struct Expect {
  uint64_t status_len, rotations_len, excess_len;
  uint64_t speed_len = 0;  ///< with report_excess and T=1
  int timed_frames = 0;    ///< T=1: frames per batch; 0: no timestamps
};

void Check(const ResultShape& r, uint64_t seq, const Expect& e, Tally* t) {
  if (r.malformed) return t->Error("malformed FrameResult");
  if (r.has_error) {
    return t->Error("FrameResult.error set (seq " + std::to_string(r.seq) +
                    ")");
  }
  if (r.seq != seq) {
    return t->Error("seq " + std::to_string(r.seq) + ", want " +
                    std::to_string(seq));
  }
  if (r.status_len != e.status_len || r.rotations_len != e.rotations_len ||
      r.swing_len != e.excess_len || r.twist_len != e.excess_len ||
      r.speed_len != e.speed_len) {
    return t->Error("FrameResult of the wrong shape: status " +
                    std::to_string(r.status_len) + " bytes (want " +
                    std::to_string(e.status_len) + "), rotations " +
                    std::to_string(r.rotations_len) + " (want " +
                    std::to_string(e.rotations_len) + ")");
  }
}

class StreamClient final
    : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  StreamClient(grpc::GenericStub* stub, std::vector<grpc::Slice> payloads,
               int window, const Expect& expect, const Window* w,
               const std::atomic<bool>* stop, Latch* latch)
      : payloads_(std::move(payloads)),
        window_(window),
        expect_(expect),
        w_(w),
        stop_(stop),
        latch_(latch),
        sent_(static_cast<size_t>(window)) {
    stub->PrepareBidiStreamingCall(&ctx_, kStreamMethod, grpc::StubOptions(),
                                   this);
  }

  void Go() {
    StartRead(&response_);
    bool write;
    {
      std::lock_guard<std::mutex> l(mu_);
      write = PrepareWriteLocked();
    }
    if (write) StartWrite(&request_);
    StartCall();
  }

  void OnWriteDone(bool ok) override {
    bool write = false, done = false;
    {
      std::lock_guard<std::mutex> l(mu_);
      writing_ = false;
      if (!ok) {
        broken_ = true;
      } else {
        write = PrepareWriteLocked();
        done = !write && PrepareWritesDoneLocked();
      }
    }
    if (write) StartWrite(&request_);
    if (done) StartWritesDone();
  }

  void OnReadDone(bool ok) override {
    if (!ok) return;  // the server finished; OnDone follows
    const auto now = Clock::now();
    ResultShape shape;
    {
      std::vector<grpc::Slice>& slices = slices_;
      if (!response_.Dump(&slices).ok()) shape.malformed = true;
      if (!shape.malformed) shape = Scan(slices);
      slices.clear();
      response_.Clear();
    }
    bool write, done;
    {
      std::lock_guard<std::mutex> l(mu_);
      if (inflight_ == 0) {
        tally_.Error("a result for no batch in flight");
      } else {
        const size_t slot =
            static_cast<size_t>(first_ % static_cast<uint64_t>(window_));
        const Clock::time_point sent = sent_[slot];
        Check(shape, first_, expect_, &tally_);
        ++tally_.all;
        ++first_;
        --inflight_;
        if (now >= w_->start && now < w_->stop) {
          ++tally_.completed;
          tally_.hist.Record(static_cast<uint64_t>(
              std::chrono::duration_cast<std::chrono::nanoseconds>(now - sent)
                  .count()));
        }
      }
      write = PrepareWriteLocked();
      done = !write && PrepareWritesDoneLocked();
    }
    StartRead(&response_);
    if (write) StartWrite(&request_);
    if (done) StartWritesDone();
  }

  void OnDone(const grpc::Status& s) override {
    {
      std::lock_guard<std::mutex> l(mu_);
      if (!s.ok()) {
        tally_.Error("stream ended with " + std::to_string(s.error_code()) +
                     ": " + s.error_message());
      } else if (inflight_ != 0) {
        tally_.Error("stream ended with batches unanswered");
      }
    }
    latch_->CountDown();
  }

  void Cancel() { ctx_.TryCancel(); }
  const Tally& tally() const { return tally_; }

 private:
  bool PrepareWriteLocked() {
    if (writing_ || broken_ || writes_done_ || inflight_ >= window_ ||
        stop_->load(std::memory_order_relaxed)) {
      return false;
    }
    const uint64_t seq = first_ + static_cast<uint64_t>(inflight_);
    grpc::Slice parts[3] = {SeqSlice(seq), payloads_[seq % payloads_.size()]};
    if (expect_.timed_frames > 0) {
      parts[2] = TimesSlice(seq, expect_.timed_frames);
    }
    grpc::ByteBuffer next(parts, expect_.timed_frames > 0 ? 3 : 2);
    request_.Swap(&next);
    sent_[static_cast<size_t>(seq % static_cast<uint64_t>(window_))] =
        Clock::now();
    ++inflight_;
    writing_ = true;
    return true;
  }
  bool PrepareWritesDoneLocked() {
    if (writes_done_ || writing_ || inflight_ != 0 || broken_ ||
        !stop_->load(std::memory_order_relaxed)) {
      return false;
    }
    writes_done_ = true;
    return true;
  }

  grpc::ClientContext ctx_;
  const std::vector<grpc::Slice> payloads_;
  const int window_;
  const Expect expect_;
  const Window* const w_;
  const std::atomic<bool>* const stop_;
  Latch* const latch_;

  grpc::ByteBuffer request_, response_;
  std::vector<grpc::Slice> slices_;  // touched only by OnReadDone

  std::mutex mu_;
  std::vector<Clock::time_point> sent_;  // by seq % window
  uint64_t first_ = 0;                   // oldest seq in flight
  int inflight_ = 0;
  bool writing_ = false, writes_done_ = false, broken_ = false;
  Tally tally_;
};

/// W concurrent Evaluate calls, each reissued as soon as it completes.
class UnaryCaller {
 public:
  UnaryCaller(grpc::GenericStub* stub, std::vector<grpc::Slice> payloads,
              int window, const Expect& expect, const Window* w,
              const std::atomic<bool>* stop, Latch* latch)
      : stub_(stub),
        payloads_(std::move(payloads)),
        expect_(expect),
        w_(w),
        stop_(stop),
        latch_(latch),
        outstanding_(window),
        slots_(static_cast<size_t>(window)) {}

  void Go() {
    for (size_t i = 0; i < slots_.size(); ++i) Issue(i);
  }
  void Cancel() {
    std::lock_guard<std::mutex> l(mu_);
    for (auto& s : slots_) {
      if (s.ctx) s.ctx->TryCancel();
    }
  }
  const Tally& tally() const { return tally_; }

 private:
  struct Slot {
    std::unique_ptr<grpc::ClientContext> ctx;
    std::unique_ptr<grpc::ClientContext> previous;  // freed one call later
    grpc::ByteBuffer request, response;
    Clock::time_point sent;
    uint64_t seq = 0;
  };

  void Issue(size_t i) {
    Slot& s = slots_[i];
    {
      std::lock_guard<std::mutex> l(mu_);
      s.seq = next_seq_++;
      // Not destroyed inside its own completion callback.
      s.previous = std::move(s.ctx);
      s.ctx = std::make_unique<grpc::ClientContext>();
    }
    grpc::Slice parts[3] = {SeqSlice(s.seq),
                            payloads_[s.seq % payloads_.size()]};
    if (expect_.timed_frames > 0) {
      parts[2] = TimesSlice(s.seq, expect_.timed_frames);
    }
    grpc::ByteBuffer next(parts, expect_.timed_frames > 0 ? 3 : 2);
    s.request.Swap(&next);
    s.sent = Clock::now();
    stub_->UnaryCall(s.ctx.get(), kEvaluateMethod, grpc::StubOptions(),
                     &s.request, &s.response,
                     [this, i](const grpc::Status& st) { Done(i, st); });
  }

  void Done(size_t i, const grpc::Status& st) {
    Slot& s = slots_[i];
    const auto now = Clock::now();
    ResultShape shape;
    if (st.ok()) {
      std::vector<grpc::Slice> slices;
      if (s.response.Dump(&slices).ok()) {
        shape = Scan(slices);
      } else {
        shape.malformed = true;
      }
      s.response.Clear();
    }
    bool again, last = false;
    {
      std::lock_guard<std::mutex> l(mu_);
      if (!st.ok()) {
        tally_.Error("Evaluate failed: " + std::to_string(st.error_code()) +
                     " " + st.error_message());
      } else {
        Check(shape, s.seq, expect_, &tally_);
        ++tally_.all;
        if (now >= w_->start && now < w_->stop) {
          ++tally_.completed;
          tally_.hist.Record(static_cast<uint64_t>(
              std::chrono::duration_cast<std::chrono::nanoseconds>(now - s.sent)
                  .count()));
        }
      }
      again = st.ok() && !stop_->load(std::memory_order_relaxed);
      if (!again) last = --outstanding_ == 0;
    }
    if (again) {
      Issue(i);
    } else if (last) {
      latch_->CountDown();
    }
  }

  grpc::GenericStub* const stub_;
  const std::vector<grpc::Slice> payloads_;
  const Expect expect_;
  const Window* const w_;
  const std::atomic<bool>* const stop_;
  Latch* const latch_;
  std::mutex mu_;
  int outstanding_;
  uint64_t next_seq_ = 0;
  std::vector<Slot> slots_;
  Tally tally_;
};

struct Server {
  std::string label;
  std::string address;
  SpawnedServer* spawned = nullptr;           ///< null for --target
  pid_t pid = -1;                             ///< for its CPU time, when known
  std::map<int, std::string> set_for_joints;  ///< J -> limit set name
};

Json RunOne(const Options& o, const Scenario& s, Server& server, int repeat) {
  // The limit set.
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  channels.reserve(static_cast<size_t>(s.C));
  for (int c = 0; c < s.C; ++c) {
    channels.push_back(MakeChannel(server.address, c));
  }
  std::string set_name = o.limit_set;
  if (set_name.empty()) {
    auto it = server.set_for_joints.find(s.J);
    if (it == server.set_for_joints.end()) {
      const v1::LimitSet set = GeneratedLimitSet(s.J);
      PrepareLimitSet(channels[0], &set, set.name());
      it = server.set_for_joints.emplace(s.J, set.name()).first;
    }
    set_name = it->second;
  } else if (!server.set_for_joints.count(-1)) {
    const int j = PrepareLimitSet(channels[0], nullptr, set_name);
    if (j != s.J) {
      throw std::runtime_error(
          "limit set " + set_name + " has " + std::to_string(j) +
          " joints; the scenario says J=" + std::to_string(s.J));
    }
  }
  for (auto& ch : channels) {
    if (!ch->WaitForConnected(std::chrono::system_clock::now() +
                              std::chrono::seconds(10))) {
      throw std::runtime_error("cannot connect to " + server.address);
    }
  }
  std::vector<std::unique_ptr<grpc::GenericStub>> stubs;
  stubs.reserve(channels.size());
  for (auto& ch : channels) {
    stubs.push_back(std::make_unique<grpc::GenericStub>(ch));
  }

  const uint64_t quats =
      static_cast<uint64_t>(s.B) * static_cast<uint64_t>(s.J);
  const Expect expect{
      quats, s.clamp ? quats * 16 : 0, s.report_excess ? quats * 4 : 0,
      s.report_excess && s.timed ? quats * 4 : 0, s.timed ? s.B : 0};
  // Distinct random payloads per stream, fewer when batches are large.
  const uint64_t batch_bytes = quats * 16;
  const int variants = static_cast<int>(std::clamp<uint64_t>(
      (64ull << 20) /
          std::max<uint64_t>(1, batch_bytes * static_cast<uint64_t>(s.S)),
      1, static_cast<uint64_t>(std::max(1, o.variants))));

  Window window;
  std::atomic<bool> stop{false};
  Latch latch(s.S);
  std::vector<std::unique_ptr<StreamClient>> streams;
  std::vector<std::unique_ptr<UnaryCaller>> callers;
  size_t request_bytes = 0;
  // motion=walk starts at each joint's rest pose P C^-1 (the generated set's
  // child frames are the identity), inside its limits.
  std::vector<float> rest;
  if (s.walk && o.limit_set.empty()) {
    const v1::LimitSet set = GeneratedLimitSet(s.J);
    for (const v1::JointLimit& l : set.joints()) {
      const bool p = l.has_parent_frame();
      rest.insert(
          rest.end(),
          {p ? l.parent_frame().x() : 0.0f, p ? l.parent_frame().y() : 0.0f,
           p ? l.parent_frame().z() : 0.0f, p ? l.parent_frame().w() : 1.0f});
    }
  }
  for (int i = 0; i < s.S; ++i) {
    std::vector<grpc::Slice> payloads;
    payloads.reserve(static_cast<size_t>(variants));
    for (int v = 0; v < variants; ++v) {
      payloads.push_back(SerializedBatch(
          s, set_name,
          o.seed + 7919u * static_cast<uint32_t>(i) + static_cast<uint32_t>(v),
          rest.empty() ? nullptr : &rest));
    }
    request_bytes = payloads[0].size();
    grpc::GenericStub* stub = stubs[static_cast<size_t>(i % s.C)].get();
    if (s.unary) {
      callers.push_back(std::make_unique<UnaryCaller>(
          stub, std::move(payloads), s.W, expect, &window, &stop, &latch));
    } else {
      streams.push_back(std::make_unique<StreamClient>(
          stub, std::move(payloads), s.W, expect, &window, &stop, &latch));
    }
  }

  const auto t0 = Clock::now();
  window.start =
      t0 + std::chrono::microseconds(static_cast<int64_t>(o.warmup_s * 1e6));
  window.stop = window.start + std::chrono::microseconds(
                                   static_cast<int64_t>(o.duration_s * 1e6));
  for (auto& st : streams) st->Go();
  for (auto& c : callers) c->Go();

  std::this_thread::sleep_until(window.start);
  if (!o.on_window_start.empty()) (void)std::system(o.on_window_start.c_str());
  const bool know_cpu = server.pid > 0;
  const double server_cpu0 = know_cpu ? ProcessCpuSeconds(server.pid) : 0.0;
  const double client_cpu0 = SelfCpuSeconds();
  std::this_thread::sleep_until(window.stop);
  const double server_cpu1 = know_cpu ? ProcessCpuSeconds(server.pid) : 0.0;
  const double client_cpu1 = SelfCpuSeconds();
  if (!o.on_window_end.empty()) (void)std::system(o.on_window_end.c_str());
  stop.store(true);
  if (!latch.WaitFor(std::chrono::seconds(30))) {
    std::fprintf(stderr,
                 "jointlimits-load: streams did not finish; cancelling\n");
    for (auto& st : streams) st->Cancel();
    for (auto& c : callers) c->Cancel();
    latch.WaitFor(std::chrono::seconds(10));
  }

  Tally total;
  for (auto& st : streams) total.Merge(st->tally());
  for (auto& c : callers) total.Merge(c->tally());
  const double secs =
      std::chrono::duration<double>(window.stop - window.start).count();
  const double bps = static_cast<double>(total.completed) / secs;
  const LatencyHistogram& h = total.hist;
  auto us = [](double ns) { return std::round(ns / 10.0) / 100.0; };

  Json j;
  j["server"] = server.label;
  j["mode"] = s.unary ? "unary" : "stream";
  j["S"] = s.S;
  j["W"] = s.W;
  j["B"] = s.B;
  j["J"] = s.J;
  j["C"] = s.C;
  j["clamp"] = s.clamp;
  j["report_excess"] = s.report_excess;
  j["timed"] = s.timed;
  j["motion"] = s.walk ? "walk" : "random";
  j["projection"] =
      s.projection == v1::PROJECTION_NEAREST ? "nearest" : "radial";
  j["repeat"] = repeat;
  j["duration_s"] = secs;
  j["batches"] = total.completed;
  j["batches_total"] = total.all;
  j["batches_per_s"] = std::round(bps * 10) / 10;
  j["frames_per_s"] = std::round(bps * s.B);
  j["quats_per_s"] = std::round(bps * static_cast<double>(quats));
  j["p50_us"] = us(h.Percentile(50));
  j["p90_us"] = us(h.Percentile(90));
  j["p99_us"] = us(h.Percentile(99));
  j["p999_us"] = us(h.Percentile(99.9));
  j["min_us"] = us(static_cast<double>(h.min()));
  j["max_us"] = us(static_cast<double>(h.max()));
  j["mean_us"] = us(h.mean());
  j["errors"] = total.errors;
  if (total.errors) j["first_error"] = total.first_error;
  j["request_bytes"] = request_bytes;
  if (know_cpu) {
    const double cpu = server_cpu1 - server_cpu0;
    j["server_cpu_s"] = std::round(cpu * 1000) / 1000;
    j["server_cores"] = std::round(cpu / secs * 1000) / 1000;
    j["server_cpu_us_per_batch"] =
        total.completed
            ? std::round(cpu * 1e8 / static_cast<double>(total.completed)) / 100
            : 0.0;
  } else {
    j["server_cpu_s"] = nullptr;
  }
  j["client_cpu_s"] = std::round((client_cpu1 - client_cpu0) * 1000) / 1000;
  j["client_cores"] =
      std::round((client_cpu1 - client_cpu0) / secs * 1000) / 1000;
  if (!o.tag.empty()) j["tag"] = o.tag;
  Json pct = Json::array();
  for (double p : {0.0, 10.0, 25.0, 50.0, 75.0, 90.0, 95.0, 99.0, 99.5, 99.9,
                   99.95, 99.99, 100.0}) {
    pct.push_back({p, us(h.Percentile(p))});
  }
  j["latency_percentiles_us"] = pct;
  if (o.histograms) {
    Json b = Json::array();
    h.ForEachBucket([&](uint64_t lo, uint64_t hi, uint64_t n) {
      b.push_back({static_cast<double>(lo) / 1000.0,
                   static_cast<double>(hi) / 1000.0, n});
    });
    j["latency_histogram_us"] = b;
  }
  return j;
}

std::pair<std::string, std::string> SplitLabel(const std::string& spec,
                                               const std::string& fallback) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos) return {fallback, spec};
  return {spec.substr(0, eq), spec.substr(eq + 1)};
}

int Main(int argc, char** argv) {
  // Debian's libabsl is built without NDEBUG, so every absl::Mutex (gRPC's
  // own included) runs deadlock detection, ~50 ns per Lock: off here.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  Options o;
  CLI::App app{
      "jointlimits-load: S concurrent Stream calls to "
      "jointlimits.v1.Constraints, "
      "each keeping up to W batches of B frames of J joints in flight, for a "
      "fixed "
      "duration; prints batches/s, frames/s, quaternions/s and round-trip "
      "latency "
      "percentiles per scenario and server.",
      "jointlimits-load"};
  app.add_option(
         "--spawn", o.spawn,
         "[LABEL=]PATH of a server binary to start (jointlimits-server or "
         "jointlimits-null-server); repeatable, scenarios run on each in turn")
      ->take_all();
  app.add_option("--target", o.target,
                 "[LABEL=]HOST:PORT of a running server; repeatable");
  app.add_option(
      "--target-pid", o.target_pid,
      "process ids of the --target servers, in order, for their CPU time");
  app.add_option(
      "--scenarios", o.scenarios,
      "';'-separated scenarios, e.g. \"S=1,W=32,B=1,J=30;S=1,W=8,B=64,J=30\" "
      "(keys S W B J C M=stream|unary clamp excess proj T=0|1 "
      "motion=random|walk); default: one "
      "scenario from -S/-W/-B/-J");
  app.add_option("-S,--streams", o.defaults.S, "concurrent streams")
      ->capture_default_str();
  app.add_option("-W,--window", o.defaults.W, "batches in flight per stream")
      ->capture_default_str();
  app.add_option("-B,--batch", o.defaults.B, "frames per batch")
      ->capture_default_str();
  app.add_option("-J,--joints", o.defaults.J, "joints per frame")
      ->capture_default_str();
  app.add_option("-C,--channels", o.defaults.C, "channels (connections)")
      ->capture_default_str();
  app.add_flag("--unary", o.defaults.unary, "Evaluate calls instead of Stream");
  app.add_flag("--clamp", o.defaults.clamp, "ask for the clamped rotations");
  app.add_flag("--report-excess", o.defaults.report_excess,
               "ask for the excess angles");
  app.add_option("--projection", o.projection, "radial or nearest")
      ->capture_default_str();
  app.add_option(
      "--limit-set", o.limit_set,
      "an existing limit set to use (default: Put a generated set of J "
      "joints named load-j<J>)");
  app.add_option("-d,--duration", o.duration_s, "measured seconds per run")
      ->capture_default_str();
  app.add_option("--warmup", o.warmup_s, "seconds before measuring")
      ->capture_default_str();
  app.add_option("--repeat", o.repeat,
                 "runs of each scenario on each server, interleaved")
      ->capture_default_str();
  app.add_option("--server-cpu", o.server_cpu,
                 "core for spawned servers (-1: no pinning)")
      ->capture_default_str();
  app.add_option("--client-cpu", o.client_cpu,
                 "core for the generator (-1: no pinning)")
      ->capture_default_str();
  app.add_flag("--no-pin", o.no_pin, "pin nothing");
  app.add_option("--server-log-level", o.server_log_level,
                 "--log-level of spawned servers")
      ->capture_default_str();
  app.add_option("--variants", o.variants,
                 "distinct random payloads per stream")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "random seed")->capture_default_str();
  app.add_flag("--json", o.json, "one JSON object per run on stdout");
  app.add_option("--on-window-start", o.on_window_start,
                 "a shell command run when each measured window starts (e.g. "
                 "callgrind_control --zero PID)");
  app.add_option("--on-window-end", o.on_window_end,
                 "a shell command run when each measured window ends");
  app.add_option("--tag", o.tag,
                 "a label copied into every JSON object (\"tag\")");
  app.add_flag("--histograms", o.histograms,
               "add the latency histogram's non-empty buckets to the JSON");
  CLI11_PARSE(app, argc, argv);

  if (!ParseProjection(o.projection, &o.defaults.projection)) {
    std::fprintf(stderr,
                 "jointlimits-load: --projection must be radial or nearest\n");
    return 2;
  }
  std::vector<Scenario> scenarios;
  try {
    scenarios = o.scenarios.empty() ? std::vector<Scenario>{o.defaults}
                                    : ParseScenarios(o.scenarios, o.defaults);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "jointlimits-load: --scenarios: %s\n", e.what());
    return 2;
  }
  if (o.spawn.empty() && o.target.empty()) {
    std::fprintf(stderr,
                 "jointlimits-load: give --spawn PATH or --target HOST:PORT\n");
    return 2;
  }
  if (o.no_pin) o.server_cpu = o.client_cpu = -1;
  const unsigned cpus = std::thread::hardware_concurrency();
  if (cpus < 2 && (o.server_cpu >= 0 || o.client_cpu >= 0)) {
    std::fprintf(stderr, "jointlimits-load: %u cpu(s): not pinning\n", cpus);
    o.server_cpu = o.client_cpu = -1;
  }
  // Before gRPC starts threads, so that they all inherit it.
  if (o.client_cpu >= 0 && !PinSelf(o.client_cpu)) {
    std::fprintf(stderr, "jointlimits-load: cannot pin to cpu %d; not pinned\n",
                 o.client_cpu);
  }
  signal(SIGPIPE, SIG_IGN);

  std::vector<std::unique_ptr<SpawnedServer>> spawned;
  std::vector<Server> servers;
  int rc = 0;
  try {
    for (const std::string& spec : o.spawn) {
      auto [label, path] = SplitLabel(
          spec, std::filesystem::path(spec).filename().string().find("null") !=
                        std::string::npos
                    ? "null"
                    : "real");
      std::vector<std::string> words;
      std::istringstream split(path);
      for (std::string w; split >> w;) words.push_back(w);
      if (words.empty()) throw std::runtime_error("--spawn: no path");
      path = words.front();
      words.erase(words.begin());
      spawned.push_back(
          std::make_unique<SpawnedServer>(label, path, std::move(words)));
      if (!spawned.back()->Start(o.server_cpu, o.server_log_level)) {
        throw std::runtime_error("cannot start " + path);
      }
      servers.push_back({label,
                         spawned.back()->address(),
                         spawned.back().get(),
                         spawned.back()->pid(),
                         {}});
    }
    for (size_t i = 0; i < o.target.size(); ++i) {
      auto [label, address] = SplitLabel(o.target[i], "target");
      const pid_t pid = i < o.target_pid.size() ? o.target_pid[i] : -1;
      servers.push_back({label, address, nullptr, pid, {}});
    }

    for (const Scenario& s : scenarios) {
      for (int r = 0; r < o.repeat; ++r) {
        for (Server& server : servers) {
          if (server.spawned && !server.spawned->Alive()) {
            throw std::runtime_error(
                server.label + " server exited: " + server.spawned->LogTail());
          }
          Json j = RunOne(o, s, server, r);
          if (j["errors"].get<uint64_t>() > 0 ||
              j["batches"].get<uint64_t>() == 0) {
            rc = 1;
          }
          if (o.json) {
            std::printf("%s\n", j.dump().c_str());
            std::fflush(stdout);
          }
          std::fprintf(
              stderr,
              "%-6s %-6s S=%-3d W=%-4d B=%-5d J=%-3d C=%d%s%s%s%s  %10.0f "
              "batches/s %11.0f "
              "frames/s  p50 %8.1f us  p99 %8.1f us  p99.9 %8.1f us%s%s\n",
              server.label.c_str(), s.unary ? "unary" : "stream", s.S, s.W, s.B,
              s.J, s.C, s.clamp ? " clamp" : "",
              s.report_excess ? " excess" : "", s.timed ? " T" : "",
              s.walk ? " walk" : "", j["batches_per_s"].get<double>(),
              j["frames_per_s"].get<double>(), j["p50_us"].get<double>(),
              j["p99_us"].get<double>(), j["p999_us"].get<double>(),
              server.pid > 0
                  ? (" server " + j["server_cores"].dump() + " cores").c_str()
                  : "",
              j["errors"].get<uint64_t>()
                  ? ("  ERRORS " + j["errors"].dump() + ": " +
                     j["first_error"].get<std::string>())
                        .c_str()
                  : "");
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "jointlimits-load: %s\n", e.what());
    for (auto& s : spawned) {
      if (s->pid() > 0) {
        std::fprintf(stderr, "%s log:\n%s\n", s->label().c_str(),
                     s->LogTail().c_str());
      }
    }
    rc = 1;
  }
  for (auto& s : spawned) {
    const double cpu = s->Stop();
    std::fprintf(stderr, "%s server: %.2f CPU seconds in total\n",
                 s->label().c_str(), cpu);
  }
  return rc;
}

}  // namespace
}  // namespace jointlimits::load

int main(int argc, char** argv) { return jointlimits::load::Main(argc, argv); }
