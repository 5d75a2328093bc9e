#include "jointlimits/client/client.h"

#include <chrono>
#include <utility>

#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/support/channel_arguments.h"
#include "src/security.h"
#include "wire/limit_set_file.h"

namespace jointlimits::client {
namespace {

// absl::StatusCode and grpc::StatusCode use the same numbers (both are the
// canonical codes of google.rpc.Code).
absl::Status FromGrpc(const grpc::Status& status, const char* method) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      absl::StrCat(method, ": ", status.error_message()));
}

std::chrono::system_clock::time_point DeadlineAfter(absl::Duration timeout) {
  return std::chrono::system_clock::now() + absl::ToChronoNanoseconds(timeout);
}

}  // namespace

const char* ServingStatusName(ServingStatus status) {
  switch (status) {
    case ServingStatus::kUnknown:
      return "UNKNOWN";
    case ServingStatus::kServing:
      return "SERVING";
    case ServingStatus::kNotServing:
      return "NOT_SERVING";
    case ServingStatus::kServiceUnknown:
      return "SERVICE_UNKNOWN";
  }
  return "UNKNOWN";
}

v1::FrameBatch MakeBatch(std::string_view set, uint32_t frame_count,
                         std::span<const float> rotations,
                         const EvaluateOptions& options, uint64_t seq) {
  v1::FrameBatch batch;
  batch.set_seq(seq);
  batch.set_limit_set(std::string(set));
  batch.set_frame_count(frame_count);
  batch.mutable_rotations()->Add(rotations.begin(), rotations.end());
  batch.set_clamp(options.clamp);
  batch.set_projection(options.projection);
  batch.set_report_excess(options.report_excess);
  batch.set_subject(options.subject);
  batch.mutable_frame_time_us()->Add(options.frame_time_us.begin(),
                                     options.frame_time_us.end());
  return batch;
}

absl::Status BatchStatus(const v1::FrameResult& result) {
  if (!result.has_error() || result.error().code() == 0) {
    return absl::OkStatus();
  }
  return absl::Status(
      static_cast<absl::StatusCode>(result.error().code()),
      absl::StrCat("batch ", result.seq(), ": ", result.error().message()));
}

absl::StatusOr<v1::LimitSet> ParseLimitSetJson(std::string_view json) {
  return wire::ParseLimitSetJson(absl::string_view(json.data(), json.size()));
}

absl::StatusOr<v1::LimitSet> ReadLimitSetFile(const std::string& path) {
  auto set = wire::ReadLimitSetFile(path, wire::FileNaming::kContentOnly);
  if (!set.ok()) {
    return absl::Status(set.status().code(),
                        absl::StrCat(path, ": ", set.status().message()));
  }
  return set;
}

std::string LimitSetToJson(const v1::LimitSet& set) {
  return wire::LimitSetToJson(set);
}

// ---------------------------------------------------------------------------
// StreamSession

StreamSession::StreamSession(std::unique_ptr<grpc::ClientContext> context,
                             std::unique_ptr<FrameStream> stream, size_t window)
    : context_(std::move(context)),
      stream_(std::move(stream)),
      window_(window < 1 ? 1 : window) {
  reader_ = std::thread([this] { ReadLoop(); });
}

StreamSession::~StreamSession() {
  {
    std::lock_guard<std::mutex> lock(finish_mu_);
    if (call_finished_) return;
  }
  context_->TryCancel();
  (void)FinishCall();
}

void StreamSession::ReadLoop() {
  v1::FrameResult result;
  while (stream_->Read(&result)) {
    std::lock_guard<std::mutex> lock(mu_);
    if (!protocol_error_.ok()) continue;  // drain until the call ends
    if (unanswered_.empty()) {
      protocol_error_ = absl::InternalError(
          absl::StrCat("Stream: result for seq ", result.seq(),
                       " with no batch outstanding"));
      context_->TryCancel();
    } else if (result.seq() != unanswered_.front()) {
      protocol_error_ = absl::InternalError(
          absl::StrCat("Stream: results out of order: got seq ", result.seq(),
                       ", expected ", unanswered_.front()));
      context_->TryCancel();
    } else {
      unanswered_.pop_front();
      ready_.push_back(std::move(result));
      result = v1::FrameResult();
    }
    cv_.notify_all();
  }
  std::lock_guard<std::mutex> lock(mu_);
  read_done_ = true;
  cv_.notify_all();
}

