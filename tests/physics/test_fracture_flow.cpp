// Fracture flow (paper (50)-(62), (85), (94), (100)-(102); design §6.2, §6.3): phi_cr(m)
// and h_b of a straight lattice crack, fracture-point detection, the coupled bulk +
// fracture tangent against central differences (and its product against the tangent; leak-off in
// both directions, gravity, unsaturated, new fracture points), pairwise cancellation and the water
// balance, the cubic law of a pre-cut crack with a prescribed opening along a lattice axis and at
// 30 degrees, the fracture water force in the mechanics kernel, and no water force at hanging
// points (unbroken bonds not spanning every direction).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "discretization/crack.hpp"
#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "material/elastic.hpp"
#include "material/retention.hpp"
#include "physics/flow.hpp"
#include "physics/fracture_flow.hpp"
#include "physics/mechanics.hpp"
#include "product_error.hpp"

namespace {

using ppm::Index;
using ppm::discretization::Family;
using ppm::discretization::FamilyOptions;
using ppm::discretization::Points;
using ppm::linalg::CsrMatrix;
using ppm::material::Influence;
using ppm::material::RetentionModel;
using ppm::material::SaturatedRetention;
using ppm::material::VanGenuchten;
using ppm::physics::Flow;
using ppm::physics::FlowMaterial;
using ppm::physics::FlowOptions;
using ppm::physics::FlowStep;
using ppm::physics::FractureFlow;
using ppm::physics::FractureFlowOptions;
using ppm::physics::FractureStep;

struct Scene {
  Points points;
  FamilyOptions family_options;
  Family family;
  double delta = 0.0;
};

Scene make_scene(int dim, std::array<int, 3> n, double d, double m) {
  Scene s;
  Points& p = s.points;
  p.dim = dim;
  p.spacing = d;
  const int nz = dim == 3 ? n[2] : 1;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const std::int64_t idx[3] = {i, j, k};
        for (int a = 0; a < dim; ++a) {
          p.lattice.push_back(idx[a]);
          p.x.push_back(d * static_cast<double>(idx[a]));
        }
        p.volume.push_back(std::pow(d, dim));
        p.region.push_back(0);
      }
  s.family_options.horizon_ratio = m;
  s.family = ppm::discretization::build_families(p, s.family_options);
  s.delta = m * d;
  return s;
}

/// Cuts the bonds crossing a straight 2D line through c with direction t (long enough to
/// leave the domain), or the plane z = z0 in 3D.
void cut_line(Scene& s, std::array<double, 2> c, double angle, double half_length) {
  const double tx = std::cos(angle), ty = std::sin(angle);
  const auto crack = ppm::discretization::crack_from_polyline(
      "c", {{c[0] - half_length * tx, c[1] - half_length * ty, 0.0},
            {c[0] + half_length * tx, c[1] + half_length * ty, 0.0}});
  ppm::discretization::cut_bonds(s.points, s.family_options, {crack}, s.family);
}

void cut_plane(Scene& s, double z0, double ext) {
  const auto crack = ppm::discretization::crack_from_polygon(
      "c", {{-ext, -ext, z0}, {ext, -ext, z0}, {ext, ext, z0}, {-ext, ext, z0}});
  ppm::discretization::cut_bonds(s.points, s.family_options, {crack}, s.family);
}

/// The cracked block of the kernel tests: 10 x 8 points at m = 3 cut through by the line
/// y = 3.5 d (2D), or 5 x 5 x 6 at m = 2 cut by the plane z = 2.5 d (3D).
Scene cracked_block(int dim, double d) {
  Scene s = dim == 2 ? make_scene(2, {10, 8, 1}, d, 3.0) : make_scene(3, {5, 5, 6}, d, 2.0);
  if (dim == 2) {
    cut_line(s, {4.5 * d, 3.5 * d}, 0.0, 20.0 * d);
  } else {
    cut_plane(s, 2.5 * d, 1.0);
  }
  return s;
}

FlowMaterial material(RetentionModel retention, double permeability) {
  FlowMaterial m;
  m.permeability = permeability;
  m.porosity = 0.3;
  m.retention = retention;
  return m;
}

Flow make_flow(const Scene& s, const FlowMaterial& m, std::array<double, 3> g = {}) {
  FlowOptions o;
  o.horizon = s.delta;
  o.family = s.family_options;
  o.gravity = g;
  return Flow(s.points, s.family, {m}, std::vector<std::int32_t>(s.points.size(), 0), o);
}

FractureFlow make_fracture(const Scene& s, const FlowMaterial& m, std::array<double, 3> g = {},
                           FractureFlowOptions o = {}) {
  o.horizon = s.delta;
  o.family = s.family_options;
  o.gravity = g;
  return FractureFlow(s.points, s.family, {m}, std::vector<std::int32_t>(s.points.size(), 0), o);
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

std::vector<double> dense(const CsrMatrix& k) {
  std::vector<double> d(k.rows * k.rows, 0.0);
  for (Index r = 0; r < k.rows; ++r)
    for (Index p = k.row_ptr[r]; p < k.row_ptr[r + 1]; ++p) d[r * k.rows + k.col[p]] = k.val[p];
  return d;
}

/// max over r, c of |(f(u + h e_c) - f(u - h e_c))_r / 2h - K[r][c]| for the dense tangent
/// kd (nd x nd, row-major): `force(uu, f)` evaluates the internal force at uu, with every
/// load that moves with u re-evaluated there.
template <class Force>
double central_difference_error(std::vector<double> uu, double h, const std::vector<double>& kd,
                                Force&& force) {
  const Index nd = static_cast<Index>(uu.size());
  std::vector<double> fp(nd), fmn(nd);
  double err = 0.0;
  for (Index c = 0; c < nd; ++c) {
    const double v = uu[c];
    uu[c] = v + h;
    force(uu, fp);
    uu[c] = v - h;
    force(uu, fmn);
    uu[c] = v;
    for (Index r = 0; r < nd; ++r)
      err = std::max(err, std::abs((fp[r] - fmn[r]) / (2.0 * h) - kd[r * nd + c]));
  }
  return err;
}

/// Opening displacement: points on the positive side of the line through c with normal
/// nrm move by +a/2 nrm, the others by -a/2 nrm.
std::vector<double> opening(const Scene& s, std::array<double, 3> c, std::array<double, 3> nrm,
                            double a) {
  const int dim = s.points.dim;
  const Index np = s.points.size();
  std::vector<double> u(np * dim, 0.0);
  for (Index i = 0; i < np; ++i) {
    double side = 0.0;
    for (int k = 0; k < dim; ++k) side += (s.points.x[i * dim + k] - c[k]) * nrm[k];
    for (int k = 0; k < dim; ++k) u[i * dim + k] = (side > 0 ? 0.5 : -0.5) * a * nrm[k];
  }
  return u;
}

// ---------------------------------------------------------------------------------------
// (1) phi_cr(m) and the first/second-row damage of design §6.2; h_b = 2d at m = 3.

TEST(FractureSetUp, RowDamageAndThresholdMatchDesign) {
  using ppm::physics::default_damage_threshold;
  using ppm::physics::straight_crack_row_damage;
  EXPECT_NEAR(straight_crack_row_damage(2, 3.0).first_row, 0.39, 0.01);
  EXPECT_NEAR(straight_crack_row_damage(2, 4.0).first_row, 0.42, 0.01);
  EXPECT_NEAR(straight_crack_row_damage(3, 3.05).first_row, 0.385, 0.01);
  EXPECT_NEAR(straight_crack_row_damage(2, 3.0).second_row, 0.2, 0.02);
  EXPECT_GT(straight_crack_row_damage(2, 5.0).second_row, 0.3);
  const double two[] = {0.21, 0.30, 0.34, 0.38, 0.40};
  for (int m = 2; m <= 6; ++m) {
    const double v = default_damage_threshold(2, m);
    EXPECT_NEAR(v, two[m - 2], 0.01) << "2D m = " << m;
    RecordProperty("phi_cr_2d_m" + std::to_string(m), sci(v));
  }
  const double ms[] = {2.0, 3.05, 4.0}, three[] = {0.17, 0.28, 0.32};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(default_damage_threshold(3, ms[k]), three[k], 0.01) << "3D m = " << ms[k];
  }
  // m = 3 and 3.05 share the stencil (design §6.1).
  EXPECT_EQ(default_damage_threshold(2, 3.0), default_damage_threshold(2, 3.05));
  const double d = 0.01;
  EXPECT_DOUBLE_EQ(ppm::physics::straight_crack_band_thickness(2, 3.0, Influence::constant,
                                                               default_damage_threshold(2, 3.0), d),
                   2.0 * d);
  EXPECT_DOUBLE_EQ(ppm::physics::straight_crack_band_thickness(
                       3, 3.05, Influence::constant, default_damage_threshold(3, 3.05), d),
                   2.0 * d);
  // The paper's 0.5 leaves a clean crack without fracture points (band floor d).
  EXPECT_DOUBLE_EQ(ppm::physics::straight_crack_band_thickness(2, 3.0, Influence::constant, 0.5, d),
                   d);
}

