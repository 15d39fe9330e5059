// Independent LEFM check for example 1 (README "Why the crack starts late"): plane-strain
// bilinear finite elements of the plate as plate.geo builds it (W x H, edge notch of length
// a at mid-height from the left edge, both grips of height `grip` fully prescribed: bottom
// u = 0, top u = (0, u_y)). The fixed-grip energy release rate comes from the compliance
// method, G = -(u_y^2 / 2) dk/da with k = P/u_y (per unit thickness), by a central
// difference over a -/+ h. Prints k, G per u_y^2, the geometry factor
// F = K_I / (sigma sqrt(pi a)) (sigma = P/W, K_I = sqrt(E' G)) and the grip displacement
// at which G reaches G_c.
//
// Build and run (Eigen only; not part of the CMake build):
//   g++ -O2 -std=c++20 -I/usr/include/eigen3 lefm_fe.cpp -o /tmp/lefm_fe
//   /tmp/lefm_fe [h=1.25e-3] [a=0.05] [K=13.46e9] [mu=10.95e9] [Gc=95] [clamp=1]
// clamp = 0: the grips prescribe u_y only (u_x free, one corner held).
#include <Eigen/Sparse>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

constexpr double W = 0.25, H = 0.5, grip = 0.0075;

struct Result {
  double k;  // P / u_y, N/m per m
};

/// Stiffness P/u_y of the notched plate with notch length a (a multiple of h).
Result solve(double h, double a, double lambda, double mu, bool clamp) {
  const int nx = static_cast<int>(std::lround(W / h)), ny = static_cast<int>(std::lround(H / h));
  const int jm = ny / 2;  // the notch row of nodes (y = H/2)
  const int ia = static_cast<int>(std::lround(a / h));
  // Node ids: the regular grid, plus duplicates on the notch row for i < ia (upper face).
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  const int nreg = (nx + 1) * (ny + 1);
  std::vector<int> dup(nx + 1, -1);
  int n = nreg;
  for (int i = 0; i < ia; ++i) dup[i] = n++;
  // Element stiffness (2x2 Gauss), plane strain.
  double D[3][3] = {{lambda + 2 * mu, lambda, 0}, {lambda, lambda + 2 * mu, 0}, {0, 0, mu}};
  double ke[8][8] = {};
  const double gp = 1.0 / std::sqrt(3.0);
  const double xi_n[4] = {-1, 1, 1, -1}, eta_n[4] = {-1, -1, 1, 1};
  for (int g = 0; g < 4; ++g) {
    const double xg = (g == 1 || g == 2) ? gp : -gp, eg = (g >= 2) ? gp : -gp;
    double B[3][8] = {};
    for (int q = 0; q < 4; ++q) {
      const double dx = 0.25 * xi_n[q] * (1 + eta_n[q] * eg) * 2.0 / h;
      const double dy = 0.25 * eta_n[q] * (1 + xi_n[q] * xg) * 2.0 / h;
      B[0][2 * q] = dx;
      B[1][2 * q + 1] = dy;
      B[2][2 * q] = dy;
      B[2][2 * q + 1] = dx;
    }
    const double wdet = h * h / 4.0;
    for (int r = 0; r < 8; ++r)
      for (int c = 0; c < 8; ++c) {
        double s = 0;
        for (int p = 0; p < 3; ++p)
          for (int q = 0; q < 3; ++q) s += B[p][r] * D[p][q] * B[q][c];
        ke[r][c] += s * wdet;
      }
  }
  const int ndof = 2 * n;
  // Prescribed dofs: nodes with y <= grip (0) and y >= H - grip (u_y = 1 on y).
  std::vector<double> ubar(ndof, 0.0);
  std::vector<char> fixed(ndof, 0);
  for (int j = 0; j <= ny; ++j) {
    const double y = j * h;
    const bool bot = y <= grip + 1e-12, top = y >= H - grip - 1e-12;
    if (!bot && !top) continue;
    for (int i = 0; i <= nx; ++i) {
      // clamp: u_x = 0 on the grips too; otherwise only u_y (and u_x at one corner).
      fixed[2 * id(i, j)] = clamp || (i == 0 && j == 0);
      fixed[2 * id(i, j) + 1] = 1;
      if (top) ubar[2 * id(i, j) + 1] = 1.0;
    }
  }
  std::vector<int> eq(ndof, -1);
  int neq = 0;
  for (int d = 0; d < ndof; ++d)
    if (!fixed[d]) eq[d] = neq++;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(nx) * ny * 64);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(neq);
  std::vector<std::vector<int>> elems;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      int nodes[4] = {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)};
      if (j == jm) {  // element above the notch row uses the upper-face duplicates
        if (i < ia) nodes[0] = dup[i];
        if (i + 1 < ia) nodes[1] = dup[i + 1];
      }
      int dofs[8];
      for (int q = 0; q < 4; ++q) dofs[2 * q] = 2 * nodes[q], dofs[2 * q + 1] = 2 * nodes[q] + 1;
      for (int r = 0; r < 8; ++r) {
        if (eq[dofs[r]] < 0) continue;
        for (int c = 0; c < 8; ++c) {
          if (eq[dofs[c]] >= 0)
            trip.emplace_back(eq[dofs[r]], eq[dofs[c]], ke[r][c]);
          else
            rhs[eq[dofs[r]]] -= ke[r][c] * ubar[dofs[c]];
        }
      }
      elems.push_back({dofs[0], dofs[1], dofs[2], dofs[3], dofs[4], dofs[5], dofs[6], dofs[7]});
    }
  Eigen::SparseMatrix<double> K(neq, neq);
  K.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(K);
  if (solver.info() != Eigen::Success) {
    std::fprintf(stderr, "factorization failed\n");
    std::exit(1);
  }
  const Eigen::VectorXd x = solver.solve(rhs);
  std::vector<double> uu(ubar);
  for (int d = 0; d < ndof; ++d)
    if (eq[d] >= 0) uu[d] = x[eq[d]];
  // Stored energy per unit thickness = k u_y^2 / 2 (u_y = 1).
  double energy = 0;
  for (const auto& e : elems) {
    for (int r = 0; r < 8; ++r)
      for (int c = 0; c < 8; ++c) energy += 0.5 * uu[e[r]] * ke[r][c] * uu[e[c]];
  }
  return {2.0 * energy};
}

}  // namespace

