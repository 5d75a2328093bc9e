#include "server/auth.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/sha.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/log_format.h"
#include "spdlog/spdlog.h"

namespace jointlimits::server {
namespace {

constexpr size_t kMinTokenLength = 16;
constexpr size_t kMaxTokenLength = 1024;
constexpr size_t kMaxNameLength = 64;
constexpr size_t kMaxTokenFileBytes = 1 << 20;
constexpr absl::string_view kBearer = "bearer ";

std::array<uint8_t, 32> Sha256(absl::string_view data) {
  std::array<uint8_t, 32> digest;
  SHA256(reinterpret_cast<const unsigned char*>(data.data()), data.size(),
         digest.data());
  return digest;
}

bool IsTokenChar(char c) {
  return absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '-' ||
         c == '.' || c == '_' || c == '~' || c == '+' || c == '/';
}

/// RFC 6750's b64token: 1*( ALPHA / DIGIT / "-" / "." / "_" / "~" / "+" /
/// "/" ) *"=".
bool IsB64Token(absl::string_view token) {
  size_t i = 0;
  while (i < token.size() && IsTokenChar(token[i])) ++i;
  if (i == 0) return false;
  while (i < token.size() && token[i] == '=') ++i;
  return i == token.size();
}

bool IsValidTokenName(absl::string_view name) {
  if (name.empty() || name.size() > kMaxNameLength) return false;
  for (char c : name) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '_' &&
        c != '.' && c != '@' && c != '-') {
      return false;
    }
  }
  return true;
}

/// Reads the whole file with its identity; the identity is that of the open
/// file, so it matches what was read even if the path is replaced meanwhile.
absl::Status ReadTokenFile(const std::string& path, std::string* text,
                           FileId* id, bool* world_readable) {
  // O_NONBLOCK: a FIFO in its place must not hang the server.
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot open ", path, ": ", std::strerror(errno)));
  }
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return absl::FailedPreconditionError(
        absl::StrCat(path, " is not a regular file"));
  }
  if (static_cast<uint64_t>(st.st_size) > kMaxTokenFileBytes) {
    ::close(fd);
    return absl::FailedPreconditionError(
        absl::StrCat(path, " is larger than ", kMaxTokenFileBytes, " bytes"));
  }
  text->clear();
  char buf[16 * 1024];
  while (true) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      int err = errno;
      ::close(fd);
      return absl::FailedPreconditionError(
          absl::StrCat("cannot read ", path, ": ", std::strerror(err)));
    }
    if (n == 0) break;
    text->append(buf, static_cast<size_t>(n));
    if (text->size() > kMaxTokenFileBytes) {
      ::close(fd);
      return absl::FailedPreconditionError(
          absl::StrCat(path, " is larger than ", kMaxTokenFileBytes, " bytes"));
    }
  }
  ::close(fd);
  *id = FileIdOf(st);
  *world_readable = (st.st_mode & S_IROTH) != 0;
  return absl::OkStatus();
}

absl::Status Unauthenticated(absl::string_view why) {
  return absl::UnauthenticatedError(why);
}

}  // namespace

absl::string_view ScopeName(Scope scope) {
  return scope == Scope::kAdmin ? "admin" : "read";
}

absl::StatusOr<TokenSet> ParseTokenFile(absl::string_view text) {
  TokenSet set;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    auto bad = [&](absl::string_view why) {
      return absl::InvalidArgumentError(
          absl::StrCat("token file line ", line_number, ": ", why));
    };
    std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    if (fields.size() != 3) {
      return bad(absl::StrCat("want 3 fields (NAME SCOPE TOKEN), got ",
                              fields.size()));
    }
    TokenSet::Entry entry;
    if (!IsValidTokenName(fields[0])) {
      return bad("the name must match [A-Za-z0-9_.@-]{1,64}");
    }
    entry.name = std::string{fields[0]};
    if (fields[1] == "read") {
      entry.scope = Scope::kRead;
    } else if (fields[1] == "admin") {
      entry.scope = Scope::kAdmin;
    } else {
      return bad("the scope must be read or admin");
    }
    const absl::string_view token = fields[2];
    if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength) {
      return bad(absl::StrCat("the token must be ", kMinTokenLength, " to ",
                              kMaxTokenLength, " characters long"));
    }
    if (!IsB64Token(token)) {
      return bad(
          "the token may only hold letters, digits and -._~+/ (then any =)");
    }
    entry.digest = Sha256(token);
    for (const TokenSet::Entry& other : set.entries) {
      if (other.name == entry.name) {
        return bad(absl::StrCat("the name ", entry.name, " is used twice"));
      }
      if (other.digest == entry.digest) {
        return bad(absl::StrCat("the token of ", entry.name,
                                " is also the token of ", other.name));
      }
    }
    set.entries.push_back(std::move(entry));
  }
  return set;
}

