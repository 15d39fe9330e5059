// Bulk flow operator (paper (3), (12)-(17), (71)-(73), (84), (95)-(99); design §6.1,
// §6.3, §6.4): exactness of the nonlocal gradient and divergence, pairwise conservation
// and the water balance, the dissipative stabilization, the flow tangent against central
// differences and its unassembled product against the tangent, the undrained predictor and
// Skempton's B against oracles.md, the undrained-coupling tangent of the mechanics, a flow-only
// diffusion column against the series solution, and flow similarity. Sign convention: pressure
// positive in compression, tension-positive volumetric strain, sources inflow positive.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "linalg/linear_solver.hpp"
#include "material/elastic.hpp"
#include "material/retention.hpp"
#include "physics/flow.hpp"
#include "physics/mechanics.hpp"
#include "product_error.hpp"

namespace {

using ppm::Index;
using ppm::discretization::Family;
using ppm::discretization::FamilyOptions;
using ppm::discretization::Points;
using ppm::linalg::CsrMatrix;
using ppm::material::Gardner;
using ppm::material::Influence;
using ppm::material::RetentionModel;
using ppm::material::SaturatedRetention;
using ppm::material::VanGenuchten;
using ppm::physics::Flow;
using ppm::physics::FlowMaterial;
using ppm::physics::FlowOptions;
using ppm::physics::FlowStep;
using ppm::physics::UndrainedStep;

struct Scene {
  Points points;
  FamilyOptions family_options;
  Family family;
  double delta = 0.0;
  std::size_t stencil = 0;
};

/// Lattice block n[0] x n[1] (x n[2]), x = origin + d * lattice index.
Scene make_scene(int dim, std::array<int, 3> n, double d, double m,
                 std::array<bool, 3> periodic = {false, false, false},
                 std::array<double, 3> origin = {0.0, 0.0, 0.0}) {
  Scene s;
  Points& p = s.points;
  p.dim = dim;
  p.spacing = d;
  p.origin = origin;
  const int nz = dim == 3 ? n[2] : 1;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const std::int64_t idx[3] = {i, j, k};
        for (int a = 0; a < dim; ++a) {
          p.lattice.push_back(idx[a]);
          p.x.push_back(origin[a] + d * static_cast<double>(idx[a]));
        }
        p.volume.push_back(std::pow(d, dim));
        p.region.push_back(0);
      }
  s.family_options.horizon_ratio = m;
  s.family_options.periodic = periodic;
  s.family = ppm::discretization::build_families(p, s.family_options);
  s.delta = m * d;
  s.stencil = ppm::discretization::family_stencil(dim, m).size();
  return s;
}

bool full_family(const Scene& s, Index i) {
  return static_cast<std::size_t>(s.family.end(i) - s.family.begin(i)) == s.stencil;
}

bool deep_interior(const Scene& s, Index i) {
  if (!full_family(s, i)) return false;
  for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
    if (!full_family(s, s.family.neighbors[b])) return false;
  }
  return true;
}

FlowMaterial material(RetentionModel retention, double permeability = 1e-12, double gs = 1.0,
                      Influence influence = Influence::constant) {
  FlowMaterial m;
  m.density = 1000.0;
  m.viscosity = 1e-3;
  m.permeability = permeability;
  m.bulk_modulus = 2.2e9;
  m.porosity = 0.3;
  m.stabilization = gs;
  m.influence = influence;
  m.retention = retention;
  return m;
}

Flow make_flow(const Scene& s, std::vector<FlowMaterial> mats, std::array<double, 3> gravity = {},
               std::vector<std::int32_t> mat_of = {}, int threads = 1, bool paper_storage = false) {
  if (mat_of.empty()) mat_of.assign(s.points.size(), 0);
  FlowOptions o;
  o.paper_storage = paper_storage;
  o.horizon = s.delta;
  o.family = s.family_options;
  o.gravity = gravity;
  o.threads = threads;
  return Flow(s.points, s.family, std::move(mats), std::move(mat_of), o);
}

void break_bond(const Family& f, std::vector<std::uint8_t>& broken, Index b) {
  broken[b] = 1;
  broken[f.reverse[b]] = 1;
}

std::vector<double> random_vector(std::size_t n, double lo, double hi, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> dist(lo, hi);
  std::vector<double> v(n);
  for (double& x : v) x = dist(gen);
  return v;
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

double max_abs(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s = std::max(s, std::abs(x));
  return s;
}

std::vector<double> dense(const CsrMatrix& k) {
  std::vector<double> d(k.rows * k.rows, 0.0);
  for (Index r = 0; r < k.rows; ++r)
    for (Index p = k.row_ptr[r]; p < k.row_ptr[r + 1]; ++p) d[r * k.rows + k.col[p]] = k.val[p];
  return d;
}

/// Random bond breakage (fraction `frac`) plus one point left with a single bond
/// (degenerate shape tensor). Returns the degenerate point.
Index damage(const Scene& s, std::vector<std::uint8_t>& broken, double frac, unsigned seed) {
  const Family& f = s.family;
  broken.assign(f.num_bonds(), 0);
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> dist(0.0, 1.0);
  for (Index b = 0; b < f.num_bonds(); ++b) {
    if (b < f.reverse[b] && dist(gen) < frac) break_bond(f, broken, b);
  }
  const Index p = s.points.size() / 2 + 1;
  for (Index b = f.begin(p) + 1; b < f.end(p); ++b) break_bond(f, broken, b);
  broken[f.begin(p)] = 0;
  broken[f.reverse[f.begin(p)]] = 0;
  return p;
}

// ---------------------------------------------------------------------------------------
// (1) Linear potential: grad Phi exact at full-family points, R^w = 0.

void check_linear(int dim, std::array<int, 3> n, double m) {
  const double d = 0.01;
  const Scene s = make_scene(dim, n, d, m);
  const Index np = s.points.size();
  const std::array<double, 3> g{0.0, dim == 2 ? -9.81 : 0.0, dim == 3 ? -9.81 : 0.0};
  const double a[3] = {3.0e4, -1.7e4, 2.2e4};  // dp/dx [Pa/m]
  std::vector<double> p(np);
  for (Index i = 0; i < np; ++i) {
    p[i] = -2.0e4;
    for (int c = 0; c < dim; ++c) p[i] += a[c] * s.points.x[i * dim + c];
  }
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3};
  for (const Influence inf : {Influence::constant, Influence::gaussian}) {
    const Flow flow = make_flow(s, {material(vg, 1e-12, 1.0, inf)}, g);
    std::vector<double> grad(np * dim);
    flow.potential_gradient(p, grad);
    int checked = 0;
    for (Index i = 0; i < np; ++i) {
      if (!full_family(s, i)) continue;
      ++checked;
      for (int c = 0; c < dim; ++c) {
        const double exact = a[c] - 1000.0 * g[c];
        EXPECT_NEAR(grad[i * dim + c], exact, 1e-12 * 4.0e4) << "point " << i;
      }
    }
    EXPECT_GT(checked, 0);
    // R^w = 0 on the bonds of full-family points: the stabilized and unstabilized
    // divergence agree wherever every state involved belongs to a full family.
    const Flow plain = make_flow(s, {material(vg, 1e-12, 0.0, inf)}, g);
    std::vector<double> d1(np), d0(np);
    flow.divergence(p, d1);
    plain.divergence(p, d0);
    const double ref = max_abs(d1);
    ASSERT_GT(ref, 0.0);
    int interior = 0;
    for (Index i = 0; i < np; ++i) {
      if (!deep_interior(s, i)) continue;
      ++interior;
      EXPECT_LT(std::abs(d1[i] - d0[i]), 1e-12 * ref);
    }
    EXPECT_GT(interior, 0);
  }
}

