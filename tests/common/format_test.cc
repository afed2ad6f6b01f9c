// Numbers as text: the reports, messages and generated code that use
// common/format.h rely on printf's exact forms.
#include "common/format.h"

#include <gtest/gtest.h>

#include <limits>

namespace vcanoid::common {
namespace {

TEST(FormatTest, LongValuesAreNotCut) {
  EXPECT_EQ(format_g(-1.2345678901234567e-308, 17), "-1.2345678901234567e-308");
  EXPECT_EQ(format_f(1e30, 6), "1000000000000000019884624838656.000000");
}

TEST(FormatTest, NonFiniteValues) {
  EXPECT_EQ(format_g(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(format_f(-std::numeric_limits<double>::infinity(), 6), "-inf");
}

TEST(FormatTest, SignificantDigitsAsPrintfG) {
  EXPECT_EQ(format_g(0.25), "0.25");
  EXPECT_EQ(format_g(2.0), "2");
  EXPECT_EQ(format_g(1e-7), "1e-07");
  EXPECT_EQ(format_g(1234567.0), "1.23457e+06");
  EXPECT_EQ(format_g(3.14159, 4), "3.142");
  EXPECT_EQ(format_g(0.1, 17), "0.10000000000000001");
}

TEST(FormatTest, DecimalsAsPrintfF) {
  EXPECT_EQ(format_f(1.5, 6), "1.500000");
  EXPECT_EQ(format_f(0.0, 3), "0.000");
  EXPECT_EQ(format_f(-2.25, 1), "-2.2");  // round half to even, as printf
}

}  // namespace
}  // namespace vcanoid::common
