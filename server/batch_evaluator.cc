#include "server/batch_evaluator.h"

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/speed.h"
#include "wire/convert.h"
#include "wire/names.h"

namespace jointlimits::server {
namespace {

/// `n` elements appended to the (cleared) field without a zero fill: for
/// arrays that Evaluate writes in full.
float* Uninitialized(google::protobuf::RepeatedField<float>* field, size_t n) {
  field->Reserve(static_cast<int>(n));
  return field->AddNAlreadyReserved(static_cast<int>(n));
}

absl::Status Evaluate(const RegistrySnapshot& snapshot,
                      const v1::FrameBatch& batch, v1::FrameResult* result,
                      const ServerLimits& limits, Metrics* metrics,
                      SubjectHistories* histories,
                      const LimitSetEntry** found) {
  result->Clear();
  result->set_seq(batch.seq());
  if (absl::Status s = wire::CheckLimitSetName(batch.limit_set(), "limit_set");
      !s.ok()) {
    return s;
  }
  const LimitSetEntry* entry = snapshot.Find(batch.limit_set());
  *found = entry;
  if (entry == nullptr) {
    return absl::NotFoundError(absl::StrCat("limit_set: limit set \"",
                                            batch.limit_set(), "\" not found"));
  }
  absl::StatusOr<Projection> projection =
      wire::ToProjection(batch.projection());
  if (!projection.ok()) return projection.status();

  const CompiledLimitSet& set = *entry->compiled;
  const uint64_t joints = set.joint_count();
  const uint64_t frames = batch.frame_count();
  if (frames > limits.max_frames_per_batch) {
    return absl::InvalidArgumentError(absl::StrCat(
        "frame_count: ", frames, " frames, at most ",
        limits.max_frames_per_batch,
        " allowed per batch (--max-frames-per-batch); split the batch"));
  }
  const uint64_t want = frames * joints * 4;  // < 2^32 * 2^8 * 4: no overflow
  const uint64_t got = static_cast<uint64_t>(batch.rotations_size());
  if (got != want) {
    return absl::InvalidArgumentError(absl::StrCat(
        "rotations: got ", got, " floats, want frame_count (", frames,
        ") x joints (", joints, ") x 4 = ", want, " for limit set \"",
        entry->name(), "\" version ", entry->version()));
  }

  if (batch.subject().size() > kMaxSubjectBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("subject: is ", batch.subject().size(), " bytes, at most ",
                     kMaxSubjectBytes, " allowed"));
  }
  // The speed rule: a history per (stream, set, subject), or within this
  // one batch (Evaluate). Checked before anything changes.
  SpeedInput speed;
  std::vector<float> local_rotations;
  std::vector<uint8_t> local_status;
  SpeedHistory local;
  const bool timed = batch.frame_time_us_size() > 0;
  if (timed) {
    const SpeedHistory* before =
        histories == nullptr
            ? nullptr
            : histories->Find(entry->name(), batch.subject(), joints);
    if (absl::Status s = CheckFrameTimes(
            batch.frame_time_us().data(),
            static_cast<size_t>(batch.frame_time_us_size()), frames, before);
        !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(s.message(), " (subject \"",
                       absl::CHexEscape(batch.subject()), "\")"));
    }
    if (histories != nullptr) {
      speed.history = histories->Use(entry->name(), batch.subject(), joints);
    } else {
      local_rotations.resize(4 * joints);
      local_status.resize(joints);
      local.rotations = local_rotations.data();
      local.status = local_status.data();
      speed.history = &local;
    }
    speed.frame_time_us = batch.frame_time_us().data();
    speed.max_gap_us = limits.speed_max_gap_ms * 1000;
  }

  const size_t quats = static_cast<size_t>(frames * joints);
  std::string* status = result->mutable_status();
  status->resize(quats);
  EvalOutput out;
  out.status = reinterpret_cast<uint8_t*>(status->data());
  if (batch.report_excess()) {
    out.swing_excess_deg =
        Uninitialized(result->mutable_swing_excess_deg(), quats);
    out.twist_excess_deg =
        Uninitialized(result->mutable_twist_excess_deg(), quats);
  }
  if (batch.report_excess() && timed) {
    out.speed_excess_deg_s =
        Uninitialized(result->mutable_speed_excess_deg_s(), quats);
  }
  if (batch.clamp()) {
    out.clamped = Uninitialized(result->mutable_rotations(), quats * 4);
  }
  EvalInput in;
  in.rotations = batch.rotations().data();
  in.frame_count = static_cast<size_t>(frames);
  in.projection = *projection;
  if (timed) in.speed = &speed;
  uint32_t violating = 0;
  if (metrics == nullptr) {
    if (quats != 0) violating = set.Evaluate(in, out);
  } else {
    BatchCounts counts;
    if (quats != 0) {
      const auto start = std::chrono::steady_clock::now();
      violating = set.Evaluate(in, out);
      counts.kernel_seconds = std::chrono::duration<double>(
                                  std::chrono::steady_clock::now() - start)
                                  .count();
    }
    counts.frames = frames;
    counts.rotations = quats;
    // Only a batch with a frame outside (or timed, for the speed rule) has
    // status bytes to count.
    if (violating != 0 || in.speed != nullptr) {
      counts.outside = CountOutside(out.status, quats);
    }
    metrics->RecordBatch(*entry, counts, out.status);
  }
  result->set_limit_set_version(entry->version());
  result->set_violating_frames(violating);
  return absl::OkStatus();
}

}  // namespace

absl::Status EvaluateBatch(const RegistrySnapshot& snapshot,
                           const v1::FrameBatch& batch, v1::FrameResult* result,
                           const ServerLimits& limits, Metrics* metrics,
                           SubjectHistories* histories) {
  const LimitSetEntry* entry = nullptr;
  absl::Status status =
      Evaluate(snapshot, batch, result, limits, metrics, histories, &entry);
  if (!status.ok() && metrics != nullptr) {
    metrics->RecordBatchError(entry, static_cast<int>(status.code()));
  }
  return status;
}

void SetBatchError(uint64_t seq, const absl::Status& status,
                   v1::FrameResult* result) {
  result->Clear();
  result->set_seq(seq);
  v1::BatchError* error = result->mutable_error();
  error->set_code(static_cast<int32_t>(status.code()));
  error->set_message(std::string{status.message()});
}

}  // namespace jointlimits::server
