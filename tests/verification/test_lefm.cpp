// Linear elastic fracture mechanics checks of the mechanics (issue 3), 2D plane strain,
// dry, quasi-static, displacement-controlled, m = 3, correspondence model, w_cr from G_c
// (calibrate_on_lattice: true; at m = 3 the lattice count of bonds crossing a plane,
// d^3 * sum o_y = 18 d^3, equals the integral (2/3) delta^3 exactly, so the calibration
// does not change w_cr here).
//
// 1. Centre crack of half-length a = 10 delta (total length 2a = 20 delta) in a plate of
//    width W = 3a and grip-to-grip height 2W, pulled apart by its top and bottom rows
//    (u_x = 0 there). LEFM with the Feddersen width correction:
//      K_I = sigma sqrt(pi a) sqrt(sec(pi a / W)),  sigma = P / W,
//      critical when K_I^2 / E' = G_c, E' = E / (1 - nu^2) (plane strain),
//    so P_c = W sqrt(E' G_c / (pi a)) / sqrt(sec(pi a / W)) per unit thickness. The peak
//    top reaction must be P_c within 15 %.
// 2. Pure mode II: an edge crack along the mid-line of a square plate whose top and bottom
//    rows are displaced by +-U along x (u_y = 0). The loading is antisymmetric about the
//    crack line, so K_I = 0. Sign convention: x along the crack towards the tip, y up;
//    the upper face slides in +x relative to the lower, K_II > 0, and the maximum
//    tangential stress criterion (oracles.md) gives the kink theta_c = -arccos(1/3) =
//    -70.53 deg (below the crack line). Measured: the direction of a least-squares line
//    through the midpoints of the bonds broken during the run whose distance from the
//    initial tip is 1-3 delta; asserted within +-10 deg. The antisymmetry also makes the
//    T-stress vanish.
// Measured (Release, correspondence model): centre crack peak / P_c = 1.111, close to
// sqrt(1.26), the running toughness G / G_c = 1.26 that the strip of
// test_fracture_energy.cpp finds at m = 3 (lattice trapping); mode II kink -63.5 deg on a
// plate 30 delta square (crack length 15 delta). The kinked path bends towards the
// far-field direction (-45 deg for simple shear) within a few delta: on a plate 20 delta
// square the same fit gives -59.4 deg, at m = 4 -56.6 deg; the ordinary model gives
// -44.5 deg, and shearing only the cracked half of the grips -44.4 deg.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <vector>

#include "verification_util.hpp"

