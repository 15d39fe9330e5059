// Pre-cut cracks and the exact bond-crossing test (design §5, §6.2).
#include "discretization/crack.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.hpp"

namespace ppm::discretization {

namespace {

// ---------------------------------------------------------------------------------
// Exact orientation predicates. A floating-point evaluation is accepted when its
// magnitude exceeds a forward error bound (Shewchuk's static filters); otherwise the
// determinant is evaluated exactly in expansion arithmetic (sums of non-overlapping
// doubles, error-free two-sum / two-product). The exact path is rare (near-degenerate
// configurations) and works on fixed-size stack buffers.
// ---------------------------------------------------------------------------------

constexpr double kEps = std::numeric_limits<double>::epsilon() / 2.0;  // 2^-53
constexpr double kOrient2dBound = (3.0 + 16.0 * kEps) * kEps;
constexpr double kOrient3dBound = (7.0 + 56.0 * kEps) * kEps;

/// A non-overlapping expansion, components in increasing magnitude, zeros removed.
template <int N>
struct Expansion {
  double c[N];
  int n = 0;
  void push(double v) {
    if (v != 0.0) c[n++] = v;
  }
  double sign() const { return n == 0 ? 0.0 : (c[n - 1] > 0.0 ? 1.0 : -1.0); }
};

inline void two_sum(double a, double b, double& x, double& y) {
  x = a + b;
  const double bv = x - a;
  const double av = x - bv;
  y = (a - av) + (b - bv);
}

inline void fast_two_sum(double a, double b, double& x, double& y) {  // |a| >= |b|
  x = a + b;
  y = b - (x - a);
}

inline void two_product(double a, double b, double& x, double& y) {
  x = a * b;
  y = std::fma(a, b, -x);
}

/// Exact a - b as a two-component expansion.
inline Expansion<2> diff(double a, double b) {
  double x, y;
  two_sum(a, -b, x, y);
  Expansion<2> e;
  e.push(y);
  e.push(x);
  return e;
}

/// e + f (Shewchuk's linear-time-enough repeated grow-expansion, zero elimination).
template <int N, int M>
Expansion<N + M> sum(const Expansion<N>& e, const Expansion<M>& f) {
  Expansion<N + M> h;
  for (int i = 0; i < e.n; ++i) h.c[h.n++] = e.c[i];
  for (int j = 0; j < f.n; ++j) {
    // grow-expansion of h by f.c[j]
    double q = f.c[j];
    Expansion<N + M> g;
    for (int i = 0; i < h.n; ++i) {
      double s, t;
      two_sum(q, h.c[i], s, t);
      g.push(t);
      q = s;
    }
    g.push(q);
    h = g;
  }
  return h;
}

template <int N>
Expansion<N> negate(Expansion<N> e) {
  for (int i = 0; i < e.n; ++i) e.c[i] = -e.c[i];
  return e;
}

/// e * b (Shewchuk's scale-expansion with zero elimination).
template <int N>
Expansion<2 * N> scale(const Expansion<N>& e, double b) {
  Expansion<2 * N> h;
  if (e.n == 0 || b == 0.0) return h;
  double q, t;
  two_product(e.c[0], b, q, t);
  h.push(t);
  for (int i = 1; i < e.n; ++i) {
    double p1, p0, s, r;
    two_product(e.c[i], b, p1, p0);
    two_sum(q, p0, s, r);
    h.push(r);
    fast_two_sum(p1, s, q, r);
    h.push(r);
  }
  h.push(q);
  return h;
}

/// e * f for a two-component f.
template <int N>
Expansion<4 * N> product(const Expansion<N>& e, const Expansion<2>& f) {
  Expansion<4 * N> h;
  for (int j = 0; j < f.n; ++j) {
    const auto term = scale(e, f.c[j]);
    Expansion<4 * N> g;
    const auto s = sum(h, term);
    for (int i = 0; i < s.n; ++i) g.c[g.n++] = s.c[i];
    h = g;
  }
  return h;
}

/// Sign of det[a - c; b - c] (2D): > 0 when (a, b, c) turn counter-clockwise.
int orient2d(const double* a, const double* b, const double* c) {
  const double left = (a[0] - c[0]) * (b[1] - c[1]);
  const double right = (a[1] - c[1]) * (b[0] - c[0]);
  const double det = left - right;
  const double bound = kOrient2dBound * (std::abs(left) + std::abs(right));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  Expansion<1> one;
  one.push(1.0);
  const auto acx = diff(a[0], c[0]);
  const auto acy = diff(a[1], c[1]);
  const auto bcx = diff(b[0], c[0]);
  const auto bcy = diff(b[1], c[1]);
  const auto exact = sum(product(acx, bcy), negate(product(acy, bcx)));
  return static_cast<int>(exact.sign());
}

/// Sign of det[a - d; b - d; c - d] (3D): > 0 when d lies below the plane of (a, b, c)
/// seen counter-clockwise (the convention only matters for consistency).
int orient3d(const double* a, const double* b, const double* c, const double* d) {
  const double adx = a[0] - d[0], ady = a[1] - d[1], adz = a[2] - d[2];
  const double bdx = b[0] - d[0], bdy = b[1] - d[1], bdz = b[2] - d[2];
  const double cdx = c[0] - d[0], cdy = c[1] - d[1], cdz = c[2] - d[2];
  const double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
  const double cdxady = cdx * ady, adxcdy = adx * cdy;
  const double adxbdy = adx * bdy, bdxady = bdx * ady;
  const double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
  const double permanent = (std::abs(bdxcdy) + std::abs(cdxbdy)) * std::abs(adz) +
                           (std::abs(cdxady) + std::abs(adxcdy)) * std::abs(bdz) +
                           (std::abs(adxbdy) + std::abs(bdxady)) * std::abs(cdz);
  const double bound = kOrient3dBound * permanent;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  const auto eadx = diff(a[0], d[0]), eady = diff(a[1], d[1]), eadz = diff(a[2], d[2]);
  const auto ebdx = diff(b[0], d[0]), ebdy = diff(b[1], d[1]), ebdz = diff(b[2], d[2]);
  const auto ecdx = diff(c[0], d[0]), ecdy = diff(c[1], d[1]), ecdz = diff(c[2], d[2]);
  const auto m_bc = sum(product(ebdx, ecdy), negate(product(ecdx, ebdy)));
  const auto m_ca = sum(product(ecdx, eady), negate(product(eadx, ecdy)));
  const auto m_ab = sum(product(eadx, ebdy), negate(product(ebdx, eady)));
  const auto exact = sum(sum(product(m_bc, eadz), product(m_ca, ebdz)), product(m_ab, ecdz));
  return static_cast<int>(exact.sign());
}

// ---------------------------------------------------------------------------------
// Segment tests.
// ---------------------------------------------------------------------------------

/// 2D: does [a, b] meet [p, q]? Touching (an end point of either segment on the other)
/// counts; collinear segments never do, overlapping or not.
bool segments_cross_2d(const double* a, const double* b, const double* p, const double* q) {
  const int o1 = orient2d(p, q, a);
  const int o2 = orient2d(p, q, b);
  if (o1 == 0 && o2 == 0) return false;  // collinear
  if (o1 * o2 > 0) return false;
  const int o3 = orient2d(a, b, p);
  const int o4 = orient2d(a, b, q);
  return o3 * o4 <= 0;
}

/// 3D: does [a, b] meet the closed triangle (p, q, r)? Touching (an end point on the
/// triangle, the segment through an edge or vertex) counts; a segment in the plane of
/// the triangle does not.
bool segment_crosses_triangle(const double* a, const double* b, const double* p, const double* q,
                              const double* r) {
  const int sa = orient3d(p, q, r, a);
  const int sb = orient3d(p, q, r, b);
  if (sa == 0 && sb == 0) return false;  // coplanar
  if (sa * sb > 0) return false;
  // The line a-b crosses the plane within [a, b]; it passes through the closed triangle
  // when it sees the three edges with one orientation (zeros allowed).
  const int e0 = orient3d(a, b, p, q);
  const int e1 = orient3d(a, b, q, r);
  const int e2 = orient3d(a, b, r, p);
  const bool any_pos = e0 > 0 || e1 > 0 || e2 > 0;
  const bool any_neg = e0 < 0 || e1 < 0 || e2 < 0;
  return !(any_pos && any_neg);
}

struct Box3 {
  double lo[3];
  double hi[3];
};

Box3 point_box(const std::vector<Vec3>& pts, const std::array<Index, 3>* tri, int dim) {
  Box3 box;
  for (int a = 0; a < 3; ++a) {
    box.lo[a] = std::numeric_limits<double>::infinity();
    box.hi[a] = -std::numeric_limits<double>::infinity();
  }
  auto add = [&](const Vec3& v) {
    for (int a = 0; a < dim; ++a) {
      box.lo[a] = std::min(box.lo[a], v[a]);
      box.hi[a] = std::max(box.hi[a], v[a]);
    }
  };
  if (tri) {
    for (const auto v : *tri) add(pts[static_cast<std::size_t>(v)]);
  } else {
    for (const auto& v : pts) add(v);
  }
  return box;
}

/// Does the box of segment [a, b] miss `box`?
bool misses(const Box3& box, const double* a, const double* b, int dim) {
  for (int c = 0; c < dim; ++c) {
    if (std::max(a[c], b[c]) < box.lo[c] || std::min(a[c], b[c]) > box.hi[c]) return true;
  }
  return false;
}

void validate_crack(const Crack& crack) {
  if (crack.dim == 2) {
    if (crack.vertices.size() < 2) {
      throw InputError("", "crack '" + crack.name + "': a polyline needs at least 2 vertices");
    }
  } else if (crack.dim == 3) {
    if (crack.triangles.empty()) {
      throw InputError("", "crack '" + crack.name + "': a 3D crack needs triangles");
    }
    for (const auto& t : crack.triangles) {
      for (const auto v : t) {
        if (v < 0 || v >= static_cast<Index>(crack.vertices.size())) {
          throw InputError("", "crack '" + crack.name + "': triangle vertex out of range");
        }
      }
    }
  } else {
    throw InputError("", "crack '" + crack.name + "': dimension must be 2 or 3");
  }
}

}  // namespace

Crack crack_from_polyline(std::string name, std::vector<Vec3> vertices) {
  Crack crack;
  crack.name = std::move(name);
  crack.dim = 2;
  crack.vertices = std::move(vertices);
  for (auto& v : crack.vertices) v[2] = 0.0;
  validate_crack(crack);
  return crack;
}

Crack crack_from_polygon(std::string name, std::vector<Vec3> vertices) {
  Crack crack;
  crack.name = std::move(name);
  crack.dim = 3;
  crack.vertices = std::move(vertices);
  if (crack.vertices.size() < 3) {
    throw InputError("", "crack '" + crack.name + "': a polygon needs at least 3 vertices");
  }
  for (Index i = 1; i + 1 < static_cast<Index>(crack.vertices.size()); ++i) {
    crack.triangles.push_back({0, i, i + 1});
  }
  validate_crack(crack);
  return crack;
}

bool segment_crosses(const Crack& crack, const double* a, const double* b, int dim) {
  if (dim != crack.dim) {
    throw InputError("", "crack '" + crack.name + "': dimension differs from the model's");
  }
  if (dim == 2) {
    for (std::size_t s = 0; s + 1 < crack.vertices.size(); ++s) {
      if (segments_cross_2d(a, b, crack.vertices[s].data(), crack.vertices[s + 1].data())) {
        return true;
      }
    }
    return false;
  }
  for (const auto& t : crack.triangles) {
    if (segment_crosses_triangle(a, b, crack.vertices[static_cast<std::size_t>(t[0])].data(),
                                 crack.vertices[static_cast<std::size_t>(t[1])].data(),
                                 crack.vertices[static_cast<std::size_t>(t[2])].data())) {
      return true;
    }
  }
  return false;
}

std::vector<Index> cut_bonds(const Points& points, const FamilyOptions& options,
                             const std::vector<Crack>& cracks, Family& family) {
  const int dim = points.dim;
  const Index n = points.size();
  if (family.num_points() != n) {
    throw InputError("", "cut_bonds: family does not match the points");
  }
  if (family.precut.size() != family.neighbors.size()) {
    family.precut.assign(family.neighbors.size(), 0);
  }
  for (const auto& crack : cracks) {
    validate_crack(crack);
    if (crack.dim != dim) {
      throw InputError("", "crack '" + crack.name + "': dimension differs from the model's");
    }
  }
  const FamilyOptions resolved = resolved_options(points, options);
  bool periodic = false;
  for (int a = 0; a < dim; ++a) periodic |= resolved.periodic[a];
  const double delta = options.horizon_ratio * points.spacing;
  const double pad = delta * (1.0 + 1e-9);

  std::vector<Index> counts(cracks.size(), 0);
  std::vector<std::uint8_t> candidate(static_cast<std::size_t>(n));
  for (std::size_t c = 0; c < cracks.size(); ++c) {
    const Crack& crack = cracks[c];
    // A crossing bond has both ends within delta of its crossing point, which lies in
    // the crack's bounding box: only points in the box inflated by delta can own one.
    Box3 box = point_box(crack.vertices, nullptr, dim);
    for (int a = 0; a < dim; ++a) {
      box.lo[a] -= pad;
      box.hi[a] += pad;
    }
    // Pieces: polyline segments (2D) or triangles (3D), each with its own box.
    std::vector<Box3> piece_boxes;
    if (dim == 2) {
      for (std::size_t s = 0; s + 1 < crack.vertices.size(); ++s) {
        const std::vector<Vec3> seg{crack.vertices[s], crack.vertices[s + 1]};
        piece_boxes.push_back(point_box(seg, nullptr, dim));
      }
    } else {
      for (const auto& t : crack.triangles)
        piece_boxes.push_back(point_box(crack.vertices, &t, dim));
    }
#pragma omp parallel for schedule(static)
    for (Index i = 0; i < n; ++i) {
      const double* x = points.coords(i);
      bool in = true;
      for (int a = 0; a < dim; ++a) in = in && x[a] >= box.lo[a] && x[a] <= box.hi[a];
      candidate[static_cast<std::size_t>(i)] = in ? 1 : 0;
    }

    auto crosses_piece = [&](std::size_t s, const double* p0, const double* p1) {
      if (misses(piece_boxes[s], p0, p1, dim)) return false;
      const auto& v = crack.vertices;
      if (dim == 2) return segments_cross_2d(p0, p1, v[s].data(), v[s + 1].data());
      const auto& t = crack.triangles[s];
      return segment_crosses_triangle(p0, p1, v[static_cast<std::size_t>(t[0])].data(),
                                      v[static_cast<std::size_t>(t[1])].data(),
                                      v[static_cast<std::size_t>(t[2])].data());
    };

    // Each undirected bond is tested once, by its lower end i (i < j), and mirrored to
    // the reverse bond; both bytes are owned by i's iteration, so writes never race.
    Index count = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : count)
    for (Index i = 0; i < n; ++i) {
      const bool ci = candidate[static_cast<std::size_t>(i)] != 0;
      if (!periodic && !ci) continue;
      const double* xa = points.coords(i);
      double xb[3], xc[3], xd[3], xi[3];
      for (Index b = family.begin(i); b < family.end(i); ++b) {
        const Index j = family.neighbors[b];
        if (j <= i) continue;
        const bool cj = candidate[static_cast<std::size_t>(j)] != 0;
        if (!ci && !cj) continue;
        // The bond as the segment x_i -> x_i + xi (minimum image); on a periodic model
        // also its other image x_j -> x_j - xi, so the cut is symmetric either way.
        bond_vector(points, resolved, i, j, xi);
        const double* xj = points.coords(j);
        bool wrapped = false;
        for (int a = 0; a < dim; ++a) {
          xb[a] = xa[a] + xi[a];
          xc[a] = xj[a];
          xd[a] = xj[a] - xi[a];
          wrapped = wrapped || xb[a] != xj[a];
        }
        bool cut = false;
        for (std::size_t s = 0; s < piece_boxes.size() && !cut; ++s) {
          cut = crosses_piece(s, xa, xb) || (wrapped && crosses_piece(s, xc, xd));
        }
        if (cut) {
          family.precut[static_cast<std::size_t>(b)] = 1;
          family.precut[static_cast<std::size_t>(family.reverse[b])] = 1;
          ++count;
        }
      }
    }
    counts[c] = count;
  }
  return counts;
}

}  // namespace ppm::discretization
