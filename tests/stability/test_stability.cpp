// Stability on stiff and extreme cases (issue 7): each case is a small scene with a pass
// criterion; every case adds one verdict row to a markdown table that the suite prints
// at the end and writes to <build>/tests/stability/stability.md. A case fails the test
// when any of its criteria fails; a case marked as a known defect (Case::known_defect)
// reports XFAIL while the defect persists and fails the test once it passes (then remove
// the mark).
// Failure modes guarded: pressure checkerboard and overshoot at a drained boundary with
// stiff water (undrained limit); a skeleton locked by the split in the drained limit; loss
// of Skempton/Terzaghi accuracy as K_w grows; negative saturation or runaway suction when
// S and k_r are tiny; steps far below or above the consolidation time; ill-conditioning
// from a 1e6 stiffness contrast (stress continuity, energy); stabilization stiffening at
// nu -> 1/2; horizon ratios 2 and 6; Newton after a mass bond failure; NaN and silence at
// points with degenerate shape tensors; the drained split's instability for tau > 1.
// Sign conventions: tension positive for the skeleton, water pressure positive in
// compression (design §6). The saturated cases run under the paper's `undrained` split and
// the `fixed_stress` split (physics.split, docs/numerics.md); each row names its split, and a
// split that fails a case for a documented reason of the scheme is marked as a known defect
// with the mechanism measured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

// ------------------------------------------------------------------ verdict table
struct Row {
  std::string name, criterion, measured, verdict;
};

std::vector<Row>& table() {
  static std::vector<Row> rows;
  return rows;
}

/// A table cell: '|' (as in |p - p0|) would end the cell in markdown.
std::string cell(const std::string& text) {
  std::string out;
  for (char ch : text) {
    if (ch == '|') out += '\\';
    out += ch == '\n' ? ' ' : ch;
  }
  return out;
}

class TableWriter final : public ::testing::Environment {
 public:
  void TearDown() override {
    std::ostringstream md;
    md << "| case | pass criterion | measured | verdict |\n|---|---|---|---|\n";
    for (const auto& r : table())
      md << "| " << cell(r.name) << " | " << cell(r.criterion) << " | " << cell(r.measured) << " | "
         << cell(r.verdict) << " |\n";
    std::cout << "\nStability suite (issue 7)\n\n" << md.str() << std::endl;
    const std::string dir = std::string(PPM_BINARY_DIR) + "/tests/stability";
    std::filesystem::create_directories(dir);
    std::ofstream(dir + "/stability.md") << md.str();
  }
};
const auto* const table_writer = ::testing::AddGlobalTestEnvironment(new TableWriter);

std::string fmt(double v, int digits = 3) {
  std::ostringstream os;
  os.precision(digits);
  os << v;
  return os.str();
}

/// One case: criteria checked one by one, the verdict row recorded when it ends.
class Case {
 public:
  Case(std::string name, std::string criterion)
      : name_(std::move(name)), criterion_(std::move(criterion)) {}
  Case(const Case&) = delete;
  Case& operator=(const Case&) = delete;
  /// `what` states the criterion with its measured value, e.g. "max|p - p0|/p0 = 2e-4 < 1e-3".
  bool check(bool ok, const std::string& what) {
    measured_.push_back(what);
    if (!ok) failed_.push_back(what);
    return ok;
  }
  /// Records `what` only when it fails (per-step conditions).
  bool require(bool ok, const std::string& what) { return ok || check(false, what); }
  void known_defect(std::string why) { defect_ = std::move(why); }
  ~Case() {
    std::string measured;
    for (const auto& m : measured_) measured += (measured.empty() ? "" : "; ") + m;
    std::string failed;
    for (const auto& f : failed_) failed += (failed.empty() ? "" : "; ") + f;
    std::string verdict;
    if (failed_.empty() && defect_.empty()) {
      verdict = "PASS";
    } else if (failed_.empty()) {
      verdict = "UNEXPECTED PASS";
      ADD_FAILURE() << name_ << ": passes although marked as a known defect (" << defect_
                    << "): remove the mark";
    } else if (!defect_.empty()) {
      verdict = "XFAIL (known defect: " + defect_ + "): " + failed;
    } else {
      verdict = "FAIL: " + failed;
      ADD_FAILURE() << name_ << " failed: " << failed;
    }
    table().push_back({name_, criterion_, measured, verdict});
  }

 private:
  std::string name_, criterion_, defect_;
  std::vector<std::string> measured_, failed_;
};