namespace ppm::test {
namespace {

constexpr double kBulk = 1.0e9, kShear = 0.6e9, kGc = 1.0;  // Pa, Pa, J/m^2
constexpr double kSpacing = 1.0e-3;                         // d [m]
constexpr int kRatio = 3;                                   // m = delta / d

/// Plane-strain modulus E' = E / (1 - nu^2).
double plane_strain_modulus() {
  const double e = 9.0 * kBulk * kShear / (3.0 * kBulk + kShear);
  const double nu = (3.0 * kBulk - 2.0 * kShear) / (2.0 * (3.0 * kBulk + kShear));
  return e / (1.0 - nu * nu);
}

/// Scene text shared by both tests: a box, one crack segment, "top" and "bottom" sets
/// (the outermost row of points each), and the two displacement conditions. The bands
/// within 2 delta of the gripped rows are of the same elastic material without fracture,
/// so that the grips' corners (stress singularities) do not crack.
std::string plate_scene(int m, double w, double h, double cx0, double cx1, double cy,
                        const std::string& bottom_bc, const std::string& top_bc) {
  const double row = 1.01 * kSpacing, band = 2.0 * m * kSpacing;
  return "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: " + point(w, h) +
         "}}\n  spacing: " + num(kSpacing) + "\n  horizon_ratio: " + std::to_string(m) +
         "\n  cracks: [{polyline: [" + point(cx0, cy) + ", " + point(cx1, cy) +
         "]}]\n  sets:\n    bottom: {box: {min: [-1, -1], max: " + point(1, row) +
         "}}\n    top: {box: {min: " + point(-1, h - row) +
         ", max: [1, 1]}}\n  regions:\n    - {material: grip, box: {min: [-1, -1], max: " +
         point(1, band) + "}}\n    - {material: grip, box: {min: " + point(-1, h - band) +
         ", max: [1, 1]}}\nmaterials:\n  rock:\n    bulk_modulus: " + num(kBulk) +
         "\n    shear_modulus: " + num(kShear) +
         "\n    fracture: {energy_release_rate: " + num(kGc) +
         ", calibrate_on_lattice: true}\n  grip:\n    bulk_modulus: " + num(kBulk) +
         "\n    shear_modulus: " + num(kShear) + "\nphysics: {fluid: none, inertia: false}\n" +
         "boundary_conditions:\n  - {set: bottom, displacement: " + bottom_bc +
         "}\n  - {set: top, displacement: " + top_bc +
         "}\ntime: {end: 10, step: 1, staggered: true, max_staggered: 30}\n" +
         "solver: {newton: {rtol: 1.0e-9}}\n";
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(Lefm, CentreCrackPeakLoadFeddersen) {
  const auto t0 = std::chrono::steady_clock::now();
  const double delta = kRatio * kSpacing;
  const double a = 10.0 * delta;  // half-length
  const double w = 3.0 * a, h = 2.0 * w;
  const double e_prime = plane_strain_modulus();
  const double feddersen = std::sqrt(1.0 / std::cos(std::numbers::pi * a / w));
  const double sigma_c = std::sqrt(e_prime * kGc / (std::numbers::pi * a)) / feddersen;
  const double p_c = sigma_c * w;
  // Time unit: the grip opening that strains an uncracked plate to sigma_c.
  const double u_ref = sigma_c * h / e_prime;
  const std::string up = "{x: 0, y: \"" + num(u_ref / 2) + "*t\"}";
  const std::string down = "{x: 0, y: \"" + num(-u_ref / 2) + "*t\"}";
  SceneRun run(plate_scene(kRatio, w, h, w / 2 - a, w / 2 + a, h / 2, down, up),
               "centre_crack.yaml");
  auto& sim = *run;
  // Elastic up to u_ref (the cracked plate is more compliant: the tip bonds first break
  // near 1.35 u_ref), then 2 % steps up to the first breakage and 1 % steps after it.
  // Each step re-solves after bonds break (staggered, at most 30 passes); a step that
  // broke bonds is followed by one that holds the load (+1e-6), so the crack runs at
  // fixed grip opening until it arrests or the reaction has dropped.
  ASSERT_TRUE(sim.advance(1.0));
  double peak = 0.0, peak_time = 0.0, first_break = -1.0;
  double reaction = 0.0;
  while (sim.time() < 3.0) {
    const bool running = sim.last_step().new_broken_bonds > 0;
    ASSERT_TRUE(sim.advance(running ? 1e-6 : first_break < 0 ? 0.02 : 0.01));
    reaction = std::abs(sim.reaction("top")[1]);
    if (first_break < 0 && sim.broken_bond_count() > 0) first_break = sim.time();
    if (reaction > peak) {
      peak = reaction;
      peak_time = sim.time();
    }
    if (reaction < 0.8 * peak) break;
  }
  const double secs = seconds_since(t0);
  std::cout << "centre crack a = 10 delta (half-length), W = 3a, m = 3: " << run.model.points.size()
            << " points; P_c (Feddersen) = " << p_c << " N/m, peak reaction = " << peak
            << " N/m, peak / P_c = " << peak / p_c << " at u / u_ref = " << peak_time
            << " (first breakage at " << first_break
            << ", last reaction / peak = " << reaction / peak << ", " << sim.broken_bond_count()
            << " bonds broken; " << secs << " s)\n";
  ASSERT_GT(first_break, 0.0);
  EXPECT_LT(reaction, 0.8 * peak) << "no load drop after the peak";
  EXPECT_NEAR(peak / p_c, 1.0, 0.15);
}

TEST(Lefm, ModeTwoKinkAngle) {
  const auto t0 = std::chrono::steady_clock::now();
  const int m = kRatio;
  const double delta = m * kSpacing;
  const double l = 30.0 * delta;  // square plate; crack length and ligament l / 2
  const double tip_x = l / 2, tip_y = l / 2;
  const double e_prime = plane_strain_modulus();
  // Time unit: the shear displacement at which tau sqrt(pi a) reaches sqrt(E' G_c).
  const double tau_c = std::sqrt(e_prime * kGc / (std::numbers::pi * tip_x));
  const double u_ref = tau_c / kShear * l / 2;
  const std::string right = "{x: \"" + num(u_ref) + "*t\", y: 0}";
  const std::string left = "{x: \"" + num(-u_ref) + "*t\", y: 0}";
  SceneRun run(plate_scene(m, l, l, 0, tip_x, tip_y, left, right), "mode_two.yaml");
  auto& sim = *run;
  const auto& pts = run.model.points;
  const auto& fam = run.model.family;
  // Midpoints (relative to the tip) of bonds broken during the run.
  auto broken_midpoints = [&]() {
    std::vector<std::array<double, 2>> mids;
    const auto broken = sim.broken();
    for (Index i = 0; i < pts.size(); ++i)
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Index j = fam.neighbors[b];
        if (j < i || !broken[b] || fam.precut[b]) continue;
        mids.push_back({0.5 * (pts.coords(i)[0] + pts.coords(j)[0]) - tip_x,
                        0.5 * (pts.coords(i)[1] + pts.coords(j)[1]) - tip_y});
      }
    return mids;
  };
  auto reach = [&]() {
    double r = 0.0;
    for (const auto& p : broken_midpoints())
      if (std::hypot(p[0], p[1]) < 5.0 * delta) r = std::max(r, std::hypot(p[0], p[1]));
    return r;
  };
  // Elastic up to u_ref, 1 % steps until bonds break, then the load is held (+1e-6 per
  // step, each re-solved after breakage) while the crack runs 3.5 delta from the tip.
  ASSERT_TRUE(sim.advance(1.0));
  while (reach() < 3.5 * delta && sim.time() < 5.0)
    ASSERT_TRUE(sim.advance(sim.last_step().new_broken_bonds > 0 ? 1e-6 : 0.01));
  // Total least-squares line through the midpoints 1-3 delta from the tip; its
  // direction is oriented away from the tip.
  double sx = 0, sy = 0;
  std::vector<std::array<double, 2>> sel;
  for (const auto& p : broken_midpoints()) {
    const double r = std::hypot(p[0], p[1]);
    if (r >= delta && r <= 3.0 * delta) sel.push_back(p);
  }
  ASSERT_GE(sel.size(), 3u) << "too few broken bonds 1-3 delta from the tip";
  for (const auto& p : sel) {
    sx += p[0];
    sy += p[1];
  }
  const double n = static_cast<double>(sel.size());
  const double mx = sx / n, my = sy / n;
  double cxx = 0, cyy = 0, cxy = 0;
  for (const auto& p : sel) {
    cxx += (p[0] - mx) * (p[0] - mx);
    cyy += (p[1] - my) * (p[1] - my);
    cxy += (p[0] - mx) * (p[1] - my);
  }
  const double phi = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
  double dx = std::cos(phi), dy = std::sin(phi);
  if (dx * mx + dy * my < 0) {
    dx = -dx;
    dy = -dy;
  }
  const double angle = std::atan2(dy, dx) * 180.0 / std::numbers::pi;
  const double centroid_angle = std::atan2(my, mx) * 180.0 / std::numbers::pi;
  const double expected = -std::acos(1.0 / 3.0) * 180.0 / std::numbers::pi;
  std::cout << "mode II, m = " << m << ", " << pts.size() << " points: kink angle (line fit of "
            << sel.size() << " broken-bond midpoints 1-3 delta from the tip) = " << angle
            << " deg, tip-to-centroid direction = " << centroid_angle << " deg, MTS = " << expected
            << " deg; stopped at u / u_ref = " << sim.time() << ", " << sim.broken_bond_count()
            << " bonds broken (" << seconds_since(t0) << " s)\n";
  EXPECT_NEAR(angle, expected, 10.0);
}

}  // namespace
}  // namespace ppm::test
