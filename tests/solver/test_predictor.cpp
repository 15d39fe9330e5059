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

}  // namespace
}  // namespace ppm::solver
