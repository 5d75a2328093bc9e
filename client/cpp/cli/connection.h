// The CLI's flags for reaching a secured server: TLS, mutual TLS, a bearer
// token (from a file or JOINTLIMITS_TOKEN, never a command-line argument, so
// never in `ps`) and the load-balancing policy.
#ifndef JOINTLIMITS_CLIENT_CPP_CLI_CONNECTION_H_
#define JOINTLIMITS_CLIENT_CPP_CLI_CONNECTION_H_

#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "jointlimits/client/client.h"

namespace jointlimits::cli {

struct ConnectionFlags {
  bool tls = false;
  std::string tls_ca;
  std::string tls_cert;
  std::string tls_key;
  std::string tls_server_name;
  std::string token_file;
  std::string lb;
};

/// --tls, --tls-ca, --tls-cert, --tls-key, --tls-server-name, --token-file,
/// --lb on `app` (each also an environment variable, JOINTLIMITS_TLS_CA...).
void AddConnectionFlags(CLI::App* app, ConnectionFlags* flags);

/// Sets options->tls, ->token (from --token-file, else JOINTLIMITS_TOKEN)
/// and ->load_balancing. INVALID_ARGUMENT naming the flag or the file; the
/// token is never in a message.
absl::Status ApplyConnectionFlags(const ConnectionFlags& flags,
                                  client::ClientOptions* options);

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CPP_CLI_CONNECTION_H_
