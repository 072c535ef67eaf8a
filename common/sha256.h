// SHA-256 (OpenSSL EVP), lowercase hex: the checksum demd publishes for a result and demctl
// verifies while the file streams in. Shared by server/ and client/.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "common/status.h"

struct evp_md_ctx_st;

namespace dem {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void Update(std::string_view bytes);
  // Lowercase hex of the digest; the object must not be updated afterwards.
  std::string HexDigest();

  static std::string Hex(std::string_view bytes);

 private:
  struct Deleter {
    void operator()(evp_md_ctx_st* ctx) const;
  };
  std::unique_ptr<evp_md_ctx_st, Deleter> ctx_;
};

StatusOr<std::string> Sha256HexOfFile(const std::string& path);

}  // namespace dem
