#include "server/auth.h"

#include <sys/stat.h>

#include <fstream>
#include <sstream>

#include <openssl/crypto.h>
#include <openssl/sha.h>
#include <spdlog/spdlog.h>

namespace dem {
namespace {

std::string Digest(std::string_view token) {
  unsigned char out[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), out);
  return std::string(reinterpret_cast<const char*>(out), sizeof out);
}

Status Unauthenticated(std::string m) { return {StatusCode::kUnauthenticated, std::move(m)}; }

}  // namespace

StatusOr<TokenTable> TokenTable::Parse(const std::string& text) {
  TokenTable table;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::string token, user, role, extra;
    if (!(fields >> token)) continue;  // blank or comment
    const std::string where = "token file line " + std::to_string(number) + ": ";
    if (!(fields >> user >> role) || (fields >> extra))
      return InvalidArgument(where + "expected `TOKEN USER ROLE`");
    if (role != "user" && role != "admin")
      return InvalidArgument(where + "role '" + role + "' is not `user` or `admin`");
    if (token.size() < 16)
      return InvalidArgument(where + "token shorter than 16 characters (guessable)");
    if (table.Find(token) != nullptr) return InvalidArgument(where + "token listed twice");
    table.entries_.push_back({Digest(token), Caller{user, role == "admin"}});
  }
  return table;
}

StatusOr<TokenTable> TokenTable::Load(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return InvalidArgument("token file " + path + " not found");
  if ((st.st_mode & 077) != 0) {
    return InvalidArgument("token file " + path + " may be read by group or others (mode " +
                           std::to_string((st.st_mode >> 6) & 7) +
                           std::to_string((st.st_mode >> 3) & 7) + std::to_string(st.st_mode & 7) +
                           "); chmod 600 it");
  }
  std::ifstream in(path);
  if (!in) return InvalidArgument("cannot read token file " + path);
  std::ostringstream text;
  text << in.rdbuf();
  StatusOr<TokenTable> table = Parse(text.str());
  if (!table.ok()) return InvalidArgument(path + ": " + table.status().message());
  return table;
}

const Caller* TokenTable::Find(std::string_view token) const {
  const std::string digest = Digest(token);
  const Caller* found = nullptr;
  for (const Entry& e : entries_) {
    // No early exit: the time does not depend on which entry, if any, matches.
    if (CRYPTO_memcmp(e.digest.data(), digest.data(), digest.size()) == 0) found = &e.caller;
  }
  return found;
}

StatusOr<std::unique_ptr<Authenticator>> Authenticator::Open(const std::string& tokens_path) {
  auto auth = std::make_unique<Authenticator>();
  auth->path_ = tokens_path;
  if (!tokens_path.empty()) {
    if (Status s = auth->Reload(); !s.ok()) return s;
  }
  return auth;
}

StatusOr<Caller> Authenticator::Authenticate(std::string_view authorization) const {
  if (open()) return Caller{kLocalUser, true};
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.empty())
    return Unauthenticated(
        "this server needs a token: demctl --token, DEMCTL_TOKEN or "
        "DEMCTL_TOKEN_FILE (metadata `authorization: Bearer TOKEN`)");
  if (authorization.substr(0, kBearer.size()) != kBearer)
    return Unauthenticated("authorization metadata must be `Bearer TOKEN`");
  std::shared_ptr<const TokenTable> table;
  {
    std::lock_guard<std::mutex> lock(mu_);
    table = table_;
  }
  const Caller* caller = table->Find(authorization.substr(kBearer.size()));
  if (caller == nullptr) return Unauthenticated("unknown token");
  return *caller;
}

Status Authenticator::Reload() {
  StatusOr<TokenTable> table = TokenTable::Load(path_);
  if (!table.ok()) return table.status();
  const size_t n = table->size();
  {
    std::lock_guard<std::mutex> lock(mu_);
    table_ = std::make_shared<const TokenTable>(std::move(*table));
  }
  spdlog::info("tokens: {} loaded from {}", n, path_);
  return Status::Ok();
}

}  // namespace dem
