#include "server/stream_reactor.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "server/batch_evaluator.h"
#include "server/call_log.h"
#include "server/log_format.h"
#include "spdlog/spdlog.h"

namespace jointlimits::server {
namespace {

/// Buffers that grew past this many elements are freed after use rather
/// than kept for the next batch.
constexpr int kMaxRetainedElements = 4 << 20;

bool IsHuge(const v1::FrameResult& r) {
  return r.rotations().Capacity() > kMaxRetainedElements ||
         r.swing_excess_deg().Capacity() > kMaxRetainedElements ||
         r.twist_excess_deg().Capacity() > kMaxRetainedElements ||
         r.status().capacity() > static_cast<size_t>(kMaxRetainedElements);
}

}  // namespace

StreamReactor* StreamReactor::Start(
    grpc::CallbackServerContext* context, const Registry* registry,
    const ServingState* state, StreamTracker* tracker, const Authorizer* auth,
    const ServerLimits& limits, Metrics* metrics,
    const GrpcMetrics::Method* grpc_method) {
  std::shared_ptr<StreamReactor> stream(new StreamReactor(
      context, registry, tracker, auth, limits, metrics, grpc_method));
  stream->self_ = stream;
  std::optional<grpc::Status> finish;
  PendingOps ops;
  absl::Status auth_status;
  if (auth != nullptr) {
    stream->auth_generation_ = auth->generation();
    absl::StatusOr<Principal> principal = auth->Check(
        *context, Scope::kRead, kStreamMethod, &stream->authorization_);
    auth_status = principal.status();
  }
  {
    std::lock_guard<std::mutex> lock(stream->mu_);
    if (!state->loaded()) {
      stream->finished_ = true;
      finish = grpc::Status(grpc::StatusCode::UNAVAILABLE,
                            "the server is starting (loading its store)");
    } else if (!auth_status.ok()) {
      stream->finished_ = true;
      finish = ToGrpcStatus(auth_status);
    } else {
      switch (tracker->Add(stream, limits.max_streams)) {
        case StreamTracker::AddResult::kDraining:
          stream->finished_ = true;
          finish = grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                "the server is shutting down");
          break;
        case StreamTracker::AddResult::kFull:
          stream->finished_ = true;
          finish =
              grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                           absl::StrCat("streams: ", limits.max_streams,
                                        " streams are open, the most allowed "
                                        "(--max-streams); retry later"));
          break;
        case StreamTracker::AddResult::kAdded:
          stream->MaybeStartReadLocked(&ops);
          break;
      }
    }
  }
  StreamReactor* raw = stream.get();
  raw->StartPending(ops);
  raw->FinishWith(std::move(finish));
  return raw;
}

StreamReactor::StreamReactor(grpc::CallbackServerContext* context,
                             const Registry* registry, StreamTracker* tracker,
                             const Authorizer* auth, const ServerLimits& limits,
                             Metrics* metrics,
                             const GrpcMetrics::Method* grpc_method)
    : peer_(context->peer()),
      tracker_(tracker),
      auth_(auth),
      limits_(limits),
      metrics_(metrics),
      call_metrics_(grpc_method),
      cache_(registry),
      histories_(limits.max_subjects_per_stream) {
  std::lock_guard<std::mutex> lock(mu_);
  for (size_t i = 0; i < kPipelineDepth; ++i) {
    free_.push_back(std::make_unique<v1::FrameResult>());
  }
}

absl::Status StreamReactor::RecheckToken() {
  if (auth_ == nullptr) return absl::OkStatus();
  const uint64_t generation = auth_->generation();
  if (generation == auth_generation_) return absl::OkStatus();
  auth_generation_ = generation;
  return auth_->Check(authorization_, Scope::kRead, kStreamMethod).status();
}

void StreamReactor::Drain() {
  std::optional<grpc::Status> finish;
  {
    std::lock_guard<std::mutex> lock(mu_);
    draining_ = true;
    finish = MaybeFinishLocked();
  }
  FinishWith(std::move(finish));
}

