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
  Index broken = 0;    ///< bonds broken during the run
  Index off_line = 0;  ///< of those, with midpoints more than delta from the mid-line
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

/// One strip run: rows = rows_per_m * m rows of points and cols = cols_per_row * rows
/// columns; the samples are taken while the tip is between a0 + h/2 and l - end_margin h,
/// and the run stops there (end_margin 0: at 2 delta from the end). dim = 3: a slab of
/// 2m + 1 layers, periodic in z (plane strain in the mean), with the pre-crack a plane
/// through the thickness. The grips are the grip_rows outermost rows of points on each
/// long edge (1: the edge rows only; m: a layer of thickness delta, so that no point of
/// the strip has a family cut by the grip's free edge).
struct StripSetup {
  int m = 3;
  int rows_per_m = 6;
  int cols_per_row = 3;
  double end_margin = 1.0;
  int dim = 2;
  std::string model = "correspondence_elastic";
  std::string linear = "auto";
  int grip_rows = 1;
  std::string influence = "constant";
};

/// The strip's scene at openings +-delta/2 * t of the grips: with the edge pre-crack, or
/// (reference) uncracked and periodic along the strip, whose stored energy per unit length
/// is the energy a crack running through the strip releases per unit advance.
std::string strip_yaml(const StripSetup& s, double delta, bool reference) {
  const double d = 1.0e-3;
  const int rows = s.rows_per_m * s.m, cols = s.cols_per_row * rows;
  const double h = rows * d, l = cols * d, a0 = 2 * rows * d / 3, grip = (s.grip_rows + 0.01) * d;
  const double t = (2 * s.m + 1) * d;  // slab thickness (dim = 3)
  const int dim = s.dim;
  auto pt = [&](double x, double y, double z) {
    return dim == 2 ? point(x, y) : "[" + num(x) + ", " + num(y) + ", " + num(z) + "]";
  };
  const std::string crack = dim == 2
                                ? "{polyline: [" + point(0, h / 2) + ", " + point(a0, h / 2) + "]}"
                                : "{polygon: [" + pt(-d, h / 2, -1) + ", " + pt(a0, h / 2, -1) +
                                      ", " + pt(a0, h / 2, 1) + ", " + pt(-d, h / 2, 1) + "]}";
  std::string periodic = reference ? (dim == 3 ? "[x, z]" : "[x]") : (dim == 3 ? "[z]" : "");
  return "ppm: 1\ndimension: " + std::to_string(dim) +
         "\ngeometry:\n  domain: {box: {min: " + pt(0, 0, 0) + ", max: " + pt(l, h, t) +
         "}}\n  spacing: " + num(d) + "\n  horizon_ratio: " + std::to_string(s.m) +
         (periodic.empty() ? "" : "\n  periodic: " + periodic) +
         (reference ? "" : "\n  cracks: [" + crack + "]") +
         "\n  sets:\n    bottom: {box: {min: " + pt(-1, -1, -1) + ", max: " + pt(1, grip, 1) +
         "}}\n    top: {box: {min: " + pt(-1, h - grip, -1) + ", max: " + pt(1, 1, 1) +
         "}}\nmaterials:\n  rock:\n    model: " + s.model + "\n    influence: " + s.influence +
         "\n    bulk_modulus: " + num(kBulk) + "\n    shear_modulus: " + num(kShear) +
         "\n    fracture: {energy_release_rate: " + num(kGc) +
         ", calibrate_on_lattice: true}\nphysics: {fluid: none, inertia: false}\n" +
         "boundary_conditions:\n  - {set: bottom, displacement: {x: 0, y: \"" + num(-delta / 2) +
         "*t\"" + (dim == 3 ? ", z: 0" : "") + "}}\n  - {set: top, displacement: {x: 0, y: \"" +
         num(delta / 2) + "*t\"" + (dim == 3 ? ", z: 0" : "") +
         "}}\ntime: {end: " + (reference ? "1" : "10") +
         ", step: 1}\nsolver: {newton: {rtol: 1.0e-10}, linear: " + s.linear + "}\n";
}

