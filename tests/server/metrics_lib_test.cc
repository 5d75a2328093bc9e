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
#include "server/grpc_metrics.h"
#include "server/health_service.h"
#include "server/metrics.h"
#include "server/registry.h"

namespace jointlimits::server {
namespace {

std::array<uint64_t, kOutsideKinds> CountByByte(
    const std::vector<uint8_t>& status) {
  std::array<uint64_t, kOutsideKinds> want{};
  for (uint8_t s : status) {
    for (size_t k = 0; k < kOutsideKinds; ++k) {
      want[k] += (s & kOutsideKindTable[k].status_bit) != 0;
    }
  }
  return want;
}

TEST(CountOutsideTest, MatchesAByteLoopAtEveryLength) {
  std::mt19937 rng(3);
  std::vector<size_t> lengths;
  for (size_t n = 0; n < 70; ++n) lengths.push_back(n);
  // Around the 255-word sums and past several of them.
  for (size_t n : {2032, 2039, 2040, 2041, 2048, 4080, 4081, 7681}) {
    lengths.push_back(n);
  }
  for (size_t n : lengths) {
    std::vector<uint8_t> status(n);
    for (uint8_t& s : status) s = static_cast<uint8_t>(rng() & 0x1f);
    EXPECT_EQ(CountOutside(status.data(), n), CountByByte(status)) << n;
    // Every bit set: the byte lanes at their fullest.
    std::vector<uint8_t> full(n, 0xff);
    EXPECT_EQ(CountOutside(full.data(), n), CountByByte(full)) << n;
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

double Value(const prometheus::Registry& registry, const std::string& name,
             const std::string& method, const std::string& code = "") {
  for (const prometheus::MetricFamily& family : registry.Collect()) {
    if (family.name != name) continue;
    for (const prometheus::ClientMetric& metric : family.metric) {
      bool match = true;
      bool has_code = false;
      for (const prometheus::ClientMetric::Label& label : metric.label) {
        if (label.name == "grpc_method") match &= label.value == method;
        if (label.name == "grpc_code") {
          has_code = true;
          match &= label.value == code;
        }
      }
      if (!match || has_code != !code.empty()) continue;
      return family.type == prometheus::MetricType::Histogram
                 ? static_cast<double>(metric.histogram.sample_count)
                 : metric.counter.value;
    }
  }
  ADD_FAILURE() << "no " << name << " for " << method << " " << code;
  return -1;
}

TEST(GrpcCallMetricsTest, CountsAsTheInterceptorDoes) {
  prometheus::Registry registry;
  GrpcMetrics grpc_metrics(&registry, {"jointlimits.v1.Constraints"},
                           {"jointlimits.v1.Constraints"});
  const GrpcMetrics::Method* stream =
      grpc_metrics.Find("/jointlimits.v1.Constraints/Stream");
  ASSERT_NE(stream, nullptr);
  EXPECT_FALSE(stream->intercepted);
  EXPECT_EQ(grpc_metrics.Find("/jointlimits.v1.Constraints/Nope"), nullptr);
  {
    GrpcCallMetrics call(stream);
    call.Received();
    call.Received();
    call.Sent();
    call.Handled(grpc::StatusCode::NOT_FOUND);
    call.Handled(grpc::StatusCode::OK);  // only the first status counts
  }
  { GrpcCallMetrics never_finished(stream); }  // counts as Canceled
  { GrpcCallMetrics off; }                     // counts nothing
  const std::string m = "Stream";
  EXPECT_EQ(Value(registry, "grpc_server_started_total", m), 2);
  EXPECT_EQ(Value(registry, "grpc_server_msg_received_total", m), 2);
  EXPECT_EQ(Value(registry, "grpc_server_msg_sent_total", m), 1);
  EXPECT_EQ(Value(registry, "grpc_server_handled_total", m, "NotFound"), 1);
  EXPECT_EQ(Value(registry, "grpc_server_handled_total", m, "OK"), 0);
  EXPECT_EQ(Value(registry, "grpc_server_handled_total", m, "Canceled"), 1);
  EXPECT_EQ(Value(registry, "grpc_server_handling_seconds", m), 2);
  EXPECT_EQ(Value(registry, "grpc_server_started_total", "Evaluate"), 0);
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