// ---------------------------------------------------------------------------------------
// (2) No fracture point, no fracture unknown; the coupled system is the bulk one.

TEST(FractureSetUp, IntactSceneHasNoFractureUnknowns) {
  const Scene s = make_scene(2, {12, 10, 1}, 0.01, 3.0);
  const Index np = s.points.size();
  const FlowMaterial fm = material(SaturatedRetention{}, 1e-12);
  Flow flow = make_flow(s, fm);
  FractureFlow ff = make_fracture(s, fm);
  EXPECT_EQ(ff.num_fracture_points(), 0);
  EXPECT_EQ(ff.num_unknowns(), np);
  // Random damage below phi_cr everywhere: still none.
  std::vector<std::uint8_t> broken(s.family.num_bonds(), 0);
  std::mt19937 gen(3);
  for (Index b = 0; b < s.family.num_bonds(); ++b) {
    if (b < s.family.reverse[b] && gen() % 20 == 0) broken[b] = broken[s.family.reverse[b]] = 1;
  }
  flow.update_bonds(broken);
  EXPECT_TRUE(ff.update_bonds(broken).empty());
  EXPECT_EQ(ff.num_fracture_points(), 0);
  const std::vector<double> p = random_vector(np, 0.0, 1e5, 5), pn(np, 0.0);
  const FlowStep step{1.0, pn};
  std::vector<double> r1(np), r2(np);
  flow.residual(p, step, r1);
  ff.residual(flow, p, step, FractureStep{}, r2);
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(ff.tangent_pattern(flow).nnz(), flow.tangent_pattern().nnz());
}

// ---------------------------------------------------------------------------------------
// (3) A straight pre-cut crack between rows 5 and 6 makes exactly the two adjacent rows
// fracture points (away from the left and right edges).

TEST(FractureSetUp, StraightCrackBand) {
  const double d = 0.01;
  Scene s = make_scene(2, {24, 12, 1}, d, 3.0);
  cut_line(s, {11.5 * d, 5.5 * d}, 0.0, 40.0 * d);
  const FractureFlow ff = make_fracture(s, material(SaturatedRetention{}, 1e-12));
  EXPECT_NEAR(ff.damage_threshold(), 0.30, 0.01);
  EXPECT_DOUBLE_EQ(ff.band_thickness(), 2.0 * d);
  const auto& idx = ff.fracture_index();
  for (Index i = 0; i < s.points.size(); ++i) {
    const auto row = s.points.lattice[i * 2 + 1], col = s.points.lattice[i * 2];
    if (col < 3 || col > 20) continue;
    EXPECT_EQ(idx[i] >= 0, row == 5 || row == 6) << "row " << row << " col " << col;
  }
  // Gamma_force: broken bonds between fracture points; Gamma_flow includes intact ones.
  Index nflow = 0, nforce = 0;
  for (Index b = 0; b < s.family.num_bonds(); ++b) {
    nflow += ff.gamma_flow()[b];
    nforce += ff.gamma_force()[b];
    if (ff.gamma_force()[b]) {
      EXPECT_TRUE(ff.gamma_flow()[b] && s.family.precut[b]);
    }
  }
  EXPECT_GT(nforce, 0);
  EXPECT_GT(nflow, nforce);
}

// ---------------------------------------------------------------------------------------
// (4) Coupled tangent (87) against central differences: unsaturated van Genuchten bulk
// and fracture, gravity, leak-off in both directions, varied apertures, new points.

void check_tangent(int dim) {
  const double d = 0.01;
  Scene s = dim == 2 ? make_scene(2, {10, 8, 1}, d, 3.0) : make_scene(3, {5, 5, 6}, d, 2.0);
  if (dim == 2) {
    cut_line(s, {4.5 * d, 3.5 * d}, 0.3, 20.0 * d);
  } else {
    cut_plane(s, 2.5 * d, 1.0);
  }
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const FlowMaterial fm = material(vg, 1e-12);
  const std::array<double, 3> g{0.0, dim == 2 ? -9.81 : 0.0, dim == 3 ? -9.81 : 0.0};
  Flow flow = make_flow(s, fm, g);
  FractureFlow ff = make_fracture(s, fm, g);
  const Index pf = ff.num_fracture_points();
  ASSERT_GT(pf, 3);
  const Index nu = ff.num_unknowns();
  const std::vector<double> u = random_vector(np * dim, -2e-4 * d, 2e-4 * d, 7);
  std::vector<double> raw(pf), af(pf);
  ff.aperture(u, raw);
  const std::vector<double> scale = random_vector(pf, 0.005, 0.02, 9);
  for (Index f = 0; f < pf; ++f) af[f] = ff.flow_aperture(scale[f] * d);
  ff.set_aperture(af);
  std::vector<double> x(nu);
  const auto pw = random_vector(np, -8e4, -1e4, 11);
  const auto dp = random_vector(pf, -5e3, 5e3, 13);
  for (Index i = 0; i < np; ++i) x[i] = pw[i];
  int up_bulk = 0, up_frac = 0;
  for (Index f = 0; f < pf; ++f) {
    const Index i = ff.fracture_points()[f];
    x[np + f] = pw[i] + (std::abs(dp[f]) < 100.0 ? 500.0 : dp[f]);
    (x[np + f] > x[i] ? up_frac : up_bulk) += 1;
  }
  EXPECT_GT(up_bulk, 0);
  EXPECT_GT(up_frac, 0);
  std::vector<double> pn(np), pfn(pf), an(pf);
  for (Index i = 0; i < np; ++i) pn[i] = 0.9 * x[i];
  for (Index f = 0; f < pf; ++f) {
    pfn[f] = 0.95 * x[np + f];
    an[f] = 0.8 * af[f];
  }
  std::vector<std::uint8_t> created(pf, 0);
  for (Index f = 0; f < pf; f += 3) created[f] = 1;
  const auto eps_n = random_vector(np, -1e-3, 1e-3, 17);
  const auto vdot = random_vector(np, -1e-3, 1e-3, 19);
  const auto fsrc = random_vector(pf, -1e-4, 1e-4, 23);
  const FlowStep step{1.0, pn, eps_n, vdot};
  const FractureStep fstep{pfn, an, created, fsrc};
  CsrMatrix a = ff.tangent_pattern(flow);
  ASSERT_EQ(a.rows, nu);
  ff.tangent(flow, x, step, fstep, a);
  const auto ad = dense(a);
  {
    // The unassembled product (bulk rows by Flow::tangent_product) against a v, with a
    // residual at another x between linearize and the product.
    ff.linearize(flow, x, step, fstep);
    std::vector<double> other(x), r(nu), out(nu);
    for (double& y : other) y *= 0.8;
    ff.residual(flow, other, step, fstep, r);
    const auto v = random_vector(nu, -1.0, 1.0, 29);
    ff.tangent_product(flow, v, out);
    double frac = 0.0;  // the fracture rows' part of the product
    for (Index f = 0; f < pf; ++f) frac = std::max(frac, std::abs(out[np + f]));
    EXPECT_GT(frac, 0.0);
    EXPECT_LT(ppm::test::product_error(a, v, out), 1e-13)
        << "tangent_product against the assembled tangent";
    // couple() over the exact bulk tangent is the coupled tangent (the path of the 3D flow
    // preconditioner, which couples the conductance matrix instead).
    CsrMatrix bt = flow.tangent_pattern();
    flow.tangent(std::span<const double>(x).subspan(0, np), step, bt);
    CsrMatrix c = ff.coupled_pattern(flow, bt);
    ASSERT_EQ(c.nnz(), a.nnz());
    ff.couple(bt, c);
    EXPECT_EQ(c.col, a.col);
    double ce = 0.0, amax = 0.0;
    for (Index k = 0; k < a.nnz(); ++k) {
      ce = std::max(ce, std::abs(c.val[k] - a.val[k]));
      amax = std::max(amax, std::abs(a.val[k]));
    }
    EXPECT_LT(ce, 1e-14 * amax) << "couple() over the bulk tangent";
  }
  std::vector<double> rp(nu), rm(nu);
  const double h = 1e-3;
  std::vector<double> fd(nu * nu);
  for (Index c = 0; c < nu; ++c) {
    const double v = x[c];
    x[c] = v + h;
    ff.residual(flow, x, step, fstep, rp);
    x[c] = v - h;
    ff.residual(flow, x, step, fstep, rm);
    x[c] = v;
    for (Index r = 0; r < nu; ++r) fd[r * nu + c] = (rp[r] - rm[r]) / (2.0 * h);
  }
  double err = 0.0;
  for (Index r = 0; r < nu; ++r) {
    double rowmax = 0.0, e = 0.0;
    for (Index c = 0; c < nu; ++c) {
      rowmax = std::max(rowmax, std::abs(ad[r * nu + c]));
      e = std::max(e, std::abs(ad[r * nu + c] - fd[r * nu + c]));
    }
    ASSERT_GT(rowmax, 0.0) << "row " << r;
    err = std::max(err, e / rowmax);
  }
  EXPECT_LT(err, 1e-6) << "dim " << dim;
  ::testing::Test::RecordProperty("tangent_error_" + std::to_string(dim) + "d", sci(err));
  // The leak-off coupling is present (the test has teeth): bulk-fracture entries nonzero.
  const Index i0 = ff.fracture_points()[0];
  EXPECT_NE(ad[i0 * nu + np], 0.0);
  EXPECT_NE(ad[np * nu + i0], 0.0);
}

