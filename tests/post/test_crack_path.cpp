// Crack-path extraction (post/crack_path.hpp) on synthetic broken-bond sets of a known
// geometry (every bond crossing the true crack broken): extracted paths within 0.5 d
// (Hausdorff, away from delta-neighbourhoods of tips and junctions) of the truth, tips
// within delta/2, lengths within 2 % + delta; 3D surfaces likewise with area within
// 2 % + (delta/2) * perimeter, and the front within delta/2 of the true edge.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>

#include "post/crack_path.hpp"
#include "synthetic.hpp"

namespace ppm::post::testing {
namespace {

struct Truth {
  std::vector<std::vector<Vec3>> lines;
  std::vector<Vec3> tips;
  std::vector<Vec3> junctions;
  std::size_t cracks = 1;
};

/// Runs the extraction on the bonds crossing the truth and checks the four criteria.
void check_2d(const Truth& t, double d, double m, const char* name) {
  const io::Model model = lattice_model(2, {80, 60, 0}, d, m);
  const double delta = m * d;
  std::vector<discretization::Crack> cracks;
  std::vector<Polyline> truth;
  double true_length = 0;
  for (const auto& l : t.lines) {
    cracks.push_back(polyline_crack(l));
    truth.push_back(Polyline{l});
    true_length += truth.back().length();
  }
  const auto mask = crossing_bonds(model, cracks);
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  const BondCloud cloud = bond_cloud(model.points, model.family, mask, fo);
  const auto paths = extract_paths(cloud, d, delta);
  ASSERT_EQ(paths.size(), t.cracks) << name;

  std::vector<Polyline> got;
  std::vector<Vec3> tips, junctions;
  double length = 0;
  for (const auto& p : paths) {
    got.insert(got.end(), p.branches.begin(), p.branches.end());
    tips.insert(tips.end(), p.tips.begin(), p.tips.end());
    junctions.insert(junctions.end(), p.junctions.begin(), p.junctions.end());
    length += p.length;
  }
  std::vector<Vec3> special = t.tips;
  special.insert(special.end(), t.junctions.begin(), t.junctions.end());
  const double h = hausdorff_away(got, truth, special, delta, 0.05 * d);
  double tip_err = 0;
  for (const auto& tt : t.tips) tip_err = std::max(tip_err, min_dist(tt, tips));
  std::printf(
      "[%s] cracks %zu branches %zu tips %zu junctions %zu: Hausdorff %.3f d, "
      "tip error %.3f d, length %.4f vs %.4f (%.2f %%)\n",
      name, paths.size(), got.size(), tips.size(), junctions.size(), h / d, tip_err / d, length,
      true_length, 100.0 * (length - true_length) / true_length);
  EXPECT_EQ(tips.size(), t.tips.size()) << name;
  EXPECT_EQ(junctions.size(), t.junctions.size()) << name;
  EXPECT_LE(h, 0.5 * d) << name;
  EXPECT_LE(tip_err, 0.5 * delta) << name;
  EXPECT_LE(std::abs(length - true_length), 0.02 * true_length + delta) << name;
  for (const auto& j : t.junctions) {
    if (!junctions.empty()) {
      EXPECT_LE(min_dist(j, junctions), delta) << name;
    }
  }
}

TEST(CrackPath2D, StraightOblique) {
  check_2d({{{{15.3, 20.2, 0}, {62.7, 41.1, 0}}}, {{15.3, 20.2, 0}, {62.7, 41.1, 0}}, {}}, 1.0, 3.0,
           "straight");
}

TEST(CrackPath2D, StraightAlongLatticeFinerUnits) {
  // Along a lattice row (the most lattice-biased case), in metres with m = 4.
  const double d = 0.005;
  check_2d({{{{10.0 * d, 30.0 * d, 0}, {70.0 * d, 30.0 * d, 0}}},
            {{10.0 * d, 30.0 * d, 0}, {70.0 * d, 30.0 * d, 0}},
            {}},
           d, 4.0, "straight-aligned-m4");
}

TEST(CrackPath2D, CircularArc) {
  const auto a = arc({40.0, 8.0, 0}, 30.0, 25.0, 155.0);
  check_2d({{a}, {a.front(), a.back()}, {}}, 1.0, 3.0, "arc");
}

TEST(CrackPath2D, YBranch) {
  const Vec3 j{36.2, 30.4, 0};
  const Vec3 a{8.3, 29.1, 0}, b{68.6, 49.3, 0}, c{66.1, 10.7, 0};
  check_2d({{{a, j}, {j, b}, {j, c}}, {a, b, c}, {j}}, 1.0, 3.0, "Y-branch");
}

TEST(CrackPath2D, TwoSeparateCracks) {
  const Vec3 a0{8.2, 12.3, 0}, a1{36.1, 22.6, 0};
  const Vec3 b0{44.3, 38.2, 0}, b1{71.2, 50.7, 0};
  Truth t{{{a0, a1}, {b0, b1}}, {a0, a1, b0, b1}, {}, 2};
  check_2d(t, 1.0, 3.0, "two-cracks");
}

/// Height-field truth z = f(x, y) over [x0, x1] x [y0, y1], triangulated n x n.
struct Surface3 {
  double x0, x1, y0, y1;
  std::function<double(double, double)> f;
};

discretization::Crack triangulate(const Surface3& s, int n) {
  discretization::Crack c;
  c.name = "truth";
  c.dim = 3;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = s.x0 + (s.x1 - s.x0) * i / n, y = s.y0 + (s.y1 - s.y0) * j / n;
      c.vertices.push_back({x, y, s.f(x, y)});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const Index v0 = j * (n + 1) + i, v1 = v0 + 1, v2 = v0 + n + 2, v3 = v0 + n + 1;
      c.triangles.push_back({v0, v1, v2});
      c.triangles.push_back({v0, v2, v3});
    }
  return c;
}

double mesh_distance(const Vec3& p, const std::vector<Vec3>& v,
                     const std::vector<std::array<Index, 3>>& tri) {
  double best = 1e300;
  for (const auto& t : tri)
    best = std::min(best, point_triangle_distance(p, v[t[0]], v[t[1]], v[t[2]]));
  return best;
}

void check_3d(const Surface3& s, const char* name) {
  const double d = 1.0, m = 3.0, delta = m * d;
  const io::Model model = lattice_model(3, {32, 32, 20}, d, m);
  const auto truth = triangulate(s, 12);
  const auto mask = crossing_bonds(model, {truth});
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m;
  const BondCloud cloud = bond_cloud(model.points, model.family, mask, fo);
  const auto surfaces = extract_surfaces(cloud, d, delta);
  ASSERT_EQ(surfaces.size(), 1u) << name;
  const auto& got = surfaces[0];
  double true_area = 0;
  for (const auto& t : truth.triangles) {
    const auto& a = truth.vertices[t[0]];
    const auto& b = truth.vertices[t[1]];
    const auto& c = truth.vertices[t[2]];
    const Vec3 u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const Vec3 n{u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    true_area += 0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  }
  auto edge_dist = [&](const Vec3& p) {  // in-plane distance to the footprint's boundary
    const double dx = std::min(std::abs(p[0] - s.x0), std::abs(p[0] - s.x1));
    const double dy = std::min(std::abs(p[1] - s.y0), std::abs(p[1] - s.y1));
    const bool in = p[0] > s.x0 && p[0] < s.x1 && p[1] > s.y0 && p[1] < s.y1;
    if (in) return std::min(dx, dy);
    const double ox = std::max({s.x0 - p[0], 0.0, p[0] - s.x1});
    const double oy = std::max({s.y0 - p[1], 0.0, p[1] - s.y1});
    return std::hypot(ox, oy);
  };
  double h_got = 0, h_truth = 0, front = 0, perimeter = 2 * (s.x1 - s.x0 + s.y1 - s.y0);
  for (const auto& v : got.vertices)
    if (edge_dist(v) > delta)
      h_got = std::max(h_got, mesh_distance(v, truth.vertices, truth.triangles));
  for (int j = 0; j <= 20; ++j)
    for (int i = 0; i <= 20; ++i) {
      const double x = s.x0 + delta + (s.x1 - s.x0 - 2 * delta) * i / 20.0;
      const double y = s.y0 + delta + (s.y1 - s.y0 - 2 * delta) * j / 20.0;
      h_truth = std::max(h_truth, mesh_distance({x, y, s.f(x, y)}, got.vertices, got.triangles));
    }
  for (const auto& e : got.front) front = std::max({front, edge_dist(e[0]), edge_dist(e[1])});
  std::printf(
      "[%s] Hausdorff got->truth %.3f d, truth->got %.3f d, front %.3f d, "
      "area %.3f vs %.3f (%.2f %%), height field %d\n",
      name, h_got / d, h_truth / d, front / d, got.area, true_area,
      100.0 * (got.area - true_area) / true_area, got.height_field ? 1 : 0);
  EXPECT_LE(std::max(h_got, h_truth), 0.5 * d) << name;
  EXPECT_LE(front, 0.5 * delta) << name;
  EXPECT_LE(std::abs(got.area - true_area), 0.02 * true_area + 0.5 * delta * perimeter) << name;
  EXPECT_TRUE(got.height_field) << name;
}

TEST(CrackSurface3D, PlanarTilted) {
  check_3d({6.3, 25.7, 5.2, 26.4, [](double x, double y) { return 8.1 + 0.15 * x + 0.05 * y; }},
           "planar");
}

TEST(CrackSurface3D, Curved) {
  check_3d({6.3, 25.7, 5.2, 26.4,
            [](double x, double y) { return 9.7 + 0.015 * (x - 16.0) * (x - 16.0) + 0.05 * y; }},
           "curved");
}

/// A pre-cut notch along y = 30.2 from x = notch_start to the tip (30.2, 30.2) on an 80 x 60
/// lattice (d = 1, m = 3), and 35 units of growth from the tip at 40 degrees; the model's
/// broken bonds are the notch's and the growth's.
struct NotchWithGrowth {
  io::Model model = lattice_model(2, {80, 60, 0}, 1.0, 3.0);
  Vec3 tip{30.2, 30.2, 0};
  Vec3 end{};
  std::vector<std::uint8_t> broken;
  explicit NotchWithGrowth(double notch_start) {
    const double ang = 40.0 * 3.14159265358979323846 / 180.0;
    end = {tip[0] + 35.0 * std::cos(ang), tip[1] + 35.0 * std::sin(ang), 0};
    model.cracks = {discretization::crack_from_polyline("notch", {{notch_start, 30.2, 0}, tip})};
    discretization::FamilyOptions fo;
    fo.horizon_ratio = 3.0;
    model.family.precut.assign(model.family.neighbors.size(), 0);
    discretization::cut_bonds(model.points, fo, model.cracks, model.family);
    broken = crossing_bonds(model, {polyline_crack({tip, end})});
    for (std::size_t b = 0; b < broken.size(); ++b) broken[b] |= model.family.precut[b];
  }
};

// A notch shorter than 1.5 delta has both ends within reach of the growth: only the end the
// growth starts from (its tip, the nearer) gets the kink, once (before: the far end claimed
// the branch first, and both ends reported a kink, the far one at ~140 degrees).
TEST(CrackPath2D, ShortNotchHasOneKinkAtItsTip) {
  const NotchWithGrowth n(27.2);
  const Vec3 tip = n.tip;
  const StepCracks sc = analyse_step(n.model, n.broken, 1, 1.0);
  ASSERT_EQ(sc.paths.size(), 1u);
  const auto& p = sc.paths[0];
  ASSERT_EQ(p.kinks.size(), 1u);
  EXPECT_LE(dist(p.kinks[0].precut_tip, tip), 1e-12);
  EXPECT_NEAR(p.kinks[0].angle * 180.0 / 3.14159265358979323846, 40.0, 3.0);
  EXPECT_LE(dist(p.branches[p.kinks[0].branch].vertices.front(), tip), 3.0);
}

TEST(CrackPath2D, PrecutSeparatedFromGrowthWithKink) {
  // Pre-cut notch along y = 30.2 from x = 5.2 to 30.2, growth from its tip at 40 degrees.
  const NotchWithGrowth n(5.2);
  const Vec3 tip = n.tip, end = n.end;
  const StepCracks sc = analyse_step(n.model, n.broken, 7, 1.5);
  ASSERT_EQ(sc.precut.size(), 1u);
  EXPECT_NEAR(sc.precut[0].size, 25.0, 1e-12);
  ASSERT_EQ(sc.paths.size(), 1u);
  const auto& p = sc.paths[0];
  ASSERT_EQ(p.kinks.size(), 1u);
  ASSERT_EQ(p.tips.size(), 1u);
  const double kink_deg = p.kinks[0].angle * 180.0 / 3.14159265358979323846;
  std::printf("[kink] angle %.2f deg (truth 40), tip error %.3f d, growth length %.3f (35)\n",
              kink_deg, dist(p.tips[0], end), p.length);
  EXPECT_NEAR(kink_deg, 40.0, 3.0);
  EXPECT_LE(dist(p.tips[0], end), 1.5);
  EXPECT_LE(std::abs(p.length - 35.0), 0.02 * 35.0 + 3.0);
  // The growth's first vertex is at the notch tip, within delta.
  EXPECT_LE(dist(p.branches[p.kinks[0].branch].vertices.front(), tip), 3.0);
  EXPECT_GT(sc.broken_bonds, sc.precut_bonds);
  // JSON carries the same numbers.
  const auto j = to_json(sc);
  EXPECT_EQ(j["step"], 7);
  EXPECT_NEAR(j["cracks"][0]["kinks"][0]["angle_deg"].get<double>(), kink_deg, 1e-9);
  EXPECT_NEAR(j["cracks"][0]["length"].get<double>(), p.length, 1e-12);
}

TEST(CrackPath2D, NoBrokenBondsNoCracks) {
  const io::Model model = lattice_model(2, {20, 20, 0}, 1.0, 3.0);
  const std::vector<std::uint8_t> none(model.family.neighbors.size(), 0);
  const StepCracks sc = analyse_step(model, none, 0, 0.0);
  EXPECT_TRUE(sc.paths.empty());
  EXPECT_EQ(sc.broken_bonds, 0);
  EXPECT_EQ(sc.growth_size(), 0.0);
}

}  // namespace
}  // namespace ppm::post::testing
