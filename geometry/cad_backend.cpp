// CAD domains: gmsh model (gmsh_model.cpp) -> closed cells (cad_solid_*.cpp, CGAL) ->
// lattice points, physical-group node sets and cracks. No gmsh or CGAL header here.
#include "geometry/cad_backend.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <tuple>

#include "core/error.hpp"
#include "discretization/selector.hpp"
#include "geometry/cad_solid.hpp"
#include "geometry/gmsh_model.hpp"

namespace ppm::geometry {

struct CadDomain::Impl {
  GmshModel model;
  double spacing = 0.0;
  double tol = 0.0;  ///< boundary tolerance 1e-9*d
  struct Cell {
    int tag = 0;
    std::unique_ptr<Solid> solid;
  };
  std::vector<Cell> cells;
  bool fallback = false;  ///< no surface (2D) / volume (3D): one cell of all curves/surfaces

  std::vector<const PhysicalGroup*> resolve(const std::string& physical) const;
};

namespace {

const char* entity_word(int dim) {
  static const char* const words[] = {"point", "curve", "surface", "volume"};
  return words[std::clamp(dim, 0, 3)];
}

std::string format_point(const Vec3& p, int dim) {
  std::ostringstream s;
  s.precision(9);
  s << "(" << p[0] << ", " << p[1];
  if (dim == 3) s << ", " << p[2];
  s << ")";
  return s.str();
}

/// Edges used by exactly one triangle: the boundary of a triangulated surface (for a .msh
/// saved without its boundary curves).
std::vector<std::array<Index, 2>> triangle_boundary(
    const std::vector<std::array<Index, 3>>& triangles) {
  std::map<std::array<Index, 2>, int> count;
  for (const auto& t : triangles)
    for (int c = 0; c < 3; ++c) {
      Index a = t[static_cast<std::size_t>(c)], b = t[static_cast<std::size_t>((c + 1) % 3)];
      if (a > b) std::swap(a, b);
      ++count[{a, b}];
    }
  std::vector<std::array<Index, 2>> out;
  for (const auto& [e, n] : count)
    if (n == 1) out.push_back(e);
  return out;
}

/// Lattice index range [k_lo, k_hi] of cell centres origin + d(k + 1/2) in
/// [lo - tol, hi + tol] (the range rule of discretization::fill_lattice).
void centre_range(double lo, double hi, double origin, double d, double tol, std::int64_t& k_lo,
                  std::int64_t& k_hi) {
  k_lo = static_cast<std::int64_t>(std::ceil((lo - tol - origin) / d - 0.5));
  k_hi = static_cast<std::int64_t>(std::floor((hi + tol - origin) / d - 0.5));
  while (origin + d * (static_cast<double>(k_lo - 1) + 0.5) >= lo - tol) --k_lo;
  while (origin + d * (static_cast<double>(k_lo) + 0.5) < lo - tol) ++k_lo;
  while (origin + d * (static_cast<double>(k_hi + 1) + 0.5) <= hi + tol) ++k_hi;
  while (origin + d * (static_cast<double>(k_hi) + 0.5) > hi + tol) --k_hi;
}

/// 3D points grouped into rows of equal (y, z), x non-decreasing along a row, for the
/// row-parity inside test (Solid::classify_runs): point order[k] is the k-th of the rows.
struct PointRows {
  std::vector<Index> order;
  std::vector<double> xs;    ///< x of order[k]
  std::vector<Index> start;  ///< row r: k in [start[r], start[r+1])
  std::vector<double> yz;    ///< (y, z) of row r
  std::vector<std::uint8_t> inside;
  bool worthwhile = false;  ///< rows average at least 4 points (else point by point)
  Index num_rows() const { return static_cast<Index>(start.size()) - 1; }
};

PointRows point_rows(const discretization::Points& points) {
  const Index n = points.size();
  const double* x = points.x.data();
  const auto before = [x](Index a, Index b) {
    return std::tie(x[3 * a + 2], x[3 * a + 1], x[3 * a]) <
           std::tie(x[3 * b + 2], x[3 * b + 1], x[3 * b]);
  };
  PointRows rows;
  rows.order.resize(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) rows.order[static_cast<std::size_t>(i)] = i;
  // The lattice fill's order (x fastest, then y, then z) needs no sort.
  bool sorted = true;
  for (Index i = 1; i < n && sorted; ++i) sorted = !before(i, i - 1);
  if (!sorted) std::stable_sort(rows.order.begin(), rows.order.end(), before);
  rows.xs.resize(static_cast<std::size_t>(n));
  rows.inside.resize(static_cast<std::size_t>(n));
  for (Index k = 0; k < n; ++k) {
    const Index i = rows.order[static_cast<std::size_t>(k)];
    rows.xs[static_cast<std::size_t>(k)] = x[3 * i];
    if (k == 0 || x[3 * i + 1] != rows.yz[rows.yz.size() - 2] || x[3 * i + 2] != rows.yz.back()) {
      rows.start.push_back(k);
      rows.yz.push_back(x[3 * i + 1]);
      rows.yz.push_back(x[3 * i + 2]);
    }
  }
  rows.start.push_back(n);
  rows.worthwhile = n >= 4 * rows.num_rows();
  return rows;
}

/// A 3D crack mesh that is planar (every vertex within 1e-10 of its extent from the
/// plane of its largest triangle) and tiles its convex hull (the triangles' areas sum to
/// the hull's area within 1e-9) -- a meshed rectangle, polygon or disc's inscribed
/// polygon -- is replaced by the hull's fan over the hull's vertices: the same closed
/// region up to rounding, and discretization::cut_bonds tests every bond near the crack
/// against every crack triangle, so a fan of a few triangles instead of the thousands of
/// a mesh at size 2d is what makes a gmsh crack as cheap as an explicit polygon. Other
/// meshes are kept as they are.
void simplify_planar_convex(discretization::Crack& crack) {
  const auto& v = crack.vertices;
  if (crack.triangles.size() < 3) return;
  const auto sub = [](const Vec3& a, const Vec3& b) {
    return Vec3{a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  };
  const auto cross = [](const Vec3& a, const Vec3& b) {
    return Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  const auto dot = [](const Vec3& a, const Vec3& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  const auto at = [&](Index k) -> const Vec3& { return v[static_cast<std::size_t>(k)]; };
  Vec3 normal{0, 0, 0};
  double best = 0.0, mesh_area = 0.0;
  Vec3 lo = v[0], hi = v[0];
  for (const auto& p : v)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  for (const auto& t : crack.triangles) {
    const Vec3 n = cross(sub(at(t[1]), at(t[0])), sub(at(t[2]), at(t[0])));
    const double len = std::sqrt(dot(n, n));
    mesh_area += 0.5 * len;
    if (len > best) {
      best = len;
      normal = {n[0] / len, n[1] / len, n[2] / len};
    }
  }
  const double extent = std::sqrt(dot(sub(hi, lo), sub(hi, lo)));
  if (!(best > 0.0) || !(extent > 0.0)) return;
  const Vec3& origin = v[0];
  for (const auto& p : v)
    if (std::abs(dot(normal, sub(p, origin))) > 1e-10 * extent) return;
  // In-plane coordinates (e1, e2) and the convex hull (Andrew's monotone chain; collinear
  // points dropped).
  const Vec3 helper = std::abs(normal[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  Vec3 e1 = cross(normal, helper);
  const double l1 = std::sqrt(dot(e1, e1));
  e1 = {e1[0] / l1, e1[1] / l1, e1[2] / l1};
  const Vec3 e2 = cross(normal, e1);
  struct P2 {
    double u, w;
    std::size_t k;
  };
  std::vector<P2> q;
  q.reserve(v.size());
  for (std::size_t k = 0; k < v.size(); ++k)
    q.push_back({dot(sub(v[k], origin), e1), dot(sub(v[k], origin), e2), k});
  std::sort(q.begin(), q.end(),
            [](const P2& a, const P2& b) { return std::tie(a.u, a.w) < std::tie(b.u, b.w); });
  const auto turn = [](const P2& o, const P2& a, const P2& b) {
    return (a.u - o.u) * (b.w - o.w) - (a.w - o.w) * (b.u - o.u);
  };
  std::vector<P2> hull(2 * q.size());
  std::size_t h = 0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    while (h >= 2 && turn(hull[h - 2], hull[h - 1], q[i]) <= 0) --h;
    hull[h++] = q[i];
  }
  for (std::size_t i = q.size() - 1, lower = h + 1; i-- > 0;) {
    while (h >= lower && turn(hull[h - 2], hull[h - 1], q[i]) <= 0) --h;
    hull[h++] = q[i];
  }
  hull.resize(h > 0 ? h - 1 : 0);
  if (hull.size() < 3) return;
  double hull_area = 0.0;
  for (std::size_t i = 1; i + 1 < hull.size(); ++i)
    hull_area += 0.5 * turn(hull[0], hull[i], hull[i + 1]);
  if (std::abs(hull_area - mesh_area) > 1e-9 * hull_area) return;
  std::vector<Vec3> corners;
  for (const auto& p : hull) corners.push_back(v[p.k]);
  crack.vertices = std::move(corners);
  crack.triangles.clear();
  for (Index i = 1; i + 1 < static_cast<Index>(crack.vertices.size()); ++i)
    crack.triangles.push_back({0, i, i + 1});
}

bool all_digits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

}  // namespace

std::vector<const PhysicalGroup*> CadDomain::Impl::resolve(const std::string& physical) const {
  std::vector<const PhysicalGroup*> out;
  for (const auto& g : model.physicals)
    if (g.name == physical) out.push_back(&g);
  if (out.empty() && all_digits(physical)) {
    const int tag = std::stoi(physical);
    for (const auto& g : model.physicals)
      if (g.name.empty() && g.tag == tag) out.push_back(&g);
  }
  if (out.empty()) {
    std::string known;
    for (const auto& g : model.physicals) {
      if (!known.empty()) known += ", ";
      known += "'" + (g.name.empty() ? std::to_string(g.tag) : g.name) + "' (" +
               entity_word(g.dim) + ")";
    }
    throw InputError(model.file, "no physical group named '" + physical + "'" +
                                     (known.empty() ? std::string("; the file defines none")
                                                    : "; the file defines " + known));
  }
  return out;
}

CadDomain::CadDomain(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CadDomain::~CadDomain() = default;

std::shared_ptr<const CadDomain> CadDomain::load(const std::string& path, int dim, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing))
    throw InputError(path, "lattice spacing must be positive, got " + std::to_string(spacing));
  auto impl = std::make_unique<Impl>();
  GmshReadOptions opt;
  opt.dim = dim;
  opt.mesh_size_max = kMeshSizeFactor * spacing;
  impl->model = read_gmsh_model(path, opt);
  impl->spacing = spacing;
  impl->tol = 1e-9 * spacing;
  const GmshModel& m = impl->model;
  const int d = m.dim;
  const auto& tops = m.entities[static_cast<std::size_t>(d)];
  const auto& faces = m.entities[static_cast<std::size_t>(d - 1)];

  for (const auto& e : tops) {
    const std::string what = std::string(entity_word(d)) + " " + std::to_string(e.tag);
    Impl::Cell cell;
    cell.tag = e.tag;
    if (d == 2) {
      // The boundary curves' mesh; for a .msh saved without some of those curves (gmsh
      // saves only physical groups by default), the boundary of the surface's triangles.
      std::vector<std::array<Index, 2>> segs;
      bool complete = !e.boundary.empty();
      for (int b : e.boundary) {
        const auto* c = m.find(1, b);
        if (!c || c->segments.empty()) complete = false;
        if (c) segs.insert(segs.end(), c->segments.begin(), c->segments.end());
      }
      if (!complete && !e.triangles.empty()) segs = triangle_boundary(e.triangles);
      cell.solid = make_solid_2d(m.nodes, segs, impl->tol, m.file, what);
    } else {
      std::vector<std::array<Index, 3>> tris;
      for (int b : e.boundary) {
        const auto* s = m.find(2, b);
        if (!s || s->triangles.empty())
          throw InputError(m.file, what + ": its boundary surface " + std::to_string(b) +
                                       " has no mesh triangles (a .msh file must hold the mesh "
                                       "of every boundary surface: save it with Mesh.SaveAll = 1)");
        tris.insert(tris.end(), s->triangles.begin(), s->triangles.end());
      }
      cell.solid = make_solid_3d(m.nodes, tris, impl->tol, m.file, what);
    }
    impl->cells.push_back(std::move(cell));
  }
  if (tops.empty()) {
    impl->fallback = true;
    Impl::Cell cell;
    const std::string what = d == 2 ? "the file's curves (it defines no surface)"
                                    : "the file's surfaces (it defines no volume)";
    if (d == 2) {
      std::vector<std::array<Index, 2>> segs;
      for (const auto& c : faces) segs.insert(segs.end(), c.segments.begin(), c.segments.end());
      cell.solid = make_solid_2d(m.nodes, segs, impl->tol, m.file, what);
    } else {
      std::vector<std::array<Index, 3>> tris;
      for (const auto& s : faces) tris.insert(tris.end(), s.triangles.begin(), s.triangles.end());
      cell.solid = make_solid_3d(m.nodes, tris, impl->tol, m.file, what);
    }
    impl->cells.push_back(std::move(cell));
  }
  return std::shared_ptr<const CadDomain>(new CadDomain(std::move(impl)));
}

const std::string& CadDomain::file() const {
  return impl_->model.file;
}
int CadDomain::dim() const {
  return impl_->model.dim;
}
double CadDomain::spacing() const {
  return impl_->spacing;
}
int CadDomain::num_cells() const {
  return static_cast<int>(impl_->cells.size());
}

double CadDomain::measure() const {
  double sum = 0.0;
  for (const auto& c : impl_->cells) sum += c.solid->measure();
  return sum;
}

std::vector<std::pair<std::string, int>> CadDomain::physical_groups() const {
  std::vector<std::pair<std::string, int>> out;
  for (const auto& g : impl_->model.physicals)
    out.emplace_back(g.name.empty() ? std::string(1, '#').append(std::to_string(g.tag)) : g.name,
                     g.dim);
  return out;
}

discretization::Points CadDomain::fill(const Vec3& origin) const {
  const int dim = impl_->model.dim;
  const double d = impl_->spacing;
  const double tol = impl_->tol;
  Vec3 lo{0, 0, 0}, hi{0, 0, 0};
  for (int a = 0; a < dim; ++a) {
    lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -std::numeric_limits<double>::infinity();
  }
  for (const auto& c : impl_->cells) {
    const auto bb = c.solid->bbox();
    for (int a = 0; a < dim; ++a) {
      lo[a] = std::min(lo[a], bb[0][a]);
      hi[a] = std::max(hi[a], bb[1][a]);
    }
  }
  std::array<std::int64_t, 3> k_lo{0, 0, 0}, count{1, 1, 1};
  double cells = 1.0;
  for (int a = 0; a < dim; ++a) {
    std::int64_t k_hi = 0;
    centre_range(lo[a], hi[a], origin[a], d, tol, k_lo[a], k_hi);
    count[a] = std::max<std::int64_t>(0, k_hi - k_lo[a] + 1);
    cells *= static_cast<double>(count[a]);
  }
  if (cells > 4e9)
    throw InputError(impl_->model.file, "lattice of " + std::to_string(cells) +
                                            " cells over the domain's bounding box is too large");

  discretization::Points points;
  points.dim = dim;
  points.spacing = d;
  for (int a = 0; a < dim; ++a) points.origin[a] = origin[a] + 0.5 * d;
  const Index num_rows = count[1] * count[2];
  const std::int64_t nx = count[0];
  if (nx == 0 || num_rows == 0) return points;

  // Inside flags for every candidate, the union over the cells, rows (fixed y, z) in
  // chunks of about 2^20 candidates; then one compaction in row order (independent of
  // the thread count) into arrays reserved at their final size.
  std::vector<double> xs(static_cast<std::size_t>(nx));
  for (std::int64_t ix = 0; ix < nx; ++ix)
    xs[static_cast<std::size_t>(ix)] = origin[0] + d * (static_cast<double>(k_lo[0] + ix) + 0.5);
  std::vector<double> rows;
  rows.reserve(static_cast<std::size_t>(num_rows * (dim - 1)));
  for (Index r = 0; r < num_rows; ++r) {
    const std::int64_t ky = k_lo[1] + r % count[1], kz = k_lo[2] + r / count[1];
    rows.push_back(origin[1] + d * (static_cast<double>(ky) + 0.5));
    if (dim == 3) rows.push_back(origin[2] + d * (static_cast<double>(kz) + 0.5));
  }
  const Index rows_per_chunk = std::max<Index>(1, (Index{1} << 20) / nx);
  std::vector<std::uint8_t> in(static_cast<std::size_t>(num_rows * nx), 0);
  std::vector<std::uint8_t> cell_in(
      static_cast<std::size_t>(std::min(num_rows, rows_per_chunk) * nx));
  for (Index r0 = 0; r0 < num_rows; r0 += rows_per_chunk) {
    const Index r1 = std::min(num_rows, r0 + rows_per_chunk);
    const Index m = (r1 - r0) * nx;
    std::uint8_t* chunk = in.data() + r0 * nx;
    for (const auto& c : impl_->cells) {
      c.solid->classify_rows(xs.data(), nx, rows.data() + r0 * (dim - 1), r1 - r0, dim,
                             cell_in.data());
      for (Index i = 0; i < m; ++i) chunk[i] |= cell_in[static_cast<std::size_t>(i)];
    }
  }
  Index n_in = 0;
  for (const auto f : in) n_in += f;
  points.x.reserve(static_cast<std::size_t>(n_in * dim));
  points.lattice.reserve(static_cast<std::size_t>(n_in * dim));
  for (Index r = 0; r < num_rows; ++r) {
    const std::int64_t k[3] = {0, k_lo[1] + r % count[1], k_lo[2] + r / count[1]};
    for (std::int64_t ix = 0; ix < nx; ++ix) {
      if (!in[static_cast<std::size_t>(r * nx + ix)]) continue;
      const std::int64_t kk[3] = {k_lo[0] + ix, k[1], k[2]};
      points.lattice.insert(points.lattice.end(), kk, kk + dim);
      points.x.push_back(xs[static_cast<std::size_t>(ix)]);
      for (int a = 1; a < dim; ++a)
        points.x.push_back(rows[static_cast<std::size_t>(r * (dim - 1) + a - 1)]);
    }
  }
  const auto n = static_cast<std::size_t>(n_in);
  points.volume.assign(n, std::pow(d, dim));
  points.region.assign(n, 0);
  return points;
}

std::vector<Index> CadDomain::physical_points(const discretization::Points& points,
                                              const std::string& physical) const {
  const GmshModel& m = impl_->model;
  const auto groups = impl_->resolve(physical);
  if (points.dim != m.dim)
    throw InputError(m.file, "points of dimension " + std::to_string(points.dim) + " for a " +
                                 std::to_string(m.dim) + "D gmsh domain");
  const Index n = points.size();
  const double d = points.spacing > 0.0 ? points.spacing : impl_->spacing;
  std::vector<std::uint8_t> hit(static_cast<std::size_t>(n), 0), tmp(static_cast<std::size_t>(n));
  const auto merge = [&] {
    for (Index i = 0; i < n; ++i)
      hit[static_cast<std::size_t>(i)] |= tmp[static_cast<std::size_t>(i)];
  };
  std::optional<PointRows> rows;
  for (const PhysicalGroup* g : groups) {
    if (g->dim == m.dim) {
      for (int tag : g->entities)
        for (const auto& c : impl_->cells)
          if (!impl_->fallback && c.tag == tag) {
            if (m.dim == 3 && !rows) rows = point_rows(points);
            if (m.dim == 3 && rows->worthwhile) {
              c.solid->classify_runs(rows->xs.data(), rows->start.data(), rows->yz.data(),
                                     rows->num_rows(), 3, rows->inside.data());
              for (std::size_t k = 0; k < rows->order.size(); ++k)
                tmp[static_cast<std::size_t>(rows->order[k])] = rows->inside[k];
            } else {
              c.solid->classify(points.x.data(), n, m.dim, tmp.data());
            }
            merge();
          }
      continue;
    }
    std::vector<Index> nodes;
    std::vector<std::array<Index, 2>> segments;
    std::vector<std::array<Index, 3>> triangles;
    for (int tag : g->entities) {
      const MeshEntity* e = m.find(g->dim, tag);
      if (!e) continue;
      nodes.insert(nodes.end(), e->nodes.begin(), e->nodes.end());
      segments.insert(segments.end(), e->segments.begin(), e->segments.end());
      triangles.insert(triangles.end(), e->triangles.begin(), e->triangles.end());
    }
    if (nodes.empty() && segments.empty() && triangles.empty())
      throw InputError(m.file, "physical group '" + physical + "' (" + entity_word(g->dim) +
                                   ") has no mesh elements");
    const auto near = make_near_set(m.nodes, nodes, segments, triangles);
    near->within(points.x.data(), n, m.dim, (kPhysicalSetDistance + 1e-9) * d, tmp.data());
    merge();
  }
  std::vector<Index> out;
  for (Index i = 0; i < n; ++i)
    if (hit[static_cast<std::size_t>(i)]) out.push_back(i);
  return out;
}

discretization::Crack CadDomain::crack(const std::string& physical) const {
  const GmshModel& m = impl_->model;
  const int want = m.dim - 1;
  const auto groups = impl_->resolve(physical);
  const std::string label = "crack from physical group '" + physical + "'";
  std::vector<std::array<Index, 2>> segments;
  std::vector<std::array<Index, 3>> triangles;
  for (const PhysicalGroup* g : groups) {
    if (g->dim != want)
      throw InputError(m.file, label + ": the group is a " + entity_word(g->dim) + "; a " +
                                   std::to_string(m.dim) + "D crack must be a physical " +
                                   entity_word(want));
    for (int tag : g->entities)
      if (const MeshEntity* e = m.find(want, tag)) {
        for (const auto& s : e->segments)
          if (s[0] != s[1]) segments.push_back(s);
        for (const auto& t : e->triangles)
          if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) triangles.push_back(t);
      }
  }

  if (m.dim == 3) {
    if (triangles.empty()) throw InputError(m.file, label + ": the surface has no mesh triangles");
    discretization::Crack crack;
    crack.name = physical;
    crack.dim = 3;
    std::map<Index, Index> local;
    for (auto& t : triangles) {
      std::array<Index, 3> lt{};
      for (std::size_t c = 0; c < 3; ++c) {
        auto [it, fresh] = local.emplace(t[c], static_cast<Index>(crack.vertices.size()));
        if (fresh) crack.vertices.push_back(m.nodes[static_cast<std::size_t>(t[c])]);
        lt[c] = it->second;
      }
      crack.triangles.push_back(lt);
    }
    simplify_planar_convex(crack);
    return crack;
  }

  // 2D: one open chain through the segments.
  if (segments.empty()) throw InputError(m.file, label + ": the curve has no mesh segments");
  std::map<Index, std::vector<std::size_t>> at;
  for (std::size_t s = 0; s < segments.size(); ++s)
    for (Index v : segments[s]) at[v].push_back(s);
  std::vector<Index> ends;
  for (const auto& [v, segs] : at) {
    if (segs.size() > 2)
      throw InputError(m.file, label + ": the curve branches at " +
                                   format_point(m.nodes[static_cast<std::size_t>(v)], 2));
    if (segs.size() == 1) ends.push_back(v);
  }
  if (ends.size() != 2)
    throw InputError(m.file,
                     label + (ends.empty() ? ": the curve is closed; a crack must be an "
                                             "open curve"
                                           : ": the curves do not join into one chain (" +
                                                 std::to_string(ends.size()) + " free ends)"));
  const auto before = [&](Index a, Index b) {
    const Vec3& p = m.nodes[static_cast<std::size_t>(a)];
    const Vec3& q = m.nodes[static_cast<std::size_t>(b)];
    return std::tie(p[0], p[1]) < std::tie(q[0], q[1]);
  };
  Index v = before(ends[0], ends[1]) ? ends[0] : ends[1];
  std::vector<std::uint8_t> used(segments.size(), 0);
  std::vector<Vec3> vertices{m.nodes[static_cast<std::size_t>(v)]};
  for (std::size_t step = 0; step < segments.size(); ++step) {
    std::size_t next = segments.size();
    for (std::size_t s : at[v])
      if (!used[s]) next = s;
    if (next == segments.size()) break;
    used[next] = 1;
    v = segments[next][0] == v ? segments[next][1] : segments[next][0];
    vertices.push_back(m.nodes[static_cast<std::size_t>(v)]);
  }
  if (vertices.size() != segments.size() + 1)
    throw InputError(m.file, label + ": the curves do not join into one chain");
  return discretization::crack_from_polyline(physical, std::move(vertices));
}

std::string gmsh_domain_path(const io::Scene& scene) {
  const auto* g = std::get_if<io::GmshDomain>(&scene.geometry.domain);
  if (!g)
    throw InputError({Diagnostic{scene.file, 0, 0, "geometry.domain",
                                 "gmsh_physical needs a gmsh domain (geometry.domain.gmsh)"}});
  std::filesystem::path p(g->file);
  if (p.is_relative() && !scene.file.empty())
    p = std::filesystem::path(scene.file).parent_path() / p;
  return p.lexically_normal().string();
}

simulation::CadBackend cad_backend() {
  struct Cache {
    std::mutex mutex;
    std::map<std::tuple<std::string, int, double>, std::shared_ptr<const CadDomain>> domains;
  };
  auto cache = std::make_shared<Cache>();
  const auto get = [cache](const io::Scene& scene) {
    const std::string path = gmsh_domain_path(scene);
    const auto key = std::make_tuple(path, scene.dimension, scene.geometry.spacing);
    std::lock_guard<std::mutex> lock(cache->mutex);
    auto& slot = cache->domains[key];
    if (!slot) slot = CadDomain::load(path, scene.dimension, scene.geometry.spacing);
    return slot;
  };

  simulation::CadBackend backend;
  backend.fill_domain = [get](const io::Scene& scene) {
    const auto cad = get(scene);
    discretization::Points points = cad->fill(scene.geometry.origin);
    for (const auto& r : scene.geometry.regions) {
      std::int32_t idx = 0;
      for (std::size_t k = 0; k < scene.materials.size(); ++k)
        if (scene.materials[k].name == r.material) idx = static_cast<std::int32_t>(k);
      std::vector<Index> members;
      if (r.selector)
        members = discretization::select(points, *r.selector);
      else if (!r.gmsh_physical.empty())
        members = cad->physical_points(points, r.gmsh_physical);
      for (Index i : members) points.region[static_cast<std::size_t>(i)] = idx;
    }
    return points;
  };
  backend.physical_set = [get](const io::Scene& scene, const discretization::Points& points,
                               const std::string& physical) {
    return get(scene)->physical_points(points, physical);
  };
  backend.physical_crack = [get](const io::Scene& scene, const std::string& physical) {
    return get(scene)->crack(physical);
  };
  return backend;
}

}  // namespace ppm::geometry
