// jointlimits-null-server: a bench-only echo server speaking the same
// services and messages as jointlimits-server (jointlimits.v1.Constraints
// and a minimal jointlimits.v1.LimitSets) but evaluating nothing. A batch's
// FrameResult has the right shape: seq echoed, limit_set_version 1, one zero
// status byte per quaternion, zero excess arrays when report_excess (the
// speed excess too with frame_time_us), the input rotations copied when
// clamp, violating_frames 0.
//
// The Stream reactor has the real server's structure (a read outstanding
// while up to kPipelineDepth results wait to be written, request and result
// objects reused), so jointlimits-load's real/null ratio is the cost of the
// evaluation and of whatever else the real server does per batch.
//
// Flags: --listen HOST:PORT (default 127.0.0.1:50052); --data-dir,
// --seed-dir, --log-level and --max-message-mb are accepted so it starts
// with the real server's command line (only --max-message-mb is used).
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "jointlimits/v1/jointlimits.grpc.pb.h"

namespace jointlimits::load {
namespace {

namespace v1 = ::jointlimits::v1;

/// Fills `out` with the echo of `in`.
void Echo(const v1::FrameBatch& in, v1::FrameResult* out) {
  out->Clear();
  out->set_seq(in.seq());
  out->set_limit_set_version(1);
  const size_t quats = static_cast<size_t>(in.rotations_size()) / 4;
  out->mutable_status()->resize(quats);  // zero bytes (size was 0)
  if (in.report_excess()) {
    out->mutable_swing_excess_deg()->Resize(static_cast<int>(quats), 0.0f);
    out->mutable_twist_excess_deg()->Resize(static_cast<int>(quats), 0.0f);
    if (in.frame_time_us_size() > 0) {
      out->mutable_speed_excess_deg_s()->Resize(static_cast<int>(quats), 0.0f);
    }
  }
  if (in.clamp()) {
    out->mutable_rotations()->Resize(in.rotations_size(), 0.0f);
    std::memcpy(out->mutable_rotations()->mutable_data(), in.rotations().data(),
                sizeof(float) * static_cast<size_t>(in.rotations_size()));
  }
  out->set_violating_frames(0);
}

class EchoStream final
    : public grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult> {
 public:
  static constexpr size_t kPipelineDepth = 4;

  EchoStream() {
    for (size_t i = 0; i < kPipelineDepth; ++i) {
      free_.push_back(std::make_unique<v1::FrameResult>());
    }
    std::lock_guard<std::mutex> lock(mu_);
    MaybeReadLocked();
  }

  void OnReadDone(bool ok) override {
    std::unique_ptr<v1::FrameResult> result;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reading_ = false;
      if (!ok) {
        reads_done_ = true;
        MaybeFinishLocked();
        return;
      }
      if (broken_ || finished_) {
        MaybeFinishLocked();
        return;
      }
      result = std::move(free_.back());
      free_.pop_back();
      evaluating_ = true;
    }
    Echo(request_, result.get());
    std::lock_guard<std::mutex> lock(mu_);
    evaluating_ = false;
    to_write_.push_back(std::move(result));
    MaybeWriteLocked();
    MaybeReadLocked();
    MaybeFinishLocked();
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
    free_.push_back(std::move(in_write_));
    if (!ok) broken_ = true;
    MaybeWriteLocked();
    MaybeReadLocked();
    MaybeFinishLocked();
  }

  void OnCancel() override {
    std::lock_guard<std::mutex> lock(mu_);
    broken_ = true;
    MaybeFinishLocked();
  }

  void OnDone() override { delete this; }

 private:
  void MaybeReadLocked() {
    if (reading_ || evaluating_ || reads_done_ || broken_ || finished_ ||
        free_.empty()) {
      return;
    }
    reading_ = true;
    StartRead(&request_);
  }
  void MaybeWriteLocked() {
    if (writing_ || to_write_.empty() || broken_ || finished_) return;
    in_write_ = std::move(to_write_.front());
    to_write_.pop_front();
    writing_ = true;
    StartWrite(in_write_.get());
  }
  void MaybeFinishLocked() {
    if (finished_ || writing_ || evaluating_) return;
    if (broken_) {
      finished_ = true;
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
      return;
    }
    if (to_write_.empty() && reads_done_ && !reading_) {
      finished_ = true;
      Finish(grpc::Status::OK);
    }
  }

