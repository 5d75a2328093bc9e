// jointlimits::client: a thin C++ client of the jointlimits gRPC service
// (proto/jointlimits/v1/jointlimits.proto): the generated stubs plus the few
// helpers that make the common calls one line.
//
// Every call returns absl::Status or absl::StatusOr; nothing throws through
// this API. A failed RPC keeps the gRPC status code (absl::StatusCode and
// grpc::StatusCode share their numbers) and its message is prefixed with the
// method, e.g. `GetLimitSet: limit set "arm" not found`.
//
//   auto client = jointlimits::client::Client::Connect({.address =
//   "127.0.0.1:50051"}); if (!client.ok()) ... auto result =
//   (*client)->Evaluate("human_skeleton", frames, rotations,
//                                     {.clamp = true, .report_excess = true});
#ifndef JOINTLIMITS_CLIENT_CLIENT_H_
#define JOINTLIMITS_CLIENT_CLIENT_H_

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/security/credentials.h"
#include "jointlimits/client/service_stub.h"
#include "jointlimits/v1/jointlimits.pb.h"

namespace jointlimits::client {

namespace v1 = ::jointlimits::v1;

/// The bits of a FrameResult's status byte, one byte per (frame, joint): the
/// wire contract's StatusBit values.
inline constexpr uint8_t kSwingOutside = v1::STATUS_BIT_SWING_OUTSIDE;
inline constexpr uint8_t kTwistOutside = v1::STATUS_BIT_TWIST_OUTSIDE;
/// The input's norm was off by more than 1e-3; it was renormalized.
inline constexpr uint8_t kRenormalized = v1::STATUS_BIT_RENORMALIZED;
/// Non-finite or (near-)zero input: clamped to the rest pose, no excess.
inline constexpr uint8_t kInvalidInput = v1::STATUS_BIT_INVALID_INPUT;
/// The joint turned faster than its max_speed_deg_s since the subject's
/// previous frame (only with timestamps: EvaluateOptions::frame_time_us).
inline constexpr uint8_t kTooFast = v1::STATUS_BIT_TOO_FAST;

/// TLS to a server started with --tls-cert, and mutual TLS (--tls-client-ca).
struct TlsOptions {
  /// CA certificates (PEM file) that sign the server's certificate; empty:
  /// the system's roots.
  std::string ca_file;
  /// This client's certificate chain and private key (PEM files), for a
  /// server that asks for one (mutual TLS); both or neither.
  std::string cert_file;
  std::string key_file;
  /// The name the server's certificate must carry, when it is not the
  /// address's host (e.g. an IP address, a certificate for a DNS name).
  std::string server_name;
};

/// Channel credentials from `tls`'s files; INVALID_ARGUMENT naming the
/// option and the file that cannot be read (never its content).
absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeTlsCredentials(
    const TlsOptions& tls);

/// How a Client reaches the server.
struct ClientOptions {
  /// host:port of the server.
  std::string address = "127.0.0.1:50051";
  /// Deadline of each unary call (Put, Get, List, Delete, Evaluate, Health);
  /// absl::InfiniteDuration() for none.
  absl::Duration timeout = absl::Seconds(30);
  /// The largest message sent or received, in MiB.
  int max_message_mb = 256;
  /// Wait for the channel to connect (up to the deadline) instead of failing
  /// at once with UNAVAILABLE when the server cannot be reached.
  bool wait_for_ready = false;
  /// nullptr: a plaintext channel (the server's default), unless `tls`.
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  /// TLS (instead of `credentials`).
  std::optional<TlsOptions> tls;
  /// A bearer token (server --tokens), sent as `authorization: Bearer ...`
  /// with every call. It appears in no error message.
  std::string token;
  /// The gRPC load-balancing policy: "" or "pick_first" (one connection), or
  /// "round_robin" (every address the name resolves to, e.g.
  /// `dns:///jointlimits.NS.svc.cluster.local:50051` for a headless
  /// Service).
  std::string load_balancing;
};

/// What Evaluate computes besides the status bytes.
struct EvaluateOptions {
  /// Also return the clamped rotations.
  bool clamp = false;
  /// How an outside rotation is pulled back (when clamp).
  v1::Projection projection = v1::PROJECTION_RADIAL;
  /// Also return the swing and twist excess in degrees (and, with
  /// frame_time_us, the speed excess in degrees per second).
  bool report_excess = false;
  /// Whose frames these are: a Stream keeps the speed rule's history per
  /// limit set and subject.
  std::string subject = {};
  /// One timestamp per frame, microseconds, increasing within the subject:
  /// turns the speed rule on for the batch (empty: checked without it).
  /// Not owned: must outlive the MakeBatch or Evaluate call.
  std::span<const int64_t> frame_time_us = {};
};

/// A stream session's knobs.
struct StreamOptions {
  /// Batches sent and not yet answered, at most (at least 1). Send blocks
  /// (reading results into the session's queue) while the window is full.
  size_t window = 8;
  /// Deadline of the whole stream; absl::InfiniteDuration() for none.
  absl::Duration timeout = absl::InfiniteDuration();
};

/// The grpc.health.v1 serving status.
enum class ServingStatus {
  kUnknown = 0,
  kServing = 1,
  kNotServing = 2,
  kServiceUnknown = 3,
};
const char* ServingStatusName(ServingStatus status);

/// A FrameBatch for `set` from frame_count x joints x 4 floats (x, y, z, w).
v1::FrameBatch MakeBatch(std::string_view set, uint32_t frame_count,
                         std::span<const float> rotations,
                         const EvaluateOptions& options = {}, uint64_t seq = 0);

/// The status a stream's FrameResult carries: OK, or the batch's `error`
/// (its code and message) when the server rejected that batch.
absl::Status BatchStatus(const v1::FrameResult& result);

/// The limit-set file format (the protobuf JSON mapping of LimitSet: the
/// server's store, the examples, the CLI), from wire/limit_set_file.h.
/// Parses a limit set; unknown fields are INVALID_ARGUMENT.
absl::StatusOr<v1::LimitSet> ParseLimitSetJson(std::string_view json);
/// Reads and parses a limit-set file; NOT_FOUND / PERMISSION_DENIED /
/// INVALID_ARGUMENT naming the path.
absl::StatusOr<v1::LimitSet> ReadLimitSetFile(const std::string& path);
/// The JSON of a limit set: indented, lowerCamelCase names, ending in a
/// newline.
std::string LimitSetToJson(const v1::LimitSet& set);

/// A bidirectional Stream call: batches pipelined with a bounded window,
/// results handed back in the order the batches were sent.
///
/// At most `window` batches are on the wire unanswered: Send blocks until the
/// server has answered enough of them. A reader thread owned by the session
/// takes every result off the wire as it arrives (so a slow consumer never
/// stalls the server's flow control) and queues it for Next. Send and Next
/// may be interleaved freely from one thread (Send never waits for Next), or
/// called from one sending and one receiving thread; the session is not
/// safe for more than one sender or more than one receiver.
class StreamSession {
 public:
  ~StreamSession();  // cancels the call if Finish was not called
  StreamSession(const StreamSession&) = delete;
  StreamSession& operator=(const StreamSession&) = delete;

