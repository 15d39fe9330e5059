// Fracture flow wired into the time loop (issue 4, item 4; design §6.2, §6.3): fracture
// unknowns appear with fracture points, the water balance (bulk + fracture) of every step
// closes to the Newton tolerance, a fracture-pressure condition on a pre-cut crack drives
// water along it, a run with fracture points restarts bitwise, and the crossing fracture
// force runs past the hanging corner points of tests/parallel/fracture_plate.yaml.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "io/results_file.hpp"
#include "io/scene.hpp"
#include "scene_util.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

/// Unsaturated porous rock (van Genuchten, suction 20 kPa, zero total stress).
std::string porous_material(double gc, const std::string& fracture_extra = "") {
  return "    model: correspondence_elastic\n    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\n"
         "    solid_density: 2000\n    porosity: 0.25\n"
         "    fracture: {energy_release_rate: " +
         std::to_string(gc) + fracture_extra +
         "}\n"
         "    fluid: {density: 1000, viscosity: 1.0e-3, permeability: 1.0e-14, bulk_modulus: "
         "2.2e9, retention: {model: van_genuchten, n: 1.8, air_entry: 5.0e4}}\n";
}

/// A 30 x 30 mm plate with an edge pre-crack at mid-height, pulled apart at the top.
/// `fracture_extra` adds keys to the fracture block (damage_threshold 0.45: above the
/// pre-cut rows' damage, so there is no fracture point until the crack grows).
std::string growth_scene(int checkpoint_every, const std::string& fracture_extra,
                         const std::string& split = "undrained") {
  return test::plate_scene(
      0.03, 0.03, 0.001, "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.01, 0.015]]}\n",
      porous_material(2.0, fracture_extra),
      "physics: {fluid: unsaturated, fracture_flow: true, split: " + split +
          "}\n"
          "initial: {suction: 2.0e4, zero_total_stress: true}\n"
          "boundary_conditions:\n"
          "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
          "  - {set: top, displacement: {x: 0, y: \"2.0e-6*t\"}}\n"
          "time: {end: 12, step: 1}\n"
          "output: {every: 3, fields: [displacement, pressure, damage, fracture_pressure, "
          "aperture], "
          "checkpoint_every: " +
          std::to_string(checkpoint_every) + ", checkpoint_minutes: 0}\n");
}