void StreamReactor::OnReadDone(bool ok) {
  std::unique_ptr<v1::FrameResult> result;
  std::optional<grpc::Status> finish;
  {
    std::lock_guard<std::mutex> lock(mu_);
    reading_ = false;
    if (!ok) reads_done_ = true;
    if (!ok || finished_ || broken_) {
      finish = MaybeFinishLocked();
    } else {
      evaluating_ = true;
      result = std::move(free_.back());  // a read starts only with one free
      free_.pop_back();
    }
  }
  if (result == nullptr) {
    FinishWith(std::move(finish));
    return;
  }
  call_metrics_.Received();
  if (absl::Status auth = RecheckToken(); !auth.ok()) {
    // The batch just read is not evaluated; those before are answered.
    {
      std::lock_guard<std::mutex> lock(mu_);
      evaluating_ = false;
      Recycle(std::move(result));
      auth_failure_ = ToGrpcStatus(auth);
      finish = MaybeFinishLocked();
    }
    FinishWith(std::move(finish));
    return;
  }

  // One snapshot for the whole batch: it is evaluated against one version.
  PendingOps ops;
  const absl::Status status = EvaluateBatch(
      cache_.Get(), request_, result.get(), limits_, metrics_, &histories_);
  if (!status.ok()) {
    SetBatchError(request_.seq(), status, result.get());
    LogRejectedBatch(peer_, request_.limit_set(), request_.seq(), status);
  }

  {
    std::lock_guard<std::mutex> lock(mu_);
    if (last_set_ != request_.limit_set()) last_set_ = request_.limit_set();
    if (request_.rotations().Capacity() > kMaxRetainedElements) {
      v1::FrameBatch().Swap(&request_);
    }
    evaluating_ = false;
    ++batches_;
    if (!status.ok()) ++rejected_;
    to_write_.push_back(std::move(result));
    MaybeStartWriteLocked(&ops);
    MaybeStartReadLocked(&ops);
    finish = MaybeFinishLocked();
  }
  StartPending(ops);
  FinishWith(std::move(finish));
}

void StreamReactor::OnWriteDone(bool ok) {
  std::optional<grpc::Status> finish;
  PendingOps ops;
  {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
    Recycle(std::move(in_write_));
    if (!ok) broken_ = true;
    MaybeStartWriteLocked(&ops);
    MaybeStartReadLocked(&ops);
    finish = MaybeFinishLocked();
  }
  StartPending(ops);
  FinishWith(std::move(finish));
}

void StreamReactor::OnCancel() {
  std::optional<grpc::Status> finish;
  {
    std::lock_guard<std::mutex> lock(mu_);
    broken_ = true;
    finish = MaybeFinishLocked();
  }
  FinishWith(std::move(finish));
}

void StreamReactor::OnDone() {
  tracker_->Remove(this);
  {
    std::lock_guard<std::mutex> lock(mu_);
    spdlog::debug("stream done: method={} peer={} batches={} rejected={}",
                  kStreamMethod, peer_, batches_, rejected_);
  }
  // The last reference may be this one: nothing may touch *this afterwards.
  std::shared_ptr<StreamReactor> self = std::move(self_);
}

void StreamReactor::StartPending(const PendingOps& ops) {
  // After mu_ is released: StartWrite and StartRead run deep into gRPC, and
  // the reaction on the other thread would wait for mu_ meanwhile.
  if (ops.write != nullptr) {
    call_metrics_.Sent();
    StartWrite(ops.write, ops.options);
  }
  if (ops.read) StartRead(&request_);
}

void StreamReactor::MaybeStartReadLocked(PendingOps* ops) {
  if (reading_ || evaluating_ || reads_done_ || draining_ || broken_ ||
      finished_ || auth_failure_.has_value() || free_.empty()) {
    return;
  }
  reading_ = true;
  ops->read = true;
}

void StreamReactor::MaybeStartWriteLocked(PendingOps* ops) {
  if (writing_ || to_write_.empty() || broken_ || finished_) return;
  in_write_ = std::move(to_write_.front());
  to_write_.pop_front();
  writing_ = true;
  ops->write = in_write_.get();
  // More results wait behind this one: gRPC may hold it and send it with the
  // next; the last of a burst goes without the hint and flushes.
  if (!to_write_.empty()) ops->options.set_buffer_hint();
}

std::optional<grpc::Status> StreamReactor::MaybeFinishLocked() {
  if (finished_ || writing_ || evaluating_) return std::nullopt;
  if (broken_) {
    finished_ = true;
    return grpc::Status(grpc::StatusCode::CANCELLED,
                        "the stream was cancelled or its peer went away");
  }
  if (!to_write_.empty()) return std::nullopt;
  if (auth_failure_.has_value()) {
    finished_ = true;
    return *auth_failure_;
  }
  if (reads_done_ && !reading_) {
    finished_ = true;
    return grpc::Status::OK;
  }
  if (draining_) {
    // A read may still be outstanding; it fails once the call is finished.
    finished_ = true;
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        "the server is shutting down");
  }
  return std::nullopt;
}

void StreamReactor::FinishWith(std::optional<grpc::Status> status) {
  if (!status.has_value()) return;
  if (!status->ok()) {
    std::string set;
    {
      std::lock_guard<std::mutex> lock(mu_);
      set = last_set_;
    }
    LogCall(peer_, kStreamMethod, set,
            absl::Status(static_cast<absl::StatusCode>(status->error_code()),
                         status->error_message()));
  }
  call_metrics_.Handled(status->error_code());
  Finish(*std::move(status));
}

void StreamReactor::Recycle(std::unique_ptr<v1::FrameResult> result) {
  if (result == nullptr) return;
  if (IsHuge(*result)) v1::FrameResult().Swap(result.get());
  free_.push_back(std::move(result));
}

}  // namespace jointlimits::server
