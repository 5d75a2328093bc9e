// The speed rule (jointlimits/core/speed.h) on every fast path: against a
// plain double-precision statement of the rule, and its properties (first
// frames, gaps, invalid inputs, clamping toward the input, histories across
// batches, in-place clamps, q and -q, non-unit inputs).
#include "jointlimits/core/speed.h"

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "test_support.h"

namespace jointlimits::testing {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

/// The angle of the rotation between two quaternions of any norm, degrees:
/// 2 acos(|<a^, b^>|), in double, the way the rule states it.
double TurnDeg(const float* a, const float* b) {
  double d = 0, na = 0, nb = 0;
  for (int i = 0; i < 4; ++i) {
    d += double{a[i]} * b[i];
    na += double{a[i]} * a[i];
    nb += double{b[i]} * b[i];
  }
  const double c = std::min(1.0, std::abs(d) / std::sqrt(na * nb));
  return 2.0 * std::acos(c) * kRadToDeg;
}

std::array<float, 4> AxisAngle(double x, double y, double z, double deg) {
  const double n = std::sqrt(x * x + y * y + z * z);
  const double h = deg / kRadToDeg / 2.0;
  return {static_cast<float>(x / n * std::sin(h)),
          static_cast<float>(y / n * std::sin(h)),
          static_cast<float>(z / n * std::sin(h)),
          static_cast<float>(std::cos(h))};
}

std::array<float, 4> Mul(const std::array<float, 4>& a,
                         const std::array<float, 4>& b) {
  const double ax = a[0], ay = a[1], az = a[2], aw = a[3];
  const double bx = b[0], by = b[1], bz = b[2], bw = b[3];
  return {static_cast<float>(aw * bx + ax * bw + ay * bz - az * by),
          static_cast<float>(aw * by + ay * bw + az * bx - ax * bz),
          static_cast<float>(aw * bz + az * bw + ax * by - ay * bx),
          static_cast<float>(aw * bw - ax * bx - ay * by - az * bz)};
}

/// A subject's history with its own storage.
struct History {
  explicit History(size_t joints) : rotations(4 * joints), status(joints) {
    view.rotations = rotations.data();
    view.status = status.data();
  }
  std::vector<float> rotations;
  std::vector<uint8_t> status;
  SpeedHistory view;
};

struct SpeedResult {
  std::vector<uint8_t> status;
  std::vector<float> speed_excess;
  std::vector<float> clamped;
  uint32_t violating = 0;
};

SpeedResult RunSpeed(const CompiledLimitSet& set, const std::vector<float>& in,
                     const std::vector<int64_t>& times, History* history,
                     bool clamp, bool excess = true,
                     int64_t max_gap_us = 250000, bool in_place = false,
                     Projection projection = Projection::kRadial) {
  const size_t J = set.joint_count();
  const size_t F = times.size();
  EXPECT_EQ(in.size(), 4 * J * F);
  SpeedResult r;
  r.status.assign(J * F, 0xEE);
  if (excess) r.speed_excess.assign(J * F, -1.0f);
  std::vector<float> input = in;
  if (clamp) r.clamped.assign(4 * J * F, 0.0f);
  SpeedInput sp;
  sp.frame_time_us = times.data();
  sp.history = &history->view;
  sp.max_gap_us = max_gap_us;
  EvalInput ei;
  ei.rotations = input.data();
  ei.frame_count = F;
  ei.projection = projection;
  ei.speed = &sp;
  EvalOutput eo;
  eo.status = r.status.data();
  eo.speed_excess_deg_s = excess ? r.speed_excess.data() : nullptr;
  eo.clamped = clamp ? (in_place ? input.data() : r.clamped.data()) : nullptr;
  r.violating = set.Evaluate(ei, eo);
  if (clamp && in_place) r.clamped = input;
  return r;
}

/// `joints` joints without pose limits, each with `max_speed` deg/s.
LimitSetSpec FreeSet(size_t joints, double max_speed) {
  LimitSetSpec spec;
  spec.name = "speed";
  for (size_t j = 0; j < joints; ++j) {
    JointLimitSpec& joint = spec.joints.emplace_back();
    joint.joint = absl::StrCat("j", j);
    joint.max_speed_deg_s = max_speed;
  }
  return spec;
}

std::vector<int64_t> Times(size_t frames, int64_t start, int64_t step) {
  std::vector<int64_t> t(frames);
  for (size_t f = 0; f < frames; ++f) {
    t[f] = start + step * static_cast<int64_t>(f);
  }
  return t;
}

void Append(std::vector<float>* v, const std::array<float, 4>& q) {
  v->insert(v->end(), q.begin(), q.end());
}

class SpeedTest : public ::testing::TestWithParam<FastPath> {
 protected:
  void SetUp() override {
    path_ = std::make_unique<ScopedFastPath>(GetParam());
  }
  void TearDown() override { path_.reset(); }
  std::unique_ptr<ScopedFastPath> path_;
};

TEST_P(SpeedTest, TeleportIsFlaggedWithItsExcessAndSlowMotionIsNot) {
  // 60 Hz (16667 us), 600 deg/s: 10 deg per frame allowed. Joint 0 turns 5
  // deg per frame, then jumps 90 deg; joint 1 stays.
  auto set = CompileOrDie(FreeSet(2, 600.0));
  std::vector<float> in;
  const std::array<float, 4> id = {0, 0, 0, 1};
  for (int f = 0; f < 4; ++f) {
    Append(&in, AxisAngle(1, 0, 0, 5.0 * f));
    Append(&in, id);
  }
  Append(&in, AxisAngle(1, 0, 0, 15.0 + 90.0));
  Append(&in, id);
  History h(2);
  SpeedResult r =
      RunSpeed(*set, in, Times(5, 1000, 16667), &h, /*clamp=*/false);
  for (int f = 0; f < 4; ++f) {
    EXPECT_EQ(r.status[2 * f], 0) << f;
    EXPECT_EQ(r.speed_excess[2 * f], 0.0f) << f;
  }
  EXPECT_EQ(r.status[8], kStatusTooFast);
  EXPECT_EQ(r.status[9], 0);
  EXPECT_NEAR(r.speed_excess[8], 90.0 / 0.016667 - 600.0, 0.5);
  EXPECT_EQ(r.speed_excess[9], 0.0f);
  // Too fast is not "outside": the pose limits are what violating counts.
  EXPECT_EQ(r.violating, 0u);
  EXPECT_TRUE(h.view.has_frame);
  EXPECT_EQ(h.view.time_us, 1000 + 4 * 16667);
}

TEST_P(SpeedTest, NoVerdictForFirstFramesGapsAndInvalidInputs) {
  auto set = CompileOrDie(FreeSet(1, 100.0));
  const float nan = std::nanf("");
  std::vector<float> in;
  Append(&in, AxisAngle(0, 1, 0, 0));    // 0: first frame
  Append(&in, AxisAngle(0, 1, 0, 90));   // 1: too fast
  Append(&in, AxisAngle(0, 1, 0, 180));  // 2: after a gap of 250001 us
  Append(&in, AxisAngle(0, 1, 0, 90));   // 3: gap exactly 250000: verdict
  Append(&in, {nan, 0, 0, 1});           // 4: invalid
  Append(&in, AxisAngle(0, 1, 0, 0));    // 5: previous invalid
  Append(&in, AxisAngle(0, 1, 0, 90));   // 6: too fast again
  Append(&in, {0, 0, 0, 0});             // 7: invalid (zero)
  const std::vector<int64_t> t = {0,      10000,  260001, 510001,
                                  520001, 530001, 540001, 550001};
  for (bool clamp : {false, true}) {
    History h(1);
    SpeedResult r = RunSpeed(*set, in, t, &h, clamp);
    const uint8_t want[] = {0,
                            kStatusTooFast,
                            0,
                            kStatusTooFast,
                            kStatusInvalidInput,
                            0,
                            kStatusTooFast,
                            kStatusInvalidInput};
    for (size_t f = 0; f < 8; ++f) {
      EXPECT_EQ(r.status[f], want[f]) << "frame " << f << " clamp " << clamp;
      if (!(want[f] & kStatusTooFast)) {
        EXPECT_EQ(r.speed_excess[f], 0.0f);
      }
    }
    EXPECT_EQ(h.view.status[0], kStatusInvalidInput);
  }
}

TEST_P(SpeedTest, ClampTurnsTowardTheInputAtTheLimitsSpeed) {
  // 120 deg/s at 100 Hz: 1.2 deg per frame. The input jumps 30 deg about a
  // tilted axis and stays: the clamped output follows, 1.2 deg a frame.
  auto set = CompileOrDie(FreeSet(1, 120.0));
  const std::array<float, 4> start = AxisAngle(0.3, -0.5, 0.8, 40.0);
  const std::array<float, 4> target = Mul(AxisAngle(1, 2, -0.5, 30.0), start);
  std::vector<float> in;
  Append(&in, start);
  for (int f = 0; f < 30; ++f) {
    // Alternate signs: q and -q are the same rotation.
    std::array<float, 4> q = target;
    if (f % 2) {
      for (float& c : q) c = -c;
    }
    Append(&in, q);
  }
  History h(1);
  SpeedResult r = RunSpeed(*set, in, Times(31, 5, 10000), &h, /*clamp=*/true);
  for (int f = 1; f <= 30; ++f) {
    const float* out = &r.clamped[4 * f];
    const float* prev = &r.clamped[4 * (f - 1)];
    const double turned = TurnDeg(prev, out);
    const double left = TurnDeg(out, target.data());
    const double expected_left = std::max(0.0, 30.0 - 1.2 * f);
    if (f < 25) {
      EXPECT_EQ(r.status[f], kStatusTooFast) << f;
      EXPECT_NEAR(turned, 1.2, 1e-4) << f;
      EXPECT_NEAR(left, expected_left, 1e-3) << f;
      // In the input's hemisphere, unit.
      double dot = 0, n = 0;
      for (int i = 0; i < 4; ++i) {
        dot += out[i] * in[4 * f + i];
        n += out[i] * out[i];
      }
      EXPECT_GT(dot, 0.0) << f;
      EXPECT_NEAR(n, 1.0, 1e-5) << f;
      EXPECT_NEAR(r.speed_excess[f], (30.0 - 1.2 * (f - 1)) / 0.01 - 120.0,
                  0.05)
          << f;
    } else if (f > 26) {
      EXPECT_EQ(r.status[f], 0) << f;
      EXPECT_LT(left, 1e-3) << f;
    }
  }
  // Without clamp the history is the input: only the jump is too fast.
  History h2(1);
  SpeedResult c = RunSpeed(*set, in, Times(31, 5, 10000), &h2, /*clamp=*/false);
  EXPECT_EQ(c.status[1], kStatusTooFast);
  for (int f = 2; f <= 30; ++f) EXPECT_EQ(c.status[f], 0) << f;
}

TEST_P(SpeedTest, ClampedTooFastRotationIsThenClampedIntoThePoseLimits) {
  LimitSetSpec spec = FreeSet(1, 300.0);
  spec.joints[0].swing = SwingEllipse{20.0, 20.0};
  spec.joints[0].twist = TwistRange{-10.0, 10.0};
  auto set = CompileOrDie(spec);
  std::vector<float> in;
  Append(&in, AxisAngle(1, 0, 0, 15.0));  // inside
  Append(&in, AxisAngle(1, 0, 0, 80.0));  // outside and too fast
  Append(&in, AxisAngle(0, 0, 1, 5.0));   // inside, 20.6 deg away: too fast
  History h(1);
  SpeedResult r = RunSpeed(*set, in, Times(3, 0, 20000), &h, /*clamp=*/true);
  // 300 deg/s x 20 ms = 6 deg: frame 1 turns to 21 deg about x, then is
  // clamped back to the 20-degree swing boundary.
  EXPECT_EQ(r.status[1], kStatusTooFast | kStatusSwingOutside);
  EXPECT_NEAR(TurnDeg(&r.clamped[4], AxisAngle(1, 0, 0, 20.0).data()), 0.0,
              1e-3);
  EXPECT_EQ(r.status[2], kStatusTooFast);
  EXPECT_NEAR(TurnDeg(&r.clamped[4], &r.clamped[8]), 6.0, 1e-3);
}

TEST_P(SpeedTest, MatchesTheDefinitionOnRandomMotion) {
  // Random walks of 7 and 37 joints, mixed limits and speeds (some 0), with
  // jumps, sign flips, non-unit and invalid inputs, uneven frame gaps and
  // gaps over the limit; the verdicts against TurnDeg on the previous
  // result, away from the threshold.
  std::mt19937_64 rng(1313);
  for (size_t joints : {7u, 37u}) {
    LimitSetSpec spec = RandomSet(rng, static_cast<int>(joints));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (JointLimitSpec& j : spec.joints) {
      j.max_speed_deg_s = u(rng) < 0.2 ? 0.0 : 100.0 + 900.0 * u(rng);
    }
    auto set = CompileOrDie(spec);
    const size_t F = 120;
    std::vector<int64_t> t(F);
    int64_t now = 1'000'000;
    for (size_t f = 0; f < F; ++f) {
      const double r = u(rng);
      now += r < 0.05  ? 300000
             : r < 0.5 ? 16667
                       : 16666 + static_cast<int64_t>(u(rng) * 9000);
      t[f] = now;
    }
    std::vector<float> in(4 * joints * F);
    std::vector<ref::Quat> cur(joints);
    for (size_t j = 0; j < joints; ++j) cur[j] = UniformQuat(rng);
    std::normal_distribution<double> step(0.0, 0.02);
    for (size_t f = 0; f < F; ++f) {
      for (size_t j = 0; j < joints; ++j) {
        if (u(rng) < 0.05) {
          cur[j] = UniformQuat(rng);  // a jump
        } else {
          std::array<double, 4> q = ref::ToXyzw(cur[j]);
          double n = 0;
          for (double& c : q) {
            c += step(rng);
            n += c * c;
          }
          for (double& c : q) c /= std::sqrt(n);
          cur[j] = ref::FromXyzw(q);
        }
        std::array<float, 4> q = ToFloat(cur[j]);
        const double r = u(rng);
        const float scale = r < 0.03 ? 3.0f : r < 0.06 ? -1.0f : 1.0f;
        for (int i = 0; i < 4; ++i) in[4 * (f * joints + j) + i] = q[i] * scale;
        if (r > 0.985) in[4 * (f * joints + j)] = std::nanf("");
      }
    }
    for (bool clamp : {false, true}) {
      History h(joints);
      SpeedResult r = RunSpeed(*set, in, t, &h, clamp);
      size_t flagged = 0, checked = 0;
      for (size_t f = 1; f < F; ++f) {
        const double dt = (t[f] - t[f - 1]) * 1e-6;
        for (size_t j = 0; j < joints; ++j) {
          const size_t i = f * joints + j;
          const size_t p = (f - 1) * joints + j;
          const uint8_t st = r.status[i];
          const bool invalid = (st | r.status[p]) & kStatusInvalidInput;
          const double limit = spec.joints[j].max_speed_deg_s;
          if (invalid || dt > 0.25 || limit == 0.0) {
            EXPECT_FALSE(st & kStatusTooFast) << f << " " << j;
            EXPECT_EQ(r.speed_excess[i], 0.0f);
            continue;
          }
          const float* prev = clamp ? &r.clamped[4 * p] : &in[4 * p];
          const double speed = TurnDeg(prev, &in[4 * i]) / dt;
          if (std::abs(speed - limit) < 1e-3 * limit) continue;
          ++checked;
          EXPECT_EQ((st & kStatusTooFast) != 0, speed > limit)
              << "frame " << f << " joint " << j << " speed " << speed;
          if (speed > limit) {
            ++flagged;
            EXPECT_NEAR(r.speed_excess[i], speed - limit, 1e-4 * speed + 0.01);
          }
        }
      }
      EXPECT_GT(checked, F * joints / 2);
      EXPECT_GT(flagged, 10u);
      // Without clamp the walk is mostly slower than its limits; with clamp
      // the history is the clamped pose, so a joint held outside its (random,
      // often tight) pose limits is too fast frame after frame.
      if (!clamp) {
        EXPECT_LT(flagged, checked / 2);
      }
    }
  }
}

/// The turn between a and b in degrees, from Lagrange's identity in double
/// (2 atan2(sqrt(w), |<a, b>|)): precise for the smallest turns, where
/// 2 acos loses digits.
double PreciseTurnDeg(const float* a, const float* b) {
  double dot = 0, w = 0;
  for (int i = 0; i < 4; ++i) {
    dot += double{a[i]} * b[i];
    for (int k = i + 1; k < 4; ++k) {
      const double det = double{a[i]} * b[k] - double{a[k]} * b[i];
      w += det * det;
    }
  }
  return 2.0 * std::atan2(std::sqrt(w), std::abs(dot)) * kRadToDeg;
}

TEST_P(SpeedTest, TurnsJustOverTheLimitAreNeverMissed) {
  // 40 joints (partial SIMD groups), each allowed from 0.001 to 170 deg per
  // frame, turning about random axes by 1 to 1.0005 times that (and now and
  // then a little less), with norms up to 0.9e-3 from unit (not
  // renormalized) and random signs: every turn over the limit, by the
  // rule's definition in double, is flagged, whatever the float32 filter's
  // rounding, and none under it.
  constexpr size_t kJ = 40, kF = 40;
  constexpr int64_t kDtUs = 10000;
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LimitSetSpec spec = FreeSet(kJ, 1.0);
  std::vector<double> allowed_deg(kJ);
  for (size_t j = 0; j < kJ; ++j) {
    allowed_deg[j] = std::pow(10.0, -3.0 + u(rng) * (3.0 + std::log10(170.0)));
    spec.joints[j].max_speed_deg_s = allowed_deg[j] / (kDtUs * 1e-6);
  }
  auto set = CompileOrDie(spec);
  std::vector<float> in;
  std::vector<std::array<double, 4>> cur(kJ);
  for (size_t j = 0; j < kJ; ++j) cur[j] = ref::ToXyzw(UniformQuat(rng));
  for (size_t f = 0; f < kF; ++f) {
    for (size_t j = 0; j < kJ; ++j) {
      if (f > 0) {
        const double factor =
            u(rng) < 0.1 ? 1.0 - 1e-3 * u(rng) : 1.0 + 5e-4 * u(rng);
        const ref::Quat axis = UniformQuat(rng);
        const std::array<double, 4> a = ref::ToXyzw(axis);
        const auto turn = AxisAngle(a[0], a[1], a[2], allowed_deg[j] * factor);
        const std::array<double, 4> c = cur[j];
        const double tx = turn[0], ty = turn[1], tz = turn[2], tw = turn[3];
        cur[j] = {tw * c[0] + tx * c[3] + ty * c[2] - tz * c[1],
                  tw * c[1] + ty * c[3] + tz * c[0] - tx * c[2],
                  tw * c[2] + tz * c[3] + tx * c[1] - ty * c[0],
                  tw * c[3] - tx * c[0] - ty * c[1] - tz * c[2]};
      }
      const double scale =
          (u(rng) < 0.5 ? -1.0 : 1.0) * (1.0 + 0.9e-3 * (2.0 * u(rng) - 1.0));
      for (double c : cur[j]) in.push_back(static_cast<float>(c * scale));
    }
  }
  const auto t = Times(kF, 0, kDtUs);
  for (bool clamp : {false, true}) {
    History h(kJ);
    SpeedResult r = RunSpeed(*set, in, t, &h, clamp);
    size_t over = 0, under = 0;
    for (size_t f = 1; f < kF; ++f) {
      for (size_t j = 0; j < kJ; ++j) {
        const size_t i = f * kJ + j, p = (f - 1) * kJ + j;
        ASSERT_EQ(r.status[i] & (kStatusRenormalized | kStatusInvalidInput), 0);
        const float* prev = clamp ? &r.clamped[4 * p] : &in[4 * p];
        const double ratio = PreciseTurnDeg(prev, &in[4 * i]) / allowed_deg[j];
        if (std::abs(ratio - 1.0) < 1e-9) continue;  // double's own rounding
        const bool too_fast = (r.status[i] & kStatusTooFast) != 0;
        EXPECT_EQ(too_fast, ratio > 1.0)
            << "clamp " << clamp << " frame " << f << " joint " << j
            << " allowed " << allowed_deg[j] << " deg, turn / allowed - 1 "
            << ratio - 1.0;
        (ratio > 1.0 ? over : under)++;
      }
    }
    // The turns just over their limit are most of them.
    EXPECT_GT(over, (kF - 1) * kJ / 2) << clamp;
  }
}

TEST_P(SpeedTest, SplittingABatchKeepsTheAnswers) {
  std::mt19937_64 rng(77);
  LimitSetSpec spec = RandomSet(rng, 5);
  for (JointLimitSpec& j : spec.joints) j.max_speed_deg_s = 400.0;
  auto set = CompileOrDie(spec);
  const size_t F = 40, J = 5;
  std::vector<float> in = RandomBatch(rng, spec, F);
  // Slow down: blend each frame toward the previous one.
  for (size_t f = 1; f < F; ++f) {
    for (size_t k = 0; k < 4 * J; ++k) {
      in[4 * J * f + k] =
          0.9f * in[4 * J * (f - 1) + k] + 0.1f * in[4 * J * f + k];
    }
  }
  const std::vector<int64_t> t = Times(F, 0, 10000);
  for (bool clamp : {false, true}) {
    for (bool in_place : {false, true}) {
      if (in_place && !clamp) continue;
      History whole(J);
      SpeedResult a =
          RunSpeed(*set, in, t, &whole, clamp, true, 250000, in_place);
      History split(J);
      const size_t cut = 17;
      std::vector<float> in1(in.begin(), in.begin() + 4 * J * cut);
      std::vector<float> in2(in.begin() + 4 * J * cut, in.end());
      std::vector<int64_t> t1(t.begin(), t.begin() + cut);
      std::vector<int64_t> t2(t.begin() + cut, t.end());
      SpeedResult b1 =
          RunSpeed(*set, in1, t1, &split, clamp, true, 250000, in_place);
      SpeedResult b2 =
          RunSpeed(*set, in2, t2, &split, clamp, true, 250000, in_place);
      std::vector<uint8_t> status = b1.status;
      status.insert(status.end(), b2.status.begin(), b2.status.end());
      EXPECT_EQ(status, a.status) << clamp << in_place;
      size_t fast = 0;
      for (uint8_t s : a.status) fast += (s & kStatusTooFast) != 0;
      EXPECT_GT(fast, 0u);
      if (clamp) {
        std::vector<float> c = b1.clamped;
        c.insert(c.end(), b2.clamped.begin(), b2.clamped.end());
        ASSERT_EQ(c.size(), a.clamped.size());
        for (size_t k = 0; k < c.size(); ++k) {
          EXPECT_NEAR(c[k], a.clamped[k], 1e-6) << k;
        }
      }
      for (size_t k = 0; k < whole.rotations.size(); ++k) {
        EXPECT_NEAR(whole.rotations[k], split.rotations[k], 1e-6) << k;
      }
    }
  }
}

TEST_P(SpeedTest, ALongBatchEqualsOneFrameAtATime) {
  // 3 joints x 900 frames: the batch filter runs in several chunks; jumps
  // (some at chunk boundaries, some held so that the clamp chases them over
  // many frames), non-unit and invalid inputs. One call against 900 calls of
  // one frame each, with and without clamp.
  std::mt19937_64 rng(4242);
  LimitSetSpec spec = FreeSet(3, 300.0);
  spec.joints[1].swing = SwingEllipse{40.0, 60.0};
  spec.joints[2].twist = TwistRange{-50.0, 50.0};
  auto set = CompileOrDie(spec);
  const size_t F = 900, J = 3;
  std::vector<float> in;
  std::array<float, 4> q[3] = {AxisAngle(1, 0, 0, 5), AxisAngle(0, 1, 0, 5),
                               AxisAngle(0, 0, 1, 5)};
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (size_t f = 0; f < F; ++f) {
    for (size_t j = 0; j < J; ++j) {
      const bool jump = f % 341 == 340 || f % 97 == 0;
      q[j] = Mul(AxisAngle(u(rng), u(rng), u(rng), jump ? 70.0 : 1.5), q[j]);
      std::array<float, 4> v = q[j];
      if (f % 113 == 7 && j == 1) {
        for (float& c : v) c *= 2.5f;
      }
      if (f % 151 == 9 && j == 2) v[0] = std::nanf("");
      Append(&in, v);
    }
  }
  const auto t = Times(F, 0, 10000);
  for (bool clamp : {false, true}) {
    History whole(J), single(J);
    SpeedResult a = RunSpeed(*set, in, t, &whole, clamp);
    size_t fast = 0;
    for (size_t f = 0; f < F; ++f) {
      std::vector<float> one(in.begin() + 4 * J * f,
                             in.begin() + 4 * J * (f + 1));
      SpeedResult b = RunSpeed(*set, one, {t[f]}, &single, clamp);
      for (size_t j = 0; j < J; ++j) {
        EXPECT_EQ(a.status[J * f + j], b.status[j]) << f << " " << j;
        // (The kernel's joint-major and one-frame paths round apart by an
        // ulp, which a clamped history carries on: 1e-4 deg in 10 ms.)
        EXPECT_NEAR(a.speed_excess[J * f + j], b.speed_excess[j],
                    1e-5 * b.speed_excess[j] + 1e-2)
            << f;
        fast += (b.status[j] & kStatusTooFast) != 0;
        if (clamp) {
          for (int k = 0; k < 4; ++k) {
            EXPECT_NEAR(a.clamped[4 * (J * f + j) + k], b.clamped[4 * j + k],
                        1e-5)
                << f << " " << j;
          }
        }
      }
    }
    EXPECT_GT(fast, 20u) << clamp;
  }
}

TEST_P(SpeedTest, InPlaceClampEqualsSeparateOutput) {
  std::mt19937_64 rng(5);
  LimitSetSpec spec = RandomSet(rng, 9);
  for (JointLimitSpec& j : spec.joints) j.max_speed_deg_s = 2000.0;
  auto set = CompileOrDie(spec);
  std::vector<float> in = RandomBatch(rng, spec, 30);
  const auto t = Times(30, 100, 8333);
  History a(9), b(9);
  SpeedResult sep = RunSpeed(*set, in, t, &a, true, true, 250000, false);
  SpeedResult inp = RunSpeed(*set, in, t, &b, true, true, 250000, true);
  EXPECT_EQ(sep.status, inp.status);
  EXPECT_EQ(sep.speed_excess, inp.speed_excess);
  for (size_t k = 0; k < sep.clamped.size(); ++k) {
    EXPECT_NEAR(sep.clamped[k], inp.clamped[k], 1e-6) << k;
  }
}

TEST_P(SpeedTest, HugeAndTinyValidInputsAreJudgedLikeUnitOnes) {
  auto set = CompileOrDie(FreeSet(3, 100.0));
  std::vector<float> in;
  const auto a = AxisAngle(0, 0, 1, 10), b = AxisAngle(0, 0, 1, 30);
  for (float scale : {1e18f, 2e-6f, 1.0f}) {
    std::array<float, 4> q = a;
    for (float& c : q) c *= scale;
    Append(&in, q);
  }
  for (float scale : {1.0f, 1.0f, 3e17f}) {
    std::array<float, 4> q = b;
    for (float& c : q) c *= scale;
    Append(&in, q);
  }
  History h(3);
  SpeedResult r = RunSpeed(*set, in, {0, 100000}, &h, false);
  // 20 deg in 0.1 s is 200 deg/s: all three too fast by 100.
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(r.status[3 + j] & kStatusTooFast, kStatusTooFast) << j;
    EXPECT_NEAR(r.speed_excess[3 + j], 100.0, 0.01) << j;
  }
}

