// Values of demd's flags that carry units.
#pragma once

#include <string_view>

#include "common/status.h"

namespace dem {

// "8GiB", "512MiB", "2G", "1.5T", "1000000" (bytes): binary units, with or without "iB"/"B".
StatusOr<double> ParseByteSize(std::string_view text);

}  // namespace dem