TEST(FractureTangent, MatchesCentralDifferences2D) {
  check_tangent(2);
}
TEST(FractureTangent, MatchesCentralDifferences3D) {
  check_tangent(3);
}

// ---------------------------------------------------------------------------------------
// (5) Pairwise bulk, fracture and leak-off terms cancel in the global sum; the storage is
// the exact difference of the water mass (bulk + fracture, creation transfer included).

TEST(FractureConservation, PairwiseCancellationAndWaterBalance) {
  const double d = 0.01;
  Scene s = make_scene(2, {16, 12, 1}, d, 3.0);
  cut_line(s, {7.5 * d, 5.5 * d}, 0.2, 30.0 * d);
  const Index np = s.points.size();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const FlowMaterial fm = material(vg, 1e-12);
  const std::array<double, 3> g{0.0, -9.81, 0.0};
  Flow flow = make_flow(s, fm, g);
  FractureFlow ff = make_fracture(s, fm, g);
  const Index pf = ff.num_fracture_points(), nu = ff.num_unknowns();
  ASSERT_GT(pf, 10);
  std::vector<double> af(pf);
  const auto sc = random_vector(pf, 0.005, 0.02, 3);
  for (Index f = 0; f < pf; ++f) af[f] = sc[f] * d;
  ff.set_aperture(af);
  std::vector<double> x(nu);
  const auto pw = random_vector(np, -6e4, -1e4, 5);
  const auto dp = random_vector(pf, -4e3, 4e3, 7);
  for (Index i = 0; i < np; ++i) x[i] = pw[i];
  for (Index f = 0; f < pf; ++f) x[np + f] = pw[ff.fracture_points()[f]] + dp[f];
  // Pairwise sums: bulk divergence, fracture divergence, leak-off.
  std::vector<double> divb(np), divf(pf), leak(pf);
  flow.divergence(std::span<const double>(x).subspan(0, np), divb);
  ff.fracture_divergence(std::span<const double>(x).subspan(np), divf);
  ff.leak_off(x, leak);
  double sb = 0, ab = 0, sf = 0, asf = 0, al = 0;
  for (Index i = 0; i < np; ++i) {
    sb += s.points.volume[i] * divb[i];
    ab += std::abs(s.points.volume[i] * divb[i]);
  }
  for (Index f = 0; f < pf; ++f) {
    sf += divf[f];
    asf += std::abs(divf[f]);
    al += std::abs(leak[f]);
  }
  ASSERT_GT(asf, 0.0);
  ASSERT_GT(al, 0.0);
  EXPECT_LE(std::abs(sb), 1e-12 * ab);
  EXPECT_LE(std::abs(sf), 1e-12 * asf);
  RecordProperty("fracture_divergence_sum_rel", sci(std::abs(sf) / asf));
  // Steady storage (p = p_n, a = a_n, no source, no creation): the global residual is the
  // sum of the pairwise terms and the +-leak-off, i.e. zero to round-off.
  const std::vector<double> pn(x.begin(), x.begin() + np), pfn(x.begin() + np, x.end());
  std::vector<double> r(nu);
  ff.residual(flow, x, FlowStep{1.0, pn}, FractureStep{pfn, af}, r);
  double tot = 0.0, mag = 0.0;
  for (const double v : r) {
    tot += v;
    mag += std::abs(v);
  }
  EXPECT_LE(std::abs(tot), 1e-12 * (mag + ab + asf + al));
  RecordProperty("global_sum_rel", sci(std::abs(tot) / (mag + ab + asf + al)));
  // Water balance: rho_w sum R = M(x) - M_n - dt rho_w sum sources, beta3 = 1 storage.
  std::vector<double> pn2(np), pfn2(pf), an(pf);
  for (Index i = 0; i < np; ++i) pn2[i] = x[i] * 1.05;
  for (Index f = 0; f < pf; ++f) {
    pfn2[f] = x[np + f] * 0.97;
    an[f] = af[f] * 0.9;
  }
  std::vector<std::uint8_t> created(pf, 0);
  for (Index f = 1; f < pf; f += 4) {
    created[f] = 1;
    an[f] = af[f];
    pfn2[f] = pn2[ff.fracture_points()[f]];
  }
  const double dt = 10.0;
  ff.residual(flow, x, FlowStep{dt, pn2}, FractureStep{pfn2, an, created}, r);
  double sum_r = 0.0;
  for (const double v : r) sum_r += v;
  const double m_new = ff.water_mass(flow, x, {});
  ff.set_aperture(an);
  // S_f(p_f,n, a_f,n) of the fracture retention in use (capillary by default).
  std::vector<double> sat_n(pf);
  ff.fracture_saturation(pfn2, sat_n);
  double m_old_frac = 0.0;
  for (Index f = 0; f < pf; ++f) {
    if (created[f]) continue;
    m_old_frac += 1000.0 * (an[f] / ff.band_thickness()) * sat_n[f] * (1.0 + pfn2[f] / 2.2e9) *
                  s.points.volume[ff.fracture_points()[f]];
  }
  const double m_old = flow.water_mass(pn2, {}) + m_old_frac;
  const double lhs = 1000.0 * sum_r, rhs = m_new - m_old;
  EXPECT_NEAR(lhs, rhs, 1e-12 * m_new);
  EXPECT_GT(std::abs(rhs), 1e-6 * m_new);
  RecordProperty("balance_error_rel", sci(std::abs(lhs - rhs) / m_new));
}

// ---------------------------------------------------------------------------------------
// (6) Cubic law: a pre-cut crack across the domain with a prescribed opening a, fracture
// pressures fixed at its two ends, carries Q = a^3/(12 mu) |dp/ds| per unit width (2D:
// per unit thickness), the slope measured in the middle third, Q the net outflow of the
// inlet points. Bulk impermeable (no leak-off).

