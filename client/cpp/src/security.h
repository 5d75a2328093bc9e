// TLS files, the bearer token and the load-balancing policy of
// ClientOptions, checked and turned into channel credentials and arguments.
#ifndef JOINTLIMITS_CLIENT_SRC_SECURITY_H_
#define JOINTLIMITS_CLIENT_SRC_SECURITY_H_

#include <memory>

#include "absl/status/status.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "jointlimits/client/client.h"

namespace jointlimits::client {

/// With options.tls, replaces `credentials` by TLS ones (and sets the
/// server-name override); checks the token (printable, no spaces: an HTTP/2
/// header value) and the load-balancing policy. INVALID_ARGUMENT naming the
/// option; the token itself is never in the message.
absl::Status ApplySecurityOptions(
    const ClientOptions& options,
    std::shared_ptr<grpc::ChannelCredentials>* credentials,
    grpc::ChannelArguments* args);

}  // namespace jointlimits::client

#endif  // JOINTLIMITS_CLIENT_SRC_SECURITY_H_
