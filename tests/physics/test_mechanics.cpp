// Mechanics operator: exactness for affine fields, equivalence of the two models under
// isotropic strain (33), zero-energy modes and the stabilization, tangent against central
// differences, symmetry, f_int = dE/du, the zero-total-stress state (design §6.1),
// degenerate points, and the plane-strain constants. Sign convention as in
// mechanics.hpp: f_int = -sum_j (T_ij - T_ji) V_i V_j = dE/du, tension positive.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "material/elastic.hpp"
#include "physics/mechanics.hpp"

namespace {

using ppm::Index;
using ppm::discretization::Family;
using ppm::discretization::FamilyOptions;
using ppm::discretization::Points;
using ppm::linalg::CsrMatrix;
using ppm::material::CorrespondenceElastic;
using ppm::material::ElasticModuli;
using ppm::material::Influence;
using ppm::material::OrdinaryElastic;
using ppm::material::StrainMeasure;
using ppm::physics::Mechanics;
using ppm::physics::MechanicsMaterial;
using ppm::physics::MechanicsOptions;
using ppm::physics::WaterLoad;

const ElasticModuli kModuli{.bulk = 8.0e6, .shear = 3.0e6};

struct Scene {
  Points points;
  FamilyOptions family_options;
  Family family;
  double delta = 0.0;
  std::size_t stencil = 0;
};

/// Lattice block n[0] x n[1] (x n[2]) with spacing d, x = d * lattice index.
Scene make_scene(int dim, std::array<int, 3> n, double d, double m,
                 std::array<bool, 3> periodic = {false, false, false}) {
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
  s.family_options.periodic = periodic;
  s.family = ppm::discretization::build_families(p, s.family_options);
  s.delta = m * d;
  s.stencil = ppm::discretization::family_stencil(dim, m).size();
  return s;
}

MechanicsOptions options(const Scene& s, int threads = 1) {
  MechanicsOptions o;
  o.horizon = s.delta;
  o.family = s.family_options;
  o.threads = threads;
  return o;
}

MechanicsMaterial correspondence(double gs, StrainMeasure strain = StrainMeasure::small,
                                 Influence influence = Influence::constant,
                                 std::array<double, 9> sigma0 = {}) {
  CorrespondenceElastic c;
  c.moduli = kModuli;
  c.stabilization = gs;
  c.strain = strain;
  c.influence = influence;
  return MechanicsMaterial{c, sigma0};
}

MechanicsMaterial ordinary(Influence influence = Influence::constant,
                           std::array<double, 9> sigma0 = {}) {
  OrdinaryElastic o;
  o.moduli = kModuli;
  o.influence = influence;
  return MechanicsMaterial{o, sigma0};
}

Mechanics make(const Scene& s, std::vector<MechanicsMaterial> mats,
               std::vector<std::int32_t> mat_of = {}, int threads = 1) {
  if (mat_of.empty()) mat_of.assign(s.points.size(), 0);
  return Mechanics(s.points, s.family, std::move(mats), std::move(mat_of), options(s, threads));
}

bool full_family(const Scene& s, Index i) {
  return static_cast<std::size_t>(s.family.end(i) - s.family.begin(i)) == s.stencil;
}

/// Full family, and every neighbour too (the stencil of f_int is 2 delta).
bool deep_interior(const Scene& s, Index i) {
  if (!full_family(s, i)) return false;
  for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
    if (!full_family(s, s.family.neighbors[b])) return false;
  }
  return true;
}

std::vector<double> affine(const Scene& s, const double* h) {
  const int dim = s.points.dim;
  std::vector<double> u(s.points.size() * dim, 0.0);
  for (Index i = 0; i < s.points.size(); ++i)
    for (int a = 0; a < dim; ++a)
      for (int c = 0; c < dim; ++c) u[i * dim + a] += h[a * dim + c] * s.points.x[i * dim + c];
  return u;
}

std::vector<double> random_vector(std::size_t n, double amplitude, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> dist(-1.0, 1.0);
  std::vector<double> v(n);
  for (double& x : v) x = amplitude * dist(gen);
  return v;
}

std::array<double, 9> symmetric_stress(int dim, double scale, unsigned seed) {
  const auto r = random_vector(9, scale, seed);
  std::array<double, 9> s{};
  for (int a = 0; a < dim; ++a)
    for (int c = 0; c < dim; ++c) s[a * dim + c] = 0.5 * (r[a * 3 + c] + r[c * 3 + a]);
  return s;
}

void break_bond(const Family& f, std::vector<std::uint8_t>& broken, Index b) {
  broken[b] = 1;
  broken[f.reverse[b]] = 1;
}

