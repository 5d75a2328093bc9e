#include "bvh_writer.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace jointlimits::motion::testing {
namespace {

bool IsRotation(Channel c) {
  return c == Channel::kXrotation || c == Channel::kYrotation ||
         c == Channel::kZrotation;
}

std::string FormatNumber(double v, NumberStyle style, std::mt19937_64* rng) {
  if (style == NumberStyle::kFixed || rng == nullptr) {
    return absl::StrFormat("%.6f", v);
  }
  switch ((*rng)() % 4) {
    case 0:
      return absl::StrFormat("%.6f", v);
    case 1:
      return absl::StrFormat("%.9e", v);
    case 2:
      return absl::StrFormat("%+.8g", v);
    default:
      return absl::StrFormat("%.17g", v);
  }
}

}  // namespace

size_t Rig::ChannelCount() const {
  size_t n = 0;
  for (const RigJoint& j : joints) n += j.channels.size();
  return n;
}

Rig RandomRig(std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> coord(-30.0, 30.0);
  std::vector<int> parent(count, -1);
  for (int i = 1; i < count; ++i) {
    parent[i] = std::uniform_int_distribution<int>(0, i - 1)(rng);
  }
  std::vector<std::vector<int>> children(count);
  for (int i = 1; i < count; ++i) children[parent[i]].push_back(i);
  // Pre-order, so that each joint's block nests its children's.
  std::vector<int> order;
  std::function<void(int)> visit = [&](int i) {
    order.push_back(i);
    for (int c : children[i]) visit(c);
  };
  visit(0);
  std::vector<int> index_of(count);
  for (int k = 0; k < count; ++k) index_of[order[k]] = k;

  const std::vector<Channel> rotations = {
      Channel::kXrotation, Channel::kYrotation, Channel::kZrotation};
  const std::vector<Channel> positions = {
      Channel::kXposition, Channel::kYposition, Channel::kZposition};
  Rig rig;
  for (int k = 0; k < count; ++k) {
    const int i = order[k];
    RigJoint j;
    j.name = absl::StrCat("joint_", i, i % 3 == 0 ? "_L" : "");
    j.parent = parent[i] < 0 ? -1 : index_of[parent[i]];
    if (rng() % 5 != 0) j.offset = {coord(rng), coord(rng), coord(rng)};
    std::vector<Channel> rot = rotations;
    std::shuffle(rot.begin(), rot.end(), rng);
    const unsigned kind = i == 0 ? 0 : rng() % 8;
    if (kind == 0 || kind == 1) {
      // 6 channels, positions and rotations interleaved at random.
      std::vector<Channel> pos = positions;
      std::shuffle(pos.begin(), pos.end(), rng);
      std::vector<Channel> all = rot;
      all.insert(all.end(), pos.begin(), pos.end());
      std::shuffle(all.begin(), all.end(), rng);
      j.channels = all;
    } else if (kind == 2) {
      std::shuffle(rot.begin(), rot.end(), rng);
      j.channels = positions;
      std::shuffle(j.channels.begin(), j.channels.end(), rng);
    } else {
      j.channels = rot;
    }
    if (children[i].empty()) {
      Vec3d site{};
      if (rng() % 3 != 0) site = {coord(rng), coord(rng), coord(rng)};
      j.end_sites.push_back(site);
    }
    rig.joints.push_back(j);
  }
  return rig;
}

std::vector<std::vector<double>> RandomFrames(std::mt19937_64& rng,
                                              const Rig& rig, int frames) {
  std::uniform_real_distribution<double> angle(-180.0, 180.0);
  std::uniform_real_distribution<double> position(-100.0, 100.0);
  std::vector<std::vector<double>> out(frames);
  for (auto& frame : out) {
    for (const RigJoint& j : rig.joints) {
      for (Channel c : j.channels) {
        frame.push_back(IsRotation(c) ? angle(rng) : position(rng));
      }
    }
  }
  return out;
}

std::string WriteBvh(const Rig& rig,
                     const std::vector<std::vector<double>>& frames,
                     double frame_time_s, NumberStyle style,
                     std::mt19937_64* rng) {
  std::string out = "HIERARCHY\n";
  auto num = [&](double v) { return FormatNumber(v, style, rng); };
  auto offset = [&](const Vec3d& o) {
    return absl::StrCat("OFFSET ", num(o[0]), " ", num(o[1]), " ", num(o[2]));
  };
  std::vector<std::vector<int>> children(rig.joints.size());
  for (size_t i = 0; i < rig.joints.size(); ++i) {
    if (rig.joints[i].parent >= 0) children[rig.joints[i].parent].push_back(i);
  }
  std::function<void(int, int)> write = [&](int i, int depth) {
    const RigJoint& j = rig.joints[i];
    const std::string pad(2 * depth, ' ');
    absl::StrAppend(&out, pad, j.parent < 0 ? "ROOT " : "JOINT ", j.name, "\n",
                    pad, "{\n", pad, "  ", offset(j.offset), "\n", pad,
                    "  CHANNELS ", j.channels.size());
    for (Channel c : j.channels) absl::StrAppend(&out, " ", ChannelName(c));
    out += "\n";
    for (int c : children[i]) write(c, depth + 1);
    for (const Vec3d& e : j.end_sites) {
      absl::StrAppend(&out, pad, "  End Site\n", pad, "  {\n", pad, "    ",
                      offset(e), "\n", pad, "  }\n");
    }
    absl::StrAppend(&out, pad, "}\n");
  };
  for (size_t i = 0; i < rig.joints.size(); ++i) {
    if (rig.joints[i].parent < 0) write(static_cast<int>(i), 0);
  }
  absl::StrAppend(&out, "MOTION\nFrames: ", frames.size(),
                  "\nFrame Time: ", absl::StrFormat("%.6f", frame_time_s),
                  "\n");
  for (const auto& frame : frames) {
    for (size_t k = 0; k < frame.size(); ++k) {
      absl::StrAppend(&out, k == 0 ? "" : " ", num(frame[k]));
    }
    out += "\n";
  }
  return out;
}

Mat3 ChannelMatrix(const std::vector<Channel>& channels,
                   const std::vector<double>& values) {
  Mat3 r = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  for (size_t k = 0; k < channels.size(); ++k) {
    if (!IsRotation(channels[k])) continue;
    const double a = values[k] * std::numbers::pi / 180.0;
    const double c = std::cos(a), s = std::sin(a);
    Mat3 e;
    switch (channels[k]) {
      case Channel::kXrotation:
        e = {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
        break;
      case Channel::kYrotation:
        e = {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
        break;
      default:
        e = {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
        break;
    }
    Mat3 p{};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        for (int m = 0; m < 3; ++m) p[i][j] += r[i][m] * e[m][j];
      }
    }
    r = p;
  }
  return r;
}

Mat3 QuatMatrix(const float* q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  return {
      {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
       {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
       {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}}};
}

double MaxDifference(const Mat3& a, const Mat3& b) {
  double d = 0.0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) d = std::max(d, std::abs(a[i][j] - b[i][j]));
  }
  return d;
}

}  // namespace jointlimits::motion::testing
