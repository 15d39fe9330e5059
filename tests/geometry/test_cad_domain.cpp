// CAD domains: lattice fill of gmsh files against exact areas/volumes and against
// libppm's primitive domains, the 2D/3D inside tests against reference decisions,
// errors naming the file, the directory sweep, and the inside-test throughput.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <numbers>
#include <random>
#include <string>

#include "core/error.hpp"
#include "discretization/domain.hpp"
#include "geometry/cad_backend.hpp"
#include "geometry/cad_solid.hpp"
#include "geometry/geo_sweep.hpp"

namespace {

using ppm::Index;
using ppm::InputError;
using ppm::Vec3;
using ppm::discretization::Points;
using ppm::geometry::CadDomain;

std::string data(const std::string& name) {
  return std::string(PPM_SOURCE_DIR) + "/tests/geometry/data/" + name;
}

double total_volume(const Points& p) {
  double v = 0.0;
  for (double vi : p.volume) v += vi;
  return v;
}

void expect_same_points(const Points& a, const Points& b) {
  ASSERT_EQ(a.dim, b.dim);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.spacing, b.spacing);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(a.origin[c], b.origin[c]) << "origin " << c;
  EXPECT_EQ(a.lattice, b.lattice);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.volume, b.volume);
  EXPECT_EQ(a.region, b.region);
}

/// Error message of an InputError thrown by f ("" when none is thrown).
template <class F>
std::string input_error(F f, std::string* file = nullptr) {
  try {
    f();
  } catch (const InputError& e) {
    if (file && !e.diagnostics().empty()) *file = e.diagnostics()[0].file;
    return e.what();
  }
  return "";
}

// ------------------------------------------------------------------ areas and volumes

// |N d^dim - exact| <= (boundary measure) * d: at most one lattice layer along the
// boundary, a bound that halves with d.
TEST(CadDomain, RectangleAreaWithinOneLayerAtTwoSpacings) {
  const double area = 0.5, perimeter = 3.0;
  for (const double d : {0.02, 0.01}) {
    const auto cad = CadDomain::load(data("rectangle.geo"), 2, d);
    EXPECT_EQ(cad->num_cells(), 1);
    EXPECT_NEAR(cad->measure(), area, 1e-12);
    // Aligned lattice: exactly (L/d)(H/d) cell centres.
    const Points aligned = cad->fill({0, 0, 0});
    EXPECT_EQ(aligned.size(), std::lround(1.0 / d) * std::lround(0.5 / d));
    const Points shifted = cad->fill({0.0031, -0.0073, 0});
    EXPECT_LE(std::abs(total_volume(shifted) - area), perimeter * d) << "d = " << d;
    EXPECT_GT(shifted.size(), 0);
  }
}

TEST(CadDomain, DiscWithHoleAreaWithinOneLayerAtTwoSpacings) {
  const double pi = std::numbers::pi;
  const double area = pi * (0.5 * 0.5 - 0.2 * 0.2);
  const double perimeter = 2 * pi * (0.5 + 0.2);
  for (const double d : {0.02, 0.01}) {
    const auto cad = CadDomain::load(data("disc_with_hole.geo"), 2, d);
    // The meshed boundary's area: chords of length <= 2d lose at most (2d)^2/(8R) per
    // unit length of the outer circle and add as much on the hole.
    EXPECT_NEAR(cad->measure(), area, perimeter * (2 * d) * (2 * d) / (8 * 0.2));
    const Points p = cad->fill({0.0013, 0.0021, 0});
    const double err = std::abs(total_volume(p) - area);
    EXPECT_LE(err, perimeter * d) << "d = " << d;
    // No point in the hole, none outside the disc (beyond the chord error).
    for (Index i = 0; i < p.size(); ++i) {
      const double* x = p.coords(i);
      EXPECT_LE(std::hypot(x[0], x[1]), 0.5 + 1e-12);
      EXPECT_GE(std::hypot(x[0] - 0.1, x[1] - 0.05), 0.2 - d * d / 0.2);
    }
  }
}

