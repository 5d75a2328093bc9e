// Limit-set names: what is allowed, checked before any file-system use.
#ifndef JOINTLIMITS_WIRE_NAMES_H_
#define JOINTLIMITS_WIRE_NAMES_H_

#include <cstddef>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace jointlimits::wire {

/// The longest limit-set name.
inline constexpr size_t kMaxLimitSetNameLength = 128;

/// True when `name` matches [A-Za-z0-9][A-Za-z0-9_.-]{0,127}. Such a name is
/// safe as a file name: it cannot be empty, start with a dot, or hold a slash.
bool IsValidLimitSetName(absl::string_view name);

/// OK for a valid name; otherwise INVALID_ARGUMENT naming `field` and quoting
/// (escaped, and shortened when long) the offending name.
absl::Status CheckLimitSetName(absl::string_view name, absl::string_view field);

}  // namespace jointlimits::wire

#endif  // JOINTLIMITS_WIRE_NAMES_H_
