#include "client/units.h"

#include <gtest/gtest.h>

#include <string>

namespace dem::client {
namespace {

std::string ErrorOf(std::string_view text, Dimension dimension, std::string_view flag) {
  try {
    ParseQuantity(text, dimension, flag);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Units, LengthsInEveryAcceptedForm) {
  EXPECT_DOUBLE_EQ(ParseLength("4mm", "--d"), 0.004);
  EXPECT_DOUBLE_EQ(ParseLength("0.004", "--d"), 0.004);
  EXPECT_DOUBLE_EQ(ParseLength("0.004m", "--d"), 0.004);
  EXPECT_DOUBLE_EQ(ParseLength("2 mm", "--d"), 0.002);
  EXPECT_DOUBLE_EQ(ParseLength("250um", "--d"), 250e-6);
  EXPECT_DOUBLE_EQ(ParseLength("250\u00b5m", "--d"), 250e-6);
  EXPECT_DOUBLE_EQ(ParseLength("14cm", "--tumbler-diameter"), 0.14);
  EXPECT_DOUBLE_EQ(ParseLength(" 1.5e-3 m ", "--d"), 1.5e-3);
  EXPECT_DOUBLE_EQ(ParseLength("+3mm", "--d"), 0.003);
  EXPECT_DOUBLE_EQ(ParseLength("0", "--roughness"), 0.0);
  // Ranges are the server's business; a negative length must reach it unchanged.
  EXPECT_DOUBLE_EQ(ParseLength("-1mm", "--d"), -0.001);
}

TEST(Units, Times) {
  EXPECT_DOUBLE_EQ(ParseTime("1e-4s", "--collision-time"), 1e-4);
  EXPECT_DOUBLE_EQ(ParseTime("100us", "--collision-time"), 1e-4);
  EXPECT_DOUBLE_EQ(ParseTime("0.1ms", "--collision-time"), 1e-4);
  EXPECT_DOUBLE_EQ(ParseTime("1", "--settle-time"), 1.0);
  EXPECT_DOUBLE_EQ(ParseTime("250 ms", "--frame-interval"), 0.25);
}

TEST(Units, PlainNumbers) {
  EXPECT_DOUBLE_EQ(ParseNumber("0.3", "--fill"), 0.3);
  EXPECT_DOUBLE_EQ(ParseNumber("15", "--rpm"), 15.0);
  EXPECT_DOUBLE_EQ(ParseNumber("1e-2", "--fill"), 0.01);
}

TEST(Units, UnknownUnitNamesFlagValueAndAcceptedUnits) {
  const std::string e = ErrorOf("4furlong", Dimension::kLength, "--d");
  EXPECT_EQ(e.rfind("--d: ", 0), 0u) << e;
  EXPECT_NE(e.find("\"4furlong\""), std::string::npos) << e;
  EXPECT_NE(e.find("unknown unit \"furlong\""), std::string::npos) << e;
  EXPECT_NE(e.find("m, cm, mm or um"), std::string::npos) << e;
}

TEST(Units, WrongDimensionIsRefused) {
  // A time unit on a length and the reverse are errors, not silently taken as the other.
  EXPECT_NE(ErrorOf("4s", Dimension::kLength, "--d").find("unknown unit \"s\""), std::string::npos);
  EXPECT_NE(ErrorOf("4mm", Dimension::kTime, "--collision-time").find("s, ms or us"),
            std::string::npos);
  const std::string e = ErrorOf("30%", Dimension::kDimensionless, "--fill");
  EXPECT_EQ(e.rfind("--fill: ", 0), 0u) << e;
  EXPECT_NE(e.find("plain number without unit"), std::string::npos) << e;
}

TEST(Units, NotANumberEmptyAndNonFinite) {
  EXPECT_NE(ErrorOf("abc", Dimension::kLength, "--d").find("is not a number"), std::string::npos);
  EXPECT_NE(ErrorOf("mm", Dimension::kLength, "--d").find("is not a number"), std::string::npos);
  EXPECT_NE(ErrorOf("", Dimension::kLength, "--d").find("--d: empty value"), std::string::npos);
  EXPECT_NE(ErrorOf("nan", Dimension::kDimensionless, "--fill").find("not a finite number"),
            std::string::npos);
  EXPECT_NE(ErrorOf("inf", Dimension::kDimensionless, "--rpm").find("not a finite number"),
            std::string::npos);
  EXPECT_NE(ErrorOf("1e999", Dimension::kDimensionless, "--rpm").find("out of range"),
            std::string::npos);
  EXPECT_NE(ErrorOf("1.2.3mm", Dimension::kLength, "--d").find("unknown unit"), std::string::npos);
}

TEST(Units, UnsignedIntegers) {
  EXPECT_EQ(ParseUnsigned("42", "--seed"), 42u);
  EXPECT_EQ(ParseUnsigned("18446744073709551615", "--seed"), UINT64_MAX);
  EXPECT_THROW(ParseUnsigned("-1", "--seed"), UsageError);
  EXPECT_THROW(ParseUnsigned("1.5", "--threads"), UsageError);
  EXPECT_THROW(ParseUnsigned("4294967296", "--threads", UINT32_MAX), UsageError);
  try {
    ParseUnsigned("x", "--threads", 256);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--threads: \"x\" is not valid; expected a whole number from 0 to 256");
  }
}

TEST(Units, HumanForms) {
  EXPECT_EQ(FormatLength(0.004), "4 mm");
  EXPECT_EQ(FormatLength(0.14), "14 cm");
  EXPECT_EQ(FormatLength(250e-6), "250 um");
  EXPECT_EQ(FormatLength(0), "0 m");
  EXPECT_EQ(FormatTime(1e-4), "100 us");
  EXPECT_EQ(FormatTime(0.25), "250 ms");
}

}  // namespace
}  // namespace dem::client
