// One Stream call: reads batches, evaluates each as it arrives and writes
// the results back in order, pipelined.
#ifndef JOINTLIMITS_SERVER_STREAM_REACTOR_H_
#define JOINTLIMITS_SERVER_STREAM_REACTOR_H_

#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "jointlimits/v1/jointlimits.pb.h"
#include "server/auth.h"
#include "server/grpc_metrics.h"
#include "server/limits.h"
#include "server/metrics.h"
#include "server/registry.h"
#include "server/serving_state.h"
#include "server/stream_tracker.h"
#include "server/subject_histories.h"

namespace jointlimits::server {

/// Exactly one FrameResult per FrameBatch, in the order read, carrying its
/// seq; a rejected batch gets `error` and the stream goes on. Up to
/// kPipelineDepth results wait to be written while the next batch is read
/// and evaluated; when they are all waiting, reading pauses (backpressure).
/// Requests and results are reused, so the steady state allocates nothing.
///
/// Ends with OK once the client has half-closed and every result is written;
/// with UNAVAILABLE when the server drains (after writing the results of
/// every batch already read); with CANCELLED when the client goes away. With
/// an Authorizer, a call without a valid `read` token ends at once with
/// UNAUTHENTICATED (or PERMISSION_DENIED); when the token file changes, the
/// token is checked again before the next batch, and a token no longer valid
/// ends the stream the same way (after the results of the batches before).
/// A call opened while limits.max_streams are open ends at once with
/// RESOURCE_EXHAUSTED.
class StreamReactor final
    : public grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult> {
 public:
  /// Results evaluated ahead of the writes.
  static constexpr size_t kPipelineDepth = 4;

  /// Creates the reactor for a new call; it owns itself until OnDone.
  /// `auth` may be null (no authentication), `metrics` and `grpc_method`
  /// (the call's gRPC counters) too (nothing counted); all must outlive the
  /// call.
  static StreamReactor* Start(grpc::CallbackServerContext* context,
                              const Registry* registry,
                              const ServingState* state, StreamTracker* tracker,
                              const Authorizer* auth,
                              const ServerLimits& limits,
                              Metrics* metrics = nullptr,
                              const GrpcMetrics::Method* grpc_method = nullptr);

  /// Ends the stream once the batches already read are answered.
  void Drain();

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  StreamReactor(grpc::CallbackServerContext* context, const Registry* registry,
                StreamTracker* tracker, const Authorizer* auth,
                const ServerLimits& limits, Metrics* metrics,
                const GrpcMetrics::Method* grpc_method);

  /// OK, or why the call's token is no longer good (only rechecked when the
  /// token file changed since the last check).
  absl::Status RecheckToken();

  /// What a reaction starts once it has released mu_.
  struct PendingOps {
    const v1::FrameResult* write = nullptr;
    grpc::WriteOptions options;
    bool read = false;
  };
  void MaybeStartReadLocked(PendingOps* ops) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void MaybeStartWriteLocked(PendingOps* ops)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void StartPending(const PendingOps& ops);
  /// Decides whether to finish now; the caller calls FinishWith() after
  /// unlocking.
  std::optional<grpc::Status> MaybeFinishLocked()
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void FinishWith(std::optional<grpc::Status> status);
  void Recycle(std::unique_ptr<v1::FrameResult> result)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::string peer_;
  StreamTracker* const tracker_;
  const Authorizer* const auth_;
  const ServerLimits limits_;
  Metrics* const metrics_;
  /// The call's gRPC metrics: started here, a message per read and write,
  /// handled at Finish.
  GrpcCallMetrics call_metrics_;
  /// Keeps the reactor alive until OnDone.
  std::shared_ptr<StreamReactor> self_;

  // Touched only by the reaction that holds the batch (one read at a time),
  // or by Start before the first read.
  v1::FrameBatch request_;
  SnapshotCache cache_;
  /// The speed rule's per-subject histories of this call.
  SubjectHistories histories_;
  /// The call's `authorization` metadata, and the Authorizer's generation
  /// it was last checked at.
  std::optional<std::string> authorization_;
  uint64_t auth_generation_ = 0;

  /// std::mutex, not absl::Mutex: Debian's absl spins and runs debug-only
  /// bookkeeping on every Lock; both reactions meet here on one core.
  std::mutex mu_;
  std::vector<std::unique_ptr<v1::FrameResult>> free_ ABSL_GUARDED_BY(mu_);
  std::deque<std::unique_ptr<v1::FrameResult>> to_write_ ABSL_GUARDED_BY(mu_);
  std::unique_ptr<v1::FrameResult> in_write_ ABSL_GUARDED_BY(mu_);
  bool reading_ ABSL_GUARDED_BY(mu_) = false;     ///< a read is outstanding
  bool evaluating_ ABSL_GUARDED_BY(mu_) = false;  ///< a batch is in hand
  bool writing_ ABSL_GUARDED_BY(mu_) = false;     ///< a write is outstanding
  bool reads_done_ ABSL_GUARDED_BY(mu_) = false;  ///< client half-closed
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
  bool broken_ ABSL_GUARDED_BY(mu_) = false;    ///< cancelled or write failed
  bool finished_ ABSL_GUARDED_BY(mu_) = false;  ///< Finish was called
  /// Set when the token went bad: the status the stream ends with.
  std::optional<grpc::Status> auth_failure_ ABSL_GUARDED_BY(mu_);
  std::string last_set_ ABSL_GUARDED_BY(mu_);  ///< for the log
  uint64_t batches_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t rejected_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_STREAM_REACTOR_H_
