// jointlimits: the command-line client of jointlimits-server, and a local
// evaluator of limit-set files through core/ (`--limits FILE.json`).
//
//   jointlimits [--addr HOST:PORT] [--timeout S] [--tls-ca FILE]
//               [--tls-cert FILE --tls-key FILE] [--tls-server-name NAME]
//               [--token-file FILE] [--lb round_robin] COMMAND ...
//     put FILE.json [--expected-version N]
//     get NAME [--out FILE]
//     list [--json]
//     delete NAME [--expected-version N]
//     check (--set NAME | --limits FILE.json) --in poses.csv --out result.csv
//     check (--set NAME | --limits FILE.json) --bvh CLIP.bvh [--out result.csv]
//     clamp (--set NAME | --limits FILE.json) --in poses.csv --out result.csv
//           [--projection radial|nearest]
//     health [--service NAME]
//     import CLIP.bvh --out poses.csv
//     fit CLIP.bvh [CLIP.bvh ...] --out set.json [--name NAME] [--joints A,B]
//         [--vertices N] [--coverage F] [--margin-deg D] [--report FILE]
//         [--speed [--speed-coverage F] [--speed-margin M]]
//
// Exit codes: cli/exit_codes.h and client/cpp/README.md.
#include <cstdint>
#include <cstdio>
#include <exception>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/time.h"
#include "cli/check_bvh.h"
#include "cli/connection.h"
#include "cli/exit_codes.h"
#include "cli/fit_command.h"
#include "cli/import_command.h"
#include "cli/pose_csv.h"
#include "google/protobuf/util/json_util.h"
#include "jointlimits/client/client.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/speed.h"
#include "wire/convert.h"

