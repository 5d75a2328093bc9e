// Evaluates one FrameBatch against one registry snapshot, for both Evaluate
// and Stream.
#ifndef JOINTLIMITS_SERVER_BATCH_EVALUATOR_H_
#define JOINTLIMITS_SERVER_BATCH_EVALUATOR_H_

#include "absl/status/status.h"
#include "jointlimits/v1/jointlimits.pb.h"
#include "server/limits.h"
#include "server/metrics.h"
#include "server/registry.h"
#include "server/subject_histories.h"

namespace jointlimits::server {

/// Checks `batch` (set name, projection, rotations length, subject,
/// timestamps), evaluates it against the set it names in `snapshot` and
/// fills `result`: seq, limit_set_version, status bytes and
/// violating_frames always, the excess arrays when report_excess (speed
/// excess only with timestamps), the clamped rotations when clamp. `result`
/// is cleared first; its buffers are reused, so once they have grown a batch
/// allocates nothing. On error only seq is set and the status says why:
/// INVALID_ARGUMENT (name, projection, frame_count above
/// limits.max_frames_per_batch, rotations length, subject longer than
/// kMaxSubjectBytes, frame_time_us of the wrong count or not increasing) or
/// NOT_FOUND; the subject's history is then unchanged. With `metrics`, the
/// batch is counted (once, whatever its size) or its error is.
///
/// With frame_time_us, the speed rule runs against the subject's history in
/// `histories` (a Stream's) and updates it; without `histories` (Evaluate),
/// within this batch only.
absl::Status EvaluateBatch(const RegistrySnapshot& snapshot,
                           const v1::FrameBatch& batch, v1::FrameResult* result,
                           const ServerLimits& limits = {},
                           Metrics* metrics = nullptr,
                           SubjectHistories* histories = nullptr);

/// Sets `result` to the rejection of batch `seq` with `status`.
void SetBatchError(uint64_t seq, const absl::Status& status,
                   v1::FrameResult* result);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_BATCH_EVALUATOR_H_
