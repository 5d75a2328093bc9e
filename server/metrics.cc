#include "server/metrics.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"
#include "prometheus/gauge.h"

namespace jointlimits::server {

/// Per limit-set name: its series, kept for the life of the process (a
/// counter must not go away and come back while Prometheus scrapes it).
struct Metrics::SetCounters {
  std::string label;
  prometheus::Counter* frames = nullptr;
  prometheus::Counter* rotations = nullptr;
  std::array<prometheus::Counter*, kOutsideKinds> outside{};
  absl::flat_hash_map<int, prometheus::Counter*> errors;
  /// Joint name -> its counters by kind (per_joint only).
  absl::flat_hash_map<std::string,
                      std::array<prometheus::Counter*, kOutsideKinds>>
      joints;
};

struct EntryMetrics {
  prometheus::Counter* frames = nullptr;
  prometheus::Counter* rotations = nullptr;
  std::array<prometheus::Counter*, kOutsideKinds> outside{};
  /// By joint index of the entry's set (per_joint only).
  std::vector<std::array<prometheus::Counter*, kOutsideKinds>> joints;
};

namespace {

constexpr uint64_t kByteOnes = 0x0101010101010101ull;

/// The position of each kind's status bit (one bit each).
constexpr std::array<int, kOutsideKinds> OutsideShifts() {
  std::array<int, kOutsideKinds> shift{};
  for (size_t k = 0; k < kOutsideKinds; ++k) {
    shift[k] = std::countr_zero(kOutsideKindTable[k].status_bit);
  }
  return shift;
}
constexpr std::array<int, kOutsideKinds> kOutsideShift = OutsideShifts();
static_assert([] {
  for (const OutsideKind& kind : kOutsideKindTable) {
    if (std::popcount(kind.status_bit) != 1) return false;
  }
  return true;
}());

/// The sum of the 8 bytes of `lanes`: pairs into 16-bit lanes (each at
/// most 510), then the four added by one multiply into the top 16 bits.
constexpr uint64_t SumBytes(uint64_t lanes) {
  constexpr uint64_t kEvenBytes = 0x00ff00ff00ff00ffull;
  const uint64_t pairs = (lanes & kEvenBytes) + ((lanes >> 8) & kEvenBytes);
  return (pairs * 0x0001000100010001ull) >> 48;
}

/// The gauges and counters read when scraped: the registry's size, the open
/// streams and the process's CPU, memory and file descriptors (the
/// standard process_* names of the Prometheus client libraries).
class LiveCollectable final : public prometheus::Collectable {
 public:
  LiveCollectable(const Registry* registry,
                  std::function<size_t()> open_streams)
      : registry_(registry),
        open_streams_(std::move(open_streams)),
        start_time_s_(ProcessStartTime()) {}

  std::vector<prometheus::MetricFamily> Collect() const override {
    std::vector<prometheus::MetricFamily> out;
    Add(&out, "jointlimits_limit_sets", "Limit sets held.",
        prometheus::MetricType::Gauge,
        static_cast<double>(registry_->Current()->sets.size()));
    Add(&out, "jointlimits_streams_open", "Stream calls open.",
        prometheus::MetricType::Gauge,
        static_cast<double>(open_streams_ ? open_streams_() : 0));
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    const auto seconds = [](const timeval& t) {
      return static_cast<double>(t.tv_sec) + t.tv_usec * 1e-6;
    };
    Add(&out, "process_cpu_seconds_total",
        "Total user and system CPU time spent in seconds.",
        prometheus::MetricType::Counter,
        seconds(usage.ru_utime) + seconds(usage.ru_stime));
    int64_t pages_total = 0, pages_resident = 0;
    {
      std::ifstream statm("/proc/self/statm");
      statm >> pages_total >> pages_resident;
    }
    const double page = static_cast<double>(sysconf(_SC_PAGESIZE));
    Add(&out, "process_resident_memory_bytes", "Resident memory size in bytes.",
        prometheus::MetricType::Gauge, pages_resident * page);
    Add(&out, "process_virtual_memory_bytes", "Virtual memory size in bytes.",
        prometheus::MetricType::Gauge, pages_total * page);
    if (start_time_s_ > 0) {
      Add(&out, "process_start_time_seconds",
          "Start time of the process since unix epoch in seconds.",
          prometheus::MetricType::Gauge, start_time_s_);
    }
    std::error_code ec;
    size_t fds = 0;
    for (std::filesystem::directory_iterator it("/proc/self/fd", ec), end;
         !ec && it != end; it.increment(ec)) {
      ++fds;
    }
    Add(&out, "process_open_fds", "Number of open file descriptors.",
        prometheus::MetricType::Gauge, static_cast<double>(fds));
    rlimit files{};
    if (getrlimit(RLIMIT_NOFILE, &files) == 0) {
      Add(&out, "process_max_fds", "Maximum number of open file descriptors.",
          prometheus::MetricType::Gauge, static_cast<double>(files.rlim_cur));
    }
    return out;
  }