TEST(FlowExactness, LinearPotential2D) {
  check_linear(2, {16, 15, 1}, 3.0);
}
TEST(FlowExactness, LinearPotential3D) {
  check_linear(3, {10, 10, 9}, 2.0);
}

// Hydrostatic column with gravity: Phi is uniform on every bond (surface points
// included), so nothing flows and a step from rest leaves R = 0 to round-off.
TEST(FlowExactness, HydrostaticAtRest) {
  const Scene s = make_scene(2, {9, 14, 1}, 0.01, 3.0);
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3};
  const Flow flow = make_flow(s, {material(vg)}, {0.0, -9.81, 0.0});
  std::vector<double> p(np);
  for (Index i = 0; i < np; ++i) p[i] = -1.0e3 - 1000.0 * 9.81 * s.points.x[i * 2 + 1];
  std::vector<double> div(np), r(np), q(np * 2);
  flow.divergence(p, div);
  flow.flux(p, q);
  flow.residual(p, FlowStep{10.0, p, {}, {}, {}}, r);
  // Scale: one bond's Darcy term, (k/mu) rho g / d.
  const double scale = 1e-9 * 1000.0 * 9.81 / 0.01;
  EXPECT_LT(max_abs(div), 1e-12 * scale);
  EXPECT_LT(max_abs(q), 1e-12 * 1e-9 * 1000.0 * 9.81);
  EXPECT_LT(max_abs(r), 1e-12 * scale * 10.0 * 1e-4);
}

// ---------------------------------------------------------------------------------------
// (2) Quadratic pressure, uniform k_r: D_i = div q = -(k/mu) lap p exactly at deep-interior
// points. Derivation: the third lattice moments vanish, so grad p is exact at full-family
// points and q is linear; R^w_ij = R^w_ji = xi.H xi/2 and c_i = c_j there, so the
// stabilization cancels pairwise. The only error is round-off: tolerance 1e-10 relative.

void check_quadratic(int dim, std::array<int, 3> n, double m) {
  const double d = 0.01;
  const Scene s = make_scene(dim, n, d, m);
  const Index np = s.points.size();
  const double hm[9] = {4.0e5, 1.0e5, -3.0e4, 1.0e5, -1.5e5, 2.0e4, -3.0e4, 2.0e4, 2.5e5};
  std::vector<double> p(np);
  double lap = 0.0;
  for (int a = 0; a < dim; ++a) lap += hm[a * 3 + a];
  for (Index i = 0; i < np; ++i) {
    const double* x = s.points.coords(i);
    double v = 1.0e5 + 2.0e3 * x[0];
    for (int a = 0; a < dim; ++a)
      for (int b = 0; b < dim; ++b) v += 0.5 * hm[a * 3 + b] * x[a] * x[b];
    p[i] = v;
  }
  for (const Influence inf : {Influence::constant, Influence::linear}) {
    const double k = 3.0e-12;
    const Flow flow = make_flow(s, {material(SaturatedRetention{}, k, 1.0, inf)});
    std::vector<double> div(np);
    flow.divergence(p, div);
    const double exact = -(k / 1e-3) * lap;
    int interior = 0;
    for (Index i = 0; i < np; ++i) {
      if (!deep_interior(s, i)) continue;
      ++interior;
      EXPECT_NEAR(div[i] / exact, 1.0, 1e-10) << "point " << i;
    }
    EXPECT_GT(interior, 0);
  }
}

TEST(FlowExactness, QuadraticPressureLaplacian2D) {
  check_quadratic(2, {14, 13, 1}, 3.0);
}
TEST(FlowExactness, QuadraticPressureLaplacian3D) {
  check_quadratic(3, {9, 9, 9}, 2.0);
}

// The short-bond conductance matrix (the 3D flow preconditioner, Flow::conductance_matrix):
// calibrated on the lattice, it gives the tangent's product on a quadratic field at points
// whose families (full and short) are complete around them — M v = J v = storage v -
// dt V lambda lap v there, to round-off — for a short radius and for the whole family;
// it is symmetric, and a broken bond carries nothing.
void check_conductance(int dim, std::array<int, 3> n, double m) {
  const double d = 0.01;
  const Scene s = make_scene(dim, n, d, m);
  const Index np = s.points.size();
  const double hm[9] = {4.0e5, 1.0e5, -3.0e4, 1.0e5, -1.5e5, 2.0e4, -3.0e4, 2.0e4, 2.5e5};
  std::vector<double> v(np), p(np, 2.0e4), pn(np, 1.0e4);
  for (Index i = 0; i < np; ++i) {
    const double* x = s.points.coords(i);
    double q = 3.0 + 70.0 * x[0];
    for (int a = 0; a < dim; ++a)
      for (int b = 0; b < dim; ++b) q += 0.5 * hm[a * 3 + b] * x[a] * x[b];
    v[i] = q;
  }
  const double k = 3.0e-12;
  Flow flow = make_flow(s, {material(SaturatedRetention{}, k, 1.0)});
  const FlowStep step{0.5, pn};
  flow.linearize(p, step);
  std::vector<double> jv(np), mv(np);
  flow.tangent_product(v, jv);
  for (const double radius : {1.75 * d, m * d}) {
    std::vector<Index> parent;
    const Family sub =
        ppm::discretization::sub_family(s.points, s.family, s.family_options, radius, parent);
    CsrMatrix a = flow.conductance_pattern(sub);
    flow.conductance_matrix(sub, parent, a);
    a.multiply(v, mv);
    std::size_t full_sub = 0;
    for (Index i = 0; i < np; ++i)
      full_sub = std::max(full_sub, static_cast<std::size_t>(sub.end(i) - sub.begin(i)));
    auto sub_full = [&](Index i) {
      return static_cast<std::size_t>(sub.end(i) - sub.begin(i)) == full_sub;
    };
    double lap = 0.0;
    for (int a2 = 0; a2 < dim; ++a2) lap += hm[a2 * 3 + a2];
    const double flux = 0.5 * std::pow(d, dim) * (k / 1e-3) * lap;  // dt V lambda lap
    int checked = 0;
    for (Index i = 0; i < np; ++i) {
      if (!deep_interior(s, i) || !sub_full(i)) continue;
      bool all = true;
      for (Index b = sub.begin(i); b < sub.end(i); ++b) all = all && sub_full(sub.neighbors[b]);
      if (!all) continue;
      ++checked;
      EXPECT_NEAR((mv[i] - jv[i]) / flux, 0.0, 1e-9) << "point " << i << ", radius " << radius / d;
    }
    EXPECT_GT(checked, 0);
    const auto md = dense(a);
    for (Index i = 0; i < np; ++i)
      for (Index j = 0; j < i; ++j) ASSERT_EQ(md[i * np + j], md[j * np + i]) << i << ", " << j;
  }
  // A broken bond: no conductance across it, in both rows.
  std::vector<Index> parent;
  const Family sub =
      ppm::discretization::sub_family(s.points, s.family, s.family_options, 1.75 * d, parent);
  const Index c = (dim == 3 ? n[2] / 2 : 0) * n[0] * n[1] + n[1] / 2 * n[0] + n[0] / 2;
  const Index b0 = parent[sub.begin(c)], b1 = parent[sub.begin(c) + 1];
  std::vector<std::uint8_t> broken(s.family.num_bonds(), 0);
  break_bond(s.family, broken, b0);
  flow.update_bonds(broken);
  flow.linearize(p, step);
  CsrMatrix a = flow.conductance_pattern(sub);
  flow.conductance_matrix(sub, parent, a);
  const Index j = s.family.neighbors[b0];
  ASSERT_GE(a.find(c, j), 0);
  EXPECT_EQ(a.val[a.find(c, j)], 0.0);
  EXPECT_EQ(a.val[a.find(j, c)], 0.0);
  EXPECT_LT(a.val[a.find(c, s.family.neighbors[b1])], 0.0);
}

