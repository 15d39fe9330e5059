// Similarity (design §6.1), energy audit without breakage, and Newton's observed order
// on a finite-strain case (issue 3, "Done when").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>

#include "linalg/linear_solver.hpp"
#include "physics/mechanics.hpp"
#include "solver/newton.hpp"
#include "verification_util.hpp"

namespace ppm::test {
namespace {

constexpr double kBulk = 1.0e9, kShear = 0.6e9;

// ------------------------------------------------------------------ similarity
/// A 2D plate L x L (L = 0.04 lambda, d = 0.001 lambda, m = 3) with an edge pre-crack to
/// mid-width, pulled apart by its top row (quasi-static, no gravity), G_c = 1 lambda J/m^2.
std::string similarity_scene(double s, const std::string& stabilization = "") {
  const double w = 0.03 * s, d = 0.001 * s, row = 1.01 * d;
  return "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: " + point(w, w) +
         "}}\n  spacing: " + num(d) + "\n  horizon_ratio: 3\n  cracks: [{polyline: [" +
         point(0, w / 2) + ", " + point(w / 2, w / 2) +
         "]}]\n  sets:\n    bottom: {box: {min: " + point(-w, -w) + ", max: " + point(2 * w, row) +
         "}}\n    top: {box: {min: " + point(-w, w - row) + ", max: " + point(2 * w, 2 * w) +
         "}}\nmaterials:\n  rock:\n    bulk_modulus: " + num(kBulk) +
         "\n    shear_modulus: " + num(kShear) +
         (stabilization.empty() ? "" : "\n    stabilization: " + stabilization) +
         "\n    fracture: {energy_release_rate: " + num(1.0 * s) +
         "}\nphysics: {fluid: none, inertia: false" +
         (stabilization.empty() ? "" : ", stabilization: paper") +
         "}\nboundary_conditions:\n"
         "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
         "  - {set: top, displacement: {x: 0, y: \"" +
         num(2.0e-6 * s) +
         "*t\"}}\ntime: {end: 3, step: 1, staggered: true}\n"
         "solver: {newton: {rtol: 1.0e-12}}\n";
}

TEST(Similarity, DimensionlessResultsIndependentOfLengthScale) {
  SceneRun base(similarity_scene(1.0), "similarity1.yaml");
  base->run({});
  const double l0 = 0.03;
  // Partly broken: the fracture path is exercised and the plate still carries load.
  ASSERT_GT(base->broken_bond_count(), 20);
  ASSERT_GT(base->reaction("top")[1], 0.0);
  const auto u0 = base->displacement();
  const auto d0 = base->damage();
  const auto r0 = base->reaction("top");
  double umax = 0.0;
  for (double v : u0) umax = std::max(umax, std::abs(v / l0));
  std::cout << "similarity: " << base->broken_bond_count() << " bonds broken, "
            << base.model.points.size() << " points, reaction_y/(E L) = " << r0[1] / (kBulk * l0)
            << "\n";
  for (double s : {2.0, 4.0}) {
    SceneRun run(similarity_scene(s), "similarity.yaml");
    run->run({});
    const double l = l0 * s;
    const auto u = run->displacement();
    ASSERT_EQ(u.size(), u0.size());
    double du = 0.0;
    for (std::size_t i = 0; i < u.size(); ++i) du = std::max(du, std::abs(u[i] / l - u0[i] / l0));
    EXPECT_LE(du, 1e-10 * umax) << "lambda = " << s;
    const auto r = run->reaction("top");
    for (int c = 0; c < 2; ++c)
      EXPECT_NEAR(r[c] / (kBulk * l), r0[c] / (kBulk * l0), 1e-10 * std::abs(r0[1] / (kBulk * l0)));
    const auto d = run->damage();
    double dd = 0.0;
    for (std::size_t i = 0; i < d.size(); ++i) dd = std::max(dd, std::abs(d[i] - d0[i]));
    EXPECT_LE(dd, 1e-10);
    EXPECT_EQ(run->broken_bond_count(), base->broken_bond_count());
    const auto b = run->broken(), b0 = base->broken();
    EXPECT_TRUE(std::equal(b.begin(), b.end(), b0.begin(), b0.end())) << "lambda = " << s;
    // Dissipation per unit thickness scales like G_c * length = lambda^2.
    EXPECT_NEAR(run->dissipated_energy_total() / (s * s), base->dissipated_energy_total(),
                1e-10 * base->dissipated_energy_total());
    std::cout << "similarity lambda = " << s << ": max |u/L - u0/L0| = " << du
              << ", max |damage - damage0| = " << dd << "\n";
  }
}

// physics.stabilization: paper — (7) as printed, G C / omega0 with C = 18 K / (pi delta^4):
// G carries units (m^2). With G = 2 pi kappa delta^2 / (3 K) it is the dimensionless form's
// G_s = 1 at lambda = 1 (the same run, to round-off); the same G at lambda = 4 acts as G_s =
// 1/16, and the dimensionless results change.
TEST(Similarity, PaperStabilizationCarriesUnits) {
  const double l0 = 0.03, delta = 0.003, kappa = kBulk + kShear / 3.0;
  const double g_paper = 2.0 * std::numbers::pi * kappa * delta * delta / (3.0 * kBulk);
  SceneRun base(similarity_scene(1.0), "similarity1.yaml");
  base->run({});
  SceneRun paper(similarity_scene(1.0, num(g_paper)), "similarity_paper1.yaml");
  EXPECT_EQ(paper.scene.physics.stabilization, material::StabilizationForm::paper);
  paper->run({});
  const auto u0 = base->displacement();
  double umax = 0.0;
  for (double v : u0) umax = std::max(umax, std::abs(v / l0));
  auto difference = [&](SceneRun& r, double l) {
    const auto u = r->displacement();
    double du = 0.0;
    for (std::size_t i = 0; i < u.size(); ++i) du = std::max(du, std::abs(u[i] / l - u0[i] / l0));
    return du / umax;
  };
  EXPECT_LE(difference(paper, l0), 1e-10);
  EXPECT_EQ(paper->broken_bond_count(), base->broken_bond_count());
  SceneRun paper4(similarity_scene(4.0, num(g_paper)), "similarity_paper4.yaml");
  paper4->run({});
  const double d4 = difference(paper4, 4.0 * l0);
  std::cout << "paper stabilization at lambda = 4: max |u/L - u0/L0| / max |u0/L0| = " << d4
            << ", broken bonds " << paper4->broken_bond_count() << " against "
            << base->broken_bond_count() << "\n";
  EXPECT_GT(d4, 1e-4);
}

// ------------------------------------------------------------------ energy audit
std::string block_scene(int dim, const std::string& model, int n) {
  const double d = 0.002, w = n * d, row = 1.01 * d;
  const std::string lo = dim == 2 ? point(-1, -1) : point(-1, -1, -1);
  const std::string top_min = dim == 2 ? point(-1, w - row) : point(-1, -1, w - row);
  const std::string bot_max = dim == 2 ? point(1, row) : point(1, 1, row);
  const std::string hi = dim == 2 ? point(1, 1) : point(1, 1, 1);
  const std::string pull =
      dim == 2 ? "{x: \"2.0e-8*t\", y: \"1.0e-7*t\"}" : "{x: \"2.0e-8*t\", y: 0, z: \"1.0e-7*t\"}";
  const std::string fix = dim == 2 ? "{x: 0, y: 0}" : "{x: 0, y: 0, z: 0}";
  return "ppm: 1\ndimension: " + std::to_string(dim) +
         "\ngeometry:\n  domain: {box: {min: " + (dim == 2 ? point(0, 0) : point(0, 0, 0)) +
         ", max: " + (dim == 2 ? point(w, w) : point(w, w, w)) + "}}\n  spacing: " + num(d) +
         "\n  horizon_ratio: 3\n  sets:\n    bottom: {box: {min: " + lo + ", max: " + bot_max +
         "}}\n    top: {box: {min: " + top_min + ", max: " + hi +
         "}}\nmaterials:\n  rock:\n    model: " + model + "\n    bulk_modulus: " + num(kBulk) +
         "\n    shear_modulus: " + num(kShear) +
         "\nphysics: {fluid: none, inertia: false}\nboundary_conditions:\n  - {set: bottom, "
         "displacement: " +
         fix + "}\n  - {set: top, displacement: " + pull +
         "}\ntime: {end: 5, step: 1}\n"
         "solver: {newton: {rtol: 1.0e-9}}\n";
}

TEST(EnergyAudit, ExternalWorkEqualsStoredEnergyWithoutBreakage) {
  for (int dim : {2, 3}) {
    for (const char* model : {"correspondence_elastic", "ordinary_elastic"}) {
      SceneRun run(block_scene(dim, model, dim == 2 ? 24 : 8), "energy.yaml");
      const auto summary = run->run({});
      EXPECT_EQ(summary.steps, 5);
      ASSERT_GT(run->stored_energy(), 0.0);
      const double ratio = run->external_work() / run->stored_energy();
      std::cout << "  time " << summary.wall_seconds << " s, points " << run.model.points.size()
                << "\n";
      std::cout << "energy audit " << dim << "D " << model << ": W_ext / E - 1 = " << ratio - 1.0
                << " (W_ext = " << run->external_work() << " J)\n";
      EXPECT_NEAR(ratio, 1.0, 1e-6) << dim << "D " << model;
    }
  }
}

// ------------------------------------------------------------------ Newton order
/// The static mechanical residual R(u) = f_int(u) on a clamped-stretched plate.
class StaticSystem final : public solver::NonlinearSystem {
 public:
  StaticSystem(physics::Mechanics& mech, std::vector<std::uint8_t> constrained)
      : mech_(mech), constrained_(std::move(constrained)), pattern_(mech.tangent_pattern()) {}
  Index size() const override { return mech_.num_dofs(); }
  void residual(std::span<const double> x, std::span<double> r) override {
    mech_.internal_force(x, {}, r);
  }
  void jacobian(std::span<const double> x, linalg::CsrMatrix& a) override {
    mech_.tangent(x, {}, a);
  }
  const linalg::CsrMatrix& pattern() const override { return pattern_; }
  std::uint64_t jacobian_version() const override { return 1; }
  bool jacobian_depends_on_x() const override { return true; }
  std::span<const std::uint8_t> constrained() const override { return constrained_; }
  double dirichlet_diagonal() const override { return 1.0e9; }