int main(int argc, char** argv) {
  const double h = argc > 1 ? std::atof(argv[1]) : 1.25e-3;
  const double a = argc > 2 ? std::atof(argv[2]) : 0.05;
  const double K = argc > 3 ? std::atof(argv[3]) : 13.46e9;
  const double mu = argc > 4 ? std::atof(argv[4]) : 10.95e9;
  const double gc = argc > 5 ? std::atof(argv[5]) : 95.0;
  const bool clamp = argc > 6 ? std::atoi(argv[6]) != 0 : true;
  const double lambda = K - 2.0 * mu / 3.0;
  const double E = 9 * K * mu / (3 * K + mu), nu = (3 * K - 2 * mu) / (2 * (3 * K + mu));
  const double Ep = E / (1 - nu * nu);
  const Result r0 = solve(h, a, lambda, mu, clamp), rm = solve(h, a - h, lambda, mu, clamp),
               rp = solve(h, a + h, lambda, mu, clamp);
  const double dkda = (rp.k - rm.k) / (2 * h);
  const double g_per_u2 = -0.5 * dkda;  // G / u_y^2
  const double uc = std::sqrt(gc / g_per_u2);
  const double sigma_per_u = r0.k / W;  // sigma / u_y
  const double F = std::sqrt(Ep * g_per_u2) / (sigma_per_u * std::sqrt(M_PI * a));
  std::printf("h = %.4g m, a = %.4g m: E = %.5g Pa, nu = %.4f, E' = %.5g Pa\n", h, a, E, nu, Ep);
  std::printf("k = P/u_y = %.6g N/m^2 (a-h: %.6g, a+h: %.6g)\n", r0.k, rm.k, rp.k);
  std::printf("G/u_y^2 = %.6g J/m^4; F = K_I/(sigma sqrt(pi a)) = %.4f\n", g_per_u2, F);
  std::printf("G = G_c = %.4g J/m^2 at u_y = %.5g m (P = %.5g N/m, t = %.4g s at 2.35e-8 m/s)\n",
              gc, uc, r0.k * uc, uc / 2.35e-8);
  return 0;
}