TEST(CadDomain, SphereVolumeWithinOneLayerAtTwoSpacings) {
  const double pi = std::numbers::pi;
  const double r = 0.5;
  const double volume = 4.0 / 3.0 * pi * r * r * r;
  const double surface = 4 * pi * r * r;
  for (const double d : {0.05, 0.025}) {
    const auto cad = CadDomain::load(data("sphere.geo"), 3, d);
    EXPECT_NEAR(cad->measure(), volume, surface * (2 * d) * (2 * d) / (8 * r));
    const Points p = cad->fill({0.004, -0.003, 0.002});
    EXPECT_LE(std::abs(total_volume(p) - volume), surface * d) << "d = " << d;
    for (Index i = 0; i < p.size(); ++i) {
      const double* x = p.coords(i);
      EXPECT_LE(std::hypot(x[0] - 0.1, x[1] + 0.2, x[2] - 0.3), r + 1e-12);
    }
  }
}

TEST(CadDomain, BoxVolumeWithinOneLayerAtTwoSpacings) {
  const double volume = 1.0 * 0.5 * 0.25;
  const double surface = 2 * (0.5 + 0.25 + 0.125);
  for (const double d : {0.05, 0.025}) {
    const auto cad = CadDomain::load(data("box.geo"), 3, d);
    EXPECT_NEAR(cad->measure(), volume, 1e-12);
    const Points p = cad->fill({0.0071, 0.0013, -0.0042});
    EXPECT_LE(std::abs(total_volume(p) - volume), surface * d) << "d = " << d;
  }
}

// The 3D box through gmsh (.geo and .brep) is the primitive box point for point: same
// lattice, same order, same coordinates, including lattices whose points lie exactly on
// the faces (origin -d/2: the boundary rule keeps them in both).
TEST(CadDomain, BoxMatchesFillLatticeOfTheBoxShapeExactly) {
  ppm::discretization::Domain box;
  box.shapes.push_back(ppm::discretization::BoxShape{{0, 0, 0}, {1, 0.5, 0.25}});
  const double d = 0.05;
  for (const char* file : {"box.geo", "box.brep"}) {
    const auto cad = CadDomain::load(data(file), 3, d);
    for (const Vec3 origin :
         {Vec3{0, 0, 0}, Vec3{0.013, -0.021, 0.007}, Vec3{-d / 2, -d / 2, -d / 2}}) {
      SCOPED_TRACE(std::string(file) + " origin " + std::to_string(origin[0]));
      const Points want = ppm::discretization::fill_lattice(box, 3, d, origin);
      expect_same_points(cad->fill(origin), want);
    }
  }
}

TEST(CadDomain, RectangleMatchesFillLatticeAndMshMatchesGeo) {
  ppm::discretization::Domain rect;
  rect.shapes.push_back(ppm::discretization::BoxShape{{0, 0, 0}, {1, 0.5, 0}});
  const double d = 0.025;
  const auto geo = CadDomain::load(data("rectangle.geo"), 2, d);
  // A .msh saved with only its physical surface: the boundary comes from the triangles.
  const auto msh = CadDomain::load(data("rectangle_surface_only.msh"), 2, d);
  for (const Vec3 origin : {Vec3{0, 0, 0}, Vec3{0.004, 0.011, 0}, Vec3{-d / 2, -d / 2, 0}}) {
    const Points want = ppm::discretization::fill_lattice(rect, 2, d, origin);
    expect_same_points(geo->fill(origin), want);
    expect_same_points(msh->fill(origin), want);
  }
}

TEST(CadDomain, TwoSurfacesSharingACurveFillTheirUnionOnce) {
  ppm::discretization::Domain rect;
  rect.shapes.push_back(ppm::discretization::BoxShape{{0, 0, 0}, {1, 0.5, 0}});
  const double d = 0.02;
  const auto cad = CadDomain::load(data("two_materials.geo"), 2, d);
  EXPECT_EQ(cad->num_cells(), 2);
  EXPECT_NEAR(cad->measure(), 0.5, 1e-12);
  // Origin -d/2 puts a lattice column exactly on the shared curve x = 0.4.
  const Vec3 origin{-d / 2, 0, 0};
  expect_same_points(cad->fill(origin), ppm::discretization::fill_lattice(rect, 2, d, origin));
}

// ------------------------------------------------------------------ inside tests