double cubic_law_ratio(double angle, std::array<int, 3> n, double* slope_out = nullptr,
                       FractureFlowOptions fo = {}) {
  const double d = 1e-3, a = 1e-4, mu = 1e-3;
  Scene s = make_scene(2, n, d, 3.0);
  const std::array<double, 2> c{0.5 * (n[0] - 1) * d + 0.013 * d, 0.5 * (n[1] - 1) * d + 0.021 * d};
  cut_line(s, c, angle, 4.0 * n[0] * d);
  const Index np = s.points.size();
  const FlowMaterial fm = material(SaturatedRetention{}, 0.0);
  Flow flow = make_flow(s, fm);
  FractureFlow ff = make_fracture(s, fm, {}, fo);
  const Index pf = ff.num_fracture_points(), nu = ff.num_unknowns();
  const std::array<double, 3> t{std::cos(angle), std::sin(angle), 0.0};
  const std::array<double, 3> nrm{-t[1], t[0], 0.0};
  const auto u = opening(s, {c[0], c[1], 0.0}, nrm, a);
  std::vector<double> raw(pf), af(pf);
  ff.aperture(u, raw);
  for (Index f = 0; f < pf; ++f) af[f] = ff.flow_aperture(raw[f]);
  ff.set_aperture(af);
  // Along-crack coordinate of each fracture point.
  std::vector<double> sc(pf);
  double smin = 1e300, smax = -1e300;
  for (Index f = 0; f < pf; ++f) {
    const Index i = ff.fracture_points()[f];
    sc[f] = (s.points.x[2 * i] - c[0]) * t[0] + (s.points.x[2 * i + 1] - c[1]) * t[1];
    smin = std::min(smin, sc[f]);
    smax = std::max(smax, sc[f]);
  }
  const double p_in = 1.0e4, zone = 4.0 * d;
  std::vector<std::uint8_t> fixed(nu, 0);
  std::vector<double> x(nu, 0.0);
  std::vector<Index> inlet;
  for (Index f = 0; f < pf; ++f) {
    if (sc[f] < smin + zone) {
      fixed[np + f] = 1;
      x[np + f] = p_in;
      inlet.push_back(f);
    } else if (sc[f] > smax - zone) {
      fixed[np + f] = 1;
    }
  }
  for (Index i = 0; i < np; ++i) fixed[i] = 1;  // bulk rows are decoupled (k = 0)
  const std::vector<double> pn(np, 0.0), pfn(x.begin() + np, x.end());
  const FlowStep step{1.0, pn};
  const FractureStep fstep{pfn, af};
  CsrMatrix k = ff.tangent_pattern(flow);
  std::vector<double> r(nu);
  // Linear (saturated) problem: one Newton step from x solves it.
  ff.residual(flow, x, step, fstep, r);
  ff.tangent(flow, x, step, fstep, k);
  for (Index q = 0; q < nu; ++q)
    if (fixed[q]) r[q] = 0.0;
  ppm::linalg::apply_dirichlet(k, fixed, 1.0);
  Eigen::SparseMatrix<double> sm(nu, nu);
  std::vector<Eigen::Triplet<double>> tri;
  for (Index row = 0; row < nu; ++row)
    for (Index p = k.row_ptr[row]; p < k.row_ptr[row + 1]; ++p)
      tri.emplace_back(row, k.col[p], k.val[p]);
  sm.setFromTriplets(tri.begin(), tri.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(sm);
  Eigen::VectorXd rhs(nu);
  for (Index q = 0; q < nu; ++q) rhs[q] = -r[q];
  const Eigen::VectorXd dx = lu.solve(rhs);
  for (Index q = 0; q < nu; ++q) x[q] += dx[q];
  ff.residual(flow, x, step, fstep, r);
  double res = 0.0;
  for (Index q = 0; q < nu; ++q)
    if (!fixed[q]) res = std::max(res, std::abs(r[q]));
  EXPECT_LT(res, 1e-9 * p_in * 1e-3);
  // Slope in the middle third (least squares over the fracture points there).
  double s0 = 0, s1 = 0, s2 = 0, y0 = 0, y1 = 0;
  for (Index f = 0; f < pf; ++f) {
    const double lo = smin + (smax - smin) / 3.0, hi = smax - (smax - smin) / 3.0;
    if (sc[f] < lo || sc[f] > hi) continue;
    s0 += 1;
    s1 += sc[f];
    s2 += sc[f] * sc[f];
    y0 += x[np + f];
    y1 += sc[f] * x[np + f];
  }
  const double slope = (s0 * y1 - s1 * y0) / (s0 * s2 - s1 * s1);
  if (slope_out) *slope_out = slope;
  std::vector<double> divf(pf);
  ff.fracture_divergence(std::span<const double>(x).subspan(np), divf);
  double q = 0.0;
  for (const Index f : inlet) q += divf[f];
  return q / (a * a * a / (12.0 * mu) * std::abs(slope));
}

TEST(FractureCubicLaw, AlongLatticeAxis) {
  double slope = 0.0;
  const double ratio = cubic_law_ratio(0.0, {48, 12, 1}, &slope);
  EXPECT_LT(slope, 0.0);
  EXPECT_NEAR(ratio, 1.0, 0.10);
  RecordProperty("ratio_axis", sci(ratio));
  // The paper's literal scale gives each of the h_b/d rows the whole cubic-law
  // permeability: h_b/a = 20 times the cubic law here.
  FractureFlowOptions paper;
  paper.scale = ppm::physics::FractureScale::paper;
  const double literal = cubic_law_ratio(0.0, {48, 12, 1}, nullptr, paper);
  EXPECT_NEAR(literal, 20.0, 2.0);
  RecordProperty("ratio_axis_paper_scale", sci(literal));
}

TEST(FractureCubicLaw, At30Degrees) {
  const double ratio = cubic_law_ratio(std::numbers::pi / 6.0, {48, 34, 1});
  EXPECT_NEAR(ratio, 1.0, 0.30);
  RecordProperty("ratio_30deg", sci(ratio));
}

TEST(FractureCubicLaw, ApertureOfUniformOpening) {
  const double d = 1e-3, a = 3e-5;
  Scene s = make_scene(2, {20, 12, 1}, d, 3.0);
  cut_line(s, {9.5 * d, 5.5 * d}, 0.0, 50.0 * d);
  FractureFlow ff = make_fracture(s, material(SaturatedRetention{}, 0.0));
  const auto u = opening(s, {9.5 * d, 5.5 * d, 0.0}, {0.0, 1.0, 0.0}, a);
  std::vector<double> raw(ff.num_fracture_points());
  ff.aperture(u, raw);
  // Points with a full family along the crack (columns 3..16): exactly a. The edge points
  // estimate a tilted normal from their one-sided broken bonds (within 10 %).
  for (Index f = 0; f < ff.num_fracture_points(); ++f) {
    const auto col = s.points.lattice[2 * ff.fracture_points()[f]];
    EXPECT_NEAR(raw[f], a, (col >= 3 && col <= 16 ? 1e-12 : 0.1) * a) << "column " << col;
  }
  // The paper's per-bond aperture (43)-(44) (physics.aperture: paper): the mean over the
  // broken bonds of c = |Y| cos psi - |xi| = eta . xi/|xi| (psi between Y and xi), i.e. a
  // |xi_y|/|xi| on each crossing bond: less than the opening, by the mean cosine.
  FractureFlowOptions po;
  po.aperture_rule = ppm::physics::ApertureRule::paper;
  const FractureFlow paper = make_fracture(s, material(SaturatedRetention{}, 0.0), {}, po);
  ASSERT_EQ(paper.num_fracture_points(), ff.num_fracture_points());
  paper.aperture(u, raw);
  double lo = 1.0, hi = 0.0;
  for (Index f = 0; f < paper.num_fracture_points(); ++f) {
    const Index i = paper.fracture_points()[f];
    const auto col = s.points.lattice[2 * i];
    if (col < 3 || col > 16) continue;
    double sum = 0.0;
    int used = 0;
    for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
      if (!s.family.precut[b]) continue;
      const Index j = s.family.neighbors[b];
      const double dx = s.points.x[2 * j] - s.points.x[2 * i];
      const double dy = s.points.x[2 * j + 1] - s.points.x[2 * i + 1];
      sum += std::abs(dy) / std::hypot(dx, dy);
      ++used;
    }
    ASSERT_GT(used, 0);
    EXPECT_NEAR(raw[f], a * sum / used, 1e-12 * a) << "column " << col;
    lo = std::min(lo, raw[f] / a);
    hi = std::max(hi, raw[f] / a);
  }
  EXPECT_LT(hi, 1.0);
  RecordProperty("paper_aperture_over_opening", sci(lo) + " - " + sci(hi));
}

// ---------------------------------------------------------------------------------------
// (7) Fracture water force (94) in the mechanics kernel: unflagged bonds unchanged
// bitwise; S_f p_f = S_r p_w on flagged bonds gives the bulk force bitwise; otherwise the
// force changes only next to flagged bonds, the global sum stays zero, and the undrained-
// coupling tangent (which skips flagged bonds) matches central differences.

TEST(FractureWaterForce, MechanicsKernel) {
  const int dim = 2;
  const double d = 0.01;
  Scene s = make_scene(2, {12, 10, 1}, d, 3.0);
  cut_line(s, {5.5 * d, 4.5 * d}, 0.0, 30.0 * d);
  const Index np = s.points.size(), nd = np * dim;
  const FlowMaterial fm = material(SaturatedRetention{}, 1e-12);
  const FractureFlow ff = make_fracture(s, fm);
  ppm::material::CorrespondenceElastic ce;
  ce.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  ppm::physics::Mechanics mech(s.points, s.family, {{ce, {}}}, std::vector<std::int32_t>(np, 0),
                               mo);
  const auto sp = random_vector(np, -3e4, -1e4, 31);
  const auto u = random_vector(nd, -1e-4 * d, 1e-4 * d, 37);
  std::vector<double> f0(nd), f1(nd), f2(nd);
  // The fused residual (mechanics.cpp force_fused) against the per-bond reference path:
  // the same numbers to round-off; all-zero flags change nothing.
  mo.fused_residual = false;
  ppm::physics::Mechanics ref(s.points, s.family, {{ce, {}}}, std::vector<std::int32_t>(np, 0), mo);
  ref.internal_force(u, ppm::physics::WaterLoad{sp, {}}, f1);
  const std::vector<std::uint8_t> none(s.family.num_bonds(), 0);
  const std::vector<double> other = random_vector(np, -5e3, 0.0, 41);
  mech.internal_force(u, ppm::physics::WaterLoad{sp, {}, none, other}, f0);
  double fused = 0.0, fmax = 0.0;
  for (Index q = 0; q < nd; ++q) {
    fused = std::max(fused, std::abs(f1[q] - f0[q]));
    fmax = std::max(fmax, std::abs(f0[q]));
  }
  EXPECT_LT(fused, 1e-12 * fmax);
  mech.internal_force(u, ppm::physics::WaterLoad{sp, {}}, f1);
  EXPECT_EQ(f0, f1);
  mech.internal_force(u, ppm::physics::WaterLoad{sp, {}, ff.gamma_force(), sp}, f1);
  EXPECT_EQ(f0, f1);
  mech.internal_force(u, ppm::physics::WaterLoad{sp, {}, ff.gamma_force(), other}, f2);
  double sum[2] = {0, 0}, mag = 0, changed = 0;
  for (Index i = 0; i < np; ++i) {
    bool near = false;
    for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
      near = near || ff.gamma_force()[b];
    }
    for (int c = 0; c < dim; ++c) {
      const double df = f2[i * dim + c] - f0[i * dim + c];
      sum[c] += df;
      mag += std::abs(df);
      if (!near) {
        EXPECT_EQ(df, 0.0);
      }
      changed = std::max(changed, std::abs(df));
    }
  }
  EXPECT_GT(changed, 0.0);
  EXPECT_LE(std::abs(sum[0]) + std::abs(sum[1]), 1e-12 * mag);
  // Undrained coupling with flagged bonds: sp(eps_v(u)) = sp0 + slope eps_v.
  const auto slope = random_vector(np, 1e5, 3e5, 43);
  std::vector<double> fgrad(np * 4), eps(np), spu(np);
  auto load_at = [&](const std::vector<double>& uu) {
    mech.deformation_gradient(uu, fgrad);
    for (Index i = 0; i < np; ++i) {
      eps[i] = fgrad[i * 4] + fgrad[i * 4 + 3] - 2.0;
      spu[i] = sp[i] + slope[i] * eps[i];
    }
  };
  std::vector<double> uu = u;
  load_at(uu);
  const std::vector<double> sp_at = spu;
  CsrMatrix k = mech.tangent_pattern();
  mech.tangent(uu, ppm::physics::WaterLoad{sp_at, slope, ff.gamma_force(), other}, k);
  const auto kd = dense(k);
  double err = 0.0, kmax = 0.0;
  for (const double v : kd) kmax = std::max(kmax, std::abs(v));
  err = central_difference_error(uu, 1e-7 * d, kd, [&](const auto& at, auto& f) {
    load_at(at);
    mech.internal_force(at, ppm::physics::WaterLoad{spu, {}, ff.gamma_force(), other}, f);
  });
  EXPECT_LT(err / kmax, 1e-6);
  RecordProperty("coupling_tangent_error", sci(err / kmax));
}

