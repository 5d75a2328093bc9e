// Small helpers shared by the motion-capture commands (import, fit,
// check --bvh).
#ifndef JOINTLIMITS_CLIENT_CLI_COMMAND_SUPPORT_H_
#define JOINTLIMITS_CLIENT_CLI_COMMAND_SUPPORT_H_

#include <iostream>

#include "absl/strings/string_view.h"

namespace jointlimits::cli {

/// Prints `jointlimits: error: MESSAGE` and returns `code`.
inline int CommandError(int code, absl::string_view message) {
  std::cerr << "jointlimits: error: " << message << "\n";
  return code;
}

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CLI_COMMAND_SUPPORT_H_
