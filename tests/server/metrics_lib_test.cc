// Unit tests of the metrics' and the health service's pieces that traffic
// alone does not reach: the status-byte count, the cap on limit_set labels,
// the health state's life cycle.
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "prometheus/text_serializer.h"
#include "server/catalog.h"
#include "server/health_service.h"
#include "server/metrics.h"
#include "server/registry.h"

namespace jointlimits::server {
namespace {

TEST(CountOutsideTest, MatchesAByteLoopAtEveryLength) {
  std::mt19937 rng(3);
  for (size_t n = 0; n < 70; ++n) {
    std::vector<uint8_t> status(n);
    for (uint8_t& s : status) s = static_cast<uint8_t>(rng() & 0x0f);
    std::array<uint64_t, kOutsideKinds> want{};
    for (uint8_t s : status) {
      for (size_t k = 0; k < kOutsideKinds; ++k) {
        want[k] += (s & kOutsideKindTable[k].status_bit) != 0;
      }
    }
    EXPECT_EQ(CountOutside(status.data(), n), want) << n;
  }
}

std::string Exposition(const Metrics& metrics) {
  return prometheus::TextSerializer().Serialize(metrics.registry()->Collect());
}

std::shared_ptr<LimitSetEntry> Entry(const std::string& name) {
  v1::LimitSet set;
  set.set_name(name);
  auto* joint = set.add_joints();
  joint->set_joint("j");
  joint->mutable_ellipse()->set_half_angle_x_deg(20);
  joint->mutable_ellipse()->set_half_angle_y_deg(20);
  auto entry = CompileEntry(set);
  EXPECT_TRUE(entry.ok()) << entry.status();
  return *entry;
}

TEST(MetricsTest, LimitSetLabelsStopAtTheCap) {
  Registry registry;
  Metrics::Options options;
  options.max_set_labels = 3;
  Metrics metrics(options, &registry, [] { return size_t{0}; });
  BatchCounts counts{.frames = 2, .rotations = 2};
  for (int i = 0; i < 6; ++i) {
    auto entry = Entry(absl::StrCat("s", i));
    metrics.RecordBatch(*entry, counts, nullptr);
    metrics.RecordBatch(*entry, counts, nullptr);  // the cached counters
  }
  const std::string text = Exposition(metrics);
  for (const char* held : {"s0", "s1", "s2"}) {
    EXPECT_NE(text.find(std::string("jointlimits_frames_evaluated_total{"
                                    "limit_set=\"") +
                        held + "\"} 4"),
              std::string::npos)
        << text;
  }
  EXPECT_EQ(text.find("limit_set=\"s3\""), std::string::npos) << text;
  EXPECT_NE(text.find("jointlimits_frames_evaluated_total{limit_set=\"_other\"}"
                      " 12"),
            std::string::npos)
      << text;
}

TEST(HealthStateTest, NotServingUntilToldAndForGoodAfterShutdown) {
  HealthState health({"jointlimits.v1.Constraints"});
  using R = ::grpc::health::v1::HealthCheckResponse;
  EXPECT_EQ(health.Status(""), R::NOT_SERVING);
  EXPECT_EQ(health.Status("jointlimits.v1.Constraints"), R::NOT_SERVING);
  EXPECT_EQ(health.Status("other"), R::SERVICE_UNKNOWN);
  health.SetServing(true);
  EXPECT_EQ(health.Status(""), R::SERVING);
  EXPECT_EQ(health.Status("jointlimits.v1.Constraints"), R::SERVING);
  health.Shutdown();
  EXPECT_EQ(health.Status(""), R::NOT_SERVING);
  health.SetServing(true);
  EXPECT_EQ(health.Status(""), R::NOT_SERVING);
  EXPECT_TRUE(health.shut_down());
}

}  // namespace
}  // namespace jointlimits::server
