// The speed rule on real motion, through a real server: each clip of
// data/mocap/ streamed at its own frame times against limits fitted (with
// speed limits, the default options) to the other clips of the same subject.
// Measures the false alarms; a synthetic teleport (one joint jumps 90
// degrees within one frame) must be flagged in every case; a lag spike (100
// frames missing) must raise none.
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/fit/fit.h"
#include "jointlimits/motion/bvh.h"
#include "jointlimits/motion/quat.h"
#include "test_server.h"
#include "wire/convert.h"

namespace jointlimits::client {
namespace {

using testing::SourceDir;
using testing::TestServer;

constexpr size_t kBatchFrames = 8;  // as a game server might send them

struct HeldOut {
  std::string clip_name;  // e.g. "006_02"
  motion::BvhClip clip;
  std::string set_name;
  std::vector<std::string> joints;
  std::vector<double> max_speed;  // per joint, deg/s
  std::vector<float> rotations;   // frames x joints x 4
  std::vector<int64_t> times;     // per frame, us
};

class SpeedMotionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto server = TestServer::Start();
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
    auto c = Client::Connect({.address = server_->address()});
    ASSERT_TRUE(c.ok()) << c.status();
    client_ = c->release();
    held_ = new std::vector<HeldOut>();
    const std::vector<std::vector<std::string>> subjects = {
        {"002_01", "002_02", "002_03"}, {"006_01", "006_02", "006_03"}};
    for (const auto& clips : subjects) {
      std::vector<motion::BvhClip> loaded;
      for (const std::string& name : clips) {
        auto clip = motion::ReadBvhFile(
            absl::StrCat(SourceDir(), "/data/mocap/", name, ".bvh"));
        ASSERT_TRUE(clip.ok()) << clip.status();
        loaded.push_back(*std::move(clip));
      }
      for (size_t k = 0; k < clips.size(); ++k) {
        std::vector<motion::BvhClip> train;
        for (size_t i = 0; i < clips.size(); ++i) {
          if (i != k) train.push_back(loaded[i]);
        }
        fit::FitOptions options;
        options.name = "speed.heldout." + clips[k];
        options.speed = true;
        auto fitted = fit::FitLimitSet(train, options);
        ASSERT_TRUE(fitted.ok()) << fitted.status();
        auto put = client_->Put(wire::FromLimitSetSpec(fitted->limit_set));
        ASSERT_TRUE(put.ok()) << put.status();
        HeldOut h;
        h.clip_name = clips[k];
        h.clip = loaded[k];
        h.set_name = options.name;
        for (const JointLimitSpec& j : fitted->limit_set.joints) {
          h.joints.push_back(j.joint);
          h.max_speed.push_back(j.max_speed_deg_s);
        }
        std::vector<std::string> absent;
        h.rotations = motion::RotationsForJoints(h.clip, h.joints, &absent);
        ASSERT_TRUE(absent.empty()) << h.clip_name << " lacks " << absent[0];
        for (size_t f = 0; f < h.clip.frame_count; ++f) {
          h.times.push_back(std::llround(f * h.clip.frame_time_s * 1e6));
        }
        held_->push_back(std::move(h));
      }
    }
  }
  static void TearDownTestSuite() {
    delete held_;
    delete client_;
    delete server_;
    held_ = nullptr;
    client_ = nullptr;
    server_ = nullptr;
  }

  /// Streams `frames` (indices into h's frames, in order) of h as `subject`
  /// in batches of kBatchFrames; returns the status bytes, frames x joints.
  static std::vector<uint8_t> StreamFrames(const HeldOut& h,
                                           const std::vector<size_t>& frames,
                                           const std::vector<float>& rotations,
                                           const std::string& subject) {
    const size_t J = h.joints.size();
    std::vector<uint8_t> status;
    auto session = client_->OpenStream();
    EXPECT_TRUE(session.ok()) << session.status();
    if (!session.ok()) return status;
    for (size_t b = 0; b < frames.size(); b += kBatchFrames) {
      const size_t n = std::min(kBatchFrames, frames.size() - b);
      std::vector<float> rot;
      std::vector<int64_t> times;
      for (size_t i = b; i < b + n; ++i) {
        const float* q = rotations.data() + 4 * J * frames[i];
        rot.insert(rot.end(), q, q + 4 * J);
        times.push_back(h.times[frames[i]]);
      }
      v1::FrameBatch batch = MakeBatch(
          h.set_name, static_cast<uint32_t>(n), rot,
          {.report_excess = true, .subject = subject, .frame_time_us = times});
      EXPECT_TRUE((*session)->Send(std::move(batch)).ok());
      auto r = (*session)->Next();
      EXPECT_TRUE(r.ok()) << r.status();
      if (!r.ok()) return status;
      EXPECT_TRUE(BatchStatus(*r).ok()) << BatchStatus(*r);
      status.insert(status.end(), r->status().begin(), r->status().end());
    }
    EXPECT_TRUE((*session)->Finish().ok());
    return status;
  }

  static std::vector<size_t> AllFrames(const HeldOut& h) {
    std::vector<size_t> f(h.clip.frame_count);
    for (size_t i = 0; i < f.size(); ++i) f[i] = i;
    return f;
  }

