// A runnable example of jointlimits::client: stores a one-joint limit set,
// evaluates two rotations with Evaluate, streams a few batches through a
// StreamSession, and deletes the set.
//
//   jointlimits-client-example [HOST:PORT]     (default 127.0.0.1:50051)
#include <cmath>
#include <cstdio>
#include <vector>

#include "jointlimits/client/client.h"

namespace jl = jointlimits::client;

int main(int argc, char** argv) {
  jl::ClientOptions options;
  if (argc > 1) options.address = argv[1];
  auto client = jl::Client::Connect(options);
  if (!client.ok()) {
    std::fprintf(stderr, "%s\n", client.status().ToString().c_str());
    return 1;
  }

  // The README's elbow: an ellipse of 10 x 145 degrees and a twist range.
  auto set = jl::ParseLimitSetJson(R"({
    "name": "example_elbow",
    "joints": [{"joint": "r_elbow",
                "ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
                "twist": {"minDeg": -80, "maxDeg": 90}}]})");
  if (!set.ok()) {
    std::fprintf(stderr, "%s\n", set.status().ToString().c_str());
    return 1;
  }
  auto stored = (*client)->Put(*set);
  if (!stored.ok()) {
    std::fprintf(stderr, "%s\n", stored.status().ToString().c_str());
    return 1;
  }
  std::printf("stored %s version %llu\n", stored->name().c_str(),
              static_cast<unsigned long long>(stored->version()));

  // Two frames of one joint: the identity, and 90 degrees about x (inside
  // the 145-degree half angle toward y). Then 90 degrees about y (swings +z
  // toward +x by 90 degrees: outside the 10-degree half angle).
  const float h = std::sqrt(0.5f);
  std::vector<float> rotations = {0, 0, 0, 1, h, 0, 0, h, 0, h, 0, h};
  auto result = (*client)->Evaluate("example_elbow", 3, rotations,
                                    {.clamp = true, .report_excess = true});
  if (!result.ok()) {
    std::fprintf(stderr, "%s\n", result.status().ToString().c_str());
    return 1;
  }
  for (int i = 0; i < 3; ++i) {
    std::printf(
        "frame %d: status %d swing excess %.3f deg, clamped "
        "(%.4f, %.4f, %.4f, %.4f)\n",
        i, static_cast<unsigned char>(result->status()[i]),
        result->swing_excess_deg(i), result->rotations(4 * i),
        result->rotations(4 * i + 1), result->rotations(4 * i + 2),
        result->rotations(4 * i + 3));
  }

  // A stream of 16 batches, at most 4 in flight; results come back in order.
  auto session = (*client)->OpenStream({.window = 4});
  if (!session.ok()) {
    std::fprintf(stderr, "%s\n", session.status().ToString().c_str());
    return 1;
  }
  int violating = 0;
  for (int b = 0; b < 16; ++b) {
    auto seq = (*session)->Send(jl::MakeBatch("example_elbow", 3, rotations));
    if (!seq.ok()) {
      std::fprintf(stderr, "%s\n", seq.status().ToString().c_str());
      return 1;
    }
  }
  (void)(*session)->CloseSend();
  while ((*session)->pending() > 0) {
    auto r = (*session)->Next();
    if (!r.ok()) {
      std::fprintf(stderr, "%s\n", r.status().ToString().c_str());
      return 1;
    }
    violating += static_cast<int>(r->violating_frames());
  }
  absl::Status finished = (*session)->Finish();
  std::printf("streamed 16 batches: %d violating frames, %s\n", violating,
              finished.ToString().c_str());

  auto deleted = (*client)->Delete("example_elbow");
  if (!deleted.ok()) {
    std::fprintf(stderr, "%s\n", deleted.status().ToString().c_str());
    return 1;
  }
  return 0;
}
