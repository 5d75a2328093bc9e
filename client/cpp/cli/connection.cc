#include "cli/connection.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"

namespace jointlimits::cli {

void AddConnectionFlags(CLI::App* app, ConnectionFlags* f) {
  const auto last = CLI::MultiOptionPolicy::TakeLast;
  app->add_flag("--tls", f->tls,
                "Connect with TLS, verifying the server with the system's CA "
                "certificates (implied by --tls-ca)")
      ->envname("JOINTLIMITS_TLS");
  app->add_option("--tls-ca", f->tls_ca,
                  "CA certificates (PEM file) that sign the server's "
                  "certificate: connect with TLS")
      ->envname("JOINTLIMITS_TLS_CA")
      ->multi_option_policy(last);
  auto* cert = app->add_option("--tls-cert", f->tls_cert,
                               "This client's certificate (PEM file), for a "
                               "server that asks for one (mutual TLS)")
                   ->envname("JOINTLIMITS_TLS_CERT")
                   ->multi_option_policy(last);
  auto* key = app->add_option("--tls-key", f->tls_key,
                              "The private key of --tls-cert (PEM file)")
                  ->envname("JOINTLIMITS_TLS_KEY")
                  ->multi_option_policy(last);
  cert->needs(key);
  key->needs(cert);
  app->add_option("--tls-server-name", f->tls_server_name,
                  "The name the server's certificate must carry, when it is "
                  "not --addr's host")
      ->envname("JOINTLIMITS_TLS_SERVER_NAME")
      ->multi_option_policy(last);
  app->add_option("--token-file", f->token_file,
                  "File holding the bearer token to send (the server's "
                  "--tokens); without it, the JOINTLIMITS_TOKEN environment "
                  "variable, if set")
      ->envname("JOINTLIMITS_TOKEN_FILE")
      ->multi_option_policy(last);
  app->add_option("--lb", f->lb,
                  "Load balancing over the addresses --addr resolves to: "
                  "pick_first, or round_robin (e.g. --addr "
                  "dns:///jointlimits.NS.svc.cluster.local:50051)")
      ->envname("JOINTLIMITS_LB")
      ->check(CLI::IsMember({"pick_first", "round_robin"}))
      ->multi_option_policy(last);
}

absl::Status ApplyConnectionFlags(const ConnectionFlags& f,
                                  client::ClientOptions* options) {
  const bool tls = f.tls || !f.tls_ca.empty() || !f.tls_cert.empty() ||
                   !f.tls_server_name.empty();
  if (tls) {
    client::TlsOptions t;
    t.ca_file = f.tls_ca;
    t.cert_file = f.tls_cert;
    t.key_file = f.tls_key;
    t.server_name = f.tls_server_name;
    options->tls = t;
  }
  if (!f.token_file.empty()) {
    std::error_code ec;
    if (std::filesystem::is_directory(f.token_file, ec)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--token-file: cannot read ", f.token_file, ": is a directory"));
    }
    errno = 0;
    std::ifstream in(f.token_file, std::ios::binary);
    if (!in) {
      const int error = errno;
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file: cannot read ", f.token_file,
                       error != 0 ? absl::StrCat(": ", std::strerror(error))
                                  : std::string()));
    }
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file: cannot read ", f.token_file));
    }
    options->token = std::string(absl::StripAsciiWhitespace(text.str()));
    if (options->token.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file: ", f.token_file, " is empty"));
    }
  } else if (const char* env = std::getenv("JOINTLIMITS_TOKEN");
             env != nullptr && *env != '\0') {
    options->token = std::string(absl::StripAsciiWhitespace(env));
  }
  options->load_balancing = f.lb;
  return absl::OkStatus();
}

}  // namespace jointlimits::cli
