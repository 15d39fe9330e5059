// Aperture at fracture points (post/aperture.hpp): phi_cr(m) against design §6.2's table,
// a uniform opening w across a pre-cut crack gives w (2D aligned and oblique, 3D), the
// paper's (43)-(44) against its closed form, and the profile along the extracted path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "post/aperture.hpp"
#include "synthetic.hpp"

namespace ppm::post::testing {
namespace {

TEST(Aperture, DefaultThresholdMatchesDesignTable) {
  // Design §6.2: first row 0.39 (2D, m = 3), 0.42 (2D, m = 4), 0.385 (3D, m = 3.05);
  // phi_cr 2D 0.21, 0.30, 0.34, 0.38, 0.40 (m = 2..6), 3D 0.17, 0.28, 0.32 (m = 2, 3.05, 4).
  EXPECT_NEAR(straight_crack_row_damage(2, 3.0)[0], 11.0 / 28.0, 1e-15);
  EXPECT_NEAR(straight_crack_row_damage(2, 3.0)[1], 6.0 / 28.0, 1e-15);
  EXPECT_NEAR(straight_crack_row_damage(2, 4.0)[0], 0.42, 0.005);
  EXPECT_NEAR(straight_crack_row_damage(3, 3.05)[0], 0.385, 0.005);
  const double two_d[] = {0.21, 0.30, 0.34, 0.38, 0.40};
  for (int m = 2; m <= 6; ++m)
    EXPECT_NEAR(default_damage_threshold(2, m), two_d[m - 2], 0.01) << "m = " << m;
  EXPECT_NEAR(default_damage_threshold(3, 2.0), 0.17, 0.01);
  EXPECT_NEAR(default_damage_threshold(3, 3.05), 0.28, 0.01);
  EXPECT_NEAR(default_damage_threshold(3, 4.0), 0.32, 0.01);
}

struct Opened {
  io::Model model;
  std::vector<double> u;
};

/// A pre-cut straight crack from p0 to p1 (2D) and the displacement +w/2 n on the side
/// that n points to, -w/2 n on the other (n the crack's unit normal).
Opened open_crack(const Vec3& p0, const Vec3& p1, double w, double d, double m) {
  Opened o{lattice_model(2, {80, 60, 0}, d, m), {}};
  o.model.cracks = {polyline_crack({p0, p1})};
  o.model.family.precut = crossing_bonds(o.model, o.model.cracks);
  const double tx = p1[0] - p0[0], ty = p1[1] - p0[1], tl = std::hypot(tx, ty);
  const double nx = -ty / tl, ny = tx / tl;
  const auto& x = o.model.points.x;
  for (Index i = 0; i < o.model.points.size(); ++i) {
    const double side = (x[2 * i] - p0[0]) * nx + (x[2 * i + 1] - p0[1]) * ny > 0 ? 0.5 : -0.5;
    o.u.push_back(side * w * nx);
    o.u.push_back(side * w * ny);
  }
  return o;
}

/// Max relative error of the aperture at fracture points farther than delta from both
/// tips (projected on the crack line).
void check_uniform(Vec3 p0, Vec3 p1, double d, const char* name) {
  const double m = 3.0, w = 1e-4 * d, delta = m * d;
  // p0, p1 in units of d.
  p0 = {p0[0] * d, p0[1] * d, 0};
  p1 = {p1[0] * d, p1[1] * d, 0};
  const Opened o = open_crack(p0, p1, w, d, m);
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  const std::vector<std::uint8_t> none(o.model.family.neighbors.size(), 0);
  const ApertureField f =
      compute_aperture(o.model.points, o.model.family, fo, none, o.u, {}, o.model.horizon);
  const double tx = p1[0] - p0[0], ty = p1[1] - p0[1], L = std::hypot(tx, ty);
  double worst = 0;
  Index n = 0;
  for (Index i = 0; i < o.model.points.size(); ++i) {
    if (!std::isfinite(f.aperture[i])) continue;
    const double s =
        ((o.model.points.x[2 * i] - p0[0]) * tx + (o.model.points.x[2 * i + 1] - p0[1]) * ty) / L;
    if (s < delta || s > L - delta) continue;
    worst = std::max(worst, std::abs(f.aperture[i] - w) / w);
    ++n;
  }
  std::printf("[%s] phi_cr %.4f, %lld fracture points (%lld away from tips), max |a - w|/w %.3e\n",
              name, f.threshold, static_cast<long long>(f.fracture_points),
              static_cast<long long>(n), worst);
  EXPECT_GT(n, static_cast<Index>(L / d));  // at least one row on each side
  EXPECT_LE(worst, 0.01) << name;
}

TEST(Aperture, UniformOpeningAlongLatticeRow) {
  check_uniform({10.0, 30.0, 0}, {70.0, 30.0, 0}, 1.0, "aperture-aligned");
}

TEST(Aperture, UniformOpeningOblique) {
  check_uniform({10.3, 12.1, 0}, {68.2, 47.3, 0}, 0.01, "aperture-oblique");
}

TEST(Aperture, PaperFormulaClosedForm) {
  // First-row point of a lattice-row crack: (43)-(44) give w * mean over its crossing
  // bonds of o_y/|o| (eta = w e_y, c = eta . xi_hat).
  const double d = 1.0, m = 3.0, w = 1e-3;
  const Opened o = open_crack({10.0, 30.0, 0}, {70.0, 30.0, 0}, w, d, m);
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  const std::vector<std::uint8_t> none(o.model.family.neighbors.size(), 0);
  ApertureOptions ao;
  ao.paper = true;
  const ApertureField f =
      compute_aperture(o.model.points, o.model.family, fo, none, o.u, {}, o.model.horizon, ao);
  double expect = 0;
  int k = 0;
  for (const auto& s : discretization::family_stencil(2, m))
    if (s[1] >= 1) expect += s[1] / std::hypot(double(s[0]), double(s[1])), ++k;
  expect *= w / k;
  // Point at x = 40.5, y = 29.5 (first row below the crack).
  Index i = 29 * 80 + 40;
  ASSERT_NEAR(o.model.points.x[2 * i + 1], 29.5, 1e-12);
  std::printf("[aperture-paper] first row: %.6e (closed form %.6e, w = %.1e)\n", f.aperture[i],
              expect, w);
  EXPECT_NEAR(f.aperture[i], expect, 1e-12 * w);
  EXPECT_LT(f.aperture[i], 0.9 * w);  // the paper's form under-reads a clean opening
}

TEST(Aperture, UniformOpening3D) {
  const double d = 1.0, m = 3.0, w = 2e-4, delta = m * d;
  io::Model model = lattice_model(3, {20, 20, 14}, d, m);
  model.cracks = {discretization::crack_from_polygon(
      "plane", {{3.1, 2.7, 7.0}, {16.9, 2.7, 7.0}, {16.9, 17.2, 7.0}, {3.1, 17.2, 7.0}})};
  model.family.precut = crossing_bonds(model, model.cracks);
  std::vector<double> u;
  for (Index i = 0; i < model.points.size(); ++i) {
    u.push_back(0);
    u.push_back(0);
    u.push_back(model.points.x[3 * i + 2] > 7.0 ? 0.5 * w : -0.5 * w);
  }
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  const std::vector<std::uint8_t> none(model.family.neighbors.size(), 0);
  const ApertureField f = compute_aperture(model.points, model.family, fo, none, u, {}, delta);
  double worst = 0;
  Index n = 0;
  for (Index i = 0; i < model.points.size(); ++i) {
    if (!std::isfinite(f.aperture[i])) continue;
    const double x = model.points.x[3 * i], y = model.points.x[3 * i + 1];
    if (x < 3.1 + delta || x > 16.9 - delta || y < 2.7 + delta || y > 17.2 - delta) continue;
    worst = std::max(worst, std::abs(f.aperture[i] - w) / w);
    ++n;
  }
  std::printf("[aperture-3d] phi_cr %.4f, %lld interior fracture points, max |a - w|/w %.3e\n",
              f.threshold, static_cast<long long>(n), worst);
  EXPECT_GT(n, 50);
  EXPECT_LE(worst, 0.01);
}

TEST(Aperture, ProfileAlongExtractedPath) {
  // The pre-cut crack's own bonds give the path; the profile reads w inside and the
  // fracture pressure field where it is set.
  const double d = 1.0, m = 3.0, w = 5e-4, delta = m * d;
  const Opened o = open_crack({10.0, 30.0, 0}, {70.0, 30.0, 0}, w, d, m);
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  const std::vector<std::uint8_t> none(o.model.family.neighbors.size(), 0);
  const ApertureField f =
      compute_aperture(o.model.points, o.model.family, fo, none, o.u, {}, o.model.horizon);
  std::vector<double> pf(static_cast<std::size_t>(o.model.points.size()), std::nan(""));
  for (Index i = 0; i < o.model.points.size(); ++i)
    if (std::isfinite(f.aperture[i])) pf[i] = 1000.0 + o.model.points.x[2 * i];
  const auto paths = extract_paths(
      bond_cloud(o.model.points, o.model.family, o.model.family.precut, fo), d, delta);
  ASSERT_EQ(paths.size(), 1u);
  ASSERT_EQ(paths[0].branches.size(), 1u);
  const auto prof = aperture_profile(paths[0].branches[0], o.model.points, f, pf, 0.5 * d, 1.5 * d);
  double worst = 0, worst_p = 0;
  int n = 0;
  for (const auto& q : prof) {
    if (q.x[0] < 10.0 + delta || q.x[0] > 70.0 - delta) continue;
    worst = std::max(worst, std::abs(q.aperture - w) / w);
    // Fracture pressure linear in x: the symmetric Gaussian mean reads it at the sample
    // point to within the lattice's asymmetry (one point spacing).
    worst_p = std::max(worst_p, std::abs(q.fracture_pressure - (1000.0 + q.x[0])));
    ++n;
  }
  std::printf(
      "[aperture-profile] %zu samples, %d inside: max |a - w|/w %.3e, "
      "max |p_f - p_f(x)| %.3f\n",
      prof.size(), n, worst, worst_p);
  EXPECT_GT(n, 80);
  EXPECT_LE(worst, 0.01);
  EXPECT_LE(worst_p, 0.5 * d);
  EXPECT_NEAR(prof.back().s, paths[0].branches[0].length(), 1e-9);
}

}  // namespace
}  // namespace ppm::post::testing