 private:
  static void Add(std::vector<prometheus::MetricFamily>* out, const char* name,
                  const char* help, prometheus::MetricType type, double value) {
    prometheus::MetricFamily family;
    family.name = name;
    family.help = help;
    family.type = type;
    prometheus::ClientMetric metric;
    if (type == prometheus::MetricType::Counter) {
      metric.counter.value = value;
    } else {
      metric.gauge.value = value;
    }
    family.metric.push_back(std::move(metric));
    out->push_back(std::move(family));
  }

  /// From /proc: the boot time plus the process's start in clock ticks
  /// after boot (field 22 of /proc/self/stat); 0 when unreadable.
  static double ProcessStartTime() {
    std::ifstream stat_file("/proc/self/stat");
    std::string stat((std::istreambuf_iterator<char>(stat_file)),
                     std::istreambuf_iterator<char>());
    const size_t paren = stat.rfind(')');
    if (paren == std::string::npos) return 0;
    std::istringstream fields(stat.substr(paren + 2));
    std::string field;
    // Field 3 (state) is the first after the command; 22 is starttime.
    for (int i = 3; i < 22 && (fields >> field); ++i) {
    }
    uint64_t start_ticks = 0;
    if (!(fields >> start_ticks)) return 0;
    std::ifstream proc_stat("/proc/stat");
    std::string key;
    uint64_t boot = 0;
    while (proc_stat >> key) {
      if (key == "btime") {
        proc_stat >> boot;
        break;
      }
    }
    if (boot == 0) return 0;
    return static_cast<double>(boot) +
           static_cast<double>(start_ticks) / sysconf(_SC_CLK_TCK);
  }