TEST_P(SpeedTest, ZeroMeansNoLimitAndLimitsBeyondAHalfTurnNeverTrigger) {
  auto set = CompileOrDie(FreeSet(1, 0.0));
  std::vector<float> in;
  Append(&in, {0, 0, 0, 1});
  Append(&in, {1, 0, 0, 0});
  History h(1);
  EXPECT_EQ(RunSpeed(*set, in, {0, 1000}, &h, true).status[1], 0);
  // 2000 deg/s for 0.1 s: 200 deg allowed, more than any turn.
  auto fast = CompileOrDie(FreeSet(1, 2000.0));
  History h2(1);
  EXPECT_EQ(RunSpeed(*fast, in, {0, 100000}, &h2, true).status[1], 0);
  History h3(1);
  EXPECT_EQ(RunSpeed(*fast, in, {0, 80000}, &h3, true).status[1],
            kStatusTooFast);
}

TEST_P(SpeedTest, WithoutTimestampsNothingChanges) {
  auto set = CompileOrDie(FreeSet(2, 10.0));
  std::vector<float> in = {0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0};
  std::vector<uint8_t> status(4, 0xEE);
  std::vector<float> excess(4, -1.0f);
  EvalInput ei;
  ei.rotations = in.data();
  ei.frame_count = 2;
  EvalOutput eo;
  eo.status = status.data();
  eo.speed_excess_deg_s = excess.data();
  set->Evaluate(ei, eo);
  EXPECT_THAT(status, ::testing::Each(0));
  EXPECT_THAT(excess, ::testing::Each(0.0f));
}

