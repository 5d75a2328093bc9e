// jointlimits-bench-import: how fast the BVH reader imports a clip, against
// baselines measured in the same run on the same bytes (a figure, not a
// test).
//
//   jointlimits-bench-import [--frames N] [--joints J] [--repeat R]
//   [CLIP.bvh...]
//
// A synthetic clip of J joints (a root with 6 channels, the others 3
// rotations in the real clips' order Zrotation Yrotation Xrotation) and N
// frames of random angles printed with 6 decimals, as exporters write them,
// is written to a temporary file; then, best of R runs each:
//   read        the file into memory (std::ifstream): the floor of any import
//   from_chars  read, plus every value parsed with std::from_chars: the floor
//               of any text parser
//   import      motion::ReadBvhFile: read, tokenize, check, compose each
//               joint's rotation in double precision, store float32
// Ratios are import against read and against from_chars. Clips given on the
// command line are timed the same way. The reader is scalar code: no SIMD
// target is involved.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "jointlimits/motion/bvh.h"

namespace {

using Clock = std::chrono::steady_clock;

std::string SyntheticClip(int joints, int frames) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> angle(-180.0, 180.0);
  std::uniform_real_distribution<double> offset(-20.0, 20.0);
  auto joint = [&](const char* keyword, int j, int depth, bool root) {
    const std::string pad(2 * depth, ' ');
    return absl::StrCat(
        pad, keyword, " joint_", j, "\n", pad, "{\n", pad,
        absl::StrFormat("  OFFSET %.6f %.6f %.6f\n", offset(rng), offset(rng),
                        offset(rng)),
        pad,
        root ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation "
               "Yrotation Xrotation\n"
             : "  CHANNELS 3 Zrotation Yrotation Xrotation\n");
  };
  auto close = [](int depth) {
    return absl::StrCat(std::string(2 * depth, ' '), "}\n");
  };
  // The root, and chains of up to 5 joints hanging from it (limbs), each
  // ending in an End Site.
  std::string text = "HIERARCHY\n" + joint("ROOT", 0, 0, true);
  for (int j = 1; j < joints;) {
    const int len = std::min(5, joints - j);
    for (int k = 0; k < len; ++k) text += joint("JOINT", j + k, 1 + k, false);
    const std::string pad(2 * (1 + len), ' ');
    absl::StrAppend(&text, pad, "End Site\n", pad, "{\n", pad,
                    "  OFFSET 0.000000 5.000000 0.000000\n", pad, "}\n");
    for (int k = len - 1; k >= 0; --k) text += close(1 + k);
    j += len;
  }
  text += close(0);
  const int channels = 6 + 3 * (joints - 1);
  absl::StrAppend(&text, "MOTION\nFrames: ", frames,
                  "\nFrame Time: 0.016667\n");
  char buf[32];
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < channels; ++c) {
      const int n =
          std::snprintf(buf, sizeof buf, c == 0 ? "%.6f" : " %.6f", angle(rng));
      text.append(buf, n);
    }
    text += "\n";
  }
  return text;
}

template <typename F>
double BestSeconds(int repeat, F&& f) {
  double best = 1e30;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best,
                    std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  std::string text(static_cast<size_t>(in.tellg()), '\0');
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  return text;
}

// Every whitespace-separated token of the MOTION section through from_chars.
double SumOfValues(const std::string& text) {
  size_t pos = text.find("Frame Time:");
  pos = text.find('\n', pos);
  double sum = 0;
  const char* p = text.data() + pos;
  const char* end = text.data() + text.size();
  while (p < end) {
    while (p < end && (*p == ' ' || *p == '\n' || *p == '\r')) ++p;
    if (p == end) break;
    double v = 0;
    auto [next, ec] = std::from_chars(p, end, v);
    if (ec != std::errc()) ++next;
    sum += v;
    p = next;
  }
  return sum;
}

int Measure(const std::string& label, const std::string& path, int repeat) {
  const double bytes = static_cast<double>(std::filesystem::file_size(path));
  size_t sink = 0;
  const double read_s =
      BestSeconds(repeat, [&] { sink += ReadAll(path).size(); });
  double value_sum = 0;
  const double parse_s =
      BestSeconds(repeat, [&] { value_sum += SumOfValues(ReadAll(path)); });
  size_t frames = 0, rotations = 0;
  std::string error;
  const double import_s = BestSeconds(repeat, [&] {
    absl::StatusOr<jointlimits::motion::BvhClip> clip =
        jointlimits::motion::ReadBvhFile(path);
    if (!clip.ok()) {
      error = std::string{clip.status().message()};
      return;
    }
    frames = clip->frame_count;
    rotations = clip->frame_count * clip->rotation_joints.size();
  });
  if (!error.empty()) {
    std::fprintf(stderr, "jointlimits-bench-import: %s\n", error.c_str());
    return 1;
  }
  const double mb = bytes / 1e6;
  std::printf("%s: %.1f MB, %zu frames, %zu joint rotations\n", label.c_str(),
              mb, frames, rotations);
  std::printf("  %-11s %9.2f ms  %8.0f MB/s\n", "read", read_s * 1e3,
              mb / read_s);
  std::printf("  %-11s %9.2f ms  %8.0f MB/s\n", "from_chars", parse_s * 1e3,
              mb / parse_s);
  std::printf(
      "  %-11s %9.2f ms  %8.0f MB/s  %.1fM rotations/s  = %.3fx read, "
      "%.2fx from_chars\n",
      "import", import_s * 1e3, mb / import_s, rotations / import_s / 1e6,
      read_s / import_s, parse_s / import_s);
  if (sink == 0 && value_sum == 1.2345) std::printf("\n");  // keep the work
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 10000, joints = 100, repeat = 5;
  std::vector<std::string> clips;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](int* out) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      *out = std::atoi(argv[++i]);
    };
    if (a == "--frames") {
      value(&frames);
    } else if (a == "--joints") {
      value(&joints);
    } else if (a == "--repeat") {
      value(&repeat);
    } else if (a == "-h" || a == "--help") {
      std::printf(
          "usage: jointlimits-bench-import [--frames N] [--joints J] "
          "[--repeat R] [CLIP.bvh...]\n");
      return 0;
    } else {
      clips.push_back(a);
    }
  }
  if (frames < 1 || joints < 1 || repeat < 1) {
    std::fprintf(stderr, "--frames, --joints and --repeat must be >= 1\n");
    return 2;
  }
  const std::string path =
      (std::filesystem::temp_directory_path() /
       absl::StrCat("jointlimits-bench-import-", getpid(), ".bvh"))
          .string();
  {
    std::ofstream out(path, std::ios::binary);
    out << SyntheticClip(joints, frames);
  }
  std::printf(
      "BVH import, best of %d (figures of one run; ratios against baselines "
      "of the same run; scalar code, no SIMD)\n",
      repeat);
  int rc = Measure(
      absl::StrFormat("synthetic clip, %d joints x %d frames", joints, frames),
      path, repeat);
  std::filesystem::remove(path);
  for (const std::string& clip : clips) {
    rc |= Measure(clip, clip, repeat);
  }
  return rc;
}
