// CsrMatrix kernels against dense oracles and a hand-built block pattern.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "core/error.hpp"
#include "linalg/csr_matrix.hpp"
#include "test_matrices.hpp"

namespace ppm::linalg {
namespace {

Eigen::MatrixXd to_dense(const CsrMatrix& a) {
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(a.rows, a.rows);
  for (Index r = 0; r < a.rows; ++r)
    for (Index k = a.row_ptr[r]; k < a.row_ptr[r + 1]; ++k) d(r, a.col[k]) = a.val[k];
  return d;
}

/// Random 40 x 40 matrix with ~20% fill, sorted unique columns, diagonal always present.
CsrMatrix random_matrix(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::bernoulli_distribution keep(0.2);
  CsrMatrix a;
  a.rows = 40;
  a.row_ptr.push_back(0);
  for (Index r = 0; r < a.rows; ++r) {
    for (Index c = 0; c < a.rows; ++c) {
      if (c == r || keep(rng)) {
        a.col.push_back(c);
        a.val.push_back(u(rng));
      }
    }
    a.row_ptr.push_back(a.nnz());
  }
  return a;
}

TEST(CsrMatrix, MultiplyMatchesDense) {
  std::mt19937 rng(7);
  const CsrMatrix a = random_matrix(rng);
  std::vector<double> x = test::sin_pattern(a.rows), y(a.rows);
  a.multiply(x, y);
  const Eigen::VectorXd ref = to_dense(a) * Eigen::Map<const Eigen::VectorXd>(x.data(), a.rows);
  for (Index i = 0; i < a.rows; ++i) EXPECT_NEAR(y[i], ref(i), 1e-14) << "row " << i;
}

TEST(CsrMatrix, FindLocatesEveryEntryAndRejectsOthers) {
  std::mt19937 rng(11);
  const CsrMatrix a = random_matrix(rng);
  const Eigen::MatrixXd d = to_dense(a);
  Index found = 0;
  for (Index r = 0; r < a.rows; ++r) {
    for (Index c = 0; c < a.rows; ++c) {
      const Index k = a.find(r, c);
      if (k >= 0) {
        ++found;
        EXPECT_EQ(a.col[k], c);
        EXPECT_GE(k, a.row_ptr[r]);
        EXPECT_LT(k, a.row_ptr[r + 1]);
        EXPECT_EQ(a.val[k], d(r, c));
      } else {
        EXPECT_EQ(d(r, c), 0.0) << r << "," << c;
      }
    }
  }
  EXPECT_EQ(found, a.nnz());
  EXPECT_EQ(a.find(-1, 0), -1);
  EXPECT_EQ(a.find(a.rows, 0), -1);
  EXPECT_EQ(a.find(0, a.rows), -1);
}

TEST(CsrMatrix, SetZeroKeepsPattern) {
  CsrMatrix a = test::grid_operator(5);
  const auto col = a.col;
  a.set_zero();
  EXPECT_EQ(a.col, col);
  for (double v : a.val) EXPECT_EQ(v, 0.0);
}

TEST(BlockPattern, HandBuiltThreePointChain) {
  // Points 0-1-2 in a chain: adjacency with self included, blocks of 2 dofs.
  const std::vector<Index> offsets{0, 2, 5, 7};
  const std::vector<Index> adj{0, 1, 0, 1, 2, 1, 2};
  const CsrMatrix a = block_pattern(offsets, adj, 2);
  EXPECT_EQ(a.rows, 6);
  EXPECT_EQ(a.row_ptr, (std::vector<Index>{0, 4, 8, 14, 20, 24, 28}));
  const std::vector<Index> expected_col{0, 1, 2, 3,        // dof 0
                                        0, 1, 2, 3,        // dof 1
                                        0, 1, 2, 3, 4, 5,  // dof 2
                                        0, 1, 2, 3, 4, 5,  // dof 3
                                        2, 3, 4, 5,        // dof 4
                                        2, 3, 4, 5};       // dof 5
  EXPECT_EQ(a.col, expected_col);
  EXPECT_EQ(a.val, std::vector<double>(28, 0.0));
  EXPECT_EQ(a.find(5, 1), -1);
  EXPECT_EQ(a.find(3, 5), 19);
}

TEST(BlockPattern, BlockOneIsTheAdjacency) {
  const std::vector<Index> offsets{0, 2, 5, 7};
  const std::vector<Index> adj{0, 1, 0, 1, 2, 1, 2};
  const CsrMatrix a = block_pattern(offsets, adj, 1);
  EXPECT_EQ(a.rows, 3);
  EXPECT_EQ(a.row_ptr, offsets);
  EXPECT_EQ(a.col, adj);
}

TEST(ApplyDirichlet, KeepsPatternSymmetryAndPositiveDefiniteness) {
  CsrMatrix a = test::grid_operator(8);
  const auto row_ptr = a.row_ptr;
  const auto col = a.col;
  std::vector<std::uint8_t> fixed(a.rows, 0);
  for (Index i = 0; i < a.rows; i += 5) fixed[i] = 1;
  apply_dirichlet(a, fixed, 2.5);
  EXPECT_EQ(a.row_ptr, row_ptr);
  EXPECT_EQ(a.col, col);
  const Eigen::MatrixXd d = to_dense(a);
  for (Index r = 0; r < a.rows; ++r) {
    for (Index c = 0; c < a.rows; ++c) {
      if (fixed[r] || fixed[c]) {
        EXPECT_EQ(d(r, c), r == c ? 2.5 : 0.0) << r << "," << c;
      }
    }
  }
  EXPECT_EQ((d - d.transpose()).norm(), 0.0);
  Eigen::LLT<Eigen::MatrixXd> llt(d);
  EXPECT_EQ(llt.info(), Eigen::Success);
  // Free-free entries are untouched: the free block of -Laplace has 4 on the diagonal.
  EXPECT_EQ(d(1, 1), 4.0);
  EXPECT_EQ(d(1, 2), -1.0);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(d);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

TEST(ApplyDirichlet, ConstrainedRowWithoutDiagonalThrows) {
  CsrMatrix a;
  a.rows = 2;
  a.row_ptr = {0, 1, 3};
  a.col = {1, 0, 1};
  a.val = {1.0, 1.0, 2.0};
  const std::vector<std::uint8_t> fixed{1, 0};
  EXPECT_THROW(apply_dirichlet(a, fixed, 1.0), NumericalError);
}

}  // namespace
}  // namespace ppm::linalg