TEST(FlowConductance, ReproducesTheTangentOnQuadraticFields2D) {
  check_conductance(2, {15, 14, 1}, 3.0);
}
TEST(FlowConductance, ReproducesTheTangentOnQuadraticFields3D) {
  check_conductance(3, {9, 9, 9}, 2.0);
}

// ---------------------------------------------------------------------------------------
// (3) Pairwise conservation and the water balance on a damaged block.

TEST(FlowConservation, PairwiseSumAndWaterBalance) {
  const double d = 0.01;
  const Scene s = make_scene(2, {11, 9, 1}, d, 3.0);
  const Index np = s.points.size();
  std::vector<std::uint8_t> broken;
  damage(s, broken, 0.15, 3);
  std::vector<std::int32_t> mat_of(np);
  for (Index i = 0; i < np; ++i) mat_of[i] = static_cast<std::int32_t>(i % 3 == 0);
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const Gardner gd{.alpha = 5e-5, .residual_saturation = 0.1};
  FlowMaterial second = material(gd, 4e-12, 0.6);
  second.porosity = 0.4;
  second.bulk_modulus = 1.5e9;
  Flow flow = make_flow(s, {material(vg, 1e-12), second}, {0.0, -9.81, 0.0}, mat_of);
  const auto& deg = flow.update_bonds(broken);
  EXPECT_EQ(deg.size(), 1u);
  const std::vector<double> p = random_vector(np, -6.0e4, 1.0e4, 5);
  std::vector<double> div(np);
  flow.divergence(p, div);
  double sum = 0.0, mag = 0.0;
  for (Index i = 0; i < np; ++i) {
    sum += s.points.volume[i] * div[i];
    mag += std::abs(s.points.volume[i] * div[i]);
  }
  ASSERT_GT(mag, 0.0);
  EXPECT_LT(std::abs(sum), 1e-12 * mag);

  // beta3 = 1: sum_i rho_w R_i(p) = M(p, eps_n + d eps) - M(p_n, eps_n) - dt sum rho_w V s.
  const double dt = 0.5;
  const std::vector<double> pn = random_vector(np, -5.0e4, 5.0e3, 7);
  const std::vector<double> eps_n = random_vector(np, -2e-3, 2e-3, 9);
  const std::vector<double> deps = random_vector(np, -1e-3, 1e-3, 11);
  const std::vector<double> src = random_vector(np, -1e-4, 1e-4, 13);
  std::vector<double> vdot(np), eps1(np);
  for (Index i = 0; i < np; ++i) {
    vdot[i] = ppm::physics::beta3_rate(deps[i], dt, 1.0, 0.7);
    eps1[i] = eps_n[i] + deps[i];
  }
  const FlowStep step{dt, pn, eps_n, vdot, src};
  std::vector<double> r(np);
  flow.residual(p, step, r);
  double lhs = 0.0, rmag = 0.0, source = 0.0;
  for (Index i = 0; i < np; ++i) {
    lhs += 1000.0 * r[i];
    rmag += 1000.0 * std::abs(r[i]);
    source += dt * 1000.0 * s.points.volume[i] * src[i];
  }
  const double m1 = flow.water_mass(p, eps1), m0 = flow.water_mass(pn, eps_n);
  EXPECT_LT(std::abs(lhs - (m1 - m0 - source)), 1e-12 * (rmag + std::abs(m1 - m0)));
}

// The kept pass-1 state (evaluate_any skips a pass at the pressures of the last one) and
// the kept S(p_n): one object's residuals, after other pressures, another p_n and new
// broken bonds, equal a fresh object's bitwise; new bonds change the residual at the same p.
TEST(FlowConservation, KeptStateFollowsPressuresStepsAndBonds) {
  const double d = 0.01;
  const Scene s = make_scene(2, {11, 9, 1}, d, 3.0);
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const std::vector<FlowMaterial> mats{material(vg, 1e-12)};
  Flow kept = make_flow(s, mats, {0.0, -9.81, 0.0}, {}, 2);
  const auto p = random_vector(np, -6.0e4, 1.0e4, 5);
  const auto q = random_vector(np, -6.0e4, 1.0e4, 6);
  const auto pn = random_vector(np, -5.0e4, 5.0e3, 7);
  const auto pn2 = random_vector(np, -5.0e4, 5.0e3, 8);
  auto residual = [&](const Flow& f, const std::vector<double>& x, const std::vector<double>& n0) {
    std::vector<double> r(np);
    f.residual(x, FlowStep{0.5, n0}, r);
    return r;
  };
  auto fresh = [&](const std::vector<std::uint8_t>& broken) {
    Flow f = make_flow(s, mats, {0.0, -9.81, 0.0}, {}, 2);
    f.update_bonds(broken);
    return f;
  };
  std::vector<std::uint8_t> broken(s.family.num_bonds(), 0);
  const auto r_p = residual(kept, p, pn);
  residual(kept, q, pn);
  EXPECT_EQ(residual(kept, p, pn), r_p);
  EXPECT_EQ(residual(kept, p, pn2), residual(fresh(broken), p, pn2));
  kept.linearize(p, FlowStep{0.5, pn2});  // at the same p: no second pass 1
  EXPECT_EQ(residual(kept, p, pn2), residual(fresh(broken), p, pn2));
  damage(s, broken, 0.15, 3);
  kept.update_bonds(broken);
  const auto r_broken = residual(kept, p, pn2);
  EXPECT_NE(r_broken, residual(fresh(std::vector<std::uint8_t>(broken.size(), 0)), p, pn2));
  EXPECT_EQ(r_broken, residual(fresh(broken), p, pn2));
}

// ---------------------------------------------------------------------------------------
// (4) The stabilization is dissipative; the saturated tangent is symmetric positive
// semidefinite; the checkerboard mode is invisible to grad Phi and damped by G_s > 0.

TEST(FlowStabilization, SymmetricPositiveSemidefinite) {
  const double d = 0.01;
  const Scene s = make_scene(2, {9, 8, 1}, d, 3.0);
  const Index np = s.points.size();
  std::vector<std::uint8_t> broken(s.family.num_bonds(), 0);
  std::mt19937 gen(17);
  std::uniform_real_distribution<double> dist(0.0, 1.0);
  for (Index b = 0; b < s.family.num_bonds(); ++b) {
    if (b < s.family.reverse[b] && dist(gen) < 0.1) break_bond(s.family, broken, b);
  }
  Flow with = make_flow(s, {material(SaturatedRetention{}, 1e-12, 1.0)});
  Flow without = make_flow(s, {material(SaturatedRetention{}, 1e-12, 0.0)});
  ASSERT_TRUE(with.update_bonds(broken).empty());
  without.update_bonds(broken);
  const std::vector<double> p = random_vector(np, -1e4, 1e4, 19);
  const std::vector<double> pn(np, 0.0);
  // Saturated storage is the diagonal V phi_0 / K_w: it drops out of the difference and is
  // subtracted from the full tangent below.
  const FlowStep step{1.0, pn, {}, {}, {}};
  CsrMatrix a1 = with.tangent_pattern(), a0 = without.tangent_pattern();
  with.tangent(p, step, a1);
  without.tangent(p, step, a0);
  const std::vector<double> k1 = dense(a1), k0 = dense(a0);
  Eigen::MatrixXd stab(np, np), full(np, np);
  for (Index r = 0; r < np; ++r)
    for (Index c = 0; c < np; ++c) {
      stab(r, c) = k1[r * np + c] - k0[r * np + c];
      full(r, c) = k1[r * np + c];
    }
  const double vi = std::pow(d, 2);
  const double storage = vi * 0.3 / 2.2e9;  // V phi S/K_w on the diagonal
  for (Index r = 0; r < np; ++r) full(r, r) -= storage;
  for (const Eigen::MatrixXd* m : {&stab, &full}) {
    const double ref = m->cwiseAbs().maxCoeff();
    ASSERT_GT(ref, 0.0);
    EXPECT_LT((*m - m->transpose()).cwiseAbs().maxCoeff(), 1e-12 * ref);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (*m + m->transpose()));
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-12 * ref);
  }
}

