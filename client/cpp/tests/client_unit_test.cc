// jointlimits::client::Client over a GMock ServiceStub, no server process:
// what a real server cannot be made to do on demand (a transport that fails
// mid-call, a stream answered twice, out of order or cut short, a health
// status the enum lacks), and what every call puts on its context (deadline,
// bearer token). client_test.cc and stream_test.cc run the same client
// against a real server.
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "grpcpp/test/client_context_test_peer.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "mock_service_stub.h"

namespace jointlimits::client {
namespace {

namespace health = ::grpc::health::v1;
using ::testing::HasSubstr;
using ::testing::Invoke;
using testing::MockServiceStub;
using ::testing::Return;
using testing::ScriptedStream;
using ::testing::StrictMock;

constexpr char kToken[] = "t0ken-never-in-messages";

grpc::Status ConnectionReset() {
  return {grpc::StatusCode::UNAVAILABLE, "connection reset by peer"};
}

v1::FrameBatch Batch(uint64_t seq) {
  const std::vector<float> identity = {0, 0, 0, 1};
  return MakeBatch("elbow", 1, identity, {}, seq);
}

// The token the context carries, "" when none.
std::string Authorization(grpc::ClientContext& context) {
  grpc::testing::ClientContextTestPeer peer(&context);
  auto metadata = peer.GetSendInitialMetadata();
  auto it = metadata.find("authorization");
  return it == metadata.end() ? "" : it->second;
}

class ClientStubTest : public ::testing::Test {
 protected:
  std::unique_ptr<Client> MakeClient(ClientOptions options = {}) {
    return std::make_unique<Client>(stub_, std::move(options));
  }
  // The next Stream call plays `script`.
  void ExpectStream(ScriptedStream& script) {
    EXPECT_CALL(*stub_, Stream).WillOnce(Invoke([&](grpc::ClientContext&) {
      return script.Open();
    }));
  }
  // A session (of a fresh Client) whose call plays `script`.
  std::unique_ptr<StreamSession> OpenOn(ScriptedStream& script) {
    ExpectStream(script);
    auto session = MakeClient()->OpenStream();
    EXPECT_TRUE(session.ok()) << session.status();
    return session.ok() ? *std::move(session) : nullptr;
  }
  std::shared_ptr<StrictMock<MockServiceStub>> stub_ =
      std::make_shared<StrictMock<MockServiceStub>>();
};

// A failed transport keeps its code, and the message names the method.
TEST_F(ClientStubTest, TransportErrorsKeepTheirCodeAndNameTheMethod) {
  EXPECT_CALL(*stub_, PutLimitSet).WillOnce(Return(ConnectionReset()));
  EXPECT_CALL(*stub_, GetLimitSet).WillOnce(Return(ConnectionReset()));
  EXPECT_CALL(*stub_, ListLimitSets).WillOnce(Return(ConnectionReset()));
  EXPECT_CALL(*stub_, DeleteLimitSet).WillOnce(Return(ConnectionReset()));
  EXPECT_CALL(*stub_, Evaluate).WillOnce(Return(ConnectionReset()));
  EXPECT_CALL(*stub_, Check).WillOnce(Return(ConnectionReset()));
  auto client = MakeClient();

  const std::vector<std::pair<std::string, absl::Status>> got = {
      {"PutLimitSet", client->Put(v1::LimitSet()).status()},
      {"GetLimitSet", client->Get("elbow").status()},
      {"ListLimitSets", client->List().status()},
      {"DeleteLimitSet", client->Delete("elbow").status()},
      {"Evaluate", client->Evaluate(Batch(1)).status()},
      {"Health.Check", client->Health().status()},
  };
  for (const auto& [method, status] : got) {
    EXPECT_EQ(status.code(), absl::StatusCode::kUnavailable) << method;
    EXPECT_EQ(status.message(), method + ": connection reset by peer");
  }
}

// Every unary call carries the options' deadline and the bearer token; an
// error the server answers never repeats the token.
TEST_F(ClientStubTest, UnaryCallsCarryTheDeadlineAndTheToken) {
  const auto check_context = [](grpc::ClientContext& context) {
    EXPECT_EQ(Authorization(context), std::string("Bearer ") + kToken);
    const auto left = context.deadline() - std::chrono::system_clock::now();
    EXPECT_GT(left, std::chrono::seconds(0));
    EXPECT_LE(left, std::chrono::seconds(7));
  };
  EXPECT_CALL(*stub_, GetLimitSet)
      .WillOnce(
          Invoke([&](grpc::ClientContext& context,
                     const v1::GetLimitSetRequest& request, v1::LimitSet*) {
            check_context(context);
            EXPECT_EQ(request.name(), "elbow");
            return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                                "the token may not read");
          }));
  EXPECT_CALL(*stub_, Evaluate)
      .WillOnce(
          Invoke([&](grpc::ClientContext& context,
                     const v1::FrameBatch& request, v1::FrameResult* response) {
            check_context(context);
            response->set_seq(request.seq());
            response->set_status("\x01");
            return grpc::Status::OK;
          }));
  auto client = MakeClient({.timeout = absl::Seconds(7), .token = kToken});

