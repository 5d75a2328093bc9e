// Lets spdlog (fmt) print absl::string_view, which Debian's Abseil defines as
// its own type rather than as std::string_view.
#ifndef JOINTLIMITS_SERVER_LOG_FORMAT_H_
#define JOINTLIMITS_SERVER_LOG_FORMAT_H_

#include <string_view>

#include "absl/strings/string_view.h"
#include "spdlog/fmt/fmt.h"

#ifndef ABSL_USES_STD_STRING_VIEW
template <>
struct fmt::formatter<absl::string_view> : fmt::formatter<std::string_view> {
  template <typename FormatContext>
  auto format(absl::string_view s, FormatContext& ctx) const {
    return fmt::formatter<std::string_view>::format(
        std::string_view(s.data(), s.size()), ctx);
  }
};
#endif

#endif  // JOINTLIMITS_SERVER_LOG_FORMAT_H_