 private:
  physics::Mechanics& mech_;
  std::vector<std::uint8_t> constrained_;
  linalg::CsrMatrix pattern_;
};

TEST(NewtonOrder, QuadraticOnNeoHookeanStretch) {
  // 2D plate 16 x 16 points, neo-Hookean correspondence, bottom row clamped, top row
  // moved by 10 % of the height up and 3 % sideways: one large step from u = 0.
  const std::string yaml =
      "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [0.032, 0.032]}}\n"
      "  spacing: 0.002\n  horizon_ratio: 3\n  sets:\n"
      "    bottom: {box: {min: [-1, -1], max: [1, 0.00202]}}\n"
      "    top: {box: {min: [-1, 0.02998], max: [1, 1]}}\nmaterials:\n  rock:\n"
      "    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\n    strain: neo_hookean\n"
      "time: {end: 1, step: 1}\n";
  const auto scene = io::parse_scene_text(yaml, "newton.yaml");
  const auto model = simulation::build_model(scene);
  physics::MechanicsMaterial mat;
  mat.model = scene.materials[0].model;
  physics::MechanicsOptions mo;
  mo.horizon = model.horizon;
  mo.family.horizon_ratio = scene.geometry.horizon_ratio;
  physics::Mechanics mech(model.points, model.family, {mat}, model.points.region, mo);
  const Index n = mech.num_dofs();
  std::vector<std::uint8_t> cons(n, 0);
  std::vector<double> x(n, 0.0);
  for (Index p : model.sets.at("bottom")) cons[2 * p] = cons[2 * p + 1] = 1;
  for (Index p : model.sets.at("top")) {
    cons[2 * p] = cons[2 * p + 1] = 1;
    x[2 * p] = 0.03 * 0.032;
    x[2 * p + 1] = 0.10 * 0.032;
  }
  StaticSystem system(mech, cons);
  linalg::LinearSolverOptions lo;
  lo.kind = linalg::LinearSolverKind::umfpack;
  auto linear = linalg::make_linear_solver(lo);
  solver::NewtonOptions no;
  no.rtol = 1e-15;
  no.atol = 0.0;
  no.max_iterations = 12;
  solver::Newton newton(no, *linear);
  const auto report = newton.solve(system, x);
  const auto& r = report.residuals;
  std::cout << "Newton residuals:";
  for (double v : r) std::cout << " " << v / r.front();
  std::cout << "\n";
  // Observed order from consecutive triples above the round-off floor (1e-12 |R0|).
  double best = 0.0;
  int triples = 0;
  for (std::size_t k = 2; k < r.size(); ++k) {
    if (r[k] < 1e-12 * r.front() || r[k - 1] >= 1e-2 * r.front()) continue;
    const double order = std::log(r[k] / r[k - 1]) / std::log(r[k - 1] / r[k - 2]);
    std::cout << "  order at k = " << k << ": " << order << "\n";
    best = std::max(best, order);
    ++triples;
  }
  ASSERT_GE(triples, 1);
  EXPECT_GE(best, 1.8);
  EXPECT_LE(r.back(), 1e-11 * r.front());
}

}  // namespace
}  // namespace ppm::test
