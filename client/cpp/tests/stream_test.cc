// StreamSession and Client::EvaluateStream against a real server: order,
// the window, rejected batches in the middle, large batches without a
// reader on the caller's side, misuse, and a server that goes away.
#include <atomic>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "test_server.h"

namespace jointlimits::client {
namespace {

using testing::TestServer;

v1::LimitSet TwoJoints(const std::string& name) {
  auto set = ParseLimitSetJson(R"({"name": "x", "joints": [
      {"joint": "a", "ellipse": {"halfAngleXDeg": 30, "halfAngleYDeg": 50},
       "twist": {"minDeg": -20, "maxDeg": 20}},
      {"joint": "b", "polygon": {"vertices": [
          {"polarDeg": 40, "azimuthDeg": 0}, {"polarDeg": 60, "azimuthDeg": 90},
          {"polarDeg": 40, "azimuthDeg": 180}, {"polarDeg": 20, "azimuthDeg": 270}]}}]})");
  EXPECT_TRUE(set.ok()) << set.status();
  set->set_name(name);
  return *set;
}

std::vector<float> RandomRotations(size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> out(count * 4);
  for (size_t i = 0; i < count; ++i) {
    float n = 0;
    for (int k = 0; k < 4; ++k) {
      out[i * 4 + k] = normal(rng);
      n += out[i * 4 + k] * out[i * 4 + k];
    }
    n = std::sqrt(n);
    for (int k = 0; k < 4; ++k) out[i * 4 + k] /= n;
  }
  return out;
}

// The shared server, with the set "two" stored.
class StreamTest : public testing::ServerTest {
 protected:
  static void SetUpTestSuite() {
    ServerTest::SetUpTestSuite();
    ASSERT_NE(server_, nullptr);
    auto client = Client::Connect({.address = server_->address()});
    ASSERT_TRUE(client.ok());
    ASSERT_TRUE((*client)->Put(TwoJoints("two")).ok());
  }
};

// Every streamed result equals the unary Evaluate of the same batch, in
// order, with its seq.
TEST_F(StreamTest, ResultsInOrderAndEqualToUnary) {
  std::vector<v1::FrameBatch> batches;
  for (uint32_t b = 0; b < 120; ++b) {
    const uint32_t frames = 1 + (b * 7) % 23;
    auto rotations = RandomRotations(frames * 2, 100 + b);
    batches.push_back(
        MakeBatch("two", frames, rotations,
                  {.clamp = b % 2 == 0,
                   .projection = b % 3 == 0 ? v1::PROJECTION_NEAREST
                                            : v1::PROJECTION_RADIAL,
                   .report_excess = b % 4 != 1}));
  }
  for (size_t window : {1u, 4u, 32u}) {
    auto session = client_->OpenStream({.window = window});
    ASSERT_TRUE(session.ok()) << session.status();
    size_t next = 0;
    for (size_t b = 0; b < batches.size(); ++b) {
      auto seq = (*session)->Send(batches[b]);
      ASSERT_TRUE(seq.ok()) << seq.status();
      EXPECT_EQ(*seq, b + 1);  // assigned: 1, 2, ...
      // Take results now and then, not in lockstep with the sends.
      if (b % 5 == 4) {
        while ((*session)->pending() > 2) {
          auto r = (*session)->Next();
          ASSERT_TRUE(r.ok()) << r.status();
          EXPECT_EQ(r->seq(), next + 1);
          ++next;
        }
      }
    }
    ASSERT_TRUE((*session)->CloseSend().ok());
    EXPECT_EQ((*session)->Send(batches[0]).status().code(),
              absl::StatusCode::kFailedPrecondition);
    std::vector<v1::FrameResult> rest;
    while ((*session)->pending() > 0) {
      auto r = (*session)->Next();
      ASSERT_TRUE(r.ok()) << r.status();
      rest.push_back(*std::move(r));
    }
    EXPECT_EQ(next + rest.size(), batches.size());
    EXPECT_TRUE((*session)->Finish().ok());
    EXPECT_EQ((*session)->Next().status().code(),
              absl::StatusCode::kFailedPrecondition);
    // Compare the tail with unary calls.
    for (const v1::FrameResult& r : rest) {
      ASSERT_EQ(r.seq(), next + 1);
      v1::FrameBatch unary_batch = batches[next];
      auto u = client_->Evaluate(unary_batch);
      ASSERT_TRUE(u.ok()) << u.status();
      EXPECT_FALSE(r.has_error());
      EXPECT_EQ(r.status(), u->status());
      EXPECT_EQ(r.violating_frames(), u->violating_frames());
      ASSERT_EQ(r.rotations_size(), u->rotations_size());
      for (int i = 0; i < r.rotations_size(); ++i) {
        EXPECT_EQ(r.rotations(i), u->rotations(i));
      }
      ASSERT_EQ(r.swing_excess_deg_size(), u->swing_excess_deg_size());
      for (int i = 0; i < r.swing_excess_deg_size(); ++i) {
        EXPECT_EQ(r.swing_excess_deg(i), u->swing_excess_deg(i));
        EXPECT_EQ(r.twist_excess_deg(i), u->twist_excess_deg(i));
      }
      if (unary_batch.clamp()) {
        EXPECT_GT(r.rotations_size(), 0);
      }
      ++next;
    }
  }
}

