// Terzaghi consolidation through the whole fractional-step time loop (issue 4): a
// saturated column, oedometric (periodic in x), loaded by a total stress q on top at
// t = 0, drained at the top, impermeable base. Pressure profiles at T_v = 0.05, 0.2, 0.5
// against the series solution of oracles.md, max-norm relative to p0.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <sstream>

#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

struct Column {
  double d = 0.01;
  int rows = 160;
  double K = 1.0e7, G = 0.6e7, phi = 0.3, Kw = 2.2e9, q = 1.0e4, c = 1.0;  // c in m^2/s
  double Kv() const { return K + 4 * G / 3; }
  double M() const { return Kw / phi; }
  double p0() const { return q * M() / (Kv() + M()); }
  double k_over_mu() const { return c * (Kv() + M()) / (Kv() * M()); }
  /// Drained boundary at the centre of the first Dirichlet row (3 drained rows on top).
  double h() const { return (rows - 3 + 0.5) * d; }
  double flow_stabilization = 1.0;  // G_s of the flow state
  /// Coupling strength tau = b^2 M / K_dr with b = 1, M = K_w / phi, K_dr = K_v.
  double tau() const { return M() / Kv(); }
  std::string split = "fixed_stress";
};

double series(double p0, double z, double h, double c, double t) {
  double sum = 0.0;
  for (int n = 1; n < 400; ++n) {
    const double a = (2 * n - 1) * std::numbers::pi / 2;
    sum += (n % 2 ? 1.0 : -1.0) / (2 * n - 1) * std::cos(a * z / h) *
           std::exp(-a * a * c * t / (h * h));
  }
  return 4 * p0 / std::numbers::pi * sum;
}

std::string scene_text(const Column& col, double dt, double end) {
  std::ostringstream os;
  os.precision(17);
  const double H = col.rows * col.d, W = 8 * col.d;
  os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" << W << ", " << H
     << "]}}\n  spacing: " << col.d << "\n  horizon_ratio: 3\n  periodic: [x]\n  sets:\n"
     << "    base: {box: {min: [-1, -1], max: [1, " << 3.01 * col.d << "]}}\n"
     << "    top: {box: {min: [-1, " << H - 1.01 * col.d << "], max: [1, 1e3]}}\n"
     << "    drain: {box: {min: [-1, " << H - 3.01 * col.d << "], max: [1, 1e3]}}\n"
     << "materials:\n  soil:\n    model: correspondence_elastic\n    bulk_modulus: " << col.K
     << "\n    shear_modulus: " << col.G << "\n    porosity: " << col.phi
     << "\n    fluid: {density: 1000, viscosity: 1.0e-3, permeability: " << col.k_over_mu() * 1e-3
     << ", bulk_modulus: " << col.Kw << ", stabilization: " << col.flow_stabilization << "}\n"
     << "physics: {fluid: saturated, inertia: false, split: " << col.split << "}\n"
     << "boundary_conditions:\n"
     << "  - {set: base, displacement: {x: 0, y: 0}}\n"
     << "  - {set: top, force_density: {y: " << -col.q / col.d << "}}\n"
     << "  - {set: drain, pressure: 0}\n"
     << "time: {end: " << end << ", step: " << dt << ", beta3: 1.0}\n"
     << "solver: {newton: {rtol: 1.0e-8}}\n";
  return os.str();
}