TEST(FlowStabilization, CheckerboardPeriodic) {
  const double d = 0.01;
  const Scene s = make_scene(2, {8, 8, 1}, d, 3.0, {true, true, false});
  const Index np = s.points.size();
  std::vector<double> p(np);
  for (Index i = 0; i < np; ++i) {
    p[i] = ((s.points.lattice[i * 2] + s.points.lattice[i * 2 + 1]) % 2 == 0) ? 1.0e3 : -1.0e3;
  }
  const Flow with = make_flow(s, {material(SaturatedRetention{}, 1e-12, 1.0)});
  const Flow without = make_flow(s, {material(SaturatedRetention{}, 1e-12, 0.0)});
  std::vector<double> grad(np * 2), d0(np), d1(np);
  with.potential_gradient(p, grad);
  without.divergence(p, d0);
  with.divergence(p, d1);
  EXPECT_LT(max_abs(grad), 1e-9);
  EXPECT_LT(max_abs(d0), 1e-12 * max_abs(d1));
  double energy = 0.0;
  for (Index i = 0; i < np; ++i) energy += p[i] * d1[i];
  EXPECT_GT(energy, 0.0);
}

// ---------------------------------------------------------------------------------------
// (5) Flow tangent against central differences of the residual.

struct TangentCase {
  int dim;
  int model;  // 0 saturated, 1 van Genuchten away from saturation, 2 near saturation,
              // 3 Gardner, 4 two materials (van Genuchten + Gardner)
};

// Flow::tangent_product against the assembled tangent times v (two random v, a residual at
// another p between linearize and the products): max |K v - A v| / max sum |A_rc v_c|.
double flow_product_error(const Flow& flow, const std::vector<double>& p, const FlowStep& step,
                          const CsrMatrix& a) {
  const Index n = static_cast<Index>(p.size());
  flow.linearize(p, step);
  std::vector<double> other(p), r(n), out(n);
  for (double& x : other) x *= 0.7;
  flow.residual(other, step, r);
  double err = 0.0;
  for (unsigned seed : {3u, 5u}) {
    const std::vector<double> v = random_vector(n, -1.0, 1.0, seed);
    flow.tangent_product(v, out);
    err = std::max(err, ppm::test::product_error(a, v, out));
  }
  return err;
}

double flow_tangent_error(const Flow& flow, std::vector<double> p, const FlowStep& step, double h) {
  CsrMatrix a = flow.tangent_pattern();
  flow.tangent(p, step, a);
  const double product_error = flow_product_error(flow, p, step, a);
  EXPECT_LT(product_error, 1e-13) << "tangent_product against the assembled tangent";
  const std::vector<double> kd = dense(a);
  const Index n = static_cast<Index>(p.size());
  std::vector<double> rp(n), rm(n);
  double err = 0.0;
  for (Index c = 0; c < n; ++c) {
    const double p0 = p[c];
    p[c] = p0 + h;
    flow.residual(p, step, rp);
    p[c] = p0 - h;
    flow.residual(p, step, rm);
    p[c] = p0;
    for (Index r = 0; r < n; ++r) {
      err = std::max(err, std::abs((rp[r] - rm[r]) / (2.0 * h) - kd[r * n + c]));
    }
  }
  return err / max_abs(kd);
}

class FlowTangent : public ::testing::TestWithParam<TangentCase> {};

TEST_P(FlowTangent, MatchesCentralDifferences) {
  const TangentCase tc = GetParam();
  const double d = 0.01;
  const Scene s = tc.dim == 2 ? make_scene(2, {8, 7, 1}, d, 3.0) : make_scene(3, {5, 5, 4}, d, 2.0);
  const Index np = s.points.size();
  std::vector<std::uint8_t> broken;
  damage(s, broken, 0.12, 23);
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const Gardner gd{.alpha = 8e-5, .residual_saturation = 0.1, .saturated_saturation = 0.95};
  std::vector<FlowMaterial> mats;
  std::vector<std::int32_t> mat_of;
  std::vector<double> p;
  double h = 1e-3;
  double dt = 1.0;
  switch (tc.model) {
    case 0:
      mats = {material(SaturatedRetention{}, 1e-12, 1.0, Influence::linear)};
      p = random_vector(np, 0.0, 2.0e5, 29);
      dt = 1e-2;
      break;
    case 1:
      mats = {material(vg, 1e-12, 1.0, Influence::gaussian)};
      p = random_vector(np, -8.0e4, -1.0e4, 29);
      break;
    case 2: {
      // 1 - S_e between 1e-6 and 1e-2, inside and outside the k_r cap; h well below
      // the smallest suction (~13 Pa).
      mats = {material(vg, 1e-12, 1.0)};
      const auto deficit = random_vector(np, -6.0, -2.0, 29);
      p.resize(np);
      const double mm = 1.0 - 1.0 / vg.n;
      for (Index i = 0; i < np; ++i) {
        const double u = std::expm1(-std::log1p(-std::pow(10.0, deficit[i])) / mm);
        p[i] = -vg.air_entry * std::pow(u, 1.0 / vg.n);
      }
      h = 1e-4;
      break;
    }
    case 3:
      mats = {material(gd, 2e-12, 0.5)};
      p = random_vector(np, -4.0e4, -1.0e3, 29);
      break;
    default:
      mats = {material(vg, 1e-12, 1.0), material(gd, 3e-12, 0.8)};
      mat_of.resize(np);
      for (Index i = 0; i < np; ++i) mat_of[i] = static_cast<std::int32_t>(i % 2);
      p = random_vector(np, -5.0e4, -2.0e3, 29);
      break;
  }
  const std::array<double, 3> g{0.0, tc.dim == 2 ? -9.81 : 0.0, tc.dim == 3 ? -9.81 : 0.0};
  Flow flow = make_flow(s, mats, g, mat_of);
  EXPECT_EQ(flow.update_bonds(broken).size(), 1u);
  std::vector<double> pn(np);
  for (Index i = 0; i < np; ++i) pn[i] = p[i] * 0.9;
  const std::vector<double> eps_n = random_vector(np, -1e-3, 1e-3, 31);
  const std::vector<double> vdot = random_vector(np, -1e-3, 1e-3, 37);
  const std::vector<double> src = random_vector(np, -1e-4, 1e-4, 41);
  const FlowStep step{dt, pn, eps_n, vdot, src};
  const double e1 = flow_tangent_error(flow, p, step, h);
  EXPECT_LT(e1, 1e-6);
  RecordProperty("tangent_error", sci(e1));
  // Rigid skeleton, no sources.
  EXPECT_LT(flow_tangent_error(flow, p, FlowStep{dt, pn, {}, {}, {}}, h), 1e-6);
  // With the fixed-stress correction of the flow stage (beta3 = 0.7).
  const std::vector<double> comp = random_vector(np, 1e-9, 1e-7, 43);
  std::vector<double> pref(np);
  for (Index i = 0; i < np; ++i) pref[i] = p[i] * 1.1;
  FlowStep fixed_stress = step;
  fixed_stress.drained_compliance = comp;
  fixed_stress.pressure_reference = pref;
  fixed_stress.beta3 = 0.7;
  const double e2 = flow_tangent_error(flow, p, fixed_stress, h);
  EXPECT_LT(e2, 1e-6);
  // The paper's storage form (physics.storage: paper): C(p) (p - p_n), its tangent through
  // d^2 S/dp^2.
  Flow paper = make_flow(s, mats, g, mat_of, 1, true);
  paper.update_bonds(broken);
  EXPECT_LT(flow_tangent_error(paper, p, step, h), 1e-6);
  EXPECT_LT(flow_tangent_error(paper, p, fixed_stress, h), 1e-6);
  std::vector<double> rc(np), rp(np);
  flow.residual(p, step, rc);
  paper.residual(p, step, rp);
  EXPECT_NE(rc, rp);  // a different storage
}