  /// q turned 90 degrees about a fixed, tilted axis in its own frame.
  static void Teleport(float* q) {
    const glm::dquat in =
        motion::FromXyzw(std::array<double, 4>{q[0], q[1], q[2], q[3]});
    const glm::dquat jump =
        glm::angleAxis(glm::radians(90.0), glm::normalize(glm::dvec3(1, 2, 3)));
    const std::array<double, 4> out = motion::ToXyzw(in * jump);
    for (int k = 0; k < 4; ++k) q[k] = static_cast<float>(out[k]);
  }

  static TestServer* server_;
  static Client* client_;
  static std::vector<HeldOut>* held_;
};
TestServer* SpeedMotionTest::server_ = nullptr;
Client* SpeedMotionTest::client_ = nullptr;
std::vector<HeldOut>* SpeedMotionTest::held_ = nullptr;

TEST_F(SpeedMotionTest, HeldOutClipsRaiseFewFalseAlarms) {
  ASSERT_EQ(held_->size(), 6u);
  size_t verdicts = 0, alarms = 0, frames = 0, alarm_frames = 0;
  for (const HeldOut& h : *held_) {
    const size_t J = h.joints.size();
    const std::vector<uint8_t> st =
        StreamFrames(h, AllFrames(h), h.rotations, "clip-" + h.clip_name);
    ASSERT_EQ(st.size(), h.clip.frame_count * J);
    size_t clip_alarms = 0, clip_frames = 0;
    for (size_t f = 0; f < h.clip.frame_count; ++f) {
      size_t here = 0;
      for (size_t j = 0; j < J; ++j) here += (st[f * J + j] & kTooFast) != 0;
      if (f == 0) {
        EXPECT_EQ(here, 0u) << "a first frame has no verdict";
        continue;
      }
      verdicts += J;
      clip_alarms += here;
      clip_frames += here > 0;
      ++frames;
    }
    alarms += clip_alarms;
    alarm_frames += clip_frames;
    std::printf(
        "speed false alarms, %s (%zu joints, %zu frames, limits fitted to "
        "the other clips of its subject): %zu joint-frames (%.3f %%), %zu "
        "frames with one (%.2f %%)\n",
        h.clip_name.c_str(), J, h.clip.frame_count, clip_alarms,
        100.0 * clip_alarms / ((h.clip.frame_count - 1) * J), clip_frames,
        100.0 * clip_frames / (h.clip.frame_count - 1));
  }
  const double joint_rate = static_cast<double>(alarms) / verdicts;
  const double frame_rate = static_cast<double>(alarm_frames) / frames;
  std::printf(
      "speed false alarms, all six clips: %zu of %zu joint-frames (%.3f %%), "
      "%zu of %zu frames with one (%.2f %%)\n",
      alarms, verdicts, 100.0 * joint_rate, alarm_frames, frames,
      100.0 * frame_rate);
  EXPECT_LT(joint_rate, 0.003);
  EXPECT_LT(frame_rate, 0.05);
}

TEST_F(SpeedMotionTest, ATeleportIsFlaggedInEveryCase) {
  // Every joint of every clip, at a quarter, a half and three quarters of
  // the clip: through Evaluate, the frame before and the frame with the jump.
  size_t cases = 0, flagged = 0;
  for (const HeldOut& h : *held_) {
    const size_t J = h.joints.size(), F = h.clip.frame_count;
    for (size_t t : {F / 4, F / 2, 3 * F / 4}) {
      for (size_t j = 0; j < J; ++j) {
        std::vector<float> rot(h.rotations.begin() + 4 * J * (t - 1),
                               h.rotations.begin() + 4 * J * (t + 1));
        Teleport(rot.data() + 4 * (J + j));
        const int64_t times[2] = {h.times[t - 1], h.times[t]};
        auto r = client_->Evaluate(h.set_name, 2, rot,
                                   {.report_excess = true,
                                    .subject = "teleport",
                                    .frame_time_us = times});
        ASSERT_TRUE(r.ok()) << r.status();
        ++cases;
        const bool fast = (r->status()[J + j] & kTooFast) != 0;
        flagged += fast;
        EXPECT_TRUE(fast) << h.clip_name << " frame " << t << " joint "
                          << h.joints[j] << " (limit " << h.max_speed[j]
                          << " deg/s)";
        if (fast) {
          EXPECT_GT(r->speed_excess_deg_s(J + j), 0.0f);
        }
      }
    }
  }
  // And in a stream: every 10th frame one joint (in turn) jumps for one
  // frame; the jump and the return are both too fast.
  size_t stream_cases = 0;
  for (const HeldOut& h : *held_) {
    const size_t J = h.joints.size(), F = h.clip.frame_count;
    std::vector<float> rot = h.rotations;
    std::vector<std::pair<size_t, size_t>> jumps;
    for (size_t t = 5; t + 1 < F; t += 10) {
      const size_t j = (t / 10) % J;
      Teleport(rot.data() + 4 * (J * t + j));
      jumps.push_back({t, j});
    }
    const std::vector<uint8_t> st =
        StreamFrames(h, AllFrames(h), rot, "teleports-" + h.clip_name);
    ASSERT_EQ(st.size(), F * J);
    for (auto [t, j] : jumps) {
      ++stream_cases;
      EXPECT_TRUE(st[J * t + j] & kTooFast)
          << h.clip_name << " frame " << t << " " << h.joints[j];
      EXPECT_TRUE(st[J * (t + 1) + j] & kTooFast)
          << h.clip_name << " frame " << t + 1 << " " << h.joints[j];
    }
  }
  std::printf(
      "speed teleports (90 deg within one frame) flagged: %zu of %zu "
      "(Evaluate, every joint of every clip at 3 frames), and %zu jumps in "
      "streams\n",
      flagged, cases, stream_cases);
}