  /// Sends one batch and returns its seq: the batch's own when nonzero,
  /// otherwise the session's next (1, 2, ...). Blocks while `window` batches
  /// are unanswered. Fails when the stream has failed (its status), or after
  /// CloseSend or Finish (FAILED_PRECONDITION).
  absl::StatusOr<uint64_t> Send(v1::FrameBatch batch);

  /// The result of the oldest batch not yet returned, blocking until it
  /// arrives. A batch the server rejected is a result with `error` set (see
  /// BatchStatus), not a failure of Next: the stream goes on. Fails with
  /// FAILED_PRECONDITION when no batch is outstanding, with the call's status
  /// when it failed, and with INTERNAL when the server answered out of order
  /// or ended the stream with batches unanswered.
  absl::StatusOr<v1::FrameResult> Next();

  /// Batches sent whose result Next has not returned yet.
  size_t pending() const;

  /// Half-closes the stream: no more Send; Next still returns what is
  /// pending.
  absl::Status CloseSend();

  /// Half-closes, drops every result Next has not returned, waits for the
  /// server to end the call and returns its final status (INTERNAL if it
  /// ended with batches unanswered). Idempotent.
  absl::Status Finish();

 private:
  friend class Client;
  StreamSession(std::unique_ptr<grpc::ClientContext> context,
                std::unique_ptr<FrameStream> stream, size_t window);
  void ReadLoop();
  // Joins the reader and calls the stream's Finish once; returns the call's
  // status (with the session's own INTERNAL errors). Caller must not hold mu_.
  absl::Status FinishCall();

  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<FrameStream> stream_;
  const size_t window_;
  uint64_t next_seq_ = 1;     // sender only
  bool send_closed_ = false;  // sender only
  std::thread reader_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<uint64_t> unanswered_;    // seqs sent, results not yet read
  std::deque<v1::FrameResult> ready_;  // read, not yet returned by Next
  bool read_done_ = false;             // the reader saw the end of the call
  absl::Status protocol_error_;        // out-of-order or unexpected result

