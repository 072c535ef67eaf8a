#include "server/flag_values.h"

#include <cmath>
#include <cstdlib>
#include <string>

namespace dem {

StatusOr<double> ParseByteSize(std::string_view text) {
  const std::string s(text);
  char* end = nullptr;
  const double value = std::strtod(s.c_str(), &end);
  std::string unit(end);
  for (const char* suffix : {"iB", "B"}) {
    const std::string sfx(suffix);
    if (unit.size() >= sfx.size() && unit.compare(unit.size() - sfx.size(), sfx.size(), sfx) == 0) {
      unit.resize(unit.size() - sfx.size());
      break;
    }
  }
  double scale = 0;
  if (unit.empty()) scale = 1;
  if (unit == "K" || unit == "k") scale = 1024.0;
  if (unit == "M") scale = 1024.0 * 1024;
  if (unit == "G") scale = 1024.0 * 1024 * 1024;
  if (unit == "T") scale = 1024.0 * 1024 * 1024 * 1024;
  if (end == s.c_str() || scale == 0 || !std::isfinite(value) || value < 0)
    return InvalidArgument("'" + s +
                           "' is not a size: a number of bytes, or with K, M, G or T "
                           "(binary), e.g. 8GiB");
  return value * scale;
}

}  // namespace dem
