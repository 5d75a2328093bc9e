// How the server listens: TLS (mutual when asked), or plaintext only where
// that is safe or asked for; and the HTTP/2 keepalive policy.
#ifndef JOINTLIMITS_SERVER_TRANSPORT_H_
#define JOINTLIMITS_SERVER_TRANSPORT_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
#include "server/flags.h"

namespace jointlimits::server {

/// True when the gRPC listen address `listen` can be reached only from this
/// machine: an IPv4 address in 127.0.0.0/8, [::1] (or ::ffff:127.x.x.x),
/// `localhost`, or a unix: socket. Wildcards, other addresses and other host
/// names are not (a name may resolve anywhere).
bool IsLoopbackAddress(absl::string_view listen);

/// The rule for plaintext: TLS when `--tls-cert` is given; otherwise
/// plaintext, which needs `--plaintext` unless the listen address is
/// loopback. INVALID_ARGUMENT (a usage error) when neither holds, or when
/// both `--plaintext` and `--tls-cert` are given.
absl::Status CheckTransportFlags(const ServerFlags& flags);

/// The credentials to listen with, and a description for the log.
struct ListenCredentials {
  std::shared_ptr<grpc::ServerCredentials> credentials;
  std::string description;
};

/// TLS credentials from `--tls-cert`/`--tls-key` (and `--tls-client-ca`:
/// clients must present a certificate that CA signed, or the handshake
/// fails), reread every `--reload-interval-s` (whole seconds, at least 1) so
/// renewed certificates take effect without a restart; or insecure ones.
/// The files are checked first (PEM that parses, a key that matches the
/// certificate): FAILED_PRECONDITION saying which file is wrong.
absl::StatusOr<ListenCredentials> MakeListenCredentials(
    const ServerFlags& flags);

/// Sets the keepalive policy on `builder`: the server pings idle
/// connections every 60 s and drops those that do not answer within 20 s;
/// clients may ping, even between calls, but not more often than every 10 s
/// without data (two pings too early and the connection is closed with
/// GOAWAY ENHANCE_YOUR_CALM "too_many_pings"); plus the flags'
/// max connection idle time and age.
void SetKeepalivePolicy(const ServerFlags& flags, grpc::ServerBuilder* builder);

/// The keepalive figures SetKeepalivePolicy uses, in milliseconds.
inline constexpr int kKeepaliveTimeMs = 60000;
inline constexpr int kKeepaliveTimeoutMs = 20000;
inline constexpr int kMinClientPingIntervalMs = 10000;
inline constexpr int kMaxPingStrikes = 2;

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_TRANSPORT_H_