absl::StatusOr<std::unique_ptr<Authorizer>> Authorizer::Open(std::string path) {
  std::string text;
  FileId file_id;
  bool world_readable;
  if (absl::Status s = ReadTokenFile(path, &text, &file_id, &world_readable);
      !s.ok()) {
    return s;
  }
  absl::StatusOr<TokenSet> tokens = ParseTokenFile(text);
  if (!tokens.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", tokens.status().message()));
  }
  if (world_readable) {
    spdlog::warn(
        "tokens: {} is readable by every user of this machine; make it "
        "0400, 0600 or 0440",
        path);
  }
  return std::unique_ptr<Authorizer>(
      new Authorizer(std::move(path), *std::move(tokens), file_id));
}

Authorizer::Authorizer(TokenSet tokens)
    : tokens_(std::make_shared<const TokenSet>(std::move(tokens))) {}

Authorizer::Authorizer(std::string path, TokenSet tokens, FileId id)
    : path_(std::move(path)),
      tokens_(std::make_shared<const TokenSet>(std::move(tokens))),
      file_id_(id) {}

void Authorizer::Publish(TokenSet tokens) {
  tokens_.store(std::make_shared<const TokenSet>(std::move(tokens)),
                std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
}

bool Authorizer::Reload() {
  if (path_.empty()) return false;
  absl::MutexLock lock(&reload_mu_);
  const std::optional<FileId> now = StatFileId(path_);
  if (!now.has_value()) {
    // A file being replaced may be missing for a moment: keep the tokens.
    if (file_id_.has_value()) {
      spdlog::error("tokens: cannot stat {}: {}; keeping the {} tokens loaded",
                    path_, std::strerror(errno), size());
      file_id_.reset();
    }
    return false;
  }
  if (now == file_id_) return false;

  std::string text;
  FileId read_id;
  bool world_readable;
  absl::Status read = ReadTokenFile(path_, &text, &read_id, &world_readable);
  if (!read.ok()) {
    spdlog::error("tokens: {}; keeping the {} tokens loaded", read.message(),
                  size());
    file_id_ = now;
    return false;
  }
  file_id_ = read_id;
  absl::StatusOr<TokenSet> tokens = ParseTokenFile(text);
  if (!tokens.ok()) {
    spdlog::error("tokens: {}: {}; keeping the {} tokens loaded", path_,
                  tokens.status().message(), size());
    return false;
  }
  size_t admin = 0;
  for (const TokenSet::Entry& e : tokens->entries) {
    if (e.scope == Scope::kAdmin) ++admin;
  }
  spdlog::info("tokens: reloaded {}: {} tokens ({} admin, {} read)", path_,
               tokens->entries.size(), admin, tokens->entries.size() - admin);
  Publish(*std::move(tokens));
  return true;
}

absl::StatusOr<Principal> Authorizer::Check(
    const std::optional<std::string>& authorization, Scope needed,
    absl::string_view method) const {
  if (!authorization.has_value()) {
    return Unauthenticated(
        "authentication required: send the call metadata "
        "\"authorization: Bearer <token>\"");
  }
  absl::string_view value = *authorization;
  if (value.size() < kBearer.size() ||
      !absl::EqualsIgnoreCase(value.substr(0, kBearer.size()), kBearer)) {
    return Unauthenticated(
        "authorization: not a bearer token (want \"Bearer <token>\")");
  }
  const absl::string_view token =
      absl::StripAsciiWhitespace(value.substr(kBearer.size()));
  const std::array<uint8_t, 32> digest = Sha256(token);
  const std::shared_ptr<const TokenSet> tokens =
      tokens_.load(std::memory_order_acquire);
  // Every entry is compared, in constant time, whatever matches: the time
  // taken says nothing about the token beyond its length.
  const TokenSet::Entry* found = nullptr;
  for (const TokenSet::Entry& entry : tokens->entries) {
    const bool match =
        CRYPTO_memcmp(entry.digest.data(), digest.data(), digest.size()) == 0;
    if (match) found = &entry;
  }
  if (found == nullptr) return Unauthenticated("authorization: unknown token");
  if (needed == Scope::kAdmin && found->scope != Scope::kAdmin) {
    return absl::PermissionDeniedError(
        absl::StrCat("permission denied: ", method,
                     " needs a token with scope admin; this token's scope is ",
                     ScopeName(found->scope)));
  }
  return Principal{found->name, found->scope};
}

absl::StatusOr<Principal> Authorizer::Check(
    const grpc::ServerContextBase& context, Scope needed,
    absl::string_view method, std::optional<std::string>* authorization) const {
  std::optional<std::string> value;
  const auto& metadata = context.client_metadata();
  auto [begin, end] = metadata.equal_range("authorization");
  for (auto it = begin; it != end; ++it) {
    if (value.has_value()) {
      return Unauthenticated("authorization: sent more than once");
    }
    value.emplace(it->second.data(), it->second.size());
  }
  absl::StatusOr<Principal> principal = Check(value, needed, method);
  if (authorization != nullptr) *authorization = std::move(value);
  return principal;
}

absl::Status CheckToken(const Authorizer* auth,
                        const grpc::ServerContextBase& context, Scope needed,
                        absl::string_view method) {
  if (auth == nullptr) return absl::OkStatus();
  return auth->Check(context, needed, method).status();
}

}  // namespace jointlimits::server