// ---------------------------------------------------------------------------------------
// (8) Implicit fracture predictor (physics.fracture_predictor: implicit; issue 4): the
// local water balance of a step holds at the trial aperture (fixed water: saturated closed
// form, capillary van Genuchten; with leak-off: the flow stage's own leak-off), the load
// slope along a matches central differences with the balance held, the
// aperture gradient reproduces aperture(u) exactly (both rules), and the mechanics tangent
// with the fracture-load slope matches central differences of the force with q(a(u)).

TEST(UndrainedFracture, KeepsFractureWaterAndSlopeMatchesDifferences) {
  const double d = 0.01;
  Scene s = make_scene(2, {12, 10, 1}, d, 3.0);
  cut_line(s, {5.5 * d, 4.5 * d}, 0.0, 30.0 * d);
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  for (const bool saturated : {true, false}) {
    const FlowMaterial fm = saturated ? material(SaturatedRetention{}, 1e-14) : material(vg, 1e-14);
    const FractureFlow ff = make_fracture(s, fm);
    ASSERT_GT(ff.num_fracture_points(), 3);
    const Index f = 2;
    const double kw = fm.bulk_modulus;
    // Water of a fracture at a_n = 1e-4 d and p_n = -20 kPa (saturated: +5 kPa).
    const double an = 1e-4 * d, pn = saturated ? 5e3 : -2e4;
    const double mass = ff.fracture_mass_density(f, pn, an);
    const FractureFlow::FractureBalance fixed_water{mass};
    double worst_mass = 0.0, worst_slope = 0.0;
    for (const double ratio : {0.6, 0.97, 1.0, 1.03, 2.0, 10.0}) {
      const double a = ratio * an;
      const auto r = ff.undrained_fracture(f, fixed_water, a, pn);
      EXPECT_FALSE(r.bounded);
      worst_mass =
          std::max(worst_mass, std::abs(ff.fracture_mass_density(f, r.pressure, a) - mass) / mass);
      if (saturated) {
        // m_f = (a/h_b)(1 + p/K_w): p~ = K_w (mass h_b / a - 1).
        const double exact = kw * (mass * ff.band_thickness() / a - 1.0);
        EXPECT_NEAR(r.pressure, exact, 1e-9 * std::abs(exact) + 1e-6);
        EXPECT_EQ(r.load, r.pressure);
      }
      if (ratio == 1.0) {
        EXPECT_NEAR(r.pressure, pn, 1e-9 * std::abs(pn));
      }
      // Opening at fixed water lowers the pressure.
      if (ratio > 1.0) {
        EXPECT_LT(r.pressure, pn);
      }
      const double h = 1e-6 * a;
      const double qp = ff.undrained_fracture(f, fixed_water, a + h, r.pressure).load;
      const double qm = ff.undrained_fracture(f, fixed_water, a - h, r.pressure).load;
      const double fd = (qp - qm) / (2.0 * h);
      worst_slope = std::max(worst_slope,
                             std::abs(fd - r.d_load_d_aperture) / std::max(std::abs(fd), 1e-300));
    }
    EXPECT_LT(worst_mass, 1e-12) << (saturated ? "saturated" : "capillary");
    EXPECT_LT(worst_slope, 1e-5) << (saturated ? "saturated" : "capillary");
    // A fixed pressure (fracture-pressure condition): only S_f moves with a.
    const double pfix = -1e4;
    const auto r = ff.undrained_fracture(f, fixed_water, an, pn, &pfix);
    EXPECT_EQ(r.pressure, pfix);
    if (saturated) {
      EXPECT_EQ(r.d_load_d_aperture, 0.0);
    }
    RecordProperty(saturated ? "saturated_slope_error" : "capillary_slope_error", sci(worst_slope));
  }
  // The capillary fracture of an unsaturated soil desaturates instead of cavitating: a
  // tenfold opening at fixed water costs a suction of the order of the entry suction
  // 2 gamma / a_f (here 146 kPa at a = 1e-3 d), not the K_w-scale of the saturated case.
  const FractureFlow ff = make_fracture(s, material(vg, 1e-14));
  const double an = 1e-4 * d;
  const double mass = ff.fracture_mass_density(2, -2e4, an);
  const auto r = ff.undrained_fracture(2, {mass}, 10.0 * an, -2e4);
  EXPECT_LT(r.pressure, -2e4);
  EXPECT_GT(r.pressure, -2e6);
  // With leak-off from a bulk at -10 kPa over dt = 50 s and an explicit inflow: the
  // balance V (m_f - m_n) + dt (inflow - L) = 0 holds with the flow stage's leak-off, the
  // pressure lies between the fixed-water value and the bulk's, and the slope matches
  // central differences.
  const Index f = 2, i = ff.fracture_points()[f];
  const double vol = s.points.volume[i], pw = -1e4;
  for (const double inflow : {0.0, -2e-12}) {
    const FractureFlow::FractureBalance leaky{mass, 50.0, pw, inflow};
    const double a = 3.0 * an;
    const auto q = ff.undrained_fracture(f, leaky, a, -2e4);
    const auto q0 = ff.undrained_fracture(f, {mass}, a, -2e4);
    EXPECT_GT(q.pressure, q0.pressure);
    EXPECT_LT(q.pressure, pw);
    std::vector<double> x(s.points.size() + ff.num_fracture_points(), 0.0),
        leak(ff.num_fracture_points());
    x[i] = pw;
    x[s.points.size() + f] = q.pressure;
    ff.leak_off(x, leak);
    const double balance =
        vol * (ff.fracture_mass_density(f, q.pressure, a) - mass) + 50.0 * (inflow - leak[f]);
    EXPECT_LT(std::abs(balance), 1e-12 * vol * mass) << "inflow " << inflow;
    const double h = 1e-6 * a;
    const double fd = (ff.undrained_fracture(f, leaky, a + h, q.pressure).load -
                       ff.undrained_fracture(f, leaky, a - h, q.pressure).load) /
                      (2.0 * h);
    EXPECT_NEAR(q.d_load_d_aperture, fd, 1e-5 * std::abs(fd)) << "inflow " << inflow;
  }
}

TEST(UndrainedFracture, ApertureGradientIsExact) {
  const double d = 0.01;
  for (const int dim : {2, 3}) {
    Scene s = dim == 2 ? make_scene(2, {12, 10, 1}, d, 3.0) : make_scene(3, {5, 5, 6}, d, 2.0);
    if (dim == 2) {
      cut_line(s, {5.5 * d, 4.5 * d}, 0.3, 30.0 * d);
    } else {
      cut_plane(s, 2.5 * d, 1.0);
    }
    for (const auto rule :
         {ppm::physics::ApertureRule::normal_opening, ppm::physics::ApertureRule::paper}) {
      FractureFlowOptions o;
      o.aperture_rule = rule;
      const FractureFlow ff = make_fracture(s, material(SaturatedRetention{}, 1e-14), {}, o);
      const Index np = s.points.size(), pf = ff.num_fracture_points();
      ASSERT_GT(pf, 3);
      std::vector<double> grad(s.family.num_bonds() * dim);
      ff.aperture_gradient(grad);
      const auto u = random_vector(np * dim, -1e-4 * d, 1e-4 * d, 51);
      std::vector<double> raw(pf), raw0(pf);
      ff.aperture(u, raw);
      ff.aperture(std::vector<double>(np * dim, 0.0), raw0);
      double worst = 0.0, scale = 0.0;
      for (Index f = 0; f < pf; ++f) {
        const Index i = ff.fracture_points()[f];
        double lin = raw0[f];
        for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
          const Index j = s.family.neighbors[b];
          for (int a = 0; a < dim; ++a)
            lin += grad[b * dim + a] * (u[j * dim + a] - u[i * dim + a]);
        }
        worst = std::max(worst, std::abs(lin - raw[f]));
        scale = std::max(scale, std::abs(raw[f]));
      }
      EXPECT_GT(scale, 0.0);
      EXPECT_LT(worst, 1e-10 * scale) << "dim " << dim;
    }
  }
}

