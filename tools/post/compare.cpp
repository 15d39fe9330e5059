// Comparison of crack paths and load curves (see compare.hpp).
#include "post/compare.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>

#include "core/error.hpp"

namespace ppm::post {

namespace {

Vec3 sub(const Vec3& a, const Vec3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
double norm(const Vec3& a) {
  return std::sqrt(dot(a, a));
}

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 e = sub(b, a);
  const double l2 = dot(e, e);
  const double t = l2 > 0 ? std::clamp(dot(sub(p, a), e) / l2, 0.0, 1.0) : 0.0;
  const Vec3 q{a[0] + t * e[0], a[1] + t * e[1], a[2] + t * e[2]};
  return norm(sub(p, q));
}

/// Splits a CSV line into trimmed fields.
std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) {
    const auto b = f.find_first_not_of(" \t\r");
    const auto e = f.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : f.substr(b, e - b + 1));
  }
  return out;
}

bool parse_double(const std::string& s, double& x) {
  if (s.empty()) return false;
  char* end = nullptr;
  x = std::strtod(s.c_str(), &end);
  return end && *end == '\0';
}

bool blank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

/// A row quoted in a message: at most 80 characters of it (a hostile file may hold a
/// 10 MB line).
std::string excerpt(const std::string& line) {
  return line.size() <= 80 ? line : line.substr(0, 80) + "...";
}

/// Opens a reference CSV; a directory or unreadable path is an InputError naming it.
std::ifstream open_csv(const std::string& path, const char* what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path, std::string("is a directory, not a ") + what + " CSV file");
  std::ifstream in(path);
  if (!in) throw InputError(path, std::string("cannot open the ") + what);
  return in;
}

/// Refuses NaN, infinities and overflowing numbers (strtod reads "nan", "inf", 1e400).
void require_finite(const std::string& path, int lineno, const std::string& line,
                    std::initializer_list<double> values) {
  for (double v : values)
    if (!std::isfinite(v))
      throw InputError({Diagnostic{path, lineno, 0, "",
                                   "not a finite number in '" + excerpt(line) + "'"}});
}

}  // namespace

double distance_to_polylines(const Vec3& p, const std::vector<Polyline>& lines) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& l : lines) {
    const auto& v = l.vertices;
    if (v.size() == 1) best = std::min(best, norm(sub(p, v[0])));
    for (std::size_t k = 1; k < v.size(); ++k)
      best = std::min(best, point_segment_distance(p, v[k - 1], v[k]));
  }
  return best;
}

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = sub(b, a), ac = sub(c, a);
  const Vec3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
               ab[0] * ac[1] - ab[1] * ac[0]};
  const double nn = dot(n, n);
  const double edges = std::min({point_segment_distance(p, a, b), point_segment_distance(p, b, c),
                                 point_segment_distance(p, c, a)});
  if (nn <= 0) return edges;
  // Barycentric coordinates of the projection; inside -> distance to the plane.
  const Vec3 ap = sub(p, a);
  const double dist_plane = dot(ap, n) / std::sqrt(nn);
  const Vec3 q{p[0] - dist_plane * n[0] / std::sqrt(nn), p[1] - dist_plane * n[1] / std::sqrt(nn),
               p[2] - dist_plane * n[2] / std::sqrt(nn)};
  const Vec3 aq = sub(q, a);
  const double d00 = dot(ab, ab), d01 = dot(ab, ac), d11 = dot(ac, ac);
  const double d20 = dot(aq, ab), d21 = dot(aq, ac);
  const double den = d00 * d11 - d01 * d01;
  const double v = (d11 * d20 - d01 * d21) / den;
  const double w = (d00 * d21 - d01 * d20) / den;
  if (v >= 0 && w >= 0 && v + w <= 1) return std::abs(dist_plane);
  return edges;
}