// The banded 2D test against Polygon_2::bounded_side on every loop, on a star with a
// square hole: random points, the vertices, points on edges and just off them.
TEST(CadSolid, Banded2DTestEqualsPolygonBoundedSide) {
  std::vector<Vec3> nodes;
  std::vector<std::array<Index, 2>> segs;
  const int n = 37;
  for (int k = 0; k < n; ++k) {
    const double t = 2 * std::numbers::pi * k / n;
    const double r = k % 2 == 0 ? 1.0 : 0.45;
    nodes.push_back({r * std::cos(t), r * std::sin(t), 0});
    segs.push_back({k, (k + 1) % n});
  }
  const Index h = static_cast<Index>(nodes.size());
  for (const auto& v :
       {Vec3{-0.2, -0.2, 0}, Vec3{0.2, -0.2, 0}, Vec3{0.2, 0.2, 0}, Vec3{-0.2, 0.2, 0}})
    nodes.push_back(v);
  for (Index k = 0; k < 4; ++k) segs.push_back({h + k, h + (k + 1) % 4});
  const double tol = 1e-9;
  const auto solid = ppm::geometry::make_solid_2d(nodes, segs, tol, "star", "star");
  EXPECT_EQ(solid->components(), 2);

  std::vector<double> x;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.1, 1.1);
  for (int k = 0; k < 20000; ++k) {
    x.push_back(u(rng));
    x.push_back(u(rng));
  }
  std::uniform_real_distribution<double> t01(0.0, 1.0);
  for (const auto& s : segs) {
    const Vec3& a = nodes[static_cast<std::size_t>(s[0])];
    const Vec3& b = nodes[static_cast<std::size_t>(s[1])];
    x.insert(x.end(), {a[0], a[1]});
    for (int k = 0; k < 5; ++k) {
      const double t = t01(rng);
      const double px = a[0] + t * (b[0] - a[0]), py = a[1] + t * (b[1] - a[1]);
      for (const double off : {0.0, 0.5 * tol, 3 * tol, -3 * tol, 1e-6})
        x.insert(x.end(), {px, py + off});
    }
    x.insert(x.end(), {0.0, a[1]});  // a horizontal through a vertex
  }
  const Index m = static_cast<Index>(x.size() / 2);
  std::vector<std::uint8_t> in(static_cast<std::size_t>(m));
  solid->classify(x.data(), m, 2, in.data());
  Index inside = 0;
  for (Index i = 0; i < m; ++i) {
    const bool want = ppm::geometry::solid_2d_reference_contains(*solid, x[2 * i], x[2 * i + 1]);
    ASSERT_EQ(in[static_cast<std::size_t>(i)] != 0, want)
        << "point " << x[2 * i] << ", " << x[2 * i + 1];
    inside += want;
  }
  EXPECT_GT(inside, 1000);
  EXPECT_LT(inside, m - 1000);
}

// 3D: a box shell with a box-shaped cavity (two closed components); against the exact
// decision with the documented tolerance rule.
TEST(CadSolid, Box3DWithCavityEqualsExactDecision) {
  std::vector<Vec3> nodes;
  std::vector<std::array<Index, 3>> tris;
  const auto add_box = [&](Vec3 lo, Vec3 hi) {
    const Index b = static_cast<Index>(nodes.size());
    for (int k = 0; k < 8; ++k)
      nodes.push_back({k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]});
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
      tris.push_back({b + q[0], b + q[1], b + q[2]});
      tris.push_back({b + q[0], b + q[2], b + q[3]});
    }
  };
  const Vec3 lo{0, 0, 0}, hi{1, 0.8, 0.6}, clo{0.25, 0.25, 0.25}, chi{0.5, 0.5, 0.5};
  add_box(lo, hi);
  add_box(clo, chi);
  const double tol = 1e-9;
  const auto solid = ppm::geometry::make_solid_3d(nodes, tris, tol, "box", "box");
  EXPECT_EQ(solid->components(), 2);
  EXPECT_NEAR(solid->measure(), 1 * 0.8 * 0.6 - 0.25 * 0.25 * 0.25, 1e-12);

  // Distance from p to a box's boundary (its surface), exact for axis-aligned boxes.
  const auto surface_distance = [](const double* p, Vec3 a, Vec3 b) {
    double out = 0, in = 1e300;
    for (int c = 0; c < 3; ++c) {
      const double e = std::max({a[c] - p[c], 0.0, p[c] - b[c]});
      out += e * e;
      in = std::min({in, p[c] - a[c], b[c] - p[c]});
    }
    return out > 0 ? std::sqrt(out) : in;
  };
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.1, 1.1);
  std::uniform_int_distribution<int> pick(0, 5);
  std::vector<double> x;
  for (int k = 0; k < 20000; ++k) {
    double p[3] = {u(rng), u(rng) * 0.8, u(rng) * 0.6};
    if (k % 4 == 0) {  // snap one coordinate onto a face plane, possibly just off it
      const int c = pick(rng) % 3;
      const double planes[4] = {lo[c], hi[c], clo[c], chi[c]};
      const double offs[5] = {0, 0.5 * tol, -0.5 * tol, 3 * tol, -3 * tol};
      p[c] = planes[pick(rng) % 4] + offs[pick(rng) % 5];
    }
    x.insert(x.end(), p, p + 3);
  }
  const Index m = static_cast<Index>(x.size() / 3);
  std::vector<std::uint8_t> in(static_cast<std::size_t>(m));
  solid->classify(x.data(), m, 3, in.data());
  for (Index i = 0; i < m; ++i) {
    const double* p = x.data() + 3 * i;
    bool in_outer = true, in_cavity = true;
    for (int c = 0; c < 3; ++c) {
      in_outer = in_outer && p[c] > lo[c] && p[c] < hi[c];
      in_cavity = in_cavity && p[c] > clo[c] && p[c] < chi[c];
    }
    const bool near = std::abs(surface_distance(p, lo, hi)) <= tol ||
                      std::abs(surface_distance(p, clo, chi)) <= tol;
    const bool want = near || (in_outer && !in_cavity);
    ASSERT_EQ(in[static_cast<std::size_t>(i)] != 0, want)
        << "point " << p[0] << ", " << p[1] << ", " << p[2];
  }
}

