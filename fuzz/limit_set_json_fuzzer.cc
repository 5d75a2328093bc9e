// Limit-set JSON (protobuf JSON mapping of LimitSet, as the server, CLI and
// clients read it) into the converter and the compiler: never a crash; a set
// that compiles then evaluates cleanly.
#include <google/protobuf/util/json_util.h>

#include <string>

#include "fuzz_support.h"
#include "server/convert.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  jointlimits::v1::LimitSet proto;
  const std::string json(reinterpret_cast<const char*>(data), size);
  if (!google::protobuf::util::JsonStringToMessage(json, &proto).ok()) return 0;
  auto set = jointlimits::CompiledLimitSet::Compile(
      jointlimits::server::ToLimitSetSpec(proto));
  if (!set.ok()) {
    if (set.status().message().empty())
      jointlimits::fuzz::Fail("empty error message", 0);
    return 0;
  }
  const size_t j = (*set)->joint_count();
  std::vector<float> q(4 * j * 3);
  for (size_t i = 0; i < q.size(); ++i)
    q[i] = float((i * 7919) % 13) / 6.0f - 1.0f;
  jointlimits::fuzz::EvaluateAndCheck(**set, q, 3);
  return 0;
}
