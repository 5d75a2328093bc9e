// The server's resource limits: what one request, one client or the store
// may hold. Each has a flag (server/flags.h); exceeding one is an error that
// names it.
#ifndef JOINTLIMITS_SERVER_LIMITS_H_
#define JOINTLIMITS_SERVER_LIMITS_H_

#include <cstddef>
#include <cstdint>

#include "jointlimits/core/limit_spec.h"

namespace jointlimits::server {

/// The defaults are the flags' defaults; joints and vertices can only be
/// lowered below the core's hard caps (kMaxJointsPerSet, kMaxPolygonVertices).
struct ServerLimits {
  /// `--max-frames-per-batch`: FrameBatch.frame_count above this is
  /// INVALID_ARGUMENT (the batch is rejected, the stream goes on).
  uint32_t max_frames_per_batch = 65536;
  /// `--max-joints-per-set`: a LimitSet with more joints is INVALID_ARGUMENT.
  size_t max_joints_per_set = kMaxJointsPerSet;
  /// `--max-polygon-vertices`: a swing polygon with more vertices is
  /// INVALID_ARGUMENT.
  size_t max_polygon_vertices = kMaxPolygonVertices;
  /// `--max-limit-sets`: a Put that would create a set beyond this many is
  /// RESOURCE_EXHAUSTED (replacing an existing set is always allowed).
  size_t max_limit_sets = 10000;
  /// `--max-streams`: a Stream call opened while this many are open ends at
  /// once with RESOURCE_EXHAUSTED.
  size_t max_streams = 1024;
  /// `--max-subjects-per-stream`: the speed rule keeps the histories of at
  /// most this many (limit set, subject) pairs per Stream call; the least
  /// recently used is dropped first (its next frame is a first frame).
  size_t max_subjects_per_stream = 4096;
  /// `--speed-max-gap-ms`: not a resource limit but the speed rule's gap,
  /// passed with them: a frame more than this after the subject's previous
  /// frame gets no speed verdict (a dropped connection, a lag spike).
  int64_t speed_max_gap_ms = 250;
};

/// The longest FrameBatch.subject accepted, in bytes.
inline constexpr size_t kMaxSubjectBytes = 256;

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_LIMITS_H_
