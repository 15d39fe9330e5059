// solver::Extrapolator: Lagrange extrapolation through the last accepted states, exact for
// polynomials of its order in t at any step sizes (cut-backs make them uneven).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "solver/predictor.hpp"

namespace ppm::solver {
namespace {

std::vector<double> state(double t) {  // two components: a quadratic and a line in t
  return {1.0 + 2.0 * t - 3.0 * t * t, 0.5 - t};
}

TEST(Extrapolator, QuadraticIsExactForAQuadraticAtUnevenSteps) {
  Extrapolator e(2);
  std::vector<double> out(2, -1.0);
  EXPECT_FALSE(e.predict(1.0, out)) << "no state";
  e.push(0.0, state(0.0));
  EXPECT_FALSE(e.predict(1.0, out)) << "one state: nothing to extrapolate";
  EXPECT_EQ(out[0], -1.0);
  e.push(1.0, state(1.0));
  ASSERT_TRUE(e.predict(1.5, out));  // linear through two states: the line is exact
  EXPECT_NEAR(out[1], state(1.5)[1], 1e-14);
  EXPECT_NEAR(out[0], 1.0 + 2.0 * 1.5 - 3.0 * 1.5, 1e-13);  // the chord, not the parabola
  e.push(1.5, state(1.5));                                  // a cut-back: half a step
  e.push(1.75, state(1.75));                                // oldest (t = 0) dropped
  EXPECT_EQ(e.size(), 3);
  EXPECT_EQ(e.time(0), 1.0);
  EXPECT_EQ(e.time(2), 1.75);
  for (double t : {2.0, 2.25, 3.0}) {
    ASSERT_TRUE(e.predict(t, out));
    EXPECT_NEAR(out[0], state(t)[0], 1e-11 * std::abs(state(t)[0]));
    EXPECT_NEAR(out[1], state(t)[1], 1e-12);
  }
}

TEST(Extrapolator, LinearUsesTheLastTwoStatesAndOrderZeroNone) {
  Extrapolator lin(1);
  lin.push(0.0, state(0.0));
  lin.push(1.0, state(1.0));
  lin.push(2.0, state(2.0));
  EXPECT_EQ(lin.size(), 2);
  std::vector<double> out(2);
  ASSERT_TRUE(lin.predict(3.0, out));
  EXPECT_NEAR(out[0], 2.0 * state(2.0)[0] - state(1.0)[0], 1e-12);
  Extrapolator none(0);
  none.push(0.0, state(0.0));
  none.push(1.0, state(1.0));
  EXPECT_FALSE(none.predict(2.0, out));
}

TEST(Extrapolator, AStateThatDoesNotContinueTheHistoryStartsItAgain) {
  Extrapolator e(2);
  e.push(0.0, state(0.0));
  e.push(1.0, state(1.0));
  e.push(1.0, state(1.0));  // not later: a restart of the history
  EXPECT_EQ(e.size(), 1);
  e.push(2.0, std::vector<double>{1.0, 2.0, 3.0});  // another size: too
  EXPECT_EQ(e.size(), 1);
  std::vector<double> out(2);
  EXPECT_FALSE(e.predict(3.0, out));
}

// SecantMemory on a linear residual R(x) = A x - b with a 3 x 3 non-symmetric A: pairs
// (s, A s) are exact secants, so a correction that lies in the span of the stored s_j is
// found exactly (the least-squares residual is zero), whatever the start.
TEST(SecantMemory, CorrectionInTheSpanIsExactAndOthersAreLeastSquares) {
  const double a[3][3] = {{4, 1, 0}, {-1, 3, 1}, {0, 2, 5}};
  auto apply = [&](const std::vector<double>& v) {
    std::vector<double> out(3, 0.0);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) out[i] += a[i][j] * v[j];
    return out;
  };
  const std::vector<std::uint8_t> free(3, 0);
  SecantMemory m(2);
  std::vector<double> x = {0.0, 0.0, 0.0};
  const std::vector<double> r0 = {1.0, 2.0, 3.0};
  EXPECT_FALSE(m.correct(x, r0, free)) << "empty memory";
  const std::vector<double> s1 = {1, 0, 0}, s2 = {0, 1, 1};
  m.push(s1, apply(s1), free);
  m.push(s2, apply(s2), free);
  EXPECT_EQ(m.size(), 2);
  // r = R(x) for x = 0 and b = A e with e in span(s1, s2): the correction is e.
  const std::vector<double> e = {0.5, -2.0, -2.0};  // 0.5 s1 - 2 s2
  const auto ae = apply(e);
  std::vector<double> r = {-ae[0], -ae[1], -ae[2]};
  ASSERT_TRUE(m.correct(x, r, free));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(x[i], e[i], 1e-14);
  // Outside the span: the least-squares residual |r + Y c| is orthogonal to Y.
  std::vector<double> z = {0.0, 0.0, 0.0};
  ASSERT_TRUE(m.correct(z, r0, free));
  const auto az = apply(z);
  std::vector<double> res = {r0[0] + az[0], r0[1] + az[1], r0[2] + az[2]};
  for (const auto& s : {s1, s2}) {
    const auto y = apply(s);
    EXPECT_NEAR(res[0] * y[0] + res[1] * y[1] + res[2] * y[2], 0.0, 1e-13);
  }
  // Capacity 2: a third pair drops the oldest; a zero step adds nothing.
  const std::vector<double> s3 = {0, 0, 1};
  m.push(s3, apply(s3), free);
  EXPECT_EQ(m.size(), 2);
  EXPECT_EQ(m.s(0), s2);
  EXPECT_EQ(m.s(1), s3);
  m.push(std::vector<double>(3, 0.0), std::vector<double>(3, 0.0), free);
  EXPECT_EQ(m.size(), 2);
  // Constrained entries are stored as zero; pairs of another length start afresh.
  SecantMemory c(3);
  c.push(s2, apply(s2), std::vector<std::uint8_t>{0, 0, 1});
  EXPECT_EQ(c.s(0)[2], 0.0);
  EXPECT_EQ(c.y(0)[2], 0.0);
  c.push(std::vector<double>{1.0, 2.0}, std::vector<double>{3.0, 4.0},
         std::vector<std::uint8_t>(2, 0));
  EXPECT_EQ(c.size(), 1);
  std::vector<double> x3(3, 0.0);
  EXPECT_FALSE(c.correct(x3, r0, free)) << "pairs of another length";
  // A pair whose y repeats an earlier one is skipped (no division by ~0).
  SecantMemory d(3);
  d.push(s1, apply(s1), free);
  d.push(s1, apply(s1), free);
  std::vector<double> xd(3, 0.0);
  ASSERT_TRUE(d.correct(xd, r0, free));
  for (double v : xd) EXPECT_TRUE(std::isfinite(v));
  SecantMemory off(0);
  off.push(s1, apply(s1), free);
  EXPECT_EQ(off.size(), 0);
}

}  // namespace
}  // namespace ppm::solver