TEST(FractureFlowRun, UnknownsAppearWithFracturePointsAndWaterBalanceCloses) {
  const auto scene = io::parse_scene_text(growth_scene(0, ", damage_threshold: 0.45"), "g.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  // The pre-cut rows' damage (0.39-0.41 at m = 3) stays below phi_cr = 0.45.
  EXPECT_EQ(sim.layout().fracture_pressure_unknowns, 0);
  EXPECT_EQ(sim.fracture_pressure_unknowns(), 0);
  EXPECT_EQ(sim.layout().pressure_unknowns, model.points.size());
  Index first = -1, previous = 0;
  double worst = 0.0;
  for (int k = 1; k <= 12; ++k) {
    std::string why;
    ASSERT_TRUE(sim.advance(1.0, &why)) << why;
    const Index nf = sim.fracture_pressure_unknowns();
    EXPECT_GE(nf, previous) << "fracture points are irreversible";
    EXPECT_EQ(sim.layout().fracture_pressure_unknowns, nf);
    if (nf > 0 && first < 0) first = k;
    previous = nf;
    worst = std::max(worst, std::abs(sim.water_balance_error()));
    // Bulk + fracture water balance of every step, within the Newton tolerance.
    EXPECT_LE(std::abs(sim.water_balance_error()), 1e-8) << "step " << k;
    const auto pf = sim.fracture_pressure();
    const auto af = sim.aperture();
    Index counted = 0;
    for (std::size_t i = 0; i < pf.size(); ++i) {
      if (std::isnan(pf[i])) continue;
      ++counted;
      EXPECT_GT(pf[i], -1.0e5) << "point " << i;  // suction 20 kPa, nothing drives it far
      EXPECT_LT(pf[i], 1.0e5) << "point " << i;
      EXPECT_GT(af[i], 0.0) << "point " << i;
    }
    EXPECT_EQ(counted, nf);
  }
  EXPECT_GE(first, 2) << "no fracture point before bonds break";
  EXPECT_GT(previous, 10) << "the growing crack makes fracture points";
  std::cout << "first fracture points at step " << first << ", P_f at the end " << previous
            << ", worst relative water balance error " << worst << "\n";
}

TEST(FractureFlowRun, FixedStressSplitWithFracturePoints) {
  const auto scene =
      io::parse_scene_text(growth_scene(0, ", damage_threshold: 0.45", "fixed_stress"), "fs.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  double worst = 0.0;
  for (int k = 1; k <= 9; ++k) {
    std::string why;
    ASSERT_TRUE(sim.advance(1.0, &why)) << why;
    EXPECT_LE(std::abs(sim.water_balance_error()), 1e-8) << "step " << k;
    worst = std::max(worst, std::abs(sim.water_balance_error()));
  }
  EXPECT_GT(sim.fracture_pressure_unknowns(), 0);
  std::cout << "fixed_stress: P_f after 9 steps " << sim.fracture_pressure_unknowns()
            << ", worst relative water balance error " << worst << "\n";
}

/// A pre-cut crack held open (top displaced 10 um at once, G_c high: nothing breaks);
/// optionally a fracture pressure of 0 Pa (suction relieved) at the crack mouth x < 2.5 mm.
/// Newton rtol 1e-9: the inflow at the mouth makes the first residual large, and the
/// balance error is bounded by the Newton tolerance times it (1e-7 at the default 1e-6).
std::string mouth_scene(bool with_bc) {
  return test::plate_scene(
      0.03, 0.03, 0.001,
      "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.012, 0.015]]}\n",
      porous_material(1.0e4),
      "physics: {fluid: unsaturated, fracture_flow: true}\n"
      "initial: {suction: 2.0e4, zero_total_stress: true}\n"
      "boundary_conditions:\n"
      "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
      "  - {set: top, displacement: {x: 0, y: 1.0e-5}}\n" +
          std::string(with_bc ? "  - {set: mouth, fracture_pressure: 0}\n" : "") +
          "time: {end: 5, step: 1}\nsolver: {newton: {rtol: 1.0e-9}}\n"
          "output: {fields: [pressure, fracture_pressure, aperture]}\n");
}

TEST(FractureFlowRun, FracturePressureConditionOnAPreCutCrackRaisesThePressureAlongIt) {
  auto with_mouth = [](const std::string& text) {
    const std::string key = "  sets:\n";
    std::string t = text;
    t.insert(t.find(key) + key.size(),
             "    mouth: {box: {min: [-1, 0.0125], max: [0.0025, 0.0175]}}\n");
    return t;
  };
  const auto scene_bc = io::parse_scene_text(with_mouth(mouth_scene(true)), "bc.yaml");
  const auto scene_no = io::parse_scene_text(with_mouth(mouth_scene(false)), "no.yaml");
  const auto model = build_model(scene_bc);
  Simulation a(scene_bc, model), b(scene_no, model);
  const Index nf = a.fracture_pressure_unknowns();
  ASSERT_GT(nf, 20) << "the pre-cut crack's rows are fracture points from the start";
  EXPECT_EQ(b.fracture_pressure_unknowns(), nf);
  double worst = 0.0;
  for (int k = 1; k <= 5; ++k) {
    std::string why;
    ASSERT_TRUE(a.advance(1.0, &why)) << why;
    ASSERT_TRUE(b.advance(1.0, &why)) << why;
    EXPECT_LE(std::abs(a.water_balance_error()), 1e-8) << "step " << k;
    EXPECT_LE(std::abs(b.water_balance_error()), 1e-8) << "step " << k;
    worst = std::max({worst, std::abs(a.water_balance_error()), std::abs(b.water_balance_error())});
  }
  EXPECT_EQ(a.fracture_pressure_unknowns(), nf);
  const auto pa = a.fracture_pressure(), pb = b.fracture_pressure(), ap = a.aperture();
  double rise_near = 0.0, rise_far = 0.0, open = 0.0;
  Index at_bc = 0, near = 0, far = 0;
  for (Index i = 0; i < model.points.size(); ++i) {
    if (std::isnan(pa[i])) continue;
    const double xi = model.points.coords(i)[0];
    if (xi < 0.0025) {
      EXPECT_DOUBLE_EQ(pa[i], 0.0) << "Dirichlet fracture pressure at point " << i;
      ++at_bc;
    } else if (xi < 0.006) {
      EXPECT_GT(pa[i], pb[i]) << "point " << i << " at x = " << xi;
      rise_near += pa[i] - pb[i];
      ++near;
    } else if (xi < 0.01) {
      EXPECT_GE(pa[i], pb[i]) << "point " << i << " at x = " << xi;
      rise_far += pa[i] - pb[i];
      ++far;
    }
    if (xi < 0.005) open = std::max(open, ap[i]);
  }
  ASSERT_GT(at_bc, 0);
  ASSERT_GT(near, 0);
  ASSERT_GT(far, 0);
  rise_near /= static_cast<double>(near);
  rise_far /= static_cast<double>(far);
  // Water enters at the mouth: the rise falls off along the crack.
  EXPECT_GT(rise_near, 100.0);
  EXPECT_GT(rise_near, rise_far);
  EXPECT_GT(open, 1e-6) << "the crack is held open";
  std::cout << "mean fracture-pressure rise 2.5-6 mm from the mouth " << rise_near
            << " Pa, 6-10 mm " << rise_far << " Pa; aperture near the mouth " << open << " m; P_f "
            << nf << "; worst relative water balance error " << worst << "\n";
}

// physics.fracture_scale: paper (the paper's (56), (60) literally: storage phi = 1 and
// transmissivity a^2/12 over the whole point) against the default band scale a_f/h_b on the
// mouth scene: the water balances with either, and the literal form, whose along-crack flow
// outweighs the leak-off by h_b/a_f more, carries the mouth's pressure further along.
// Measured: mean p_f 6-10 mm from the mouth -12.4 kPa (band) against -0.16 kPa (paper).
TEST(FractureFlowRun, PaperFractureScaleBalancesAndCarriesTheMouthPressureFurther) {
  auto with_mouth = [](std::string t, bool paper) {
    const std::string key = "  sets:\n";
    t.insert(t.find(key) + key.size(),
             "    mouth: {box: {min: [-1, 0.0125], max: [0.0025, 0.0175]}}\n");
    if (paper) {
      const std::string phys = "fracture_flow: true";
      t.insert(t.find(phys) + phys.size(), ", fracture_scale: paper");
    }
    return t;
  };
  const auto band_scene = io::parse_scene_text(with_mouth(mouth_scene(true), false), "b.yaml");
  const auto paper_scene = io::parse_scene_text(with_mouth(mouth_scene(true), true), "p.yaml");
  EXPECT_EQ(paper_scene.physics.fracture_scale, io::FractureScaleRule::paper);
  const auto model = build_model(band_scene);
  Simulation band(band_scene, model), paper(paper_scene, model);
  for (int k = 1; k <= 5; ++k) {
    std::string why;
    ASSERT_TRUE(band.advance(1.0, &why)) << why;
    ASSERT_TRUE(paper.advance(1.0, &why)) << why;
    EXPECT_LE(std::abs(band.water_balance_error()), 1e-8) << "step " << k;
    EXPECT_LE(std::abs(paper.water_balance_error()), 1e-8) << "step " << k;
  }
  const auto pb = band.fracture_pressure(), pp = paper.fracture_pressure();
  double far_band = 0.0, far_paper = 0.0;
  Index far = 0;
  for (Index i = 0; i < model.points.size(); ++i) {
    if (std::isnan(pb[i])) continue;
    const double xi = model.points.coords(i)[0];
    if (xi > 0.006 && xi < 0.01) {
      far_band += pb[i];
      far_paper += pp[i];
      ++far;
    }
  }
  ASSERT_GT(far, 0);
  far_band /= static_cast<double>(far);
  far_paper /= static_cast<double>(far);
  std::cout << "mean p_f 6-10 mm from the mouth: band " << far_band << " Pa, paper " << far_paper
            << " Pa\n";
  EXPECT_GT(far_paper, far_band + 100.0);
}

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

class StopAt final : public Observer {
 public:
  StopAt(Index step, std::atomic<bool>& flag) : step_(step), flag_(flag) {}
  void on_step(const StepReport& r, double) override {
    if (r.step == step_) flag_.store(true);
  }

 private:
  Index step_;
  std::atomic<bool>& flag_;
};

TEST(FractureFlowRun, RestartWithFracturePointsIsBitwise) {
  const std::string dir = std::string(PPM_BINARY_DIR) + "/tests/simulation";
  const std::string full = dir + "/ff_restart_full.h5", part = dir + "/ff_restart_part.h5";
  // Checkpoints at steps 4 and 8; interrupted at 9, after fracture points appeared (step 7).
  const auto scene =
      io::parse_scene_text(growth_scene(4, ", damage_threshold: 0.45"), "restart.yaml");
  const auto model = build_model(scene);
  {
    Simulation sim(scene, model);
    RunOptions ro;
    ro.output_path = full;
    sim.run(ro);
    ASSERT_GT(sim.fracture_pressure_unknowns(), 10);
  }
  {
    Simulation sim(scene, model);
    std::atomic<bool> stop{false};
    StopAt observer(9, stop);
    RunOptions ro;
    ro.output_path = part;
    ro.stop = &stop;
    ro.observer = &observer;
    EXPECT_THROW(sim.run(ro), Interrupted);
    ASSERT_GT(sim.fracture_pressure_unknowns(), 0) << "the checkpoint must hold fracture points";
  }
  {
    io::ResultsReader r(part);
    const auto cp = r.checkpoint();
    ASSERT_GT(cp.reals.at("fracture_points").size(), 0u);
    EXPECT_EQ(cp.reals.at("p_f").size(), cp.reals.at("fracture_points").size());
  }
  {
    Simulation sim(scene, model);
    RunOptions ro;
    ro.output_path = part;
    ro.restart = true;
    sim.run(ro);
  }
  io::ResultsReader a(full), b(part);
  ASSERT_EQ(a.steps(), b.steps());
  for (Index k : a.steps()) {
    const auto sa = a.read_step(k), sb = b.read_step(k);
    EXPECT_EQ(sa.broken, sb.broken) << "step " << k;
    ASSERT_EQ(sa.fields.size(), sb.fields.size());
    for (const auto& [name, f] : sa.fields)
      EXPECT_TRUE(bitwise_equal(f.values, sb.fields.at(name).values)) << name << " at step " << k;
  }
  const auto last = a.read_step(a.steps().back());
  Index finite = 0;
  for (double v : last.fields.at("fracture_pressure").values) finite += std::isnan(v) ? 0 : 1;
  EXPECT_GT(finite, 10);
  const auto ha = a.history(), hb = b.history();
  EXPECT_TRUE(bitwise_equal(ha.scalars.at("water_mass_balance_error"),
                            hb.scalars.at("water_mass_balance_error")));
  EXPECT_TRUE(bitwise_equal(ha.scalars.at("stored_energy"), hb.scalars.at("stored_energy")));
}

/// Fluid-driven fracture (issue 4, item 4): water injected into the fracture points of an
/// edge pre-crack in a plate held at top and bottom (`rate` kg/(m^3 s) per point volume).
struct InjectionRun {
  int completed = 0;
  double worst_balance = 0.0;
  double pf_mean = 0.0, a_mean = 0.0;  ///< over the injected fracture points, last step
  Index broken = 0, precut = 0;
};

InjectionRun run_injection(double rate) {
  std::string text =
      test::plate_scene(0.03, 0.03, 0.001,
                        "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.012, 0.015]]}\n",
                        porous_material(5.0),
                        "physics: {fluid: unsaturated, fracture_flow: true}\n"
                        "initial: {suction: 2.0e4, zero_total_stress: true}\n"
                        "boundary_conditions:\n"
                        "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
                        "  - {set: top, displacement: {x: 0, y: 0}}\n"
                        "  - {set: crack, fracture_injection: " +
                            std::to_string(rate) +
                            "}\n"
                            "time: {end: 8, step: 1}\nsolver: {newton: {rtol: 1.0e-9}}\n"
                            "output: {fields: [pressure, fracture_pressure, aperture]}\n");
  const std::string key = "  sets:\n";
  text.insert(text.find(key) + key.size(),
              "    crack: {box: {min: [-1, 0.0135], max: [0.0125, 0.0165]}}\n");
  // A tight rock (k = 1e-18 m^2): the injected water stays in the crack long enough to
  // pressurize it.
  const std::string k14 = "permeability: 1.0e-14";
  text.replace(text.find(k14), k14.size(), "permeability: 1.0e-18");
  const auto scene = io::parse_scene_text(text, "inject.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  InjectionRun r;
  r.precut = sim.broken_bond_count();
  for (int k = 1; k <= 8; ++k) {
    std::string why;
    if (!sim.advance(1.0, &why)) {
      std::cout << "step " << k << " failed: " << why << "\n";
      break;
    }
    r.completed = k;
    r.worst_balance = std::max(r.worst_balance, std::abs(sim.water_balance_error()));
  }
  const auto pf = sim.fracture_pressure();
  const auto af = sim.aperture();
  const auto& set = model.sets.at("crack");
  Index count = 0;
  for (Index q : set) {
    if (std::isnan(pf[q])) continue;
    r.pf_mean += pf[q];
    r.a_mean += af[q];
    ++count;
  }
  if (count > 0) {
    r.pf_mean /= static_cast<double>(count);
    r.a_mean /= static_cast<double>(count);
  }
  r.broken = sim.broken_bond_count();
  std::cout << "injection " << rate << " kg/(m^3 s): steps " << r.completed << ", mean p_f "
            << r.pf_mean << " Pa, mean aperture " << r.a_mean << " m, broken " << r.broken
            << " (pre-cut " << r.precut << "), worst water balance " << r.worst_balance << "\n";
  return r;
}

TEST(FractureFlowRun, InjectionIntoAPreCutCrackOpensItAndBalancesTheWater) {
  const InjectionRun none = run_injection(0.0);
  const InjectionRun low = run_injection(0.5);
  const InjectionRun high = run_injection(1.5);
  for (const InjectionRun* r : {&none, &low, &high}) {
    ASSERT_EQ(r->completed, 8);
    // The injected water is in the balance (bulk + fracture mass change = sources).
    EXPECT_LT(r->worst_balance, 1e-9);
  }
  // Without injection the held crack keeps the initial suction and stays closed.
  EXPECT_NEAR(none.pf_mean, -2.0e4, 2.0e3);
  // Injection raises the fracture pressure and opens the crack, more for a larger rate.
  EXPECT_GT(low.pf_mean, none.pf_mean + 1.0e3);
  EXPECT_GT(high.pf_mean, low.pf_mean);
  EXPECT_GT(low.a_mean, 10.0 * none.a_mean);
  EXPECT_GT(high.a_mean, 2.0 * low.a_mean);
}

// A pressurized centre crack (Sneddon): a = 6 mm, 48 x 48 mm plate held at its edges,
// d = 1 mm, m = 3, fracture pressure 100 kPa on the crack's points, a drained skeleton (a
// very compressible, immobile pore water), no breakage. Sneddon's plane-strain opening is
// w(x) = 4 p (1 - nu^2) / E sqrt(a^2 - x^2). With physics.fracture_force: crossing (the
// default) every broken bond with a fracture-point end carries the pressure: 31/34 of the
// traction at m = 3. With `paper` (Gamma_force of design §6.2: both ends fracture points)
// only the bonds between the two first rows do: 5/34 = 0.147 of it, and the crack opens
// that fraction of Sneddon's.
/// `half_length` a [m] of the crack; the plate is 8 a wide (48 mm at a = 6 mm).
double sneddon_ratio(const std::string& force, double* lo_out, double half_length = 0.006) {
  const double a = half_length, side = 8.0 * a, c = 0.5 * side;
  auto num = [](double v) {
    std::ostringstream os;
    os << std::setprecision(12) << v;
    return os.str();
  };
  const std::string text =
      "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" + num(side) + ", " +
      num(side) +
      "]}}\n"
      "  spacing: 0.001\n  horizon_ratio: 3\n"
      "  cracks:\n    - {name: c, polyline: [[" +
      num(c - a) + ", " + num(c) + "], [" + num(c + a) + ", " + num(c) +
      "]]}\n"
      "  sets:\n    crack: {box: {min: [" +
      num(c - a - 0.001) + ", " + num(c - 0.0025) + "], max: [" + num(c + a + 0.001) + ", " +
      num(c + 0.0025) +
      "]}}\n"
      "    left: {box: {min: [-1, -1], max: [0.00101, 2]}}\n"
      "    right: {box: {min: [" +
      num(side - 0.00101) +
      ", -1], max: [2, 2]}}\n"
      "    bottom: {box: {min: [-1, -1], max: [2, 0.00101]}}\n"
      "    top: {box: {min: [-1, " +
      num(side - 0.00101) +
      "], max: [2, 2]}}\n"
      "materials:\n  rock:\n    model: correspondence_elastic\n    bulk_modulus: 1.0e9\n"
      "    shear_modulus: 0.6e9\n    solid_density: 2000\n    porosity: 0.25\n"
      "    fracture: {energy_release_rate: 1.0e9}\n"
      "    fluid: {density: 1000, viscosity: 1.0e-3, permeability: 1.0e-25, bulk_modulus: "
      "1.0e3}\n"
      "physics: {fluid: saturated, fracture_flow: true, fracture_force: " +
      force +
      "}\n"
      "boundary_conditions:\n  - {set: crack, fracture_pressure: 1.0e5}\n"
      "  - {set: left, displacement: {x: 0, y: 0}}\n"
      "  - {set: right, displacement: {x: 0, y: 0}}\n"
      "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
      "  - {set: top, displacement: {x: 0, y: 0}}\n"
      "time: {end: 1, step: 1}\n";
  const auto scene = io::parse_scene_text(text, "sneddon.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  std::string why;
  EXPECT_TRUE(sim.advance(1.0, &why)) << why;
  const double e = 9.0 * 1.0e9 * 0.6e9 / (3.0 * 1.0e9 + 0.6e9);
  const double nu = (3.0 * 1.0e9 - 2.0 * 0.6e9) / (2.0 * (3.0 * 1.0e9 + 0.6e9));
  const double p = 1.0e5;
  const auto af = sim.aperture();
  const auto pf = sim.fracture_pressure();
  double lo = 1e300, hi = 0.0;
  Index count = 0;
  for (Index i : model.sets.at("crack")) {
    if (std::isnan(pf[i])) continue;  // not a fracture point
    const double x = model.points.coords(i)[0] - c;
    if (std::abs(x) > 0.5 * a) continue;  // the central half of the crack
    const double sneddon = 4.0 * p * (1.0 - nu * nu) / e * std::sqrt(a * a - x * x);
    lo = std::min(lo, af[i] / sneddon);
    hi = std::max(hi, af[i] / sneddon);
    ++count;
  }
  std::cout << "pressurized crack, fracture_force " << force << ": aperture / Sneddon in [" << lo
            << ", " << hi << "] over " << count << " fracture points of the central half\n";
  EXPECT_GT(count, 8);
  *lo_out = lo;
  return hi;
}

TEST(FractureFlowRun, PressurizedCrackOpensAsSneddonWithTheCrossingFractureForce) {
  double lo = 0.0;
  const double hi = sneddon_ratio("crossing", &lo);
  // 31/34 of the traction, less the lattice's short-crack effect at a = 6 d: measured
  // 0.79-0.86 (the paper rule's 0.137-0.150 against its nominal 0.147 shows that effect).
  EXPECT_GT(lo, 0.75);
  EXPECT_LT(hi, 1.0);
  double lo_paper = 0.0;
  const double hi_paper = sneddon_ratio("paper", &lo_paper);
  EXPECT_GT(lo_paper, 0.10);
  EXPECT_LT(hi_paper, 0.22);
  // a = 10 d (80 mm plate): the crossing rule within 15 % of Sneddon (measured 1.07-1.12:
  // the lattice crack reaches about d/2 beyond its nominal tips).
  double lo10 = 0.0;
  const double hi10 = sneddon_ratio("crossing", &lo10, 0.010);
  EXPECT_GT(lo10, 0.85);
  EXPECT_LT(hi10, 1.15);
}

/// Example 1's soil (issue 4): K = 13.46 GPa, mu_s = 10.95 GPa, G_c = 95 J/m^2,
/// k = 6e-21 m^2, van Genuchten n = 1.7844, s_a = 18.6 MPa, initially saturated at p = 0.
/// A 0.1 x 0.1 m plate (d = 5 mm, 441 points) with a 30 mm edge notch at mid-height, the
/// top pulled at 1e-7 m/s, dt = 100 s. `retention`: physics.fracture_retention;
/// `predictor`: physics.fracture_predictor.
std::string mode_i_scene(const std::string& retention, bool fracture_flow, int steps,
                         const std::string& predictor) {
  const std::string soil =
      "    model: correspondence_elastic\n    bulk_modulus: 13.46e9\n    shear_modulus: 10.95e9\n"
      "    solid_density: 2000\n    porosity: 0.25\n"
      "    fracture: {energy_release_rate: 95, rule: tensile}\n"
      "    fluid: {density: 1000, viscosity: 1.0e-3, permeability: 6.0e-21,\n"
      "            retention: {model: van_genuchten, n: 1.7844, air_entry: 18.6e6}}\n";
  return test::plate_scene(
      0.1, 0.1, 0.005, "  cracks:\n    - {name: c, polyline: [[-0.001, 0.0505], [0.03, 0.0505]]}\n",
      soil,
      "physics: {fluid: unsaturated, fracture_flow: " +
          std::string(fracture_flow ? "true" : "false") + ", fracture_retention: " + retention +
          ", fracture_predictor: " + predictor +
          "}\n"
          "initial: {effective_stress: 0, pore_pressure: 0}\n"
          "boundary_conditions:\n"
          "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
          "  - {set: top, displacement: {x: 0, y: \"2.0e-8*t\"}}\n"
          "time: {end: " +
          std::to_string(100 * steps) + ", step: 100}\n");
}

struct ModeIRun {
  int completed = 0;                       ///< steps advanced
  double pf_min = 1e300, pf_max = -1e300;  ///< over all steps and fracture points [Pa]
  double worst_balance = 0.0;              ///< relative water balance error
  double worst_energy_excess = -1e300;     ///< max over steps of (stored - external work) [J/m]
  Index closures = 0;                      ///< steps where a fracture point's aperture fell to
                                           ///< the floor after it had opened past 10 floors
  double floor = 0.0;                      ///< the floor aperture, aperture_floor d [m]
  Index broken = 0;
  std::vector<double> pf_first;  ///< p_f of the first fracture point per step
  std::vector<double> a_first;   ///< its aperture per step
};

ModeIRun run_mode_i(const std::string& retention, bool fracture_flow, int steps,
                    const std::string& predictor = "explicit") {
  const auto scene =
      io::parse_scene_text(mode_i_scene(retention, fracture_flow, steps, predictor), "m1.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  ModeIRun r;
  r.floor = scene.physics.aperture_floor * scene.geometry.spacing;
  std::vector<double> opened(model.points.size(), 0.0);
  for (int k = 1; k <= steps; ++k) {
    std::string why;
    if (!sim.advance(100.0, &why)) {
      std::cout << "step " << k << " failed: " << why << "\n";
      break;
    }
    r.completed = k;
    r.worst_balance = std::max(r.worst_balance, std::abs(sim.water_balance_error()));
    r.worst_energy_excess =
        std::max(r.worst_energy_excess, sim.stored_energy() - sim.external_work());
    r.broken = sim.broken_bond_count();
    if (!fracture_flow) continue;
    const auto pf = sim.fracture_pressure();
    const auto af = sim.aperture();
    bool first = true;
    for (std::size_t i = 0; i < pf.size(); ++i) {
      if (std::isnan(pf[i])) continue;
      if (first) {
        r.pf_first.push_back(pf[i]);
        r.a_first.push_back(af[i]);
        first = false;
      }
      r.pf_min = std::min(r.pf_min, pf[i]);
      r.pf_max = std::max(r.pf_max, pf[i]);
      if (opened[i] > 10.0 * r.floor && af[i] <= 1.0001 * r.floor) ++r.closures;
      opened[i] = std::max(opened[i], af[i]);
    }
  }
  return r;
}

void show(const char* name, const ModeIRun& r) {
  std::cout << name << ": steps " << r.completed << ", p_f in [" << r.pf_min << ", " << r.pf_max
            << "] Pa, closures " << r.closures << ", broken " << r.broken << ", max(U - W) "
            << r.worst_energy_excess << " J/m, water balance " << r.worst_balance
            << "\n   first fracture point p_f / a per step:";
  for (std::size_t k = 0; k < r.pf_first.size(); ++k)
    std::cout << " " << r.pf_first[k] << "/" << r.a_first[k];
  std::cout << "\n";
}

// With the paper's explicit fracture predictor (72), (74): the paper's retention fails, the
// capillary one is stable (session 3's fix, kept as the explicit rule's regression test).
TEST(FractureFlowRun, OpeningNotchInTightSoilIsStableWithCapillaryFractureRetention) {
  const int steps = 16;
  const ModeIRun paper = run_mode_i("paper", true, steps);
  const ModeIRun cap = run_mode_i("capillary", true, steps);
  const ModeIRun none = run_mode_i("capillary", false, steps);
  show("explicit predictor, paper retention", paper);
  show("explicit predictor, capillary retention", cap);
  show("no fracture flow", none);
  // The paper's retention (issue 4, reproduced): the opening notch sucks water from the
  // bulk through k = 6e-21 m^2 at ~ -3 MPa; the lagged fracture force S_f p_f closes the
  // crack past contact, its water is then squeezed at + MPa, which opens it further, and
  // so on: alternating sign, growing amplitude, the stored energy exceeding the work put
  // in, bonds breaking everywhere.
  ASSERT_GE(paper.pf_first.size(), 3u);
  EXPECT_LT(paper.pf_first[0], -1.0e6);
  EXPECT_GT(paper.pf_first[1], 1.0e6);
  EXPECT_LE(paper.a_first[1], 1.0001 * paper.floor) << "closed to the floor aperture";
  EXPECT_LT(paper.pf_first[2], 3.0 * paper.pf_first[0]);
  EXPECT_LT(paper.pf_min, -1.0e7);
  EXPECT_GT(paper.closures, 0);
  EXPECT_GT(paper.worst_energy_excess, 1.0) << "energy out of nothing";
  EXPECT_GT(paper.broken, 10 * std::max<Index>(none.broken, 1));
  // Capillary fracture retention: air enters the open notch, the suction stays below the
  // leak-off-limited value, the fracture force is a fraction of it, and the run follows
  // the run without fracture flow.
  EXPECT_EQ(cap.completed, steps);
  EXPECT_GT(cap.pf_min, -1.5e6);
  EXPECT_LT(cap.pf_max, 0.0) << "an opening crack keeps a (small) suction";
  EXPECT_EQ(cap.closures, 0);
  EXPECT_LT(cap.worst_energy_excess, 0.0);
  EXPECT_LT(cap.worst_balance, 1e-10);
  ASSERT_EQ(none.completed, steps);
  EXPECT_GT(none.broken, 10) << "the crack grows in the window";
  EXPECT_NEAR(static_cast<double>(cap.broken), static_cast<double>(none.broken),
              0.25 * static_cast<double>(none.broken));
  for (std::size_t k = 1; k < cap.a_first.size(); ++k)
    EXPECT_GT(cap.a_first[k], 0.5 * cap.a_first[k - 1]) << "step " << k + 1;
}

// The implicit fracture predictor (default): the mechanical stage sees the fracture
// pressure of the trial aperture from the local water balance (leak-off implicit), with
// its tangent, so the loop
// gain that made the explicit lag oscillate never appears: stable with either retention,
// no closure, no energy out of nothing, the water balance closed.
TEST(FractureFlowRun, OpeningNotchInTightSoilIsStableWithTheImplicitFracturePredictor) {
  const int steps = 16;
  const ModeIRun paper = run_mode_i("paper", true, steps, "implicit");
  const ModeIRun cap = run_mode_i("capillary", true, steps, "implicit");
  const ModeIRun none = run_mode_i("capillary", false, steps, "implicit");
  show("implicit predictor, paper retention", paper);
  show("implicit predictor, capillary retention", cap);
  show("no fracture flow", none);
  for (const ModeIRun* r : {&paper, &cap}) {
    EXPECT_EQ(r->completed, steps);
    EXPECT_EQ(r->closures, 0);
    EXPECT_LT(r->worst_energy_excess, 0.0) << "energy out of nothing";
    // Bounded by the Newton tolerance times the step's |R0| (MPa fracture pressures under
    // the paper's retention).
    EXPECT_LT(r->worst_balance, r == &cap ? 1e-11 : 1e-9);
    EXPECT_LT(r->pf_max, 0.0) << "no squeezed fracture water";
    EXPECT_LE(r->broken, 2 * std::max<Index>(none.broken, 1));
    for (std::size_t k = 1; k < r->a_first.size(); ++k)
      EXPECT_GT(r->a_first[k], 0.5 * r->a_first[k - 1]) << "step " << k + 1;
  }
  EXPECT_GT(cap.pf_min, -1.5e6);
  // Even with the paper's retention (S_f ~ 1: the fracture can take water only by
  // leak-off) the suction stays bounded and grows smoothly as the notch opens.
  EXPECT_GT(paper.pf_min, -1.0e7);
  EXPECT_NEAR(static_cast<double>(cap.broken), static_cast<double>(none.broken),
              0.25 * static_cast<double>(none.broken));
}

// tests/parallel/fracture_plate.yaml (saturated, the crack cut through the left edge) with
// the crossing fracture force: after t = 3 s the mouth's corner points (x = 0.5 mm,
// y = 14.5 / 15.5 mm) keep one unbroken bond each, a mechanism. The water force on their
// bonds (the crack's S_f p_f on the crossing bonds) used to be a load they cannot carry:
// the mechanical Newton stagnated at t = 4 s through 6 cut-backs. With no water force on the
// bonds of a hanging point (mechanics.cpp header comment) the run goes on, no cut-back.
// The crack grows this fast only with the unlimited flow predictor (physics.flow_predictor:
// paper, kept for the scenario); with the default limiter no bond breaks by t = 5 s.
TEST(FractureFlowRun, CrossingFractureForceRunsPastTheMouthsHangingCorners) {
  const std::string text = test::shattering_fracture_plate("crossing", 5);
  const auto scene = io::parse_scene_text(text, "fracture_plate_crossing.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  // The mouth's corner points.
  std::vector<Index> corners;
  for (Index i = 0; i < model.points.size(); ++i) {
    const double x = model.points.x[i * 2], y = model.points.x[i * 2 + 1];
    if (std::abs(x - 0.0005) < 1e-9 && (std::abs(y - 0.0145) < 1e-9 || std::abs(y - 0.0155) < 1e-9))
      corners.push_back(i);
  }
  ASSERT_EQ(corners.size(), 2u);
  int newton = 0;
  for (int k = 1; k <= 5; ++k) {
    std::string why;
    ASSERT_TRUE(sim.advance(1.0, &why)) << "step " << k << ": " << why;
    const auto& rep = sim.last_step();
    EXPECT_EQ(rep.cutbacks, 0) << "step " << k;
    EXPECT_LE(rep.newton_iterations, 3) << "step " << k;
    EXPECT_FALSE(rep.explicit_fracture_load) << "step " << k;
    newton += rep.newton_iterations;
    if (k >= 3) {
      // The corners hang on one bond (the case this test is about).
      const auto dmg = sim.damage();
      for (const Index c : corners) EXPECT_GT(dmg[c], 0.9) << "point " << c << ", step " << k;
    }
    std::cout << "step " << k << ": Newton " << rep.newton_iterations << ", broken "
              << rep.broken_bonds << ", water balance " << sim.water_balance_error() << "\n";
  }
  EXPECT_DOUBLE_EQ(sim.time(), 5.0);
  EXPECT_GT(sim.broken_bond_count(), 200) << "the crack grows";
  std::cout << "mechanical Newton iterations over 5 steps: " << newton << "\n";
}

}  // namespace
}  // namespace ppm::simulation
