// The service's Prometheus metrics (prometheus-cpp): what was evaluated, how
// much of it was outside, what failed, and the state of the process; served
// in the Prometheus text format on `--metrics-listen`.
#ifndef JOINTLIMITS_SERVER_METRICS_H_
#define JOINTLIMITS_SERVER_METRICS_H_

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "jointlimits/core/evaluate.h"
#include "prometheus/counter.h"
#include "prometheus/exposer.h"
#include "prometheus/family.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"
#include "server/registry.h"

namespace jointlimits::server {

/// A kind of rotation outside its limit: the `kind` label of
/// jointlimits_rotations_outside_total and the status-byte bit it counts.
struct OutsideKind {
  const char* label;
  uint8_t status_bit;
};
/// Every kind counted, one line each.
inline constexpr OutsideKind kOutsideKindTable[] = {
    {"swing", kStatusSwingOutside},
    {"twist", kStatusTwistOutside},
    {"speed", kStatusTooFast},
};
inline constexpr size_t kOutsideKinds = std::size(kOutsideKindTable);

/// What one evaluated batch adds to the counters.
struct BatchCounts {
  uint64_t frames = 0;
  uint64_t rotations = 0;
  std::array<uint64_t, kOutsideKinds> outside{};
  /// The kernel's wall time for the batch, in seconds.
  double kernel_seconds = 0;
};

/// Counts the status bytes with each kind's bit set, 8 bytes at a time (a
/// popcount per word and kind, no branch per byte).
std::array<uint64_t, kOutsideKinds> CountOutside(const uint8_t* status,
                                                 size_t n);

/// The gRPC name of a status code as go-grpc-prometheus and the Go API spell
/// it in the `grpc_code` label: "OK", "Canceled", "InvalidArgument", ...
const char* GrpcCodeName(int code);

/// The counters of one limit-set version, made on its first batch.
struct EntryMetrics;

/// Every metric the service exports. Label cardinality is bounded:
///  - `limit_set`: the name of a set held when the batch ran; a batch naming
///    no held set counts under limit_set="" (so client-made names never
///    become labels). At most `max_set_labels` distinct names get their own
///    series; later names (after deletes and new names) share
///    limit_set="_other".
///  - `kind`: swing, twist. `code`: a gRPC status code name. `op`: put,
///    delete. `result`: ok or a code name (writes), ok or error (reloads).
///  - `joint` (only with per_joint): the joints of the labelled sets (at most
///    256 each).
/// Counters are added once per batch, never per quaternion.
class Metrics {
 public:
  struct Options {
    /// Distinct limit_set label values, at most (the rest: "_other").
    size_t max_set_labels = 10000;
    /// jointlimits_joint_rotations_outside_total{limit_set, joint, kind}.
    bool per_joint = false;
    /// The `version` of jointlimits_build_info.
    std::string version;
  };
  /// `registry` (the server's limit sets) and `open_streams` are read at
  /// every scrape for the limit-set and stream gauges; both must outlive
  /// this.
  Metrics(const Options& options, const Registry* registry,
          std::function<size_t()> open_streams);
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  /// A batch evaluated against `entry`. `status` (counts.rotations bytes) is
  /// only read with per_joint, for the per-joint counters.
  void RecordBatch(const LimitSetEntry& entry, const BatchCounts& counts,
                   const uint8_t* status);
  /// A batch rejected with `code`; `entry` is the set it named when held,
  /// else null.
  void RecordBatchError(const LimitSetEntry* entry, int code);
  /// A store write (`op` "put" or "delete") that ended with `code` (0: OK).
  void RecordWrite(absl::string_view op, int code);
  /// A read-only directory poll that changed the sets (`ok`) or found a
  /// file it could not take or a directory it could not list (`!ok`).
  void RecordReload(bool ok);

  /// Every metric: for an Exposer, and for tests.
  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }
  /// The collectable of the gauges read at scrape time (limit sets, open
  /// streams, process CPU, memory, start time, file descriptors).
  std::shared_ptr<prometheus::Collectable> live() const { return live_; }

  /// The histogram buckets (seconds) of jointlimits_kernel_seconds.
  static const prometheus::Histogram::BucketBoundaries& KernelBuckets();

 private:
  /// The entry's counters, made (under mu_) on its first batch.
  const EntryMetrics& For(const LimitSetEntry& entry);
  struct SetCounters;
  SetCounters& SetLocked(absl::string_view name)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const Options options_;
  std::shared_ptr<prometheus::Registry> registry_;
  std::shared_ptr<prometheus::Collectable> live_;
  prometheus::Family<prometheus::Counter>& frames_;
  prometheus::Family<prometheus::Counter>& rotations_;
  prometheus::Family<prometheus::Counter>& outside_;
  prometheus::Family<prometheus::Counter>& joint_outside_;
  prometheus::Family<prometheus::Counter>& batch_errors_;
  prometheus::Family<prometheus::Counter>& writes_;
  prometheus::Family<prometheus::Counter>& reloads_;
  prometheus::Histogram& kernel_seconds_;
  prometheus::Counter& reloads_ok_;
  prometheus::Counter& reloads_error_;

  absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::unique_ptr<SetCounters>> sets_
      ABSL_GUARDED_BY(mu_);
  /// Errors of batches that named no held set, by code.
  absl::flat_hash_map<int, prometheus::Counter*> unknown_set_errors_
      ABSL_GUARDED_BY(mu_);
};

/// The HTTP endpoint of `--metrics-listen`: GET /metrics in the Prometheus
/// text format (prometheus-cpp's Exposer, on civetweb).
class MetricsEndpoint {
 public:
  /// Listens on `address` (host:port; port 0 picks a free one). An error
  /// naming the address when it cannot be bound (in use, bad host).
  static absl::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(
      const std::string& address, const Metrics& metrics);
  /// The port listened on.
  int port() const { return port_; }

 private:
  explicit MetricsEndpoint(std::unique_ptr<prometheus::Exposer> exposer,
                           int port)
      : exposer_(std::move(exposer)), port_(port) {}
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_METRICS_H_