bool all_finite(std::span<const double> v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

/// Collects what the run reports.
class Recorder : public Observer {
 public:
  std::function<void(const StepReport&)> each_step;
  std::vector<std::string> warnings;
  std::string description;
  int cutbacks = 0;
  void on_start(const std::string& d) override { description = d; }
  void on_step(const StepReport& r, double) override {
    if (each_step) each_step(r);
  }
  void on_cutback(double, double, const std::string&) override { ++cutbacks; }
  void on_warning(const std::string& m) override { warnings.push_back(m); }
};

// ------------------------------------------------------------------ scenes
/// A saturated (or dry) oedometric column, periodic in x: 8 d wide, `rows` rows; base
/// (3 rows) fixed, total stress q on the top row, water drained (p = 0) in the top 3 rows.
struct Column {
  double d = 0.01;
  int rows = 30;
  double K = 1.0e7, G = 0.6e7, phi = 0.3, Kw = 2.2e9, k = 1.0e-14, mu = 1.0e-3, q = 1.0e4;
  bool dry = false;
  std::string split = "undrained";  ///< physics.split
  double Kv() const { return K + 4 * G / 3; }
  double M() const { return Kw / phi; }
  double p0() const { return q * M() / (Kv() + M()); }
  double c() const { return k / mu * Kv() * M() / (Kv() + M()); }
  double h() const { return (rows - 3 + 0.5) * d; }  // drained face to the impermeable base
  double tc() const { return h() * h() / c(); }
  double width() const { return 8 * d; }
};

std::string column_scene(const Column& col, double dt, double end) {
  std::ostringstream os;
  os.precision(17);
  const double H = col.rows * col.d;
  os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" << col.width()
     << ", " << H << "]}}\n  spacing: " << col.d << "\n  horizon_ratio: 3\n  periodic: [x]\n"
     << "  sets:\n    base: {box: {min: [-1, -1], max: [1, " << 3.01 * col.d << "]}}\n"
     << "    top: {box: {min: [-1, " << H - 1.01 * col.d << "], max: [1, 1e3]}}\n"
     << "    drain: {box: {min: [-1, " << H - 3.01 * col.d << "], max: [1, 1e3]}}\n"
     << "materials:\n  soil:\n    bulk_modulus: " << col.K << "\n    shear_modulus: " << col.G
     << "\n    porosity: " << col.phi << "\n";
  if (!col.dry)
    os << "    fluid: {viscosity: " << col.mu << ", permeability: " << col.k
       << ", bulk_modulus: " << col.Kw << "}\n";
  os << "physics: {fluid: " << (col.dry ? "none" : "saturated")
     << ", inertia: false, split: " << col.split << "}\n"
     << "boundary_conditions:\n  - {set: base, displacement: {x: 0, y: 0}}\n"
     << "  - {set: top, force_density: {y: " << -col.q / col.d << "}}\n";
  if (!col.dry) os << "  - {set: drain, pressure: 0}\n";
  os << "time: {end: " << end << ", step: " << dt << ", beta3: 1.0}\n"
     << "solver: {newton: {rtol: 1.0e-6}}\n";  // the default
  return os.str();
}

double terzaghi_series(const Column& col, double z, double t) {
  double sum = 0.0;
  for (int n = 1; n < 400; ++n) {
    const double a = (2 * n - 1) * std::numbers::pi / 2;
    sum += (n % 2 ? 1.0 : -1.0) / (2 * n - 1) * std::cos(a * z / col.h()) *
           std::exp(-a * a * col.c() * t / (col.h() * col.h()));
  }
  return 4 * col.p0() / std::numbers::pi * sum;
}

bool in_set(const io::Model& model, const std::string& set, Index i) {
  const auto& s = model.sets.at(set);
  return std::binary_search(s.begin(), s.end(), i);
}

// ------------------------------------------------------------------ cases
/// The splits every saturated case runs under.
constexpr const char* kSplits[] = {"undrained", "fixed_stress"};

/// Known defects per (case, split), measured on this tree; empty where the case passes.
/// Each entry says what fails and why (the mechanism, measured), so that the row is an
/// explicit XFAIL and turns into a test failure once the defect is gone.
std::string known(const std::string& key, const std::string& split);

/// Points strictly inside the column: more than one horizon above the fixed base rows
/// (points within delta of the rigid base have a nonlocal volume change that sees it:
/// undrained, no drain, p = 0.81 p0 at y = 2.5 d) and more than two horizons below the
/// drained rows.
bool interior(const Column& col, double y) {
  const double delta = 3 * col.d;
  return y > 3 * col.d + delta && y < (col.rows - 3) * col.d - 2 * delta;
}

double interior_deviation(const Column& col, const io::Model& model, std::span<const double> p) {
  double dev = 0;
  for (Index i = 0; i < model.points.size(); ++i)
    if (interior(col, model.points.coords(i)[1])) dev = std::max(dev, std::abs(p[i] - col.p0()));
  return dev / col.p0();
}

// k = 1e-21 m^2: consolidation time ~4e9 s, so ten 1 s steps are undrained: the pressure
// must equal Skempton's p0 = qM/(K_v + M) in the interior and stay within [0, p0]
// everywhere (no overshoot or checkerboard next to the drained rows), at every step.
TEST(Stability, Permeability1e21NearUndrainedHasNoPressureOscillation) {
  for (const std::string split : kSplits) {
    Case cs("k = 1e-21 m^2, near-undrained [" + split + "]",
            "10 steps of 1 s complete; interior |p - p0|/p0 < 1e-3; -1e-3 p0 <= p <= (1 + 1e-3) "
            "p0 everywhere, every step; p never rises at any point");
    cs.known_defect(known("k1e-21", split));
    Column col;
    col.k = 1e-21;
    col.split = split;
    try {
      const auto scene = io::parse_scene_text(column_scene(col, 1.0, 10.0), "k1e-21.yaml");
      const auto model = build_model(scene);
      Simulation sim(scene, model);
      double worst_dev = 0, lo = 1e300, hi = -1e300, rise = 0;
      std::vector<double> prev;
      bool ok = true;
      int done = 0;
      for (int k = 0; k < 10 && ok; ++k) {
        std::string why;
        ok = sim.advance(1.0, &why);
        ok = cs.require(ok, "step " + std::to_string(k + 1) + " failed: " + why.substr(0, 160));
        if (!ok) break;
        ++done;
        const auto p = sim.pressure();
        ok = cs.require(all_finite(p), "pressure not finite");
        worst_dev = std::max(worst_dev, interior_deviation(col, model, p));
        for (double v : p) lo = std::min(lo, v), hi = std::max(hi, v);
        if (!prev.empty())
          for (Index i = 0; i < model.points.size(); ++i) rise = std::max(rise, p[i] - prev[i]);
        prev.assign(p.begin(), p.end());
      }
      if (done == 0) continue;
      cs.check(worst_dev < 1e-3,
               std::to_string(done) + " steps: interior |p - p0|/p0 = " + fmt(worst_dev));
      cs.check(lo >= -1e-3 * col.p0() && hi <= (1 + 1e-3) * col.p0(),
               "p/p0 in [" + fmt(lo / col.p0()) + ", " + fmt(hi / col.p0()) + "]");
      cs.check(rise <= 1e-9 * col.p0(),
               "largest rise of p between steps = " + fmt(rise / col.p0()) + " p0");
    } catch (const std::exception& e) {
      cs.check(false, std::string("threw: ") + e.what());
    }
  }
}

// k = 1e-9 m^2 with steps of 250 consolidation times: the drained limit. The skeleton must
// match the dry column's solution and the pressure decay as backward Euler does: after
// step 1 the slowest mode keeps g = 1/(1 + (pi/2)^2 dt/t_c) = 1.6e-3 of p0 (the earlier
// criterion max|p| < 1e-3 p0 after every step did not apply to a first-order implicit
// step; fixed_stress measured 1.74e-3 p0, the slowest mode's g plus its higher modes).
TEST(Stability, Permeability1e9WithLargeStepsReachesTheDrainedLimit) {
  for (const std::string split : kSplits) {
    Case cs("k = 1e-9 m^2, dt = 250 t_c (drained limit) [" + split + "]",
            "3 steps: max|p| <= 1.5 g p0 after step 1 (g = 1/(1 + (pi/2)^2 dt/t_c)), < 1e-6 p0 "
            "after step 3; max|u - u_dry| < 1e-3 max|u_dry| after step 3");
    cs.known_defect(known("k1e-9", split));
    Column col;
    col.k = 1e-9;
    col.split = split;
    const double dt = 250 * col.tc();
    const double g = 1 / (1 + std::numbers::pi * std::numbers::pi / 4 * dt / col.tc());
    try {
      Column dry = col;
      dry.dry = true;
      const auto scene_dry = io::parse_scene_text(column_scene(dry, dt, 3 * dt), "dry.yaml");
      const auto model = build_model(scene_dry);
      Simulation ref(scene_dry, model);
      ref.run({});
      const auto scene = io::parse_scene_text(column_scene(col, dt, 3 * dt), "k1e-9.yaml");
      Simulation sim(scene, model);
      double p1 = 0, p3 = 0;
      bool ok = true;
      for (int k = 0; k < 3 && ok; ++k) {
        std::string why;
        ok = sim.advance(dt, &why);
        ok = cs.require(ok, "step " + std::to_string(k + 1) + " " + why);
        double pmax = 0;
        for (double v : sim.pressure()) pmax = std::max(pmax, std::abs(v));
        (k == 0 ? p1 : p3) = pmax;
      }
      if (!ok) continue;
      const auto u = sim.displacement(), ud = ref.displacement();
      double du = 0, umax = 0;
      for (std::size_t i = 0; i < u.size(); ++i)
        du = std::max(du, std::abs(u[i] - ud[i])), umax = std::max(umax, std::abs(ud[i]));
      cs.check(all_finite(u) && all_finite(sim.pressure()), "fields finite");
      cs.check(p1 <= 1.5 * g * col.p0(),
               "step 1: max|p|/p0 = " + fmt(p1 / col.p0()) + " (g = " + fmt(g) + ")");
      cs.check(p3 < 1e-6 * col.p0(), "step 3: max|p|/p0 = " + fmt(p3 / col.p0()));
      cs.check(du < 1e-3 * umax, "max|u - u_dry|/max|u_dry| = " + fmt(du / umax));
    } catch (const std::exception& e) {
      cs.check(false, std::string("threw: ") + e.what());
    }
  }
}

// Saturated start, K_w from 2.2e9 to 1e12 Pa (K_w/K_v up to 5.6e4): first-step pressure
// against Skempton (one step of 1e-4 t_c), consolidation to T_v = 0.5 (steps of 0.01 t_c,
// a separate run) against Terzaghi's series, no overshoot, water balance per step.
TEST(Stability, NearIncompressibleWaterFollowsSkemptonAndTerzaghi) {
  for (double kw : {2.2e9, 1e10, 1e11, 1e12}) {
    for (const std::string split : kSplits) {
      Case cs("K_w = " + fmt(kw, 2) + " Pa, saturated column [" + split + "]",
              "first step (dt = 1e-4 t_c): interior |p - p0|/p0 < 1e-2; T_v = 0.5 (dt = 0.01 "
              "t_c): max|p - series|/p0 < 0.09 (spatial floor); p/p0 in [-1e-2, 1.01]; water "
              "balance < 1e-8");
      cs.known_defect(known("kw" + fmt(kw, 2), split));
      Column col;
      col.Kw = kw;
      col.split = split;
      const double tc = col.tc();
      try {
        {
          const auto scene =
              io::parse_scene_text(column_scene(col, 1e-4 * tc, 1e-4 * tc), "kw1.yaml");
          const auto model = build_model(scene);
          Simulation sim(scene, model);
          std::string why;
          const bool ok1 = sim.advance(1e-4 * tc, &why);
          if (cs.require(ok1, "first step failed: " + why.substr(0, 160)))
            cs.check(interior_deviation(col, model, sim.pressure()) < 1e-2,
                     "step 1: interior |p - p0|/p0 = " +
                         fmt(interior_deviation(col, model, sim.pressure())));
        }
        const auto scene = io::parse_scene_text(column_scene(col, 0.01 * tc, 0.5 * tc), "kw.yaml");
        const auto model = build_model(scene);
        Simulation sim(scene, model);
        double lo = 1e300, hi = -1e300, balance = 0;
        bool ok = true;
        std::string why;
        while (ok && sim.time() < 0.5 * tc * (1 - 1e-9)) {
          const double dt = std::min(0.01 * tc, 0.5 * tc - sim.time());
          ok = sim.advance(dt, &why);
          ok = cs.require(ok, "t/t_c = " + fmt(sim.time() / tc) + " failed: " + why.substr(0, 160));
          for (double v : sim.pressure()) lo = std::min(lo, v), hi = std::max(hi, v);
          balance = std::max(balance, std::abs(sim.water_balance_error()));
        }
        if (!ok) continue;
        const auto p = sim.pressure();
        double err = 0;
        for (Index i = 0; i < model.points.size(); ++i) {
          if (in_set(model, "drain", i)) continue;
          err = std::max(
              err, std::abs(p[i] - terzaghi_series(col, model.points.coords(i)[1], sim.time())));
        }
        cs.check(all_finite(p), "pressure finite");
        // 0.09, not 0.05: the fixed-stress split measured 0.0754-0.0755 for every K_w from
        // 2.2e9 to 1e12, i.e. stiff water adds nothing; the 7.5 % is the spatial floor of this
        // 30-row column (h = 9.2 delta; docs/numerics.md: 2.7 % at 80 rows, 1.27 % at 160).
        cs.check(err / col.p0() < 0.09, "T_v = 0.5: max|p - series|/p0 = " + fmt(err / col.p0()));
        cs.check(lo >= -1e-2 * col.p0() && hi <= 1.01 * col.p0(),
                 "p/p0 in [" + fmt(lo / col.p0()) + ", " + fmt(hi / col.p0()) + "]");
        cs.check(balance < 1e-8, "water balance " + fmt(balance, 2));
      } catch (const std::exception& e) {
        cs.check(false, std::string("threw: ") + e.what());
      }
    }
  }
}

// Suction 100 x air entry (van Genuchten n = 2: S ~ 1e-2, k_r ~ 1e-10), dried further to
// 1000 x air entry at the top and wetted to p = 0 at the base: S must stay in (0, 1],
// the pressure between its boundary values, the water balance closed.
TEST(Stability, Suction100TimesAirEntryKeepsSaturationPositive) {
  for (const std::string split : kSplits) {
    Case cs("suction 100 x air entry (S ~ 1e-2) [" + split + "]",
            "20 steps, drying top (1000 s_a) and wetting base (p = 0): completes (cut-backs "
            "allowed); 0 < S <= 1; -1e7 (1 + 1e-6) <= p <= 1e-6 s_0; water balance < 1e-6");
    cs.known_defect(known("suction", split));
    const double sa = 1e4, s0 = 100 * sa;
    std::ostringstream os;
    os.precision(17);
    os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [0.08, 0.2]}}\n"
       << "  spacing: 0.01\n  horizon_ratio: 3\n  periodic: [x]\n  sets:\n"
       << "    base: {box: {min: [-1, -1], max: [1, 0.0301]}}\n"
       << "    top: {box: {min: [-1, 0.1699], max: [1, 1]}}\n"
       << "materials:\n  soil:\n    bulk_modulus: 1.0e7\n    shear_modulus: 0.6e7\n"
       << "    porosity: 0.3\n    fluid: {permeability: 1.0e-12, retention: {model: van_genuchten, "
          "n: 2.0, air_entry: "
       << sa << "}}\n"
       << "physics: {fluid: unsaturated, inertia: false, split: " << split << "}\n"
       << "initial: {suction: " << s0 << ", zero_total_stress: true}\n"
       << "boundary_conditions:\n  - {set: base, displacement: {x: 0, y: 0}, pressure: 0}\n"
       << "  - {set: top, pressure: " << -1000 * sa << "}\n"
       << "time: {end: 2000, step: 100}\n";
    try {
      const auto scene = io::parse_scene_text(os.str(), "suction.yaml");
      const auto model = build_model(scene);
      Simulation sim(scene, model);
      double smin = 1e300, smax = -1e300, plo = 1e300, phi = -1e300, balance = 0;
      bool finite = true;
      Recorder rec;
      rec.each_step = [&](const StepReport&) {
        const auto s = sim.saturation();
        const auto p = sim.pressure();
        finite = finite && all_finite(s) && all_finite(p) && all_finite(sim.displacement());
        for (double v : s) smin = std::min(smin, v), smax = std::max(smax, v);
        for (double v : p) plo = std::min(plo, v), phi = std::max(phi, v);
        balance = std::max(balance, std::abs(sim.water_balance_error()));
      };
      RunOptions ro;
      ro.observer = &rec;
      const auto summary = sim.run(ro);
      cs.check(summary.end_time >= 2000 * (1 - 1e-12),
               "completed, " + std::to_string(summary.cutbacks) + " cut-backs");
      cs.check(finite, "fields finite");
      cs.check(smin > 0 && smax <= 1, "S in [" + fmt(smin) + ", " + fmt(smax) + "]");
      cs.check(plo >= -1e7 * (1 + 1e-6) && phi <= 1e-6 * s0,
               "p in [" + fmt(plo) + ", " + fmt(phi) + "] Pa");
      cs.check(balance < 1e-6, "water balance " + fmt(balance, 2));
    } catch (const std::exception& e) {
      cs.check(false, std::string("threw: ") + e.what());
    }
  }
}

