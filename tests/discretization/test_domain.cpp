// Domains and lattice fill: inside tests with the documented boundary rule, exact
// point counts for aligned shapes, counts against exact areas and volumes within one
// lattice layer, and fictitious boundary layers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/error.hpp"
#include "discretization/domain.hpp"
#include "discretization/family.hpp"

namespace ppm::discretization {
namespace {

constexpr double kPi = std::numbers::pi;

void expect_lattice_consistent(const Points& p) {
  ASSERT_EQ(p.x.size(), static_cast<std::size_t>(p.size() * p.dim));
  ASSERT_EQ(p.lattice.size(), static_cast<std::size_t>(p.size() * p.dim));
  ASSERT_EQ(p.region.size(), static_cast<std::size_t>(p.size()));
  for (Index i = 0; i < p.size(); ++i) {
    for (int a = 0; a < p.dim; ++a) {
      const double expect = p.origin[a] + p.spacing * static_cast<double>(p.lattice[i * p.dim + a]);
      EXPECT_NEAR(p.coords(i)[a], expect, 1e-12 * (1.0 + std::abs(expect)));
    }
  }
}

TEST(Inside, BoxIsClosedWithTolerance) {
  const Shape box = BoxShape{{0, 0, 0}, {1, 2, 3}};
  const double on_face[3] = {1.0, 0.5, 0.5};
  const double just_out[3] = {1.0 + 2e-9, 0.5, 0.5};
  const double within_tol[3] = {1.0 + 0.5e-9, 0.5, 0.5};
  EXPECT_TRUE(inside(box, on_face, 3, 1e-9));
  EXPECT_TRUE(inside(box, within_tol, 3, 1e-9));
  EXPECT_FALSE(inside(box, just_out, 3, 1e-9));
  const double z_out[3] = {0.5, 0.5, 3.5};
  EXPECT_FALSE(inside(box, z_out, 3, 1e-9));
  EXPECT_TRUE(inside(box, z_out, 2, 1e-9));  // 2D ignores z
}

TEST(Inside, PolygonCrossingNumberAtVertexHeights) {
  // A diamond: rays through the vertices' heights are the degenerate crossing cases.
  const Shape diamond = PolygonShape{{{0, -1, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}}};
  const double centre[2] = {0.0, 0.0};
  const double right_of_vertex[2] = {1.5, 0.0};
  const double left_of_vertex[2] = {-1.5, 0.0};
  const double below_top[2] = {0.0, 0.999};
  const double above_top[2] = {0.0, 1.001};
  const double beside_top[2] = {0.3, 1.0};
  const double on_edge[2] = {0.5, 0.5};
  EXPECT_TRUE(inside(diamond, centre, 2, 1e-9));
  EXPECT_FALSE(inside(diamond, right_of_vertex, 2, 1e-9));
  EXPECT_FALSE(inside(diamond, left_of_vertex, 2, 1e-9));
  EXPECT_TRUE(inside(diamond, below_top, 2, 1e-9));
  EXPECT_FALSE(inside(diamond, above_top, 2, 1e-9));
  EXPECT_FALSE(inside(diamond, beside_top, 2, 1e-9));
  EXPECT_TRUE(inside(diamond, on_edge, 2, 1e-9));
  // Non-convex (L-shape), clockwise order: orientation does not matter.
  const Shape ell =
      PolygonShape{{{0, 0, 0}, {0, 2, 0}, {1, 2, 0}, {1, 1, 0}, {2, 1, 0}, {2, 0, 0}}};
  const double in_arm[2] = {0.5, 1.5};
  const double in_notch[2] = {1.5, 1.5};
  const double at_reflex[2] = {1.0, 1.0};
  EXPECT_TRUE(inside(ell, in_arm, 2, 1e-9));
  EXPECT_FALSE(inside(ell, in_notch, 2, 1e-9));
  EXPECT_TRUE(inside(ell, at_reflex, 2, 1e-9));
}

TEST(Inside, HolesAreOpen) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {2, 2, 0}});
  dom.holes.push_back(SphereShape{{1, 1, 0}, 0.5});
  const double on_hole_boundary[2] = {1.5, 1.0};
  const double in_material[2] = {1.5 + 1e-6, 1.0};
  const double on_outer_boundary[2] = {2.0, 1.0};
  EXPECT_FALSE(inside(dom, on_hole_boundary, 2, 1e-9));
  EXPECT_TRUE(inside(dom, in_material, 2, 1e-9));
  EXPECT_TRUE(inside(dom, on_outer_boundary, 2, 1e-9));
}

TEST(BoundingBox, UnionOfShapesIgnoresHoles) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1, 1, 0}});
  dom.shapes.push_back(SphereShape{{2, 0.5, 0}, 0.75});
  dom.shapes.push_back(PolygonShape{{{-1, 0, 0}, {0, -2, 0}, {0, 0, 0}}});
  dom.holes.push_back(BoxShape{{-5, -5, 0}, {5, 5, 0}});
  Vec3 lo, hi;
  bounding_box(dom, 2, lo, hi);
  EXPECT_DOUBLE_EQ(lo[0], -1.0);
  EXPECT_DOUBLE_EQ(lo[1], -2.0);
  EXPECT_DOUBLE_EQ(hi[0], 2.75);
  EXPECT_DOUBLE_EQ(hi[1], 1.25);
}

