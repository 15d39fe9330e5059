// Primitive domains (box, polygon, disc/ball), their lattice fill and fictitious
// boundary layers.
#include "discretization/domain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_set>
#include <variant>

#include "core/error.hpp"

namespace ppm::discretization {

namespace {

/// Squared distance from (px, py) to the segment [a, b] (2D).
double segment_distance_sq(double px, double py, const Vec3& a, const Vec3& b) {
  const double ex = b[0] - a[0];
  const double ey = b[1] - a[1];
  const double wx = px - a[0];
  const double wy = py - a[1];
  const double len_sq = ex * ex + ey * ey;
  double t = len_sq > 0.0 ? (wx * ex + wy * ey) / len_sq : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double dx = wx - t * ex;
  const double dy = wy - t * ey;
  return dx * dx + dy * dy;
}

bool inside_box(const BoxShape& box, const double* x, int dim, double tol) {
  for (int a = 0; a < dim; ++a) {
    if (x[a] < box.min[a] - tol || x[a] > box.max[a] + tol) return false;
  }
  return true;
}

/// Crossing-number test with the half-open rule (an edge counts when it straddles the
/// horizontal through x with one end strictly above), so every interior point is
/// classified consistently; points within tol of an edge are declared inside first,
/// which makes the boundary rule independent of the crossing test's tie-breaking.
bool inside_polygon(const PolygonShape& polygon, const double* x, int dim, double tol) {
  const auto& v = polygon.vertices;
  const std::size_t n = v.size();
  if (n < 3) return false;
  const double px = x[0];
  const double py = x[1];
  const double tol_sq = tol * tol;
  bool in = false;
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    if (segment_distance_sq(px, py, v[j], v[i]) <= tol_sq) return true;
    const bool above_i = v[i][1] > py;
    const bool above_j = v[j][1] > py;
    if (above_i != above_j) {
      // x of the edge at height py; the edge is not horizontal here.
      const double xc = v[j][0] + (py - v[j][1]) * (v[i][0] - v[j][0]) / (v[i][1] - v[j][1]);
      if (px < xc) in = !in;
    }
  }
  return in;
}

bool inside_sphere(const SphereShape& sphere, const double* x, int dim, double tol) {
  double r_sq = 0.0;
  for (int a = 0; a < dim; ++a) {
    const double dx = x[a] - sphere.center[a];
    r_sq += dx * dx;
  }
  const double r = sphere.radius + tol;
  return r_sq <= r * r;
}

void shape_box(const Shape& shape, int dim, Vec3& lo, Vec3& hi) {
  lo = {0, 0, 0};
  hi = {0, 0, 0};
  if (const auto* box = std::get_if<BoxShape>(&shape)) {
    for (int a = 0; a < dim; ++a) {
      lo[a] = box->min[a];
      hi[a] = box->max[a];
    }
  } else if (const auto* poly = std::get_if<PolygonShape>(&shape)) {
    for (int a = 0; a < dim; ++a) {
      lo[a] = std::numeric_limits<double>::infinity();
      hi[a] = -std::numeric_limits<double>::infinity();
    }
    for (const auto& p : poly->vertices) {
      for (int a = 0; a < dim; ++a) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
    }
  } else {
    const auto& s = std::get<SphereShape>(shape);
    for (int a = 0; a < dim; ++a) {
      lo[a] = s.center[a] - s.radius;
      hi[a] = s.center[a] + s.radius;
    }
  }
}

void validate_shape(const Shape& shape, int dim, const std::string& what) {
  if (const auto* box = std::get_if<BoxShape>(&shape)) {
    for (int a = 0; a < dim; ++a) {
      if (!(box->max[a] > box->min[a])) {
        throw InputError("", what + ": box max must exceed min on every axis");
      }
    }
  } else if (const auto* poly = std::get_if<PolygonShape>(&shape)) {
    if (dim != 2) throw InputError("", what + ": polygon shapes are 2D only");
    if (poly->vertices.size() < 3) {
      throw InputError("", what + ": a polygon needs at least 3 vertices");
    }
  } else {
    const auto& s = std::get<SphereShape>(shape);
    if (!(s.radius > 0.0)) throw InputError("", what + ": radius must be positive");
  }
}

void validate_domain(const Domain& domain, int dim) {
  if (!valid_dimension(dim)) {
    throw InputError("", "domain: dimension must be 2 or 3, got " + std::to_string(dim));
  }
  if (domain.shapes.empty()) throw InputError("", "domain: no shapes");
  for (std::size_t s = 0; s < domain.shapes.size(); ++s) {
    validate_shape(domain.shapes[s], dim, "domain shape " + std::to_string(s));
  }
  for (std::size_t s = 0; s < domain.holes.size(); ++s) {
    validate_shape(domain.holes[s], dim, "domain hole " + std::to_string(s));
  }
}

/// Lattice index range [k_lo, k_hi] of cell centres origin + d(k + 1/2) that lie in
/// [lo - tol, hi + tol].
void centre_range(double lo, double hi, double origin, double d, double tol, std::int64_t& k_lo,
                  std::int64_t& k_hi) {
  k_lo = static_cast<std::int64_t>(std::ceil((lo - tol - origin) / d - 0.5));
  k_hi = static_cast<std::int64_t>(std::floor((hi + tol - origin) / d - 0.5));
  // Rounding in the division: settle the ends on the coordinates themselves.
  while (origin + d * (static_cast<double>(k_lo - 1) + 0.5) >= lo - tol) --k_lo;
  while (origin + d * (static_cast<double>(k_lo) + 0.5) < lo - tol) ++k_lo;
  while (origin + d * (static_cast<double>(k_hi + 1) + 0.5) <= hi + tol) ++k_hi;
  while (origin + d * (static_cast<double>(k_hi) + 0.5) > hi + tol) --k_hi;
}

}  // namespace