Samples sample_polylines(const std::vector<Polyline>& lines, double step) {
  Samples s;
  for (const auto& l : lines) {
    const auto& v = l.vertices;
    if (v.size() == 1) s.x.push_back(v[0]), s.weight.push_back(0.0);
    for (std::size_t k = 1; k < v.size(); ++k) {
      const double len = norm(sub(v[k], v[k - 1]));
      const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
      // Segment k contributes its start (k == 1 only), n - 1 interior points, its end;
      // each point carries the arclength of its half-intervals.
      const double h = len / n;
      for (int q = (k == 1 ? 0 : 1); q <= n; ++q) {
        const double t = static_cast<double>(q) / n;
        s.x.push_back({v[k - 1][0] + t * (v[k][0] - v[k - 1][0]),
                       v[k - 1][1] + t * (v[k][1] - v[k - 1][1]),
                       v[k - 1][2] + t * (v[k][2] - v[k - 1][2])});
        s.weight.push_back((q == 0 || q == n) ? 0.5 * h : h);
      }
      if (k > 1) s.weight[s.weight.size() - static_cast<std::size_t>(n) - 1] += 0.5 * h;
    }
  }
  return s;
}

PathComparison compare_paths(const std::vector<Polyline>& paths, const std::vector<Vec3>& tips,
                             const std::vector<Polyline>& reference, double step) {
  if (paths.empty() || reference.empty())
    throw InputError("", "compare: an empty path or reference (no crack found?)");
  if (!(step > 0)) throw InputError("", "compare: sample step must be positive");
  PathComparison c;
  for (const auto& p : paths) c.length += p.length();
  for (const auto& p : reference) c.reference_length += p.length();
  c.length_ratio = c.reference_length > 0 ? c.length / c.reference_length : 0.0;
  const Samples a = sample_polylines(paths, step);
  const Samples b = sample_polylines(reference, step);
  double sum = 0, sw = 0;
  for (std::size_t k = 0; k < a.x.size(); ++k) {
    const double dd = distance_to_polylines(a.x[k], reference);
    c.max_deviation = std::max(c.max_deviation, dd);
    sum += a.weight[k] * dd;
    sw += a.weight[k];
  }
  c.mean_deviation = sw > 0 ? sum / sw : c.max_deviation;
  double back = 0;
  for (const auto& x : b.x) back = std::max(back, distance_to_polylines(x, paths));
  c.hausdorff = std::max(c.max_deviation, back);
  // Distances at the rounding level of the coordinates are reported as zero (identical
  // paths then compare exactly equal).
  double extent = 0;
  for (const auto* set : {&paths, &reference})
    for (const auto& l : *set)
      for (const auto& v : l.vertices)
        extent = std::max({extent, std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
  const double eps = 64.0 * std::numeric_limits<double>::epsilon() * extent;
  for (double* x : {&c.hausdorff, &c.mean_deviation, &c.max_deviation})
    if (*x < eps) *x = 0.0;
  std::vector<Vec3> ends = tips;
  if (ends.empty())
    for (const auto& p : paths)
      if (!p.vertices.empty())
        ends.push_back(p.vertices.front()), ends.push_back(p.vertices.back());
  for (const auto& r : reference) {
    if (r.vertices.empty()) continue;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& t : ends) best = std::min(best, norm(sub(t, r.vertices.back())));
    c.tip_distance = std::max(c.tip_distance, best);
  }
  return c;
}

std::vector<Polyline> read_polyline_csv(const std::string& path) {
  std::ifstream in = open_csv(path, "reference polyline");
  std::vector<Polyline> out(1);
  std::string line;
  int lineno = 0;
  bool any = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line[0] == '#') continue;
    if (blank(line)) {
      if (!out.back().vertices.empty()) out.emplace_back();
      continue;
    }
    const auto f = fields_of(line);
    Vec3 p{0, 0, 0};
    bool ok = f.size() >= 2;
    for (std::size_t c = 0; ok && c < std::min<std::size_t>(3, f.size()); ++c) {
      ok = parse_double(f[c], p[c]);
      if (!ok && c == 2) ok = true, p[2] = 0.0;  // a non-numeric third column is a label
    }
    if (!ok) {
      if (!any) continue;  // header
      throw InputError(
          {Diagnostic{path, lineno, 0, "", "expected x,y[,z]: '" + excerpt(line) + "'"}});
    }
    require_finite(path, lineno, line, {p[0], p[1], p[2]});
    any = true;
    out.back().vertices.push_back(p);
  }
  if (out.back().vertices.empty()) out.pop_back();
  if (out.empty()) throw InputError(path, "no points in the reference polyline");
  return out;
}

