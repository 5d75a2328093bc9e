#include "src/security.h"

#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"

namespace jointlimits::client {
namespace {

absl::StatusOr<std::string> ReadPem(const std::string& path,
                                    const char* option) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  if (in) text << in.rdbuf();
  if (!in || in.bad()) {
    return absl::InvalidArgumentError(
        absl::StrCat(option, ": cannot read ", path));
  }
  if (text.str().find("-----BEGIN ") == std::string::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat(option, ": ", path, " is not a PEM file"));
  }
  return text.str();
}

}  // namespace

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeTlsCredentials(
    const TlsOptions& tls) {
  if (tls.cert_file.empty() != tls.key_file.empty()) {
    return absl::InvalidArgumentError(
        "tls: a client certificate needs its key (cert_file and key_file, "
        "--tls-cert and --tls-key, go together)");
  }
  grpc::SslCredentialsOptions ssl;
  if (!tls.ca_file.empty()) {
    absl::StatusOr<std::string> ca = ReadPem(tls.ca_file, "tls-ca");
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *std::move(ca);
  }
  if (!tls.cert_file.empty()) {
    absl::StatusOr<std::string> cert = ReadPem(tls.cert_file, "tls-cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadPem(tls.key_file, "tls-key");
    if (!key.ok()) return key.status();
    ssl.pem_cert_chain = *std::move(cert);
    ssl.pem_private_key = *std::move(key);
  }
  return grpc::SslCredentials(ssl);
}

absl::Status ApplySecurityOptions(
    const ClientOptions& options,
    std::shared_ptr<grpc::ChannelCredentials>* credentials,
    grpc::ChannelArguments* args) {
  if (options.tls.has_value()) {
    if (options.credentials != nullptr) {
      return absl::InvalidArgumentError(
          "tls: give tls or credentials, not both");
    }
    absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> tls =
        MakeTlsCredentials(*options.tls);
    if (!tls.ok()) return tls.status();
    *credentials = *std::move(tls);
    if (!options.tls->server_name.empty()) {
      args->SetSslTargetNameOverride(options.tls->server_name);
    }
  }
  for (const char c : options.token) {
    // Visible ASCII only: the value of an HTTP/2 header, without spaces.
    if (c <= ' ' || c > '~') {
      return absl::InvalidArgumentError(
          "token: contains a space or a character that cannot be sent in a "
          "header (check the token file for stray characters)");
    }
  }
  if (!options.load_balancing.empty()) {
    if (options.load_balancing != "pick_first" &&
        options.load_balancing != "round_robin") {
      return absl::InvalidArgumentError(
          absl::StrCat("load_balancing: \"", options.load_balancing,
                       "\" (want pick_first or round_robin)"));
    }
    args->SetLoadBalancingPolicyName(options.load_balancing);
  }
  return absl::OkStatus();
}

}  // namespace jointlimits::client