TEST(FillLattice, AlignedBoxHoldsExactCount) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1.0, 0.5, 0}});
  const Points p = fill_lattice(dom, 2, 0.05, {0, 0, 0});
  EXPECT_EQ(p.size(), 20 * 10);
  EXPECT_EQ(p.dim, 2);
  EXPECT_DOUBLE_EQ(p.spacing, 0.05);
  for (Index i = 0; i < p.size(); ++i) {
    EXPECT_DOUBLE_EQ(p.volume[i], 0.05 * 0.05);
    EXPECT_EQ(p.region[i], 0);
  }
  // Cell centres, x fastest.
  EXPECT_DOUBLE_EQ(p.coords(0)[0], 0.025);
  EXPECT_DOUBLE_EQ(p.coords(0)[1], 0.025);
  EXPECT_DOUBLE_EQ(p.coords(1)[0], 0.075);
  EXPECT_DOUBLE_EQ(p.coords(20)[1], 0.075);
  EXPECT_NEAR(p.coords(199)[0], 0.975, 1e-15);
  EXPECT_NEAR(p.coords(199)[1], 0.475, 1e-15);
  EXPECT_NEAR(p.origin[0], 0.025, 1e-15);
  expect_lattice_consistent(p);

  Domain box3;
  box3.shapes.push_back(BoxShape{{-0.3, 0.1, 0.2}, {0.3, 0.5, 0.45}});
  const Points q = fill_lattice(box3, 3, 0.05, {-0.3, 0.1, 0.2});
  EXPECT_EQ(q.size(), 12 * 8 * 5);
  for (Index i = 0; i < q.size(); ++i) EXPECT_NEAR(q.volume[i], 1.25e-4, 1e-18);
  expect_lattice_consistent(q);
}

TEST(FillLattice, ShiftedOriginAndBoundaryCentres) {
  // Origin shifted by half a cell: centres fall on the box faces x = 0 and x = 1 and
  // count as inside (closed shapes): 11 columns instead of 10.
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1.0, 1.0, 0}});
  const Points p = fill_lattice(dom, 2, 0.1, {-0.05, 0.0, 0});
  EXPECT_EQ(p.size(), 11 * 10);
  expect_lattice_consistent(p);
}

TEST(FillLattice, TriangleBoundaryRuleExact) {
  // Centres ((i + 1/2) d, (j + 1/2) d), d = 0.1: inside the closed triangle x + y <= 1
  // when i + j <= 9, the ten with i + j = 9 lying exactly on the hypotenuse: 55 points.
  Domain tri;
  tri.shapes.push_back(PolygonShape{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}});
  EXPECT_EQ(fill_lattice(tri, 2, 0.1, {0, 0, 0}).size(), 55);
  // The same triangle as a hole is open: the square keeps 100 - 55 = 45 points.
  Domain square;
  square.shapes.push_back(BoxShape{{0, 0, 0}, {1, 1, 0}});
  square.holes.push_back(PolygonShape{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}});
  EXPECT_EQ(fill_lattice(square, 2, 0.1, {0, 0, 0}).size(), 45);
}

TEST(FillLattice, CountsMatchAreasWithinOneLayer) {
  // |N d^dim - measure| <= (boundary measure) * d: the bound shrinks with d.
  for (const double d : {0.1, 0.05, 0.025, 0.0125}) {
    Domain disc;
    disc.shapes.push_back(SphereShape{{0.013, -0.021, 0}, 1.0});
    const double n_disc = static_cast<double>(fill_lattice(disc, 2, d, {0, 0, 0}).size());
    EXPECT_LE(std::abs(n_disc * d * d - kPi), 2.0 * kPi * d) << d;

    Domain annulus = disc;
    annulus.holes.push_back(SphereShape{{0.013, -0.021, 0}, 0.4});
    const Points pa = fill_lattice(annulus, 2, d, {0, 0, 0});
    const double n_ann = static_cast<double>(pa.size());
    EXPECT_LE(std::abs(n_ann * d * d - kPi * (1.0 - 0.16)), 2.0 * kPi * 1.4 * d) << d;
    for (Index i = 0; i < pa.size(); ++i) {
      const double dx = pa.coords(i)[0] - 0.013, dy = pa.coords(i)[1] + 0.021;
      const double r = std::hypot(dx, dy);
      ASSERT_GT(r, 0.4);
      ASSERT_LE(r, 1.0 + 1e-12);
    }
  }
  for (const double d : {0.2, 0.1, 0.05}) {
    Domain ball;
    ball.shapes.push_back(SphereShape{{0.01, 0.02, -0.03}, 1.0});
    const double n = static_cast<double>(fill_lattice(ball, 3, d, {0, 0, 0}).size());
    EXPECT_LE(std::abs(n * d * d * d - 4.0 / 3.0 * kPi), 4.0 * kPi * d) << d;
  }
}

