#include "client/units.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace dem::client {
namespace {

struct Unit {
  std::string_view suffix;
  double factor;
};

// "µ" appears as U+00B5 (micro sign) or U+03BC (Greek mu) depending on the keyboard; accept both.
constexpr std::array kLengthUnits = {
    Unit{"m", 1.0},   Unit{"cm", 1e-2},      Unit{"mm", 1e-3},
    Unit{"um", 1e-6}, Unit{"\u00b5m", 1e-6}, Unit{"\u03bcm", 1e-6},
};
constexpr std::array kTimeUnits = {
    Unit{"s", 1.0},        Unit{"ms", 1e-3},      Unit{"us", 1e-6},
    Unit{"\u00b5s", 1e-6}, Unit{"\u03bcs", 1e-6},
};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string Accepted(Dimension dimension) {
  switch (dimension) {
    case Dimension::kLength:
      return "a length: a number with an optional unit m, cm, mm or um (a bare number is metres), "
             "e.g. 4mm, 0.004, 0.004m, 250um";
    case Dimension::kTime:
      return "a time: a number with an optional unit s, ms or us (a bare number is seconds), "
             "e.g. 1e-4s, 100us, 0.1ms";
    case Dimension::kDimensionless: return "a plain number without unit, e.g. 0.3, 15, 1e-2";
  }
  return "";
}

[[noreturn]] void Fail(std::string_view text, Dimension dimension, std::string_view flag,
                       std::string_view why) {
  std::string message = std::string(flag) + ": ";
  message += text.empty() ? std::string("empty value")
                          : "\"" + std::string(text) + "\" " + std::string(why);
  message += "; expected " + Accepted(dimension);
  throw UsageError(message);
}

std::string Format(double value, std::string_view unit) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%g %.*s", value, static_cast<int>(unit.size()),
                unit.data());
  return buffer;
}

}  // namespace

double ParseQuantity(std::string_view text, Dimension dimension, std::string_view flag) {
  const std::string_view trimmed = Trim(text);
  if (trimmed.empty()) Fail(trimmed, dimension, flag, "");
  // from_chars takes no leading '+', which people do type.
  std::string_view number = trimmed;
  if (number.front() == '+') number.remove_prefix(1);
  double value = 0;
  const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (ec == std::errc::result_out_of_range) Fail(trimmed, dimension, flag, "is out of range");
  if (ec != std::errc() || end == number.data()) Fail(trimmed, dimension, flag, "is not a number");
  // from_chars accepts "nan" and "inf"; no field of a JobSpec takes them.
  if (!std::isfinite(value)) Fail(trimmed, dimension, flag, "is not a finite number");

  const std::string_view unit = Trim(std::string_view(end, number.data() + number.size() - end));
  if (unit.empty()) return value;
  const auto check = [&](const auto& units) {
    for (const Unit& u : units) {
      if (u.suffix == unit) return value * u.factor;
    }
    Fail(trimmed, dimension, flag, "has an unknown unit \"" + std::string(unit) + "\"");
  };
  switch (dimension) {
    case Dimension::kLength: return check(kLengthUnits);
    case Dimension::kTime: return check(kTimeUnits);
    case Dimension::kDimensionless:
      Fail(trimmed, dimension, flag,
           "has a unit \"" + std::string(unit) + "\" where none is taken");
  }
  return value;
}

std::uint64_t ParseUnsigned(std::string_view text, std::string_view flag, std::uint64_t max) {
  const std::string_view trimmed = Trim(text);
  const std::string accepted = "; expected a whole number from 0 to " + std::to_string(max);
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(trimmed.data(), trimmed.data() + trimmed.size(), value);
  if (trimmed.empty()) throw UsageError(std::string(flag) + ": empty value" + accepted);
  if (ec != std::errc() || end != trimmed.data() + trimmed.size() || value > max) {
    throw UsageError(std::string(flag) + ": \"" + std::string(trimmed) + "\" is not valid" +
                     accepted);
  }
  return value;
}

std::string FormatLength(double metres) {
  const double a = std::fabs(metres);
  if (a == 0) return "0 m";
  if (a >= 1) return Format(metres, "m");
  if (a >= 1e-2) return Format(metres * 1e2, "cm");
  if (a >= 1e-3) return Format(metres * 1e3, "mm");
  return Format(metres * 1e6, "um");
}

std::string FormatTime(double seconds) {
  const double a = std::fabs(seconds);
  if (a == 0) return "0 s";
  if (a >= 1) return Format(seconds, "s");
  if (a >= 1e-3) return Format(seconds * 1e3, "ms");
  return Format(seconds * 1e6, "us");
}

}  // namespace dem::client