Curve read_curve_csv(const std::string& path, int xcol, int ycol) {
  std::ifstream in = open_csv(path, "reference curve");
  Curve c;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (blank(line) || line[0] == '#') continue;
    const auto f = fields_of(line);
    double x = 0, y = 0;
    const bool ok = static_cast<int>(f.size()) > std::max(xcol, ycol) && parse_double(f[xcol], x) &&
                    parse_double(f[ycol], y);
    if (!ok) {
      if (c.x.empty()) continue;  // header
      throw InputError(
          {Diagnostic{path, lineno, 0, "", "expected numbers: '" + excerpt(line) + "'"}});
    }
    require_finite(path, lineno, line, {x, y});
    c.x.push_back(x);
    c.y.push_back(y);
  }
  if (c.x.size() < 2) throw InputError(path, "a curve needs at least two rows");
  return c;
}

namespace {

/// Linear interpolation of a monotone (either direction) curve at x; NaN outside.
double interpolate(const Curve& c, double x) {
  for (std::size_t k = 1; k < c.x.size(); ++k) {
    const double a = c.x[k - 1], b = c.x[k];
    if ((x - a) * (x - b) <= 0) {
      if (a == b) return c.y[k];
      return c.y[k - 1] + (c.y[k] - c.y[k - 1]) * (x - a) / (b - a);
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

void peak_of(const Curve& c, double& peak, double& at) {
  peak = 0, at = c.x.empty() ? 0 : c.x[0];
  for (std::size_t k = 0; k < c.y.size(); ++k)
    if (std::abs(c.y[k]) > std::abs(peak)) peak = c.y[k], at = c.x[k];
}

void check_monotone(const Curve& c, const char* what) {
  bool up = true, down = true;
  for (std::size_t k = 1; k < c.x.size(); ++k)
    up &= c.x[k] >= c.x[k - 1], down &= c.x[k] <= c.x[k - 1];
  if (!up && !down)
    throw InputError("",
                     std::string("compare: the ") + what + " curve's displacement is not monotone");
}

}  // namespace

CurveComparison compare_curves(const Curve& run, const Curve& reference) {
  if (run.x.size() < 2 || reference.x.size() < 2)
    throw InputError("", "compare: a curve needs at least two points");
  check_monotone(run, "run");
  check_monotone(reference, "reference");
  CurveComparison c;
  peak_of(run, c.peak, c.peak_x);
  peak_of(reference, c.ref_peak, c.ref_peak_x);
  c.peak_ratio = c.ref_peak != 0 ? c.peak / c.ref_peak : 0.0;
  const auto [rlo, rhi] = std::minmax_element(run.x.begin(), run.x.end());
  const auto [qlo, qhi] = std::minmax_element(reference.x.begin(), reference.x.end());
  c.x_min = std::max(*rlo, *qlo);
  c.x_max = std::min(*rhi, *qhi);
  std::vector<double> xs;
  for (double x : run.x)
    if (x >= c.x_min && x <= c.x_max) xs.push_back(x);
  for (double x : reference.x)
    if (x >= c.x_min && x <= c.x_max) xs.push_back(x);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  double s2 = 0;
  for (double x : xs) {
    const double a = interpolate(run, x), b = interpolate(reference, x);
    if (!std::isfinite(a) || !std::isfinite(b)) continue;
    s2 += (a - b) * (a - b);
    c.max_difference = std::max(c.max_difference, std::abs(a - b));
    ++c.samples;
  }
  c.rms_difference = c.samples > 0 ? std::sqrt(s2 / static_cast<double>(c.samples)) : 0.0;
  c.relative_rms = c.ref_peak != 0 ? c.rms_difference / std::abs(c.ref_peak) : 0.0;
  return c;
}

}  // namespace ppm::post