StripResult run_strip(const StripSetup& s) {
  const int m = s.m, dim = s.dim;
  const double d = 1.0e-3;
  const int rows = s.rows_per_m * m, cols = s.cols_per_row * rows;
  const double h = rows * d, l = cols * d, a0 = 2 * rows * d / 3;
  const double mod = kBulk + 4.0 * kShear / 3.0;
  const double t = (2 * m + 1) * d;         // slab thickness (dim = 3)
  const double width = dim == 3 ? t : 1.0;  // per unit crack area
  // Critical opening of this lattice. With one grip row the prescribed rows are the
  // outermost rows of cell centres, y = d/2 and h - d/2, so the strip ahead of the crack
  // carries the uniaxial strain Delta / ((rows - 1) d) over rows * d of material (affine
  // fields are exact), and G(Delta) = M Delta^2 rows d / (2 ((rows - 1) d)^2) per unit
  // crack length, not M Delta^2 / (2 h): (24/23)^2 = 1.089 more at m = 3. Thicker grips
  // leave no affine field near their edges, so G(Delta) is measured instead: the stored
  // energy per unit length of the uncracked strip, periodic along its length (exact for
  // the lattice; it equals the formula to 1e-9 with one grip row).
  const double span = (rows - 1) * d;
  double delta_c = span * std::sqrt(2.0 * kGc / (mod * h));
  {
    SceneRun ref(strip_yaml(s, delta_c, true), "strip-reference.yaml");
    EXPECT_TRUE(ref->advance(1.0));
    const double g = ref->stored_energy() / (l * width);  // G at the formula's delta_c
    delta_c *= std::sqrt(kGc / g);
  }
  const auto t0 = std::chrono::steady_clock::now();
  SceneRun run(strip_yaml(s, delta_c, false), "strip.yaml");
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
  const double x_end = s.end_margin > 0.0 ? l - s.end_margin * h : l - h / 2;
  const double x_stop = s.end_margin > 0.0 ? x_end : l - 2 * m * d;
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
    res.d_per_length = slope(xs, ds) / width;
    res.bonds_per_length = slope(xs, ws) / width;
    res.drive = drive / static_cast<double>(xs.size());
  }
  res.points = pts.size();
  res.broken = sim.broken_bond_count();
  {
    const auto broken = sim.broken();
    for (Index i = 0; i < pts.size(); ++i)
      for (Index b = fam.begin(i); b < fam.end(i); ++b)
        if (broken[b] && !fam.precut[b] && fam.neighbors[b] > i &&
            std::abs(0.5 * (pts.coords(i)[1] + pts.coords(fam.neighbors[b])[1]) - h / 2) > band)
          ++res.off_line;
  }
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
// l - h: a window of 5 delta at every m), 5x cheaper at m = 4, with G(Delta) measured on
// the lattice (run_strip): m = 3: D / (G_c da) = 1.191, bonds 1.068, running load 1.195
// (3 s, 2 threads); m = 4: 1.091, 1.037, 1.093 (11 s); m = 5: 1.043, 1.023, 1.046 (49 s).
// The 15 % on D holds at m = 4 and m = 5 and NOT at m = 3 (asserted within 25 %
// there, documenting the trapping); the bond sum within 15 % at every m. D equals the
// running load to 0.3 % at every m (asserted within 1 %): the energy audit is exact. (With
// the closed-form G(Delta) above, 2.2 / 3.9 / 6.6 % too high at m = 3 / 4 / 5 because the
// points within delta of a grip relax below the affine field, D and the load differed by
// as much.)
/// D / (G_c da) within d_band of d_target, the bond sum within bond_band of bond_target.
void check_strip(const StripSetup& setup, double d_band, double bond_band, double d_target = 1.0,
                 double bond_target = 1.0) {
  const auto r = run_strip(setup);
  std::cout << "strip " << setup.model << " m = " << setup.m << ", grips of " << setup.grip_rows
            << " rows: " << r.points << " points, " << r.samples
            << " samples, D / (G_c da) = " << r.d_per_length / kGc
            << ", sum w V V of broken bonds / (G_c da) = " << r.bonds_per_length / kGc
            << ", running load G(Delta) / G_c = " << r.drive << ", " << r.off_line << " of "
            << r.broken << " broken bonds off the line (" << r.seconds << " s)\n";
  ASSERT_GE(r.samples, 50);
  EXPECT_LT(r.off_line, r.broken / 20);  // the crack stays on its line
  EXPECT_NEAR(r.d_per_length / (kGc * r.drive), 1.0, 0.01);
  EXPECT_NEAR(r.d_per_length / kGc, d_target, d_band);
  EXPECT_NEAR(r.bonds_per_length / kGc, bond_target, bond_band);
}

TEST(FractureEnergy, SteadyCrackGrowthM3) {
  check_strip({.m = 3}, 0.25, 0.15);
}

TEST(FractureEnergy, SteadyCrackGrowthM4) {
  check_strip({.m = 4}, 0.15, 0.15);
}

TEST(FractureEnergy, SteadyCrackGrowthM5) {
  check_strip({.m = 5}, 0.15, 0.15);
}