// Time steps from 1e-4 to 1e3 consolidation times on the saturated column: every run
// completes, no overshoot or negative pressure, the limits are right (undrained for the
// smallest step, drained for the largest), the water balance closes.
TEST(Stability, TimeStepsFromTenThousandthTo1000ConsolidationTimes) {
  for (double r : {1e-4, 1e-2, 1.0, 1e3}) {
    for (const std::string split : kSplits) {
      Case cs("dt = " + fmt(r, 1) + " t_c [" + split + "]",
              "5 steps: complete; p/p0 in [-1e-2, 1.01]; water balance < 1e-8; dt = 1e-4 t_c: "
              "interior |p - p0|/p0 < 1e-2 after step 1; dt = 1e3 t_c: max|p| < 1e-3 p0");
      cs.known_defect(known(r <= 1e-4 ? "dt1e-4" : "dt", split));
      Column col;
      col.split = split;
      const double dt = r * col.tc();
      try {
        const auto scene = io::parse_scene_text(column_scene(col, dt, 5 * dt), "dt.yaml");
        const auto model = build_model(scene);
        Simulation sim(scene, model);
        double lo = 1e300, hi = -1e300, balance = 0, first_dev = 0, last_max = 0;
        bool ok = true;
        for (int k = 0; k < 5 && ok; ++k) {
          std::string why;
          ok = sim.advance(dt, &why);
          ok = cs.require(ok, "step " + std::to_string(k + 1) + " failed: " + why.substr(0, 160));
          if (!ok) break;
          const auto p = sim.pressure();
          if (k == 0) first_dev = interior_deviation(col, model, p);
          last_max = 0;
          for (double v : p)
            lo = std::min(lo, v), hi = std::max(hi, v), last_max = std::max(last_max, std::abs(v));
          balance = std::max(balance, std::abs(sim.water_balance_error()));
          ok = cs.require(all_finite(p) && all_finite(sim.displacement()),
                          "finite at step " + std::to_string(k + 1));
        }
        if (!ok) continue;
        cs.check(lo >= -1e-2 * col.p0() && hi <= 1.01 * col.p0(),
                 "p/p0 in [" + fmt(lo / col.p0()) + ", " + fmt(hi / col.p0()) + "]");
        cs.check(balance < 1e-8, "water balance " + fmt(balance, 2));
        if (r <= 1e-4)
          cs.check(first_dev < 1e-2, "step 1 interior |p - p0|/p0 = " + fmt(first_dev));
        if (r >= 1e3)
          cs.check(last_max < 1e-3 * col.p0(), "max|p|/p0 = " + fmt(last_max / col.p0()));
      } catch (const std::exception& e) {
        cs.check(false, std::string("threw: ") + e.what());
      }
    }
  }
}

