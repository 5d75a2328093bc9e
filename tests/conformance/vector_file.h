// What the C++ runners of the conformance vectors share (the core's,
// tests/conformance/vector_test.cc, and the C++ client's): reading a vector's
// input (tests/vectors/*.json, format in tests/vectors/README.md), writing
// what a runner got into a results file, and asking the one checker
// (tests/reference/vector_check.py) to judge it. The rules and tolerances are
// the checker's alone.
#ifndef JOINTLIMITS_TESTS_CONFORMANCE_VECTOR_FILE_H_
#define JOINTLIMITS_TESTS_CONFORMANCE_VECTOR_FILE_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "jointlimits/v1/jointlimits.pb.h"
#include "nlohmann/json.hpp"

namespace jointlimits::conformance {

/// A vector's input: its limit set and one batch with its options.
struct VectorCase {
  /// The vector file's stem, which names it in a results file.
  std::string name;
  v1::LimitSet limit_set;
  size_t frame_count = 0;
  size_t joint_count = 0;
  std::vector<float> rotations;  // frame_count x joint_count x 4
  bool clamp = false;
  bool report_excess = false;
  v1::Projection projection = v1::PROJECTION_RADIAL;
};

/// A float or double field of the protobuf JSON mapping: a number, or a
/// string holding a number, "NaN", "Infinity" or "-Infinity".
double JsonNumber(const nlohmann::json& v);

/// Parses one vector file's input (the limit set through wire's parser);
/// throws std::runtime_error when it is malformed.
VectorCase LoadVectorCase(const std::string& path);

/// The *.json files of `dir`, sorted.
std::vector<std::string> ListVectorFiles(const std::string& dir);

/// A stream case's input (tests/vectors/streams/*.json): the server flags,
/// the sets to put, and the batches (seq, set, subject, timestamps,
/// rotations, options) in order.
struct StreamCase {
  /// "streams/<stem>", which names it in a results file.
  std::string name;
  std::vector<std::string> server_args;
  std::vector<v1::LimitSet> limit_sets;
  std::vector<v1::FrameBatch> batches;
  /// Per batch: whether it alone through Evaluate gets the same answer.
  std::vector<bool> unary_same;
};

/// Parses one stream case's input; throws std::runtime_error when it is
/// malformed.
StreamCase LoadStreamCase(const std::string& path);

/// What a runner got for one vector (or one batch of a stream case): the
/// fields it got back (an empty vector is a field not returned), its
/// re-evaluation of the clamped rotations, or the batch's rejection.
struct Got {
  std::string via;
  std::vector<uint8_t> status;
  uint32_t violating_frames = 0;
  std::vector<float> swing_excess_deg, twist_excess_deg, rotations;
  std::vector<float> again_swing_excess_deg, again_twist_excess_deg;
  std::vector<float> speed_excess_deg_s;
  uint64_t seq = 0;  // a stream case's batch
  bool rejected = false;
  int error_code = 0;
  std::string error_message;
};

/// A results file (`jointlimits-results/1`, see vector_check.py).
class ResultsFile {
 public:
  explicit ResultsFile(std::string runner) : runner_(std::move(runner)) {}
  void Add(const VectorCase& vector, const Got& got);
  /// A stream case run one way (`via`: "Stream" or "Evaluate"), one Got per
  /// batch.
  void AddStream(const StreamCase& c, const std::string& via,
                 const std::vector<Got>& batches);
  size_t size() const { return results_.size(); }
  /// Writes the file; throws std::runtime_error when it cannot.
  void Write(const std::string& path) const;

 private:
  std::string runner_;
  nlohmann::json results_ = nlohmann::json::array();
};

/// The checker's verdict on a results file.
struct CheckOutcome {
  /// 0: every result conforms; 1: some do not; else the checker failed.
  int exit_code = -1;
  /// What it printed: a line per result and the mismatches.
  std::string output;
};
CheckOutcome RunChecker(const std::string& results_path,
                        const std::string& vectors_dir);

}  // namespace jointlimits::conformance

#endif  // JOINTLIMITS_TESTS_CONFORMANCE_VECTOR_FILE_H_
