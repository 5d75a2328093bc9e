#include "vector_file.h"

#include <stdio.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "absl/status/statusor.h"
#include "wire/limit_set_file.h"

namespace jointlimits::conformance {
namespace {

using nlohmann::json;

/// A float for a results file: non-finite values as the protobuf JSON
/// mapping's strings (JSON has no NaN).
json Num(float f) {
  if (std::isnan(f)) return "NaN";
  if (std::isinf(f)) return f > 0 ? "Infinity" : "-Infinity";
  return static_cast<double>(f);
}

json Nums(const std::vector<float>& values) {
  json out = json::array();
  for (float f : values) out.push_back(Num(f));
  return out;
}

/// `s` quoted for the shell.
std::string Quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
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

VectorCase LoadVectorCase(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  const json doc = json::parse(in);
  if (doc.at("format") != "jointlimits-vectors/1") {
    throw std::runtime_error(path + ": unknown format");
  }
  VectorCase v;
  v.name = std::filesystem::path(path).stem().string();
  absl::StatusOr<v1::LimitSet> set =
      wire::ParseLimitSetJson(doc.at("limit_set").dump());
  if (!set.ok()) {
    throw std::runtime_error(path + ": " + std::string{set.status().message()});
  }
  v.limit_set = *std::move(set);
  v.frame_count = doc.at("frame_count").get<size_t>();
  v.joint_count = doc.at("joint_count").get<size_t>();
  if (v.joint_count != static_cast<size_t>(v.limit_set.joints_size())) {
    throw std::runtime_error(path + ": joint_count does not match the set");
  }
  for (const json& x : doc.at("rotations")) {
    v.rotations.push_back(static_cast<float>(JsonNumber(x)));
  }
  if (v.rotations.size() != 4 * v.frame_count * v.joint_count) {
    throw std::runtime_error(path + ": rotations length");
  }
  const json& opt = doc.at("options");
  v.clamp = opt.at("clamp").get<bool>();
  v.report_excess = opt.at("report_excess").get<bool>();
  const std::string projection = opt.at("projection").get<std::string>();
  if (!v1::Projection_Parse(projection, &v.projection)) {
    throw std::runtime_error(path + ": unknown projection " + projection);
  }
  return v;
}

StreamCase LoadStreamCase(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  const json doc = json::parse(in);
  if (doc.at("format") != "jointlimits-stream-vectors/1") {
    throw std::runtime_error(path + ": unknown format");
  }
  StreamCase c;
  c.name = "streams/" + std::filesystem::path(path).stem().string();
  for (const json& a : doc.at("server_args")) {
    c.server_args.push_back(a.get<std::string>());
  }
  for (const json& ls : doc.at("limit_sets")) {
    absl::StatusOr<v1::LimitSet> set = wire::ParseLimitSetJson(ls.dump());
    if (!set.ok()) {
      throw std::runtime_error(path + ": " +
                               std::string{set.status().message()});
    }
    c.limit_sets.push_back(*std::move(set));
  }
  for (const json& b : doc.at("batches")) {
    v1::FrameBatch batch;
    batch.set_seq(b.at("seq").get<uint64_t>());
    batch.set_limit_set(b.at("limit_set").get<std::string>());
    batch.set_subject(b.at("subject").get<std::string>());
    batch.set_frame_count(b.at("frame_count").get<uint32_t>());
    const json& opt = b.at("options");
    batch.set_clamp(opt.at("clamp").get<bool>());
    batch.set_report_excess(opt.at("report_excess").get<bool>());
    v1::Projection projection;
    if (!v1::Projection_Parse(opt.at("projection").get<std::string>(),
                              &projection)) {
      throw std::runtime_error(path + ": unknown projection");
    }
    batch.set_projection(projection);
    if (b.contains("frame_time_us")) {
      for (const json& t : b.at("frame_time_us")) {
        batch.add_frame_time_us(t.get<int64_t>());
      }
    }
    for (const json& x : b.at("rotations")) {
      batch.add_rotations(static_cast<float>(JsonNumber(x)));
    }
    c.batches.push_back(std::move(batch));
    c.unary_same.push_back(b.value("unary_same", false));
  }
  return c;
}

std::vector<std::string> ListVectorFiles(const std::string& dir) {
  std::vector<std::string> out;
  if (!std::filesystem::is_directory(dir)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".json") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

/// The fields of `got` for a results file (vector_check.py's format).
json GotFields(const Got& got) {
  json r = {{"status", got.status}, {"violating_frames", got.violating_frames}};
  if (!got.swing_excess_deg.empty()) {
    r["swing_excess_deg"] = Nums(got.swing_excess_deg);
  }
  if (!got.twist_excess_deg.empty()) {
    r["twist_excess_deg"] = Nums(got.twist_excess_deg);
  }
  if (!got.rotations.empty()) r["rotations"] = Nums(got.rotations);
  if (!got.again_swing_excess_deg.empty() ||
      !got.again_twist_excess_deg.empty()) {
    r["again"] = {{"swing_excess_deg", Nums(got.again_swing_excess_deg)},
                  {"twist_excess_deg", Nums(got.again_twist_excess_deg)}};
  }
  if (!got.speed_excess_deg_s.empty()) {
    r["speed_excess_deg_s"] = Nums(got.speed_excess_deg_s);
  }
  return r;
}

}  // namespace

void ResultsFile::Add(const VectorCase& vector, const Got& got) {
  json r = GotFields(got);
  r["vector"] = vector.name;
  r["via"] = got.via;
  results_.push_back(std::move(r));
}

void ResultsFile::AddStream(const StreamCase& c, const std::string& via,
                            const std::vector<Got>& batches) {
  json list = json::array();
  for (const Got& got : batches) {
    json b;
    if (got.rejected) {
      b = {{"error",
            {{"code", got.error_code}, {"message", got.error_message}}}};
    } else {
      b = GotFields(got);
    }
    b["seq"] = got.seq;
    list.push_back(std::move(b));
  }
  results_.push_back({{"vector", c.name}, {"via", via}, {"batches", list}});
}

void ResultsFile::Write(const std::string& path) const {
  const json doc = {{"format", "jointlimits-results/1"},
                    {"runner", runner_},
                    {"results", results_}};
  std::ofstream out(path);
  out << doc.dump() << "\n";
  if (!out) throw std::runtime_error("cannot write " + path);
}

CheckOutcome RunChecker(const std::string& results_path,
                        const std::string& vectors_dir) {
  const std::string command = Quoted(JOINTLIMITS_PYTHON3) + " " +
                              Quoted(JOINTLIMITS_VECTOR_CHECK) + " --vectors " +
                              Quoted(vectors_dir) + " " + Quoted(results_path) +
                              " 2>&1";
  CheckOutcome outcome;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    outcome.output = "cannot run " + command;
    return outcome;
  }
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) {
    outcome.output.append(buf, n);
  }
  const int status = ::pclose(pipe);
  outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return outcome;
}

}  // namespace jointlimits::conformance