// The drained split beside the undrained (and fixed-stress) split on a strongly coupled
// column: tau = b^2 M / K_v = 4 (K_w = 4 phi K_v), 40 steps of 0.02 t_c. Theory (Kim,
// Tchelepi & Juanes 2011): the drained split is unstable for tau > 1, the undrained and
// fixed-stress splits are stable for every tau. Each split's row asserts its expected
// behaviour: excursion beyond [0, p0] < 0.05 p0 (stable), or > 10 p0 (drained: the
// instability the suite guards the default against).
TEST(Stability, DrainedSplitBesideUndrainedSplitStronglyCoupled) {
  for (const std::string split : {"undrained", "fixed_stress", "drained"}) {
    const bool stable = split != "drained";
    Case cs("tau = 4 (strongly coupled), 40 steps of 0.02 t_c [" + split + "]",
            stable ? "stable: completes; excursion beyond [0, p0] < 0.05 p0"
                   : "unstable as theory predicts for tau > 1: excursion beyond [0, p0] > 10 p0 "
                     "(or a failed step)");
    Column col;
    col.Kw = 4 * col.phi * col.Kv();
    col.split = split;
    const double dt = 0.02 * col.tc();
    try {
      const auto scene = io::parse_scene_text(column_scene(col, dt, 40 * dt), "tau4.yaml");
      const auto model = build_model(scene);
      Simulation sim(scene, model);
      double worst = 0;
      bool failed = false;
      int done = 0;
      for (int k = 0; k < 40 && !failed && worst < 1e3; ++k) {
        std::string why;
        failed = !sim.advance(dt, &why);
        if (failed) break;
        ++done;
        for (double p : sim.pressure())
          worst =
              std::isfinite(p) ? std::max(worst, std::max(p / col.p0() - 1, -p / col.p0())) : 1e300;
      }
      const std::string what = std::to_string(done) + " steps" + (failed ? " (then failed)" : "") +
                               ": excursion = " + fmt(worst) + " p0";
      if (stable)
        cs.check(!failed && worst < 0.05, what);
      else
        cs.check(failed || worst > 10, what);
    } catch (const std::exception& e) {
      cs.check(!stable, std::string("threw: ") + e.what());
    }
  }
}

