// 3D solids (CGAL Surface_mesh + Side_of_triangle_mesh over an AABB tree) and distance
// tests to meshed entities (AABB trees of segments and triangles, used in 2D with z = 0).
#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_segment_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <limits>
#include <sstream>

#include "core/error.hpp"
#include "geometry/cad_solid.hpp"

namespace ppm::geometry {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = Kernel::Point_3;
using Box3 = Kernel::Iso_cuboid_3;
using Mesh = CGAL::Surface_mesh<Point3>;
using SideOf = CGAL::Side_of_triangle_mesh<Mesh, Kernel>;
using FaceTree = SideOf::AABB_tree;
namespace PMP = CGAL::Polygon_mesh_processing;

std::string format_point(const Point3& p) {
  std::ostringstream s;
  s.precision(9);
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

inline Point3 point_of(const double* x, int dim) {
  return Point3(x[0], x[1], dim == 3 ? x[2] : 0.0);
}

inline Box3 box_around(const Point3& p, double r) {
  return Box3(Point3(p.x() - r, p.y() - r, p.z() - r), Point3(p.x() + r, p.y() + r, p.z() + r));
}

class Solid3 final : public Solid {
 public:
  Solid3(const std::vector<Vec3>& nodes, const std::vector<std::array<Index, 3>>& triangles,
         double tol, const std::string& file, const std::string& what)
      : tol_(tol) {
    // Polygon soup of the non-degenerate triangles over the nodes they use.
    std::vector<Point3> points;
    std::vector<std::vector<std::size_t>> polygons;
    std::vector<Index> local(nodes.size(), -1);
    for (const auto& t : triangles) {
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
      std::vector<std::size_t> poly(3);
      for (int c = 0; c < 3; ++c) {
        auto& l = local[static_cast<std::size_t>(t[static_cast<std::size_t>(c)])];
        if (l < 0) {
          const Vec3& p = nodes[static_cast<std::size_t>(t[static_cast<std::size_t>(c)])];
          l = static_cast<Index>(points.size());
          points.emplace_back(p[0], p[1], p[2]);
        }
        poly[static_cast<std::size_t>(c)] = static_cast<std::size_t>(l);
      }
      polygons.push_back(std::move(poly));
    }
    if (polygons.empty()) throw InputError(file, what + " has no boundary mesh triangles");

    // Consistent orientation per component (non-manifold vertices are duplicated, which
    // leaves border edges behind and is then reported as an open surface).
    PMP::orient_polygon_soup(points, polygons);
    PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh_);
    if (!CGAL::is_closed(mesh_)) {
      std::size_t border = 0;
      Point3 where(0, 0, 0);
      for (auto h : mesh_.halfedges())
        if (mesh_.is_border(h)) {
          if (border == 0) where = mesh_.point(mesh_.source(h));
          ++border;
        }
      throw InputError(file, "the boundary of " + what +
                                 " is not a closed surface: " + std::to_string(border) +
                                 " border edge(s), e.g. at " + format_point(where));
    }
    // Nested shells bound holes; orient them so that the signed volume is the enclosed one.
    PMP::orient_to_bound_a_volume(mesh_);
    volume_ = PMP::volume(mesh_);
    auto fcc = mesh_.add_property_map<Mesh::Face_index, std::size_t>("f:cc", 0).first;
    components_ = static_cast<int>(PMP::connected_components(mesh_, fcc));

    const auto bb = PMP::bbox(mesh_);
    lo_ = {bb.xmin(), bb.ymin(), bb.zmin()};
    hi_ = {bb.xmax(), bb.ymax(), bb.zmax()};

    triangles_.resize(mesh_.number_of_faces());
    for (auto f : mesh_.faces()) {
      auto h = mesh_.halfedge(f);
      auto& t = triangles_[static_cast<std::size_t>(f)];
      for (int c = 0; c < 3; ++c, h = mesh_.next(h))
        t[static_cast<std::size_t>(c)] = mesh_.point(mesh_.source(h));
    }
    tree_ = std::make_unique<FaceTree>(faces(mesh_).first, faces(mesh_).second, mesh_);
    tree_->build();
    tree_->accelerate_distance_queries();
    side_ = std::make_unique<SideOf>(*tree_);
  }

  void classify(const double* x, Index n, int dim, std::uint8_t* inside) const override {
    const double tol_sq = tol_ * tol_;
#pragma omp parallel for schedule(dynamic, 1024)
    for (Index i = 0; i < n; ++i) {
      const double* xi = x + i * dim;
      inside[i] = point_inside(Point3(xi[0], xi[1], xi[2]), tol_sq);
    }
  }

  // Whole rows at once (classify_row, below).
  void classify_rows(const double* xs, Index nx, const double* rows, Index num_rows,
                     int /*dim = 3*/, std::uint8_t* inside) const override {
#pragma omp parallel
    {
      RowScratch scratch;
#pragma omp for schedule(dynamic, 8)
      for (Index r = 0; r < num_rows; ++r)
        classify_row(xs, nx, rows[2 * r], rows[2 * r + 1], inside + r * nx, scratch);
    }
  }

  void classify_runs(const double* xs, const Index* row_start, const double* rows, Index num_rows,
                     int /*dim = 3*/, std::uint8_t* inside) const override {
#pragma omp parallel
    {
      RowScratch scratch;
#pragma omp for schedule(dynamic, 8)
      for (Index r = 0; r < num_rows; ++r)
        classify_row(xs + row_start[r], row_start[r + 1] - row_start[r], rows[2 * r],
                     rows[2 * r + 1], inside + row_start[r], scratch);
    }
  }

  double measure() const override {
    return volume_;
  }
  int components() const override {
    return components_;
  }
  std::array<Vec3, 2> bbox() const override {
    return {lo_, hi_};
  }

 private:
  // One row (y0, z0) of points xs[0 .. nx), x non-decreasing: one AABB query per row (a
  // slab of half-width 2*tol around the row's line) finds the faces that can cross the
  // line or come within tol of it. A face crosses the line when the row's (y, z) lies
  // strictly inside the face's projection onto the yz plane (exact 2D orientations); the
  // crossings' x are then sorted and the points decided by parity, except points within
  // 2*tol of a near face's x-range, which are decided exactly (distance <= tol, else exact 3D
  // orientation per crossing face). A row that meets a projected face edge or vertex exactly goes
  // point by point through Side_of_triangle_mesh.
  struct RowScratch {
    std::vector<Mesh::Face_index> near;
    std::vector<std::pair<double, std::size_t>> crossings;  // (x, index into near)
    std::vector<int> crossing_sign;                         // orientation sign of its face
    std::vector<std::array<double, 2>> windows;
  };

  void classify_row(const double* xs, Index nx, double y0, double z0, std::uint8_t* out,
                    RowScratch& scratch) const {
    const double tol_sq = tol_ * tol_;
    std::fill(out, out + nx, std::uint8_t{0});
    if (y0 < lo_[1] - tol_ || y0 > hi_[1] + tol_ || z0 < lo_[2] - tol_ || z0 > hi_[2] + tol_)
      return;
    auto& near = scratch.near;
    auto& crossings = scratch.crossings;
    auto& crossing_sign = scratch.crossing_sign;
    auto& windows = scratch.windows;
    near.clear();
    const double w = 2 * tol_;
    tree_->all_intersected_primitives(
        Box3(Point3(lo_[0] - w, y0 - w, z0 - w), Point3(hi_[0] + w, y0 + w, z0 + w)),
        std::back_inserter(near));
    if (near.empty()) return;
    crossings.clear();
    crossing_sign.clear();
    windows.clear();
    bool degenerate = false;
    const Kernel::Point_2 q(y0, z0);
    for (std::size_t k = 0; k < near.size() && !degenerate; ++k) {
      const auto& t = triangles_[static_cast<std::size_t>(near[k])];
      const auto o1 = CGAL::orientation(yz(t[0]), yz(t[1]), q);
      const auto o2 = CGAL::orientation(yz(t[1]), yz(t[2]), q);
      const auto o3 = CGAL::orientation(yz(t[2]), yz(t[0]), q);
      const int pos = (o1 > 0) + (o2 > 0) + (o3 > 0);
      const int neg = (o1 < 0) + (o2 < 0) + (o3 < 0);
      if (pos == 3 || neg == 3) {
        // The plane n.(p - a) = 0 at (y0, z0); n_x != 0 (the projection has area).
        const auto n = CGAL::cross_product(t[1] - t[0], t[2] - t[0]);
        const double xc = t[0].x() - (n.y() * (y0 - t[0].y()) + n.z() * (z0 - t[0].z())) / n.x();
        crossings.emplace_back(xc, k);
        crossing_sign.push_back(pos == 3 ? 1 : -1);
        // The line's distance to the face is at least its distance to the plane,
        // |x - xc| |n_x| / |n|: only |x - xc| <= w |n| / |n_x| can be within w.
        const double reach =
            w * std::sqrt(n.squared_length()) / std::abs(n.x()) * (1 + 1e-6) + 1e-3 * w;
        windows.push_back({xc - reach, xc + reach});
        continue;
      }
      if (pos == 0 || neg == 0) {
        degenerate = true;  // on a projected edge or vertex, or a face parallel to x
      }
      const double x_lo = std::min({t[0].x(), t[1].x(), t[2].x()}) - w;
      const double x_hi = std::max({t[0].x(), t[1].x(), t[2].x()}) + w;
      windows.push_back({x_lo, x_hi});
    }
    if (degenerate) {
      for (Index i = 0; i < nx; ++i) out[i] = point_inside(Point3(xs[i], y0, z0), tol_sq);
      return;
    }
    std::sort(crossings.begin(), crossings.end());
    std::size_t passed = 0;  // crossings with x <= the current point's x
    for (Index i = 0; i < nx; ++i) {
      const double x = xs[i];
      if (x < lo_[0] - tol_ || x > hi_[0] + tol_) continue;
      while (passed < crossings.size() && crossings[passed].first <= x) ++passed;
      bool in_window = false;
      for (const auto& win : windows)
        if (x >= win[0] && x <= win[1]) {
          in_window = true;
          break;
        }
      if (!in_window) {
        out[i] = (crossings.size() - passed) % 2 == 1 ? 1 : 0;
        continue;
      }
      const Point3 p(x, y0, z0);
      bool in = false;
      for (const auto f : near)
        if (squared_distance_to(p, triangles_[static_cast<std::size_t>(f)]) <= tol_sq) {
          in = true;
          break;
        }
      if (!in) {
        // Parity over the crossing faces, each side decided by exact orientation: the
        // crossing lies at larger x than p when sign(n.(p - a)) = -sign(n_x).
        bool odd = false;
        for (std::size_t c = 0; c < crossings.size() && !in; ++c) {
          const auto& t = triangles_[static_cast<std::size_t>(near[crossings[c].second])];
          const auto o = CGAL::orientation(t[0], t[1], t[2], p);
          if (o == CGAL::COPLANAR)
            in = true;  // p is the crossing point itself
          else if (static_cast<int>(o) == -crossing_sign[c])
            odd = !odd;
        }
        in = in || odd;
      }
      out[i] = in ? 1 : 0;
    }
  }

  static Kernel::Point_2 yz(const Point3& p) {
    return Kernel::Point_2(p.y(), p.z());
  }

  static double squared_distance_to(const Point3& p, const std::array<Point3, 3>& t) {
    return CGAL::to_double(CGAL::squared_distance(p, Kernel::Triangle_3(t[0], t[1], t[2])));
  }

  /// One point: Side_of_triangle_mesh, then the tolerance rule for points outside.
  std::uint8_t point_inside(const Point3& p, double tol_sq) const {
    if (p.x() < lo_[0] - tol_ || p.x() > hi_[0] + tol_ || p.y() < lo_[1] - tol_ ||
        p.y() > hi_[1] + tol_ || p.z() < lo_[2] - tol_ || p.z() > hi_[2] + tol_)
      return 0;
    if ((*side_)(p) != CGAL::ON_UNBOUNDED_SIDE) return 1;
    // Within tol of the boundary: the solid is closed.
    return tree_->do_intersect(box_around(p, tol_)) && tree_->squared_distance(p) <= tol_sq ? 1 : 0;
  }

  double tol_;
  Mesh mesh_;
  std::vector<std::array<Point3, 3>> triangles_;  ///< by face index
  std::unique_ptr<FaceTree> tree_;
  std::unique_ptr<SideOf> side_;
  Vec3 lo_{}, hi_{};
  double volume_ = 0.0;
  int components_ = 0;
};

using Segments = std::vector<Kernel::Segment_3>;
using Triangles = std::vector<Kernel::Triangle_3>;
using SegmentTree = CGAL::AABB_tree<
    CGAL::AABB_traits<Kernel, CGAL::AABB_segment_primitive<Kernel, Segments::const_iterator>>>;
using TriangleTree = CGAL::AABB_tree<
    CGAL::AABB_traits<Kernel, CGAL::AABB_triangle_primitive<Kernel, Triangles::const_iterator>>>;

class Near final : public NearSet {
 public:
  Near(const std::vector<Vec3>& nodes, const std::vector<Index>& points,
       const std::vector<std::array<Index, 2>>& segments,
       const std::vector<std::array<Index, 3>>& triangles) {
    const auto pt = [&](Index v) {
      const Vec3& p = nodes[static_cast<std::size_t>(v)];
      return Point3(p[0], p[1], p[2]);
    };
    for (Index v : points) points_.push_back(pt(v));
    for (const auto& s : segments)
      if (s[0] != s[1])
        segments_.emplace_back(pt(s[0]), pt(s[1]));
      else
        points_.push_back(pt(s[0]));
    for (const auto& t : triangles) {
      Kernel::Triangle_3 tri(pt(t[0]), pt(t[1]), pt(t[2]));
      if (!tri.is_degenerate())
        triangles_.push_back(tri);
      else
        for (int c = 0; c < 3; ++c)  // keep the extent of a sliver: its edges
          segments_.emplace_back(pt(t[static_cast<std::size_t>(c)]),
                                 pt(t[static_cast<std::size_t>((c + 1) % 3)]));
    }
    if (!segments_.empty()) {
      segment_tree_ = std::make_unique<SegmentTree>(segments_.cbegin(), segments_.cend());
      segment_tree_->build();
      segment_tree_->accelerate_distance_queries();
    }
    if (!triangles_.empty()) {
      triangle_tree_ = std::make_unique<TriangleTree>(triangles_.cbegin(), triangles_.cend());
      triangle_tree_->build();
      triangle_tree_->accelerate_distance_queries();
    }
  }

