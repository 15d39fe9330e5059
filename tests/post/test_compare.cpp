// Path and load-curve comparison (post/compare.hpp): identical paths give zero, a rigid
// normal shift s gives s (to 1e-12), a tangential shift gives s at the tips; the CSV
// readers; point-triangle distance against sampling; peak and RMS of load curves.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "post/compare.hpp"

namespace ppm::post {
namespace {

namespace fs = std::filesystem;

std::string temp_file(const std::string& name, const std::string& text) {
  const fs::path p =
      fs::temp_directory_path() / ("ppm_post_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(p) << text;
  return p.string();
}

TEST(Compare, IdenticalPathsGiveZero) {
  const std::vector<Polyline> a{{{{0.1, 0.2, 0}, {0.5, 0.35, 0}, {0.9, 0.3, 0}}}};
  const auto c = compare_paths(a, {{0.9, 0.3, 0}}, a, 1e-3);
  EXPECT_EQ(c.hausdorff, 0.0);
  EXPECT_EQ(c.mean_deviation, 0.0);
  EXPECT_EQ(c.max_deviation, 0.0);
  EXPECT_EQ(c.tip_distance, 0.0);
  EXPECT_DOUBLE_EQ(c.length_ratio, 1.0);
}

TEST(Compare, RigidNormalShiftOfStraightLine) {
  const Vec3 p0{0.013, 0.021, 0}, p1{0.41, 0.237, 0};
  const double tx = p1[0] - p0[0], ty = p1[1] - p0[1], l = std::hypot(tx, ty);
  const Vec3 n{-ty / l, tx / l, 0};
  for (double s : {1e-4, 3.7e-3, 0.05}) {
    const std::vector<Polyline> ref{{{p0, p1}}};
    const std::vector<Polyline> got{
        {{{p0[0] + s * n[0], p0[1] + s * n[1], 0}, {p1[0] + s * n[0], p1[1] + s * n[1], 0}}}};
    const auto c = compare_paths(got, {got[0].vertices.back()}, ref, 1e-3);
    EXPECT_NEAR(c.hausdorff, s, 1e-12) << s;
    EXPECT_NEAR(c.mean_deviation, s, 1e-12) << s;
    EXPECT_NEAR(c.max_deviation, s, 1e-12) << s;
    EXPECT_NEAR(c.tip_distance, s, 1e-12) << s;
    EXPECT_NEAR(c.length_ratio, 1.0, 1e-12) << s;
  }
}

TEST(Compare, TangentialShiftAndLengthRatio) {
  const std::vector<Polyline> ref{{{{0, 0, 0}, {1, 0, 0}}}};
  const std::vector<Polyline> got{{{{0, 0, 0}, {1.2, 0, 0}}}};
  const auto c = compare_paths(got, {{1.2, 0, 0}}, ref, 1e-3);
  EXPECT_NEAR(c.hausdorff, 0.2, 1e-12);
  EXPECT_NEAR(c.tip_distance, 0.2, 1e-12);
  EXPECT_NEAR(c.length_ratio, 1.2, 1e-12);
  // Mean distance of [1, 1.2] from the end point, averaged over length 1.2: 0.02/1.2.
  EXPECT_NEAR(c.mean_deviation, 0.5 * 0.2 * 0.2 / 1.2, 1e-9);
}

TEST(Compare, ReadPolylineCsv) {
  const auto f = temp_file("ref.csv", "x,y\n0,0\n1,0.5\n\n2,2\n3,3.5\n");
  const auto lines = read_polyline_csv(f);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].vertices.size(), 2u);
  EXPECT_DOUBLE_EQ(lines[1].vertices[1][1], 3.5);
  const auto g = temp_file("ref3.csv", "0,0,1\n1,1,2\n");
  EXPECT_DOUBLE_EQ(read_polyline_csv(g)[0].vertices[1][2], 2.0);
  const auto bad = temp_file("bad.csv", "0,0\n1,one\n");
  EXPECT_THROW(read_polyline_csv(bad), InputError);
  EXPECT_THROW(read_polyline_csv("/nonexistent/ref.csv"), InputError);
  fs::remove(f), fs::remove(g), fs::remove(bad);
}

TEST(Compare, PointTriangleDistanceAgainstSampling) {
  const Vec3 a{0.1, 0.0, 0.2}, b{1.3, 0.2, -0.1}, c{0.4, 1.1, 0.5};
  for (const Vec3& p :
       {Vec3{0.5, 0.4, 1.0}, Vec3{2.0, -1.0, 0.0}, Vec3{-0.5, 0.5, 0.3}, Vec3{0.6, 0.4, 0.2}}) {
    double best = 1e300;
    const int n = 400;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double u = double(i) / n, v = double(j) / n;
        const Vec3 q{a[0] + u * (b[0] - a[0]) + v * (c[0] - a[0]),
                     a[1] + u * (b[1] - a[1]) + v * (c[1] - a[1]),
                     a[2] + u * (b[2] - a[2]) + v * (c[2] - a[2])};
        best = std::min(best, std::hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]));
      }
    const double got = point_triangle_distance(p, a, b, c);
    EXPECT_LE(got, best + 1e-12);
    EXPECT_NEAR(got, best, 5e-3);
  }
}

TEST(Compare, LoadCurves) {
  Curve run, ref;
  for (int k = 0; k <= 100; ++k) {
    const double u = 1e-4 * k;
    run.x.push_back(u);
    run.y.push_back(-1e6 * u * std::exp(-u / 4e-3));  // peak at u = 4e-3
  }
  const auto same = compare_curves(run, run);
  EXPECT_EQ(same.rms_difference, 0.0);
  EXPECT_DOUBLE_EQ(same.peak_ratio, 1.0);
  EXPECT_NEAR(same.peak_x, 4e-3, 1e-12);
  EXPECT_NEAR(same.peak, -4e3 * std::exp(-1.0), 1e-9);
  for (int k = 0; k <= 40; ++k) {  // coarser, 10 % stronger, read from a CSV with header
    ref.x.push_back(2.5e-4 * k);
    ref.y.push_back(1.1 * -1e6 * ref.x.back() * std::exp(-ref.x.back() / 4e-3));
  }
  std::string text = "displacement,load\n";
  for (std::size_t k = 0; k < ref.x.size(); ++k)
    text += std::to_string(ref.x[k]) + "," + std::to_string(ref.y[k]) + "\n";
  const auto f = temp_file("curve.csv", text);
  const Curve back = read_curve_csv(f);
  ASSERT_EQ(back.x.size(), ref.x.size());
  const auto c = compare_curves(run, back);
  EXPECT_NEAR(c.peak_ratio, 1.0 / 1.1, 1e-5);
  EXPECT_NEAR(c.ref_peak_x, 4e-3, 1e-9);
  // The difference is 0.1 * |F(u)| up to interpolation of the coarser reference.
  EXPECT_NEAR(c.max_difference, 0.1 * 4e3 * std::exp(-1.0), 5.0);
  EXPECT_GT(c.rms_difference, 0.0);
  EXPECT_LT(c.relative_rms, 0.1);
  fs::remove(f);
}

}  // namespace
}  // namespace ppm::post