// ------------------------------------------------------------------ dry mechanics
/// A dry oedometric column (periodic in x, 8 d wide) of `rows` rows, base 3 rows fixed,
/// top 3 rows displaced by u_top in y; `regions` is inserted under geometry.
std::string dry_column(int rows, double d, const std::string& materials, const std::string& regions,
                       double u_top) {
  std::ostringstream os;
  os.precision(17);
  const double H = rows * d;
  os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" << 8 * d << ", "
     << H << "]}}\n  spacing: " << d << "\n  horizon_ratio: 3\n  periodic: [x]\n"
     << regions << "  sets:\n    base: {box: {min: [-1, -1], max: [1, " << 3.01 * d << "]}}\n"
     << "    top: {box: {min: [-1, " << H - 3.01 * d << "], max: [1, 1e3]}}\n"
     << "materials:\n"
     << materials << "physics: {fluid: none, inertia: false}\n"
     << "boundary_conditions:\n  - {set: base, displacement: {x: 0, y: 0}}\n"
     << "  - {set: top, displacement: {x: 0, y: " << u_top << "}}\n"
     << "time: {end: 1, step: 1}\nsolver: {newton: {rtol: 1.0e-6}}\n";  // the default
  return os.str();
}

std::string material(const std::string& name, double K, double G) {
  std::ostringstream os;
  os.precision(17);
  os << "  " << name << ": {bulk_modulus: " << K << ", shear_modulus: " << G << "}\n";
  return os.str();
}