// `open`: the crack's opening / d; 1e-4 puts the apertures in the blend (0, 2 a_floor) of
// flow_aperture with the default floor 1e-4 d.
void check_fracture_load_tangent(int dim, bool crossing, bool neo = false, bool paper = false,
                                 double open = 1e-3) {
  const double d = 0.01;
  Scene s = cracked_block(dim, d);
  const Index np = s.points.size(), nd = np * dim;
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const FractureFlow ff = make_fracture(s, material(vg, 1e-14));
  const Index pf = ff.num_fracture_points();
  ASSERT_GT(pf, 3);
  ppm::material::CorrespondenceElastic ce;
  ce.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
  if (neo) ce.strain = ppm::material::StrainMeasure::neo_hookean;
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  mo.paper_water_force = paper;
  ppm::physics::Mechanics mech(s.points, s.family, {{ce, {}}}, std::vector<std::int32_t>(np, 0),
                               mo);
  // An open crack (a = 1e-3 d) with a random perturbation; the water of an opening of
  // 0.8 a at -20 kPa is kept, so the trial pressures are suctions that move with u.
  std::vector<double> u = opening(s, {4.5 * d, 3.5 * d, 2.5 * d},
                                  {0.0, dim == 2 ? 1.0 : 0.0, dim == 3 ? 1.0 : 0.0}, open * d);
  const auto du = random_vector(nd, -0.05 * open * d, 0.05 * open * d, 61);
  for (Index c = 0; c < nd; ++c) u[c] += du[c];
  std::vector<double> mass(pf), raw(pf);
  for (Index f = 0; f < pf; ++f)
    mass[f] = ff.fracture_mass_density(f, -2e4, ff.flow_aperture(0.8 * open * d));
  std::vector<double> grad(s.family.num_bonds() * dim), q(np, 0.0), dq(np, 0.0);
  ff.aperture_gradient(grad);
  const auto sp = random_vector(np, -3e4, -1e4, 67);
  auto load_at = [&](const std::vector<double>& uu) {
    ff.aperture(uu, raw);
    for (Index f = 0; f < pf; ++f) {
      const double a = ff.flow_aperture(raw[f]);
      const auto r = ff.undrained_fracture(f, {mass[f], 20.0, -1e4, 0.0}, a, -2e4);
      q[ff.fracture_points()[f]] = r.load;
      dq[ff.fracture_points()[f]] = r.d_load_d_aperture * ff.flow_aperture_slope(raw[f]);
    }
  };
  load_at(u);
  Index sloped = 0, blended = 0;
  for (const double v : dq) sloped += v != 0.0;
  for (Index f = 0; f < pf; ++f) {
    const double slope = ff.flow_aperture_slope(raw[f]);
    blended += slope > 0.0 && slope < 1.0;
  }
  EXPECT_GT(sloped, 3);
  if (open < 2e-4) {
    EXPECT_GT(blended, 3) << "apertures in the floor's blend";
  }
  const auto& flags = crossing ? ff.crossing_load_bonds() : ff.gamma_force();
  if (crossing) {
    Index twos = 0;
    for (const auto v : flags) twos += v == 2;
    EXPECT_GT(twos, 0) << "bonds from behind the fracture points";
  }
  CsrMatrix k = mech.tangent_pattern();
  ppm::physics::WaterLoad w{sp, {}, flags, q};
  w.d_fracture_saturation_pressure_d_aperture = dq;
  w.fracture_aperture_gradient = grad;
  mech.tangent(u, w, k);
  const auto kd = dense(k);
  double err = 0.0, kmax = 0.0, kf = 0.0;
  for (const double v : kd) kmax = std::max(kmax, std::abs(v));
  // Without the slope the tangent misses the fracture-load term by this much.
  CsrMatrix k0 = mech.tangent_pattern();
  mech.tangent(u, ppm::physics::WaterLoad{sp, {}, flags, q}, k0);
  for (Index p = 0; p < k.nnz(); ++p) kf = std::max(kf, std::abs(k.val[p] - k0.val[p]));
  EXPECT_GT(kf, 1e-6 * kmax);
  err = central_difference_error(u, 1e-7 * d, kd, [&](const auto& at, auto& f) {
    load_at(at);
    mech.internal_force(at, ppm::physics::WaterLoad{sp, {}, flags, q}, f);
  });
  EXPECT_LT(err / kmax, 1e-6);
  EXPECT_LT(err, 1e-3 * kf);  // the fracture-load term itself is matched, not only K
  ::testing::Test::RecordProperty("fracture_load_tangent_error", sci(err / kmax));
}

TEST(UndrainedFracture, MechanicsTangentMatchesCentralDifferences2D) {
  check_fracture_load_tangent(2, false);
  check_fracture_load_tangent(2, true);
}
// A crack leaving its floor: the apertures in flow_aperture's blend, the slope through it.
TEST(UndrainedFracture, MechanicsTangentMatchesCentralDifferencesOffTheFloor) {
  check_fracture_load_tangent(2, true, false, false, 1e-4);
  check_fracture_load_tangent(3, false, false, false, 1e-4);
}
TEST(UndrainedFracture, MechanicsTangentMatchesCentralDifferences3D) {
  check_fracture_load_tangent(3, false);
  check_fracture_load_tangent(3, true);
}
// The neo-Hookean model: its water factor W = J F^-T moves with u on every bond, each with
// its own load (bulk S p, fracture S_f p_f of either end).
TEST(UndrainedFracture, NeoHookeanMechanicsTangentMatchesCentralDifferences) {
  for (const int dim : {2, 3})
    for (const bool crossing : {false, true}) check_fracture_load_tangent(dim, crossing, true);
}