INSTANTIATE_TEST_SUITE_P(Models, FlowTangent,
                         ::testing::Values(TangentCase{2, 0}, TangentCase{2, 1}, TangentCase{2, 2},
                                           TangentCase{2, 3}, TangentCase{2, 4}, TangentCase{3, 1},
                                           TangentCase{3, 3}));

// The paper's stabilization scale (physics.stabilization: paper, (13) as printed: G K_p /
// omega0, K_p = 6 rho_w (k/mu) / (pi delta^4), no k_r). Saturated (k_r = 1) it is the
// dimensionless form with G_s = G / (pi delta^2) in 2D and 3 G / (4 pi delta^2) in 3D
// (material::StabilizationForm), bond by bond; unsaturated it does not scale with k_r, and
// its tangent (no dk_r term) matches central differences.
TEST(FlowStabilization, PaperFormIsTheDimensionlessFormWithAScaledG) {
  const double d = 0.01;
  for (const int dim : {2, 3}) {
    const Scene s = dim == 2 ? make_scene(2, {8, 7, 1}, d, 3.0) : make_scene(3, {5, 5, 4}, d, 2.0);
    const Index np = s.points.size();
    std::vector<std::uint8_t> broken;
    damage(s, broken, 0.12, 23);
    const double g_paper = 3.0e-4;  // [m^2]
    const double pi = std::numbers::pi;
    const double g_s = dim == 2 ? g_paper / (pi * s.delta * s.delta)
                                : 3.0 * g_paper / (4.0 * pi * s.delta * s.delta);
    auto build = [&](RetentionModel r, double gs, ppm::material::StabilizationForm form) {
      FlowOptions o;
      o.horizon = s.delta;
      o.family = s.family_options;
      o.stabilization = form;
      Flow f(s.points, s.family, {material(r, 1e-12, gs)}, std::vector<std::int32_t>(np, 0), o);
      f.update_bonds(broken);
      return f;
    };
    using ppm::material::StabilizationForm;
    const std::vector<double> pn = random_vector(np, 0.0, 1.0e5, 7);
    const FlowStep step{1e-2, pn, {}, {}, {}};
    {
      const Flow paper = build(SaturatedRetention{}, g_paper, StabilizationForm::paper);
      const Flow dimless = build(SaturatedRetention{}, g_s, StabilizationForm::dimensionless);
      const Flow unit = build(SaturatedRetention{}, 1.0, StabilizationForm::dimensionless);
      const std::vector<double> p = random_vector(np, 0.0, 2.0e5, 29);
      std::vector<double> ra(np), rb(np), rc(np);
      paper.residual(p, step, ra);
      dimless.residual(p, step, rb);
      unit.residual(p, step, rc);
      double diff = 0.0, other = 0.0;
      for (Index i = 0; i < np; ++i) {
        diff = std::max(diff, std::abs(ra[i] - rb[i]));
        other = std::max(other, std::abs(ra[i] - rc[i]));
      }
      EXPECT_LT(diff, 1e-12 * max_abs(rb)) << "dim " << dim;
      EXPECT_GT(other, 1e-3 * max_abs(rb)) << "dim " << dim;  // G matters
    }
    const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
    const Flow paper = build(vg, g_paper, StabilizationForm::paper);
    const Flow dimless = build(vg, g_s, StabilizationForm::dimensionless);
    const std::vector<double> p = random_vector(np, -8.0e4, -1.0e4, 29);
    std::vector<double> pu(np);
    for (Index i = 0; i < np; ++i) pu[i] = 0.9 * p[i];
    const FlowStep us{1.0, pu, {}, {}, {}};
    const double e = flow_tangent_error(paper, p, us, 1e-3);
    EXPECT_LT(e, 1e-6) << "dim " << dim;
    std::vector<double> ra(np), rb(np);
    paper.residual(p, us, ra);
    dimless.residual(p, us, rb);
    double diff = 0.0;
    for (Index i = 0; i < np; ++i) diff = std::max(diff, std::abs(ra[i] - rb[i]));
    EXPECT_GT(diff, 1e-3 * max_abs(rb)) << "dim " << dim;  // k_r < 1 is not in the paper's form
    RecordProperty("paper_tangent_error_" + std::to_string(dim), sci(e));
  }
}

// ---------------------------------------------------------------------------------------
// (6) One undrained step (oracles.md): p~ - p_n = -S_n d eps / [phi_n (C_n + S_n/K_w)] for
// beta3 = 1 and 1/2, from rest and with consistent undrained rates.

TEST(FlowUndrained, PredictorMatchesOracle) {
  const double d = 0.01;
  const Scene s = make_scene(2, {8, 8, 1}, d, 3.0, {true, true, false});
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const Gardner gd{.alpha = 5e-5};
  struct Case {
    RetentionModel retention;
    double pn;
  };
  for (const Case& c : {Case{SaturatedRetention{}, 1.0e5}, Case{vg, -3.0e4}, Case{gd, -1.0e4}}) {
    const Flow flow = make_flow(s, {material(c.retention)});
    const double eps_n = -2e-3, deps = -1e-4;
    const auto rs = ppm::material::evaluate(c.retention, c.pn);
    const double phi = ppm::physics::porosity(0.3, eps_n);
    const double storage = phi * (rs.d_saturation + rs.saturation / 2.2e9);
    const double oracle = -rs.saturation * deps / storage;
    for (const double beta3 : {1.0, 0.5}) {
      for (const bool rates : {false, true}) {
        const double vdn = rates ? 3e-4 : 0.0;
        const double pdn = -rs.saturation * vdn / storage;  // the undrained rate of step n
        const std::vector<double> pn(np, c.pn), epsn(np, eps_n), de(np, deps);
        const std::vector<double> vn(np, vdn), pd(np, pdn);
        const UndrainedStep step{.dt = 0.1,
                                 .beta3 = beta3,
                                 .pressure_n = pn,
                                 .pressure_rate_n = pd,
                                 .volumetric_strain_n = epsn,
                                 .volumetric_rate_n = vn,
                                 .source_n = {}};
        std::vector<double> pt(np), slope(np);
        flow.predictor(step, de, pt, slope);
        for (Index i = 0; i < np; ++i) {
          EXPECT_NEAR((pt[i] - c.pn) / oracle, 1.0, 1e-10) << "beta3 " << beta3;
          EXPECT_NEAR(slope[i] * deps / oracle, 1.0, 1e-12);
        }
      }
    }
  }
}