/// Runs the column to each T_v in `times` and returns max |p - p_series| / p0 there.
std::vector<double> run_column(const Column& col, double dt_over_tc,
                               const std::vector<double>& times, double* worst_balance,
                               double* overshoot = nullptr) {
  const double tc = col.h() * col.h() / col.c;  // T_v = t / tc
  const double dt = dt_over_tc * tc;
  const auto scene = io::parse_scene_text(scene_text(col, dt, times.back() * tc), "terzaghi.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  EXPECT_EQ(sim.layout().pressure_unknowns, model.points.size());
  const auto& drain = model.sets.at("drain");
  std::vector<double> errors;
  for (double tv : times) {
    while (sim.time() < tv * tc - 1e-9 * tc) {
      std::string why;
      EXPECT_TRUE(sim.advance(dt, &why)) << why;
      if (worst_balance)
        *worst_balance = std::max(*worst_balance, std::abs(sim.water_balance_error()));
      if (overshoot) {
        const auto p = sim.pressure();
        for (Index i = 0; i < model.points.size(); ++i) {
          if (std::binary_search(drain.begin(), drain.end(), i)) continue;
          // The series never exceeds p0 (its value away from the drain at early times).
          *overshoot = std::max(*overshoot, p[i] / col.p0() - 1.0);
        }
      }
    }
    const auto p = sim.pressure();
    double worst = 0.0;
    for (Index i = 0; i < model.points.size(); ++i) {
      if (std::binary_search(drain.begin(), drain.end(), i)) continue;
      const double z = model.points.coords(i)[1];
      worst = std::max(worst, std::abs(p[i] - series(col.p0(), z, col.h(), col.c, sim.time())));
    }
    std::cout << col.split << ", " << col.rows << " rows, G_s = " << col.flow_stabilization
              << ", dt = " << dt_over_tc << " t_c, T_v = " << tv
              << ": max |p - p_series| / p0 = " << worst / col.p0() << "\n";
    errors.push_back(worst / col.p0());
  }
  return errors;
}

// The fixed-stress split (iterated to the fully implicit step), h = 157.5 d = 52.5 delta,
// dt = 0.0025 t_c. Measured: 0.76 %, 1.22 %, 1.27 % at T_v = 0.05, 0.2, 0.5 (the floor at
// late times is spatial: it does not move with dt); water balance ~2e-14 per step.
TEST(Terzaghi, FixedStressProfilesMatchTheSeriesWithin2Percent) {
  const Column col;
  double balance = 0.0;
  const auto errors = run_column(col, 0.0025, {0.05, 0.2, 0.5}, &balance);
  for (double e : errors) EXPECT_LT(e, 0.02);
  std::cout << "worst water balance error per step (relative): " << balance << "\n";
  EXPECT_LT(balance, 1e-10);
  // Under refinement (h = 77.5 d, same dt / t_c) the late error is larger.
  Column coarse;
  coarse.rows = 80;
  const auto e_coarse = run_column(coarse, 0.0025, {0.5}, nullptr);
  EXPECT_GT(e_coarse[0], 1.3 * errors[2]);
}

// Adaptive steps (time.adaptive): the local error control of the pressure. The column
// (80 rows, fixed-stress split) from dt0 = 1e-3 t_c to T_v = 0.5 with steps up to
// 0.05 t_c, against the fixed-step run at dt0 (the difference is the adaptive steps' time
// error alone: the spatial error is the same), at tolerances 1e-3 and 1e-4 p0: 80 and 188
// steps instead of 500, max |p - p_fixed| = 0.72 % and 0.185 % of p0.
struct AdaptiveColumn {
  Index steps = 0;
  int rejected = 0;
  std::vector<double> p;
  double series_error = 0.0;  // max |p - p_series| / p0 off the drain
};

AdaptiveColumn run_adaptive_column(const Column& col, double dt_over_tc, double end_tv,
                                   const std::string& adaptive) {
  const double tc = col.h() * col.h() / col.c;
  std::string text = scene_text(col, dt_over_tc * tc, end_tv * tc);
  if (!adaptive.empty()) {
    const std::string key = "beta3: 1.0}";
    text.replace(text.find(key), key.size(), "beta3: 1.0, adaptive: {" + adaptive + "}}");
  }
  text += "output: {every: 500}\n";  // steps land on output steps
  const auto scene = io::parse_scene_text(text, "terzaghi-adaptive.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const auto summary = sim.run({});
  AdaptiveColumn out;
  out.steps = summary.steps;
  out.rejected = summary.rejected_steps;
  out.p.assign(sim.pressure().begin(), sim.pressure().end());
  const auto& drain = model.sets.at("drain");
  for (Index i = 0; i < model.points.size(); ++i) {
    if (std::binary_search(drain.begin(), drain.end(), i)) continue;
    const double z = model.points.coords(i)[1];
    out.series_error = std::max(
        out.series_error, std::abs(out.p[i] - series(col.p0(), z, col.h(), col.c, sim.time())));
  }
  out.series_error /= col.p0();
  return out;
}

TEST(Terzaghi, AdaptiveStepsMeetTheirToleranceWithAFractionOfTheSteps) {
  Column col;
  col.rows = 80;
  const AdaptiveColumn fixed = run_adaptive_column(col, 1e-3, 0.5, "");
  EXPECT_EQ(fixed.steps, 500);
  double previous = 1.0;
  for (double tol : {1e-3, 1e-4}) {
    const AdaptiveColumn a =
        run_adaptive_column(col, 1e-3, 0.5,
                            "max_step: " + std::to_string(0.05 * col.h() * col.h() / col.c) +
                                ", pressure_tolerance: " + std::to_string(tol * col.p0()));
    double diff = 0.0;
    for (std::size_t i = 0; i < a.p.size(); ++i)
      diff = std::max(diff, std::abs(a.p[i] - fixed.p[i]));
    diff /= col.p0();
    std::cout << "tolerance " << tol << " p0: " << a.steps << " steps (" << a.rejected
              << " rejected) against " << fixed.steps << "; max |p - p_fixed| / p0 = " << diff
              << "; against the series " << a.series_error << " (fixed steps " << fixed.series_error
              << ")\n";
    // Local control of a first-order scheme: dt ~ sqrt(tol), so the global error goes as
    // sqrt(tol) (measured 0.228 sqrt(tol) and 0.185 sqrt(tol); 80 and 188 steps).
    EXPECT_LT(diff, 0.3 * std::sqrt(tol));
    EXPECT_LT(a.steps, tol > 5e-4 ? 100 : 250);
    EXPECT_LT(a.series_error, 0.03);
    if (previous < 1.0) {
      EXPECT_GT(previous / diff, 2.0);  // sqrt(10) = 3.16 expected, 3.9 measured
      EXPECT_LT(previous / diff, 6.0);
    }
    previous = diff;
  }
}

// Steps of 1e-4 t_c: the pressure next to the drain must not rise above the undrained
// value p0 (the series never does). What overshoot there is comes from the flow-state
// stabilization at a front narrower than delta: measured 2.0 % with G_s = 1, 0.5 % with
// G_s = 0.3 (the first step; it decays after).
TEST(Terzaghi, TinyFirstStepDoesNotOvershoot) {
  for (double gs : {1.0, 0.3}) {
    Column col;
    col.flow_stabilization = gs;
    double overshoot = 0.0;
    run_column(col, 1e-4, {0.002}, nullptr, &overshoot);
    std::cout << "G_s = " << gs << ": max p / p0 - 1 over 20 steps = " << overshoot << "\n";
    EXPECT_LT(overshoot, gs == 1.0 ? 0.025 : 0.01);
  }
}

// The paper's undrained split (71) with the step-n flux in the predictor, for comparison:
// 12.2 %, 5.9 %, 1.4 % at T_v = 0.05, 0.2, 0.5 (dt = 0.0025 t_c; 12.3 %, 6.0 %, 1.5 % with
// physics.flow_predictor: paper, the flux unlimited), not monotone in dt
// (17.6 % at dt/2, 6.1 % at dt/4): with stiff water (M >> K_v) the skeleton consolidates
// only through the explicit step-n flux. Asserted: the late profile and the balance.
TEST(Terzaghi, PaperUndrainedSplitLateProfileAndWaterBalance) {
  Column col;
  col.split = "undrained";
  double balance = 0.0;
  const auto errors = run_column(col, 0.0025, {0.05, 0.2, 0.5}, &balance);
  EXPECT_LT(errors[2], 0.02);  // T_v = 0.5
  EXPECT_LT(errors[1], 0.07);  // T_v = 0.2 (measured 5.9 %)
  EXPECT_GT(errors[0], 0.05);  // the documented early-time lag (measured 12.2 %)
  EXPECT_LT(balance, 1e-8);
}

// Design §6.3: the drained split is stable only for tau = b^2 M / K_dr < 1; the undrained
// and fixed-stress splits are stable on both sides. A 40-row column, 40 steps of
// 0.02 t_c. Measured: undrained and fixed-stress stay within [0, p0] for tau = 0.5 and 4;
// drained peaks at 1.39 p0 at tau = 0.5 (its first step loads the water with tau q, then it
// decays) and diverges at tau = 4.
double worst_pressure_ratio(Column col, int steps) {
  col.rows = 40;
  const double tc = col.h() * col.h() / col.c, dt = 0.02 * tc;
  const auto scene = io::parse_scene_text(scene_text(col, dt, steps * dt), "split.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  double worst = 0.0;
  for (int k = 0; k < steps; ++k) {
    std::string why;
    if (!sim.advance(dt, &why)) return 1e300;
    for (double p : sim.pressure()) {
      if (!std::isfinite(p)) return 1e300;
      worst = std::max(worst, std::max(p / col.p0() - 1.0, -p / col.p0()));
    }
    if (worst > 1e3) break;
  }
  return worst;
}

TEST(Splits, DrainedSplitIsStableOnlyBelowCouplingStrengthOne) {
  for (double tau : {0.5, 4.0}) {
    for (const char* split : {"drained", "undrained", "fixed_stress"}) {
      Column col;
      col.Kw = tau * col.phi * col.Kv();  // M / K_v = tau
      col.split = split;
      col.c = 1.0;
      ASSERT_NEAR(col.tau(), tau, 1e-12);
      const double w = worst_pressure_ratio(col, 40);
      std::cout << split << " split, tau = " << tau << ": worst excursion beyond [0, p0] = " << w
                << " p0\n";
      if (std::string(split) != "drained")
        EXPECT_LT(w, 0.05);
      else if (tau < 1.0)
        EXPECT_LT(w, 0.6);  // bounded; the first drained step puts tau q > p0 on the water
      else
        EXPECT_GT(w, 10.0);
    }
  }
}

}  // namespace
}  // namespace ppm::simulation