bool inside(const Shape& shape, const double* x, int dim, double tol) {
  if (const auto* box = std::get_if<BoxShape>(&shape)) return inside_box(*box, x, dim, tol);
  if (const auto* poly = std::get_if<PolygonShape>(&shape)) {
    return inside_polygon(*poly, x, dim, tol);
  }
  return inside_sphere(std::get<SphereShape>(shape), x, dim, tol);
}

bool inside(const Domain& domain, const double* x, int dim, double tol) {
  bool in = false;
  for (const auto& s : domain.shapes) {
    if (inside(s, x, dim, tol)) {
      in = true;
      break;
    }
  }
  if (!in) return false;
  // Holes are open: a point within tol of a hole's boundary is in the (closed, inflated)
  // hole and therefore outside the domain.
  for (const auto& h : domain.holes) {
    if (inside(h, x, dim, tol)) return false;
  }
  return true;
}

void bounding_box(const Domain& domain, int dim, Vec3& lo, Vec3& hi) {
  lo = {0, 0, 0};
  hi = {0, 0, 0};
  if (domain.shapes.empty()) return;
  for (int a = 0; a < dim; ++a) {
    lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -std::numeric_limits<double>::infinity();
  }
  for (const auto& s : domain.shapes) {
    Vec3 slo, shi;
    shape_box(s, dim, slo, shi);
    for (int a = 0; a < dim; ++a) {
      lo[a] = std::min(lo[a], slo[a]);
      hi[a] = std::max(hi[a], shi[a]);
    }
  }
}