std::vector<double> dense(const CsrMatrix& k) {
  std::vector<double> d(k.rows * k.rows, 0.0);
  for (Index r = 0; r < k.rows; ++r)
    for (Index p = k.row_ptr[r]; p < k.row_ptr[r + 1]; ++p) d[r * k.rows + k.col[p]] = k.val[p];
  return d;
}

std::vector<double> force(const Mechanics& m, const std::vector<double>& u,
                          const WaterLoad& w = {}) {
  std::vector<double> f(u.size());
  m.internal_force(u, w, f);
  return f;
}

std::vector<double> assembled(const Mechanics& m, const std::vector<double>& u,
                              const WaterLoad& w = {}) {
  CsrMatrix k = m.tangent_pattern();
  m.tangent(u, w, k);
  return dense(k);
}

double max_abs(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s = std::max(s, std::abs(x));
  return s;
}

/// max |K - K_fd| / max |K| by central differences of f_int, over every column (so
/// entries missing from the pattern are caught too).
double tangent_error(const Mechanics& m, std::vector<double> u, const WaterLoad& w, double h) {
  const std::vector<double> kd = assembled(m, u, w);
  const Index n = static_cast<Index>(u.size());
  std::vector<double> fp(n), fm(n);
  double err = 0.0;
  for (Index c = 0; c < n; ++c) {
    const double u0 = u[c];
    u[c] = u0 + h;
    m.internal_force(u, w, fp);
    u[c] = u0 - h;
    m.internal_force(u, w, fm);
    u[c] = u0;
    for (Index r = 0; r < n; ++r) {
      err = std::max(err, std::abs((fp[r] - fm[r]) / (2.0 * h) - kd[r * n + c]));
    }
  }
  return err / max_abs(kd);
}

/// max |f - dE/du| / max |f| by central differences of stored_energy.
double gradient_error(const Mechanics& m, std::vector<double> u, double h) {
  const std::vector<double> f = force(m, u);
  double err = 0.0;
  for (std::size_t c = 0; c < u.size(); ++c) {
    const double u0 = u[c];
    u[c] = u0 + h;
    const double ep = m.stored_energy(u);
    u[c] = u0 - h;
    const double em = m.stored_energy(u);
    u[c] = u0;
    err = std::max(err, std::abs((ep - em) / (2.0 * h) - f[c]));
  }
  return err / max_abs(f);
}

// ---------------------------------------------------------------------------------------
// (1) Affine fields: F = I + H, theta = tr H, f_int = 0 in the deep interior, R = 0.

void check_affine(int dim, std::array<int, 3> n, double m) {
  const double d = 0.01;
  const Scene s = make_scene(dim, n, d, m);
  const auto hv = random_vector(9, 1e-3, 7);
  double h[9] = {};
  for (int a = 0; a < dim; ++a)
    for (int c = 0; c < dim; ++c) h[a * dim + c] = hv[a * 3 + c];
  const std::vector<double> u = affine(s, h);
  const Index np = s.points.size();
  const auto sigma0 = symmetric_stress(dim, 1e4, 3);

  const Mechanics corr =
      make(s, {correspondence(1.0, StrainMeasure::small, Influence::linear, sigma0)});
  std::vector<double> f(np * dim * dim);
  corr.deformation_gradient(u, f);
  int checked = 0;
  for (Index i = 0; i < np; ++i) {
    if (!full_family(s, i)) continue;
    ++checked;
    for (int a = 0; a < dim; ++a)
      for (int c = 0; c < dim; ++c) {
        EXPECT_NEAR(f[i * dim * dim + a * dim + c], (a == c ? 1.0 : 0.0) + h[a * dim + c], 1e-12);
      }
  }
  EXPECT_GT(checked, 0);

  // R = 0: the energy density is the continuum one, stabilization adds nothing.
  std::vector<double> w(np);
  corr.energy_density(u, w);
  double eps[9], tr = 0.0;
  for (int a = 0; a < dim; ++a) {
    for (int c = 0; c < dim; ++c) eps[a * dim + c] = 0.5 * (h[a * dim + c] + h[c * dim + a]);
    tr += eps[a * dim + a];
  }
  const double lambda = kModuli.lame_lambda(), mu = kModuli.shear;
  double w_exact = 0.5 * lambda * tr * tr;
  for (int x = 0; x < dim * dim; ++x) w_exact += mu * eps[x] * eps[x] + sigma0[x] * eps[x];
  for (Index i = 0; i < np; ++i) {
    if (!full_family(s, i)) continue;
    EXPECT_NEAR(w[i] / w_exact, 1.0, 1e-10) << "point " << i;
  }

  const Mechanics ord = make(s, {ordinary(Influence::linear, sigma0)});
  // theta = tr H to first order in H (e = |Y| - |xi| is nonlinear): the odd part
  // (theta(H) - theta(-H)) / 2 at |H| ~ 1e-6 leaves O(|H|^2) ~ 1e-12 relative.
  {
    double hs[9], hm[9];
    for (int x = 0; x < 9; ++x) {
      hs[x] = 1e-3 * h[x];
      hm[x] = -hs[x];
    }
    std::vector<double> tp(np), tm(np);
    ord.dilatation(affine(s, hs), tp);
    ord.dilatation(affine(s, hm), tm);
    for (Index i = 0; i < np; ++i) {
      if (!full_family(s, i)) continue;
      EXPECT_NEAR(0.5 * (tp[i] - tm[i]) / (1e-3 * tr), 1.0, 1e-10);
    }
  }

  for (const Mechanics* mech : {&corr, &ord}) {
    const std::vector<double> fi = force(*mech, u);
    const double ref = max_abs(fi);
    ASSERT_GT(ref, 0.0);  // the surface carries the traction
    int interior = 0;
    for (Index i = 0; i < np; ++i) {
      if (!deep_interior(s, i)) continue;
      ++interior;
      for (int a = 0; a < dim; ++a) EXPECT_LT(std::abs(fi[i * dim + a]), 1e-11 * ref);
    }
    EXPECT_GT(interior, 0);
  }
}

