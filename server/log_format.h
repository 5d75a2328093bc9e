// Lets spdlog (fmt) print absl::string_view, which Debian's Abseil defines as
// its own type rather than as std::string_view; and LogText, which makes text
// the server did not write itself safe to put in a log line.
#ifndef JOINTLIMITS_SERVER_LOG_FORMAT_H_
#define JOINTLIMITS_SERVER_LOG_FORMAT_H_

#include <cstddef>
#include <string>
#include <string_view>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "spdlog/fmt/fmt.h"

namespace jointlimits::server {

/// Text from outside the server (a client's names and messages, a file's
/// name, a parser's message quoting a file's bytes), made fit for one log
/// line: newlines, NULs and every other control or non-ASCII byte, quotes and
/// backslashes C-escaped (absl::CHexEscape), so that one event stays on one
/// line and cannot forge others. At most `max_bytes` bytes of escaped text,
/// cut between escape sequences, then "..." when cut.
inline std::string LogText(absl::string_view text, size_t max_bytes = 512) {
  // Escaping makes text longer, never shorter: no more input can fit.
  std::string out = absl::CHexEscape(text.substr(0, max_bytes));
  bool cut = text.size() > max_bytes;
  if (out.size() > max_bytes) {
    size_t end = 0;  // the end of the last whole escape sequence that fits
    for (size_t i = 0; i < out.size();) {
      size_t len = 1;
      if (out[i] == '\\') {
        len = (i + 1 < out.size() && out[i + 1] == 'x') ? 4 : 2;
      }
      if (i + len > max_bytes) break;
      i += len;
      end = i;
    }
    out.resize(end);
    cut = true;
  }
  if (cut) absl::StrAppend(&out, "...");
  return out;
}

/// A path for a log line: LogText with room for PATH_MAX.
inline std::string LogPath(absl::string_view path) {
  return LogText(path, 4096);
}

}  // namespace jointlimits::server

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
