// 2D solids: closed polygon loops assembled from a boundary mesh (CGAL Polygon_2 for the
// loops, their nesting and the enclosed area) and a point classification by the
// even-odd crossing rule with CGAL's exact orientation predicate. The boundary edges are
// bucketed into horizontal bands, so a point meets only the few edges near its height:
// O(edges near the point) per point instead of O(all edges) for Polygon_2::bounded_side.
// Polygon_2::bounded_side gives the same answer everywhere (tests compare the two).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.hpp"
#include "geometry/cad_solid.hpp"

namespace ppm::geometry {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point2 = Kernel::Point_2;
using Polygon2 = CGAL::Polygon_2<Kernel>;

std::string format_point(double x, double y) {
  std::ostringstream s;
  s.precision(9);
  s << "(" << x << ", " << y << ")";
  return s.str();
}

double segment_distance_sq(double px, double py, const Point2& a, const Point2& b) {
  const double ex = b.x() - a.x(), ey = b.y() - a.y();
  const double wx = px - a.x(), wy = py - a.y();
  const double len_sq = ex * ex + ey * ey;
  const double t = len_sq > 0.0 ? std::clamp((wx * ex + wy * ey) / len_sq, 0.0, 1.0) : 0.0;
  const double dx = wx - t * ex, dy = wy - t * ey;
  return dx * dx + dy * dy;
}

class Solid2 final : public Solid {
 public:
  Solid2(const std::vector<Vec3>& nodes, const std::vector<std::array<Index, 2>>& segments,
         double tol, const std::string& file, const std::string& what)
      : tol_(tol) {
    // Distinct, non-degenerate edges as node pairs.
    std::vector<std::array<Index, 2>> edges;
    edges.reserve(segments.size());
    for (const auto& s : segments)
      if (s[0] != s[1]) edges.push_back(s);
    if (edges.empty()) throw InputError(file, what + " has no boundary mesh segments");

    // Closed loops: every end point must be shared by an even number of segments.
    std::vector<Index> local(nodes.size(), -1);
    std::vector<Index> used;
    for (const auto& e : edges)
      for (Index v : e)
        if (local[static_cast<std::size_t>(v)] < 0) {
          local[static_cast<std::size_t>(v)] = static_cast<Index>(used.size());
          used.push_back(v);
        }
    std::vector<Index> degree(used.size(), 0);
    for (const auto& e : edges)
      for (Index v : e) ++degree[static_cast<std::size_t>(local[static_cast<std::size_t>(v)])];
    Index open_ends = 0;
    Index first_open = -1;
    for (std::size_t k = 0; k < used.size(); ++k)
      if (degree[k] % 2 != 0) {
        ++open_ends;
        if (first_open < 0) first_open = used[k];
      }
    if (open_ends > 0) {
      const Vec3& p = nodes[static_cast<std::size_t>(first_open)];
      throw InputError(
          file, "the boundary of " + what + " is not closed: " + std::to_string(open_ends) +
                    " curve end point(s) meet no other curve, e.g. at " + format_point(p[0], p[1]));
    }

    // Walk the loops (an Euler circuit per component; at a vertex shared by 4+ edges
    // any continuation gives loops with the same even-odd interior).
    std::vector<Index> adj_off(used.size() + 1, 0);
    for (const auto& e : edges)
      for (Index v : e) ++adj_off[static_cast<std::size_t>(local[static_cast<std::size_t>(v)]) + 1];
    for (std::size_t k = 0; k < used.size(); ++k) adj_off[k + 1] += adj_off[k];
    std::vector<Index> adj(static_cast<std::size_t>(adj_off.back()));
    {
      std::vector<Index> fill(adj_off.begin(), adj_off.end() - 1);
      for (std::size_t e = 0; e < edges.size(); ++e)
        for (Index v : edges[e]) {
          auto& f = fill[static_cast<std::size_t>(local[static_cast<std::size_t>(v)])];
          adj[static_cast<std::size_t>(f++)] = static_cast<Index>(e);
        }
    }
    std::vector<std::uint8_t> done(edges.size(), 0);
    std::vector<Index> cursor(adj_off.begin(), adj_off.end() - 1);
    for (std::size_t start = 0; start < edges.size(); ++start) {
      if (done[start]) continue;
      Polygon2 loop;
      done[start] = 1;
      const Index origin = edges[start][0];
      Index at = edges[start][1];
      loop.push_back(to_point(nodes, origin));
      while (at != origin) {
        loop.push_back(to_point(nodes, at));
        const auto la = static_cast<std::size_t>(local[static_cast<std::size_t>(at)]);
        Index next_edge = -1;
        while (cursor[la] < adj_off[la + 1]) {
          const Index cand = adj[static_cast<std::size_t>(cursor[la]++)];
          if (!done[static_cast<std::size_t>(cand)]) {
            next_edge = cand;
            break;
          }
        }
        PPM_ASSERT(next_edge >= 0);  // even degrees guarantee a continuation
        done[static_cast<std::size_t>(next_edge)] = 1;
        const auto& ne = edges[static_cast<std::size_t>(next_edge)];
        at = ne[0] == at ? ne[1] : ne[0];
      }
      if (loop.size() >= 3) loops_.push_back(std::move(loop));
    }
    if (loops_.empty()) throw InputError(file, "the boundary of " + what + " encloses no area");

    for (const auto& e : edges) edges_.push_back({to_point(nodes, e[0]), to_point(nodes, e[1])});
    lo_ = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(), 0};
    hi_ = {-lo_[0], -lo_[1], 0};
    for (const auto& e : edges_)
      for (const auto& p : e) {
        lo_[0] = std::min(lo_[0], p.x());
        lo_[1] = std::min(lo_[1], p.y());
        hi_[0] = std::max(hi_[0], p.x());
        hi_[1] = std::max(hi_[1], p.y());
      }