  absl::Status denied = client->Get("elbow").status();
  EXPECT_EQ(denied.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_FALSE(absl::StrContains(denied.message(), kToken)) << denied;
  auto result = client->Evaluate(Batch(5));
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->seq(), 5U);
  EXPECT_EQ(result->status(), "\x01");
}

// timeout = InfiniteDuration: no deadline; no token: no authorization.
TEST_F(ClientStubTest, NoDeadlineAndNoTokenWhenNoneIsSet) {
  EXPECT_CALL(*stub_, ListLimitSets)
      .WillOnce(Invoke([](grpc::ClientContext& context,
                          const v1::ListLimitSetsRequest&,
                          v1::ListLimitSetsResponse* response) {
        EXPECT_EQ(context.deadline(),
                  std::chrono::system_clock::time_point::max());
        EXPECT_EQ(Authorization(context), "");
        response->add_limit_sets()->set_name("a");
        response->add_limit_sets()->set_name("b");
        return grpc::Status::OK;
      }));
  auto client = MakeClient({.timeout = absl::InfiniteDuration()});
  auto sets = client->List();
  ASSERT_TRUE(sets.ok()) << sets.status();
  ASSERT_EQ(sets->size(), 2U);
  EXPECT_EQ((*sets)[1].name(), "b");
}

// Every status a health service may answer, one the enum lacks included.
TEST_F(ClientStubTest, HealthMapsEveryServingStatus) {
  const std::vector<std::pair<int, ServingStatus>> cases = {
      {health::HealthCheckResponse::SERVING, ServingStatus::kServing},
      {health::HealthCheckResponse::NOT_SERVING, ServingStatus::kNotServing},
      {health::HealthCheckResponse::SERVICE_UNKNOWN,
       ServingStatus::kServiceUnknown},
      {health::HealthCheckResponse::UNKNOWN, ServingStatus::kUnknown},
      {42, ServingStatus::kUnknown},
  };
  for (const auto& [answer, want] : cases) {
    EXPECT_CALL(*stub_, Check)
        .WillOnce(Invoke([answer = answer](
                             grpc::ClientContext&,
                             const health::HealthCheckRequest& request,
                             health::HealthCheckResponse* response) {
          EXPECT_EQ(request.service(), "jointlimits.v1.Constraints");
          response->set_status(
              static_cast<health::HealthCheckResponse::ServingStatus>(answer));
          return grpc::Status::OK;
        }));
    auto got = MakeClient()->Health("jointlimits.v1.Constraints");
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_EQ(*got, want) << "answer " << answer;
  }
}

TEST_F(ClientStubTest, WaitForConnectedAsksTheTransportWithTheDeadline) {
  EXPECT_CALL(*stub_, WaitForConnected)
      .WillOnce(Invoke([](std::chrono::system_clock::time_point deadline) {
        const auto left = deadline - std::chrono::system_clock::now();
        EXPECT_GT(left, std::chrono::seconds(0));
        EXPECT_LE(left, std::chrono::seconds(3));
        return false;
      }));
  EXPECT_FALSE(MakeClient()->WaitForConnected(absl::Seconds(3)));
}

TEST_F(ClientStubTest, AStreamThatCannotStartIsInternal) {
  EXPECT_CALL(*stub_, Stream).WillOnce(Return(nullptr));
  auto session = MakeClient()->OpenStream();
  EXPECT_EQ(session.status().code(), absl::StatusCode::kInternal);
  EXPECT_THAT(session.status().message(), HasSubstr("could not start"));
}

// The stream's context carries the stream's own deadline and the token.
TEST_F(ClientStubTest, StreamCarriesItsDeadlineAndTheToken) {
  ScriptedStream script;
  EXPECT_CALL(*stub_, Stream).WillOnce(Invoke([&](grpc::ClientContext& c) {
    EXPECT_EQ(Authorization(c), std::string("Bearer ") + kToken);
    const auto left = c.deadline() - std::chrono::system_clock::now();
    EXPECT_GT(left, std::chrono::seconds(0));
    EXPECT_LE(left, std::chrono::seconds(11));
    return script.Open();
  }));
  auto client = MakeClient({.token = kToken});
  auto session = client->OpenStream({.timeout = absl::Seconds(11)});
  ASSERT_TRUE(session.ok()) << session.status();
  ASSERT_TRUE((*session)->Send(Batch(0)).ok());
  auto result = (*session)->Next();
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->seq(), 1U);
  EXPECT_TRUE((*session)->Finish().ok());
  EXPECT_TRUE(script.writes_done());
  EXPECT_EQ(script.finishes(), 1);
}

