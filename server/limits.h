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
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_LIMITS_H_