    // Enclosed area by the even-odd rule: a loop inside an odd number of other loops is
    // a hole. Nesting is decided at a point of the loop (its first edge's midpoint).
    area_ = 0.0;
    for (std::size_t i = 0; i < loops_.size(); ++i) {
      const auto& a = loops_[i][0];
      const auto& b = loops_[i][1];
      const Point2 mid((a.x() + b.x()) / 2, (a.y() + b.y()) / 2);
      int depth = 0;
      for (std::size_t j = 0; j < loops_.size(); ++j)
        if (j != i && loops_[j].bounded_side(mid) == CGAL::ON_BOUNDED_SIDE) ++depth;
      const double a_i = std::abs(CGAL::to_double(loops_[i].area()));
      area_ += depth % 2 == 0 ? a_i : -a_i;
    }

    // Horizontal bands over [lo - tol, hi + tol]: band b holds every edge whose y-range,
    // widened by tol, meets it. Monotone rounding keeps a point's band within the range
    // of bands of every edge that can cross its horizontal or lie within tol of it.
    num_bands_ = static_cast<Index>(std::clamp<std::size_t>(edges_.size(), 1, 1u << 20));
    band_lo_ = lo_[1] - tol_;
    band_h_ = std::max((hi_[1] + tol_ - band_lo_) / static_cast<double>(num_bands_),
                       std::numeric_limits<double>::min());
    band_off_.assign(static_cast<std::size_t>(num_bands_) + 1, 0);
    const auto band_range = [&](const std::array<Point2, 2>& e, Index& b0, Index& b1) {
      b0 = band_of(std::min(e[0].y(), e[1].y()) - tol_);
      b1 = band_of(std::max(e[0].y(), e[1].y()) + tol_);
    };
    for (const auto& e : edges_) {
      Index b0, b1;
      band_range(e, b0, b1);
      for (Index b = b0; b <= b1; ++b) ++band_off_[static_cast<std::size_t>(b) + 1];
    }
    for (Index b = 0; b < num_bands_; ++b)
      band_off_[static_cast<std::size_t>(b) + 1] += band_off_[static_cast<std::size_t>(b)];
    band_edges_.resize(static_cast<std::size_t>(band_off_.back()));
    std::vector<Index> fill(band_off_.begin(), band_off_.end() - 1);
    for (std::size_t k = 0; k < edges_.size(); ++k) {
      Index b0, b1;
      band_range(edges_[k], b0, b1);
      for (Index b = b0; b <= b1; ++b)
        band_edges_[static_cast<std::size_t>(fill[static_cast<std::size_t>(b)]++)] =
            static_cast<std::int32_t>(k);
    }
  }

