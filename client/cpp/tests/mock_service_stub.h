// A GMock ServiceStub, and a scripted Stream call on gRPC's own
// MockClientReaderWriter: the client's unit tests run every call without a
// server.
#ifndef JOINTLIMITS_CLIENT_TESTS_MOCK_SERVICE_STUB_H_
#define JOINTLIMITS_CLIENT_TESTS_MOCK_SERVICE_STUB_H_

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "gmock/gmock.h"
#include "grpcpp/test/mock_stream.h"
#include "jointlimits/client/service_stub.h"

namespace jointlimits::client::testing {

class MockServiceStub : public ServiceStub {
 public:
  MOCK_METHOD(grpc::Status, PutLimitSet,
              (grpc::ClientContext&, const v1::PutLimitSetRequest&,
               v1::LimitSet*),
              (override));
  MOCK_METHOD(grpc::Status, GetLimitSet,
              (grpc::ClientContext&, const v1::GetLimitSetRequest&,
               v1::LimitSet*),
              (override));
  MOCK_METHOD(grpc::Status, ListLimitSets,
              (grpc::ClientContext&, const v1::ListLimitSetsRequest&,
               v1::ListLimitSetsResponse*),
              (override));
  MOCK_METHOD(grpc::Status, DeleteLimitSet,
              (grpc::ClientContext&, const v1::DeleteLimitSetRequest&,
               v1::DeleteLimitSetResponse*),
              (override));
  MOCK_METHOD(grpc::Status, Evaluate,
              (grpc::ClientContext&, const v1::FrameBatch&, v1::FrameResult*),
              (override));
  MOCK_METHOD(std::unique_ptr<FrameStream>, Stream, (grpc::ClientContext&),
              (override));
  MOCK_METHOD(grpc::Status, Check,
              (grpc::ClientContext&,
               const grpc::health::v1::HealthCheckRequest&,
               grpc::health::v1::HealthCheckResponse*),
              (override));
  MOCK_METHOD(bool, WaitForConnected, (std::chrono::system_clock::time_point),
              (override));
};

/// The server's side of one Stream call, played by the test: every batch the
/// client writes is recorded and handed to `answer`, which returns the
/// results to queue for the client's reads (none, one, or several, in any
/// order). Read blocks until a result is queued or the call ends (the client
/// half-closed, a write failed, or EndAfterWrite's write was answered), and
/// returns false once the call has ended and every queued result is read.
/// Finish returns the final status (OK unless set).
class ScriptedStream {
 public:
  using Answer =
      std::function<std::vector<v1::FrameResult>(const v1::FrameBatch&)>;

  /// Answers each batch with one result carrying its seq.
  static std::vector<v1::FrameResult> Echo(const v1::FrameBatch& batch) {
    v1::FrameResult result;
    result.set_seq(batch.seq());
    return {result};
  }

  explicit ScriptedStream(Answer answer = Echo) : answer_(std::move(answer)) {}

  /// The server ends the call right after the n-th write (0-based) is
  /// answered: what is queued is still read, then Read returns false.
  void EndAfterWrite(size_t n) {
    std::lock_guard<std::mutex> lock(mu_);
    end_after_write_ = n;
  }
  /// What Finish returns.
  void SetFinalStatus(grpc::Status status) {
    std::lock_guard<std::mutex> lock(mu_);
    status_ = std::move(status);
  }
  /// Write fails (the call has ended on the server's side) from the n-th
  /// write on (0-based).
  void FailWritesFrom(size_t n) {
    std::lock_guard<std::mutex> lock(mu_);
    fail_writes_from_ = n;
  }

  /// The mock stream a MockServiceStub's Stream returns (each call a new
  /// one over this script, which must outlive it).
  std::unique_ptr<FrameStream> Open() {
    auto stream = std::make_unique<
        ::testing::NiceMock<grpc::testing::MockClientReaderWriter<
            v1::FrameBatch, v1::FrameResult>>>();
    using ::testing::_;
    using ::testing::Invoke;
    ON_CALL(*stream, Write(_, _))
        .WillByDefault(Invoke([this](const v1::FrameBatch& b,
                                     grpc::WriteOptions) { return Write(b); }));
    ON_CALL(*stream, Read(_)).WillByDefault(Invoke([this](v1::FrameResult* r) {
      return Read(r);
    }));
    ON_CALL(*stream, WritesDone()).WillByDefault(Invoke([this] {
      return WritesDone();
    }));
    ON_CALL(*stream, Finish()).WillByDefault(Invoke([this] {
      std::lock_guard<std::mutex> lock(mu_);
      ++finishes_;
      return status_;
    }));
    return stream;
  }

  /// The batches written so far.
  std::vector<v1::FrameBatch> written() const {
    std::lock_guard<std::mutex> lock(mu_);
    return written_;
  }
  bool writes_done() const {
    std::lock_guard<std::mutex> lock(mu_);
    return writes_done_;
  }
  int finishes() const {
    std::lock_guard<std::mutex> lock(mu_);
    return finishes_;
  }

 private:
  bool Write(const v1::FrameBatch& batch) {
    std::lock_guard<std::mutex> lock(mu_);
    if (fail_writes_from_ && written_.size() >= *fail_writes_from_) {
      ended_ = true;
      cv_.notify_all();
      return false;
    }
    written_.push_back(batch);
    for (v1::FrameResult& r : answer_(batch)) queued_.push_back(std::move(r));
    if (end_after_write_ && written_.size() > *end_after_write_) ended_ = true;
    cv_.notify_all();
    return true;
  }
  bool Read(v1::FrameResult* result) {
    std::unique_lock<std::mutex> lock(mu_);
    // Bounded, so that a failed test (whose session cancels a context this
    // script never sees) cannot hang in the session's reader; no passing
    // test waits on it.
    cv_.wait_for(lock, std::chrono::seconds(60),
                 [&] { return !queued_.empty() || Ended(); });
    if (queued_.empty()) return false;
    *result = std::move(queued_.front());
    queued_.pop_front();
    return true;
  }
  bool WritesDone() {
    std::lock_guard<std::mutex> lock(mu_);
    writes_done_ = true;
    cv_.notify_all();
    return true;
  }
  // Nothing more will be queued, or the call ended (caller holds mu_).
  bool Ended() const { return ended_ || writes_done_; }

  const Answer answer_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<v1::FrameBatch> written_;
  std::deque<v1::FrameResult> queued_;
  std::optional<size_t> fail_writes_from_;
  std::optional<size_t> end_after_write_;
  bool writes_done_ = false;
  bool ended_ = false;
  int finishes_ = 0;
  grpc::Status status_ = grpc::Status::OK;
};

}  // namespace jointlimits::client::testing

#endif  // JOINTLIMITS_CLIENT_TESTS_MOCK_SERVICE_STUB_H_
