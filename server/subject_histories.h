// The speed rule's per-subject histories of one Stream call: a bounded map
// from (limit set, subject) to the subject's last frame, least recently used
// dropped first.
#ifndef JOINTLIMITS_SERVER_SUBJECT_HISTORIES_H_
#define JOINTLIMITS_SERVER_SUBJECT_HISTORIES_H_

#include <cstddef>
#include <cstdint>
#include <list>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/string_view.h"
#include "jointlimits/core/speed.h"

namespace jointlimits::server {

/// Not thread-safe: a Stream evaluates one batch at a time, and only that
/// reaction touches its histories. Memory is bounded by `max_subjects`
/// entries of about kFixedBytes + 17 bytes per joint + the two names
/// (measured: tests/server/subject_histories_test.cc); once full, a new
/// subject reuses the least recently used entry's storage.
class SubjectHistories {
 public:
  /// The history of one subject on one limit set.
  struct Entry {
    std::string limit_set;
    std::string subject;
    size_t joints = 0;  ///< of the set the history was kept for
    std::vector<float> rotations;
    std::vector<uint8_t> status;
    /// Points into rotations and status.
    SpeedHistory history;
  };

  explicit SubjectHistories(size_t max_subjects);
  SubjectHistories(const SubjectHistories&) = delete;
  SubjectHistories& operator=(const SubjectHistories&) = delete;

  /// The subject's history, or nullptr; does not change the order of use.
  /// A history kept for a set of a different joint count (the set was
  /// replaced) counts as none.
  const SpeedHistory* Find(absl::string_view limit_set,
                           absl::string_view subject, size_t joints) const;

  /// The subject's history, made the most recently used; created empty (no
  /// frame yet) when there is none, dropping the least recently used one
  /// when max_subjects are held; emptied and resized when it was kept for a
  /// set of a different joint count.
  SpeedHistory* Use(absl::string_view limit_set, absl::string_view subject,
                    size_t joints);

  size_t size() const { return order_.size(); }
  size_t max_subjects() const { return max_subjects_; }
  /// Subjects dropped to make room, since construction.
  uint64_t evictions() const { return evictions_; }

 private:
  using Key = std::pair<absl::string_view, absl::string_view>;
  using List = std::list<Entry>;

  static void Reset(Entry* e, size_t joints);

  const size_t max_subjects_;
  /// Most recently used first.
  List order_;
  /// Keys point into the entries' own strings (list nodes do not move).
  absl::flat_hash_map<Key, List::iterator> index_;
  uint64_t evictions_ = 0;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_SUBJECT_HISTORIES_H_