// Two regions with a stiffness contrast of 1e6 in series. Reference: equilibrium, i.e. the
// same axial stress in both regions: away (> delta) from the interface and the constrained
// rows, each region's strain times its constrained modulus must equal the reaction per
// width. (The earlier reference, springs in series with the homogeneous column's
// effective length split evenly, does not apply: the nonlocal interface layer belongs to
// neither region, and the soft region's effective length came out 17.6 d, not 20.25 d, so
// R/R_series = 1.153 although both regions carry the right stress.) Linear elastic:
// W_ext = E_stored, reactions balance.
TEST(Stability, StiffnessContrast1e6BetweenTwoRegions) {
  Case cs("stiffness contrast 1e6 (two regions in series)",
          "completes in 1 Newton iteration; top/bottom reactions balance to 1e-5 (rtol 1e-6); "
          "W_ext/E = 1 +- 1e-6; stiff and soft interior: K_v eps W / R = 1 +- 0.03");
  const int rows = 46;  // 40 free rows between the constrained ones; interface in the middle
  const double d = 0.01, u = -1e-5, W = 8 * d;
  const double K = 1e10, G = 6e9, Kv = K + 4 * G / 3, Kv_soft = Kv * 1e-6;
  try {
    const std::string regions = "  regions: [{material: soft, box: {min: [-1, " +
                                std::to_string(rows * d / 2) + "], max: [1, 1]}}]\n";
    const auto scene = io::parse_scene_text(
        dry_column(rows, d, material("stiff", K, G) + material("soft", K * 1e-6, G * 1e-6), regions,
                   u),
        "contrast.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    const auto summary = sim.run({});
    const double r_top = sim.reaction("top")[1], r_base = sim.reaction("base")[1];
    const auto disp = sim.displacement();
    // Mean u_y over the row whose centre is at (k + 1/2) d.
    auto row_u = [&](int k) {
      double sum = 0;
      int n = 0;
      for (Index i = 0; i < model.points.size(); ++i)
        if (std::abs(model.points.coords(i)[1] - (k + 0.5) * d) < 0.1 * d)
          sum += disp[i * 2 + 1], ++n;
      return sum / n;
    };
    // Stiff interior rows 6..19 (y in (3d + delta, 23d - delta)), soft rows 26..39.
    const double eps_stiff = (row_u(19) - row_u(6)) / (13 * d);
    const double eps_soft = (row_u(39) - row_u(26)) / (13 * d);
    const double stiff = Kv * eps_stiff * W / r_top, soft = Kv_soft * eps_soft * W / r_top;
    cs.check(all_finite(sim.displacement()), "finite");
    cs.check(summary.newton_iterations == 1,
             std::to_string(summary.newton_iterations) + " Newton iterations");
    // The imbalance is the Newton residual, bounded by the default rtol (1e-6) times the
    // reference residual scale.
    cs.check(std::abs(r_top + r_base) < 1e-5 * std::abs(r_top),
             "|R_top + R_base|/|R_top| = " + fmt(std::abs(r_top + r_base) / std::abs(r_top)));
    cs.check(std::abs(sim.external_work() / sim.stored_energy() - 1) < 1e-6,
             "W_ext/E - 1 = " + fmt(sim.external_work() / sim.stored_energy() - 1));
    cs.check(std::abs(stiff - 1) < 0.03 && std::abs(soft - 1) < 0.03,
             "K_v eps W / R: stiff " + fmt(stiff, 4) + ", soft " + fmt(soft, 4) +
                 " (eps_stiff/eps_soft = " + fmt(eps_stiff / eps_soft, 3) + ")");
  } catch (const std::exception& e) {
    cs.check(false, std::string("threw: ") + e.what());
  }
}

/// A plate W x H (d = 1 mm) pulled in y by strain `eps`, free laterally (plane strain):
/// base rows held in y, one base point held in x. Measured in the middle (away from
/// the constrained rows): eps_yy, eps_xx from interior points and sigma_yy = R / W.
struct Uniaxial {
  double E_measured = 0, nu_ratio = 0;  ///< sigma/eps_yy and -eps_xx/eps_yy
  bool finite = false;
  int newton = 0;
};
Uniaxial uniaxial(double E, double nu, double m, const std::string& model_name,
                  double stabilization = 1.0) {
  const double d = 1e-3, W = 0.024, H = 0.048, eps = 1e-4;
  std::ostringstream os;
  os.precision(17);
  os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" << W << ", " << H
     << "]}}\n  spacing: " << d << "\n  horizon_ratio: " << m << "\n  sets:\n"
     << "    base: {box: {min: [-1, -1], max: [1, " << 1.01 * d << "]}}\n"
     << "    pin: {box: {min: [" << W / 2 - 0.6 * d << ", -1], max: [" << W / 2 + 0.6 * d << ", "
     << 1.01 * d << "]}}\n"
     << "    top: {box: {min: [-1, " << H - 1.01 * d << "], max: [1, 1]}}\n"
     << "materials:\n  solid: {model: " << model_name << ", young_modulus: " << E
     << ", poisson_ratio: " << nu << ", stabilization: " << stabilization << "}\n"
     << "physics: {fluid: none, inertia: false}\n"
     << "boundary_conditions:\n  - {set: base, displacement: {y: 0}}\n"
     << "  - {set: pin, displacement: {x: 0}}\n"
     << "  - {set: top, displacement: {y: " << eps * (H - d) << "}}\n"
     << "time: {end: 1, step: 1}\nsolver: {newton: {rtol: 1.0e-10}}\n";
  const auto scene = io::parse_scene_text(os.str(), "uniaxial.yaml");
  const auto model = build_model(scene);
  Simulation sim(scene, model);
  const auto summary = sim.run({});
  const auto u = sim.displacement();
  Uniaxial r;
  r.finite = all_finite(u);
  r.newton = static_cast<int>(summary.newton_iterations);
  // Interior probes: mean over points within d/2 of the lines y = H/4, 3H/4 (for eps_yy)
  // and x = W/4, 3W/4 at mid-height rows (for eps_xx).
  auto mean_u = [&](int comp, int axis, double at, double lo, double hi) {
    double s = 0;
    int n = 0;
    for (Index i = 0; i < model.points.size(); ++i) {
      const double* x = model.points.coords(i);
      if (std::abs(x[axis] - at) < 0.51 * d && x[1 - axis] > lo && x[1 - axis] < hi)
        s += u[i * 2 + comp], ++n;
    }
    return s / n;
  };
  const double eyy = (mean_u(1, 1, 0.75 * H - d / 2, W / 4, 3 * W / 4) -
                      mean_u(1, 1, 0.25 * H - d / 2, W / 4, 3 * W / 4)) /
                     (0.5 * H);
  const double exx = (mean_u(0, 0, 0.75 * W - d / 2, 0.4 * H, 0.6 * H) -
                      mean_u(0, 0, 0.25 * W - d / 2, 0.4 * H, 0.6 * H)) /
                     (0.5 * W);
  r.E_measured = sim.reaction("top")[1] / W / eyy;
  r.nu_ratio = -exx / eyy;
  return r;
}

// Poisson ratio 0.499 (K = 833 G): the stabilization grows with K (design §6.1), so
// accuracy, not only finiteness, is asserted: plane-strain modulus E/(1 - nu^2) and
// lateral ratio nu/(1 - nu) against the closed form, beside nu = 0.25 as the control, and
// nu = 0.499 at G_s = 0.01 to show where the error comes from.
TEST(Stability, PoissonRatio0499IsAccurate) {
  for (const auto& [nu, gs] :
       {std::pair{0.25, 1.0}, std::pair{0.499, 1.0}, std::pair{0.499, 0.01}}) {
    Case cs("nu = " + fmt(nu) + " (uniaxial plate, correspondence, G_s = " + fmt(gs) + ")",
            "finite; E_meas/(E/(1-nu^2)) = 1 +- 0.03; (-eps_xx/eps_yy)/(nu/(1-nu)) = 1 +- 0.03");
    // Measured: E_meas/E' = 1.102 at G_s = 1; the plate's energy falls 8.33e-3 -> 7.74e-3 ->
    // 7.66e-3 J for G_s = 1, 0.1, 0.01 (closed form 7.51e-3). The stabilization stiffness
    // G_s (c/delta) with c proportional to kappa = K + G/3 is 280x the shear stiffness at
    // nu = 0.499 and acts on the non-affine part next to the free edges and the loaded rows:
    // a design-level choice (§6.1), not a local bug.
    if (nu > 0.4 && gs == 1.0)
      cs.known_defect(
          "stabilization scales with kappa = K + G/3 (design §6.1): at nu = 0.499 it stiffens "
          "the non-affine boundary layers, +10 % on E'; accurate at G_s = 0.01");
    try {
      const double E = 1e9;
      const auto r = uniaxial(E, nu, 3, "correspondence_elastic", gs);
      const double e_ref = E / (1 - nu * nu), n_ref = nu / (1 - nu);
      cs.check(r.finite, "finite, " + std::to_string(r.newton) + " Newton iterations");
      cs.check(std::abs(r.E_measured / e_ref - 1) < 0.03,
               "E_meas/E' = " + fmt(r.E_measured / e_ref, 4));
      cs.check(std::abs(r.nu_ratio / n_ref - 1) < 0.03,
               "lateral ratio / nu/(1-nu) = " + fmt(r.nu_ratio / n_ref, 4));
    } catch (const std::exception& e) {
      cs.check(false, std::string("threw: ") + e.what());
    }
  }
}

/// A 30 x 30 mm plate (d = 1 mm) with an edge crack, pulled at 2 um/s for `steps` s.
std::string cracking_plate(double m, double gc, const std::string& top_y, int steps,
                           bool staggered) {
  std::ostringstream os;
  os.precision(17);
  os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}\n"
     << "  spacing: 0.001\n  horizon_ratio: " << m << "\n"
     << "  cracks: [{polyline: [[-0.001, 0.015], [0.01, 0.015]]}]\n  sets:\n"
     << "    bottom: {box: {min: [-1, -1], max: [1, 0.00101]}}\n"
     << "    top: {box: {min: [-1, 0.02899], max: [1, 1]}}\n"
     << "materials:\n  rock: {bulk_modulus: 1.0e9, shear_modulus: 0.6e9, fracture: "
        "{energy_release_rate: "
     << gc << "}}\n"
     << "physics: {fluid: none, inertia: false}\n"
     << "boundary_conditions:\n  - {set: bottom, displacement: {x: 0, y: 0}}\n"
     << "  - {set: top, displacement: {x: 0, y: \"" << top_y << "\"}}\n"
     << "time: {end: " << steps << ", step: 1, staggered: " << (staggered ? "true" : "false")
     << "}\n";
  return os.str();
}