// Rejected batches get a result with `error` and the stream goes on.
TEST_F(StreamTest, BadBatchesInTheMiddle) {
  auto good = RandomRotations(2 * 3, 7);
  std::vector<v1::FrameBatch> batches;
  for (int i = 0; i < 30; ++i) {
    if (i % 10 == 3) {
      batches.push_back(MakeBatch("no_such_set", 3, good));
    } else if (i % 10 == 7) {
      batches.push_back(MakeBatch("two", 4, good));  // wrong length
    } else {
      batches.push_back(MakeBatch("two", 3, good, {.report_excess = true}));
    }
    batches.back().set_seq(1000 + 10 * i);  // the caller's own seqs are kept
  }
  std::vector<v1::FrameResult> results;
  absl::Status status =
      client_->EvaluateStream(batches,
                              [&](v1::FrameResult r) {
                                results.push_back(std::move(r));
                                return absl::OkStatus();
                              },
                              {.window = 4});
  ASSERT_TRUE(status.ok()) << status;
  ASSERT_EQ(results.size(), batches.size());
  for (int i = 0; i < 30; ++i) {
    const v1::FrameResult& r = results[i];
    EXPECT_EQ(r.seq(), 1000u + 10 * i);
    absl::Status batch = BatchStatus(r);
    if (i % 10 == 3) {
      EXPECT_EQ(batch.code(), absl::StatusCode::kNotFound) << batch;
      EXPECT_TRUE(r.status().empty());
    } else if (i % 10 == 7) {
      EXPECT_EQ(batch.code(), absl::StatusCode::kInvalidArgument) << batch;
    } else {
      EXPECT_TRUE(batch.ok()) << batch;
      EXPECT_EQ(r.status().size(), 6u);
      EXPECT_EQ(r.swing_excess_deg_size(), 6);
    }
  }
}

// The caller sends everything before reading anything, with batches large
// enough to fill HTTP/2 flow-control windows: the session's reader keeps the
// server's writes flowing, so Send never deadlocks.
TEST_F(StreamTest, LargeBatchesSentBeforeAnyRead) {
  const uint32_t frames = 40000;  // 80000 rotations, 1.25 MB per batch
  auto rotations = RandomRotations(frames * 2, 99);
  v1::FrameBatch batch = MakeBatch("two", frames, rotations,
                                   {.clamp = true, .report_excess = true});
  auto session =
      client_->OpenStream({.window = 3, .timeout = absl::Seconds(120)});
  ASSERT_TRUE(session.ok());
  const int count = 12;
  for (int i = 0; i < count; ++i) {
    auto seq = (*session)->Send(batch);
    ASSERT_TRUE(seq.ok()) << seq.status();
  }
  EXPECT_EQ((*session)->pending(), static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    auto r = (*session)->Next();
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->seq(), static_cast<uint64_t>(i + 1));
    EXPECT_EQ(r->rotations_size(), static_cast<int>(frames * 2 * 4));
  }
  EXPECT_TRUE((*session)->Finish().ok());
}

