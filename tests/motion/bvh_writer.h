// Test-side BVH writing: rigs with random hierarchies, channel orders and
// offsets, written out as BVH text for the reader to parse back, and the
// rotation a joint's channels describe, composed independently of the reader
// (3x3 matrices rather than quaternions).
#ifndef JOINTLIMITS_TESTS_MOTION_BVH_WRITER_H_
#define JOINTLIMITS_TESTS_MOTION_BVH_WRITER_H_

#include <array>
#include <random>
#include <string>
#include <vector>

#include "jointlimits/motion/bvh.h"

namespace jointlimits::motion::testing {

struct RigJoint {
  std::string name;
  int parent = -1;  // index in Rig::joints, which is in file (pre-)order
  Vec3d offset{};
  std::vector<Channel> channels;
  std::vector<Vec3d> end_sites;
};

struct Rig {
  std::vector<RigJoint> joints;
  size_t ChannelCount() const;
};

/// A random tree of `count` joints (one root), pre-ordered: the root gets 6
/// channels (positions and rotations interleaved at random), the others 3
/// rotations in a random order, or now and then 6 channels or 3 positions
/// only; random offsets, some of them zero; End Sites on the leaves.
Rig RandomRig(std::mt19937_64& rng, int count);

/// Random values for every channel of every frame: angles in degrees in
/// [-180, 180], positions in [-100, 100].
std::vector<std::vector<double>> RandomFrames(std::mt19937_64& rng,
                                              const Rig& rig, int frames);

/// How numbers are printed: "%.6f" (as most exporters), or a mix of
/// integers, exponents and leading '+' signs.
enum class NumberStyle { kFixed, kMixed };

/// The BVH text of `rig` and `frames`.
std::string WriteBvh(const Rig& rig,
                     const std::vector<std::vector<double>>& frames,
                     double frame_time_s,
                     NumberStyle style = NumberStyle::kFixed,
                     std::mt19937_64* rng = nullptr);

using Mat3 = std::array<std::array<double, 3>, 3>;

/// R = R_c1 R_c2 R_c3 for the joint's rotation channels in listed order,
/// each R_axis(angle) the textbook rotation matrix (column vectors).
Mat3 ChannelMatrix(const std::vector<Channel>& channels,
                   const std::vector<double>& values);

/// The rotation matrix of a unit quaternion (x, y, z, w).
Mat3 QuatMatrix(const float* xyzw);

/// Largest absolute difference of two matrices' entries.
double MaxDifference(const Mat3& a, const Mat3& b);

}  // namespace jointlimits::motion::testing

#endif  // JOINTLIMITS_TESTS_MOTION_BVH_WRITER_H_
