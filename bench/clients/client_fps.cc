// jointlimits-client-fps: frames per second through the C++ client library
// (jointlimits::client) on one scenario, for bench/clients/compare.py, which
// runs the Python client on the same one. Prints one JSON line.
//
//   jointlimits-client-fps --addr HOST:PORT --set NAME [--mode stream|evaluate]
//       [--frames-per-batch B] [--batches N] [--window W] [--seed S]
//
// Every batch asks for the clamped rotations and the excess angles; the
// rotations are random unit quaternions made before the clock starts.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "jointlimits/client/client.h"

namespace {

using jointlimits::client::Client;

int Main(int argc, char** argv) {
  std::string addr, set, mode = "stream";
  uint32_t frames = 64;
  size_t batches = 400, window = 8;
  unsigned seed = 1;
  CLI::App app{"frames/s through the C++ client library"};
  app.add_option("--addr", addr)->required();
  app.add_option("--set", set)->required();
  app.add_option("--mode", mode)->check(CLI::IsMember({"stream", "evaluate"}));
  app.add_option("--frames-per-batch", frames);
  app.add_option("--batches", batches);
  app.add_option("--window", window);
  app.add_option("--seed", seed);
  CLI11_PARSE(app, argc, argv);

  jointlimits::client::ClientOptions connect;
  connect.address = addr;
  auto client = Client::Connect(connect);
  if (!client.ok()) {
    std::fprintf(stderr, "%s\n", client.status().ToString().c_str());
    return 1;
  }
  auto stored = (*client)->Get(set);
  if (!stored.ok()) {
    std::fprintf(stderr, "%s\n", stored.status().ToString().c_str());
    return 1;
  }
  const size_t joints = static_cast<size_t>(stored->joints_size());
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> rotations(static_cast<size_t>(frames) * joints * 4);
  for (size_t i = 0; i < rotations.size(); i += 4) {
    float n = 0;
    for (int k = 0; k < 4; ++k) {
      n += (rotations[i + k] = normal(rng)) * rotations[i + k];
    }
    for (int k = 0; k < 4; ++k) rotations[i + k] /= std::sqrt(n);
  }
  jointlimits::client::EvaluateOptions options;
  options.clamp = true;
  options.report_excess = true;
  // As a caller would: a batch built from its array for every call.
  const auto start = std::chrono::steady_clock::now();
  size_t answered = 0;
  if (mode == "evaluate") {
    for (size_t b = 0; b < batches; ++b) {
      auto r = (*client)->Evaluate(set, frames, rotations, options);
      if (!r.ok()) {
        std::fprintf(stderr, "%s\n", r.status().ToString().c_str());
        return 1;
      }
      answered += r->status().size() == frames * joints;
    }
  } else {
    jointlimits::client::StreamOptions stream_options;
    stream_options.window = window;
    auto stream = (*client)->OpenStream(stream_options);
    if (!stream.ok()) return 1;
    for (size_t b = 0; b < batches; ++b) {
      auto sent = (*stream)->Send(
          jointlimits::client::MakeBatch(set, frames, rotations, options));
      if (!sent.ok()) return 1;
      while ((*stream)->pending() >= window) {
        auto r = (*stream)->Next();
        if (!r.ok()) return 1;
        answered += r->status().size() == frames * joints;
      }
    }
    while ((*stream)->pending() > 0) {
      auto r = (*stream)->Next();
      if (!r.ok()) return 1;
      answered += r->status().size() == frames * joints;
    }
    if (!(*stream)->Finish().ok()) return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  if (answered != batches) {
    std::fprintf(stderr, "%zu of %zu results had the wrong shape\n",
                 batches - answered, batches);
    return 1;
  }
  std::printf(
      "{\"client\": \"cpp\", \"mode\": \"%s\", \"joints\": %zu, "
      "\"frames_per_batch\": %u, \"batches\": %zu, \"seconds\": %.6f, "
      "\"frames_per_s\": %.1f}\n",
      mode.c_str(), joints, frames, batches, seconds,
      batches * frames / seconds);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Main(argc, argv); }
