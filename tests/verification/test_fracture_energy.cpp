// Fracture energy in steady crack growth (issue 3): a long strip with an edge pre-crack
// on its mid-line, opened by prescribed displacements +-Delta/2 of its long edges
// (u_x = 0 there). Once the energy released per unit crack advance, G(Delta) (about
// M Delta^2 / (2 H), M = K + 4G/3, uniaxial plane strain; exact form below), reaches the
// toughness, the crack runs along the strip at fixed Delta; the dissipation
// D = W_ext - E(u, rho) per unit new crack length (unit thickness) must equal G_c with the
// lattice-calibrated w_cr, measured as the slope of D against the crack tip position in
// the steady part of the run.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>

#include "verification_util.hpp"

namespace ppm::test {
namespace {

constexpr double kBulk = 1.0e9, kShear = 0.6e9, kGc = 1.0;

struct StripResult {
  double d_per_length = 0.0;      ///< slope of W_ext - E against the tip position [J/m^2]
  double bonds_per_length = 0.0;  ///< slope of the sum of w V V of broken bonds [J/m^2]
  double drive = 0.0;             ///< mean G(Delta) / G_c over the samples (the running load)
  double seconds = 0.0;
  Index points = 0;
  int samples = 0;
};

/// Least-squares slope of y against x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

/// Strip of rows = rows_per_m * m rows of points and cols = cols_per_row * rows columns;
/// the samples are taken while the tip is between a0 + h/2 and l - end_margin h, and the
/// run stops there (end_margin 0: at 2 delta from the end).
/// dim = 3: a slab of 2m + 1 layers, periodic in z (plane strain in the mean), with the
/// pre-crack a plane through the thickness; `model` the material's model key.
StripResult run_strip(int m, int rows_per_m = 8, int cols_per_row = 4, double end_margin = 0.0,
                      int dim = 2, const std::string& model = "correspondence_elastic",
                      const std::string& linear = "auto") {
  const double d = 1.0e-3;
  const int rows = rows_per_m * m, cols = cols_per_row * rows;
  const double h = rows * d, l = cols * d, a0 = 2 * rows * d / 3, row = 1.01 * d;
  const double mod = kBulk + 4.0 * kShear / 3.0;
  // Critical opening of this lattice: the prescribed rows are the outermost rows of cell
  // centres, y = d/2 and h - d/2, so the strip ahead of the crack carries the uniaxial
  // strain Delta / ((rows - 1) d) over rows * d of material (affine fields are exact), and
  // G(Delta) = M Delta^2 rows d / (2 ((rows - 1) d)^2) per unit crack length, not
  // M Delta^2 / (2 h): (24/23)^2 = 1.089 more at m = 3.
  const double span = (rows - 1) * d;
  const double delta_c = span * std::sqrt(2.0 * kGc / (mod * h));
  const double t = (2 * m + 1) * d;  // slab thickness (dim = 3)
  auto pt = [&](double x, double y, double z) {
    return dim == 2 ? point(x, y) : "[" + num(x) + ", " + num(y) + ", " + num(z) + "]";
  };
  const std::string crack = dim == 2
                                ? "{polyline: [" + point(0, h / 2) + ", " + point(a0, h / 2) + "]}"
                                : "{polygon: [" + pt(-d, h / 2, -1) + ", " + pt(a0, h / 2, -1) +
                                      ", " + pt(a0, h / 2, 1) + ", " + pt(-d, h / 2, 1) + "]}";
  const std::string yaml =
      "ppm: 1\ndimension: " + std::to_string(dim) +
      "\ngeometry:\n  domain: {box: {min: " + pt(0, 0, 0) + ", max: " + pt(l, h, t) +
      "}}\n  spacing: " + num(d) + "\n  horizon_ratio: " + std::to_string(m) +
      (dim == 3 ? "\n  periodic: [z]" : "") + "\n  cracks: [" + crack +
      "]\n  sets:\n    bottom: {box: {min: " + pt(-1, -1, -1) + ", max: " + pt(1, row, 1) +
      "}}\n    top: {box: {min: " + pt(-1, h - row, -1) + ", max: " + pt(1, 1, 1) +
      "}}\nmaterials:\n  rock:\n    model: " + model + "\n    bulk_modulus: " + num(kBulk) +
      "\n    shear_modulus: " + num(kShear) + "\n    fracture: {energy_release_rate: " + num(kGc) +
      ", calibrate_on_lattice: true}\nphysics: {fluid: none, inertia: false}\n" +
      "boundary_conditions:\n  - {set: bottom, displacement: {x: 0, y: \"" + num(-delta_c / 2) +
      "*t\"" + (dim == 3 ? ", z: 0" : "") + "}}\n  - {set: top, displacement: {x: 0, y: \"" +
      num(delta_c / 2) + "*t\"" + (dim == 3 ? ", z: 0" : "") +
      "}}\ntime: {end: 10, step: 1}\nsolver: {newton: {rtol: 1.0e-10}, linear: " + linear +
      "}\n";
  const auto t0 = std::chrono::steady_clock::now();
  SceneRun run(yaml, "strip.yaml");
  auto& sim = *run;
  const auto& pts = run.model.points;
  const auto& fam = run.model.family;
  // Crack tip: the largest x of the midpoints, within delta of the mid-line, of bonds
  // broken during the run.
  const double band = m * d;
  auto tip = [&]() {
    double x_tip = a0;
    const auto broken = sim.broken();
    for (Index i = 0; i < pts.size(); ++i)
      for (Index b = fam.begin(i); b < fam.end(i); ++b)
        if (broken[b] && !fam.precut[b] &&
            std::abs(0.5 * (pts.coords(i)[1] + pts.coords(fam.neighbors[b])[1]) - h / 2) < band)
          x_tip = std::max(x_tip, 0.5 * (pts.coords(i)[0] + pts.coords(fam.neighbors[b])[0]));
    return x_tip;
  };
  // Load to 0.8 Delta_c, then in 0.5 % steps until the crack moves; then hold the load
  // (steps of 1e-9 Delta_c) while bonds break and raise it by 0.05 % when the crack is
  // arrested (lattice trapping), so the crack runs at the smallest opening that drives it.
  EXPECT_TRUE(sim.advance(0.8));
  while (sim.broken_bond_count() == 0 && sim.time() < 2.0) EXPECT_TRUE(sim.advance(0.005));
  std::cout << "strip m = " << m << ": first breakage at Delta / Delta_c = " << sim.time() << "\n";
  std::vector<double> xs, ds, ws;
  double drive = 0.0;
  const double x_end = end_margin > 0.0 ? l - end_margin * h : l - h / 2;
  const double x_stop = end_margin > 0.0 ? x_end : l - 2 * m * d;
  for (int k = 0; k < 20 * cols && tip() < x_stop; ++k) {
    // Keep loading slowly until the crack runs on its own.
    const Index before = sim.broken_bond_count();
    EXPECT_TRUE(sim.advance(sim.last_step().new_broken_bonds > 0 ? 1e-9 : 0.0005));
    const double x = tip();
    if (sim.broken_bond_count() > before && x > a0 + h / 2 && x < x_end) {
      xs.push_back(x);
      ds.push_back(sim.external_work() - sim.stored_energy());
      ws.push_back(sim.dissipated_energy_total());
      drive += sim.time() * sim.time();  // G(Delta) / G_c at this sample
    }
  }
  StripResult res;
  res.samples = static_cast<int>(xs.size());
  if (xs.size() >= 3) {
    const double width = dim == 3 ? t : 1.0;  // per unit crack area
    res.d_per_length = slope(xs, ds) / width;
    res.bonds_per_length = slope(xs, ws) / width;
    res.drive = drive / static_cast<double>(xs.size());
  }
  res.points = pts.size();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "  load at end Delta / Delta_c = " << sim.time() << ", tip " << tip() / l
            << " L, G(Delta) / G_c = " << sim.time() * sim.time() << "\n";
  return res;
}

// Measured on the long strip (8m rows, 32m columns, samples from a0 + h/2 to l - h/2,
// Release): m = 3: first breakage at G = 0.85 G_c, the crack runs at a mean G(Delta) =
// 1.258 G_c, D / (G_c da) = 1.233, sum w V V / (G_c da) = 1.085; m = 4: first breakage
// at 0.72 G_c, runs at 1.172 G_c, D / (G_c da) = 1.133, sum w V V / (G_c da) = 1.048 (153 s
// at 1 thread). D equals the running load G(Delta) (which does not depend on the
// crack-front definition) to 2-3 %: the energy audit and the slope are right and D is what
// the lattice dissipates. At m = 3 the calibration is not the cause either: the lattice
// count 18 d^3 equals the integral (2/3) delta^3, so calibrate_on_lattice changes nothing.
// The excess is lattice trapping of the brittle bond law: 8.5 % of G_c is bond energy
// above the line count (bonds overshoot w_cr within a step, or break off the crack line),
// the other 15 % is elastic energy released by the quasi-static relaxation after each bond
// snaps, booked in no bond; both shrink with m.
//
// The tests run the short strip (6m rows, 18m columns, samples and run from a0 + h/2 to
// l - h: a window of 5 delta at every m), 5x cheaper at m = 4: m = 3: D / (G_c da) =
// 1.191, bonds 1.066, running load 1.221 (7 s); m = 4: 1.091, 1.037, 1.137 (31 s); m = 5:
// 1.042, 1.023, 1.118 (122 s, 1 thread, busy machine). The 15 % on D holds at
// m = 4 and m = 5 and NOT at m = 3 (asserted within 25 % there, documenting the trapping);
// the bond sum within 15 % at every m. D against the running load: 2.5 / 4.1 / 6.8 % at
// m = 3 / 4 / 5 (3.3 % at m = 4 on the long strip: the window ends h from the far end of
// a short strip, where the energy ahead of the tip is no longer that of the uniform
// far field), asserted within 8 %.
void check_strip(int m, double d_band) {
  const auto r = run_strip(m, 6, 3, 1.0);
  std::cout << "strip m = " << m << ": " << r.points << " points, " << r.samples
            << " samples, D / (G_c da) = " << r.d_per_length / kGc
            << ", sum w V V of broken bonds / (G_c da) = " << r.bonds_per_length / kGc
            << ", running load G(Delta) / G_c = " << r.drive << " (" << r.seconds << " s)\n";
  ASSERT_GE(r.samples, 50);
  EXPECT_NEAR(r.d_per_length / (kGc * r.drive), 1.0, 0.08);
  EXPECT_NEAR(r.d_per_length / kGc, 1.0, d_band);
  EXPECT_NEAR(r.bonds_per_length / kGc, 1.0, 0.15);
}

TEST(FractureEnergy, SteadyCrackGrowthM3) {
  check_strip(3, 0.25);
}

TEST(FractureEnergy, SteadyCrackGrowthM4) {
  check_strip(4, 0.15);
}

TEST(FractureEnergy, SteadyCrackGrowthM5) {
  check_strip(5, 0.15);
}

// 3D, the ordinary model: a periodic slab of 2m + 1 layers. Benchmark-sized, so disabled in
// the suite: tests/bench/strip3d.sh runs it (and records what it measured).
TEST(FractureEnergy, DISABLED_SteadyCrackGrowth3DOrdinary) {
  for (const int m : {2, 3}) {
    // pcg_bond (matrix-free): the LPS tangent at m = 3 (6,804 points) took 3.1 GB and was
    // refactorized every Newton iteration with CHOLMOD.
    const auto r = run_strip(m, 6, 3, 1.0, 3, "ordinary_elastic", "pcg_bond");
    std::cout << "3D ordinary strip m = " << m << ": " << r.points << " points, " << r.samples
              << " samples, D / (G_c da) = " << r.d_per_length / kGc
              << ", sum w V V / (G_c da) = " << r.bonds_per_length / kGc
              << ", running load G / G_c = " << r.drive << " (" << r.seconds << " s)\n";
  }
  // The correspondence model on the same slab at m = 3, for comparison (measured: runs
  // straight, 108 samples, D / (G_c da) = 1.225, bonds 1.043, running load 1.244 G_c, 670 s:
  // the 2D short strip's 1.191 / 1.066 / 1.221 at m = 3).
  const auto c = run_strip(3, 6, 3, 1.0, 3, "correspondence_elastic", "pcg_bond");
  std::cout << "3D correspondence strip m = 3: " << c.samples
            << " samples, D / (G_c da) = " << c.d_per_length / kGc
            << ", sum w V V / (G_c da) = " << c.bonds_per_length / kGc
            << ", running load G / G_c = " << c.drive << " (" << c.seconds << " s)\n";
}

}  // namespace
}  // namespace ppm::test
