#include "wire/names.h"

#include <string>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"

namespace jointlimits::wire {
namespace {

bool IsAlnum(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
         (c >= '0' && c <= '9');
}

}  // namespace

bool IsValidLimitSetName(absl::string_view name) {
  if (name.empty() || name.size() > kMaxLimitSetNameLength) return false;
  if (!IsAlnum(name[0])) return false;
  for (char c : name.substr(1)) {
    if (!IsAlnum(c) && c != '_' && c != '.' && c != '-') return false;
  }
  return true;
}

absl::Status CheckLimitSetName(absl::string_view name,
                               absl::string_view field) {
  if (IsValidLimitSetName(name)) return absl::OkStatus();
  if (name.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": the limit set name is empty"));
  }
  constexpr size_t kShown = 64;
  std::string shown = absl::CHexEscape(name.substr(0, kShown));
  if (name.size() > kShown) absl::StrAppend(&shown, "...");
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": \"", shown, "\" (", name.size(),
                   " bytes) is not a valid limit set name: it must match "
                   "[A-Za-z0-9][A-Za-z0-9_.-]{0,127}"));
}

}  // namespace jointlimits::wire
