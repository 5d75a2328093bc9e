#include "server/transport.h"

#include <arpa/inet.h>
#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "grpc/grpc.h"
#include "grpc/grpc_security_constants.h"
#include "grpcpp/security/tls_certificate_provider.h"
#include "grpcpp/security/tls_credentials_options.h"

namespace jointlimits::server {
namespace {

/// The newest OpenSSL error as text (and clears the queue).
std::string OpenSslError() {
  const auto err = ERR_get_error();  // OpenSSL's unsigned long
  ERR_clear_error();
  if (err == 0) return "no PEM data found";
  char buf[256];
  ERR_error_string_n(err, buf, sizeof buf);
  return buf;
}

struct BioCloser {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Closer {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyCloser {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
using Bio = std::unique_ptr<BIO, BioCloser>;
using Cert = std::unique_ptr<X509, X509Closer>;
using Key = std::unique_ptr<EVP_PKEY, KeyCloser>;

absl::StatusOr<Bio> OpenPem(const std::string& path, absl::string_view flag) {
  Bio bio(BIO_new_file(path.c_str(), "r"));
  if (bio == nullptr) {
    ERR_clear_error();
    return absl::FailedPreconditionError(
        absl::StrCat(flag, ": cannot read ", path, ": ", std::strerror(errno)));
  }
  return bio;
}

/// Every certificate of a PEM file (at least one), the first returned.
absl::StatusOr<Cert> ReadCertificates(const std::string& path,
                                      absl::string_view flag, int* count) {
  absl::StatusOr<Bio> bio = OpenPem(path, flag);
  if (!bio.ok()) return bio.status();
  Cert first(PEM_read_bio_X509(bio->get(), nullptr, nullptr, nullptr));
  if (first == nullptr) {
    return absl::FailedPreconditionError(absl::StrCat(
        flag, ": ", path, " holds no PEM certificate: ", OpenSslError()));
  }
  *count = 1;
  while (Cert more{PEM_read_bio_X509(bio->get(), nullptr, nullptr, nullptr)}) {
    ++*count;
  }
  ERR_clear_error();  // the end of the file
  return first;
}

absl::Status CheckTlsFiles(const ServerFlags& flags) {
  int count = 0;
  absl::StatusOr<Cert> cert =
      ReadCertificates(flags.tls_cert, "--tls-cert", &count);
  if (!cert.ok()) return cert.status();
  absl::StatusOr<Bio> key_bio = OpenPem(flags.tls_key, "--tls-key");
  if (!key_bio.ok()) return key_bio.status();
  Key key(PEM_read_bio_PrivateKey(key_bio->get(), nullptr, nullptr,
                                  const_cast<char*>("")));
  if (key == nullptr) {
    return absl::FailedPreconditionError(absl::StrCat(
        "--tls-key: ", flags.tls_key,
        " holds no unencrypted PEM private key: ", OpenSslError()));
  }
  if (X509_check_private_key(cert->get(), key.get()) != 1) {
    ERR_clear_error();
    return absl::FailedPreconditionError(
        absl::StrCat("--tls-key: ", flags.tls_key,
                     " is not the key of the certificate in ", flags.tls_cert));
  }
  if (X509_cmp_current_time(X509_get0_notAfter(cert->get())) < 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        "--tls-cert: the certificate in ", flags.tls_cert, " has expired"));
  }
  if (!flags.tls_client_ca.empty()) {
    absl::StatusOr<Cert> ca =
        ReadCertificates(flags.tls_client_ca, "--tls-client-ca", &count);
    if (!ca.ok()) return ca.status();
  }
  return absl::OkStatus();
}

}  // namespace

bool IsLoopbackAddress(absl::string_view listen) {
  if (absl::StartsWith(listen, "unix:") ||
      absl::StartsWith(listen, "unix-abstract:")) {
    return true;
  }
  if (!absl::ConsumePrefix(&listen, "ipv4:")) {
    absl::ConsumePrefix(&listen, "ipv6:");
  }
  absl::string_view host;
  if (absl::StartsWith(listen, "[")) {
    const size_t close = listen.find(']');
    if (close == absl::string_view::npos) return false;
    host = listen.substr(1, close - 1);
  } else {
    const size_t colon = listen.rfind(':');
    if (colon == absl::string_view::npos) return false;
    host = listen.substr(0, colon);
  }
  if (absl::EqualsIgnoreCase(host, "localhost")) return true;
  const std::string h(host);
  in_addr v4;
  if (inet_pton(AF_INET, h.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  in6_addr v6;
  if (inet_pton(AF_INET6, h.c_str(), &v6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
  }
  return false;
}

absl::Status CheckTransportFlags(const ServerFlags& flags) {
  if (flags.plaintext && !flags.tls_cert.empty()) {
    return absl::InvalidArgumentError(
        "--plaintext (JOINTLIMITS_PLAINTEXT) and --tls-cert exclude each "
        "other: unset one (JOINTLIMITS_PLAINTEXT=false or empty)");
  }
  if (!flags.tls_cert.empty() || flags.plaintext) return absl::OkStatus();
  if (IsLoopbackAddress(flags.listen)) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(
      "refusing to serve plaintext on ", flags.listen,
      ", which is not a loopback address: give --tls-cert and --tls-key to "
      "serve TLS, or --plaintext (JOINTLIMITS_PLAINTEXT=true) to serve "
      "without TLS anyway"));
}

absl::StatusOr<ListenCredentials> MakeListenCredentials(
    const ServerFlags& flags) {
  if (flags.tls_cert.empty()) {
    return ListenCredentials{grpc::InsecureServerCredentials(),
                             flags.plaintext
                                 ? "plaintext (--plaintext)"
                                 : "plaintext (loopback only; no --tls-cert)"};
  }
  if (absl::Status s = CheckTlsFiles(flags); !s.ok()) return s;
  const unsigned refresh_s =
      static_cast<unsigned>(std::max(1.0, std::ceil(flags.reload_interval_s)));
  std::shared_ptr<grpc::experimental::CertificateProviderInterface> provider;
  if (flags.tls_client_ca.empty()) {
    provider =
        std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
            flags.tls_key, flags.tls_cert, refresh_s);
  } else {
    provider =
        std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
            flags.tls_key, flags.tls_cert, flags.tls_client_ca, refresh_s);
  }
  grpc::experimental::TlsServerCredentialsOptions options(provider);
  options.watch_identity_key_cert_pairs();
  std::string description = absl::StrCat("TLS (", flags.tls_cert, ")");
  if (flags.tls_client_ca.empty()) {
    options.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  } else {
    options.watch_root_certs();
    options.set_cert_request_type(
        GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
    description = absl::StrCat("mutual TLS (", flags.tls_cert,
                               "; client certificates signed by ",
                               flags.tls_client_ca, ")");
  }
  std::shared_ptr<grpc::ServerCredentials> credentials =
      grpc::experimental::TlsServerCredentials(options);
  if (credentials == nullptr) {
    return absl::FailedPreconditionError("cannot make TLS credentials");
  }
  return ListenCredentials{std::move(credentials), std::move(description)};
}

void SetKeepalivePolicy(const ServerFlags& flags,
                        grpc::ServerBuilder* builder) {
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveTimeMs);
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                              kKeepaliveTimeoutMs);
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder->AddChannelArgument(
      GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
      kMinClientPingIntervalMs);
  builder->AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, kMaxPingStrikes);
  if (flags.max_connection_idle_s > 0) {
    builder->AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS,
                                flags.max_connection_idle_s * 1000);
  }
  if (flags.max_connection_age_s > 0) {
    builder->AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS,
                                flags.max_connection_age_s * 1000);
    // No GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS: streams are never cut.
  }
}

}  // namespace jointlimits::server
