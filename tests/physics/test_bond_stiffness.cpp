// Bond-based delta-stencil stiffness (physics/bond_stiffness.hpp) and the pcg_bond
// solver on a 3D correspondence tangent: the stiffness is exactly symmetric, annihilates
// rigid translations and infinitesimal rotations, its quadratic form equals the
// linearized PMB energy summed bond by bond, broken bonds drop out, and it does not
// depend on the thread count; pcg_bond preconditioned by it converges to CHOLMOD's
// solution of the correspondence tangent on a small cracked 3D block, in fewer iterations
// than Jacobi-preconditioned CG.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "linalg/csr_matrix.hpp"
#include "linalg/linear_solver.hpp"
#include "linalg/preconditioned_cg.hpp"
#include "material/elastic.hpp"
#include "physics/bond_stiffness.hpp"
#include "physics/mechanics.hpp"

namespace {

using ppm::Index;
using ppm::discretization::Family;
using ppm::discretization::FamilyOptions;
using ppm::discretization::Points;
using ppm::linalg::CsrMatrix;

const ppm::material::ElasticModuli kModuli{.bulk = 8.0e6, .shear = 3.0e6};

struct Block {
  Points points;
  FamilyOptions options;
  Family family;
  double delta = 0.0;
};

Block make_block(int dim, int n, double d, double m) {
  Block s;
  s.points.dim = dim;
  s.points.spacing = d;
  const int nz = dim == 3 ? n : 1;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const std::int64_t idx[3] = {i, j, k};
        for (int a = 0; a < dim; ++a) {
          s.points.lattice.push_back(idx[a]);
          s.points.x.push_back(d * static_cast<double>(idx[a]));
        }
        s.points.volume.push_back(std::pow(d, dim));
        s.points.region.push_back(0);
      }
  s.options.horizon_ratio = m;
  s.family = ppm::discretization::build_families(s.points, s.options);
  s.delta = m * d;
  return s;
}

/// Pre-cut crack: bonds crossing the plane z = (n/2 - 1/2) d with both ends at x < n d / 2.
void cut_half_plane(Block& s, int n) {
  const double d = s.points.spacing, zc = (n / 2 - 0.5) * d, xc = 0.5 * n * d;
  s.family.precut.assign(s.family.num_bonds(), 0);
  for (Index i = 0; i < s.points.size(); ++i)
    for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
      const Index j = s.family.neighbors[b];
      const double* xi = s.points.coords(i);
      const double* xj = s.points.coords(j);
      if ((xi[2] - zc) * (xj[2] - zc) < 0.0 && xi[0] < xc && xj[0] < xc) s.family.precut[b] = 1;
    }
}

double quad_form(const CsrMatrix& k, const std::vector<double>& u) {
  std::vector<double> ku(u.size());
  k.multiply(u, ku);
  double s = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) s += u[i] * ku[i];
  return s;
}

class BondStiffness : public ::testing::TestWithParam<int> {};