TEST(MechanicsAffine, ExactKinematicsAndEquilibrium2D) {
  check_affine(2, {20, 19, 1}, 3.0);
}
TEST(MechanicsAffine, ExactKinematicsAndEquilibrium3D) {
  check_affine(3, {13, 13, 12}, 2.0);
}
TEST(MechanicsAffine, ExactKinematics3DHorizon305) {
  const double d = 0.02;
  const Scene s = make_scene(3, {9, 9, 9}, d, 3.05);
  const double h[9] = {1e-3, 2e-4, -3e-4, 5e-4, -7e-4, 1e-4, 2e-4, 3e-4, 4e-4};
  const std::vector<double> u = affine(s, h);
  const Mechanics corr = make(s, {correspondence(1.0)});
  std::vector<double> f(s.points.size() * 9);
  corr.deformation_gradient(u, f);
  int checked = 0;
  for (Index i = 0; i < s.points.size(); ++i) {
    if (!full_family(s, i)) continue;
    ++checked;
    for (int x = 0; x < 9; ++x) EXPECT_NEAR(f[i * 9 + x], (x % 4 == 0 ? 1.0 : 0.0) + h[x], 1e-12);
  }
  EXPECT_EQ(checked, 27);
}

// ---------------------------------------------------------------------------------------
// (2) Isotropic strain: correspondence and ordinary force states agree bond by bond (33).

void check_isotropic_equivalence(int dim, std::array<int, 3> n, double m) {
  const Scene s = make_scene(dim, n, 0.01, m);
  const double e = 2e-4;
  double h[9] = {};
  for (int a = 0; a < dim; ++a) h[a * dim + a] = e;
  const std::vector<double> u = affine(s, h);
  std::array<double, 9> sigma0{};
  for (int a = 0; a < dim; ++a) sigma0[a * dim + a] = -3.0e3;  // isotropic initial stress
  const Mechanics corr =
      make(s, {correspondence(1.0, StrainMeasure::small, Influence::constant, sigma0)});
  const Mechanics ord = make(s, {ordinary(Influence::constant, sigma0)});
  const Index nb = s.family.num_bonds();
  std::vector<double> pc(nb * dim), po(nb * dim);
  corr.bond_pair_forces(u, pc);
  ord.bond_pair_forces(u, po);
  const double ref = max_abs(pc);
  ASSERT_GT(ref, 0.0);
  int bonds = 0;
  for (Index i = 0; i < s.points.size(); ++i) {
    if (!full_family(s, i)) continue;
    for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
      if (!full_family(s, s.family.neighbors[b])) continue;
      ++bonds;
      for (int a = 0; a < dim; ++a) EXPECT_NEAR(pc[b * dim + a], po[b * dim + a], 1e-10 * ref);
    }
  }
  EXPECT_GT(bonds, 100);
}

TEST(MechanicsEquivalence, IsotropicStrainBondByBond2D) {
  check_isotropic_equivalence(2, {15, 15, 1}, 3.0);
}
TEST(MechanicsEquivalence, IsotropicStrainBondByBond3D) {
  check_isotropic_equivalence(3, {10, 10, 10}, 3.05);
}

