// Node-set selectors against brute force and exact row counts, and the set algebra.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.hpp"
#include "discretization/domain.hpp"
#include "discretization/selector.hpp"

namespace ppm::discretization {
namespace {

Points grid2(double lx, double ly, double d) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {lx, ly, 0}});
  return fill_lattice(dom, 2, d, {0, 0, 0});
}

template <class Pred>
std::vector<Index> brute(const Points& p, Pred pred) {
  std::vector<Index> out;
  for (Index i = 0; i < p.size(); ++i) {
    if (pred(p.coords(i))) out.push_back(i);
  }
  return out;
}

TEST(Select, BoxIsInclusiveAndMatchesBruteForce) {
  const Points p = grid2(1.0, 0.5, 0.05);  // centres at 0.025 + 0.05 k
  // Faces through centre rows: x = 0.125 and x = 0.325 hold columns, both included.
  const auto s = select(p, BoxSelector{{0.125, 0.0, 0}, {0.325, 0.1, 0}});
  EXPECT_EQ(s.size(), 5u * 2u);
  const auto b = brute(p, [](const double* x) {
    return x[0] >= 0.125 - 1e-12 && x[0] <= 0.325 + 1e-12 && x[1] <= 0.1;
  });
  EXPECT_EQ(s, b);
  // Generic box.
  const BoxSelector g{{0.13, 0.21, 0}, {0.77, 0.49, 0}};
  EXPECT_EQ(select(p, g), brute(p, [&](const double* x) {
              return x[0] >= 0.13 && x[0] <= 0.77 && x[1] >= 0.21 && x[1] <= 0.49;
            }));
  EXPECT_THROW(select(p, BoxSelector{{1, 0, 0}, {0, 1, 0}}), InputError);
}

TEST(Select, PlaneDefaultToleranceRows) {
  const double d = 0.05;
  const Points p = grid2(1.0, 0.5, d);
  // y = 0 (the bottom face): the first row at distance d/2 only.
  const auto bottom = select(p, PlaneSelector{{0, 0, 0}, {0, 2, 0}, 0.0});
  ASSERT_EQ(bottom.size(), 20u);
  for (const Index i : bottom) EXPECT_NEAR(p.coords(i)[1], 0.025, 1e-15);
  // Through a row of centres: that row only. Half-way between rows: both.
  EXPECT_EQ(select(p, PlaneSelector{{0, 0.225, 0}, {0, 1, 0}, 0.0}).size(), 20u);
  EXPECT_EQ(select(p, PlaneSelector{{0, 0.25, 0}, {0, -1, 0}, 0.0}).size(), 40u);
  // x = 1 (right face), normal not unit: last column.
  EXPECT_EQ(select(p, PlaneSelector{{1, 0, 0}, {-3, 0, 0}, 0.0}).size(), 10u);
  // Explicit tolerance of 1.2 d around y = 0.25: rows at distances d/2 and 3d/2 < 1.2d?
  // only d/2 qualifies: two rows.
  EXPECT_EQ(select(p, PlaneSelector{{0, 0.25, 0}, {0, 1, 0}, 1.2 * d}).size(), 40u);
  EXPECT_EQ(select(p, PlaneSelector{{0, 0.25, 0}, {0, 1, 0}, 1.5 * d}).size(), 80u);
  EXPECT_THROW(select(p, PlaneSelector{{0, 0, 0}, {0, 0, 0}, 0.0}), InputError);
}

TEST(Select, TiltedPlaneAndSphereMatchBruteForce) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1.0, 0.8, 0.6}});
  const double d = 0.05;
  const Points p = fill_lattice(dom, 3, d, {0, 0, 0});
  const PlaneSelector pl{{0.4, 0.3, 0.2}, {1, 2, -0.5}, 0.07};
  const double nn = std::sqrt(1 + 4 + 0.25);
  const auto s = select(p, pl);
  const auto b = brute(p, [&](const double* x) {
    const double dist = ((x[0] - 0.4) + 2 * (x[1] - 0.3) - 0.5 * (x[2] - 0.2)) / nn;
    return std::abs(dist) <= 0.07;
  });
  EXPECT_EQ(s, b);
  EXPECT_GT(s.size(), 100u);

  const SphereSelector sp{{0.31, 0.42, 0.27}, 0.23};
  const auto ss = select(p, sp);
  EXPECT_EQ(ss, brute(p, [&](const double* x) {
              const double dx = x[0] - 0.31, dy = x[1] - 0.42, dz = x[2] - 0.27;
              return dx * dx + dy * dy + dz * dz <= 0.23 * 0.23;
            }));
  // Radius exactly reaching centres: a disc of radius d around a centre picks 5 points.
  const Points q = grid2(1.0, 1.0, 0.1);
  EXPECT_EQ(select(q, SphereSelector{{0.45, 0.45, 0}, 0.1}).size(), 5u);
  EXPECT_EQ(select(q, SphereSelector{{0.45, 0.45, 0}, 0.0}).size(), 1u);
}

TEST(SetAlgebra, UnionAndDifference) {
  const std::vector<Index> a{1, 3, 5, 7, 9};
  const std::vector<Index> b{2, 3, 4, 9, 10};
  EXPECT_EQ(set_union(a, b), (std::vector<Index>{1, 2, 3, 4, 5, 7, 9, 10}));
  EXPECT_EQ(set_difference(a, b), (std::vector<Index>{1, 5, 7}));
  EXPECT_EQ(set_difference(b, a), (std::vector<Index>{2, 4, 10}));
  EXPECT_EQ(set_union(a, {}), a);
  EXPECT_TRUE(set_difference(a, a).empty());
  // Selectors combine: bottom row plus left column minus their shared corner.
  const Points p = grid2(1.0, 1.0, 0.1);
  const auto bottom = select(p, PlaneSelector{{0, 0, 0}, {0, 1, 0}, 0.0});
  const auto left = select(p, PlaneSelector{{0, 0, 0}, {1, 0, 0}, 0.0});
  const auto both = set_union(bottom, left);
  EXPECT_EQ(both.size(), 19u);
  const auto corner = select(p, BoxSelector{{0, 0, 0}, {0.05, 0.05, 0}});
  ASSERT_EQ(corner, (std::vector<Index>{0}));
  EXPECT_EQ(set_difference(both, corner).size(), 18u);
}

}  // namespace
}  // namespace ppm::discretization