absl::Status StreamSession::FinishCall() {
  std::lock_guard<std::mutex> finish_lock(finish_mu_);
  if (call_finished_) return final_status_;
  if (reader_.joinable()) reader_.join();
  call_finished_ = true;
  absl::Status status = FromGrpc(stream_->Finish(), "Stream");
  std::lock_guard<std::mutex> lock(mu_);
  if (!protocol_error_.ok()) {
    status = protocol_error_;
  } else if (status.ok() && !unanswered_.empty()) {
    status = absl::InternalError(absl::StrCat(
        "Stream: the server ended the stream with ", unanswered_.size(),
        " batches unanswered (first seq ", unanswered_.front(), ")"));
  }
  final_status_ = status;
  return final_status_;
}

absl::StatusOr<uint64_t> StreamSession::Send(v1::FrameBatch batch) {
  if (send_closed_) {
    return absl::FailedPreconditionError("Stream: Send after CloseSend");
  }
  if (batch.seq() == 0) batch.set_seq(next_seq_);
  {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] {
      return unanswered_.size() < window_ || read_done_ ||
             !protocol_error_.ok();
    });
    if (!protocol_error_.ok()) return protocol_error_;
    if (read_done_) {
      lock.unlock();
      send_closed_ = true;
      absl::Status status = FinishCall();
      if (status.ok()) {
        status = absl::UnavailableError(
            "Stream: the server ended the stream before this batch was sent");
      }
      return status;
    }
    // Registered before the write: the answer may be read before Write
    // returns.
    unanswered_.push_back(batch.seq());
  }
  next_seq_ = batch.seq() + 1;
  if (!stream_->Write(batch)) {
    // The call has ended; the reader collects what was already answered and
    // the stream's Finish gives the reason.
    send_closed_ = true;
    {
      std::lock_guard<std::mutex> lock(mu_);
      // This batch never reached the server: it is not unanswered.
      if (!unanswered_.empty() && unanswered_.back() == batch.seq()) {
        unanswered_.pop_back();
      }
    }
    absl::Status status = FinishCall();
    if (status.ok()) {
      status = absl::UnavailableError(
          "Stream: the server ended the stream before this batch was sent");
    }
    return status;
  }
  return batch.seq();
}

size_t StreamSession::pending() const {
  std::lock_guard<std::mutex> lock(mu_);
  return unanswered_.size() + ready_.size();
}

absl::StatusOr<v1::FrameResult> StreamSession::Next() {
  std::unique_lock<std::mutex> lock(mu_);
  if (ready_.empty() && unanswered_.empty()) {
    if (!protocol_error_.ok()) return protocol_error_;
    lock.unlock();
    std::lock_guard<std::mutex> finish_lock(finish_mu_);
    if (call_finished_ && !final_status_.ok()) return final_status_;
    return absl::FailedPreconditionError("Stream: no batch outstanding");
  }
  cv_.wait(lock, [&] {
    return !ready_.empty() || read_done_ || !protocol_error_.ok();
  });
  if (!protocol_error_.ok()) return protocol_error_;
  if (!ready_.empty()) {
    v1::FrameResult result = std::move(ready_.front());
    ready_.pop_front();
    return result;
  }
  // The call ended with this batch unanswered.
  lock.unlock();
  absl::Status status = FinishCall();
  if (status.ok()) {
    status = absl::InternalError(
        "Stream: the server ended the stream with batches unanswered");
  }
  return status;
}

