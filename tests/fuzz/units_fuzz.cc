// libFuzzer target: demctl's quantities with units (client/units.h). Any text must give a finite
// value in SI units or a UsageError naming the flag; nothing else may escape, and the human forms
// of the value must print.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "client/units.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using dem::client::Dimension;
  using dem::client::UsageError;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (Dimension d : {Dimension::kLength, Dimension::kTime, Dimension::kDimensionless}) {
    try {
      const double v = dem::client::ParseQuantity(text, d, "--fuzz");
      if (!std::isfinite(v)) std::abort();
      if (dem::client::FormatLength(v).empty() || dem::client::FormatTime(v).empty()) std::abort();
    } catch (const UsageError& e) {
      if (std::string_view(e.what()).find("--fuzz") == std::string_view::npos) std::abort();
    }
  }
  for (uint64_t max : {UINT64_MAX, uint64_t{256}}) {
    try {
      if (dem::client::ParseUnsigned(text, "--seed", max) > max) std::abort();
    } catch (const UsageError&) {
    }
  }
  return 0;
}