// physics.volume_rate: paper — the Newmark velocity (64) as the volume-coupling rate of
// (71): from rest the undrained step sees 2 beta2 beta3 / beta1 times the oracle (design
// §6.4), and with consistent Newmark rates of step n the predictor is the affine function
// of d eps_v that (64) and (73) give.
TEST(FlowUndrained, NewmarkVolumeRateScalesTheFirstStep) {
  const double d = 0.01;
  const Scene s = make_scene(2, {8, 8, 1}, d, 3.0, {true, true, false});
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  for (const RetentionModel& r : {RetentionModel{SaturatedRetention{}}, RetentionModel{vg}}) {
    const double pn0 = std::holds_alternative<SaturatedRetention>(r) ? 1.0e5 : -3.0e4;
    const Flow flow = make_flow(s, {material(r)});
    const double eps_n = -2e-3, deps = -1e-4, dt = 0.1;
    const auto rs = ppm::material::evaluate(r, pn0);
    const double storage =
        ppm::physics::porosity(0.3, eps_n) * (rs.d_saturation + rs.saturation / 2.2e9);
    const double oracle = -rs.saturation * deps / storage;
    struct Betas {
      double b1, b2, b3;
    };
    for (const Betas b : {Betas{0.6, 0.6, 1.0}, Betas{0.7, 0.55, 0.5}, Betas{0.5, 0.5, 1.0}}) {
      for (const bool rates : {false, true}) {
        const double vdn = rates ? 3e-4 : 0.0, van = rates ? -2e-3 : 0.0;
        const double pdn = rates ? 40.0 : 0.0;
        const std::vector<double> pn(np, pn0), epsn(np, eps_n), de(np, deps);
        const std::vector<double> vn(np, vdn), va(np, van), pd(np, pdn);
        UndrainedStep step{.dt = dt,
                           .beta3 = b.b3,
                           .pressure_n = pn,
                           .pressure_rate_n = pd,
                           .volumetric_strain_n = epsn,
                           .volumetric_rate_n = vn,
                           .source_n = {}};
        step.newmark_volume_rate = true;
        step.beta1 = b.b1;
        step.beta2 = b.b2;
        step.volumetric_acceleration_n = va;
        std::vector<double> pt(np), slope(np);
        flow.predictor(step, de, pt, slope);
        // (73) with (71): p~ - p_n = beta3 dt pdot~ + (1 - beta3) dt pdot_n, pdot~ = -S vdot /
        // storage, vdot the Newmark velocity of d eps_v.
        const double vdot = ppm::physics::newmark_rate(deps, dt, b.b1, b.b2, vdn, van);
        const double expected =
            -b.b3 * dt * rs.saturation * vdot / storage + (1.0 - b.b3) * dt * pdn;
        for (Index i = 0; i < np; ++i) {
          EXPECT_NEAR((pt[i] - pn0) / expected, 1.0, 1e-10) << b.b1 << " " << b.b2 << " " << b.b3;
          if (!rates) {
            EXPECT_NEAR((pt[i] - pn0) / oracle, 2.0 * b.b2 * b.b3 / b.b1, 1e-10);
          }
        }
      }
    }
  }
  // The Newmark rule itself: a quadratic x(t) = x0 + v0 t + a0 t^2 / 2 with beta1 = 1/2,
  // beta2 = 1/2 (the trapezoidal rule) is reproduced exactly.
  const double v0 = 0.3, a0 = -1.5, dt = 0.2;
  const double dx = v0 * dt + 0.5 * a0 * dt * dt;
  EXPECT_NEAR(ppm::physics::newmark_rate(dx, dt, 0.5, 0.5, v0, a0), v0 + a0 * dt, 1e-14);
  EXPECT_NEAR(ppm::physics::newmark_acceleration(dx, dt, 0.5, v0, a0), a0, 1e-12);
}

// The same through the mechanics: an affinely compressed open block, d eps_v = tr F - dim
// from deformation_gradient() at full-family points.
TEST(FlowUndrained, AffineCompressionThroughMechanics) {
  const double d = 0.01;
  const Scene s = make_scene(2, {12, 11, 1}, d, 3.0);
  const Index np = s.points.size();
  ppm::material::CorrespondenceElastic ce;
  ce.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  const ppm::physics::Mechanics mech(s.points, s.family, {{ce, {}}},
                                     std::vector<std::int32_t>(np, 0), mo);
  const double e = -5e-5;  // u = e x: d eps_v = 2 e
  std::vector<double> u(np * 2), f(np * 4), deps(np);
  for (Index i = 0; i < np * 2; ++i) u[i] = e * s.points.x[i];
  mech.deformation_gradient(u, f);
  for (Index i = 0; i < np; ++i) deps[i] = f[i * 4] + f[i * 4 + 3] - 2.0;
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3};
  const Flow flow = make_flow(s, {material(vg)});
  const double pn0 = -2.5e4;
  const std::vector<double> pn(np, pn0);
  const auto rs = vg.evaluate(pn0);
  const double oracle =
      -rs.saturation * 2.0 * e / (0.3 * (rs.d_saturation + rs.saturation / 2.2e9));
  for (const double beta3 : {1.0, 0.5}) {
    std::vector<double> pt(np), slope(np);
    flow.predictor(UndrainedStep{.dt = 1.0, .beta3 = beta3, .pressure_n = pn}, deps, pt, slope);
    int checked = 0;
    for (Index i = 0; i < np; ++i) {
      if (!full_family(s, i)) continue;
      ++checked;
      EXPECT_NEAR((pt[i] - pn0) / oracle, 1.0, 1e-10);
    }
    EXPECT_GT(checked, 0);
  }
}

// Stress-controlled step (oracles.md, compression positive): the mean total stress of the
// mechanics at an interior point, sigma' - S p~, with the predictor's d(S p~)/d eps_v,
// B = dp/dq = S / [S^2 + S p C + phi kappa (C + S/K_w)], kappa the in-plane bulk modulus
// (K + G/3 in 2D plane strain, K in 3D); saturated B = 1/(1 + phi kappa/K_w).
void check_skempton(int dim) {
  const double d = 0.01;
  const Scene s = dim == 2 ? make_scene(2, {11, 11, 1}, d, 3.0) : make_scene(3, {7, 7, 7}, d, 2.0);
  const Index np = s.points.size();
  ppm::material::CorrespondenceElastic ce;
  ce.moduli = {.bulk = 2.0e8, .shear = 1.2e8};
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  const ppm::physics::Mechanics mech(s.points, s.family, {{ce, {}}},
                                     std::vector<std::int32_t>(np, 0), mo);
  Index c = -1;
  for (Index i = 0; i < np && c < 0; ++i) {
    if (full_family(s, i)) c = i;
  }
  ASSERT_GE(c, 0);
  // Effective mean stress per unit eps_v from the operator (isotropic strain, u = e x/dim).
  const double e = 1e-3;  // linear law: exact at any strain; large enough for round-off
  std::vector<double> u(np * dim), stress(np * dim * dim);
  for (Index i = 0; i < np * dim; ++i) u[i] = e / dim * s.points.x[i];
  mech.stress(u, stress);
  double mean = 0.0;
  for (int a = 0; a < dim; ++a) mean += stress[c * dim * dim + a * (dim + 1)] / dim;
  const double kappa = mean / e;
  const double kappa_exact = dim == 2 ? 2.0e8 + 1.2e8 / 3.0 : 2.0e8;
  EXPECT_NEAR(kappa / kappa_exact, 1.0, 1e-10);
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  struct Case {
    RetentionModel retention;
    double pn;
  };
  for (const Case& cs :
       {Case{SaturatedRetention{}, 0.0}, Case{SaturatedRetention{}, 2.0e5}, Case{vg, -3.0e4}}) {
    const Flow flow = make_flow(s, {material(cs.retention)});
    const std::vector<double> pn(np, cs.pn);
    std::vector<double> base(np), slope(np), sp(np), dsp(np);
    flow.undrained_coefficients(UndrainedStep{.dt = 1.0, .beta3 = 1.0, .pressure_n = pn}, base,
                                slope);
    flow.saturation_pressure(base, slope, sp, dsp);
    // Total mean stress increment (tension positive) = (kappa - dsp) d eps = -dq.
    const double dq = 1.0e3;
    const double deps = -dq / (kappa - dsp[c]);
    const double b = slope[c] * deps / dq;
    const auto rs = ppm::material::evaluate(cs.retention, cs.pn);
    const double sr = rs.saturation, cc = rs.d_saturation;
    const double oracle = sr / (sr * sr + sr * cs.pn * cc + 0.3 * kappa_exact * (cc + sr / 2.2e9));
    EXPECT_NEAR(b / oracle, 1.0, 1e-7);
    if (ppm::material::is_saturated(cs.retention)) {
      EXPECT_NEAR(b * (1.0 + 0.3 * kappa_exact / 2.2e9), 1.0, 1e-7);
    }
  }
}

