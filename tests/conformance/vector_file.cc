#include "vector_file.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "wire/convert.h"
#include "wire/limit_set_file.h"

namespace jointlimits::conformance {
namespace {

using nlohmann::json;

std::vector<bool> Flags(const json& v, size_t n, const char* what) {
  std::vector<bool> out;
  for (const json& f : v) out.push_back(f.get<int>() != 0);
  if (out.size() != n)
    throw std::runtime_error(std::string(what) + ": wrong length");
  return out;
}

std::vector<double> Numbers(const json& v) {
  std::vector<double> out;
  out.reserve(v.size());
  for (const json& x : v) out.push_back(JsonNumber(x));
  return out;
}

}  // namespace

double JsonNumber(const json& v) {
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    if (s == "NaN") return std::numeric_limits<double>::quiet_NaN();
    if (s == "Infinity") return std::numeric_limits<double>::infinity();
    if (s == "-Infinity") return -std::numeric_limits<double>::infinity();
    size_t used = 0;
    const double d = std::stod(s, &used);
    if (used != s.size()) throw std::runtime_error("not a number: " + s);
    return d;
  }
  throw std::runtime_error("expected a number, got " + v.dump());
}

LimitSetSpec LimitSetFromJson(const json& j) {
  absl::StatusOr<v1::LimitSet> set = wire::ParseLimitSetJson(j.dump());
  if (!set.ok()) throw std::runtime_error(std::string(set.status().message()));
  return wire::ToLimitSetSpec(*set);
}

double Vector::ToleranceDeg(size_t i) const {
  auto it = loose_tol_deg.find(i);
  return it == loose_tol_deg.end() ? angle_tol_deg
                                   : std::max(angle_tol_deg, it->second);
}

Vector LoadVector(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  const json doc = json::parse(in);
  if (doc.at("format") != "jointlimits-vectors/1") {
    throw std::runtime_error(path + ": unknown format");
  }
  Vector v;
  v.name = doc.at("name").get<std::string>();
  v.spec = LimitSetFromJson(doc.at("limit_set"));
  v.frame_count = doc.at("frame_count").get<size_t>();
  v.joint_count = doc.at("joint_count").get<size_t>();
  const size_t n = v.frame_count * v.joint_count;
  for (const json& x : doc.at("rotations")) {
    v.rotations.push_back(static_cast<float>(JsonNumber(x)));
  }
  if (v.rotations.size() != 4 * n)
    throw std::runtime_error(path + ": rotations length");

  const json& opt = doc.at("options");
  v.clamp = opt.at("clamp").get<bool>();
  v.report_excess = opt.at("report_excess").get<bool>();
  const std::string proj = opt.at("projection").get<std::string>();
  if (proj == "PROJECTION_RADIAL") {
    v.projection = Projection::kRadial;
  } else if (proj == "PROJECTION_NEAREST") {
    v.projection = Projection::kNearest;
  } else {
    throw std::runtime_error(path + ": unknown projection " + proj);
  }

  const json& tol = doc.at("tolerances");
  v.angle_tol_deg = tol.at("angle_tol_deg").get<double>();
  v.norm_tol = tol.at("norm_tol").get<double>();

  const json& exp = doc.at("expected");
  for (const json& s : exp.at("status")) v.status.push_back(s.get<uint8_t>());
  if (v.status.size() != n) throw std::runtime_error(path + ": status length");
  if (v.report_excess) {
    v.swing_excess_deg = Numbers(exp.at("swing_excess_deg"));
    v.twist_excess_deg = Numbers(exp.at("twist_excess_deg"));
    if (v.swing_excess_deg.size() != n || v.twist_excess_deg.size() != n) {
      throw std::runtime_error(path + ": excess length");
    }
  }
  if (v.clamp) {
    v.clamped = Numbers(exp.at("rotations"));
    if (v.clamped.size() != 4 * n)
      throw std::runtime_error(path + ": clamped length");
  }
  v.near_boundary = Flags(doc.at("near_boundary"), n, "near_boundary");
  v.near_180 = Flags(doc.at("near_180"), n, "near_180");
  v.near_tie = Flags(doc.at("near_tie"), n, "near_tie");
  for (const auto& [key, value] : doc.at("loose_tol_deg").items()) {
    v.loose_tol_deg[std::stoul(key)] = value.get<double>();
  }
  return v;
}

std::vector<std::string> ListVectorFiles(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".json") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace jointlimits::conformance