// Whole-row classification (one AABB query per row, parity of the sorted crossings)
// against the point-by-point test and the exact decision, on an octahedron
// |x| + |y| + |z| <= 1: slanted faces, rows through its vertices and edges (degenerate
// projections), rows and points on and just off the faces.
TEST(CadSolid, RowClassificationEqualsPointwiseOnOctahedron) {
  std::vector<Vec3> nodes = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<std::array<Index, 3>> tris;
  for (Index a : {0, 1})
    for (Index b : {2, 3})
      for (Index c : {4, 5}) tris.push_back({a, b, c});
  const double tol = 1e-9;
  const auto solid = ppm::geometry::make_solid_3d(nodes, tris, tol, "octahedron", "octahedron");
  EXPECT_NEAR(solid->measure(), 4.0 / 3.0, 1e-12);

  std::vector<double> xs;
  for (int i = -60; i <= 60; ++i) xs.push_back(i / 50.0);
  for (const double v : {0.3, 0.5 + 0.4 * tol, 0.7 - 3 * tol, 1.0 / 3.0}) xs.push_back(v);
  std::sort(xs.begin(), xs.end());
  std::vector<double> rows;  // (y, z) pairs
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.05, 1.05);
  for (int k = 0; k < 400; ++k) rows.insert(rows.end(), {u(rng), u(rng)});
  for (const double y : {0.0, 0.2, 0.5, 1.0, -1.0})
    for (const double z : {0.0, 0.3, 0.5, 1.0 - y, -(1.0 - y)}) rows.insert(rows.end(), {y, z});
  for (const double off : {0.5 * tol, -0.5 * tol, 3 * tol, -3 * tol})  // just off an edge
    rows.insert(rows.end(), {0.5 + off, 0.5});
  const Index nx = static_cast<Index>(xs.size());
  const Index nr = static_cast<Index>(rows.size() / 2);
  std::vector<std::uint8_t> by_row(static_cast<std::size_t>(nx * nr));
  solid->classify_rows(xs.data(), nx, rows.data(), nr, 3, by_row.data());
  std::vector<double> pts;
  for (Index r = 0; r < nr; ++r)
    for (Index i = 0; i < nx; ++i) pts.insert(pts.end(), {xs[i], rows[2 * r], rows[2 * r + 1]});
  std::vector<std::uint8_t> by_point(by_row.size());
  solid->classify(pts.data(), nx * nr, 3, by_point.data());
  Index inside = 0;
  for (Index k = 0; k < nx * nr; ++k) {
    const double* p = pts.data() + 3 * k;
    const double l1 = std::abs(p[0]) + std::abs(p[1]) + std::abs(p[2]);
    ASSERT_EQ(by_row[static_cast<std::size_t>(k)], by_point[static_cast<std::size_t>(k)])
        << "point " << p[0] << ", " << p[1] << ", " << p[2];
    // Outside, the distance to the octahedron is at least (l1 - 1)/sqrt(3): beyond the
    // tolerance shell the decision is exact.
    if (l1 < 1 - 1e-12 || l1 > 1 + 2 * std::sqrt(3.0) * tol) {
      EXPECT_EQ(by_row[static_cast<std::size_t>(k)] != 0, l1 < 1)
          << p[0] << ", " << p[1] << ", " << p[2];
    }
    inside += by_row[static_cast<std::size_t>(k)];
  }
  EXPECT_GT(inside, 1000);
}

