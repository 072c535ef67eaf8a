// SHA-256 of files and byte strings (lowercase hex), via OpenSSL's EVP interface.
#pragma once

#include <string>
#include <string_view>

#include "core/status.h"

namespace dem {

std::string Sha256Hex(std::string_view bytes);
StatusOr<std::string> Sha256HexOfFile(const std::string& path);

}  // namespace dem
