// Manufactured non-affine solution (issue 3): u(x) smooth, b = -div sigma(u) of the
// continuum linear elastic operator (plane strain in 2D), applied as a force density;
// u prescribed on a frame of thickness 2 delta around the body, so every point of the
// body sees only points with complete families. The interior error must fall as delta
// shrinks at fixed m = 3.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>

#include "verification_util.hpp"

namespace ppm::test {
namespace {

constexpr double kBulk = 1.0e9, kShear = 0.6e9;
constexpr double kLambda = kBulk - 2.0 * kShear / 3.0, kMu = kShear;
constexpr double kAmp = 1.0e-4;         // [m]
const double kWave = std::numbers::pi;  // k [1/m]: half a wavelength across [0, 1]

// 2D field u = A (sin kx sin ky, cos kx sin 2ky) and b = -div sigma(u) (sympy).
double u2(int c, double x, double y) {
  const double k = kWave;
  return c == 0 ? kAmp * std::sin(k * x) * std::sin(k * y)
                : kAmp * std::cos(k * x) * std::sin(2 * k * y);
}
std::string u2_expr(int c) {
  const std::string k = num(kWave), a = num(kAmp);
  return c == 0 ? a + "*sin(" + k + "*x)*sin(" + k + "*y)"
                : a + "*cos(" + k + "*x)*sin(2*" + k + "*y)";
}
std::string b2_expr(int c) {
  const double k = kWave, a = kAmp * k * k, l = kLambda, m = kMu;
  const std::string ks = num(k);
  if (c == 0)
    return num(a) + "*sin(" + ks + "*x)*(" + num(l + 3 * m) + "*sin(" + ks + "*y) + " +
           num(2 * (l + m)) + "*cos(2*" + ks + "*y))";
  return num(a) + "*cos(" + ks + "*x)*cos(" + ks + "*y)*(" + num(8 * l + 18 * m) + "*sin(" + ks +
         "*y) - " + num(l + m) + ")";
}

struct MmsResult {
  double error = 0.0;  ///< max over body points of |u_h - u| / max |u|
  double seconds = 0.0;
  Index points = 0;
};

/// Body [0, 1]^2, frame of thickness 2 delta (lattice multiple) prescribed.
MmsResult run_2d(int n, double gs) {
  const double d = 1.0 / n, frame = 6 * d;
  const std::string yaml =
      "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: " + point(-frame, -frame) +
      ", max: " + point(1 + frame, 1 + frame) + "}}\n  spacing: " + num(d) +
      "\n  horizon_ratio: 3\n  sets:\n    all: {box: {min: [-9, -9], max: [9, 9]}}\n"
      "    body: {box: {min: [0, 0], max: [1, 1]}}\n    frame: {difference: [all, body]}\n"
      "materials:\n  rock:\n    model: correspondence_elastic\n    bulk_modulus: " +
      num(kBulk) + "\n    shear_modulus: " + num(kShear) + "\n    stabilization: " + num(gs) +
      "\nphysics: {fluid: none, inertia: false}\nboundary_conditions:\n"
      "  - {set: frame, displacement: {x: \"" +
      u2_expr(0) + "\", y: \"" + u2_expr(1) + "\"}}\n  - {set: body, force_density: {x: \"" +
      b2_expr(0) + "\", y: \"" + b2_expr(1) +
      "\"}}\ntime: {end: 1, step: 1}\nsolver: {newton: {rtol: 1.0e-12}}\n";
  const auto t0 = std::chrono::steady_clock::now();
  SceneRun run(yaml, "mms2d.yaml");
  EXPECT_TRUE(run->advance(1.0));
  MmsResult res;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.points = run.model.points.size();
  const auto u = run->displacement();
  double err = 0.0;
  for (Index p : run.model.sets.at("body")) {
    const double* x = run.model.points.coords(p);
    for (int c = 0; c < 2; ++c) err = std::max(err, std::abs(u[p * 2 + c] - u2(c, x[0], x[1])));
  }
  res.error = err / kAmp;
  return res;
}

// Measured (Release): G_s = 1: errors 0.1225, 0.03634, 0.009604 at n = 30, 60, 120
// (rates 1.75, 1.92, approaching 2); G_s = 0.01: 0.0971, 0.01754 at n = 30, 60 (rate 2.47,
// 2.11 from 60 to 120): the stabilization does not limit the rate, it adds to the error
// constant at coarse delta.
TEST(Manufactured, PlaneStrainConvergesAtFixedM) {
  const int ns[3] = {30, 60, 120};
  MmsResult r[3];
  for (int i = 0; i < 3; ++i) {
    r[i] = run_2d(ns[i], 1.0);
    std::cout << "2D G_s = 1, n = " << ns[i] << ", " << r[i].points << " points: error "
              << r[i].error << " (" << r[i].seconds << " s)\n";
  }
  const double r01 = rate(1.0 / ns[0], r[0].error, 1.0 / ns[1], r[1].error);
  const double r12 = rate(1.0 / ns[1], r[1].error, 1.0 / ns[2], r[2].error);
  std::cout << "2D G_s = 1 observed rates " << r01 << ", " << r12 << "\n";
  EXPECT_GT(r01, 1.6);
  EXPECT_LT(r01, 2.2);
  EXPECT_GT(r12, 1.8);
  EXPECT_LT(r12, 2.2);
  EXPECT_LT(r[2].error, 0.012);
  // G_s -> small: the error constant falls, the rate stays >= 2.
  const auto s0 = run_2d(ns[0], 0.01), s1 = run_2d(ns[1], 0.01);
  const double rs = rate(1.0 / ns[0], s0.error, 1.0 / ns[1], s1.error);
  std::cout << "2D G_s = 0.01: errors " << s0.error << ", " << s1.error << ", rate " << rs << "\n";
  EXPECT_GT(rs, 1.8);
  EXPECT_LT(s1.error, r[1].error);
}

}  // namespace
}  // namespace ppm::test