// The fused residual (mechanics.cpp force_fused; force_fused_ordinary for the ordinary
// model) against the per-bond reference path (MechanicsOptions::fused_residual = false):
// small strain, neo-Hookean and ordinary, 2D and 3D, dry and wet, a pre-cut crack and 10 %
// random broken bonds; wet also with per-bond water loads: fracture-flagged broken bonds
// (flags 1 and 2, their own S_f p_f) and a detached fragment (hanging points, no water
// force on their bonds).
TEST(FusedResidual, MatchesTheBondStatePath) {
  const double d = 0.01;
  for (const int dim : {2, 3})
    for (const int model : {0, 1, 2}) {
      const bool neo = model == 1;
      Scene s = cracked_block(dim, d);
      const Index np = s.points.size(), nd = np * dim, nb = s.family.num_bonds();
      ppm::material::CorrespondenceElastic ce;
      ce.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
      ce.influence = Influence::linear;
      if (neo) ce.strain = ppm::material::StrainMeasure::neo_hookean;
      ppm::material::MechanicalModel mm = ce;
      if (model == 2) mm = ppm::material::OrdinaryElastic{ce.moduli, Influence::linear};
      ppm::physics::MechanicsOptions mo;
      mo.horizon = s.delta;
      mo.family = s.family_options;
      std::array<double, 9> sigma0{};  // an initial effective stress (p0 of the ordinary law)
      for (int a = 0; a < dim; ++a) sigma0[a * dim + a] = -5.0e3 * (a + 1);
      ppm::physics::Mechanics mech(s.points, s.family, {{mm, sigma0}},
                                   std::vector<std::int32_t>(np, 0), mo);
      mo.fused_residual = false;
      ppm::physics::Mechanics ref(s.points, s.family, {{mm, sigma0}},
                                  std::vector<std::int32_t>(np, 0), mo);
      std::vector<std::uint8_t> broken = s.family.precut;
      std::mt19937 gen(5);
      for (Index b = 0; b < nb; ++b)
        if (gen() % 10 == 0) broken[b] = broken[s.family.reverse[b]] = 1;
      ASSERT_TRUE(mech.update_bonds(broken).points.empty());
      ASSERT_TRUE(ref.update_bonds(broken).points.empty());
      const auto sp = random_vector(np, -3e4, -1e4, 31);
      const auto fsp = random_vector(np, -8e4, 2e4, 43);
      const auto u = random_vector(nd, -1e-3 * d, 1e-3 * d, 37);
      std::vector<std::uint8_t> flags(nb, 0);
      for (Index b = 0; b < nb; ++b)
        if (broken[b] && gen() % 2 == 0) flags[b] = static_cast<std::uint8_t>(1 + gen() % 2);
      auto compare = [&](const ppm::physics::WaterLoad& w, const char* what) {
        std::vector<double> fused(nd), generic(nd);
        mech.internal_force(u, w, fused);
        ref.internal_force(u, w, generic);
        double diff = 0.0, fmax = 0.0;
        for (Index q = 0; q < nd; ++q) {
          diff = std::max(diff, std::abs(fused[q] - generic[q]));
          fmax = std::max(fmax, std::abs(generic[q]));
        }
        EXPECT_GT(fmax, 0.0);
        EXPECT_LT(diff, 1e-12 * fmax) << "dim " << dim << " model " << model << " " << what;
      };
      compare(ppm::physics::WaterLoad{}, "dry");
      compare(ppm::physics::WaterLoad{sp, {}}, "wet");
      compare(ppm::physics::WaterLoad{sp, {}, flags, fsp}, "fracture-flagged bonds");
      {  // bond_pair_forces: the folded pair states (pair_forces_fused) against bond_state's
        std::vector<double> pf(nb * dim), pg(nb * dim);
        double e = 0.0;
        mech.bond_pair_forces(u, pf, &e);
        EXPECT_EQ(e, mech.stored_energy(u));  // the same pass, the same bits
        EXPECT_GT(std::abs(e), 0.0);
        ref.bond_pair_forces(u, pg);
        double diff = 0.0, fmax = 0.0;
        for (Index q = 0; q < nb * dim; ++q) {
          diff = std::max(diff, std::abs(pf[q] - pg[q]));
          fmax = std::max(fmax, std::abs(pg[q]));
        }
        EXPECT_GT(fmax, 0.0);
        EXPECT_LT(diff, 1e-12 * fmax) << "dim " << dim << " model " << model << " pair forces";
      }
      {  // F(u) handed in with the load (WaterLoad::deformation_gradient): the same residual
         // and tangent, bitwise; F of another u is used as given
        std::vector<double> f(np * dim * dim), f2(np * dim * dim);
        mech.deformation_gradient(u, f);
        ppm::physics::WaterLoad w{sp, {}};
        std::vector<double> r0(nd), r1(nd);
        mech.internal_force(u, w, r0);
        ppm::linalg::CsrMatrix k0 = mech.tangent_pattern(), k1 = k0;
        mech.tangent(u, w, k0);
        w.deformation_gradient = f;
        mech.internal_force(u, w, r1);
        mech.tangent(u, w, k1);
        EXPECT_EQ(r0, r1) << "dim " << dim << " model " << model;
        EXPECT_EQ(k0.val, k1.val) << "dim " << dim << " model " << model;
        if (model != 2) {  // correspondence points take F from the load
          const auto u2 = random_vector(nd, -1e-3 * d, 1e-3 * d, 41);
          mech.deformation_gradient(u2, f2);
          w.deformation_gradient = f2;
          mech.internal_force(u, w, r1);
          EXPECT_NE(r0, r1);
        }
      }
      std::vector<std::uint8_t> detached(np, 0);
      for (Index i = 0; i < np; i += 7) detached[i] = 1;
      mech.set_detached_points(detached);
      ref.set_detached_points(detached);
      compare(ppm::physics::WaterLoad{sp, {}}, "hanging points");
      compare(ppm::physics::WaterLoad{sp, {}, flags, fsp}, "hanging points and flagged bonds");
    }
}

// The paper's water force (MechanicsOptions::paper_water_force, physics.water_force: paper):
// its fracture-load tangent (through the ordinary kernel on the broken bonds, negated).
TEST(UndrainedFracture, PaperWaterForceTangentMatchesCentralDifferences) {
  for (const int dim : {2, 3})
    for (const bool crossing : {false, true})
      check_fracture_load_tangent(dim, crossing, false, true);
}

// The paper's water force against a direct summation: the water part of f_int,i is
//   V_i sum_j V_j [q_i omega k_i<ij> - q_j omega k_j<ji>],
// k = K_i^-1 xi on every bond (the consistent reading, design §6.1), and for the paper's
// (46), (49), (52) the same with every q negated and k = (dim/m0_i) xi on broken bonds.
// The consistent one cancels the zero-total-stress state's effective stress bond by bond;
// the paper's doubles it.
TEST(PaperWaterForce, SignsAndOrdinaryKernelOnBrokenBonds) {
  const double d = 0.01;
  for (const int dim : {2, 3}) {
    Scene s = cracked_block(dim, d);
    const Index np = s.points.size(), nd = np * dim;
    const Family& fam = s.family;
    ppm::material::CorrespondenceElastic ce;
    ce.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
    ppm::physics::MechanicsOptions mo;
    mo.horizon = s.delta;
    mo.family = s.family_options;
    const ppm::physics::Mechanics consistent(s.points, fam, {{ce, {}}},
                                             std::vector<std::int32_t>(np, 0), mo);
    mo.paper_water_force = true;
    const ppm::physics::Mechanics paper(s.points, fam, {{ce, {}}}, std::vector<std::int32_t>(np, 0),
                                        mo);
    ASSERT_TRUE(consistent.degenerate_points().points.empty());
    const auto sp = random_vector(np, -3e4, -1e4, 67);
    const auto u = random_vector(nd, -1e-4 * d, 1e-4 * d, 71);
    std::vector<double> f_dry(nd), f_c(nd), f_p(nd);
    consistent.internal_force(u, ppm::physics::WaterLoad{}, f_dry);
    consistent.internal_force(u, ppm::physics::WaterLoad{sp, {}}, f_c);
    paper.internal_force(u, ppm::physics::WaterLoad{sp, {}}, f_p);
    // Direct summation.
    std::vector<Eigen::MatrixXd> kinv(np);
    std::vector<double> m0(np, 0.0);
    auto xi = [&](Index i, Index b) {
      Eigen::VectorXd x(dim);
      for (int a = 0; a < dim; ++a)
        x[a] = s.points.x[fam.neighbors[b] * dim + a] - s.points.x[i * dim + a];
      return x;
    };
    auto omega = [&](Index i, Index b) {
      return ppm::material::influence(Influence::constant, xi(i, b).norm(), s.delta);
    };
    for (Index i = 0; i < np; ++i) {
      Eigen::MatrixXd k = Eigen::MatrixXd::Zero(dim, dim);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Eigen::VectorXd x = xi(i, b);
        const double wv = omega(i, b) * s.points.volume[fam.neighbors[b]];
        m0[i] += wv * x.squaredNorm();
        if (!fam.precut[b]) k += wv * x * x.transpose();
      }
      kinv[i] = k.inverse();
    }
    auto kernel = [&](Index i, Index b, bool literal) -> Eigen::VectorXd {
      const Eigen::VectorXd x = xi(i, b);
      if (literal && fam.precut[b]) return (dim / m0[i]) * x;
      return kinv[i] * x;
    };
    double err_c = 0.0, err_p = 0.0, scale = 0.0, differs = 0.0;
    for (Index i = 0; i < np; ++i) {
      Eigen::VectorXd wc = Eigen::VectorXd::Zero(dim), wp = wc;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Index j = fam.neighbors[b], r = fam.reverse[b];
        const double vv = s.points.volume[i] * s.points.volume[j];
        wc += vv * (sp[i] * omega(i, b) * kernel(i, b, false) -
                    sp[j] * omega(j, r) * kernel(j, r, false));
        wp -= vv *
              (sp[i] * omega(i, b) * kernel(i, b, true) - sp[j] * omega(j, r) * kernel(j, r, true));
      }
      for (int a = 0; a < dim; ++a) {
        const Index q = i * dim + a;
        err_c = std::max(err_c, std::abs(f_c[q] - f_dry[q] - wc[a]));
        err_p = std::max(err_p, std::abs(f_p[q] - f_dry[q] - wp[a]));
        scale = std::max(scale, std::abs(wc[a]));
        differs = std::max(differs, std::abs(wp[a] + wc[a]));  // 0 if only the sign changed
      }
    }
    EXPECT_LT(err_c, 1e-10 * scale) << "dim " << dim;
    EXPECT_LT(err_p, 1e-10 * scale) << "dim " << dim;
    EXPECT_GT(differs, 1e-3 * scale) << "dim " << dim;  // the broken bonds' kernel differs
  }
  // Small strain only.
  ppm::material::CorrespondenceElastic neo;
  neo.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
  neo.strain = ppm::material::StrainMeasure::neo_hookean;
  const Scene s = make_scene(2, {6, 6, 1}, d, 3.0);
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  mo.paper_water_force = true;
  EXPECT_THROW(ppm::physics::Mechanics(s.points, s.family, {{neo, {}}},
                                       std::vector<std::int32_t>(s.points.size(), 0), mo),
               ppm::InputError);
}