// ---------------------------------------------------------------------------------------
// (3) Checkerboard mode of a periodic block: zero energy without stabilization.

void check_checkerboard(int dim, std::array<int, 3> n, double m) {
  const Scene s = make_scene(dim, n, 0.01, m, {true, true, dim == 3});
  const Index np = s.points.size();
  const double v[3] = {1e-4, -0.7e-4, 0.4e-4};
  std::vector<double> u(np * dim);
  for (Index i = 0; i < np; ++i) {
    std::int64_t parity = 0;
    for (int a = 0; a < dim; ++a) parity += s.points.lattice[i * dim + a];
    for (int a = 0; a < dim; ++a) u[i * dim + a] = (parity % 2 == 0 ? 1.0 : -1.0) * v[a];
  }
  const Mechanics with = make(s, {correspondence(1.0)});
  const Mechanics without = make(s, {correspondence(0.0)});
  const double e_with = with.stored_energy(u);
  const double e_without = without.stored_energy(u);
  EXPECT_GT(e_with, 0.0);
  EXPECT_LT(std::abs(e_without), 1e-12 * e_with);

  auto product = [&](const Mechanics& mech) {
    CsrMatrix k = mech.tangent_pattern();
    mech.tangent(std::vector<double>(np * dim, 0.0), {}, k);
    std::vector<double> ku(np * dim);
    k.multiply(u, ku);
    return ku;
  };
  const auto ku_with = product(with);
  const auto ku_without = product(without);
  const double norm = max_abs(ku_with);
  EXPECT_GT(norm, 0.0);
  EXPECT_LT(max_abs(ku_without), 1e-12 * norm);
  // Quadratic energy: u.K u = 2 E.
  double uku = 0.0;
  for (Index c = 0; c < np * dim; ++c) uku += u[c] * ku_with[c];
  EXPECT_NEAR(uku / (2.0 * e_with), 1.0, 1e-10);
}

TEST(MechanicsStabilization, CheckerboardPeriodic2D) {
  check_checkerboard(2, {10, 10, 1}, 3.0);
}
TEST(MechanicsStabilization, CheckerboardPeriodic3D) {
  check_checkerboard(3, {8, 8, 8}, 2.0);
}

// ---------------------------------------------------------------------------------------
// (4) Tangent against central differences: broken bonds, free surfaces, a degenerate
// point, initial stress and a water load.

struct TangentCase {
  int dim;
  int model;  // 0 correspondence, 1 ordinary, 2 mixed (alternating points)
  StrainMeasure strain;
  Influence influence;
};

struct Damaged {
  Scene scene;
  std::vector<std::uint8_t> broken;
  Index degenerate_point = -1;
};

Damaged damaged_scene(int dim) {
  Damaged out;
  out.scene = dim == 2 ? make_scene(2, {7, 6, 1}, 0.01, 3.0) : make_scene(3, {5, 5, 4}, 0.01, 2.0);
  const Family& f = out.scene.family;
  out.broken.assign(f.num_bonds(), 0);
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> dist(0.0, 1.0);
  for (Index b = 0; b < f.num_bonds(); ++b) {
    if (b < f.reverse[b] && dist(gen) < 0.12) break_bond(f, out.broken, b);
  }
  // One point keeps a single bond: degenerate shape tensor.
  const Index p = out.scene.points.size() / 2 + 1;
  for (Index b = f.begin(p) + 1; b < f.end(p); ++b) break_bond(f, out.broken, b);
  out.broken[f.begin(p)] = 0;
  out.broken[f.reverse[f.begin(p)]] = 0;
  out.degenerate_point = p;
  return out;
}

Mechanics case_mechanics(const Damaged& dm, const TangentCase& tc) {
  const int dim = tc.dim;
  const auto sigma0 = symmetric_stress(dim, 2.0e5, 5);
  std::vector<MechanicsMaterial> mats;
  std::vector<std::int32_t> mat_of(dm.scene.points.size(), 0);
  if (tc.model == 0) {
    mats = {correspondence(1.0, tc.strain, tc.influence, sigma0)};
  } else if (tc.model == 1) {
    mats = {ordinary(tc.influence, sigma0)};
  } else {
    mats = {correspondence(0.7, tc.strain, tc.influence, sigma0), ordinary(tc.influence, sigma0)};
    for (std::size_t i = 0; i < mat_of.size(); ++i) mat_of[i] = static_cast<std::int32_t>(i % 2);
  }
  Mechanics m = make(dm.scene, std::move(mats), std::move(mat_of));
  const auto& deg = m.update_bonds(dm.broken);
  EXPECT_TRUE(std::find(deg.points.begin(), deg.points.end(), dm.degenerate_point) !=
              deg.points.end());
  return m;
}