TEST(FlowUndrained, SkemptonB2D) {
  check_skempton(2);
}
TEST(FlowUndrained, SkemptonB3D) {
  check_skempton(3);
}

// ---------------------------------------------------------------------------------------
// (7) Undrained coupling in the mechanics tangent: f_int(u) with S p~(eps_v(u)) recomputed
// in a closure, against tangent(u, {S p~, d(S p~)/d eps_v}).

struct CouplingCase {
  int dim;
  int model;  // 0 small-strain correspondence, 1 neo-Hookean, 2 ordinary
  bool saturated;
  bool paper = false;  // MechanicsOptions::paper_water_force (the paper's (46), (49))
};

class FlowCoupling : public ::testing::TestWithParam<CouplingCase> {};

TEST_P(FlowCoupling, MechanicsTangentMatchesCentralDifferences) {
  const CouplingCase tc = GetParam();
  const int dim = tc.dim;
  const double d = 0.01;
  const Scene s = dim == 2 ? make_scene(2, {7, 6, 1}, d, 3.0) : make_scene(3, {5, 5, 4}, d, 2.0);
  const Index np = s.points.size();
  std::vector<std::uint8_t> broken;
  const Index degenerate = damage(s, broken, 0.12, 43);
  const ppm::material::ElasticModuli mod{.bulk = 8.0e6, .shear = 3.0e6};
  ppm::material::MechanicalModel model;
  if (tc.model == 2) {
    model = ppm::material::OrdinaryElastic{mod, Influence::constant};
  } else {
    ppm::material::CorrespondenceElastic ce;
    ce.moduli = mod;
    ce.strain = tc.model == 1 ? ppm::material::StrainMeasure::neo_hookean
                              : ppm::material::StrainMeasure::small;
    ce.influence = Influence::linear;
    model = ce;
  }
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  mo.paper_water_force = tc.paper;
  ppm::physics::Mechanics mech(s.points, s.family, {{model, {}}}, std::vector<std::int32_t>(np, 0),
                               mo);
  const auto& deg = mech.update_bonds(broken);
  EXPECT_TRUE(std::find(deg.points.begin(), deg.points.end(), degenerate) != deg.points.end());
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  FlowMaterial fm = tc.saturated ? material(SaturatedRetention{}) : material(vg);
  if (tc.saturated) fm.bulk_modulus = 2.0e6;  // keep K_w/phi comparable to the skeleton
  Flow flow = make_flow(s, {fm}, {0.0, -9.81, 0.0});
  flow.update_bonds(broken);
  const std::vector<double> pn =
      tc.saturated ? random_vector(np, 0.0, 2.0e4, 47) : random_vector(np, -4.0e4, -5.0e3, 47);
  std::vector<double> base(np), slope(np);
  flow.undrained_coefficients(UndrainedStep{.dt = 1e-3, .beta3 = 0.7, .pressure_n = pn}, base,
                              slope);
  std::vector<double> fgrad(np * dim * dim), pt(np), sp(np), dsp(np);
  const std::vector<double> u0(np * dim, 0.0);
  std::vector<double> eps0(np);
  auto volumetric = [&](const std::vector<double>& u, std::vector<double>& eps) {
    mech.deformation_gradient(u, fgrad);
    for (Index i = 0; i < np; ++i) {
      double tr = 0.0;
      for (int a = 0; a < dim; ++a) tr += fgrad[i * dim * dim + a * (dim + 1)] - 1.0;
      eps[i] = tr;
    }
  };
  volumetric(u0, eps0);
  std::vector<double> eps(np);
  // The closure: u -> f_int(u) with S p~(d eps_v(u)).
  auto force = [&](const std::vector<double>& u, std::vector<double>& f) {
    volumetric(u, eps);
    for (Index i = 0; i < np; ++i) pt[i] = base[i] + slope[i] * (eps[i] - eps0[i]);
    flow.saturation_pressure(pt, slope, sp, dsp);
    mech.internal_force(u, ppm::physics::WaterLoad{sp, {}}, f);
  };
  std::vector<double> u = random_vector(np * dim, -0.02 * d, 0.02 * d, 53);
  volumetric(u, eps);
  for (Index i = 0; i < np; ++i) pt[i] = base[i] + slope[i] * (eps[i] - eps0[i]);
  flow.saturation_pressure(pt, slope, sp, dsp);
  const std::vector<double> sp_u = sp, dsp_u = dsp;
  CsrMatrix k = mech.tangent_pattern();
  mech.tangent(u, ppm::physics::WaterLoad{sp_u, dsp_u}, k);
  const std::vector<double> kd = dense(k);
  const Index n = np * dim;
  std::vector<double> fp(n), fmi(n);
  const double h = 1e-7 * d;
  double err = 0.0;
  for (Index c = 0; c < n; ++c) {
    const double v = u[c];
    u[c] = v + h;
    force(u, fp);
    u[c] = v - h;
    force(u, fmi);
    u[c] = v;
    for (Index r = 0; r < n; ++r)
      err = std::max(err, std::abs((fp[r] - fmi[r]) / (2.0 * h) - kd[r * n + c]));
  }
  EXPECT_LT(err / max_abs(kd), 1e-6);
  RecordProperty("tangent_error", sci(err / max_abs(kd)));
  // Without the slope the tangent misses the coupling (the test has teeth).
  CsrMatrix k0 = mech.tangent_pattern();
  mech.tangent(u, ppm::physics::WaterLoad{sp_u, {}}, k0);
  const std::vector<double> kd0 = dense(k0);
  double diff = 0.0;
  for (std::size_t x = 0; x < kd.size(); ++x) diff = std::max(diff, std::abs(kd[x] - kd0[x]));
  EXPECT_GT(diff, 1e-3 * max_abs(kd));
}

INSTANTIATE_TEST_SUITE_P(Models, FlowCoupling,
                         ::testing::Values(CouplingCase{2, 0, false}, CouplingCase{2, 0, true},
                                           CouplingCase{2, 1, false}, CouplingCase{2, 2, false},
                                           CouplingCase{3, 0, false}, CouplingCase{3, 1, true},
                                           CouplingCase{2, 0, false, true},
                                           CouplingCase{2, 2, false, true},
                                           CouplingCase{3, 0, true, true}));

// ---------------------------------------------------------------------------------------
// (8) Flow-only diffusion on a rigid column against the Terzaghi-form series
// (oracles.md) with c = (k/mu) / S_storage, S_storage = phi/K_w: periodic in x (7 points),
// points at cell centres z = (k + 1/2) d, k < nz (impermeable base face at z = 0), p = 0
// on a layer of 3 rows (thickness delta) above them. The drained surface is the first
// constrained row, z = h = (nz + 1/2) d (a Dirichlet value sits at its point, as in a
// cell-centred scheme). Backward Euler, UMFPACK, Newton.

