#include "server/subject_histories.h"

#include <algorithm>

namespace jointlimits::server {

SubjectHistories::SubjectHistories(size_t max_subjects)
    : max_subjects_(std::max<size_t>(max_subjects, 1)) {}

const SpeedHistory* SubjectHistories::Find(absl::string_view limit_set,
                                           absl::string_view subject,
                                           size_t joints) const {
  auto it = index_.find(Key(limit_set, subject));
  if (it == index_.end() || it->second->joints != joints) return nullptr;
  return &it->second->history;
}

void SubjectHistories::Reset(Entry* e, size_t joints) {
  e->joints = joints;
  e->rotations.assign(4 * joints, 0.0f);
  e->status.assign(joints, 0);
  e->history = SpeedHistory{};
  e->history.rotations = e->rotations.data();
  e->history.status = e->status.data();
}

SpeedHistory* SubjectHistories::Use(absl::string_view limit_set,
                                    absl::string_view subject, size_t joints) {
  auto it = index_.find(Key(limit_set, subject));
  if (it != index_.end()) {
    List::iterator e = it->second;
    order_.splice(order_.begin(), order_, e);
    if (e->joints != joints) Reset(&*e, joints);
    return &e->history;
  }
  if (order_.size() >= max_subjects_) {
    // Reuse the least recently used entry: its strings and buffers keep
    // their capacity.
    List::iterator victim = std::prev(order_.end());
    index_.erase(Key(victim->limit_set, victim->subject));
    order_.splice(order_.begin(), order_, victim);
    ++evictions_;
  } else {
    order_.emplace_front();
  }
  Entry& e = order_.front();
  e.limit_set.assign(limit_set.data(), limit_set.size());
  e.subject.assign(subject.data(), subject.size());
  Reset(&e, joints);
  index_.emplace(Key(e.limit_set, e.subject), order_.begin());
  return &e.history;
}

}  // namespace jointlimits::server