class MechanicsTangent : public ::testing::TestWithParam<TangentCase> {};

TEST_P(MechanicsTangent, MatchesCentralDifferences) {
  const TangentCase tc = GetParam();
  const Damaged dm = damaged_scene(tc.dim);
  const Mechanics m = case_mechanics(dm, tc);
  const Index np = dm.scene.points.size();
  const double d = dm.scene.points.spacing;
  const std::vector<double> u = random_vector(np * tc.dim, 0.02 * d, 17);
  const std::vector<double> sp = random_vector(np, 3.0e5, 19);
  const WaterLoad water{sp};
  EXPECT_LT(tangent_error(m, u, water, 1e-7 * d), 1e-6);
  EXPECT_LT(tangent_error(m, u, {}, 1e-7 * d), 1e-6);
}

TEST_P(MechanicsTangent, ForceIsEnergyGradient) {
  const TangentCase tc = GetParam();
  const Damaged dm = damaged_scene(tc.dim);
  const Mechanics m = case_mechanics(dm, tc);
  const double d = dm.scene.points.spacing;
  const std::vector<double> u = random_vector(dm.scene.points.size() * tc.dim, 0.02 * d, 23);
  EXPECT_LT(gradient_error(m, u, 1e-6 * d), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(
    Models, MechanicsTangent,
    ::testing::Values(TangentCase{2, 0, StrainMeasure::small, Influence::constant},
                      TangentCase{2, 0, StrainMeasure::neo_hookean, Influence::linear},
                      TangentCase{2, 1, StrainMeasure::small, Influence::gaussian},
                      TangentCase{2, 2, StrainMeasure::neo_hookean, Influence::constant},
                      TangentCase{3, 0, StrainMeasure::small, Influence::linear},
                      TangentCase{3, 0, StrainMeasure::neo_hookean, Influence::constant},
                      TangentCase{3, 1, StrainMeasure::small, Influence::constant},
                      TangentCase{3, 2, StrainMeasure::small, Influence::gaussian}));

// ---------------------------------------------------------------------------------------
// (5) Symmetric tangent on a cracked, non-periodic block (hyperelastic, no water).

TEST(MechanicsTangentSymmetry, CrackedBlock) {
  const double d = 0.01;
  const Scene s = make_scene(2, {14, 12, 1}, d, 3.0);
  const Family& f = s.family;
  std::vector<std::uint8_t> broken(f.num_bonds(), 0);
  // Crack: the segment x = 6.5 d, y < 6.2 d.
  const double xc = 6.5 * d, yc = 6.2 * d;
  for (Index i = 0; i < s.points.size(); ++i) {
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      const Index j = f.neighbors[b];
      const double* xi = s.points.coords(i);
      const double* xj = s.points.coords(j);
      if ((xi[0] - xc) * (xj[0] - xc) >= 0.0) continue;
      const double t = (xc - xi[0]) / (xj[0] - xi[0]);
      if (xi[1] + t * (xj[1] - xi[1]) < yc) broken[b] = 1;
    }
  }
  const auto sigma0 = symmetric_stress(2, 1.0e5, 29);
  const std::vector<double> u = random_vector(s.points.size() * 2, 0.01 * d, 31);
  for (const auto& mat :
       {correspondence(1.0, StrainMeasure::small, Influence::constant, sigma0),
        correspondence(1.0, StrainMeasure::neo_hookean, Influence::linear, sigma0),
        ordinary(Influence::constant, sigma0)}) {
    Mechanics m = make(s, {mat});
    m.update_bonds(broken);
    const std::vector<double> k = assembled(m, u);
    const Index n = static_cast<Index>(u.size());
    double asym = 0.0;
    for (Index r = 0; r < n; ++r)
      for (Index c = 0; c < r; ++c) asym = std::max(asym, std::abs(k[r * n + c] - k[c * n + r]));
    EXPECT_LT(asym, 1e-12 * max_abs(k));
  }
}

// ---------------------------------------------------------------------------------------
// (7) sigma0 = S p 1 in an intact free body: total forces cancel bond by bond.

TEST(MechanicsWater, ZeroTotalStressCancels2D) {
  const Scene s = make_scene(2, {12, 10, 1}, 0.01, 3.0);
  const double spw = -4.0e4;  // suction: S p < 0
  const std::array<double, 9> sigma0{spw, 0.0, 0.0, spw};
  const std::vector<double> sp(s.points.size(), spw);
  const std::vector<double> u(s.points.size() * 2, 0.0);
  for (const auto& mat :
       {correspondence(1.0, StrainMeasure::small, Influence::linear, sigma0),
        correspondence(1.0, StrainMeasure::neo_hookean, Influence::constant, sigma0)}) {
    const Mechanics m = make(s, {mat});
    const Index nb = s.family.num_bonds();
    std::vector<double> eff(nb * 2), tot(nb * 2);
    m.bond_pair_forces(u, eff);
    m.bond_total_pair_forces(u, WaterLoad{sp}, tot);
    const double ref = max_abs(eff);
    ASSERT_GT(ref, 0.0);
    EXPECT_LT(max_abs(tot), 1e-13 * ref);
    const std::vector<double> dry = force(m, u);
    EXPECT_LT(max_abs(force(m, u, WaterLoad{sp})), 1e-13 * max_abs(dry));
  }
}

// Neo-Hookean with sigma0 = S p 1: a rigid rotation keeps the cancellation exact at every
// point, surface included (P = Q sigma0 and J F^-T = Q).
TEST(MechanicsWater, ZeroTotalStressUnderRigidRotation3D) {
  const Scene s = make_scene(3, {6, 5, 5}, 0.01, 2.0);
  const double spw = 2.5e4;
  const std::array<double, 9> sigma0{spw, 0, 0, 0, spw, 0, 0, 0, spw};
  const double a = 0.5;  // about the z axis
  const double h[9] = {
      std::cos(a) - 1.0, -std::sin(a), 0.0, std::sin(a), std::cos(a) - 1.0, 0.0, 0.0, 0.0, 0.0};
  const std::vector<double> u = affine(s, h);
  const std::vector<double> sp(s.points.size(), spw);
  const Mechanics m =
      make(s, {correspondence(1.0, StrainMeasure::neo_hookean, Influence::constant, sigma0)});
  const Index nb = s.family.num_bonds();
  std::vector<double> eff(nb * 3), tot(nb * 3);
  m.bond_pair_forces(u, eff);
  m.bond_total_pair_forces(u, WaterLoad{sp}, tot);
  EXPECT_LT(max_abs(tot), 1e-12 * max_abs(eff));
}

// ---------------------------------------------------------------------------------------
// (8) Degenerate points: finite forces and tangent, reported.

TEST(MechanicsDegenerate, SingleBondAndIsolatedPoints) {
  const Scene s = make_scene(2, {9, 9, 1}, 0.01, 3.0);
  const Family& f = s.family;
  std::vector<std::uint8_t> broken(f.num_bonds(), 0);
  const Index p = 40, q = 10;  // p keeps one bond, q keeps none
  for (Index b = f.begin(p) + 1; b < f.end(p); ++b) break_bond(f, broken, b);
  for (Index b = f.begin(q); b < f.end(q); ++b) break_bond(f, broken, b);
  Mechanics m = make(s, {correspondence(1.0, StrainMeasure::neo_hookean)});
  const auto& deg = m.update_bonds(broken);
  EXPECT_TRUE(std::find(deg.points.begin(), deg.points.end(), p) != deg.points.end());
  EXPECT_TRUE(std::find(deg.points.begin(), deg.points.end(), q) != deg.points.end());
  const std::vector<double> u = random_vector(s.points.size() * 2, 1e-4, 41);
  const std::vector<double> sp = random_vector(s.points.size(), 1e4, 43);
  const std::vector<double> fi = force(m, u, WaterLoad{sp});
  for (double x : fi) EXPECT_TRUE(std::isfinite(x));
  const std::vector<double> k = assembled(m, u, WaterLoad{sp});
  for (double x : k) ASSERT_TRUE(std::isfinite(x));
  // The degenerate point's single bond is a spring: pulling it apart resists.
  const Index j = f.neighbors[f.begin(p)];
  std::vector<double> pull(s.points.size() * 2, 0.0);
  for (int a = 0; a < 2; ++a)
    pull[p * 2 + a] = -1e-5 * (s.points.x[j * 2 + a] - s.points.x[p * 2 + a]);
  const std::vector<double> fp = force(m, pull);
  double along = 0.0;
  for (int a = 0; a < 2; ++a) along += fp[p * 2 + a] * pull[p * 2 + a];
  EXPECT_GT(along, 0.0);
  // The isolated point (no bond, dry) feels no effective force.
  const std::vector<double> fdry = force(m, u);
  EXPECT_EQ(fdry[q * 2], 0.0);
  EXPECT_EQ(fdry[q * 2 + 1], 0.0);
  EXPECT_LT(gradient_error(m, u, 1e-9), 1e-6);
}

// ---------------------------------------------------------------------------------------
// (9) Plane-strain constants and the ordinary model's energy.

void check_uniaxial(int dim, std::array<int, 3> n, double m) {
  const Scene s = make_scene(dim, n, 0.01, m);
  const double e = 1e-4;
  double h[9] = {};
  h[0] = e;
  const std::vector<double> u = affine(s, h);
  const Mechanics corr = make(s, {correspondence(1.0)});
  std::vector<double> p(s.points.size() * dim * dim);
  corr.stress(u, p);
  const double lambda = kModuli.lame_lambda(), mu = kModuli.shear;
  for (Index i = 0; i < s.points.size(); ++i) {
    if (!full_family(s, i)) continue;
    const double* pi = p.data() + i * dim * dim;
    for (int a = 0; a < dim; ++a)
      for (int c = 0; c < dim; ++c) {
        const double expected = a != c ? 0.0 : (a == 0 ? (lambda + 2.0 * mu) * e : lambda * e);
        EXPECT_NEAR(pi[a * dim + c], expected, 1e-10 * (lambda + 2.0 * mu) * e);
      }
  }
}

TEST(MechanicsConstants, UniaxialStressPlaneStrain2D) {
  check_uniaxial(2, {13, 13, 1}, 3.0);
}
TEST(MechanicsConstants, UniaxialStress3D) {
  check_uniaxial(3, {9, 9, 9}, 3.05);
}

/// Quadratic part of the ordinary energy density at an interior point for u = a B x:
/// (W(a) + W(-a)) / (2 a^2), which removes the odd orders of the finite-stretch expansion.
double ordinary_quadratic(const Scene& s, const Mechanics& m, const double* b, Index point) {
  const double a = 1e-5;
  const int dim = s.points.dim;
  double hp[9], hm[9];
  for (int x = 0; x < dim * dim; ++x) {
    hp[x] = a * b[x];
    hm[x] = -a * b[x];
  }
  std::vector<double> w(s.points.size());
  m.energy_density(affine(s, hp), w);
  const double wp = w[point];
  m.energy_density(affine(s, hm), w);
  return 0.5 * (wp + w[point]) / (a * a);
}

void check_ordinary_energy(int dim, std::array<int, 3> n, double m) {
  const Scene s = make_scene(dim, n, 0.01, m);
  Index centre = -1;
  for (Index i = 0; i < s.points.size(); ++i) {
    if (full_family(s, i)) {
      centre = i;
      break;
    }
  }
  ASSERT_GE(centre, 0);
  const Mechanics ord = make(s, {ordinary()});
  const double lambda = kModuli.lame_lambda(), mu = kModuli.shear;
  auto continuum = [&](const double* b) {  // 1/2 eps:C:eps, C the (plane-strain) isotropic law
    double tr = 0.0, bb = 0.0;
    for (int a = 0; a < dim; ++a) tr += b[a * dim + a];
    for (int x = 0; x < dim * dim; ++x) bb += b[x] * b[x];
    return 0.5 * lambda * tr * tr + mu * bb;
  };
  // Isotropic strain: exact.
  double iso[9] = {};
  for (int a = 0; a < dim; ++a) iso[a * dim + a] = 1.0;
  EXPECT_NEAR(ordinary_quadratic(s, ord, iso, centre) / continuum(iso), 1.0, 1e-10);
  // Orthonormal basis of symmetric strains: the trace of the quadratic form (its
  // rotational average) equals the continuum's; single deviatoric modes differ by the
  // lattice's cubic anisotropy.
  double sum_ord = 0.0, sum_cont = 0.0, worst = 0.0;
  const double r2 = 1.0 / std::sqrt(2.0);
  for (int a = 0; a < dim; ++a)
    for (int c = a; c < dim; ++c) {
      double b[9] = {};
      if (a == c) {
        b[a * dim + a] = 1.0;
      } else {
        b[a * dim + c] = r2;
        b[c * dim + a] = r2;
      }
      const double wo = ordinary_quadratic(s, ord, b, centre);
      const double wc = continuum(b);
      sum_ord += wo;
      sum_cont += wc;
      worst = std::max(worst, std::abs(wo / wc - 1.0));
    }
  EXPECT_NEAR(sum_ord / sum_cont, 1.0, 1e-10);
  ::testing::Test::RecordProperty("max_single_mode_deviation", std::to_string(worst));
  EXPECT_LT(worst, 0.15);
}

TEST(MechanicsConstants, OrdinaryEnergyDensityPlaneStrain2D) {
  check_ordinary_energy(2, {9, 9, 1}, 3.0);
}
TEST(MechanicsConstants, OrdinaryEnergyDensity3D) {
  check_ordinary_energy(3, {9, 9, 9}, 3.05);
}

// ---------------------------------------------------------------------------------------
// Thread count does not change results (per-point gathers).

TEST(MechanicsThreads, DeterministicAcrossThreadCounts) {
  const Damaged dm = damaged_scene(2);
  const auto sigma0 = symmetric_stress(2, 1e5, 3);
  std::vector<std::vector<double>> forces, tangents;
  for (int threads : {1, 2}) {
    Mechanics m =
        make(dm.scene, {correspondence(1.0, StrainMeasure::neo_hookean, Influence::linear, sigma0)},
             {}, threads);
    m.update_bonds(dm.broken);
    const std::vector<double> u = random_vector(dm.scene.points.size() * 2, 1e-4, 5);
    forces.push_back(force(m, u));
    tangents.push_back(assembled(m, u));
  }
  EXPECT_EQ(forces[0], forces[1]);
  EXPECT_EQ(tangents[0], tangents[1]);
}

// ---------------------------------------------------------------------------------------
// Tangent cache: after bonds break, a dry small-strain tangent re-assembles only the rows
// near the change, and equals a full assembly of the new bond state bitwise.

void check_tangent_cache(int dim) {
  const double d = 0.01;
  const Scene s = dim == 2 ? make_scene(2, {24, 20, 1}, d, 3.0) : make_scene(3, {10, 9, 8}, d, 2.0);
  const Family& f = s.family;
  const Index n = s.points.size();
  const auto sigma0 = symmetric_stress(dim, 1.0e5, 41);
  const auto mat = correspondence(1.0, StrainMeasure::small, Influence::linear, sigma0);
  std::vector<std::uint8_t> broken(f.num_bonds(), 0);
  Mechanics m = make(s, {mat});
  CsrMatrix k = m.tangent_pattern();
  m.tangent(random_vector(n * dim, 0.01 * d, 3), {}, k);
  EXPECT_EQ(m.tangent_points_assembled(), n);
  // A crack tip advancing: the bonds of one point and its right neighbour, and every bond
  // but one of a third point (degenerate: springs).
  const Index p = n / 2 + 2, q = p + 1, r = p + 3;
  for (Index b = f.begin(p); b < f.end(p); b += 2) break_bond(f, broken, b);
  for (Index b = f.begin(q); b < f.end(q); b += 3) break_bond(f, broken, b);
  for (Index b = f.begin(r) + 1; b < f.end(r); ++b) break_bond(f, broken, b);
  m.update_bonds(broken);
  ASSERT_FALSE(m.degenerate_points().points.empty());
  // The caller's copy may have been changed in place (Dirichlet rows): it is not read.
  std::fill(k.val.begin(), k.val.end(), std::numeric_limits<double>::quiet_NaN());
  m.tangent(random_vector(n * dim, 0.01 * d, 5), {}, k);
  EXPECT_GT(m.tangent_points_assembled(), 0);
  EXPECT_LT(m.tangent_points_assembled(), n / 2);
  Mechanics fresh = make(s, {mat});
  fresh.update_bonds(broken);
  CsrMatrix kf = fresh.tangent_pattern();
  fresh.tangent(random_vector(n * dim, 0.01 * d, 7), {}, kf);
  EXPECT_EQ(k.val, kf.val);
  // No change: every row from the cache.
  m.tangent(random_vector(n * dim, 0.01 * d, 9), {}, k);
  EXPECT_EQ(m.tangent_points_assembled(), 0);
  EXPECT_EQ(k.val, kf.val);
  // An undrained slope makes K depend on the water load: assembled in full.
  const std::vector<double> sp(n, 1.0e4), dsp(n, 2.0e6);
  WaterLoad w;
  w.saturation_pressure = sp;
  w.d_saturation_pressure_d_volumetric_strain = dsp;
  m.tangent(random_vector(n * dim, 0.01 * d, 9), w, k);
  EXPECT_EQ(m.tangent_points_assembled(), n);
  EXPECT_NE(k.val, kf.val);
  // The ordinary model's tangent moves with u: never cached.
  Mechanics o = make(s, {ordinary(Influence::constant, sigma0)});
  CsrMatrix ko = o.tangent_pattern();
  o.tangent(random_vector(n * dim, 0.01 * d, 3), {}, ko);
  o.tangent(random_vector(n * dim, 0.01 * d, 3), {}, ko);
  EXPECT_EQ(o.tangent_points_assembled(), n);
}

TEST(MechanicsTangentCache, RowsNearBrokenBondsEqualAFullAssemblyBitwise2D) {
  check_tangent_cache(2);
}

TEST(MechanicsTangentCache, RowsNearBrokenBondsEqualAFullAssemblyBitwise3D) {
  check_tangent_cache(3);
}

}  // namespace