  void classify(const double* x, Index n, int dim, std::uint8_t* inside) const override {
#pragma omp parallel for schedule(static)
    for (Index i = 0; i < n; ++i) inside[i] = contains(x[i * dim], x[i * dim + 1]) ? 1 : 0;
  }

  double measure() const override {
    return area_;
  }
  int components() const override {
    return static_cast<int>(loops_.size());
  }
  std::array<Vec3, 2> bbox() const override {
    return {lo_, hi_};
  }

  /// Even-odd membership with Polygon_2::bounded_side on every loop (the reference the
  /// banded test is checked against).
  bool contains_reference(double px, double py) const {
    const Point2 p(px, py);
    for (const auto& e : edges_)
      if (segment_distance_sq(px, py, e[0], e[1]) <= tol_ * tol_) return true;
    bool in = false;
    for (const auto& loop : loops_) {
      const auto side = loop.bounded_side(p);
      if (side == CGAL::ON_BOUNDARY) return true;
      if (side == CGAL::ON_BOUNDED_SIDE) in = !in;
    }
    return in;
  }

 private:
  static Point2 to_point(const std::vector<Vec3>& nodes, Index v) {
    const Vec3& p = nodes[static_cast<std::size_t>(v)];
    return Point2(p[0], p[1]);
  }

  Index band_of(double y) const {
    const double t = std::floor((y - band_lo_) / band_h_);
    if (!(t >= 0.0)) return 0;
    return std::min(static_cast<Index>(t), num_bands_ - 1);
  }

  bool contains(double px, double py) const {
    if (px < lo_[0] - tol_ || px > hi_[0] + tol_ || py < lo_[1] - tol_ || py > hi_[1] + tol_)
      return false;
    const Index b = band_of(py);
    const Point2 p(px, py);
    const double tol_sq = tol_ * tol_;
    bool in = false;
    for (Index k = band_off_[static_cast<std::size_t>(b)];
         k < band_off_[static_cast<std::size_t>(b) + 1]; ++k) {
      const auto& e = edges_[static_cast<std::size_t>(band_edges_[static_cast<std::size_t>(k)])];
      if (segment_distance_sq(px, py, e[0], e[1]) <= tol_sq) return true;
      // Half-open rule: the edge crosses the horizontal through p when exactly one end
      // lies strictly above it; the crossing is to the right of p when p is left of the
      // edge directed upwards (exact orientation).
      const bool above0 = e[0].y() > py;
      const bool above1 = e[1].y() > py;
      if (above0 == above1) continue;
      const Point2& lower = above0 ? e[1] : e[0];
      const Point2& upper = above0 ? e[0] : e[1];
      const auto o = CGAL::orientation(lower, upper, p);
      if (o == CGAL::COLLINEAR) return true;  // on the edge
      if (o == CGAL::LEFT_TURN) in = !in;
    }
    return in;
  }

  double tol_;
  std::vector<Polygon2> loops_;
  std::vector<std::array<Point2, 2>> edges_;
  Vec3 lo_{}, hi_{};
  double area_ = 0.0;
  Index num_bands_ = 1;
  double band_lo_ = 0.0, band_h_ = 1.0;
  std::vector<Index> band_off_;
  std::vector<std::int32_t> band_edges_;
};

}  // namespace

std::unique_ptr<Solid> make_solid_2d(const std::vector<Vec3>& nodes,
                                     const std::vector<std::array<Index, 2>>& segments, double tol,
                                     const std::string& file, const std::string& what) {
  return std::make_unique<Solid2>(nodes, segments, tol, file, what);
}

bool solid_2d_reference_contains(const Solid& solid, double x, double y) {
  return dynamic_cast<const Solid2&>(solid).contains_reference(x, y);
}

}  // namespace ppm::geometry
