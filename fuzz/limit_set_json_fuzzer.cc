// Limit-set JSON (the limit-set file format, as the server, CLI and clients
// read it: wire/limit_set_file.h) into the converter and the compiler: never
// a crash; a set that compiles then evaluates cleanly.
#include <string>

#include "fuzz_support.h"
#include "wire/convert.h"
#include "wire/limit_set_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto proto = jointlimits::wire::ParseLimitSetJson(
      absl::string_view(reinterpret_cast<const char*>(data), size));
  if (!proto.ok()) return 0;
  auto set = jointlimits::CompiledLimitSet::Compile(
      jointlimits::wire::ToLimitSetSpec(*proto));
  if (!set.ok()) {
    if (set.status().message().empty()) {
      jointlimits::fuzz::Fail("empty error message", 0);
    }
    return 0;
  }
  const size_t j = (*set)->joint_count();
  std::vector<float> q(4 * j * 3);
  for (size_t i = 0; i < q.size(); ++i) {
    q[i] = float((i * 7919) % 13) / 6.0f - 1.0f;
  }
  jointlimits::fuzz::EvaluateAndCheck(**set, q, 3);
  return 0;
}