// ---------------------------------------------------------------------------------------
// (9) Hanging points (mechanics.cpp header comment): a point whose unbroken bonds do not
// span every direction (2D: only collinear bonds left; 3D: only coplanar ones; plus a
// point with one bond and one with none) carries no water force, bulk or fracture, in
// either direction of its pairs: its residual is the dry (spring) one bitwise, and the
// tangent with the undrained-coupling slope and the fracture-load slope matches central
// differences of the force with sp(eps_v(u)) and q(a(u)).

void break_pair(const Family& f, std::vector<std::uint8_t>& broken, Index b) {
  broken[b] = 1;
  broken[f.reverse[b]] = 1;
}

/// `neo`: the neo-Hookean model (water factor W = J F^-T and its slope), bulk load only
/// (its fracture load: UndrainedFracture.NeoHookeanMechanicsTangentMatchesCentralDifferences).
void check_hanging_points(int dim, bool crossing, bool neo = false) {
  const double d = 0.01;
  Scene s = cracked_block(dim, d);
  const Index np = s.points.size(), nd = np * dim, nb = s.family.num_bonds();
  const VanGenuchten vg{.n = 1.7844, .air_entry = 18.6e3, .residual_saturation = 0.05};
  const FractureFlow ff = make_fracture(s, material(vg, 1e-14));
  const Index pf = ff.num_fracture_points();
  ASSERT_GT(pf, 6);
  // p: a fracture point keeping only its bonds along x (2D, collinear) or in its z plane
  // (3D, coplanar); q: a fracture point keeping one bond; r: an interior point keeping none.
  const Family& fam = s.family;
  const Index p = ff.fracture_points()[pf / 2];
  const Index q = ff.fracture_points()[pf / 2 + 3];
  const Index r = dim == 2 ? 7 * 10 + 1 : 5 * 25 + 2 * 5 + 2;
  std::vector<std::uint8_t> broken = fam.precut;
  for (Index b = fam.begin(r); b < fam.end(r); ++b) break_pair(fam, broken, b);
  Index kept = 0;
  for (Index b = fam.begin(p); b < fam.end(p); ++b) {
    // y offset (2D) or z offset (3D) of the neighbour.
    const double off = s.points.x[fam.neighbors[b] * dim + dim - 1] - s.points.x[p * dim + dim - 1];
    if (std::abs(off) > 1e-12 * d) {
      break_pair(fam, broken, b);
    } else if (!broken[b]) {
      ++kept;
    }
  }
  EXPECT_GE(kept, dim) << "more than dim unbroken bonds, but not spanning";
  Index one = -1;
  for (Index b = fam.begin(q); b < fam.end(q); ++b) {
    if (one < 0 && !broken[b]) {
      one = b;
      continue;
    }
    break_pair(fam, broken, b);
  }
  ASSERT_GE(one, 0);
  const std::vector<Index> hanging = {p, q, r};

  ppm::material::CorrespondenceElastic ce;
  ce.moduli = {.bulk = 8.0e6, .shear = 3.0e6};
  if (neo) ce.strain = ppm::material::StrainMeasure::neo_hookean;
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.family_options;
  ppm::physics::Mechanics mech(s.points, s.family, {{ce, {}}}, std::vector<std::int32_t>(np, 0),
                               mo);
  mech.update_bonds(broken);
  std::vector<double> u = opening(s, {4.5 * d, 3.5 * d, 2.5 * d},
                                  {0.0, dim == 2 ? 1.0 : 0.0, dim == 3 ? 1.0 : 0.0}, 1e-3 * d);
  const auto du = random_vector(nd, -5e-5 * d, 5e-5 * d, 71);
  for (Index c = 0; c < nd; ++c) u[c] += du[c];
  // Loads: bulk sp0 + slope eps_v(u); fracture q(a(u)) of the kept water (as in (8)).
  std::vector<double> mass(pf), raw(pf);
  for (Index f = 0; f < pf; ++f) mass[f] = ff.fracture_mass_density(f, -2e4, 0.8e-3 * d);
  std::vector<double> grad(nb * dim), qf(np, 0.0), dq(np, 0.0);
  ff.aperture_gradient(grad);
  const auto sp0 = random_vector(np, -3e4, -1e4, 73);
  const auto slope = random_vector(np, 1e5, 3e5, 79);
  std::vector<double> fgrad(np * dim * dim), spu(np);
  auto load_at = [&](const std::vector<double>& uu) {
    ff.aperture(uu, raw);
    for (Index f = 0; f < pf; ++f) {
      const double a = ff.flow_aperture(raw[f]);
      const auto res = ff.undrained_fracture(f, {mass[f], 20.0, -1e4, 0.0}, a, -2e4);
      qf[ff.fracture_points()[f]] = res.load;
      dq[ff.fracture_points()[f]] = res.d_load_d_aperture * ff.flow_aperture_slope(raw[f]);
    }
    mech.deformation_gradient(uu, fgrad);
    for (Index i = 0; i < np; ++i) {
      double ev = 0.0;
      for (int a = 0; a < dim; ++a) ev += fgrad[i * dim * dim + a * (dim + 1)] - 1.0;
      spu[i] = sp0[i] + slope[i] * ev;
    }
  };
  load_at(u);
  const std::vector<std::uint8_t> no_flags(nb, 0);
  const auto& flags = neo ? no_flags : crossing ? ff.crossing_load_bonds() : ff.gamma_force();
  // The test has teeth: the hanging points p and q have flagged bonds with a sloped load.
  for (const Index k : {p, q}) {
    Index flagged = 0;
    for (Index b = fam.begin(k); b < fam.end(k); ++b) flagged += flags[b] != 0;
    if (!neo) {
      EXPECT_GT(flagged, 0) << "point " << k;
    }
  }
  EXPECT_NE(dq[p], 0.0);

  // (a) No water force on any bond of a hanging point; elsewhere there is one.
  const std::vector<double> spf = spu, qff = qf;
  const ppm::physics::WaterLoad load{spf, {}, flags, qff};
  std::vector<double> eff(nb * dim), tot(nb * dim);
  mech.bond_pair_forces(u, eff);
  mech.bond_total_pair_forces(u, load, tot);
  double water_elsewhere = 0.0;
  for (Index i = 0; i < np; ++i) {
    const bool h_i = std::find(hanging.begin(), hanging.end(), i) != hanging.end();
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      const bool h_j = std::find(hanging.begin(), hanging.end(), j) != hanging.end();
      for (int c = 0; c < dim; ++c) {
        const double w = tot[b * dim + c] - eff[b * dim + c];
        if (h_i || h_j) {
          EXPECT_EQ(w, 0.0) << "bond " << i << " -> " << j;
        } else {
          water_elsewhere = std::max(water_elsewhere, std::abs(w));
        }
      }
    }
  }
  EXPECT_GT(water_elsewhere, 0.0);
  // (b) The residual of a hanging point is its dry (spring) residual, bitwise.
  std::vector<double> fwet(nd), fdry(nd);
  mech.internal_force(u, load, fwet);
  mech.internal_force(u, ppm::physics::WaterLoad{}, fdry);
  for (const Index k : hanging)
    for (int c = 0; c < dim; ++c) EXPECT_EQ(fwet[k * dim + c], fdry[k * dim + c]) << "point " << k;
  for (int c = 0; c < dim; ++c) EXPECT_EQ(fwet[r * dim + c], 0.0) << "isolated point";
  EXPECT_NE(fdry[p * dim], 0.0) << "p's springs carry load";

  // (c) Tangent with both slopes against central differences.
  CsrMatrix k = mech.tangent_pattern();
  ppm::physics::WaterLoad w{spf, slope, flags, qff};
  w.d_fracture_saturation_pressure_d_aperture = dq;
  w.fracture_aperture_gradient = grad;
  mech.tangent(u, w, k);
  const auto kd = dense(k);
  double err = 0.0, kmax = 0.0;
  for (const double v : kd) kmax = std::max(kmax, std::abs(v));
  err = central_difference_error(u, 1e-7 * d, kd, [&](const auto& at, auto& f) {
    load_at(at);
    mech.internal_force(at, ppm::physics::WaterLoad{spu, {}, flags, qf}, f);
  });
  EXPECT_LT(err / kmax, 1e-6) << "dim " << dim
                              << (neo        ? " neo-Hookean"
                                  : crossing ? " crossing"
                                             : " gamma_force");
  ::testing::Test::RecordProperty("hanging_tangent_error_" + std::to_string(dim) + "d" +
                                      (neo        ? "_neo_hookean"
                                       : crossing ? "_crossing"
                                                  : ""),
                                  sci(err / kmax));
}

TEST(HangingPointWater, NoWaterForceAndTangentMatchesCentralDifferences2D) {
  check_hanging_points(2, false);
  check_hanging_points(2, true);
  check_hanging_points(2, false, true);
}
TEST(HangingPointWater, NoWaterForceAndTangentMatchesCentralDifferences3D) {
  check_hanging_points(3, false);
  check_hanging_points(3, true);
  check_hanging_points(3, false, true);
}

}  // namespace
