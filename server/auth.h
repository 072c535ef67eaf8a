// Who is calling: bearer tokens mapped to users and roles (demd serve --tokens FILE). The token
// file has one line per token, `TOKEN USER ROLE` with ROLE `user` or `admin`; `#` starts a
// comment. It must not be readable by group or others (it holds secrets), and SIGHUP reloads it;
// a reload that fails keeps the tokens in force and says why.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace dem {

struct Caller {
  std::string user;
  bool admin = false;
  // May `owner`'s jobs be seen by this caller? Others' jobs are NOT_FOUND, so existence does not
  // leak.
  bool Sees(const std::string& owner) const { return admin || owner == user; }
};

// The user of every call on a server without a token file (loopback only, one trusted user).
inline constexpr const char* kLocalUser = "local";

class TokenTable {
 public:
  // Parses the file's text; the first bad line is InvalidArgument naming its number.
  static StatusOr<TokenTable> Parse(const std::string& text);
  // Reads and parses `path`, refusing a file that group or others may read.
  static StatusOr<TokenTable> Load(const std::string& path);

  // The caller holding `token`, or null. Every entry is compared, each in constant time (on
  // SHA-256 digests, so that lengths do not leak either).
  const Caller* Find(std::string_view token) const;
  size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    std::string digest;  // SHA-256 of the token, 32 bytes
    Caller caller;
  };
  std::vector<Entry> entries_;
};

class Authenticator {
 public:
  // No path: open mode, every call is kLocalUser with the admin role.
  static StatusOr<std::unique_ptr<Authenticator>> Open(const std::string& tokens_path);

  bool open() const { return path_.empty(); }
  // From the value of the call's `authorization` metadata ("Bearer TOKEN"); empty when absent.
  StatusOr<Caller> Authenticate(std::string_view authorization) const;
  // Rereads the token file (SIGHUP). On error the old table stays in force.
  Status Reload();

 private:
  std::string path_;
  mutable std::mutex mu_;
  std::shared_ptr<const TokenTable> table_;
};

}  // namespace dem
