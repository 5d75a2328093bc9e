// Binary LimitSet protos (what PutLimitSet receives) into the converter and
// the compiler: never a crash; a set that compiles evaluates cleanly.
#include <string>

#include "fuzz_support.h"
#include "wire/convert.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  jointlimits::v1::LimitSet proto;
  if (!proto.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto set = jointlimits::CompiledLimitSet::Compile(
      jointlimits::wire::ToLimitSetSpec(proto));
  if (!set.ok()) return 0;
  const size_t j = (*set)->joint_count();
  std::vector<float> q(4 * j * 2);
  for (size_t i = 0; i < q.size(); ++i) {
    q[i] = float((i * 104729) % 17) / 8.0f - 1.0f;
  }
  jointlimits::fuzz::EvaluateAndCheck(**set, q, 2);
  return 0;
}
