// The SIMD cap (SetSimdCap, JOINTLIMITS_SIMD): the best target not above the
// cap, under every other way of choosing one, and a clear error for an
// unknown name.
#include <cstdlib>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"

namespace jointlimits {
namespace {

using ::testing::HasSubstr;

/// Restores the cap the process started with (JOINTLIMITS_SIMD or none).
class SimdCapTest : public ::testing::Test {
 protected:
  void SetUp() override { start_ = SimdCap(); }
  void TearDown() override {
    ASSERT_TRUE(SetSimdCap(start_).ok());
    SetSimdMode(SimdMode::kBest);
  }
  std::string start_;
};

/// Highway target bits of the x86 targets the cap names stop at; on x86 a
/// lower bit is a better target.
int64_t Bit(const std::string& target_name) {
  for (int64_t t = 1; t != 0; t <<= 1) {
    if (target_name == SimdTargetName(t)) return t;
  }
  return 0;
}

TEST_F(SimdCapTest, EachCapGivesTheBestTargetNotAboveIt) {
  ASSERT_TRUE(SetSimdCap("best").ok());
  const std::vector<int64_t> all = AvailableSimdTargets();
  ASSERT_FALSE(all.empty());
  const struct {
    const char* cap;
    const char* stop;  // the best target the cap allows
  } kCaps[] = {{"avx512", "AVX3"}, {"avx3", "AVX3"},   {"avx2", "AVX2"},
               {"sse4", "SSE4"},   {"ssse3", "SSSE3"}, {"scalar", "EMU128"}};
  for (const auto& c : kCaps) {
    SCOPED_TRACE(c.cap);
    ASSERT_TRUE(SetSimdCap(c.cap).ok());
    EXPECT_STREQ(SimdCap(), c.cap);
    std::vector<int64_t> want;
    for (int64_t t : all) {
      if (t >= Bit(c.stop)) want.push_back(t);
    }
    const std::vector<int64_t> got = AvailableSimdTargets();
    if (want.empty()) {  // only the portable target is left
      ASSERT_EQ(got.size(), 1u);
      EXPECT_THAT(std::string(SimdTargetName(got[0])),
                  ::testing::AnyOf("EMU128", "SCALAR"));
    } else {
      EXPECT_EQ(got, want);
    }
    EXPECT_STREQ(ActiveSimdTarget(), SimdTargetName(got.front()));
  }
  ASSERT_TRUE(SetSimdCap("best").ok());
  EXPECT_EQ(AvailableSimdTargets(), all);
  EXPECT_STREQ(ActiveSimdTarget(), SimdTargetName(all.front()));
}

TEST_F(SimdCapTest, ScalarCapLeavesOnlyThePortablePath) {
  ASSERT_TRUE(SetSimdCap("scalar").ok());
  // As strings: AnyOf on two const char* compares the pointers, which are
  // equal only where the compiler merged the literals (not under ASan).
  EXPECT_THAT(std::string(ActiveSimdTarget()),
              ::testing::AnyOf("EMU128", "SCALAR"));
  EXPECT_EQ(AvailableSimdTargets().size(), 1u);
}

TEST_F(SimdCapTest, NamesAreCaseInsensitive) {
  ASSERT_TRUE(SetSimdCap("AVX2").ok());
  EXPECT_STREQ(SimdCap(), "avx2");
  ASSERT_TRUE(SetSimdCap("Scalar").ok());
  EXPECT_STREQ(SimdCap(), "scalar");
}

TEST_F(SimdCapTest, AnUnknownNameIsAClearErrorAndChangesNothing) {
  ASSERT_TRUE(SetSimdCap("sse4").ok());
  const std::string active = ActiveSimdTarget();
  for (const char* bad : {"avx9", "", "avx-2", "avx2 "}) {
    SCOPED_TRACE(bad);
    const absl::Status s = SetSimdCap(bad);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(s.message(), HasSubstr(absl::StrCat("\"", bad, "\"")));
    EXPECT_THAT(s.message(),
                HasSubstr("best, avx512, avx3, avx2, sse4, ssse3, scalar"));
    EXPECT_STREQ(SimdCap(), "sse4");
    EXPECT_EQ(ActiveSimdTarget(), active);
  }
}

TEST_F(SimdCapTest, TheCapHoldsUnderTheScalarModeAndForcedTargets) {
  ASSERT_TRUE(SetSimdCap("avx2").ok());
  SetSimdMode(SimdMode::kScalar);
  // As strings: AnyOf on two const char* compares the pointers, which are
  // equal only where the compiler merged the literals (not under ASan).
  EXPECT_THAT(std::string(ActiveSimdTarget()),
              ::testing::AnyOf("EMU128", "SCALAR"));
  SetSimdMode(SimdMode::kBest);  // back to the best under the cap
  EXPECT_STREQ(ActiveSimdTarget(), SimdTargetName(AvailableSimdTargets()[0]));
  for (int64_t t : AvailableSimdTargets()) {
    ForceSimdTarget(t);
    EXPECT_STREQ(ActiveSimdTarget(), SimdTargetName(t));
  }
  ForceSimdTarget(0);
  EXPECT_STREQ(SimdCap(), "avx2");
}

/// A run capped by JOINTLIMITS_SIMD (make test-simd) must not run uncapped
/// because of a typo: the variable's value was known and is the cap.
TEST(SimdEnvironment, JointlimitsSimdWasApplied) {
  const absl::Status s = SimdEnvironmentStatus();
  EXPECT_TRUE(s.ok()) << s;
  const char* env = std::getenv("JOINTLIMITS_SIMD");
  if (env != nullptr && env[0] != '\0') {
    EXPECT_EQ(SimdCap(), absl::AsciiStrToLower(env));
  } else {
    EXPECT_STREQ(SimdCap(), "best");
  }
}

}  // namespace
}  // namespace jointlimits