  const Registry* registry_;
  std::function<size_t()> open_streams_;
  double start_time_s_;
};

}  // namespace

std::array<uint64_t, kOutsideKinds> CountOutside(const uint8_t* status,
                                                 size_t n) {
  // Each kind's bit moved to bit 0 of its byte and added bytewise into one
  // word of 8 byte lanes (shift, and, add per word and kind: no popcount,
  // which a baseline x86-64 build calls out of line), the lanes summed
  // every 255 words, before one could pass 255.
  constexpr size_t kMaxWordsPerSum = 255;
  std::array<uint64_t, kOutsideKinds> count{};
  size_t i = 0;
  while (n - i >= 8) {
    const size_t words = std::min((n - i) / 8, kMaxWordsPerSum);
    std::array<uint64_t, kOutsideKinds> lanes{};
    for (size_t w = 0; w < words; ++w, i += 8) {
      uint64_t word;
      std::memcpy(&word, status + i, 8);
      for (size_t k = 0; k < kOutsideKinds; ++k) {
        lanes[k] += (word >> kOutsideShift[k]) & kByteOnes;
      }
    }
    for (size_t k = 0; k < kOutsideKinds; ++k) count[k] += SumBytes(lanes[k]);
  }
  for (; i < n; ++i) {
    for (size_t k = 0; k < kOutsideKinds; ++k) {
      count[k] += (status[i] >> kOutsideShift[k]) & 1;
    }
  }
  return count;
}

const char* GrpcCodeName(int code) {
  static constexpr const char* kNames[] = {"OK",
                                           "Canceled",
                                           "Unknown",
                                           "InvalidArgument",
                                           "DeadlineExceeded",
                                           "NotFound",
                                           "AlreadyExists",
                                           "PermissionDenied",
                                           "ResourceExhausted",
                                           "FailedPrecondition",
                                           "Aborted",
                                           "OutOfRange",
                                           "Unimplemented",
                                           "Internal",
                                           "Unavailable",
                                           "DataLoss",
                                           "Unauthenticated"};
  if (code < 0 || code >= static_cast<int>(std::size(kNames))) {
    return "Unknown";
  }
  return kNames[code];
}

const prometheus::Histogram::BucketBoundaries& Metrics::KernelBuckets() {
  // 1 us to 0.5 s: a 30-joint frame costs about 0.2 us, a batch of the
  // largest size allowed a few tens of ms.
  static const auto* const kBuckets =
      new prometheus::Histogram::BucketBoundaries{
          1e-6, 2.5e-6, 5e-6, 1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4,
          1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 5e-2, 0.1,  0.25,   0.5};
  return *kBuckets;
}

Metrics::Metrics(const Options& options, const Registry* registry,
                 std::function<size_t()> open_streams)
    : options_(options),
      registry_(std::make_shared<prometheus::Registry>()),
      live_(
          std::make_shared<LiveCollectable>(registry, std::move(open_streams))),
      frames_(prometheus::BuildCounter()
                  .Name("jointlimits_frames_evaluated_total")
                  .Help("Frames evaluated, by limit set.")
                  .Register(*registry_)),
      rotations_(prometheus::BuildCounter()
                     .Name("jointlimits_rotations_evaluated_total")
                     .Help("Rotations (frames x joints) evaluated, by limit "
                           "set.")
                     .Register(*registry_)),
      outside_(prometheus::BuildCounter()
                   .Name("jointlimits_rotations_outside_total")
                   .Help("Rotations found outside their limit, by limit set "
                         "and kind (swing, twist, speed: faster than "
                         "max_speed_deg_s); a rotation outside in several "
                         "counts once in each.")
                   .Register(*registry_)),
      joint_outside_(prometheus::BuildCounter()
                         .Name("jointlimits_joint_rotations_outside_total")
                         .Help("Rotations outside their limit, by limit set, "
                               "joint and kind (--metrics-per-joint).")
                         .Register(*registry_)),
      batch_errors_(prometheus::BuildCounter()
                        .Name("jointlimits_batch_errors_total")
                        .Help("Batches rejected (an Evaluate call's error, or "
                              "a Stream batch's), by limit set (\"\": a set "
                              "not held) and gRPC code.")
                        .Register(*registry_)),
      writes_(prometheus::BuildCounter()
                  .Name("jointlimits_store_writes_total")
                  .Help("Put and Delete calls that reached the store, by op "
                        "and result (ok or the gRPC code).")
                  .Register(*registry_)),
      reloads_(prometheus::BuildCounter()
                   .Name("jointlimits_read_only_reloads_total")
                   .Help("Polls of --read-only-dir that changed the sets "
                         "(ok) or met a file they could not take or a "
                         "directory they could not list (error).")
                   .Register(*registry_)),
      kernel_seconds_(prometheus::BuildHistogram()
                          .Name("jointlimits_kernel_seconds")
                          .Help("Time the evaluation kernel took per batch.")
                          .Register(*registry_)
                          .Add({}, KernelBuckets())),
      reloads_ok_(reloads_.Add({{"result", "ok"}})),
      reloads_error_(reloads_.Add({{"result", "error"}})) {
  prometheus::BuildGauge()
      .Name("jointlimits_build_info")
      .Help(
          "Always 1: the server's version and the instruction set its "
          "kernel runs.")
      .Register(*registry_)
      .Add({{"version", options_.version}, {"simd_target", ActiveSimdTarget()}})
      .Set(1);
  for (const char* op : {"put", "delete"}) {
    writes_.Add({{"op", op}, {"result", "ok"}});
  }
}

Metrics::~Metrics() = default;

Metrics::SetCounters& Metrics::SetLocked(absl::string_view name) {
  auto it = sets_.find(name);
  if (it != sets_.end()) return *it->second;
  // Past the cap every new name shares one series.
  std::string label(name);
  if (sets_.size() >= options_.max_set_labels && name != "_other") {
    return SetLocked("_other");
  }
  auto counters = std::make_unique<SetCounters>();
  counters->label = label;
  counters->frames = &frames_.Add({{"limit_set", label}});
  counters->rotations = &rotations_.Add({{"limit_set", label}});
  for (size_t k = 0; k < kOutsideKinds; ++k) {
    counters->outside[k] = &outside_.Add(
        {{"limit_set", label}, {"kind", kOutsideKindTable[k].label}});
  }
  SetCounters& ref = *counters;
  sets_.emplace(label, std::move(counters));
  return ref;
}

const EntryMetrics& Metrics::For(const LimitSetEntry& entry) {
  if (const EntryMetrics* m = entry.metrics.load(std::memory_order_acquire)) {
    return *m;
  }
  absl::MutexLock lock(&mu_);
  if (const EntryMetrics* m = entry.metrics.load(std::memory_order_acquire)) {
    return *m;
  }
  SetCounters& set = SetLocked(entry.name());
  auto m = std::make_shared<EntryMetrics>();
  m->frames = set.frames;
  m->rotations = set.rotations;
  m->outside = set.outside;
  if (options_.per_joint) {
    for (const std::string& joint : entry.compiled->joint_names()) {
      auto [it, added] = set.joints.try_emplace(joint);
      if (added) {
        for (size_t k = 0; k < kOutsideKinds; ++k) {
          it->second[k] =
              &joint_outside_.Add({{"limit_set", set.label},
                                   {"joint", joint},
                                   {"kind", kOutsideKindTable[k].label}});
        }
      }
      m->joints.push_back(it->second);
    }
  }
  const EntryMetrics* raw = m.get();
  entry.metrics_owner = std::move(m);
  entry.metrics.store(raw, std::memory_order_release);
  return *raw;
}

void Metrics::RecordBatch(const LimitSetEntry& entry, const BatchCounts& counts,
                          const uint8_t* status) {
  const EntryMetrics& m = For(entry);
  m.frames->Increment(static_cast<double>(counts.frames));
  m.rotations->Increment(static_cast<double>(counts.rotations));
  for (size_t k = 0; k < kOutsideKinds; ++k) {
    if (counts.outside[k] != 0) {
      m.outside[k]->Increment(static_cast<double>(counts.outside[k]));
    }
  }
  kernel_seconds_.Observe(counts.kernel_seconds);
  uint64_t any_outside = 0;
  for (const uint64_t n : counts.outside) any_outside |= n;
  if (!m.joints.empty() && status != nullptr && any_outside != 0) {
    const size_t joints = m.joints.size();  // <= kMaxJointsPerSet
    std::array<std::array<uint32_t, kOutsideKinds>, kMaxJointsPerSet>
        per_joint{};
    for (size_t i = 0, j = 0; i < counts.rotations; ++i) {
      for (size_t k = 0; k < kOutsideKinds; ++k) {
        per_joint[j][k] += (status[i] & kOutsideKindTable[k].status_bit) != 0;
      }
      if (++j == joints) j = 0;
    }
    for (size_t j = 0; j < joints; ++j) {
      for (size_t k = 0; k < kOutsideKinds; ++k) {
        if (per_joint[j][k] != 0) m.joints[j][k]->Increment(per_joint[j][k]);
      }
    }
  }
}

void Metrics::RecordBatchError(const LimitSetEntry* entry, int code) {
  absl::MutexLock lock(&mu_);
  absl::flat_hash_map<int, prometheus::Counter*>* errors = &unknown_set_errors_;
  std::string label;
  if (entry != nullptr) {
    SetCounters& set = SetLocked(entry->name());
    errors = &set.errors;
    label = set.label;
  }
  prometheus::Counter*& counter = (*errors)[code];
  if (counter == nullptr) {
    counter = &batch_errors_.Add(
        {{"limit_set", label}, {"code", GrpcCodeName(code)}});
  }
  counter->Increment();
}

void Metrics::RecordWrite(absl::string_view op, int code) {
  writes_
      .Add({{"op", std::string{op}},
            {"result", code == 0 ? "ok" : GrpcCodeName(code)}})
      .Increment();
}

void Metrics::RecordReload(bool ok) {
  (ok ? reloads_ok_ : reloads_error_).Increment();
}

absl::StatusOr<std::unique_ptr<MetricsEndpoint>> MetricsEndpoint::Start(
    const std::string& address, const Metrics& metrics) {
  std::unique_ptr<prometheus::Exposer> exposer;
  try {
    exposer = std::make_unique<prometheus::Exposer>(address, 2);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat(
        "cannot serve metrics on ", address,
        " (--metrics-listen): the address is in use or not this machine's "
        "(",
        e.what(), "); give another host:port, or `off`"));
  }
  exposer->RegisterCollectable(metrics.registry());
  exposer->RegisterCollectable(metrics.live());
  const std::vector<int> ports = exposer->GetListeningPorts();
  if (ports.empty()) {
    return absl::UnavailableError(
        absl::StrCat("cannot serve metrics on ", address,
                     " (--metrics-listen): no port was bound"));
  }
  return std::unique_ptr<MetricsEndpoint>(
      new MetricsEndpoint(std::move(exposer), ports.front()));
}

}  // namespace jointlimits::server