Points fill_lattice(const Domain& domain, int dim, double spacing, const Vec3& origin) {
  validate_domain(domain, dim);
  if (!(spacing > 0.0) || !std::isfinite(spacing)) {
    throw InputError("", "lattice spacing must be positive, got " + std::to_string(spacing));
  }
  const double tol = 1e-9 * spacing;
  Vec3 lo, hi;
  bounding_box(domain, dim, lo, hi);
  std::array<std::int64_t, 3> k_lo{0, 0, 0}, count{1, 1, 1};
  double cells = 1.0;
  for (int a = 0; a < dim; ++a) {
    std::int64_t k_hi = 0;
    centre_range(lo[a], hi[a], origin[a], spacing, tol, k_lo[a], k_hi);
    count[a] = std::max<std::int64_t>(0, k_hi - k_lo[a] + 1);
    cells *= static_cast<double>(count[a]);
  }
  if (cells > 4e9) {
    throw InputError("", "lattice of " + std::to_string(cells) +
                             " cells over the domain's bounding box is too large");
  }
  const Index num_rows = count[1] * count[2];
  const std::int64_t nx = count[0];

  // Inside flags per cell, one lattice row (fixed y, z) per task; then a serial
  // compaction in row order keeps the numbering independent of the thread count.
  std::vector<std::uint8_t> flag(static_cast<std::size_t>(num_rows * nx), 0);
#pragma omp parallel for schedule(dynamic, 16)
  for (Index r = 0; r < num_rows; ++r) {
    const std::int64_t ky = k_lo[1] + r % count[1];
    const std::int64_t kz = k_lo[2] + r / count[1];
    double x[3];
    x[1] = origin[1] + spacing * (static_cast<double>(ky) + 0.5);
    x[2] = origin[2] + spacing * (static_cast<double>(kz) + 0.5);
    for (std::int64_t ix = 0; ix < nx; ++ix) {
      x[0] = origin[0] + spacing * (static_cast<double>(k_lo[0] + ix) + 0.5);
      flag[static_cast<std::size_t>(r * nx + ix)] = inside(domain, x, dim, tol) ? 1 : 0;
    }
  }
  Index n = 0;
  for (const auto f : flag) n += f;

  Points points;
  points.dim = dim;
  points.spacing = spacing;
  // Points' own origin is the lattice point k = 0, so that x = origin + d*k (points.hpp).
  points.origin = {0, 0, 0};
  for (int a = 0; a < dim; ++a) points.origin[a] = origin[a] + 0.5 * spacing;
  points.x.reserve(static_cast<std::size_t>(n * dim));
  points.lattice.reserve(static_cast<std::size_t>(n * dim));
  points.volume.assign(static_cast<std::size_t>(n), std::pow(spacing, dim));
  points.region.assign(static_cast<std::size_t>(n), 0);
  for (Index r = 0; r < num_rows; ++r) {
    const std::int64_t k[3] = {0, k_lo[1] + r % count[1], k_lo[2] + r / count[1]};
    for (std::int64_t ix = 0; ix < nx; ++ix) {
      if (!flag[static_cast<std::size_t>(r * nx + ix)]) continue;
      const std::int64_t kk[3] = {k_lo[0] + ix, k[1], k[2]};
      for (int a = 0; a < dim; ++a) {
        points.lattice.push_back(kk[a]);
        points.x.push_back(origin[a] + spacing * (static_cast<double>(kk[a]) + 0.5));
      }
    }
  }
  return points;
}