// ------------------------------------------------------------------ errors

TEST(CadDomain, SyntaxErrorNamesTheFileAndLine) {
  std::string file;
  const std::string msg =
      input_error([] { CadDomain::load(data("syntax_error.geo"), 2, 0.05); }, &file);
  EXPECT_EQ(file, data("syntax_error.geo"));
  EXPECT_NE(msg.find("syntax_error.geo"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("syntax error"), std::string::npos) << msg;
  // gmsh's parser still works afterwards.
  EXPECT_EQ(CadDomain::load(data("rectangle.geo"), 2, 0.05)->fill({0, 0, 0}).size(), 200);
}

TEST(CadDomain, OpenGeometryIsAnInputErrorSayingWhereItIsOpen) {
  std::string file;
  std::string msg = input_error([] { CadDomain::load(data("open_curves.geo"), 2, 0.05); }, &file);
  EXPECT_EQ(file, data("open_curves.geo"));
  EXPECT_NE(msg.find("open_curves.geo"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not closed"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2 curve end point(s)"), std::string::npos) << msg;

  msg = input_error([] { CadDomain::load(data("open_shell.geo"), 3, 0.1); }, &file);
  EXPECT_EQ(file, data("open_shell.geo"));
  EXPECT_NE(msg.find("not a closed surface"), std::string::npos) << msg;
  EXPECT_NE(msg.find("border edge"), std::string::npos) << msg;
}

// gmsh runs `Exit;` by ending the process: such files (directly or through Include)
// are refused before gmsh reads them.
TEST(CadDomain, GeoCallingExitIsRefused) {
  std::string file;
  std::string msg = input_error([] { CadDomain::load(data("calls_exit.geo"), 2, 0.05); }, &file);
  EXPECT_EQ(file, data("calls_exit.geo"));
  EXPECT_NE(msg.find("calls_exit.geo:3: the file calls Exit"), std::string::npos) << msg;
  msg = input_error([] { CadDomain::load(data("includes_exit.geo"), 2, 0.05); }, &file);
  EXPECT_EQ(file, data("calls_exit.geo"));
}

TEST(CadDomain, OtherInputErrorsNameTheFile) {
  EXPECT_NE(input_error([] { CadDomain::load(data("missing.geo"), 2, 0.1); }).find("not found"),
            std::string::npos);
  EXPECT_NE(input_error([] { CadDomain::load(data("box.geo"), 2, 0.1); }).find("volume"),
            std::string::npos);
  EXPECT_NE(input_error([] { CadDomain::load(data("box.geo"), 3, 0.0); }).find("spacing"),
            std::string::npos);
  const std::string msg = input_error([] {
    const auto cad = CadDomain::load(data("rectangle.geo"), 2, 0.1);
    cad->physical_points(cad->fill({0, 0, 0}), "bottm");
  });
  EXPECT_NE(msg.find("no physical group named 'bottm'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'bottom' (curve)"), std::string::npos) << msg;
}

// Garbage CAD files (OpenCASCADE's STEP and BREP readers) and a mesh file cut off in
// its $Elements section: InputErrors naming the file and saying what is wrong.
TEST(CadDomain, GarbageCadAndTruncatedMeshNameTheFile) {
  const std::pair<const char*, std::vector<const char*>> cases[] = {
      {"garbage.step", {"could not read the file as a STEP file (OpenCASCADE)"}},
      {"garbage.brep", {"not a valid BREP file"}},
      {"truncated.msh", {"could not read the file as a gmsh mesh file", "Could not read elements"}},
  };
  for (const auto& [name, phrases] : cases) {
    std::string file;
    const std::string msg = input_error([&] { CadDomain::load(data(name), 0, 0.05); }, &file);
    EXPECT_EQ(file, data(name)) << msg;
    EXPECT_EQ(msg.rfind(data(name) + ": ", 0), 0u) << msg;
    for (const char* phrase : phrases) EXPECT_NE(msg.find(phrase), std::string::npos) << msg;
  }
  // gmsh still reads good files afterwards.
  EXPECT_EQ(CadDomain::load(data("rectangle.geo"), 2, 0.05)->fill({0, 0, 0}).size(), 200);
}

// ------------------------------------------------------------------ sweep

TEST(GeoSweep, ClassifiesTheTestDataFiles) {
  const auto entries = ppm::geometry::sweep_geo_files(data(""), {});
  std::map<std::string, ppm::geometry::SweepEntry> by_name;
  for (const auto& e : entries) {
    by_name[std::filesystem::path(e.file).filename().string()] = e;
    std::cout << "sweep " << ppm::geometry::to_string(e.outcome) << " " << e.file << " (dim "
              << e.dim << ", " << e.points << " points, " << e.seconds << " s): " << e.reason
              << "\n";
  }
  using O = ppm::geometry::SweepEntry::Outcome;
  for (const char* f :
       {"rectangle.geo", "disc_with_hole.geo", "two_materials.geo", "crack_2d.geo"}) {
    EXPECT_EQ(by_name[f].outcome, O::taken) << f;
    EXPECT_EQ(by_name[f].dim, 2) << f;
  }
  for (const char* f : {"box.geo", "sphere.geo", "crack_3d.geo"}) {
    EXPECT_EQ(by_name[f].outcome, O::taken) << f;
    EXPECT_EQ(by_name[f].dim, 3) << f;
  }
  for (const char* f : {"syntax_error.geo", "open_curves.geo", "open_shell.geo", "calls_exit.geo",
                        "includes_exit.geo"})
    EXPECT_EQ(by_name[f].outcome, O::skipped) << f;
  EXPECT_NE(by_name["syntax_error.geo"].reason.find("syntax error"), std::string::npos);
  EXPECT_EQ(entries.size(), 12u);
  // About the target number of lattice sites in the bounding box (4000 in 2D).
  EXPECT_NEAR(static_cast<double>(by_name["rectangle.geo"].points), 4000, 200);
}

// ------------------------------------------------------------------ throughput

// Candidates per second of the inside test (reported, not asserted beyond sanity), with
// the primitive fill of the same shape for comparison.
TEST(CadDomain, InsideTestThroughput) {
  const auto time = [](auto f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  {
    const double d = 0.0025;
    const auto cad = CadDomain::load(data("disc_with_hole.geo"), 2, d);
    Points p;
    const double t = time([&] { p = cad->fill({0, 0, 0}); });
    const double candidates = std::pow(1.0 / d, 2);
    ppm::discretization::Domain prim;
    prim.shapes.push_back(ppm::discretization::SphereShape{{0, 0, 0}, 0.5});
    prim.holes.push_back(ppm::discretization::SphereShape{{0.1, 0.05, 0}, 0.2});
    const double tp = time([&] { ppm::discretization::fill_lattice(prim, 2, d, {0, 0, 0}); });
    std::cout << "2D disc with hole, d = " << d << ": " << p.size() << " points, "
              << candidates / t / 1e6 << " M candidates/s (CAD fill " << t << " s; primitive fill "
              << tp << " s)\n";
    RecordProperty("inside_2d_candidates_per_s", std::to_string(candidates / t));
    EXPECT_NEAR(total_volume(p), std::numbers::pi * 0.21, 2 * std::numbers::pi * 0.7 * d);
  }
  {
    const double d = 0.01;
    const auto cad = CadDomain::load(data("sphere.geo"), 3, d);
    Points p;
    const double t = time([&] { p = cad->fill({0, 0, 0}); });
    const double candidates = std::pow(1.0 / d, 3);
    ppm::discretization::Domain prim;
    prim.shapes.push_back(ppm::discretization::SphereShape{{0.1, -0.2, 0.3}, 0.5});
    const double tp = time([&] { ppm::discretization::fill_lattice(prim, 3, d, {0, 0, 0}); });
    std::cout << "3D sphere, d = " << d << ": " << p.size() << " points, " << candidates / t / 1e6
              << " M candidates/s (CAD fill " << t << " s; primitive fill " << tp << " s)\n";
    RecordProperty("inside_3d_candidates_per_s", std::to_string(candidates / t));
    EXPECT_NEAR(total_volume(p), 4.0 / 3.0 * std::numbers::pi / 8, std::numbers::pi * d);
  }
}

}  // namespace
