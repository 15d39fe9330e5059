#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "core/expression.hpp"

namespace ppm {
namespace {

double eval(const char* text, double t = 0, double x = 0, double y = 0, double z = 0) {
  return Expression::parse(text)(t, x, y, z);
}

/// Position and message of the ExpressionError that parsing `text` throws.
std::pair<std::size_t, std::string> error_of(const char* text) {
  try {
    Expression::parse(text);
  } catch (const ExpressionError& e) {
    return {e.position(), e.what()};
  }
  ADD_FAILURE() << "no ExpressionError for '" << text << "'";
  return {0, ""};
}

TEST(Expression, NumbersAndArithmetic) {
  EXPECT_DOUBLE_EQ(eval("1"), 1.0);
  EXPECT_DOUBLE_EQ(eval("2.5"), 2.5);
  EXPECT_DOUBLE_EQ(eval("1e-3"), 1e-3);
  EXPECT_DOUBLE_EQ(eval("2.35E+2"), 235.0);
  EXPECT_DOUBLE_EQ(eval(".5"), 0.5);
  EXPECT_DOUBLE_EQ(eval("1 + 2 * 3"), 7.0);
  EXPECT_DOUBLE_EQ(eval("(1 + 2) * 3"), 9.0);
  EXPECT_DOUBLE_EQ(eval("10 - 4 - 3"), 3.0);  // left-associative
  EXPECT_DOUBLE_EQ(eval("24 / 4 / 3"), 2.0);  // left-associative
  EXPECT_DOUBLE_EQ(eval("1 - 2 + 3"), 2.0);
  EXPECT_DOUBLE_EQ(eval("2 * 3 / 4"), 1.5);
  EXPECT_DOUBLE_EQ(eval("  7  "), 7.0);
  EXPECT_DOUBLE_EQ(eval("((((3))))"), 3.0);
}

TEST(Expression, PowerIsRightAssociativeAndBindsTighterThanUnaryMinus) {
  EXPECT_DOUBLE_EQ(eval("2^3^2"), 512.0);  // 2^(3^2)
  EXPECT_DOUBLE_EQ(eval("(2^3)^2"), 64.0);
  EXPECT_DOUBLE_EQ(eval("-2^2"), -4.0);
  EXPECT_DOUBLE_EQ(eval("(-2)^2"), 4.0);
  EXPECT_DOUBLE_EQ(eval("2^-1"), 0.5);
  EXPECT_DOUBLE_EQ(eval("2*3^2"), 18.0);
  EXPECT_DOUBLE_EQ(eval("--3"), 3.0);
  EXPECT_DOUBLE_EQ(eval("-3 * -2"), 6.0);
  EXPECT_DOUBLE_EQ(eval("+4 - -1"), 5.0);
  EXPECT_DOUBLE_EQ(eval("4^0.5"), 2.0);
  EXPECT_DOUBLE_EQ(eval("1 - 2^2 * 3"), -11.0);
}

TEST(Expression, VariablesConstantsAndFunctions) {
  EXPECT_DOUBLE_EQ(eval("2.35e-8*t", 1000.0), 2.35e-5);
  EXPECT_DOUBLE_EQ(eval("x + 10*y + 100*z", 0, 1, 2, 3), 321.0);
  EXPECT_DOUBLE_EQ(eval("pi"), M_PI);
  EXPECT_DOUBLE_EQ(eval("2*e"), 2.0 * M_E);
  EXPECT_DOUBLE_EQ(eval("sin(pi/2)"), 1.0);
  EXPECT_DOUBLE_EQ(eval("cos(0)"), 1.0);
  EXPECT_DOUBLE_EQ(eval("tan(pi/4)"), std::tan(M_PI / 4));
  EXPECT_DOUBLE_EQ(eval("exp(1)"), M_E);
  EXPECT_DOUBLE_EQ(eval("log(e^3)"), 3.0);
  EXPECT_DOUBLE_EQ(eval("sqrt(16)"), 4.0);
  EXPECT_DOUBLE_EQ(eval("abs(-2.5)"), 2.5);
  EXPECT_DOUBLE_EQ(eval("min(3, -1)"), -1.0);
  EXPECT_DOUBLE_EQ(eval("max(3, -1)"), 3.0);
  EXPECT_DOUBLE_EQ(eval("step(0)"), 1.0);  // Heaviside with step(0) = 1
  EXPECT_DOUBLE_EQ(eval("step(-1e-12)"), 0.0);
  EXPECT_DOUBLE_EQ(eval("step(2)"), 1.0);
  EXPECT_DOUBLE_EQ(eval("ramp(-3)"), 0.0);
  EXPECT_DOUBLE_EQ(eval("ramp(3)"), 3.0);
  // A loading ramp held after t = 10: u = 1e-3 * min(t, 10).
  EXPECT_DOUBLE_EQ(eval("1e-3*min(t, 10)", 4.0), 4e-3);
  EXPECT_DOUBLE_EQ(eval("1e-3*min(t, 10)", 40.0), 1e-2);
  // Nested calls and arguments that are expressions.
  EXPECT_DOUBLE_EQ(eval("max(min(x, 1), -1) * step(t - 5)", 6.0, 2.0), 1.0);
  EXPECT_DOUBLE_EQ(eval("max(min(x, 1), -1) * step(t - 5)", 4.0, 2.0), 0.0);
  EXPECT_DOUBLE_EQ(eval("-1.5e4 * (1 - exp(-t/100))", 100.0), -1.5e4 * (1 - std::exp(-1.0)));
  EXPECT_DOUBLE_EQ(eval("x^2 + y^2 - z", 0, 3, 4, 5), 20.0);
}

TEST(Expression, DependencyFlags) {
  const Expression c = Expression::parse("2*pi + sqrt(4)");
  EXPECT_TRUE(c.is_constant());
  EXPECT_FALSE(c.depends_on_time());
  EXPECT_DOUBLE_EQ(c(123.0, 1, 2, 3), 2 * M_PI + 2);
  const Expression t = Expression::parse("2.35e-8*t");
  EXPECT_TRUE(t.depends_on_time());
  EXPECT_FALSE(t.depends_on_space());
  const Expression s = Expression::parse("1 + y");
  EXPECT_FALSE(s.depends_on_time());
  EXPECT_TRUE(s.depends_on_space());
  const Expression ts = Expression::parse("t*z");
  EXPECT_TRUE(ts.depends_on_time());
  EXPECT_TRUE(ts.depends_on_space());
  EXPECT_FALSE(ts.is_constant());
  EXPECT_EQ(t.text(), "2.35e-8*t");
}

TEST(Expression, ConstantsDefaultAndCopies) {
  const Expression zero;
  EXPECT_EQ(zero(5.0, 1, 1, 1), 0.0);
  EXPECT_TRUE(zero.is_constant());
  const Expression k = Expression::constant(-1.5e-3);
  EXPECT_EQ(k(0.0), -1.5e-3);
  EXPECT_EQ(k.text(), "-0.0015");
  // The text of a constant parses back to the same value (round trip through a file).
  EXPECT_EQ(Expression::parse(Expression::constant(0.1).text())(0), 0.1);
  const Expression copy = Expression::parse("t + 1");
  Expression other = copy;
  EXPECT_EQ(other(2.0), 3.0);
}

TEST(Expression, SyntaxErrorsCarryTheirPosition) {
  auto [p1, m1] = error_of("(1 + 2))");
  EXPECT_EQ(p1, 7u);
  EXPECT_EQ(m1, "unexpected ')' at 7");
  auto [p2, m2] = error_of("1 + * 2");
  EXPECT_EQ(p2, 4u);
  EXPECT_EQ(m2, "unexpected '*' at 4");
  auto [p3, m3] = error_of("2 *");
  EXPECT_EQ(p3, 3u);
  EXPECT_EQ(m3, "unexpected end of expression at 3");
  auto [p4, m4] = error_of("(1 + 2");
  EXPECT_EQ(p4, 6u);
  auto [p5, m5] = error_of("2 3");
  EXPECT_EQ(p5, 2u);
  EXPECT_EQ(m5, "unexpected '3' at 2");
  auto [p6, m6] = error_of("2t");  // no implicit multiplication
  EXPECT_EQ(p6, 1u);
  EXPECT_EQ(m6, "unexpected 't' at 1");
  auto [p7, m7] = error_of("");
  EXPECT_EQ(p7, 0u);
  auto [p8, m8] = error_of("1 $ 2");
  EXPECT_EQ(p8, 2u);
  EXPECT_EQ(m8, "unexpected '$' at 2");
  auto [p9, m9] = error_of("1.5.2");
  EXPECT_EQ(p9, 3u);
}

TEST(Expression, NameErrorsHintTheNearestName) {
  auto [p1, m1] = error_of("2*sinn(t)");
  EXPECT_EQ(p1, 2u);
  EXPECT_EQ(m1, "unknown function 'sinn' (did you mean 'sin'?)");
  auto [p2, m2] = error_of("1 + q");
  EXPECT_EQ(p2, 4u);
  EXPECT_EQ(m2.rfind("unknown variable 'q'", 0), 0u) << m2;
  EXPECT_EQ(m2.find("did you mean"), std::string::npos);
  auto [p3, m3] = error_of("sqr(4)");
  EXPECT_EQ(p3, 0u);
  EXPECT_EQ(m3, "unknown function 'sqr' (did you mean 'sqrt'?)");
  auto [p4, m4] = error_of("min(1)");
  EXPECT_EQ(p4, 0u);
  EXPECT_EQ(m4, "function 'min' takes 2 arguments, got 1");
  auto [p5, m5] = error_of("sin(1, 2)");
  EXPECT_EQ(m5, "function 'sin' takes 1 argument, got 2");
  auto [p6, m6] = error_of("3 * sin");
  EXPECT_EQ(p6, 4u);
  auto [p7, m7] = error_of("t(2)");
  EXPECT_EQ(p7, 0u);
  auto [p8, m8] = error_of("1e999");
  EXPECT_EQ(p8, 0u);
  auto [p9, m9] = error_of("frobnicate(t)");
  EXPECT_EQ(m9, "unknown function 'frobnicate'");
}

TEST(Expression, DeepNestingIsRejectedNotOverflowed) {
  // 100 nested right operands need a stack of 101 values.
  std::string deep;
  for (int i = 0; i < 100; ++i) deep += "1+(";
  deep += "1";
  for (int i = 0; i < 100; ++i) deep += ")";
  EXPECT_THROW(Expression::parse(deep), ExpressionError);
  // 40 levels fit and evaluate to 41.
  std::string fits;
  for (int i = 0; i < 40; ++i) fits += "1+(";
  fits += "1";
  for (int i = 0; i < 40; ++i) fits += ")";
  EXPECT_DOUBLE_EQ(eval(fits.c_str()), 41.0);
}

}  // namespace
}  // namespace ppm
