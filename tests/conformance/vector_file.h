// Reading the conformance vectors (tests/vectors/*.json, format described in
// tests/vectors/README.md).
#ifndef JOINTLIMITS_TESTS_CONFORMANCE_VECTOR_FILE_H_
#define JOINTLIMITS_TESTS_CONFORMANCE_VECTOR_FILE_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"
#include "nlohmann/json.hpp"

namespace jointlimits::conformance {

/// One case: a limit set, a batch, and what the reference expects.
struct Vector {
  std::string name;
  LimitSetSpec spec;
  size_t frame_count = 0;
  size_t joint_count = 0;
  std::vector<float> rotations;  // frame_count x joint_count x 4
  bool clamp = false;
  bool report_excess = false;
  Projection projection = Projection::kRadial;

  std::vector<uint8_t> status;
  std::vector<double> swing_excess_deg;  // empty unless report_excess
  std::vector<double> twist_excess_deg;  // empty unless report_excess
  std::vector<double> clamped;           // empty unless clamp
  std::vector<bool> near_boundary, near_180, near_tie;
  std::map<size_t, double> loose_tol_deg;

  double angle_tol_deg = 0.0;
  double norm_tol = 0.0;

  /// The tolerance for quaternion i's excess and clamped rotation.
  double ToleranceDeg(size_t i) const;
};

/// A float or double field of the protobuf JSON mapping: a number, or a
/// string holding a number, "NaN", "Infinity" or "-Infinity".
double JsonNumber(const nlohmann::json& v);

/// A vector's limit set (the limit-set file format) into a LimitSetSpec,
/// through wire's one parser and converter. Throws std::runtime_error on a
/// malformed document.
LimitSetSpec LimitSetFromJson(const nlohmann::json& j);

/// Parses one vector file; throws std::runtime_error when it is malformed.
Vector LoadVector(const std::string& path);

/// The *.json files of `dir`, sorted.
std::vector<std::string> ListVectorFiles(const std::string& dir);

}  // namespace jointlimits::conformance

#endif  // JOINTLIMITS_TESTS_CONFORMANCE_VECTOR_FILE_H_
