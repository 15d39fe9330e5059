// Manufactured non-affine solution in 3D (issue 3): as the 2D test, with the body
// force b = -div sigma(u) and the frame values evaluated here. A 3D tangent with the
// 2 delta stencil at m = 3 and the resolution a rate needs does not fit a test (about
// 2700 entries per row), so this test solves the linear (small-strain) equilibrium
// f_int(u) = b V matrix-free by conjugate gradients on physics::Mechanics::internal_force
// (f_int is linear in u and its Jacobian symmetric positive definite on the free dofs).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>

#include "physics/mechanics.hpp"
#include "verification_util.hpp"

namespace ppm::test {
namespace {

constexpr double kBulk = 1.0e9, kShear = 0.6e9;
constexpr double kLambda = kBulk - 2.0 * kShear / 3.0, kMu = kShear;
constexpr double kAmp = 1.0e-4;         // [m]
const double kWave = std::numbers::pi;  // k [1/m]

// u = A (sin kx sin ky cos kz, cos kx sin kz, sin ky sin kz), b = -div sigma(u) (sympy).
void exact(const double* x, double* u, double* b) {
  const double k = kWave, a = kAmp, l = kLambda, m = kMu;
  const double sx = std::sin(k * x[0]), cx = std::cos(k * x[0]);
  const double sy = std::sin(k * x[1]), cy = std::cos(k * x[1]);
  const double sz = std::sin(k * x[2]), cz = std::cos(k * x[2]);
  u[0] = a * sx * sy * cz;
  u[1] = a * cx * sz;
  u[2] = a * sy * sz;
  const double ak2 = a * k * k;
  b[0] = ak2 * (l + 4 * m) * sx * sy * cz;
  b[1] = -ak2 * ((l + m) * cx * cy * cz + (l + m) * cy * cz - 2 * m * sz * cx);
  b[2] = ak2 * sy * sz * ((l + m) * cx + l + 3 * m);
}

struct MmsResult {
  double error = 0.0;  ///< max over body points of |u_h - u| / A
  double seconds = 0.0;
  Index points = 0;
  int iterations = 0;
};

/// Body [0, 1]^3 with a prescribed frame of thickness 2 delta, m = 3, G_s given.
MmsResult run_3d(int n, double gs) {
  const double d = 1.0 / n, fr = 6 * d;
  const std::string yaml =
      "ppm: 1\ndimension: 3\ngeometry:\n  domain: {box: {min: " + point(-fr, -fr, -fr) +
      ", max: " + point(1 + fr, 1 + fr, 1 + fr) + "}}\n  spacing: " + num(d) +
      "\n  horizon_ratio: 3\n  sets:\n    body: {box: {min: [0, 0, 0], max: [1, 1, 1]}}\n"
      "materials:\n  rock:\n    model: correspondence_elastic\n    bulk_modulus: " +
      num(kBulk) + "\n    shear_modulus: " + num(kShear) + "\n    stabilization: " + num(gs) +
      "\ntime: {end: 1, step: 1}\n";
  const auto t0 = std::chrono::steady_clock::now();
  const auto scene = io::parse_scene_text(yaml, "mms3d.yaml");
  const auto model = simulation::build_model(scene);
  physics::MechanicsMaterial mat;
  mat.model = scene.materials[0].model;
  physics::MechanicsOptions mo;
  mo.horizon = model.horizon;
  mo.family.horizon_ratio = scene.geometry.horizon_ratio;
  const physics::Mechanics mech(model.points, model.family, {mat}, model.points.region, mo);

  const Index np = model.points.size(), nd = 3 * np;
  std::vector<std::uint8_t> is_free(nd, 0);
  for (Index p : model.sets.at("body"))
    for (int c = 0; c < 3; ++c) is_free[3 * p + c] = 1;
  std::vector<double> ue(nd), f(nd), w(nd, 0.0), r(nd), pdir(nd), q(nd), ud(nd, 0.0);
  for (Index p = 0; p < np; ++p) {
    double b[3];
    exact(model.points.coords(p), &ue[3 * p], b);
    for (int c = 0; c < 3; ++c) {
      f[3 * p + c] = is_free[3 * p + c] ? b[c] * model.points.volume[p] : 0.0;
      if (!is_free[3 * p + c]) ud[3 * p + c] = ue[3 * p + c];
    }
  }
  // r = f_ext - f_int(u_D) on the free dofs; CG for f_int(w) = r with w = 0 on the frame.
  mech.internal_force(ud, {}, q);
  for (Index i = 0; i < nd; ++i) r[i] = is_free[i] ? f[i] - q[i] : 0.0;
  auto dotp = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0.0;
    for (Index i = 0; i < nd; ++i) s += a[i] * b[i];
    return s;
  };
  pdir = r;
  double rr = dotp(r, r);
  const double rr0 = rr;
  MmsResult res;
  while (rr > 1e-24 * rr0 && res.iterations < 5000) {
    mech.internal_force(pdir, {}, q);
    for (Index i = 0; i < nd; ++i)
      if (!is_free[i]) q[i] = 0.0;
    const double alpha = rr / dotp(pdir, q);
    for (Index i = 0; i < nd; ++i) {
      w[i] += alpha * pdir[i];
      r[i] -= alpha * q[i];
    }
    const double rr_new = dotp(r, r);
    for (Index i = 0; i < nd; ++i) pdir[i] = r[i] + (rr_new / rr) * pdir[i];
    rr = rr_new;
    ++res.iterations;
  }
  double err = 0.0;
  for (Index i = 0; i < nd; ++i)
    if (is_free[i]) err = std::max(err, std::abs(w[i] - ue[i]));
  res.error = err / kAmp;
  res.points = np;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

// Measured (Release): errors 0.288, 0.215, 0.162 at n = 10, 13, 16 (k delta = 0.94 to
// 0.59), rates 1.12 and 1.34: still pre-asymptotic (the 2D test at the same k delta gives
// 1.46 before reaching 1.92), the rate rising toward 2. A finer 3D run does not fit the
// test budget; the band asserts the trend.
TEST(Manufactured, ThreeDimensionalConvergesAtFixedM) {
  const int ns[3] = {10, 13, 16};
  MmsResult r[3];
  for (int i = 0; i < 3; ++i) {
    r[i] = run_3d(ns[i], 1.0);
    std::cout << "3D n = " << ns[i] << ", " << r[i].points << " points, CG " << r[i].iterations
              << ": error " << r[i].error << " (" << r[i].seconds << " s)\n";
  }
  const double r01 = rate(1.0 / ns[0], r[0].error, 1.0 / ns[1], r[1].error);
  const double r12 = rate(1.0 / ns[1], r[1].error, 1.0 / ns[2], r[2].error);
  std::cout << "3D observed rates " << r01 << ", " << r12 << "\n";
  EXPECT_GT(r01, 1.0);
  EXPECT_GT(r12, 1.2);
  EXPECT_LT(r12, 2.5);
  EXPECT_GT(r12, r01);  // rising toward the asymptotic 2
  EXPECT_LT(r[2].error, 0.18);
}

}  // namespace
}  // namespace ppm::test