  void within(const double* x, Index n, int dim, double r, std::uint8_t* near) const override {
    const double r_sq = r * r;
#pragma omp parallel for schedule(dynamic, 1024)
    for (Index i = 0; i < n; ++i) {
      const Point3 p = point_of(x + i * dim, dim);
      bool hit = false;
      for (const auto& q : points_)
        if (CGAL::squared_distance(p, q) <= r_sq) {
          hit = true;
          break;
        }
      if (!hit && segment_tree_) {
        const Box3 box = box_around(p, r);
        hit = segment_tree_->do_intersect(box) && segment_tree_->squared_distance(p) <= r_sq;
      }
      if (!hit && triangle_tree_) {
        const Box3 box = box_around(p, r);
        hit = triangle_tree_->do_intersect(box) && triangle_tree_->squared_distance(p) <= r_sq;
      }
      near[i] = hit ? 1 : 0;
    }
  }

 private:
  std::vector<Point3> points_;
  Segments segments_;
  Triangles triangles_;
  std::unique_ptr<SegmentTree> segment_tree_;
  std::unique_ptr<TriangleTree> triangle_tree_;
};

}  // namespace

std::unique_ptr<Solid> make_solid_3d(const std::vector<Vec3>& nodes,
                                     const std::vector<std::array<Index, 3>>& triangles, double tol,
                                     const std::string& file, const std::string& what) {
  return std::make_unique<Solid3>(nodes, triangles, tol, file, what);
}

std::unique_ptr<NearSet> make_near_set(const std::vector<Vec3>& nodes,
                                       const std::vector<Index>& points,
                                       const std::vector<std::array<Index, 2>>& segments,
                                       const std::vector<std::array<Index, 3>>& triangles) {
  return std::make_unique<Near>(nodes, points, segments, triangles);
}

}  // namespace ppm::geometry