TEST(FillLattice, CountsConvergeToArea) {
  // Relative area error at d = 0.0125 well below one layer's share (2 d / R = 2.5 %).
  Domain disc;
  disc.shapes.push_back(SphereShape{{0, 0, 0}, 1.0});
  const double d = 0.0125;
  const double n = static_cast<double>(fill_lattice(disc, 2, d, {0, 0, 0}).size());
  EXPECT_LT(std::abs(n * d * d / kPi - 1.0), 2e-3);
}

TEST(FillLattice, UnionOfShapesCountsOverlapOnce) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1, 1, 0}});
  dom.shapes.push_back(BoxShape{{0.5, 0.5, 0}, {1.5, 1.5, 0}});
  EXPECT_EQ(fill_lattice(dom, 2, 0.1, {0, 0, 0}).size(), 100 + 100 - 25);
}

TEST(FillLattice, RejectsInvalidInput) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1, 1, 1}});
  EXPECT_THROW(fill_lattice(dom, 2, 0.0, {0, 0, 0}), InputError);
  EXPECT_THROW(fill_lattice(dom, 4, 0.1, {0, 0, 0}), InputError);
  Domain poly3;
  poly3.shapes.push_back(PolygonShape{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}});
  EXPECT_THROW(fill_lattice(poly3, 3, 0.1, {0, 0, 0}), InputError);
  Domain flat;
  flat.shapes.push_back(BoxShape{{0, 0, 0}, {1, 0, 0}});
  EXPECT_THROW(fill_lattice(flat, 2, 0.1, {0, 0, 0}), InputError);
  Domain empty;
  EXPECT_THROW(fill_lattice(empty, 2, 0.1, {0, 0, 0}), InputError);
}

TEST(BoundaryLayer, SlabRowsColumnsAndCorners) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {1.0, 0.5, 0}});
  const double d = 0.05;
  Points p = fill_lattice(dom, 2, d, {0, 0, 0});
  // Top row gets region 3: the layer above inherits it.
  for (Index i = 0; i < p.size(); ++i) {
    if (p.coords(i)[1] > 0.45) p.region[i] = 3;
  }
  const Index n0 = p.size();
  // Centres beyond y = 0 at distances d/2, 3d/2, 5d/2 <= 3d: three rows of 20.
  const auto bottom = add_boundary_layer(p, dom, Side::y_min, 3 * d);
  ASSERT_EQ(bottom.size(), 60u);
  for (std::size_t k = 0; k < bottom.size(); ++k) {
    EXPECT_EQ(bottom[k], n0 + static_cast<Index>(k));
    const double y = p.coords(bottom[k])[1];
    EXPECT_LT(y, 0.0);
    EXPECT_GT(y, -3 * d);
    EXPECT_EQ(p.region[bottom[k]], 0);
    EXPECT_DOUBLE_EQ(p.volume[bottom[k]], d * d);
  }
  // Thickness exactly 2.5 d keeps the row at distance 5d/2 (closed), 2.4 d drops it.
  Points q = fill_lattice(dom, 2, d, {0, 0, 0});
  EXPECT_EQ(add_boundary_layer(q, dom, Side::x_max, 2.5 * d).size(), 3u * 10u);
  Points r = fill_lattice(dom, 2, d, {0, 0, 0});
  EXPECT_EQ(add_boundary_layer(r, dom, Side::x_max, 2.4 * d).size(), 2u * 10u);

  // x_max after y_min: only the domain's 10 rows, the corner below y = 0 stays empty.
  const auto right = add_boundary_layer(p, dom, Side::x_max, 2 * d);
  EXPECT_EQ(right.size(), 2u * 10u);
  for (const Index i : right) {
    EXPECT_GT(p.coords(i)[0], 1.0);
    EXPECT_GT(p.coords(i)[1], 0.0);
  }
  const auto top = add_boundary_layer(p, dom, Side::y_max, d);
  ASSERT_EQ(top.size(), 20u);
  for (const Index i : top) {
    EXPECT_EQ(p.region[i], 3);
    EXPECT_NEAR(p.coords(i)[1], 0.525, 1e-12);
  }
  expect_lattice_consistent(p);
  // The extended lattice still has distinct sites and full-stencil interior families.
  FamilyOptions opt;
  const Family f = build_families(p, opt);
  EXPECT_EQ(f.num_points(), n0 + 60 + 20 + 20);
  EXPECT_THROW(add_boundary_layer(p, dom, Side::z_min, d), InputError);
}

TEST(BoundaryLayer, ThreeDimensionalFace) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, {0.4, 0.3, 0.2}});
  const double d = 0.1;
  Points p = fill_lattice(dom, 3, d, {0, 0, 0});
  EXPECT_EQ(p.size(), 4 * 3 * 2);
  const auto layer = add_boundary_layer(p, dom, Side::z_min, 3 * d);
  EXPECT_EQ(layer.size(), 4u * 3u * 3u);
  for (const Index i : layer) EXPECT_LT(p.coords(i)[2], 0.0);
  expect_lattice_consistent(p);
}

}  // namespace
}  // namespace ppm::discretization