// One thread sends, another receives.
TEST_F(StreamTest, SenderAndReceiverThreads) {
  auto rotations = RandomRotations(2 * 5, 3);
  auto session = client_->OpenStream({.window = 2});
  ASSERT_TRUE(session.ok());
  const int count = 200;
  std::atomic<int> received{0};
  std::thread receiver([&] {
    for (int i = 0; i < count; ++i) {
      auto r = (*session)->Next();
      // Next may run ahead of Send: retry until the batch is sent.
      while (!r.ok() &&
             r.status().code() == absl::StatusCode::kFailedPrecondition) {
        std::this_thread::yield();
        r = (*session)->Next();
      }
      ASSERT_TRUE(r.ok()) << r.status();
      EXPECT_EQ(r->seq(), static_cast<uint64_t>(i + 1));
      ++received;
    }
  });
  for (int i = 0; i < count; ++i) {
    ASSERT_TRUE((*session)->Send(MakeBatch("two", 5, rotations)).ok());
  }
  receiver.join();
  EXPECT_EQ(received.load(), count);
  EXPECT_TRUE((*session)->Finish().ok());
}

TEST_F(StreamTest, CallbackErrorStopsTheStream) {
  auto rotations = RandomRotations(2, 5);
  std::vector<v1::FrameBatch> batches(20, MakeBatch("two", 1, rotations));
  int calls = 0;
  absl::Status status = client_->EvaluateStream(
      batches,
      [&](const v1::FrameResult&) {
        ++calls;
        return calls == 5 ? absl::AbortedError("enough") : absl::OkStatus();
      },
      {.window = 2});
  EXPECT_EQ(status.code(), absl::StatusCode::kAborted);
  EXPECT_EQ(calls, 5);
}

TEST_F(StreamTest, MisuseIsReported) {
  EXPECT_EQ(client_->OpenStream({.window = 0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto session = client_->OpenStream();
  ASSERT_TRUE(session.ok());
  EXPECT_EQ((*session)->Next().status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE((*session)->Finish().ok());
  EXPECT_TRUE((*session)->Finish().ok());  // idempotent
  // A session dropped with batches in flight cancels cleanly.
  auto dropped = client_->OpenStream({.window = 4});
  ASSERT_TRUE(dropped.ok());
  auto rotations = RandomRotations(2, 1);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE((*dropped)->Send(MakeBatch("two", 1, rotations)).ok());
  }
  dropped->reset();
}

TEST_F(StreamTest, StreamDeadline) {
  // A deadline already near: the call fails with DEADLINE_EXCEEDED (or is
  // answered in time); it never hangs.
  auto session =
      client_->OpenStream({.window = 1, .timeout = absl::Milliseconds(1)});
  ASSERT_TRUE(session.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  auto rotations = RandomRotations(2, 1);
  auto seq = (*session)->Send(MakeBatch("two", 1, rotations));
  absl::Status status = seq.ok() ? (*session)->Next().status() : seq.status();
  EXPECT_EQ(status.code(), absl::StatusCode::kDeadlineExceeded) << status;
  EXPECT_EQ((*session)->Finish().code(), absl::StatusCode::kDeadlineExceeded);
}

// A server that shuts down answers what it read, then ends the stream; the
// session reports the end instead of hanging.
TEST(StreamShutdownTest, ServerShutdownEndsTheSession) {
  auto server = TestServer::Start();
  ASSERT_TRUE(server.ok()) << server.status();
  auto client = Client::Connect({.address = (*server)->address()});
  ASSERT_TRUE(client.ok());
  ASSERT_TRUE((*client)->Put(TwoJoints("two")).ok());
  auto session =
      (*client)->OpenStream({.window = 2, .timeout = absl::Seconds(60)});
  ASSERT_TRUE(session.ok());
  auto rotations = RandomRotations(2, 1);
  ASSERT_TRUE((*session)->Send(MakeBatch("two", 1, rotations)).ok());
  auto first = (*session)->Next();
  ASSERT_TRUE(first.ok()) << first.status();
  (*server)->Stop();
  absl::Status status;
  for (int i = 0; i < 50 && status.ok(); ++i) {
    auto seq = (*session)->Send(MakeBatch("two", 1, rotations));
    if (!seq.ok()) {
      status = seq.status();
      break;
    }
    auto r = (*session)->Next();
    if (!r.ok()) status = r.status();
  }
  EXPECT_FALSE(status.ok());
  EXPECT_FALSE((*session)->Finish().ok());
}

}  // namespace
}  // namespace jointlimits::client