std::vector<Index> add_boundary_layer(Points& points, const Domain& domain, Side side,
                                      double thickness) {
  const int dim = points.dim;
  validate_domain(domain, dim);
  const int axis = static_cast<int>(side) / 2;
  const bool upper = static_cast<int>(side) % 2 == 1;
  if (axis >= dim) throw InputError("", "boundary layer: side is not an axis of a 2D model");
  if (!(thickness > 0.0)) throw InputError("", "boundary layer: thickness must be positive");
  const double d = points.spacing;
  if (!(d > 0.0)) throw InputError("", "boundary layer: points have no lattice spacing");
  const double tol = 1e-9 * d;
  const Index n0 = points.size();
  if (points.lattice.size() != static_cast<std::size_t>(n0 * dim) ||
      points.x.size() != static_cast<std::size_t>(n0 * dim) ||
      points.region.size() != static_cast<std::size_t>(n0)) {
    throw InputError("", "boundary layer: inconsistent point arrays");
  }
  Vec3 lo, hi;
  bounding_box(domain, dim, lo, hi);
  const double face = upper ? hi[axis] : lo[axis];
  const double sign = upper ? 1.0 : -1.0;

  // Layer coordinate along the axis: x = origin + d*k with distance sign*(x - face) in
  // (0, thickness] (tolerance tol on both ends).
  std::vector<std::int64_t> layer_k;
  {
    const double o = points.origin[axis];
    const double a0 = upper ? face : face - thickness;
    const double a1 = upper ? face + thickness : face;
    auto k_lo = static_cast<std::int64_t>(std::floor((a0 - o) / d)) - 1;
    auto k_hi = static_cast<std::int64_t>(std::ceil((a1 - o) / d)) + 1;
    for (std::int64_t k = k_lo; k <= k_hi; ++k) {
      const double dist = sign * (o + d * static_cast<double>(k) - face);
      if (dist > tol && dist <= thickness + tol) layer_k.push_back(k);
    }
  }

  // Columns: the transverse lattice indices of points inside the domain (the domain's
  // shadow on the face, sampled on the lattice), each with the region of its outermost
  // point on this side, which the layer points inherit.
  struct Column {
    std::array<std::int64_t, 2> key;
    std::int64_t extreme;
    std::int32_t region;
  };
  std::vector<Column> columns;
  const int t0 = axis == 0 ? 1 : 0;
  const int t1 = dim == 3 ? (axis == 2 ? 1 : 2) : -1;
  for (Index i = 0; i < n0; ++i) {
    const double* x = points.coords(i);
    if (!inside(domain, x, dim, tol)) continue;
    const std::int64_t* k = points.lattice.data() + i * dim;
    columns.push_back({{k[t0], t1 >= 0 ? k[t1] : 0}, k[axis], points.region[i]});
  }
  std::sort(columns.begin(), columns.end(), [upper](const Column& p, const Column& q) {
    if (p.key != q.key) return p.key < q.key;
    return upper ? p.extreme > q.extreme : p.extreme < q.extreme;
  });
  columns.erase(std::unique(columns.begin(), columns.end(),
                            [](const Column& p, const Column& q) { return p.key == q.key; }),
                columns.end());

  // Occupied lattice sites (including earlier layers), hashed as full index tuples.
  struct TupleHash {
    std::size_t operator()(const std::array<std::int64_t, 3>& k) const {
      std::uint64_t h = 1469598103934665603ull;
      for (const auto v : k) h = (h ^ static_cast<std::uint64_t>(v)) * 1099511628211ull;
      return static_cast<std::size_t>(h);
    }
  };
  std::unordered_set<std::array<std::int64_t, 3>, TupleHash> occupied;
  occupied.reserve(static_cast<std::size_t>(n0));
  for (Index i = 0; i < n0; ++i) {
    std::array<std::int64_t, 3> k{0, 0, 0};
    for (int a = 0; a < dim; ++a) k[a] = points.lattice[i * dim + a];
    occupied.insert(k);
  }

  std::vector<Index> added;
  const double volume = std::pow(d, dim);
  for (const auto& c : columns) {
    for (const auto ka : layer_k) {
      std::array<std::int64_t, 3> k{0, 0, 0};
      k[axis] = ka;
      k[t0] = c.key[0];
      if (t1 >= 0) k[t1] = c.key[1];
      if (!occupied.insert(k).second) continue;
      added.push_back(points.size());
      for (int a = 0; a < dim; ++a) {
        points.lattice.push_back(k[a]);
        points.x.push_back(points.origin[a] + d * static_cast<double>(k[a]));
      }
      points.volume.push_back(volume);
      points.region.push_back(c.region);
    }
  }
  return added;
}

}  // namespace ppm::discretization