  v1::FrameBatch request_;
  std::mutex mu_;
  std::vector<std::unique_ptr<v1::FrameResult>> free_;
  std::deque<std::unique_ptr<v1::FrameResult>> to_write_;
  std::unique_ptr<v1::FrameResult> in_write_;
  bool reading_ = false, evaluating_ = false, writing_ = false;
  bool reads_done_ = false, broken_ = false, finished_ = false;
};

class NullConstraints final : public v1::Constraints::CallbackService {
 public:
  grpc::ServerUnaryReactor* Evaluate(grpc::CallbackServerContext* context,
                                     const v1::FrameBatch* request,
                                     v1::FrameResult* response) override {
    Echo(*request, response);
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }
  grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult>* Stream(
      grpc::CallbackServerContext*) override {
    return new EchoStream();
  }
};

/// Keeps what was put, in memory, always at version 1; enough for
/// jointlimits-load (Put at start) and grpcurl-style pokes.
class NullLimitSets final : public v1::LimitSets::CallbackService {
 public:
  grpc::ServerUnaryReactor* PutLimitSet(grpc::CallbackServerContext* context,
                                        const v1::PutLimitSetRequest* request,
                                        v1::LimitSet* response) override {
    *response = request->limit_set();
    response->set_version(1);
    {
      std::lock_guard<std::mutex> lock(mu_);
      sets_[response->name()] = *response;
    }
    return Done(context, grpc::Status::OK);
  }
  grpc::ServerUnaryReactor* GetLimitSet(grpc::CallbackServerContext* context,
                                        const v1::GetLimitSetRequest* request,
                                        v1::LimitSet* response) override {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sets_.find(request->name());
    if (it == sets_.end()) {
      return Done(context,
                  grpc::Status(grpc::StatusCode::NOT_FOUND, "not found"));
    }
    *response = it->second;
    return Done(context, grpc::Status::OK);
  }
  grpc::ServerUnaryReactor* ListLimitSets(
      grpc::CallbackServerContext* context, const v1::ListLimitSetsRequest*,
      v1::ListLimitSetsResponse* response) override {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [name, set] : sets_) *response->add_limit_sets() = set;
    return Done(context, grpc::Status::OK);
  }
  grpc::ServerUnaryReactor* DeleteLimitSet(
      grpc::CallbackServerContext* context,
      const v1::DeleteLimitSetRequest* request,
      v1::DeleteLimitSetResponse* response) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (sets_.erase(request->name()) == 0) {
      return Done(context,
                  grpc::Status(grpc::StatusCode::NOT_FOUND, "not found"));
    }
    response->set_deleted_version(1);
    return Done(context, grpc::Status::OK);
  }

 private:
  static grpc::ServerUnaryReactor* Done(grpc::CallbackServerContext* context,
                                        grpc::Status status) {
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    reactor->Finish(std::move(status));
    return reactor;
  }
  std::mutex mu_;
  std::unordered_map<std::string, v1::LimitSet> sets_;
};

}  // namespace
}  // namespace jointlimits::load

int main(int argc, char** argv) {
  // Debian's libabsl is built without NDEBUG, so every absl::Mutex (gRPC's
  // own included) runs deadlock detection, ~50 ns per Lock: the null server
  // stands for the best a gRPC server can do here, so it is off.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGTERM);
  sigaddset(&stop, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);  // before gRPC starts threads

  std::string listen = "127.0.0.1:50052", ignored;
  int max_message_mb = 64;
  CLI::App app{
      "jointlimits-null-server: a bench-only echo of the jointlimits "
      "services that evaluates nothing.",
      "jointlimits-null-server"};
  app.add_option("--listen", listen, "host:port to serve on")
      ->capture_default_str();
  app.add_option("--max-message-mb", max_message_mb, "largest request, in MiB")
      ->check(CLI::Range(1, 1024));
  app.add_option("--data-dir", ignored, "ignored");
  app.add_option("--seed-dir", ignored, "ignored");
  app.add_option("--log-level", ignored, "ignored");
  app.add_option("--metrics-listen", ignored, "ignored");
  CLI11_PARSE(app, argc, argv);

  jointlimits::load::NullConstraints constraints;
  jointlimits::load::NullLimitSets limit_sets;
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(max_message_mb << 20);
  builder.SetMaxSendMessageSize(std::min(max_message_mb, 1023) << 21);
  builder.RegisterService(&constraints);
  builder.RegisterService(&limit_sets);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "jointlimits-null-server: cannot listen on %s\n",
                 listen.c_str());
    return 1;
  }
  std::fprintf(stderr, "jointlimits-null-server: listening on %s (port %d)\n",
               listen.c_str(), port);
  int signal = 0;
  while (sigwait(&stop, &signal) != 0) {
  }
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  server->Wait();
  return 0;
}