// The ordinary (LPS) model. With K = 1e9 and mu = 0.6e9 (nu = 1/4) its dilatation term
// vanishes (kappa' = dim k / m_v - alpha / dim = 0 in 2D plane strain and 3D), so it is the
// bond-based model with t = alpha omega e: a bond's energy at stretch s is alpha omega s^2
// |xi|^2, and a uniform w_cr asks a short bond for a larger stretch than a long one.
// Measured (2D, short strip):
// - grips of one row (as the correspondence tests): the crack ARRESTS after its first
//   column at m = 3, 4 and 5 (G climbs to 1.9-2.0 G_c, then the bonds next to the grip
//   rows break): the nearest-neighbour bond ahead of the tip carries half the far-field
//   stretch, the points of the grip row have half families and the ordinary model's
//   surface layer does not carry the load into the strip as the correspondence one does.
// - grips of m rows (a layer of thickness delta, no family cut at a grip edge): the crack
//   runs along the line: m = 3: D / (G_c da) = 1.558, bonds 1.262, running load 1.553
//   (6 s); m = 4: 1.337, 1.181, 1.339 (20 s); m = 5: the crack kinks at 45 degrees after
//   2 delta and runs along the top grip (D meaningless). The correspondence model with
//   the same grips: m = 3: 1.174, 1.089, 1.174.
// So the ordinary model's lattice trapping is 2-3x the correspondence model's at the same m
// (a short bond ahead of the tip needs 3x the stretch at m = 3), and the 15 % is out
// of reach for it at the m this suite can afford. Asserted: it runs straight at m = 4 and
// D is what the lattice dissipates (= the running load), 1.34 G_c +- 0.1 (bonds 1.18 +- 0.1).
TEST(FractureEnergy, SteadyCrackGrowthOrdinaryM4) {
  check_strip({.m = 4, .model = "ordinary_elastic", .grip_rows = 4}, 0.1, 0.1, 1.34, 1.18);
}

// 3D: a periodic slab of 2m + 1 layers. Benchmark-sized, so disabled in the suite:
// tests/bench/strip3d.sh runs it. Measured (2026-12-24, 1 thread, G(Delta) measured):
// - The ordinary model with grips of delta does not run along the line: at m = 3 the crack
//   advances 3 columns (to 15.5 d) while the bonds along both grip edges break ahead of it
//   (x = 16-42 d, at G = 1.21 G_c), then the far end's corners; at m = 2 the same after 2
//   columns (the 2D strip runs straight at m = 3 and 4 with these grips). With grips of one
//   row it arrests after its first column (G climbs to 1.6 G_c).
// - The correspondence model runs straight. On a narrower slab, 4m rows (in 2D that moves D
//   by -1.9 / -2.5 % at m = 3 / 4 against 6m rows, and halves the points): m = 3 (3,024
//   points): D / (G_c da) = 1.188, bonds 1.068, running load 1.194 (132 s); **m = 4 (6,912
//   points, 257 bonds a point): D / (G_c da) = 1.099, bonds 1.048, running load 1.101, 130
//   samples, 126 of 35,037 broken bonds off the line (1,768 s)** — within the 15 %,
//   as the 2D strip at m = 4. (6m rows at m = 3: 1.225, bonds 1.043, 670 s.)
//   **m = 5 (13,200 points, ~515 bonds a point, 2026-12-25, two threads, pcg_bond on the bonds
//   within 1.75 d): D / (G_c da) = 1.054, bonds 1.034, running load 1.056, 218 samples, 616 of
//   134,453 broken bonds off the line (6,733 s)** (DISABLED_SteadyCrackGrowth3DCorrespondenceM5).
TEST(FractureEnergy, DISABLED_SteadyCrackGrowth3DOrdinary) {
  // pcg_bond (matrix-free): the LPS tangent at m = 3 (6,804 points) took 3.1 GB and was
  // refactorized every Newton iteration with CHOLMOD.
  auto report = [](const std::string& what, const StripResult& r) {
    std::cout << "3D strip, " << what << ": " << r.points << " points, " << r.samples
              << " samples, D / (G_c da) = " << r.d_per_length / kGc
              << ", sum w V V / (G_c da) = " << r.bonds_per_length / kGc
              << ", running load G / G_c = " << r.drive << ", " << r.off_line << " of " << r.broken
              << " broken bonds off the line (" << r.seconds << " s)" << std::endl;
  };
  report(
      "ordinary, m = 3, grips of delta",
      run_strip(
          {.m = 3, .dim = 3, .model = "ordinary_elastic", .linear = "pcg_bond", .grip_rows = 3}));
  for (const int m : {3, 4})
    report("correspondence, m = " + std::to_string(m) + ", 4m rows",
           run_strip({.m = m, .rows_per_m = 4, .dim = 3, .linear = "pcg_bond"}));
}

// The third m of the 3D correspondence strip (13,200 points, ~515 bonds a point: 6,733 s at
// two threads, D / (G_c da) = 1.054 on 2026-12-25): run by tests/bench/strip3d.sh m5.
TEST(FractureEnergy, DISABLED_SteadyCrackGrowth3DCorrespondenceM5) {
  const StripResult r = run_strip({.m = 5, .rows_per_m = 4, .dim = 3, .linear = "pcg_bond"});
  std::cout << "3D strip, correspondence, m = 5, 4m rows: " << r.points << " points, " << r.samples
            << " samples, D / (G_c da) = " << r.d_per_length / kGc
            << ", sum w V V / (G_c da) = " << r.bonds_per_length / kGc
            << ", running load G / G_c = " << r.drive << ", " << r.off_line << " of " << r.broken
            << " broken bonds off the line (" << r.seconds << " s)" << std::endl;
  EXPECT_NEAR(r.d_per_length / kGc, 1.0, 0.15);
}

}  // namespace
}  // namespace ppm::test
