// Helpers of the fit tests: clips built in memory, rotations sampled inside
// a known limit (with the double-precision reference), and evaluation of
// rotations against a fitted set with the core.
#ifndef JOINTLIMITS_TESTS_FIT_FIT_TEST_SUPPORT_H_
#define JOINTLIMITS_TESTS_FIT_FIT_TEST_SUPPORT_H_

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "jointlimits/core/limit_spec.h"
#include "jointlimits/motion/bvh.h"
#include "jointlimits/reference/quat.h"

namespace jointlimits::fit::testing {

namespace ref = ::jointlimits::reference;

/// One joint of an in-memory clip: its parent (index, -1 for a root), its
/// offset, whether it has rotation channels, and End Site offsets.
struct JointDef {
  std::string name;
  int parent = -1;
  motion::Vec3d offset{};
  bool rotates = true;
  std::vector<motion::Vec3d> end_sites;
};

/// A clip of `frames` frames in which every rotation joint holds the
/// identity; set rotations with SetRotation.
motion::BvhClip MakeClip(const std::string& source,
                         const std::vector<JointDef>& joints, size_t frames,
                         double frame_time_s = 1.0 / 60.0);
void SetRotation(motion::BvhClip* clip, const std::string& joint, size_t frame,
                 const ref::Quat& q);

/// The chain root -> shoulder -> arm -> hand -> End Site, the arm's bone
/// (the hand's offset) along `bone`, length 30; only `arm` is meant to move.
motion::BvhClip ArmClip(const std::string& source, const ref::Vec3& bone,
                        const std::vector<ref::Quat>& arm_rotations);

/// The known limit of the synthetic tests' arm.
struct KnownLimit {
  JointLimitSpec spec;  // joint "arm"
};

/// Rotations q = P q_c C^-1 with q_c = swing(psi, alpha) twist(t) inside
/// `limit` (its polygon and twist range): half uniform over the allowed
/// region, half within `band_deg` of the swing boundary or of the twist ends.
std::vector<ref::Quat> SampleInside(const JointLimitSpec& limit, size_t count,
                                    double band_deg, std::mt19937_64& rng);

/// The core's status bytes of `rotations` for joint `joint` of `set` (the
/// other joints the identity).
std::vector<uint8_t> Statuses(const LimitSetSpec& set, const std::string& joint,
                              const std::vector<ref::Quat>& rotations);
/// Statuses of every frame and joint of `clip` against `set` (joints the
/// clip lacks as the identity): frames x joints.
std::vector<uint8_t> ClipStatuses(const LimitSetSpec& set,
                                  const motion::BvhClip& clip);

/// Frames [first, first + count) of `clip`.
motion::BvhClip SliceClip(const motion::BvhClip& clip, size_t first,
                          size_t count);

std::string MocapPath(const std::string& file);

}  // namespace jointlimits::fit::testing

#endif  // JOINTLIMITS_TESTS_FIT_FIT_TEST_SUPPORT_H_