std::vector<FastPath> Paths() { return AllFastPaths(); }

INSTANTIATE_TEST_SUITE_P(AllPaths, SpeedTest, ::testing::ValuesIn(Paths()),
                         FastPathTestName);

TEST(SpeedPaths, EverySimdTargetAgreesWithScalar) {
  std::mt19937_64 rng(99);
  LimitSetSpec spec = RandomSet(rng, 23);
  for (JointLimitSpec& j : spec.joints) j.max_speed_deg_s = 3000.0;
  auto set = CompileOrDie(spec);
  std::vector<float> in = RandomBatch(rng, spec, 50);
  for (size_t k = 4 * 23; k < in.size(); ++k) {
    in[k] = 0.7f * in[k - 4 * 23] + 0.3f * in[k];
  }
  const auto t = Times(50, 0, 4000);
  SpeedResult scalar;
  {
    ScopedFastPath p(AllFastPaths().back());
    History h(23);
    scalar = RunSpeed(*set, in, t, &h, true);
  }
  size_t fast = 0;
  for (uint8_t s : scalar.status) fast += (s & kStatusTooFast) != 0;
  EXPECT_GT(fast, 20u);
  for (const FastPath& path : AllFastPaths()) {
    ScopedFastPath p(path);
    History h(23);
    SpeedResult r = RunSpeed(*set, in, t, &h, true);
    size_t same = 0;
    for (size_t i = 0; i < r.status.size(); ++i) {
      same +=
          (r.status[i] & kStatusTooFast) == (scalar.status[i] & kStatusTooFast);
    }
    // The speed verdict is taken in double precision on every path; it can
    // only differ where the clamped history (float32, kernel-rounded) put a
    // turn within rounding of its limit.
    EXPECT_GE(same, r.status.size() - 2) << path.name;
  }
}