TEST_F(SpeedMotionTest, ALagSpikeRaisesNone) {
  // 100 frames missing from the middle of each clip long enough (all but
  // 002_03, 86 frames): the frame after the gap has no verdict, and every
  // other frame is judged as in the whole stream.
  size_t spikes = 0;
  for (const HeldOut& h : *held_) {
    const size_t J = h.joints.size(), F = h.clip.frame_count;
    if (F < 140) continue;
    const size_t gap_start = (F - 100) / 2, gap_end = gap_start + 100;
    const std::vector<size_t> all = AllFrames(h);
    std::vector<size_t> kept;
    for (size_t f : all) {
      if (f < gap_start || f >= gap_end) kept.push_back(f);
    }
    const std::vector<uint8_t> whole =
        StreamFrames(h, all, h.rotations, "whole-" + h.clip_name);
    const std::vector<uint8_t> lagged =
        StreamFrames(h, kept, h.rotations, "lag-" + h.clip_name);
    ASSERT_EQ(lagged.size(), kept.size() * J);
    ++spikes;
    for (size_t i = 0; i < kept.size(); ++i) {
      const size_t f = kept[i];
      for (size_t j = 0; j < J; ++j) {
        const uint8_t got = lagged[i * J + j];
        if (f == gap_end) {
          EXPECT_FALSE(got & kTooFast)
              << h.clip_name << ": the frame after the lag spike, "
              << h.joints[j];
        } else {
          EXPECT_EQ(got, whole[f * J + j]) << h.clip_name << " frame " << f;
        }
      }
    }
  }
  EXPECT_EQ(spikes, 5u);
  std::printf("speed lag spikes (100 frames missing): %zu clips, no alarm\n",
              spikes);
}

// The CLI: `fit --speed` writes the limits and their report; `check --bvh`
// runs the clip at its Frame Time and reports the joints too fast, locally
// and through a server.
TEST(SpeedCliTest, FitSpeedAndCheckBvhReportSpeedPerJoint) {
  using testing::CliResult;
  using testing::ReadFile;
  using testing::RunCli;
  testing::TempDir dir;
  const std::string clip = SourceDir() + "/data/mocap/006_02.bvh";
  const std::string limits = dir.File("tight.json");
  const std::string report = dir.File("tight_report.json");
  // Speed limits at the median speed of the clip itself: many frames above.
  CliResult fit =
      RunCli({"fit", clip, "--out", limits, "--report", report, "--joints",
              "CC_Base_L_Thigh,CC_Base_R_Hand", "--speed", "--speed-coverage",
              "0.5", "--speed-margin", "0"});
  ASSERT_EQ(fit.exit_code, 0) << fit.out << fit.err;
  EXPECT_NE(fit.out.find("max_speed_deg_s"), std::string::npos) << fit.out;
  EXPECT_NE(ReadFile(limits).find("maxSpeedDegS"), std::string::npos);
  EXPECT_NE(ReadFile(report).find("\"speed\""), std::string::npos);
  EXPECT_NE(ReadFile(report).find("speed_coverage"), std::string::npos);

  CliResult local = RunCli({"check", "--limits", limits, "--bvh", clip});
  EXPECT_EQ(local.exit_code, 1) << local.out << local.err;  // too fast
  EXPECT_NE(local.out.find("frames_too_fast"), std::string::npos) << local.out;
  const size_t at = local.out.find(" too fast (at the clip's Frame Time)");
  ASSERT_NE(at, std::string::npos) << local.out;
  // About half of the 360 frame pairs of each joint are above the median.
  const size_t from = local.out.rfind(", ", at) + 2;
  const int64_t fast = std::stol(local.out.substr(from, at - from));
  EXPECT_GT(fast, 200) << local.out;
  EXPECT_LT(fast, 500) << local.out;

  auto server = TestServer::Start();
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string addr = (*server)->address();
  ASSERT_EQ(RunCli({"--addr", addr, "put", limits}).exit_code, 0);
  CliResult remote =
      RunCli({"--addr", addr, "check", "--set", "tight", "--bvh", clip});
  EXPECT_EQ(remote.exit_code, 1) << remote.out << remote.err;
  EXPECT_NE(remote.out.find(absl::StrCat(", ", fast, " too fast")),
            std::string::npos)
      << "local:\n"
      << local.out << "remote:\n"
      << remote.out;
}

}  // namespace
}  // namespace jointlimits::client
