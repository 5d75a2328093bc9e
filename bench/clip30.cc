#include "clip30.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <string>

#include "jointlimits/fit/fit.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::bench {
namespace {

/// The body's main joints: spine, neck, head, jaw, arms, hands and the first
/// finger bones, legs and feet.
const char* const kJointNames[] = {
    "CC_Base_Pelvis",     "CC_Base_Waist",       "CC_Base_Spine01",
    "CC_Base_Spine02",    "CC_Base_NeckTwist01", "CC_Base_NeckTwist02",
    "CC_Base_Head",       "CC_Base_JawRoot",     "CC_Base_L_Clavicle",
    "CC_Base_L_Upperarm", "CC_Base_L_Forearm",   "CC_Base_L_Hand",
    "CC_Base_L_Thumb1",   "CC_Base_L_Index1",    "CC_Base_L_Mid1",
    "CC_Base_R_Clavicle", "CC_Base_R_Upperarm",  "CC_Base_R_Forearm",
    "CC_Base_R_Hand",     "CC_Base_R_Thumb1",    "CC_Base_R_Index1",
    "CC_Base_R_Mid1",     "CC_Base_L_Thigh",     "CC_Base_L_Calf",
    "CC_Base_L_Foot",     "CC_Base_L_ToeBase",   "CC_Base_R_Thigh",
    "CC_Base_R_Calf",     "CC_Base_R_Foot",      "CC_Base_R_ToeBase"};
static_assert(std::size(kJointNames) == Clip30::kJoints);

std::string DataDir() {
  const char* env = std::getenv("JOINTLIMITS_SOURCE_DIR");
  return std::string(env != nullptr ? env : JOINTLIMITS_BENCH_SOURCE_DIR) +
         "/data/mocap/";
}

}  // namespace

const Clip30& Clip30Data() {
  static const Clip30* data = [] {
    std::vector<motion::BvhClip> train;
    for (const char* name : {"006_01.bvh", "006_03.bvh"}) {
      auto clip = motion::ReadBvhFile(DataDir() + name);
      if (!clip.ok()) std::abort();
      train.push_back(*std::move(clip));
    }
    fit::FitOptions options;
    options.name = "clip30";
    options.joints.assign(std::begin(kJointNames), std::end(kJointNames));
    options.speed = true;
    auto fitted = fit::FitLimitSet(train, options);
    if (!fitted.ok()) std::abort();
    auto* d = new Clip30();
    d->set = *CompiledLimitSet::Compile(fitted->limit_set);
    auto clip = motion::ReadBvhFile(DataDir() + "006_02.bvh");
    if (!clip.ok()) std::abort();
    d->rotations =
        motion::RotationsForJoints(*clip, options.joints, /*absent=*/nullptr);
    d->frames = clip->frame_count;
    d->frame_us = std::llround(clip->frame_time_s * 1e6);
    return d;
  }();
  return *data;
}

Clip30Pass::Clip30Pass(bool clamp) : clamp_(clamp) {
  constexpr size_t kJ = Clip30::kJoints;
  status_.resize(Clip30::kBatch * kJ);
  clamped_.resize(Clip30::kBatch * kJ * 4);
  history_rot_.resize(4 * kJ);
  history_status_.resize(kJ);
  history_ = {history_rot_.data(), history_status_.data()};
  times_.resize(Clip30::kBatch);
}

void Clip30Pass::Run(bool speed, bool count) {
  constexpr size_t kJ = Clip30::kJoints;
  const Clip30& d = Clip30Data();
  too_fast_ = 0;
  for (size_t f0 = 0; f0 < d.frames; f0 += Clip30::kBatch) {
    const size_t n = std::min(Clip30::kBatch, d.frames - f0);
    for (size_t f = 0; f < n; ++f) {
      times_[f] = static_cast<int64_t>(clock_++) * d.frame_us;
    }
    SpeedInput sp{times_.data(), &history_};
    EvalInput in{d.rotations.data() + 4 * kJ * f0, n, Projection::kRadial,
                 speed ? &sp : nullptr};
    EvalOutput out{status_.data()};
    if (clamp_) out.clamped = clamped_.data();
    d.set->Evaluate(in, out);
    for (size_t i = 0; count && i < n * kJ; ++i) {
      too_fast_ += (status_[i] & kStatusTooFast) != 0;
    }
  }
}

}  // namespace jointlimits::bench