TEST_P(BondStiffness, SymmetricRigidModesAndEnergy) {
  const int dim = GetParam();
  Block s = make_block(dim, dim == 2 ? 12 : 7, 1e-3, 3.0);
  const Index n = s.points.size();
  const double c = ppm::material::micromodulus(kModuli, dim, s.delta);
  std::vector<double> cm(n, c);
  for (Index i = 0; i < n; i += 3) cm[i] = 2.5 * c;  // two materials
  std::vector<std::uint8_t> broken(s.family.num_bonds(), 0);
  for (Index i = 0; i < n; ++i)
    for (Index b = s.family.begin(i); b < s.family.end(i); ++b)
      if ((i + s.family.neighbors[b]) % 5 == 0) broken[b] = 1;  // symmetric in (i, j)
  CsrMatrix k = ppm::physics::bond_stiffness_pattern(s.points, s.family);
  ppm::physics::bond_stiffness(s.points, s.family, s.options, broken, cm, k, 1);

  // Exact symmetry.
  for (Index r = 0; r < k.rows; ++r)
    for (Index q = k.row_ptr[r]; q < k.row_ptr[r + 1]; ++q)
      ASSERT_EQ(k.val[q], k.val[k.find(k.col[q], r)]) << r << " " << k.col[q];

  // Rigid translations and infinitesimal rotations: K r = 0 (relative to |K| |r|).
  double kmax = 0.0;
  for (double v : k.val) kmax = std::max(kmax, std::abs(v));
  std::vector<std::vector<double>> modes;
  for (int a = 0; a < dim; ++a) {
    std::vector<double> t(k.rows, 0.0);
    for (Index i = 0; i < n; ++i) t[i * dim + a] = 1.0;
    modes.push_back(t);
  }
  for (int a = 0; a < dim; ++a)
    for (int b = a + 1; b < dim; ++b) {
      std::vector<double> w(k.rows, 0.0);
      for (Index i = 0; i < n; ++i) {
        w[i * dim + a] = -s.points.coords(i)[b] / 1e-3;
        w[i * dim + b] = s.points.coords(i)[a] / 1e-3;
      }
      modes.push_back(w);
    }
  for (const auto& mode : modes) {
    std::vector<double> km(k.rows);
    k.multiply(mode, km);
    double mx = 0.0, scale = 0.0;
    for (Index r = 0; r < k.rows; ++r) {
      mx = std::max(mx, std::abs(km[r]));
      scale = std::max(scale, std::abs(mode[r]));
    }
    EXPECT_LT(mx, 1e-12 * kmax * scale * 200.0);
  }

  // u^T K u = 1/2 sum_i sum_j c_ij (xi . eta)^2 / |xi|^3 V_i V_j over unbroken bonds.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1e-6, 1e-6);
  std::vector<double> u(k.rows);
  for (double& v : u) v = uni(rng);
  double e = 0.0;
  for (Index i = 0; i < n; ++i)
    for (Index b = s.family.begin(i); b < s.family.end(i); ++b) {
      if (broken[b]) continue;
      const Index j = s.family.neighbors[b];
      double xe = 0.0, l2 = 0.0;
      for (int a = 0; a < dim; ++a) {
        const double xi = s.points.coords(j)[a] - s.points.coords(i)[a];
        xe += xi * (u[j * dim + a] - u[i * dim + a]);
        l2 += xi * xi;
      }
      e += 0.5 * 0.5 * (cm[i] + cm[j]) * xe * xe / (l2 * std::sqrt(l2)) * s.points.volume[i] *
           s.points.volume[j];
    }
  EXPECT_NEAR(quad_form(k, u), e, 1e-12 * e);

  // Thread count does not change the values.
  CsrMatrix k2 = ppm::physics::bond_stiffness_pattern(s.points, s.family);
  ppm::physics::bond_stiffness(s.points, s.family, s.options, broken, cm, k2, 2);
  EXPECT_EQ(k.val, k2.val);

  // Every bond broken: no stiffness left.
  std::vector<std::uint8_t> more(broken.size(), 1);
  CsrMatrix k3 = ppm::physics::bond_stiffness_pattern(s.points, s.family);
  ppm::physics::bond_stiffness(s.points, s.family, s.options, more, cm, k3, 1);
  for (double v : k3.val) EXPECT_EQ(v, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Dims, BondStiffness, ::testing::Values(2, 3));

TEST(PcgBond, ConvergesToCholmodOnCrackedCorrespondenceBlock3d) {
  const int n = 10;
  Block s = make_block(3, n, 1e-3, 3.0);
  cut_half_plane(s, n);
  const Index np = s.points.size();
  ppm::material::CorrespondenceElastic ce;
  ce.moduli = kModuli;
  ce.stabilization = 1.0;
  ppm::physics::MechanicsOptions mo;
  mo.horizon = s.delta;
  mo.family = s.options;
  mo.threads = 2;
  ppm::physics::Mechanics mech(s.points, s.family, {ppm::physics::MechanicsMaterial{ce, {}}},
                               std::vector<std::int32_t>(np, 0), mo);
  CsrMatrix a = mech.tangent_pattern();
  std::vector<double> u0(np * 3, 0.0);
  mech.tangent(u0, {}, a);

  // Bottom two layers clamped; a shear-and-tension traction on the top layer.
  std::vector<std::uint8_t> fixed(a.rows, 0);
  std::vector<double> b(a.rows, 0.0);
  for (Index i = 0; i < np; ++i) {
    const std::int64_t z = s.points.lattice[i * 3 + 2];
    for (int c = 0; c < 3; ++c) {
      if (z <= 1) fixed[i * 3 + c] = 1;
      if (z == n - 1) b[i * 3 + c] = c == 0 ? 1.0 : c == 2 ? 0.5 : 0.0;
    }
  }
  double diag = 0.0;
  for (Index r = 0; r < a.rows; ++r) diag += a.val[a.find(r, r)];
  diag /= static_cast<double>(a.rows);
  ppm::linalg::apply_dirichlet(a, fixed, diag);

  ppm::linalg::LinearSolverOptions o;
  o.rtol = 1e-10;
  o.threads = 2;
  auto direct = ppm::linalg::make_linear_solver(o);
  direct->factorize(a);
  std::vector<double> x_ref(a.rows), x(a.rows);
  direct->solve(b, x_ref);

  CsrMatrix p = ppm::physics::bond_stiffness_pattern(s.points, s.family);
  const double c = ppm::material::micromodulus(kModuli, 3, s.delta);
  ppm::physics::bond_stiffness(s.points, s.family, s.options, s.family.precut,
                               std::vector<double>(np, c), p, 2);
  ppm::linalg::BondPreconditionedCg pcg(o);
  pcg.set_preconditioner_matrix(p);
  pcg.factorize(a);
  pcg.solve(b, x);
  double err = 0.0, ref = 0.0;
  for (Index r = 0; r < a.rows; ++r) {
    err += (x[r] - x_ref[r]) * (x[r] - x_ref[r]);
    ref += x_ref[r] * x_ref[r];
  }
  EXPECT_LT(std::sqrt(err / ref), 1e-8);
  const int pcg_iterations = pcg.stats().iterations;
  EXPECT_EQ(pcg.stats().factorizations, 1);

  o.kind = ppm::linalg::LinearSolverKind::cg;
  o.preconditioner = ppm::linalg::Preconditioner::jacobi;
  o.max_iterations = 20000;
  auto jacobi = ppm::linalg::make_linear_solver(o);
  jacobi->factorize(a);
  std::vector<double> xj(a.rows);
  jacobi->solve(b, xj);
  const int jacobi_iterations = jacobi->stats().iterations;
  RecordProperty("pcg_bond_iterations", pcg_iterations);
  RecordProperty("jacobi_cg_iterations", jacobi_iterations);
  // Measured on this 10^3 block: 40 pcg_bond against 69 Jacobi-CG iterations (the gap
  // widens with size: 30 vs 78 at 12^3, 33 vs 143 at 18^3, bench_perf solver3d).
  EXPECT_LT(pcg_iterations, 60);
  EXPECT_LT(pcg_iterations, jacobi_iterations);
}

}  // namespace