  std::mutex finish_mu_;
  bool call_finished_ = false;
  absl::Status final_status_;
};

/// A connection to one jointlimits server. Thread-safe: every method may be
/// called from many threads at once (a StreamSession it opens is not).
class Client {
 public:
  /// Creates the channel (this does not wait for a connection; the first
  /// call does). INVALID_ARGUMENT for an empty address.
  static absl::StatusOr<std::unique_ptr<Client>> Connect(
      ClientOptions options = {});
  /// Uses an existing channel (options.address, credentials, tls and
  /// load_balancing are ignored).
  Client(std::shared_ptr<grpc::Channel> channel, ClientOptions options);
  /// Makes every call through `stub` (not null), e.g. a test's mock; of
  /// `options`, the timeout, wait_for_ready and token apply. channel() is
  /// null.
  Client(std::shared_ptr<ServiceStub> stub, ClientOptions options);
  ~Client();

  /// Creates or replaces a set; returns it as stored (with its new version).
  /// A nonzero expected_version makes it a compare-and-swap
  /// (FAILED_PRECONDITION on mismatch).
  absl::StatusOr<v1::LimitSet> Put(const v1::LimitSet& set,
                                   uint64_t expected_version = 0);
  absl::StatusOr<v1::LimitSet> Get(std::string_view name);
  /// Every stored set, sorted by name.
  absl::StatusOr<std::vector<v1::LimitSet>> List();
  /// Deletes a set; returns the version it had.
  absl::StatusOr<uint64_t> Delete(std::string_view name,
                                  uint64_t expected_version = 0);

  /// One unary Evaluate call.
  absl::StatusOr<v1::FrameResult> Evaluate(const v1::FrameBatch& batch);
  /// Evaluates frame_count x joints x 4 floats (x, y, z, w) against `set`.
  absl::StatusOr<v1::FrameResult> Evaluate(std::string_view set,
                                           uint32_t frame_count,
                                           std::span<const float> rotations,
                                           const EvaluateOptions& options = {});

  /// Opens a Stream call.
  absl::StatusOr<std::unique_ptr<StreamSession>> OpenStream(
      const StreamOptions& options = {});
  /// Streams every batch with a bounded window and calls `on_result` for each
  /// result, in order (a rejected batch's result has `error` set). Stops at
  /// the first failure of the call or of on_result, and returns it.
  absl::Status EvaluateStream(
      std::span<const v1::FrameBatch> batches,
      absl::FunctionRef<absl::Status(v1::FrameResult)> on_result,
      const StreamOptions& options = {});

  /// grpc.health.v1 Check for `service` ("" is the whole server).
  absl::StatusOr<ServingStatus> Health(std::string_view service = "");

  /// Waits until the channel is connected; false when `timeout` passes.
  bool WaitForConnected(absl::Duration timeout);

  /// The channel the calls go on (null for a Client made from a stub).
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const ClientOptions& options() const { return options_; }

 private:
  void PrepareUnary(grpc::ClientContext* context) const;
  /// Adds the bearer token, if any.
  void Authorize(grpc::ClientContext* context) const;

  ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::shared_ptr<ServiceStub> stub_;
};

}  // namespace jointlimits::client

#endif  // JOINTLIMITS_CLIENT_CLIENT_H_
