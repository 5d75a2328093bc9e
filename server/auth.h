// Bearer-token authentication and scopes (`--tokens FILE`).
//
// The token file has one token per line: `NAME SCOPE TOKEN`, separated by
// spaces or tabs; blank lines and lines starting with `#` are ignored.
//   NAME   who holds the token, as logged: [A-Za-z0-9_.@-]{1,64}, unique
//   SCOPE  `read` (Evaluate, Stream, GetLimitSet, ListLimitSets) or `admin`
//          (all of those, and PutLimitSet and DeleteLimitSet)
//   TOKEN  16 to 1024 characters of [A-Za-z0-9-._~+/] then any `=`
//          (RFC 6750's b64token), unique
// Clients send `authorization: Bearer TOKEN` as call metadata. Only SHA-256
// digests of the tokens are kept in memory, compared in constant time, and
// neither tokens nor digests are ever logged (messages about the file name
// the line, never its contents).
#ifndef JOINTLIMITS_SERVER_AUTH_H_
#define JOINTLIMITS_SERVER_AUTH_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/server_context.h"
#include "server/file_id.h"

namespace jointlimits::server {

/// What a token allows.
enum class Scope { kRead, kAdmin };

/// `read` or `admin`.
absl::string_view ScopeName(Scope scope);

/// The tokens of one version of the token file.
struct TokenSet {
  struct Entry {
    std::string name;
    Scope scope;
    std::array<uint8_t, 32> digest;  ///< SHA-256 of the token
  };
  std::vector<Entry> entries;
};

/// Parses the token file's text. INVALID_ARGUMENT naming the first bad line
/// (by number, never quoting it: a misplaced token must not reach the log).
absl::StatusOr<TokenSet> ParseTokenFile(absl::string_view text);

/// Whom a call was authenticated as.
struct Principal {
  std::string name;
  Scope scope;
};

/// Checks calls against the tokens of a file, and rereads the file when it
/// changes (Reload, called by a Poller). Thread-safe: checks read an immutable
/// TokenSet swapped atomically.
class Authorizer {
 public:
  /// Reads `path`; fails (and the server does not start) when it cannot be
  /// read or parsed.
  static absl::StatusOr<std::unique_ptr<Authorizer>> Open(std::string path);
  /// Tokens given directly, for tests; Reload does nothing.
  explicit Authorizer(TokenSet tokens);
  Authorizer(const Authorizer&) = delete;
  Authorizer& operator=(const Authorizer&) = delete;

  /// Authenticates the value of a call's `authorization` metadata
  /// (std::nullopt when the call sent none) and checks that its token allows
  /// `needed`: UNAUTHENTICATED when missing, malformed or unknown,
  /// PERMISSION_DENIED when the token's scope is `read` and `needed` is
  /// admin. `method` is only for the message.
  absl::StatusOr<Principal> Check(
      const std::optional<std::string>& authorization, Scope needed,
      absl::string_view method) const;
  /// Check with the metadata of `context` (more than one `authorization`
  /// entry is UNAUTHENTICATED). When `authorization` is not null it receives
  /// the metadata's value, for a later recheck.
  absl::StatusOr<Principal> Check(
      const grpc::ServerContextBase& context, Scope needed,
      absl::string_view method,
      std::optional<std::string>* authorization = nullptr) const;

  /// Rereads the file if it changed (by inode, size or modification time).
  /// A file that cannot be read or parsed is logged, and the current tokens
  /// stay. Returns true when new tokens took effect.
  bool Reload();

  /// Increases by one whenever new tokens take effect, so a long stream can
  /// recheck its token when (and only when) the tokens changed.
  uint64_t generation() const {
    return generation_.load(std::memory_order_acquire);
  }
  size_t size() const { return tokens_.load()->entries.size(); }

 private:
  Authorizer(std::string path, TokenSet tokens, FileId id);
  void Publish(TokenSet tokens);

  const std::string path_;
  std::atomic<std::shared_ptr<const TokenSet>> tokens_;
  std::atomic<uint64_t> generation_{1};
  absl::Mutex reload_mu_;
  /// The file last read; std::nullopt after it could not be found.
  std::optional<FileId> file_id_ ABSL_GUARDED_BY(reload_mu_);
};

/// OK when `auth` is null (no --tokens); otherwise the status of
/// auth->Check.
absl::Status CheckToken(const Authorizer* auth,
                        const grpc::ServerContextBase& context, Scope needed,
                        absl::string_view method);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_AUTH_H_
