// Quantities with units on the command line ("4mm", "100us", "0.3"), turned into SI values.
//
// The client checks only that a value is a finite number with a unit it knows; ranges are the
// server's job (it names the field and the allowed range), so they are not duplicated here.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

namespace dem::client {

// Bad user input on the command line or in a --spec file; main maps it to exit code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Dimension {
  kLength,         // m, cm, mm, um (also µm); a bare number is metres
  kTime,           // s, ms, us (also µs); a bare number is seconds
  kDimensionless,  // a bare number only
};

// Parses `text` as a finite number followed by an optional unit of `dimension` (whitespace allowed
// between them) and returns the value in SI units. Throws UsageError naming `flag`, the offending
// text and the accepted forms.
double ParseQuantity(std::string_view text, Dimension dimension, std::string_view flag);

inline double ParseLength(std::string_view text, std::string_view flag) {
  return ParseQuantity(text, Dimension::kLength, flag);
}
inline double ParseTime(std::string_view text, std::string_view flag) {
  return ParseQuantity(text, Dimension::kTime, flag);
}
inline double ParseNumber(std::string_view text, std::string_view flag) {
  return ParseQuantity(text, Dimension::kDimensionless, flag);
}

// Non-negative integers (seed, thread count), no unit. Throws UsageError above `max`.
std::uint64_t ParseUnsigned(std::string_view text, std::string_view flag,
                            std::uint64_t max = UINT64_MAX);

// Human form of an SI length/time for messages: 0.004 -> "4 mm", 1e-4 -> "100 us".
std::string FormatLength(double metres);
std::string FormatTime(double seconds);

}  // namespace dem::client
