// The conformance vectors (tests/vectors/*.json) through the C++ Client
// against a real server: each vector's limit set is Put with the client, its
// rotations evaluated with a unary Evaluate and again through a StreamSession
// (in several batches), the clamped outputs evaluated again, and everything
// the client got written into one results file that the one checker
// (tests/reference/vector_check.py) judges by the rules and tolerances of the
// vector files. This runner holds no rule and no tolerance.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "test_server.h"
#include "tests/conformance/vector_file.h"

namespace jointlimits::client {
namespace {

using conformance::Got;
using conformance::ResultsFile;
using conformance::VectorCase;
using testing::SourceDir;
using testing::TestServer;

std::string VectorDir() { return SourceDir() + "/tests/vectors"; }

// The stream's batches, concatenated back into one FrameResult.
void Append(v1::FrameResult* all, const v1::FrameResult& part) {
  all->mutable_status()->append(part.status());
  all->mutable_swing_excess_deg()->Add(part.swing_excess_deg().begin(),
                                       part.swing_excess_deg().end());
  all->mutable_twist_excess_deg()->Add(part.twist_excess_deg().begin(),
                                       part.twist_excess_deg().end());
  all->mutable_rotations()->Add(part.rotations().begin(),
                                part.rotations().end());
  all->set_violating_frames(all->violating_frames() + part.violating_frames());
  if (part.has_error()) *all->mutable_error() = part.error();
}

// The verdicts and outputs of `r` into `got`; with a clamp, the clamped
// outputs are evaluated again (what the checker holds inside the limits).
// `what` names the case in a failure.
void FillFromResult(const v1::FrameResult& r, Client& client,
                    const std::string& limit_set, uint32_t frame_count,
                    v1::Projection projection, bool clamp,
                    const std::string& what, Got& got) {
  got.status.assign(r.status().begin(), r.status().end());
  got.violating_frames = r.violating_frames();
  got.swing_excess_deg.assign(r.swing_excess_deg().begin(),
                              r.swing_excess_deg().end());
  got.twist_excess_deg.assign(r.twist_excess_deg().begin(),
                              r.twist_excess_deg().end());
  got.rotations.assign(r.rotations().begin(), r.rotations().end());
  if (!clamp || got.rotations.empty()) return;
  auto again =
      client.Evaluate(limit_set, frame_count, got.rotations,
                      {.projection = projection, .report_excess = true});
  EXPECT_TRUE(again.ok()) << what << ": re-evaluating the clamped outputs: "
                          << again.status();
  if (again.ok()) {
    got.again_swing_excess_deg.assign(again->swing_excess_deg().begin(),
                                      again->swing_excess_deg().end());
    got.again_twist_excess_deg.assign(again->twist_excess_deg().begin(),
                                      again->twist_excess_deg().end());
  }
}

// What the client got for `v` (the clamped outputs re-evaluated with it).
Got FromResult(const VectorCase& v, const v1::FrameResult& r, Client& client,
               const std::string& via) {
  Got got;
  got.via = via;
  FillFromResult(r, client, v.limit_set.name(),
                 static_cast<uint32_t>(v.frame_count), v.projection, v.clamp,
                 absl::StrCat(v.name, " via ", via), got);
  return got;
}

TEST(VectorsTest, ThroughEvaluateAndStream) {
  auto server = TestServer::Start();
  ASSERT_TRUE(server.ok()) << server.status();
  auto client = Client::Connect({.address = (*server)->address()});
  ASSERT_TRUE(client.ok());
  ResultsFile results("C++ client");
  for (const std::string& file : conformance::ListVectorFiles(VectorDir())) {
    VectorCase v;
    try {
      v = conformance::LoadVectorCase(file);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    const EvaluateOptions options{.clamp = v.clamp,
                                  .projection = v.projection,
                                  .report_excess = v.report_excess};
    auto stored = (*client)->Put(v.limit_set);
    ASSERT_TRUE(stored.ok()) << v.name << ": " << stored.status();

    auto unary = (*client)->Evaluate(v.limit_set.name(),
                                     static_cast<uint32_t>(v.frame_count),
                                     v.rotations, options);
    ASSERT_TRUE(unary.ok()) << v.name << ": " << unary.status();
    EXPECT_FALSE(unary->has_error()) << v.name << ": " << BatchStatus(*unary);
    EXPECT_EQ(unary->limit_set_version(), stored->version());
    results.Add(v, FromResult(v, *unary, **client, "Evaluate"));

    // Stream: batches of up to 7 frames, a window of 3.
    const size_t per_batch = 7, floats_per_frame = v.joint_count * 4;
    std::vector<v1::FrameBatch> batches;
    for (size_t first = 0; first < v.frame_count; first += per_batch) {
      const size_t count = std::min(per_batch, v.frame_count - first);
      batches.push_back(MakeBatch(
          v.limit_set.name(), static_cast<uint32_t>(count),
          std::span<const float>(v.rotations.data() + first * floats_per_frame,
                                 count * floats_per_frame),
          options));
    }
    v1::FrameResult streamed;
    uint64_t want_seq = 1;
    absl::Status status = (*client)->EvaluateStream(
        batches,
        [&](const v1::FrameResult& r) {
          EXPECT_EQ(r.seq(), want_seq++);
          EXPECT_EQ(r.limit_set_version(), stored->version());
          Append(&streamed, r);
          return absl::OkStatus();
        },
        {.window = 3});
    ASSERT_TRUE(status.ok()) << v.name << ": " << status;
    EXPECT_EQ(want_seq, batches.size() + 1);
    EXPECT_FALSE(streamed.has_error())
        << v.name << ": " << BatchStatus(streamed);
    results.Add(v, FromResult(v, streamed, **client, "Stream"));

    ASSERT_TRUE((*client)->Delete(v.limit_set.name()).ok());
  }
  tests::TempDir dir;
  const std::string path = dir.File("results.json");
  results.Write(path);
  const conformance::CheckOutcome outcome =
      conformance::RunChecker(path, VectorDir());
  EXPECT_EQ(outcome.exit_code, 0) << outcome.output;
}

// A stream case's batch result as the checker wants it (the clamped
// outputs re-evaluated, without timestamps).
Got FromBatchResult(const conformance::StreamCase& c, size_t b,
                    const v1::FrameResult& r, Client& client,
                    const std::string& via) {
  const v1::FrameBatch& batch = c.batches[b];
  Got got;
  got.seq = batch.seq();
  if (r.has_error() && r.error().code() != 0) {
    got.rejected = true;
    got.error_code = r.error().code();
    got.error_message = r.error().message();
    return got;
  }
  FillFromResult(r, client, batch.limit_set(), batch.frame_count(),
                 batch.projection(), batch.clamp(),
                 absl::StrCat(c.name, " batch ", batch.seq(), " via ", via),
                 got);
  got.speed_excess_deg_s.assign(r.speed_excess_deg_s().begin(),
                                r.speed_excess_deg_s().end());
  return got;
}

// The stream cases (tests/vectors/streams/: subjects, timestamps, the speed
// rule): each on a server of its own started with the case's flags, every
// batch on one StreamSession (one at a time: the speed rule's histories
// depend on the order), and the batches that say so alone through Evaluate.
TEST(VectorsTest, StreamCases) {
  const auto files = conformance::ListVectorFiles(VectorDir() + "/streams");
  ASSERT_GE(files.size(), 5u) << VectorDir() << "/streams";
  ResultsFile results("C++ client");
  for (const std::string& file : files) {
    conformance::StreamCase c;
    try {
      c = conformance::LoadStreamCase(file);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    auto server = TestServer::Start(false, c.server_args);
    ASSERT_TRUE(server.ok()) << c.name << ": " << server.status();
    auto client = Client::Connect({.address = (*server)->address()});
    ASSERT_TRUE(client.ok());
    for (const v1::LimitSet& set : c.limit_sets) {
      auto stored = (*client)->Put(set);
      ASSERT_TRUE(stored.ok()) << c.name << ": " << stored.status();
    }
    auto session = (*client)->OpenStream({.window = 1});
    ASSERT_TRUE(session.ok()) << session.status();
    std::vector<Got> streamed, unary;
    for (size_t b = 0; b < c.batches.size(); ++b) {
      auto seq = (*session)->Send(c.batches[b]);
      ASSERT_TRUE(seq.ok()) << c.name << ": " << seq.status();
      auto r = (*session)->Next();
      ASSERT_TRUE(r.ok()) << c.name << ": " << r.status();
      EXPECT_EQ(r->seq(), c.batches[b].seq());
      streamed.push_back(FromBatchResult(c, b, *r, **client, "Stream"));
    }
    EXPECT_TRUE((*session)->Finish().ok());
    for (size_t b = 0; b < c.batches.size(); ++b) {
      if (!c.unary_same[b]) continue;
      auto r = (*client)->Evaluate(c.batches[b]);
      ASSERT_TRUE(r.ok()) << c.name << ": " << r.status();
      unary.push_back(FromBatchResult(c, b, *r, **client, "Evaluate"));
    }
    results.AddStream(c, "Stream", streamed);
    results.AddStream(c, "Evaluate", unary);
  }
  tests::TempDir dir;
  const std::string path = dir.File("stream_results.json");
  results.Write(path);
  const conformance::CheckOutcome outcome =
      conformance::RunChecker(path, VectorDir());
  EXPECT_EQ(outcome.exit_code, 0) << outcome.output;
}

TEST(VectorFilesTest, EnoughOfThem) {
  // An empty or misplaced vector directory must not pass vacuously.
  EXPECT_GE(conformance::ListVectorFiles(VectorDir()).size(), 20u)
      << VectorDir();
}

}  // namespace
}  // namespace jointlimits::client