absl::Status StreamSession::CloseSend() {
  if (send_closed_) return absl::OkStatus();
  send_closed_ = true;
  // False means the call already ended; its status comes with Finish.
  (void)stream_->WritesDone();
  return absl::OkStatus();
}

absl::Status StreamSession::Finish() {
  (void)CloseSend();
  absl::Status status = FinishCall();
  std::lock_guard<std::mutex> lock(mu_);
  ready_.clear();
  return status;
}

// ---------------------------------------------------------------------------
// Client

absl::StatusOr<std::unique_ptr<Client>> Client::Connect(ClientOptions options) {
  if (options.address.empty()) {
    return absl::InvalidArgumentError("address: empty (want HOST:PORT)");
  }
  if (options.max_message_mb <= 0 || options.max_message_mb > 2047) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_message_mb: ", options.max_message_mb, " (want 1..2047)"));
  }
  grpc::ChannelArguments args;
  const int max_bytes = options.max_message_mb * 1024 * 1024;
  args.SetMaxReceiveMessageSize(max_bytes);
  args.SetMaxSendMessageSize(max_bytes);
  std::shared_ptr<grpc::ChannelCredentials> credentials =
      options.credentials ? options.credentials
                          : grpc::InsecureChannelCredentials();
  if (absl::Status s = ApplySecurityOptions(options, &credentials, &args);
      !s.ok()) {
    return s;
  }
  auto channel = grpc::CreateCustomChannel(options.address, credentials, args);
  if (channel == nullptr) {
    return absl::InternalError(
        absl::StrCat("cannot create a channel to ", options.address));
  }
  return std::make_unique<Client>(std::move(channel), std::move(options));
}

Client::Client(std::shared_ptr<grpc::Channel> channel, ClientOptions options)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      stub_(MakeGrpcServiceStub(channel_)) {}

Client::Client(std::shared_ptr<ServiceStub> stub, ClientOptions options)
    : options_(std::move(options)), stub_(std::move(stub)) {}

Client::~Client() = default;

void Client::PrepareUnary(grpc::ClientContext* context) const {
  if (options_.timeout != absl::InfiniteDuration()) {
    context->set_deadline(DeadlineAfter(options_.timeout));
  }
  context->set_wait_for_ready(options_.wait_for_ready);
  Authorize(context);
}

void Client::Authorize(grpc::ClientContext* context) const {
  if (!options_.token.empty()) {
    context->AddMetadata("authorization",
                         absl::StrCat("Bearer ", options_.token));
  }
}

absl::StatusOr<v1::LimitSet> Client::Put(const v1::LimitSet& set,
                                         uint64_t expected_version) {
  v1::PutLimitSetRequest request;
  *request.mutable_limit_set() = set;
  request.set_expected_version(expected_version);
  v1::LimitSet response;
  grpc::ClientContext context;
  PrepareUnary(&context);
  grpc::Status status = stub_->PutLimitSet(context, request, &response);
  if (!status.ok()) return FromGrpc(status, "PutLimitSet");
  return response;
}

absl::StatusOr<v1::LimitSet> Client::Get(std::string_view name) {
  v1::GetLimitSetRequest request;
  request.set_name(std::string(name));
  v1::LimitSet response;
  grpc::ClientContext context;
  PrepareUnary(&context);
  grpc::Status status = stub_->GetLimitSet(context, request, &response);
  if (!status.ok()) return FromGrpc(status, "GetLimitSet");
  return response;
}

absl::StatusOr<std::vector<v1::LimitSet>> Client::List() {
  v1::ListLimitSetsRequest request;
  v1::ListLimitSetsResponse response;
  grpc::ClientContext context;
  PrepareUnary(&context);
  grpc::Status status = stub_->ListLimitSets(context, request, &response);
  if (!status.ok()) return FromGrpc(status, "ListLimitSets");
  std::vector<v1::LimitSet> sets;
  sets.reserve(response.limit_sets_size());
  for (v1::LimitSet& set : *response.mutable_limit_sets()) {
    sets.push_back(std::move(set));
  }
  return sets;
}

