#include "server/grpc_metrics.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"
#include "server/metrics.h"

namespace jointlimits::server {
namespace {

using grpc::experimental::InterceptionHookPoints;

const char* TypeLabel(const google::protobuf::MethodDescriptor& m) {
  if (m.client_streaming() && m.server_streaming()) return "bidi_stream";
  if (m.client_streaming()) return "client_stream";
  if (m.server_streaming()) return "server_stream";
  return "unary";
}

/// One per intercepted call, counting it by GrpcCallMetrics' rules.
class MetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit MetricsInterceptor(const GrpcMetrics::Method* method)
      : call_(method) {}

  void Intercept(
      grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            InterceptionHookPoints::POST_RECV_MESSAGE) &&
        methods->GetRecvMessage() != nullptr) {
      call_.Received();
    }
    if (methods->QueryInterceptionHookPoint(
            InterceptionHookPoints::PRE_SEND_MESSAGE)) {
      call_.Sent();
    }
    if (methods->QueryInterceptionHookPoint(
            InterceptionHookPoints::PRE_SEND_STATUS)) {
      call_.Handled(methods->GetSendStatus().error_code());
    }
    methods->Proceed();
  }

 private:
  GrpcCallMetrics call_;
};

class MetricsInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit MetricsInterceptorFactory(const GrpcMetrics* metrics)
      : metrics_(metrics) {}

  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    const GrpcMetrics::Method* method = metrics_->Find(info->method());
    return method == nullptr || !method->intercepted
               ? nullptr
               : new MetricsInterceptor(method);
  }

 private:
  const GrpcMetrics* metrics_;
};

}  // namespace

const prometheus::Histogram::BucketBoundaries& GrpcMetrics::HandlingBuckets() {
  // go-grpc-prometheus's defaults (Prometheus' DefBuckets, 5 ms to 10 s)
  // with finer ones below: an Evaluate call takes tens of microseconds.
  static const auto* const kBuckets =
      new prometheus::Histogram::BucketBoundaries{
          5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 0.01, 0.025,
          0.05, 0.1,  0.25,   0.5,  1,    2.5,    5,    10};
  return *kBuckets;
}

GrpcMetrics::GrpcMetrics(prometheus::Registry* registry,
                         const std::vector<std::string>& services,
                         const std::vector<std::string>& self_counted) {
  auto& started = prometheus::BuildCounter()
                      .Name("grpc_server_started_total")
                      .Help("Total number of RPCs started on the server.")
                      .Register(*registry);
  auto& handled = prometheus::BuildCounter()
                      .Name("grpc_server_handled_total")
                      .Help(
                          "Total number of RPCs completed on the server, "
                          "regardless of success or failure.")
                      .Register(*registry);
  auto& received = prometheus::BuildCounter()
                       .Name("grpc_server_msg_received_total")
                       .Help(
                           "Total number of RPC stream messages received "
                           "on the server.")
                       .Register(*registry);
  auto& sent = prometheus::BuildCounter()
                   .Name("grpc_server_msg_sent_total")
                   .Help(
                       "Total number of gRPC stream messages sent by the "
                       "server.")
                   .Register(*registry);
  auto& seconds = prometheus::BuildHistogram()
                      .Name("grpc_server_handling_seconds")
                      .Help(
                          "Histogram of response latency (seconds) of gRPC "
                          "that had been application-level handled by the "
                          "server.")
                      .Register(*registry);
  const google::protobuf::DescriptorPool* pool =
      google::protobuf::DescriptorPool::generated_pool();
  for (const std::string& name : services) {
    const google::protobuf::ServiceDescriptor* service =
        pool->FindServiceByName(name);
    if (service == nullptr) continue;
    for (int i = 0; i < service->method_count(); ++i) {
      const google::protobuf::MethodDescriptor& m = *service->method(i);
      const prometheus::Labels labels = {{"grpc_type", TypeLabel(m)},
                                         {"grpc_service", service->full_name()},
                                         {"grpc_method", m.name()}};
      auto method = std::make_unique<Method>();
      method->intercepted = std::find(self_counted.begin(), self_counted.end(),
                                      name) == self_counted.end();
      method->started = &started.Add(labels);
      method->received = &received.Add(labels);
      method->sent = &sent.Add(labels);
      method->seconds = &seconds.Add(labels, HandlingBuckets());
      for (size_t code = 0; code < method->handled.size(); ++code) {
        prometheus::Labels with_code = labels;
        with_code["grpc_code"] = GrpcCodeName(static_cast<int>(code));
        method->handled[code] = &handled.Add(with_code);
      }
      methods_.emplace(absl::StrCat("/", service->full_name(), "/", m.name()),
                       std::move(method));
    }
  }
}

GrpcMetrics::~GrpcMetrics() = default;

const GrpcMetrics::Method* GrpcMetrics::Find(
    absl::string_view full_method) const {
  auto it = methods_.find(full_method);
  return it == methods_.end() ? nullptr : it->second.get();
}

GrpcCallMetrics::GrpcCallMetrics(const GrpcMetrics::Method* method)
    : method_(method),
      start_(method == nullptr ? std::chrono::steady_clock::time_point{}
                               : std::chrono::steady_clock::now()) {
  if (method_ != nullptr) method_->started->Increment();
}

GrpcCallMetrics::~GrpcCallMetrics() { Handled(grpc::StatusCode::CANCELLED); }

void GrpcCallMetrics::Handled(grpc::StatusCode code) {
  if (method_ == nullptr || handled_.exchange(true)) return;
  int index = static_cast<int>(code);
  if (index < 0 || index >= static_cast<int>(method_->handled.size())) {
    index = static_cast<int>(grpc::StatusCode::UNKNOWN);
  }
  method_->handled[index]->Increment();
  method_->seconds->Observe(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_)
          .count());
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
GrpcMetrics::InterceptorFactory() const {
  return std::make_unique<MetricsInterceptorFactory>(this);
}

}  // namespace jointlimits::server