namespace jointlimits::cli {
namespace {

namespace v1 = ::jointlimits::v1;
using client::Client;

struct GlobalFlags {
  std::string addr = "127.0.0.1:50051";
  double timeout_s = 30.0;
  ConnectionFlags connection;
};

struct EvalFlags {
  std::string set;
  std::string limits;
  std::string in;
  std::string bvh;  // a BVH clip instead of --in
  std::string out;
  std::string projection = "radial";
  uint32_t batch_frames = 512;
  size_t window = 8;
};

// The CLI's one error type: a message and the exit code it maps to.
struct Failure {
  int code;
  std::string message;
};

int Fail(const Failure& f) {
  std::cerr << "jointlimits: error: " << f.message << "\n";
  return f.code;
}

Failure RpcFailure(const absl::Status& status, const GlobalFlags& g) {
  std::string message = absl::StrCat(absl::StatusCodeToString(status.code()),
                                     ": ", status.message());
  if (status.code() == absl::StatusCode::kUnavailable) {
    absl::StrAppend(&message, " (is jointlimits-server running at ", g.addr,
                    "? see --addr)");
  } else if (status.code() == absl::StatusCode::kDeadlineExceeded) {
    absl::StrAppend(&message, " (no answer within --timeout ", g.timeout_s,
                    " s)");
  }
  return Failure{RpcExitCode(status), message};
}

Failure InputFailure(const absl::Status& status) {
  return Failure{kExitInput, std::string{status.message()}};
}

// Connect contacts no server (the channel connects on the first call), so
// its errors are the command line's (an empty --addr) or those of the files
// the connection flags name (--token-file, --tls-ca, --tls-cert, --tls-key:
// unreadable, empty, not PEM, a token that cannot be sent), never a call's.
Failure ConnectFailure(const absl::Status& status, const GlobalFlags& g) {
  int code = kExitInput;
  if (g.addr.empty()) code = kExitUsage;
  if (status.code() == absl::StatusCode::kInternal) code = kExitInternal;
  return Failure{code, std::string{status.message()}};
}

absl::StatusOr<std::unique_ptr<Client>> Connect(const GlobalFlags& g) {
  client::ClientOptions options;
  options.address = g.addr;
  options.timeout =
      g.timeout_s > 0 ? absl::Seconds(g.timeout_s) : absl::InfiniteDuration();
  if (absl::Status s = ApplyConnectionFlags(g.connection, &options); !s.ok()) {
    return s;
  }
  return Client::Connect(options);
}

absl::Duration Timeout(const GlobalFlags& g) {
  return g.timeout_s > 0 ? absl::Seconds(g.timeout_s)
                         : absl::InfiniteDuration();
}

// --- put / get / list / delete / health ------------------------------------

int RunPut(const GlobalFlags& g, const std::string& file,
           uint64_t expected_version) {
  auto set = client::ReadLimitSetFile(file);
  if (!set.ok()) return Fail(InputFailure(set.status()));
  auto c = Connect(g);
  if (!c.ok()) return Fail(ConnectFailure(c.status(), g));
  auto stored = (*c)->Put(*set, expected_version);
  if (!stored.ok()) return Fail(RpcFailure(stored.status(), g));
  std::cout << absl::StrFormat("put %s: version %d (%d joints)\n",
                               stored->name(), stored->version(),
                               stored->joints_size());
  return kExitOk;
}

int RunGet(const GlobalFlags& g, const std::string& name,
           const std::string& out) {
  auto c = Connect(g);
  if (!c.ok()) return Fail(ConnectFailure(c.status(), g));
  auto set = (*c)->Get(name);
  if (!set.ok()) return Fail(RpcFailure(set.status(), g));
  std::string json = client::LimitSetToJson(*set);
  if (json.empty() || json.back() != '\n') json.push_back('\n');
  if (out.empty()) {
    std::cout << json;
    return kExitOk;
  }
  absl::Status written = WriteTextFile(out, json);
  if (!written.ok()) return Fail({kExitOutput, std::string{written.message()}});
  return kExitOk;
}

int RunList(const GlobalFlags& g, bool as_json) {
  auto c = Connect(g);
  if (!c.ok()) return Fail(ConnectFailure(c.status(), g));
  auto sets = (*c)->List();
  if (!sets.ok()) return Fail(RpcFailure(sets.status(), g));
  if (as_json) {
    v1::ListLimitSetsResponse response;
    for (const v1::LimitSet& s : *sets) *response.add_limit_sets() = s;
    std::string json;
    google::protobuf::util::JsonPrintOptions options;
    options.add_whitespace = true;
    (void)google::protobuf::util::MessageToJsonString(response, &json, options);
    std::cout << json;
    if (json.empty() || json.back() != '\n') std::cout << "\n";
    return kExitOk;
  }
  std::cout << "name\tversion\tjoints\n";
  for (const v1::LimitSet& s : *sets) {
    std::cout << s.name() << "\t" << s.version() << "\t" << s.joints_size()
              << "\n";
  }
  return kExitOk;
}

int RunDelete(const GlobalFlags& g, const std::string& name,
              uint64_t expected_version) {
  auto c = Connect(g);
  if (!c.ok()) return Fail(ConnectFailure(c.status(), g));
  auto version = (*c)->Delete(name, expected_version);
  if (!version.ok()) return Fail(RpcFailure(version.status(), g));
  std::cout << absl::StrFormat("deleted %s (was version %d)\n", name, *version);
  return kExitOk;
}

int RunHealth(const GlobalFlags& g, const std::string& service) {
  auto c = Connect(g);
  if (!c.ok()) return Fail(ConnectFailure(c.status(), g));
  auto status = (*c)->Health(service);
  if (!status.ok()) return Fail(RpcFailure(status.status(), g));
  std::cout << client::ServingStatusName(*status) << "\n";
  if (*status != client::ServingStatus::kServing) {
    std::cerr << "jointlimits: error: " << g.addr << " is "
              << client::ServingStatusName(*status) << "\n";
    return kExitNotServing;
  }
  return kExitOk;
}

// --- check / clamp ----------------------------------------------------------

struct Evaluation {
  PoseResults results;
  uint32_t violating_frames = 0;
  std::string against;              // "set NAME version V" or "FILE"
  std::vector<std::string> joints;  // the set's, in its order
  std::vector<std::string> absent;  // --bvh: the set's joints the clip lacks
};

// The poses of --in (CSV) or --bvh, for the set's joints.
absl::StatusOr<PoseTable> LoadPoses(const EvalFlags& e,
                                    const std::vector<std::string>& joints,
                                    Evaluation* ev) {
  ev->joints = joints;
  if (!e.bvh.empty()) return ReadBvhPoses(e.bvh, joints, &ev->absent);
  return ReadPoseCsv(e.in, joints);
}

bool CheckSize(size_t got, size_t want, const char* field, Failure* f) {
  if (got == want) return true;
  *f = Failure{kExitBadReply, absl::StrCat("the server returned ", got, " ",
                                           field, " values, expected ", want)};
  return false;
}

// Evaluates locally through core/.
std::optional<Failure> EvaluateLocal(const EvalFlags& e, bool clamp,
                                     Projection projection, PoseTable* table,
                                     Evaluation* ev) {
  auto set = client::ReadLimitSetFile(e.limits);
  if (!set.ok()) return InputFailure(set.status());
  auto compiled = CompiledLimitSet::Compile(wire::ToLimitSetSpec(*set));
  if (!compiled.ok()) {
    return Failure{kExitInvalidLimits,
                   absl::StrCat(e.limits, ": invalid limit set: ",
                                compiled.status().message())};
  }
  auto poses = LoadPoses(e, (*compiled)->joint_names(), ev);
  if (!poses.ok()) return InputFailure(poses.status());
  *table = *std::move(poses);
  const size_t n = table->frames.size() * table->joint_count;
  ev->results.status.assign(n, 0);
  ev->results.swing_excess_deg.assign(n, 0.0f);
  ev->results.twist_excess_deg.assign(n, 0.0f);
  if (clamp) ev->results.rotations.assign(n * 4, 0.0f);
  EvalInput in;
  in.rotations = table->rotations.data();
  in.frame_count = table->frames.size();
  in.projection = projection;
  EvalOutput out;
  out.status = ev->results.status.data();
  out.swing_excess_deg = ev->results.swing_excess_deg.data();
  out.twist_excess_deg = ev->results.twist_excess_deg.data();
  out.clamped = clamp ? ev->results.rotations.data() : nullptr;
  // A clip's frames at their times: the speed rule over the whole clip.
  const size_t jc = table->joint_count;
  std::vector<float> history_rotations(4 * jc);
  std::vector<uint8_t> history_status(jc);
  SpeedHistory history{history_rotations.data(), history_status.data()};
  SpeedInput speed{table->frame_time_us.data(), &history};
  if (!table->frame_time_us.empty()) {
    ev->results.speed_excess_deg_s.assign(n, 0.0f);
    in.speed = &speed;
    out.speed_excess_deg_s = ev->results.speed_excess_deg_s.data();
  }
  ev->violating_frames = (*compiled)->Evaluate(in, out);
  ev->against = absl::StrCat("limits file ", e.limits);
  return std::nullopt;
}

// Evaluates on the server: one Get for the joint order, then the frames in
// batches of --batch-frames over one Stream with a window of --window.
std::optional<Failure> EvaluateRemote(const GlobalFlags& g, const EvalFlags& e,
                                      bool clamp, v1::Projection projection,
                                      PoseTable* table, Evaluation* ev) {
  auto c = Connect(g);
  if (!c.ok()) return ConnectFailure(c.status(), g);
  auto set = (*c)->Get(e.set);
  if (!set.ok()) return RpcFailure(set.status(), g);
  std::vector<std::string> joints;
  for (const v1::JointLimit& j : set->joints()) joints.push_back(j.joint());
  auto poses = LoadPoses(e, joints, ev);
  if (!poses.ok()) return InputFailure(poses.status());
  *table = *std::move(poses);
  const size_t jc = table->joint_count;
  const size_t frames = table->frames.size();
  const size_t n = frames * jc;
  ev->results.status.assign(n, 0);
  ev->results.swing_excess_deg.assign(n, 0.0f);
  ev->results.twist_excess_deg.assign(n, 0.0f);
  if (clamp) ev->results.rotations.assign(n * 4, 0.0f);
  const bool timed = !table->frame_time_us.empty();
  if (timed) ev->results.speed_excess_deg_s.assign(n, 0.0f);

  client::StreamOptions stream_options;
  stream_options.window = e.window;
  stream_options.timeout = Timeout(g);
  auto session = (*c)->OpenStream(stream_options);
  if (!session.ok()) return RpcFailure(session.status(), g);

  client::EvaluateOptions options;
  options.clamp = clamp;
  options.projection = projection;
  options.report_excess = true;
  // A clip's frames at their times, as one subject of the stream: the speed
  // rule follows from batch to batch.
  options.subject = e.bvh;
  // seq -> first frame of its batch.
  std::map<uint64_t, std::pair<size_t, size_t>> batch_frames;
  std::optional<Failure> failure;
  auto take = [&](const v1::FrameResult& r) -> bool {
    absl::Status batch_status = client::BatchStatus(r);
    if (!batch_status.ok()) {
      failure = RpcFailure(batch_status, g);
      return false;
    }
    if (r.limit_set_version() != set->version()) {
      failure = Failure{
          kExitBadReply,
          absl::StrCat("limit set \"", e.set,
                       "\" was replaced while it ran (version ", set->version(),
                       " -> ", r.limit_set_version(), "); run again")};
      return false;
    }
    auto it = batch_frames.find(r.seq());
    if (it == batch_frames.end()) {
      failure =
          Failure{kExitBadReply,
                  absl::StrCat("the server answered unknown seq ", r.seq())};
      return false;
    }
    const auto [first, count] = it->second;
    batch_frames.erase(it);
    Failure f;
    if (!CheckSize(r.status().size(), count * jc, "status", &f) ||
        !CheckSize(r.swing_excess_deg_size(), count * jc, "swing_excess_deg",
                   &f) ||
        !CheckSize(r.twist_excess_deg_size(), count * jc, "twist_excess_deg",
                   &f) ||
        (clamp &&
         !CheckSize(r.rotations_size(), count * jc * 4, "rotation", &f)) ||
        (timed && !CheckSize(r.speed_excess_deg_s_size(), count * jc,
                             "speed_excess_deg_s", &f))) {
      failure = f;
      return false;
    }
    const size_t base = first * jc;
    for (size_t i = 0; i < count * jc; ++i) {
      ev->results.status[base + i] = static_cast<uint8_t>(r.status()[i]);
      ev->results.swing_excess_deg[base + i] =
          r.swing_excess_deg(static_cast<int>(i));
      ev->results.twist_excess_deg[base + i] =
          r.twist_excess_deg(static_cast<int>(i));
      if (timed) {
        ev->results.speed_excess_deg_s[base + i] =
            r.speed_excess_deg_s(static_cast<int>(i));
      }
    }
    if (clamp) {
      for (size_t i = 0; i < count * jc * 4; ++i) {
        ev->results.rotations[base * 4 + i] = r.rotations(static_cast<int>(i));
      }
    }
    ev->violating_frames += r.violating_frames();
    return true;
  };

  const size_t per_batch = e.batch_frames;
  for (size_t first = 0; first < frames; first += per_batch) {
    const size_t count = std::min(per_batch, frames - first);
    while ((*session)->pending() >= e.window) {
      auto r = (*session)->Next();
      if (!r.ok()) return RpcFailure(r.status(), g);
      if (!take(*r)) return failure;
    }
    if (timed) {
      options.frame_time_us =
          std::span<const int64_t>(table->frame_time_us.data() + first, count);
    }
    v1::FrameBatch batch = client::MakeBatch(
        e.set, static_cast<uint32_t>(count),
        std::span<const float>(table->rotations.data() + first * jc * 4,
                               count * jc * 4),
        options);
    auto seq = (*session)->Send(std::move(batch));
    if (!seq.ok()) return RpcFailure(seq.status(), g);
    batch_frames[*seq] = {first, count};
  }
  (void)(*session)->CloseSend();
  while ((*session)->pending() > 0) {
    auto r = (*session)->Next();
    if (!r.ok()) return RpcFailure(r.status(), g);
    if (!take(*r)) return failure;
  }
  absl::Status finished = (*session)->Finish();
  if (!finished.ok()) return RpcFailure(finished, g);
  ev->against = absl::StrCat("set ", e.set, " version ", set->version());
  return std::nullopt;
}

int RunEvaluate(const GlobalFlags& g, const EvalFlags& e, bool clamp) {
  if (e.set.empty() == e.limits.empty()) {
    return Fail({kExitUsage,
                 "give exactly one of --set NAME (on the server) "
                 "or --limits FILE.json (local)"});
  }
  if (e.in.empty() == e.bvh.empty()) {
    return Fail(
        {kExitUsage, "give exactly one of --in poses.csv or --bvh CLIP.bvh"});
  }
  if (e.out.empty() && e.bvh.empty()) {
    return Fail({kExitUsage, "--out is required with --in"});
  }
  const bool nearest = e.projection == "nearest";
  PoseTable table;
  Evaluation ev;
  std::optional<Failure> failure =
      e.limits.empty()
          ? EvaluateRemote(
                g, e, clamp,
                nearest ? v1::PROJECTION_NEAREST : v1::PROJECTION_RADIAL,
                &table, &ev)
          : EvaluateLocal(e, clamp,
                          nearest ? Projection::kNearest : Projection::kRadial,
                          &table, &ev);
  if (failure) return Fail(*failure);

  size_t outside = 0, invalid = 0, renormalized = 0, too_fast = 0;
  for (const PoseRow& row : table.rows) {
    const uint8_t s =
        ev.results
            .status[row.frame_index * table.joint_count + row.joint_index];
    if (s & kStatusOutside) ++outside;
    if (s & kStatusInvalidInput) ++invalid;
    if (s & kStatusRenormalized) ++renormalized;
    if (s & kStatusTooFast) ++too_fast;
  }
  if (!e.out.empty()) {
    absl::Status written =
        WriteTextFile(e.out, FormatResultCsv(table, ev.results));
    if (!written.ok()) {
      return Fail({kExitOutput, std::string{written.message()}});
    }
  }

  std::ostream& summary = e.out == "-" ? std::cerr : std::cout;
  if (!e.bvh.empty()) {
    summary << FormatBvhCheckSummary(table, ev.results, ev.joints, ev.absent);
  }
  summary << absl::StrFormat(
      "%s: %d rotations in %d frames against %s: %d outside, %d invalid, %d "
      "renormalized, %d frame(s) violating%s; wrote %s\n",
      clamp ? "clamp" : "check", table.rows.size(), table.frames.size(),
      ev.against, outside, invalid, renormalized, ev.violating_frames,
      table.frame_time_us.empty()
          ? ""
          : absl::StrCat(", ", too_fast,
                         " too fast (at the clip's Frame Time)"),
      e.out.empty()  ? "nothing"
      : e.out == "-" ? "<stdout>"
                     : e.out);
  if (!clamp && (outside > 0 || invalid > 0 || too_fast > 0)) {
    return kExitOutside;
  }
  return kExitOk;
}

void AddEvalFlags(CLI::App* cmd, EvalFlags* e, bool clamp) {
  auto* set =
      cmd->add_option("--set", e->set, "Name of a limit set on the server");
  auto* limits = cmd->add_option("--limits", e->limits,
                                 "A limit-set file (protobuf JSON of LimitSet) "
                                 "evaluated locally, no server");
  set->excludes(limits);
  limits->excludes(set);
  auto* in = cmd->add_option("--in", e->in,
                             "Poses CSV: frame,joint,x,y,z,w ('-': stdin)");
  auto* bvh = cmd->add_option(
      "--bvh", e->bvh,
      "A BVH clip instead of --in: its local rotations, with a per-joint "
      "summary (frames outside, largest excess, first frame outside)");
  in->excludes(bvh);
  bvh->excludes(in);
  cmd->add_option("--out", e->out,
                  "Result CSV: frame,joint,x,y,z,w,status,swing_excess_deg,"
                  "twist_excess_deg ('-': stdout); required with --in");
  if (clamp) {
    cmd->add_option("--projection", e->projection,
                    "How an outside rotation is pulled back")
        ->check(CLI::IsMember({"radial", "nearest"}))
        ->capture_default_str();
  }
  cmd->add_option("--batch-frames", e->batch_frames,
                  "Frames per batch sent to the server")
      ->check(CLI::Range(1u, 1u << 24))
      ->capture_default_str();
  cmd->add_option("--window", e->window, "Batches in flight on the stream")
      ->check(CLI::Range(static_cast<size_t>(1), static_cast<size_t>(1024)))
      ->capture_default_str();
}

int Main(int argc, char** argv) {
  CLI::App app{
      "jointlimits: client of jointlimits-server (limit sets, check and clamp "
      "of pose CSVs), and local evaluation of limit-set files.\n"
      "Exit codes: 0 ok; 1 check found rotations outside; 2 usage; 3 bad "
      "input file; 4 cannot write output; 5 invalid local limit set; 6 not "
      "SERVING; 7 unexpected server reply; 8 internal; 100+N server call "
      "failed with gRPC code N (114: server unreachable).",
      "jointlimits"};
  app.fallthrough();
  app.require_subcommand(1);
  GlobalFlags g;
  app.add_option("--addr", g.addr, "Server address HOST:PORT")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  app.add_option("--timeout", g.timeout_s,
                 "Deadline of each server call in seconds (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  AddConnectionFlags(&app, &g.connection);
  app.set_version_flag("--version", "jointlimits 0.1.0");

  std::string put_file;
  uint64_t expected_version = 0;
  auto* put = app.add_subcommand(
      "put", "Create or replace a limit set from a JSON file");
  put->add_option("FILE", put_file,
                  "Limit-set file (protobuf JSON of LimitSet)")
      ->required();
  put->add_option("--expected-version", expected_version,
                  "Only if the stored set has this version (0: unconditional)");

  std::string name, get_out;
  auto* get = app.add_subcommand("get", "Print a limit set as JSON");
  get->add_option("NAME", name, "The set's name")->required();
  get->add_option("--out", get_out,
                  "Write the JSON to this file instead of stdout");

  bool list_json = false;
  auto* list = app.add_subcommand("list", "List the stored limit sets");
  list->add_flag("--json", list_json, "Print the sets as JSON");

  auto* del = app.add_subcommand("delete", "Delete a limit set");
  del->add_option("NAME", name, "The set's name")->required();
  del->add_option("--expected-version", expected_version,
                  "Only if the stored set has this version (0: unconditional)");

  EvalFlags check_flags, clamp_flags;
  auto* check = app.add_subcommand(
      "check", "Check poses against a set; exit 1 if any rotation is outside");
  AddEvalFlags(check, &check_flags, false);
  auto* clamp = app.add_subcommand("clamp", "Clamp poses into a set's limits");
  AddEvalFlags(clamp, &clamp_flags, true);

  std::string service;
  auto* health =
      app.add_subcommand("health", "grpc.health.v1 check of the server");
  health->add_option("--service", service,
                     "Service name ('' = the whole server)");

  ImportCommand import_command(&app);
  FitCommand fit_command(&app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }

  if (*put) return RunPut(g, put_file, expected_version);
  if (*get) return RunGet(g, name, get_out);
  if (*list) return RunList(g, list_json);
  if (*del) return RunDelete(g, name, expected_version);
  if (*check) return RunEvaluate(g, check_flags, false);
  if (*clamp) return RunEvaluate(g, clamp_flags, true);
  if (*health) return RunHealth(g, service);
  if (import_command.chosen()) return import_command.Run();
  if (fit_command.chosen()) return fit_command.Run();
  return Fail({kExitUsage, "no command given (see --help)"});
}

}  // namespace
}  // namespace jointlimits::cli

int main(int argc, char** argv) {
  try {
    return jointlimits::cli::Main(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "jointlimits: internal error: " << e.what() << "\n";
    return jointlimits::cli::kExitInternal;
  } catch (...) {
    std::cerr << "jointlimits: internal error\n";
    return jointlimits::cli::kExitInternal;
  }
}