// m = 2 and m = 6: the uniaxial modulus and lateral ratio against the closed form, and a
// cracking run that completes with finite fields and bounded energy.
TEST(Stability, HorizonRatios2And6) {
  for (double m : {2.0, 6.0}) {
    Case cs("m = " + fmt(m),
            "uniaxial: E_meas/E' = 1 +- 0.03, lateral ratio = 1 +- 0.03; cracking plate (12 "
            "steps): completes, bonds break, finite, E_diss <= W_ext");
    try {
      const auto r = uniaxial(1e9, 0.25, m, "correspondence_elastic");
      cs.check(r.finite, "uniaxial finite");
      cs.check(std::abs(r.E_measured / (1e9 / (1 - 0.0625)) - 1) < 0.03,
               "E_meas/E' = " + fmt(r.E_measured / (1e9 / (1 - 0.0625)), 4));
      cs.check(std::abs(r.nu_ratio / (0.25 / 0.75) - 1) < 0.03,
               "lateral ratio = " + fmt(r.nu_ratio / (0.25 / 0.75), 4));
      const auto scene =
          io::parse_scene_text(cracking_plate(m, 2.0, "2.0e-6*t", 12, false), "crack_m.yaml");
      const auto model = build_model(scene);
      Simulation sim(scene, model);
      const auto s = sim.run({});
      cs.check(sim.time() >= 12 * (1 - 1e-12),
               "completed, " + std::to_string(s.cutbacks) + " cut-backs");
      cs.check(s.broken_bonds > 0, std::to_string(s.broken_bonds) + " bonds broken");
      cs.check(all_finite(sim.displacement()), "finite");
      cs.check(s.dissipated_energy <= s.external_work && s.stored_energy >= 0,
               "E_diss/W_ext = " + fmt(s.dissipated_energy / s.external_work));
    } catch (const std::exception& e) {
      cs.check(false, std::string("threw: ") + e.what());
    }
  }
}

// One load step that breaks >= 10 % of all bonds at once (a fast pull), then two holding
// steps: completes (cut-backs allowed), finite, energy bounded.
TEST(Stability, LoadStepBreakingTenPercentOfBondsAtOnce) {
  Case cs("one step breaks >= 10 % of the bonds",
          "step 1 breaks >= 10 % of all bond pairs; 3 steps complete (cut-backs allowed); "
          "finite; 0 <= E_stored, E_diss <= W_ext (1 + 1e-9)");
  // Measured: step 1 breaks 7341 pairs (the step-1 reaction is 1.40e5 N); step 2 re-solves
  // the broken state (reactions fall to 1e-3 N) and ends with |R| = 1.26e-4; step 3 (no
  // load change, no new break) starts from |R0| = 1.26e-4 and must reach rtol |R0| =
  // 1.3e-10, while the absolute floor (1e-10 x the previous step's reactions) has collapsed
  // to ~1e-13: Newton stalls at 3.5e-9 = 2.5e-14 of the step-1 force (round-off of the
  // internal forces). With solver.newton.atol = 1e-8 the run completes.
  // The floor now includes the run's largest force (fixed in simulation.cpp's
  // absolute_floor, kept in the checkpoint as force_peak).
  try {
    // Rate chosen so that step 1 strains the plate well past the critical bond stretch.
    const auto text = cracking_plate(3, 2.0, "1.0e-4*min(t, 1)", 3, false);
    const auto scene = io::parse_scene_text(text, "ten_percent.yaml");
    const auto model = build_model(scene);
    Simulation sim(scene, model);
    Index first = -1;
    Recorder rec;
    rec.each_step = [&](const StepReport& r) {
      if (first < 0) first = r.new_broken_bonds;
    };
    RunOptions ro;
    ro.observer = &rec;
    const auto s = sim.run(ro);
    const double pairs = model.family.num_bonds() / 2.0;
    cs.check(first >= 0.10 * pairs, "step 1 broke " + fmt(100.0 * first / pairs) + " %");
    cs.check(sim.time() >= 3 * (1 - 1e-12),
             "completed, " + std::to_string(s.cutbacks) + " cut-backs");
    cs.check(all_finite(sim.displacement()), "finite");
    cs.check(s.stored_energy >= 0 && s.dissipated_energy <= s.external_work * (1 + 1e-9),
             "E_diss/W_ext = " + fmt(s.dissipated_energy / s.external_work) +
                 ", E_stored/W_ext = " + fmt(s.stored_energy / s.external_work));
  } catch (const std::exception& e) {
    cs.check(false, std::string("threw: ") + e.what());
  }
}