/// Newton solve of one flow stage with Dirichlet rows; the factorization is refreshed
/// when `refactor` (always at the first call). Converged when max|R| <= rtol max|R_0| or
/// the update max|dp| <= ptol. Returns the iterations, -1 without convergence.
struct FlowSolver {
  const Flow& flow;
  std::vector<std::uint8_t> fixed;
  CsrMatrix a;
  std::unique_ptr<ppm::linalg::LinearSolver> solver;
  bool factored = false;

  FlowSolver(const Flow& f, std::vector<std::uint8_t> mask)
      : flow(f), fixed(std::move(mask)), a(f.tangent_pattern()) {
    ppm::linalg::LinearSolverOptions lo;
    lo.kind = ppm::linalg::LinearSolverKind::umfpack;
    solver = ppm::linalg::make_linear_solver(lo);
    solver->analyze(a);
  }

  int solve(std::vector<double>& p, const FlowStep& step, bool refactor, double rtol, double ptol) {
    const Index n = static_cast<Index>(p.size());
    std::vector<double> r(n), dp(n);
    double r0 = -1.0;
    for (int it = 0; it < 30; ++it) {
      flow.residual(p, step, r);
      double norm = 0.0;
      for (Index i = 0; i < n; ++i) {
        if (fixed[i]) r[i] = 0.0;
        norm = std::max(norm, std::abs(r[i]));
      }
      if (r0 < 0.0) r0 = norm;
      if (norm <= rtol * r0 || norm == 0.0) return it;
      if (refactor || !factored) {
        flow.tangent(p, step, a);
        ppm::linalg::apply_dirichlet(a, fixed, 1.0);
        solver->factorize(a);
        factored = true;
      }
      solver->solve(r, dp);
      double step_max = 0.0;
      for (Index i = 0; i < n; ++i) {
        p[i] -= dp[i];
        step_max = std::max(step_max, std::abs(dp[i]));
      }
      if (step_max <= ptol) return it + 1;
    }
    return -1;
  }
};

double series(double z, double t, double h, double c, double p0) {
  double sum = 0.0;
  for (int k = 1; k < 400; ++k) {
    const double a = (2.0 * k - 1.0) * std::numbers::pi / (2.0 * h);
    sum +=
        ((k % 2 == 1) ? 1.0 : -1.0) / (2.0 * k - 1.0) * std::cos(a * z) * std::exp(-a * a * c * t);
  }
  return 4.0 * p0 / std::numbers::pi * sum;
}

/// Max-norm errors relative to p0 at T_v = 0.05, 0.2, 0.5 for a column of nz rows.
std::array<double, 3> column_errors(int nz) {
  const double d = 0.01, m = 3.0;
  const int layer = 3;
  const Scene s =
      make_scene(2, {7, nz + layer, 1}, d, m, {true, false, false}, {0.0, 0.5 * d, 0.0});
  const Index np = s.points.size();
  const double h = (nz + 0.5) * d;
  const double k = 1e-12, mu = 1e-3, phi = 0.3, kw = 2.2e9;
  const double c = (k / mu) / (phi / kw);
  const Flow flow = make_flow(s, {material(SaturatedRetention{}, k, 1.0)});
  std::vector<std::uint8_t> fixed(np, 0);
  const double p0 = 1.0e5;
  std::vector<double> p(np, p0);
  for (Index i = 0; i < np; ++i) {
    if (s.points.x[i * 2 + 1] > nz * d) {
      fixed[i] = 1;
      p[i] = 0.0;
    }
  }
  FlowSolver solver(flow, fixed);
  const double tc = h * h / c;
  const double dt = 5e-4 * tc;
  double t = 0.0;
  std::vector<double> pn = p;
  std::array<double, 3> out{};
  int k_out = 0;
  for (const double tv : {0.05, 0.2, 0.5}) {
    while (t < tv * tc - 1e-9 * tc) {
      pn = p;
      // Linear problem: one factorization serves every step.
      const int its = solver.solve(p, FlowStep{dt, pn, {}, {}, {}}, false, 1e-10, 1e-9 * p0);
      EXPECT_GE(its, 0);
      t += dt;
    }
    double err = 0.0;
    for (Index i = 0; i < np; ++i) {
      if (fixed[i]) continue;
      err = std::max(err, std::abs(p[i] - series(s.points.x[i * 2 + 1], t, h, c, p0)) / p0);
    }
    out[k_out++] = err;
  }
  return out;
}

TEST(FlowColumn, DiffusionMatchesSeries) {
  const std::array<double, 3> fine = column_errors(60);    // h = 20 delta: 0.55 %, 0.26 %, 0.13 %
  const std::array<double, 3> coarse = column_errors(30);  // about twice that
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(fine[k], 0.02) << "T_v index " << k;
    EXPECT_GT(coarse[k], 1.5 * fine[k]) << "T_v index " << k;  // converges under refinement
    RecordProperty("max_error_" + std::to_string(k), sci(fine[k]));
  }
}

// ---------------------------------------------------------------------------------------
// (9) Flow similarity: lengths x lambda, times x lambda^2 leave p unchanged (unsaturated,
// stabilized, Dirichlet layer, no gravity).

std::vector<double> similarity_run(double lambda) {
  const double d = 0.01 * lambda;
  const Scene s = make_scene(2, {10, 9, 1}, d, 3.0);
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const Flow flow = make_flow(s, {material(vg, 1e-12, 1.0)});
  std::vector<std::uint8_t> fixed(np, 0);
  std::vector<double> p(np, -4.0e4);
  for (Index i = 0; i < np; ++i) {
    if (s.points.lattice[i * 2] < 3) {
      fixed[i] = 1;
      p[i] = -5.0e3;
    }
  }
  FlowSolver solver(flow, fixed);
  const double dt = 0.02 * lambda * lambda;
  for (int step = 0; step < 4; ++step) {
    const std::vector<double> pn = p;
    EXPECT_GT(solver.solve(p, FlowStep{dt, pn, {}, {}, {}}, true, 1e-14, 1e-13 * 4.0e4), 0);
  }
  return p;
}

TEST(FlowSimilarity, LengthsAndTimesScale) {
  const std::vector<double> p1 = similarity_run(1.0);
  double moved = 0.0;
  for (double v : p1) moved = std::max(moved, std::abs(v + 4.0e4));
  EXPECT_GT(moved, 1.0e3);  // the front moved
  for (const double lambda : {4.0, 0.125}) {
    const std::vector<double> pl = similarity_run(lambda);
    double err = 0.0;
    for (std::size_t i = 0; i < p1.size(); ++i) err = std::max(err, std::abs(pl[i] - p1[i]));
    EXPECT_LT(err, 1e-10 * max_abs(p1)) << "lambda " << lambda;
    RecordProperty("relative_difference_" + std::to_string(lambda), sci(err / max_abs(p1)));
  }
}

// ---------------------------------------------------------------------------------------
// (10) Deterministic across thread counts.

TEST(FlowThreads, DeterministicAcrossThreadCounts) {
  const Scene s = make_scene(2, {12, 10, 1}, 0.01, 3.0);
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3};
  const Flow f1 = make_flow(s, {material(vg)}, {0.0, -9.81, 0.0}, {}, 1);
  const Flow f2 = make_flow(s, {material(vg)}, {0.0, -9.81, 0.0}, {}, 2);
  const std::vector<double> p = random_vector(np, -5e4, 0.0, 59), pn(np, -2e4);
  const FlowStep step{0.3, pn, {}, {}, {}};
  std::vector<double> r1(np), r2(np);
  f1.residual(p, step, r1);
  f2.residual(p, step, r2);
  EXPECT_EQ(r1, r2);
  CsrMatrix a1 = f1.tangent_pattern(), a2 = f2.tangent_pattern();
  f1.tangent(p, step, a1);
  f2.tangent(p, step, a2);
  EXPECT_EQ(a1.val, a2.val);
}

}  // namespace
