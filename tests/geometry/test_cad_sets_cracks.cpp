// Node sets, regions and cracks from gmsh physical groups against the equivalent YAML
// selectors and explicit cracks of libppm, and the backend through build_model.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <numeric>
#include <random>
#include <set>
#include <string>

#include "core/error.hpp"
#include "discretization/crack.hpp"
#include "discretization/domain.hpp"
#include "discretization/family.hpp"
#include "discretization/selector.hpp"
#include "geometry/cad_backend.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"

namespace {

using ppm::Index;
using ppm::InputError;
using ppm::Vec3;
using ppm::discretization::BoxSelector;
using ppm::discretization::PlaneSelector;
using ppm::discretization::Points;
using ppm::discretization::select;
using ppm::geometry::CadDomain;

std::string data(const std::string& name) {
  return std::string(PPM_SOURCE_DIR) + "/tests/geometry/data/" + name;
}

// ------------------------------------------------------------------ node sets

TEST(PhysicalSets, RectangleSidesEqualPlaneAndBoxSelectors) {
  const double d = 0.02;
  const auto cad = CadDomain::load(data("rectangle.geo"), 2, d);
  // Aligned (rows at d/2 from the sides), rows on the sides, and unaligned: the nearest
  // row 0.017 from the bottom is beyond d/2, so that set is empty (like the selector's).
  for (const Vec3 origin : {Vec3{0, 0, 0}, Vec3{-d / 2, -d / 2, 0}, Vec3{0.003, 0.007, 0}}) {
    SCOPED_TRACE("origin " + std::to_string(origin[0]) + ", " + std::to_string(origin[1]));
    const Points p = cad->fill(origin);
    const auto bottom = cad->physical_points(p, "bottom");
    EXPECT_EQ(bottom.empty(), origin[1] > 0);
    EXPECT_EQ(bottom, select(p, PlaneSelector{{0, 0, 0}, {0, 1, 0}, 0.0}));
    EXPECT_EQ(bottom, select(p, BoxSelector{{0, -d / 2, 0}, {1, d / 2, 0}}));
    EXPECT_EQ(cad->physical_points(p, "top"),
              select(p, PlaneSelector{{0, 0.5, 0}, {0, 1, 0}, 0.0}));
    EXPECT_EQ(cad->physical_points(p, "left"), select(p, PlaneSelector{{0, 0, 0}, {1, 0, 0}, 0.0}));
    EXPECT_EQ(cad->physical_points(p, "right"),
              select(p, PlaneSelector{{1, 0, 0}, {-1, 0, 0}, 0.0}));
    // The physical surface is every point.
    EXPECT_EQ(cad->physical_points(p, "plate").size(), static_cast<std::size_t>(p.size()));
  }
  // Aligned lattice: the bottom row holds L/d points.
  EXPECT_EQ(cad->physical_points(cad->fill({0, 0, 0}), "bottom").size(), 50u);
}

TEST(PhysicalSets, BoxFacesEqualPlaneSelectors) {
  const double d = 0.05;
  const auto cad = CadDomain::load(data("box.geo"), 3, d);
  for (const Vec3 origin : {Vec3{0, 0, 0}, Vec3{0.01, -0.02, -d / 2}}) {
    const Points p = cad->fill(origin);
    const auto bottom = cad->physical_points(p, "bottom");
    EXPECT_FALSE(bottom.empty());
    EXPECT_EQ(bottom, select(p, PlaneSelector{{0, 0, 0}, {0, 0, 1}, 0.0}));
    EXPECT_EQ(cad->physical_points(p, "top"),
              select(p, PlaneSelector{{0, 0, 0.25}, {0, 0, 1}, 0.0}));
    EXPECT_EQ(cad->physical_points(p, "block").size(), static_cast<std::size_t>(p.size()));
  }
  EXPECT_EQ(cad->physical_points(cad->fill({0, 0, 0}), "bottom").size(), 20u * 10u);
}

// A physical volume's points by rows (Solid::classify_runs, after grouping the points
// into rows of equal (y, z)) equal the lattice fill's decision: on a box lattice around
// the ball in fill order, on the same points shuffled, and point by point on a sparse
// subset (one point per row). Reports the time per point of both paths.
TEST(PhysicalSets, VolumeGroupByRowsEqualsTheFill) {
  const double d = 0.02;
  const Vec3 origin{0.003, -0.001, 0.002};
  const auto cad = CadDomain::load(data("sphere.geo"), 3, d);
  const Points ball = cad->fill(origin);
  std::set<std::array<std::int64_t, 3>> in_ball;
  for (Index i = 0; i < ball.size(); ++i)
    in_ball.insert({ball.lattice[3 * i], ball.lattice[3 * i + 1], ball.lattice[3 * i + 2]});

  ppm::discretization::Domain box;
  box.shapes.push_back(ppm::discretization::BoxShape{{-0.5, -0.8, -0.3}, {0.7, 0.4, 0.9}});
  const Points p = ppm::discretization::fill_lattice(box, 3, d, origin);
  std::vector<Index> expected;
  for (Index i = 0; i < p.size(); ++i)
    if (in_ball.count({p.lattice[3 * i], p.lattice[3 * i + 1], p.lattice[3 * i + 2]}))
      expected.push_back(i);
  ASSERT_EQ(expected.size(), static_cast<std::size_t>(ball.size()));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(cad->physical_points(p, "ball"), expected);
  const double rows_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // Shuffled copy: q[k] = p[perm[k]].
  std::vector<Index> perm(static_cast<std::size_t>(p.size()));
  std::iota(perm.begin(), perm.end(), Index{0});
  std::shuffle(perm.begin(), perm.end(), std::mt19937(7));
  const auto subset = [&](const std::vector<Index>& pick) {
    Points q;
    q.dim = 3;
    q.spacing = p.spacing;
    q.origin = p.origin;
    for (Index i : pick) {
      q.x.insert(q.x.end(), p.x.begin() + 3 * i, p.x.begin() + 3 * i + 3);
      q.lattice.insert(q.lattice.end(), p.lattice.begin() + 3 * i, p.lattice.begin() + 3 * i + 3);
      q.volume.push_back(p.volume[static_cast<std::size_t>(i)]);
      q.region.push_back(0);
    }
    return q;
  };
  const auto mapped = [&](const std::vector<Index>& pick, const std::vector<Index>& hits) {
    std::vector<Index> out;
    for (Index k : hits) out.push_back(pick[static_cast<std::size_t>(k)]);
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(mapped(perm, cad->physical_points(subset(perm), "ball")), expected);

  // One point per row (the one at x index 17 of each row): decided point by point.
  std::vector<Index> sparse, sparse_expected;
  const std::int64_t kx = p.lattice[0] + 17;
  for (Index i = 0; i < p.size(); ++i)
    if (p.lattice[3 * i] == kx) sparse.push_back(i);
  for (Index i : expected)
    if (p.lattice[3 * i] == kx) sparse_expected.push_back(i);
  ASSERT_GT(sparse_expected.size(), 100u);
  const auto t1 = std::chrono::steady_clock::now();
  const auto sparse_hits = cad->physical_points(subset(sparse), "ball");
  const double points_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  EXPECT_EQ(mapped(sparse, sparse_hits), sparse_expected);
  std::cout << "physical volume set: " << 1e6 * rows_s / static_cast<double>(p.size())
            << " us/point by rows (" << p.size() << " points), "
            << 1e6 * points_s / static_cast<double>(sparse.size()) << " us/point one by one ("
            << sparse.size() << " points)\n";
}

TEST(PhysicalSets, CircleGroupsEqualTheBruteForceBandAroundTheCircles) {
  const double d = 0.01;
  const auto cad = CadDomain::load(data("disc_with_hole.geo"), 2, d);
  for (const Vec3 origin : {Vec3{0, 0, 0}, Vec3{0.0037, -0.0011, 0}}) {
    const Points p = cad->fill(origin);
    struct Circle {
      const char* name;
      double cx, cy, r;
    };
    for (const Circle c : {Circle{"outer", 0, 0, 0.5}, Circle{"inner", 0.1, 0.05, 0.2}}) {
      SCOPED_TRACE(c.name);
      const auto set = cad->physical_points(p, c.name);
      std::vector<std::uint8_t> in(static_cast<std::size_t>(p.size()), 0);
      for (Index i : set) in[static_cast<std::size_t>(i)] = 1;
      // Brute force against the exact circle: within d/2 of it. The mesh's chords (length
      // <= 2d) lie up to (2d)^2/(8r) inside the circle; points whose distance is that
      // close to d/2 may go either way.
      const double chord = (2 * d) * (2 * d) / (8 * c.r);
      Index expected = 0, undecided = 0;
      for (Index i = 0; i < p.size(); ++i) {
        const double e = std::abs(std::hypot(p.coords(i)[0] - c.cx, p.coords(i)[1] - c.cy) - c.r);
        if (std::abs(e - 0.5 * d) <= chord + 1e-12) {
          ++undecided;
          continue;
        }
        const bool want = e <= 0.5 * d;
        expected += want;
        EXPECT_EQ(in[static_cast<std::size_t>(i)] != 0, want) << "point " << i;
      }
      EXPECT_GT(expected, 30);
      EXPECT_LT(undecided, expected / 2);
    }
  }
}

TEST(PhysicalSets, TwoSurfacesGiveRegionsSplitAtTheSharedCurve) {
  const double d = 0.02;
  const auto cad = CadDomain::load(data("two_materials.geo"), 2, d);
  const Points p = cad->fill({0, 0, 0});
  const auto left = cad->physical_points(p, "left_part");
  const auto right = cad->physical_points(p, "right_part");
  EXPECT_EQ(left, select(p, BoxSelector{{0, 0, 0}, {0.4, 0.5, 0}}));
  EXPECT_EQ(right, select(p, BoxSelector{{0.4, 0, 0}, {1, 0.5, 0}}));
  EXPECT_EQ(left.size() + right.size(), static_cast<std::size_t>(p.size()));
  // By tag (digits) when the name is unknown: the groups are named, so "1" is unknown.
  EXPECT_THROW(cad->physical_points(p, "1"), InputError);
}

// ------------------------------------------------------------------ cracks

/// Family precut flags for one crack.
std::vector<std::uint8_t> precut(const Points& p, const ppm::discretization::Crack& crack,
                                 Index* count) {
  ppm::discretization::FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  auto family = ppm::discretization::build_families(p, opt);
  const auto counts = ppm::discretization::cut_bonds(p, opt, {crack}, family);
  *count = counts.at(0);
  return family.precut;
}

TEST(PhysicalCracks, KinkedCurveCutsTheSameBondsAsThePolyline) {
  const double d = 0.02;
  const auto cad = CadDomain::load(data("crack_2d.geo"), 2, d);
  const Points p = cad->fill({0, 0, 0});
  const auto crack = cad->crack("notch");
  EXPECT_EQ(crack.dim, 2);
  ASSERT_GE(crack.vertices.size(), 3u);
  // In order from the end with the smaller x, through the kink, meshed at <= 2d.
  EXPECT_EQ(crack.vertices.front(), (Vec3{0, 0.24, 0}));
  EXPECT_EQ(crack.vertices.back(), (Vec3{0.5, 0.3, 0}));
  EXPECT_NE(std::find(crack.vertices.begin(), crack.vertices.end(), Vec3{0.3, 0.24, 0}),
            crack.vertices.end());
  for (std::size_t k = 1; k < crack.vertices.size(); ++k)
    EXPECT_LE(std::hypot(crack.vertices[k][0] - crack.vertices[k - 1][0],
                         crack.vertices[k][1] - crack.vertices[k - 1][1]),
              2 * d * (1 + 1e-9));

  const auto polyline = ppm::discretization::crack_from_polyline(
      "notch", {{0, 0.24, 0}, {0.3, 0.24, 0}, {0.5, 0.3, 0}});
  Index n_gmsh = 0, n_poly = 0;
  const auto cut_gmsh = precut(p, crack, &n_gmsh);
  const auto cut_poly = precut(p, polyline, &n_poly);
  EXPECT_GT(n_gmsh, 100);
  EXPECT_EQ(n_gmsh, n_poly);
  EXPECT_EQ(cut_gmsh, cut_poly);
}

TEST(PhysicalCracks, SurfaceCutsTheSameBondsAsThePolygon) {
  const double d = 0.1;
  const auto cad = CadDomain::load(data("crack_3d.geo"), 3, d);
  const Points p = cad->fill({0, 0, 0});
  ASSERT_EQ(p.size(), 10 * 10 * 5);
  const auto crack = cad->crack("notch");
  EXPECT_EQ(crack.dim, 3);
  // The meshed rectangle is planar and convex: its hull's fan, 4 corners, 2 triangles.
  EXPECT_EQ(crack.vertices.size(), 4u);
  EXPECT_EQ(crack.triangles.size(), 2u);
  double area = 0.0;
  for (const auto& t : crack.triangles) {
    const Vec3& a = crack.vertices[static_cast<std::size_t>(t[0])];
    const Vec3& b = crack.vertices[static_cast<std::size_t>(t[1])];
    const Vec3& c = crack.vertices[static_cast<std::size_t>(t[2])];
    EXPECT_NEAR(a[2], 0.24, 1e-12);
    area += 0.5 * std::abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
  }
  EXPECT_NEAR(area, 0.5, 1e-12);
  const auto polygon = ppm::discretization::crack_from_polygon(
      "notch", {{0, 0, 0.24}, {0.5, 0, 0.24}, {0.5, 1, 0.24}, {0, 1, 0.24}});
  Index n_gmsh = 0, n_poly = 0;
  const auto cut_gmsh = precut(p, crack, &n_gmsh);
  const auto cut_poly = precut(p, polygon, &n_poly);
  EXPECT_GT(n_gmsh, 100);
  EXPECT_EQ(n_gmsh, n_poly);
  EXPECT_EQ(cut_gmsh, cut_poly);
}

TEST(PhysicalCracks, WrongGroupsAreInputErrors) {
  const auto cad2 = CadDomain::load(data("crack_2d.geo"), 2, 0.05);
  EXPECT_THROW(cad2->crack("plate"), InputError);    // a surface in 2D
  EXPECT_THROW(cad2->crack("nothing"), InputError);  // unknown
  const auto disc = CadDomain::load(data("disc_with_hole.geo"), 2, 0.05);
  try {
    disc->crack("inner");
    ADD_FAILURE() << "a closed curve is no crack";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("closed"), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------ through build_model

TEST(CadBackend, BuildModelWithGmshDomainSetsRegionsAndCrack) {
  const std::string yaml = R"(ppm: 1
dimension: 2
geometry:
  domain: {gmsh: crack_2d.geo}
  spacing: 0.02
  horizon_ratio: 3.0
  cracks: [{name: notch, gmsh_physical: notch}]
  sets:
    upper: {box: {min: [0, 0.25], max: [1, 0.5]}}
    base: {gmsh_physical: plate, minus: [upper]}
  regions:
    - {material: stiff, box: {min: [0.5, 0], max: [1, 0.5]}}
materials:
  soft: {bulk_modulus: 2.0e6, shear_modulus: 1.0e6}
  stiff: {bulk_modulus: 2.0e8, shear_modulus: 1.0e8}
boundary_conditions:
  - {set: upper, displacement: {x: 0, y: 0}}
time: {end: 1, step: 1}
)";
  // The scene "lives" in the data folder, so the gmsh file is found relative to it.
  const ppm::io::Scene scene = ppm::io::parse_scene_text(yaml, data("scene.yaml"));
  const auto backend = ppm::geometry::cad_backend();
  const auto model = ppm::simulation::build_model(scene, &backend);
  EXPECT_EQ(model.points.size(), 50 * 25);
  ASSERT_EQ(model.cracks.size(), 1u);
  EXPECT_EQ(model.cracks[0].name, "notch");
  const auto summary = ppm::simulation::summarize(model);
  ASSERT_EQ(summary.cut_per_crack.size(), 1u);
  Index want = 0;
  precut(model.points,
         ppm::discretization::crack_from_polyline("notch",
                                                  {{0, 0.24, 0}, {0.3, 0.24, 0}, {0.5, 0.3, 0}}),
         &want);
  EXPECT_EQ(summary.cut_per_crack[0].second, want);
  Index stiff = 0;
  for (auto r : model.points.region) stiff += r == 1;
  EXPECT_EQ(stiff, 25 * 25);
}

}  // namespace