// The transport fails after the first batch was answered: the failed Send
// returns the call's status, the answered batch is still handed back, then
// Next returns that status too.
TEST_F(ClientStubTest, StreamTransportFailureMidCall) {
  ScriptedStream script;
  script.FailWritesFrom(1);
  script.SetFinalStatus(ConnectionReset());
  auto session = OpenOn(script);
  ASSERT_NE(session, nullptr);
  StreamSession& s = *session;
  ASSERT_TRUE(s.Send(Batch(0)).ok());
  absl::Status failed = s.Send(Batch(0)).status();
  EXPECT_EQ(failed.code(), absl::StatusCode::kUnavailable) << failed;
  EXPECT_EQ(failed.message(), "Stream: connection reset by peer");
  auto first = s.Next();
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->seq(), 1U);
  EXPECT_EQ(s.Next().status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(script.written().size(), 1U);
  EXPECT_EQ(script.finishes(), 1);
}

// The same through EvaluateStream: the third batch's write fails, and the
// call returns the transport's status.
TEST_F(ClientStubTest, EvaluateStreamReturnsTheTransportFailure) {
  ScriptedStream script;
  script.FailWritesFrom(2);
  script.SetFinalStatus(ConnectionReset());
  ExpectStream(script);
  const std::vector<v1::FrameBatch> batches = {Batch(1), Batch(2), Batch(3),
                                               Batch(4)};
  absl::Status status = MakeClient()->EvaluateStream(
      batches, [](const v1::FrameResult&) { return absl::OkStatus(); },
      {.window = 8});
  EXPECT_EQ(status.code(), absl::StatusCode::kUnavailable) << status;
  EXPECT_EQ(status.message(), "Stream: connection reset by peer");
  EXPECT_EQ(script.finishes(), 1);
  EXPECT_EQ(script.written().size(), 2U);
}

TEST_F(ClientStubTest, StreamResultsOutOfOrderAreInternal) {
  ScriptedStream script([](const v1::FrameBatch& batch) {
    std::vector<v1::FrameResult> results;
    if (batch.seq() == 2) {  // both answers, the second batch's first
      results.resize(2);
      results[0].set_seq(2);
      results[1].set_seq(1);
    }
    return results;
  });
  auto session = OpenOn(script);
  ASSERT_NE(session, nullptr);
  ASSERT_TRUE(session->Send(Batch(1)).ok());
  ASSERT_TRUE(session->Send(Batch(2)).ok());
  absl::Status status = session->Finish();
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal) << status;
  EXPECT_EQ(status.message(),
            "Stream: results out of order: got seq 2, expected 1");
}

TEST_F(ClientStubTest, AStreamBatchAnsweredTwiceIsInternal) {
  ScriptedStream script([](const v1::FrameBatch& batch) {
    std::vector<v1::FrameResult> results(2);
    results[0].set_seq(batch.seq());
    results[1].set_seq(batch.seq());
    return results;
  });
  auto session = OpenOn(script);
  ASSERT_NE(session, nullptr);
  ASSERT_TRUE(session->Send(Batch(7)).ok());
  absl::Status status = session->Finish();
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal) << status;
  EXPECT_EQ(status.message(),
            "Stream: result for seq 7 with no batch outstanding");
}

// The server ends the call with OK while a batch is unanswered.
TEST_F(ClientStubTest, AStreamEndedWithBatchesUnansweredIsInternal) {
  ScriptedStream script(
      [](const v1::FrameBatch&) { return std::vector<v1::FrameResult>(); });
  script.EndAfterWrite(0);
  auto session = OpenOn(script);
  ASSERT_NE(session, nullptr);
  ASSERT_TRUE(session->Send(Batch(3)).ok());
  absl::Status status = session->Next().status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal) << status;
  EXPECT_EQ(status.message(),
            "Stream: the server ended the stream with 1 batches unanswered "
            "(first seq 3)");
}

}  // namespace
}  // namespace jointlimits::client