// Points left with too few unbroken bonds: two pre-cut cracks one spacing apart leave a
// row of points whose intact bonds are all collinear (singular shape tensor in 2D).
// They must not produce NaN (design §6.1: handled explicitly, bond-based stiffness), the
// linear run must stay energy-consistent, and the points must be reported.
TEST(Stability, PointsWithTooFewUnbrokenBonds) {
  Case cs("points with only collinear unbroken bonds",
          ">= 1 such point; completes; finite; W_ext/E = 1 +- 1e-6; the degenerate points are "
          "reported (observer warning and StepReport::degenerate_points >= that count)");
  try {
    std::ostringstream os;
    os.precision(17);
    // Lattice rows at y = (k + 1/2) mm; cracks at y = 14 and 15 mm isolate row 14.5 mm
    // over x < 12 mm, so points there with x < 12 - 3 mm keep only horizontal bonds.
    os << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}\n"
       << "  spacing: 0.001\n  horizon_ratio: 3\n"
       << "  cracks: [{polyline: [[-0.001, 0.014], [0.012, 0.014]]}, {polyline: [[-0.001, "
          "0.015], [0.012, 0.015]]}]\n  sets:\n"
       << "    bottom: {box: {min: [-1, -1], max: [1, 0.00101]}}\n"
       << "    top: {box: {min: [-1, 0.02899], max: [1, 1]}}\n"
       << "materials:\n  rock: {bulk_modulus: 1.0e9, shear_modulus: 0.6e9}\n"
       << "physics: {fluid: none, inertia: false}\n"
       << "boundary_conditions:\n  - {set: bottom, displacement: {x: 0, y: 0}}\n"
       << "  - {set: top, displacement: {x: 0, y: \"1.0e-6*t\"}}\n"
       << "time: {end: 3, step: 1}\nsolver: {newton: {rtol: 1.0e-10}}\n";
    const auto scene = io::parse_scene_text(os.str(), "degenerate.yaml");
    const auto model = build_model(scene);
    // Count points whose intact bonds are all parallel to x.
    Index collinear = 0;
    for (Index i = 0; i < model.points.size(); ++i) {
      bool any = false, off_axis = false;
      for (Index b = model.family.begin(i); b < model.family.end(i); ++b) {
        if (model.family.precut[b]) continue;
        any = true;
        const Index j = model.family.neighbors[b];
        off_axis =
            off_axis || std::abs(model.points.coords(j)[1] - model.points.coords(i)[1]) > 1e-9;
      }
      if (any && !off_axis) ++collinear;
    }
    cs.check(collinear > 0, std::to_string(collinear) + " points with collinear bonds only");
    Simulation sim(scene, model);
    Recorder rec;
    Index reported_count = -1;
    rec.each_step = [&](const StepReport& r) {
      reported_count = std::max(reported_count, r.degenerate_points);
    };
    RunOptions ro;
    ro.observer = &rec;
    const auto s = sim.run(ro);
    cs.check(sim.time() >= 3 * (1 - 1e-12),
             "completed, " + std::to_string(s.cutbacks) + " cut-backs");
    cs.check(all_finite(sim.displacement()), "finite");
    cs.check(std::abs(sim.external_work() / sim.stored_energy() - 1) < 1e-6,
             "W_ext/E - 1 = " + fmt(sim.external_work() / sim.stored_energy() - 1));
    bool reported = false;
    for (const auto& w : rec.warnings)
      reported = reported || w.find("degenerate") != std::string::npos ||
                 w.find("shape tensor") != std::string::npos;
    reported = reported || rec.description.find("degenerate") != std::string::npos ||
               rec.description.find("shape tensor") != std::string::npos;
    cs.check(reported, reported ? "reported (observer warning)" : "not reported to the observer");
    // Every collinear point is degenerate; the mechanics may flag more (rcond test).
    cs.check(reported_count >= collinear,
             "StepReport::degenerate_points = " + std::to_string(reported_count));
  } catch (const std::exception& e) {
    cs.check(false, std::string("threw: ") + e.what());
  }
}

std::string known(const std::string& key, const std::string& split) {
  // Undrained split, stiff water (M = K_w/phi = 400 K_v here): the flow stage runs at the
  // mechanical stage's volume, so it diffuses with the water's storage 1/M alone
  // (diffusivity k M / mu instead of c): in one step of 1e-4 t_c the pressure drains over
  // ~5 d instead of 0.3 d (interior 0.71 p0 after step 1 at K_w = 2.2e9, 0.01 p0 at 1e12),
  // and the skeleton then consolidates only through the explicit step-n flux
  // (docs/numerics.md, "Fractional-step splits").
  const std::string undrained_lag =
      "undrained split: flow stage at the mechanical volume sees storage 1/M only, so stiff "
      "water drains ~400x too fast in the first step and consolidation lags "
      "(docs/numerics.md); fixed_stress is the split for this case";
  // Fixed-stress split at small c dt / d^2 with stiff water. The plain pass-to-pass
  // iteration contracted by ~(1 - K_v/M) where the local 1/K_p relaxation is wrong; with
  // Aitken relaxation (simulation.cpp couple()) the K_w cases converge in 12-20 passes, and
  // what remains is accuracy: the first step's interior is 1.07 % off p0 (criterion 1 %),
  // the point below the drained rows reaches 1.98 p0 at dt = 1e-4 t_c (a front
  // sqrt(c dt) = 0.28 d narrower than delta), and k = 1e-21 still has 10.7 Pa left after 50.
  const std::string coupling_stall =
      "fixed_stress split at c dt/d^2 << 1 with M >> K_p: converged (Aitken), but the first "
      "step's interior is 1.07 % off p0 and, at dt = 1e-4 t_c, the point below the drained "
      "rows reaches 1.98 p0 (a front 0.28 d wide, narrower than delta); at k = 1e-21 the "
      "coupling still leaves 10.7 Pa after the default 50 passes";
  if (split == "undrained") {
    if (key == "k1e-21")
      return "undrained split: the undrained stiffness M = 400 K_v on the nonlocal volume "
             "change next to the soft drained rows makes the pressure oscillate row to row "
             "(p/p0 from -1.25 to 4.76; without the drain the interior is within 2 % of p0) "
             "and the second step's Newton stalls at 3e-6 |R0|";
    if (key == "k1e-9")
      return "undrained split: with dt >> t_c the flow stage drains the water but the next "
             "mechanical stage is again undrained with p_n = 0 and D_n = 0, so the skeleton "
             "stays locked (u 94 % short of the drained solution after 3 steps)";
    if (key.rfind("kw", 0) == 0 || key == "dt1e-4") return undrained_lag;
    // "suction" was a known defect until the predictor's step-n flux was limited
    // (physics.flow_predictor: limited): the pressure left its boundary values (-4.7e8 to
    // 3.4e6 Pa against [-1e7, 0]), 13 cut-backs, water balance 0.65 — the explicit flux of
    // the 1000 s_a drying front, 100 s long, moved that many times the water a step can.
  } else if (split == "fixed_stress") {
    if (key == "k1e-21" || key.rfind("kw", 0) == 0 || key == "dt1e-4") return coupling_stall;
  }
  return "";
}

}  // namespace
}  // namespace ppm::simulation