TEST(SpeedValidation, MaxSpeedMustBeFiniteAndNonNegative) {
  for (double bad : {-1.0, std::nan(""), double{INFINITY}, -double{INFINITY}}) {
    LimitSetSpec spec = FreeSet(2, 10.0);
    spec.joints[1].joint = "l_knee";
    spec.joints[1].max_speed_deg_s = bad;
    auto r = CompiledLimitSet::Compile(spec);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(r.status().message()),
                ::testing::AllOf(::testing::HasSubstr("joint \"l_knee\""),
                                 ::testing::HasSubstr("max_speed_deg_s")));
  }
  EXPECT_TRUE(CompiledLimitSet::Compile(FreeSet(1, 0.0)).ok());
}

TEST(SpeedValidation, FrameTimesMustBeOnePerFrameAndIncrease) {
  const std::vector<int64_t> t = {10, 20, 20, 30};
  EXPECT_TRUE(CheckFrameTimes(t.data(), 2, 2, nullptr).ok());
  absl::Status s = CheckFrameTimes(t.data(), 3, 4, nullptr);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("frame_time_us: got 3 timestamps"));
  s = CheckFrameTimes(t.data(), 4, 4, nullptr);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("frame 2 (20 us) is not after frame 1"));
  SpeedHistory h;
  h.has_frame = true;
  h.time_us = 10;
  s = CheckFrameTimes(t.data(), 2, 2, &h);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("frame 0 (10 us) is not after the "
                                   "subject's last frame (10 us)"));
  h.time_us = 9;
  EXPECT_TRUE(CheckFrameTimes(t.data(), 2, 2, &h).ok());
  const std::vector<int64_t> extreme = {INT64_MIN, INT64_MAX};
  EXPECT_TRUE(CheckFrameTimes(extreme.data(), 2, 2, nullptr).ok());
}

TEST(SpeedExtremes, ExtremeTimestampsDoNotOverflow) {
  auto set = CompileOrDie(FreeSet(1, 100.0));
  std::vector<float> in = {0, 0, 0, 1, 1, 0, 0, 0};
  History h(1);
  SpeedResult r = RunSpeed(*set, in, {INT64_MIN, INT64_MAX}, &h, true);
  EXPECT_EQ(r.status[1], 0);  // a gap of 2^64 - 1 us: no verdict
  EXPECT_EQ(h.view.time_us, INT64_MAX);
}

}  // namespace
}  // namespace jointlimits::testing