absl::StatusOr<uint64_t> Client::Delete(std::string_view name,
                                        uint64_t expected_version) {
  v1::DeleteLimitSetRequest request;
  request.set_name(std::string(name));
  request.set_expected_version(expected_version);
  v1::DeleteLimitSetResponse response;
  grpc::ClientContext context;
  PrepareUnary(&context);
  grpc::Status status = stub_->DeleteLimitSet(context, request, &response);
  if (!status.ok()) return FromGrpc(status, "DeleteLimitSet");
  return response.deleted_version();
}

absl::StatusOr<v1::FrameResult> Client::Evaluate(const v1::FrameBatch& batch) {
  v1::FrameResult response;
  grpc::ClientContext context;
  PrepareUnary(&context);
  grpc::Status status = stub_->Evaluate(context, batch, &response);
  if (!status.ok()) return FromGrpc(status, "Evaluate");
  return response;
}

absl::StatusOr<v1::FrameResult> Client::Evaluate(
    std::string_view set, uint32_t frame_count,
    std::span<const float> rotations, const EvaluateOptions& options) {
  return Evaluate(MakeBatch(set, frame_count, rotations, options));
}

absl::StatusOr<std::unique_ptr<StreamSession>> Client::OpenStream(
    const StreamOptions& options) {
  if (options.window < 1) {
    return absl::InvalidArgumentError("window: must be at least 1");
  }
  auto context = std::make_unique<grpc::ClientContext>();
  if (options.timeout != absl::InfiniteDuration()) {
    context->set_deadline(DeadlineAfter(options.timeout));
  }
  context->set_wait_for_ready(options_.wait_for_ready);
  Authorize(context.get());
  std::unique_ptr<FrameStream> stream = stub_->Stream(*context);
  if (stream == nullptr) {
    return absl::InternalError("Stream: could not start the call");
  }
  return std::unique_ptr<StreamSession>(
      new StreamSession(std::move(context), std::move(stream), options.window));
}

absl::Status Client::EvaluateStream(
    std::span<const v1::FrameBatch> batches,
    absl::FunctionRef<absl::Status(v1::FrameResult)> on_result,
    const StreamOptions& options) {
  auto session = OpenStream(options);
  if (!session.ok()) return session.status();
  StreamSession& s = **session;
  for (const v1::FrameBatch& batch : batches) {
    // Hand back whatever is already in: keeps memory bounded by the window.
    while (s.pending() >= options.window) {
      auto result = s.Next();
      if (!result.ok()) return result.status();
      absl::Status status = on_result(*std::move(result));
      if (!status.ok()) return status;
    }
    auto seq = s.Send(batch);
    if (!seq.ok()) return seq.status();
  }
  absl::Status status = s.CloseSend();
  while (s.pending() > 0) {
    auto result = s.Next();
    if (!result.ok()) return result.status();
    status = on_result(*std::move(result));
    if (!status.ok()) return status;
  }
  return s.Finish();
}

absl::StatusOr<ServingStatus> Client::Health(std::string_view service) {
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(std::string(service));
  grpc::health::v1::HealthCheckResponse response;
  grpc::ClientContext context;
  PrepareUnary(&context);
  grpc::Status status = stub_->Check(context, request, &response);
  if (!status.ok()) return FromGrpc(status, "Health.Check");
  switch (response.status()) {
    case grpc::health::v1::HealthCheckResponse::SERVING:
      return ServingStatus::kServing;
    case grpc::health::v1::HealthCheckResponse::NOT_SERVING:
      return ServingStatus::kNotServing;
    case grpc::health::v1::HealthCheckResponse::SERVICE_UNKNOWN:
      return ServingStatus::kServiceUnknown;
    default:
      return ServingStatus::kUnknown;
  }
}

bool Client::WaitForConnected(absl::Duration timeout) {
  return stub_->WaitForConnected(DeadlineAfter(timeout));
}

}  // namespace jointlimits::client
