// Crack paths and surfaces from broken bonds (see crack_path.hpp for the method).
#include "post/crack_path.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "core/error.hpp"

namespace ppm::post {

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- small vector helpers -------------------------------------------------------------

Vec3 sub(const Vec3& a, const Vec3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
Vec3 add(const Vec3& a, const Vec3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
Vec3 scale(const Vec3& a, double s) {
  return {a[0] * s, a[1] * s, a[2] * s};
}
double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
double norm(const Vec3& a) {
  return std::sqrt(dot(a, a));
}
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 unit(const Vec3& a) {
  const double n = norm(a);
  return n > 0 ? scale(a, 1.0 / n) : Vec3{0, 0, 0};
}

Vec3 cloud_point(const BondCloud& c, Index k) {
  Vec3 p{0, 0, 0};
  for (int a = 0; a < c.dim; ++a) p[a] = c.midpoint[k * c.dim + a];
  return p;
}

// ---- uniform hash grid ----------------------------------------------------------------

/// Cell key of integer cell coordinates (21 bits each, offset so negatives fit).
std::int64_t cell_key(std::int64_t i, std::int64_t j, std::int64_t k) {
  constexpr std::int64_t off = 1 << 20;
  return ((i + off) << 42) | ((j + off) << 21) | (k + off);
}

/// Points binned in cubic cells of size h; neighbours of a query within radius r by
/// scanning the cells that the ball's box covers.
class HashGrid {
 public:
  HashGrid(double h, int dim) : h_(h), dim_(dim) {}
  void insert(const Vec3& p, Index id) { cells_[key_of(p)].push_back(id); }
  template <class F>
  void for_each_near(const Vec3& p, double r, F&& f) const {
    const auto lo = cell_of(sub(p, {r, r, r}));
    const auto hi = cell_of(add(p, {r, r, r}));
    const std::int64_t k0 = dim_ == 3 ? lo[2] : 0, k1 = dim_ == 3 ? hi[2] : 0;
    for (std::int64_t i = lo[0]; i <= hi[0]; ++i)
      for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
        for (std::int64_t k = k0; k <= k1; ++k) {
          auto it = cells_.find(cell_key(i, j, k));
          if (it == cells_.end()) continue;
          for (Index id : it->second) f(id);
        }
  }

 private:
  std::array<std::int64_t, 3> cell_of(const Vec3& p) const {
    std::array<std::int64_t, 3> c{0, 0, 0};
    for (int a = 0; a < dim_; ++a) c[a] = static_cast<std::int64_t>(std::floor(p[a] / h_));
    return c;
  }
  std::int64_t key_of(const Vec3& p) const {
    const auto c = cell_of(p);
    return cell_key(c[0], c[1], c[2]);
  }
  double h_;
  int dim_;
  std::unordered_map<std::int64_t, std::vector<Index>> cells_;
};

// ---- union-find -------------------------------------------------------------------------

struct UnionFind {
  std::vector<Index> parent;
  explicit UnionFind(Index n) : parent(static_cast<std::size_t>(n)) {
    std::iota(parent.begin(), parent.end(), Index{0});
  }
  Index find(Index a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  bool unite(Index a, Index b) {
    a = find(a), b = find(b);
    if (a == b) return false;
    if (a < b) std::swap(a, b);
    parent[a] = b;
    return true;
  }
};

/// Connected components of the cloud: midpoints binned on a d-grid, cells joined with
/// their 3^dim neighbours (a gap of more than ~d without any broken bond separates two
/// cracks). Returns the midpoint indices of every component, ordered by the smallest
/// midpoint index (deterministic).
std::vector<std::vector<Index>> components(const BondCloud& cloud, double d) {
  const int dim = cloud.dim;
  std::map<std::array<std::int64_t, 3>, Index> cell_id;
  std::vector<Index> cell_of(static_cast<std::size_t>(cloud.size()));
  for (Index k = 0; k < cloud.size(); ++k) {
    std::array<std::int64_t, 3> c{0, 0, 0};
    for (int a = 0; a < dim; ++a)
      c[a] = static_cast<std::int64_t>(std::floor(cloud.midpoint[k * dim + a] / d));
    auto [it, fresh] = cell_id.emplace(c, static_cast<Index>(cell_id.size()));
    cell_of[k] = it->second;
  }
  UnionFind uf(static_cast<Index>(cell_id.size()));
  for (const auto& [c, id] : cell_id) {
    const int kz = dim == 3 ? 1 : 0;
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -kz; k <= kz; ++k) {
          auto it = cell_id.find({c[0] + i, c[1] + j, c[2] + k});
          if (it != cell_id.end()) uf.unite(id, it->second);
        }
  }
  std::map<Index, Index> root_to_comp;
  std::vector<std::vector<Index>> out;
  for (Index k = 0; k < cloud.size(); ++k) {
    const Index r = uf.find(cell_of[k]);
    auto [it, fresh] = root_to_comp.emplace(r, static_cast<Index>(out.size()));
    if (fresh) out.emplace_back();
    out[it->second].push_back(k);
  }
  return out;
}

// ---- 2D: thinning, tree, branches --------------------------------------------------------

/// Moves `c` onto the centre line of the band near it: weighted PCA of the midpoints
/// within R gives the local tangent t, a weighted quadratic fit h(s) = a + b s + c s^2
/// of the normal offset against the tangential coordinate gives the centre line's
/// offset a at s = 0. Two passes (the frame is refitted at the moved point).
Vec3 project_to_band(const BondCloud& cloud, const HashGrid& grid, const std::vector<char>& in_comp,
                     Vec3 c, double R) {
  const double sigma2 = 0.25 * R * R;
  for (int pass = 0; pass < 2; ++pass) {
    double sw = 0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    std::vector<std::pair<Eigen::Vector2d, double>> near;
    grid.for_each_near(c, R, [&](Index k) {
      if (!in_comp[k]) return;
      const Vec3 p = cloud_point(cloud, k);
      const Vec3 r = sub(p, c);
      const double r2 = dot(r, r);
      if (r2 > R * R) return;
      const double w = cloud.weight[k] * std::exp(-r2 / sigma2);
      const Eigen::Vector2d q(r[0], r[1]);
      near.emplace_back(q, w);
      sw += w;
      mean += w * q;
    });
    if (sw <= 0 || near.size() < 3) return c;
    mean /= sw;
    for (const auto& [q, w] : near) cov += w * (q - mean) * (q - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const Eigen::Vector2d t = es.eigenvectors().col(1);
    const Eigen::Vector2d n(-t[1], t[0]);
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (const auto& [q, w] : near) {
      const double s = q.dot(t), h = q.dot(n);
      const Eigen::Vector3d phi(1.0, s, s * s);
      A += w * phi * phi.transpose();
      b += w * h * phi;
    }
    double a0 = 0;
    Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    const Eigen::Vector3d coef = ldlt.solve(b);
    if (ldlt.info() == Eigen::Success && std::isfinite(coef[0]) && std::abs(coef[0]) < R) {
      a0 = coef[0];
    } else {
      a0 = mean.dot(n);
    }
    c[0] += a0 * n[0];
    c[1] += a0 * n[1];
  }
  return c;
}

struct Tree {
  std::vector<Vec3> node;
  std::vector<std::vector<Index>> adj;
  std::vector<char> alive;
  Index degree(Index v) const {
    Index n = 0;
    for (Index u : adj[v]) n += alive[u] ? 1 : 0;
    return n;
  }
};

/// Euclidean minimum spanning forest (Kruskal) over node pairs closer than r.
Tree spanning_tree(const std::vector<Vec3>& nodes, double r) {
  Tree t;
  t.node = nodes;
  const Index n = static_cast<Index>(nodes.size());
  t.adj.assign(static_cast<std::size_t>(n), {});
  t.alive.assign(static_cast<std::size_t>(n), 1);
  HashGrid grid(r, 2);
  for (Index i = 0; i < n; ++i) grid.insert(nodes[i], i);
  struct Edge {
    double len;
    Index a, b;
  };
  std::vector<Edge> edges;
  for (Index i = 0; i < n; ++i)
    grid.for_each_near(nodes[i], r, [&](Index j) {
      if (j <= i) return;
      const double l = norm(sub(nodes[i], nodes[j]));
      if (l <= r) edges.push_back({l, i, j});
    });
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return std::tie(x.len, x.a, x.b) < std::tie(y.len, y.a, y.b);
  });
  UnionFind uf(n);
  for (const auto& e : edges)
    if (uf.unite(e.a, e.b)) {
      t.adj[e.a].push_back(e.b);
      t.adj[e.b].push_back(e.a);
    }
  return t;
}

/// Walks from leaf v along degree-2 nodes; returns the node path up to and including the
/// first node whose degree is not 2 (a junction or the other leaf).
std::vector<Index> walk_from(const Tree& t, Index v, Index prev) {
  std::vector<Index> path{v};
  Index cur = v;
  while (true) {
    Index next = -1;
    for (Index u : t.adj[cur])
      if (t.alive[u] && u != prev) {
        next = u;
        break;
      }
    if (next < 0) break;
    path.push_back(next);
    if (t.degree(next) != 2) break;
    prev = cur;
    cur = next;
  }
  return path;
}

double path_length(const Tree& t, const std::vector<Index>& p) {
  double l = 0;
  for (std::size_t k = 1; k < p.size(); ++k) l += norm(sub(t.node[p[k]], t.node[p[k - 1]]));
  return l;
}

/// Removes, one at a time and shortest first, the leaf-to-junction paths shorter than
/// `spur` (the junction itself stays).
void prune_spurs(Tree& t, double spur) {
  while (true) {
    double best = spur;
    std::vector<Index> cut;
    for (Index v = 0; v < static_cast<Index>(t.node.size()); ++v) {
      if (!t.alive[v] || t.degree(v) != 1) continue;
      const auto p = walk_from(t, v, -1);
      if (t.degree(p.back()) < 3) continue;  // the whole tree is one path
      const double l = path_length(t, p);
      if (l < best) best = l, cut.assign(p.begin(), p.end() - 1);
    }
    if (cut.empty()) return;
    for (Index v : cut) t.alive[v] = 0;
  }
}

/// Splits the tree into branches between nodes of degree != 2.
std::vector<std::vector<Index>> branches_of(const Tree& t) {
  std::vector<std::vector<Index>> out;
  std::map<std::pair<Index, Index>, char> used;
  for (Index v = 0; v < static_cast<Index>(t.node.size()); ++v) {
    if (!t.alive[v] || t.degree(v) == 2 || t.degree(v) == 0) continue;
    for (Index u : t.adj[v]) {
      if (!t.alive[u] || used.count({v, u})) continue;
      std::vector<Index> p{v};
      Index prev = v, cur = u;
      while (true) {
        p.push_back(cur);
        if (t.degree(cur) != 2) break;
        Index next = -1;
        for (Index w : t.adj[cur])
          if (t.alive[w] && w != prev) next = w;
        prev = cur;
        cur = next;
      }
      used[{p[p.size() - 1], p[p.size() - 2]}] = 1;
      used[{v, u}] = 1;
      out.push_back(std::move(p));
    }
  }
  return out;
}

/// Light smoothing: three passes of the (1, 2, 1)/4 filter, end points fixed.
void smooth(std::vector<Vec3>& v) {
  if (v.size() < 3) return;
  std::vector<Vec3> w = v;
  for (int pass = 0; pass < 3; ++pass) {
    for (std::size_t k = 1; k + 1 < v.size(); ++k)
      w[k] = scale(add(add(v[k - 1], v[k + 1]), scale(v[k], 2.0)), 0.25);
    v = w;
  }
}

/// Point at arclength u from the front of a polyline (clamped to the ends).
Vec3 point_at(const std::vector<Vec3>& v, double u) {
  if (u <= 0) return v.front();
  for (std::size_t k = 1; k < v.size(); ++k) {
    const double l = norm(sub(v[k], v[k - 1]));
    if (u <= l && l > 0) return add(v[k - 1], scale(sub(v[k], v[k - 1]), u / l));
    u -= l;
  }
  return v.back();
}

/// Polyline cut to arclength [u0, u1] from its front; beyond either end it is extended
/// straight along the end tangent (over the last `tangent_len`).
std::vector<Vec3> trim(const std::vector<Vec3>& v, double u0, double u1, double tangent_len) {
  const double L = Polyline{v}.length();
  std::vector<Vec3> out;
  if (u0 < 0) {
    const Vec3 t = unit(sub(v.front(), point_at(v, std::min(tangent_len, L))));
    out.push_back(add(v.front(), scale(t, -u0)));
  }
  out.push_back(point_at(v, std::max(u0, 0.0)));
  double s = 0;
  for (std::size_t k = 1; k < v.size(); ++k) {
    s += norm(sub(v[k], v[k - 1]));
    if (s > u0 && s < u1) out.push_back(v[k]);
  }
  out.push_back(point_at(v, std::min(u1, L)));
  if (u1 > L) {
    const Vec3 t = unit(sub(v.back(), point_at(v, std::max(L - tangent_len, 0.0))));
    out.push_back(add(v.back(), scale(t, u1 - L)));
  }
  // Drop coincident vertices (zero-length segments from the clamps).
  std::vector<Vec3> clean{out.front()};
  for (std::size_t k = 1; k < out.size(); ++k)
    if (norm(sub(out[k], clean.back())) > 1e-12 * (1 + L)) clean.push_back(out[k]);
  if (clean.size() == 1) clean.push_back(out.back());
  return clean;
}

/// Nearest point of a set of polylines: (branch, arclength from its front, distance).
struct Nearest {
  Index branch = -1;
  double s = 0, dist = std::numeric_limits<double>::infinity();
};

Nearest nearest_on(const std::vector<std::vector<Vec3>>& lines, const Vec3& p) {
  Nearest best;
  for (std::size_t b = 0; b < lines.size(); ++b) {
    double s0 = 0;
    const auto& v = lines[b];
    for (std::size_t k = 1; k < v.size(); ++k) {
      const Vec3 e = sub(v[k], v[k - 1]);
      const double l2 = dot(e, e);
      const double t = l2 > 0 ? std::clamp(dot(sub(p, v[k - 1]), e) / l2, 0.0, 1.0) : 0.0;
      const double dd = norm(sub(p, add(v[k - 1], scale(e, t))));
      if (dd < best.dist) best = {static_cast<Index>(b), s0 + t * std::sqrt(l2), dd};
      s0 += std::sqrt(l2);
    }
  }
  return best;
}

CrackPath extract_component_2d(const BondCloud& cloud, const std::vector<Index>& members,
                               const HashGrid& grid, std::vector<char>& in_comp, double d,
                               double delta, double h, double R, double spur, bool correct) {
  CrackPath path;
  for (Index k : members) in_comp[k] = 1, path.weight += cloud.weight[k];
  path.bonds = static_cast<Index>(members.size());

  // Per-cell weighted centroids on the thinning grid.
  std::map<std::array<std::int64_t, 2>, std::pair<double, Vec3>> cells;
  for (Index k : members) {
    const Vec3 p = cloud_point(cloud, k);
    const std::array<std::int64_t, 2> c{static_cast<std::int64_t>(std::floor(p[0] / h)),
                                        static_cast<std::int64_t>(std::floor(p[1] / h))};
    auto& [w, s] = cells[c];
    w += cloud.weight[k];
    s = add(s, scale(p, cloud.weight[k]));
  }
  std::vector<Vec3> nodes;
  nodes.reserve(cells.size());
  for (const auto& [c, ws] : cells)
    nodes.push_back(project_to_band(cloud, grid, in_comp, scale(ws.second, 1.0 / ws.first), R));

  Tree tree = spanning_tree(nodes, 2.0 * d);
  prune_spurs(tree, spur);
  std::vector<std::vector<Vec3>> lines;
  std::vector<std::array<bool, 2>> leaf;  // front / back end is a free end
  for (const auto& b : branches_of(tree)) {
    std::vector<Vec3> v;
    for (Index n : b) v.push_back(tree.node[n]);
    smooth(v);
    lines.push_back(std::move(v));
    leaf.push_back({tree.degree(b.front()) == 1, tree.degree(b.back()) == 1});
  }
  for (Index v = 0; v < static_cast<Index>(tree.node.size()); ++v)
    if (tree.alive[v] && tree.degree(v) >= 3) path.junctions.push_back(tree.node[v]);
  if (lines.empty()) {  // a single cell: a point-like crack
    if (!nodes.empty()) lines.push_back({nodes.front(), nodes.front()});
    leaf.push_back({true, true});
  }

  // Free ends by the mass balance of the band: with a uniform crossing density rho per
  // unit length up to the tip and a blur that is symmetric about each crossing point, the
  // weight found beyond a reference point at distance u_ref from the end equals rho
  // times the distance from the reference point to the true tip.
  if (correct) {
    std::vector<std::vector<Index>> near_branch(lines.size());
    std::vector<std::vector<double>> near_s(lines.size());
    for (Index k : members) {
      const auto nb = nearest_on(lines, cloud_point(cloud, k));
      if (nb.branch < 0 || nb.dist > 2.0 * delta) continue;
      near_branch[nb.branch].push_back(k);
      near_s[nb.branch].push_back(nb.s);
    }
    for (std::size_t b = 0; b < lines.size(); ++b) {
      const double L = Polyline{lines[b]}.length();
      double u_new[2] = {0.0, L};
      for (int end = 0; end < 2; ++end) {
        if (!leaf[b][end]) continue;
        // The reference point and the density window stay clear of the other end.
        const double other = leaf[b][1 - end] ? 0.5 * L : L - delta;
        const double u_ref = std::min(delta, other);
        const double win = std::min(delta, other - u_ref + delta);
        if (u_ref < 0.5 * d || win < d) continue;
        double mass_beyond = 0, mass_win = 0;
        for (std::size_t q = 0; q < near_branch[b].size(); ++q) {
          const double u = end == 0 ? near_s[b][q] : L - near_s[b][q];
          const double w = cloud.weight[near_branch[b][q]];
          if (u < u_ref) mass_beyond += w;
          if (u >= u_ref && u < u_ref + win) mass_win += w;
        }
        if (mass_win <= 0) continue;
        const double rho = mass_win / win;
        const double u_tip = u_ref - mass_beyond / rho;  // distance of the tip inward
        u_new[end] = end == 0 ? u_tip : L - u_tip;
      }
      if (u_new[1] - u_new[0] > 0.25 * d) lines[b] = trim(lines[b], u_new[0], u_new[1], delta);
    }
  }
  for (std::size_t b = 0; b < lines.size(); ++b) {
    if (leaf[b][0]) path.tips.push_back(lines[b].front());
    if (leaf[b][1]) path.tips.push_back(lines[b].back());
    Polyline pl{lines[b]};
    path.length += pl.length();
    path.branches.push_back(std::move(pl));
  }
  for (Index k : members) in_comp[k] = 0;
  return path;
}

// ---- 3D: height field over the best-fit plane --------------------------------------------

CrackSurface extract_component_3d(const BondCloud& cloud, const std::vector<Index>& members,
                                  double d, double R) {
  CrackSurface surf;
  surf.bonds = static_cast<Index>(members.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (Index k : members) {
    surf.weight += cloud.weight[k];
    mean += cloud.weight[k] * Eigen::Map<const Eigen::Vector3d>(&cloud.midpoint[3 * k]);
  }
  mean /= surf.weight;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (Index k : members) {
    const Eigen::Vector3d r = Eigen::Map<const Eigen::Vector3d>(&cloud.midpoint[3 * k]) - mean;
    cov += cloud.weight[k] * r * r.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d nrm = es.eigenvectors().col(0);
  // Deterministic orientation: the largest component of the normal positive.
  Eigen::Index imax;
  nrm.cwiseAbs().maxCoeff(&imax);
  if (nrm[imax] < 0) nrm = -nrm;
  Eigen::Vector3d e1 = es.eigenvectors().col(2), e2 = nrm.cross(e1);
  surf.normal = {nrm[0], nrm[1], nrm[2]};

  // Plane coordinates of every member.
  const std::size_t K = members.size();
  std::vector<Eigen::Vector3d> uvh(K);
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  HashGrid grid(R, 2);
  for (std::size_t q = 0; q < K; ++q) {
    const Eigen::Vector3d r =
        Eigen::Map<const Eigen::Vector3d>(&cloud.midpoint[3 * members[q]]) - mean;
    uvh[q] = {r.dot(e1), r.dot(e2), r.dot(nrm)};
    umin = std::min(umin, uvh[q][0]), umax = std::max(umax, uvh[q][0]);
    vmin = std::min(vmin, uvh[q][1]), vmax = std::max(vmax, uvh[q][1]);
    grid.insert({uvh[q][0], uvh[q][1], 0.0}, static_cast<Index>(q));
  }
  const double g = 0.5 * d;
  const Index nu = static_cast<Index>(std::ceil((umax - umin + 2 * R) / g)) + 1;
  const Index nv = static_cast<Index>(std::ceil((vmax - vmin + 2 * R) / g)) + 1;
  const double u0 = umin - R, v0 = vmin - R;
  const double sigma2 = 0.25 * R * R;
  std::vector<double> dens(static_cast<std::size_t>(nu * nv), 0.0);
  std::vector<Eigen::Vector3d> fit(static_cast<std::size_t>(nu * nv), Eigen::Vector3d::Zero());
#pragma omp parallel for schedule(dynamic, 16)
  for (Index node = 0; node < nu * nv; ++node) {
    const double u = u0 + g * static_cast<double>(node % nu);
    const double v = v0 + g * static_cast<double>(node / nu);
    double sw = 0;
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    grid.for_each_near({u, v, 0.0}, R, [&](Index q) {
      const double du = uvh[q][0] - u, dv = uvh[q][1] - v;
      const double r2 = du * du + dv * dv;
      if (r2 > R * R) return;
      const double w = cloud.weight[members[q]] * std::exp(-r2 / sigma2);
      const Eigen::Vector3d phi(1.0, du, dv);
      sw += w;
      A += w * phi * phi.transpose();
      b += w * uvh[q][2] * phi;
    });
    if (sw <= 0) continue;
    Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    Eigen::Vector3d c = ldlt.solve(b);
    if (ldlt.info() != Eigen::Success || !c.allFinite() ||
        A.determinant() <= 1e-12 * sw * sw * sw * std::pow(d, 4)) {
      c = {b[0] / sw, 0.0, 0.0};
    }
    fit[node] = c;
    // Density per unit surface area (the projection shrinks inclined area elements).
    dens[node] = sw / std::sqrt(1.0 + c[1] * c[1] + c[2] * c[2]);
  }
  // Interior density: the median of the nodes above 3/4 of the 90th percentile.
  std::vector<double> pos;
  for (double x : dens)
    if (x > 0) pos.push_back(x);
  if (pos.empty()) return surf;
  std::sort(pos.begin(), pos.end());
  const double p90 = pos[static_cast<std::size_t>(0.9 * static_cast<double>(pos.size() - 1))];
  std::vector<double> top;
  for (double x : pos)
    if (x >= 0.75 * p90) top.push_back(x);
  const double level = 0.5 * top[top.size() / 2];
  auto f = [&](Index i, Index j) { return dens[static_cast<std::size_t>(j * nu + i)] - level; };

  // Marching squares: every cell's inside polygon (corners inside, edge crossings at the
  // linear zero of f), fan-triangulated; vertices shared through node / edge ids.
  std::map<std::int64_t, Index> vid;
  auto vertex_at = [&](std::int64_t key, double u, double v, Index inside_node) {
    auto [it, fresh] = vid.emplace(key, static_cast<Index>(surf.vertices.size()));
    if (fresh) {
      const Eigen::Vector3d& c = fit[static_cast<std::size_t>(inside_node)];
      const double un = u0 + g * static_cast<double>(inside_node % nu);
      const double vn = v0 + g * static_cast<double>(inside_node / nu);
      const double hh = c[0] + c[1] * (u - un) + c[2] * (v - vn);
      const Eigen::Vector3d x = mean + u * e1 + v * e2 + hh * nrm;
      surf.vertices.push_back({x[0], x[1], x[2]});
    }
    return it->second;
  };
  for (Index j = 0; j + 1 < nv; ++j)
    for (Index i = 0; i + 1 < nu; ++i) {
      const Index ci[4] = {i, i + 1, i + 1, i};
      const Index cj[4] = {j, j, j + 1, j + 1};
      double fv[4];
      bool any = false;
      for (int c = 0; c < 4; ++c) fv[c] = f(ci[c], cj[c]), any |= fv[c] >= 0;
      if (!any) continue;
      std::vector<Index> poly;
      std::vector<char> is_cross;
      for (int c = 0; c < 4; ++c) {
        const int c1 = (c + 1) % 4;
        const Index n0 = cj[c] * nu + ci[c], n1 = cj[c1] * nu + ci[c1];
        if (fv[c] >= 0) {
          if (std::abs(fit[n0][1]) > 1.5 || std::abs(fit[n0][2]) > 1.5) surf.height_field = false;
          poly.push_back(vertex_at(2 * n0, u0 + g * static_cast<double>(ci[c]),
                                   v0 + g * static_cast<double>(cj[c]), n0));
          is_cross.push_back(0);
        }
        if ((fv[c] >= 0) != (fv[c1] >= 0)) {
          const double t = fv[c] / (fv[c] - fv[c1]);
          const double u =
              u0 + g * (static_cast<double>(ci[c]) + t * static_cast<double>(ci[c1] - ci[c]));
          const double v =
              v0 + g * (static_cast<double>(cj[c]) + t * static_cast<double>(cj[c1] - cj[c]));
          // Edge id: 2 * (lower node) + (0 horizontal, 1 vertical); keys odd, corners even.
          const std::int64_t edge = 2 * std::min(n0, n1) + (std::abs(n1 - n0) == 1 ? 0 : 1);
          const std::int64_t ekey = 2 * edge + 1;
          poly.push_back(vertex_at(ekey, u, v, fv[c] >= 0 ? n0 : n1));
          is_cross.push_back(1);
        }
      }
      for (std::size_t a = 1; a + 1 < poly.size(); ++a)
        surf.triangles.push_back({poly[0], poly[a], poly[a + 1]});
      for (std::size_t a = 0; a < poly.size(); ++a) {
        const std::size_t b = (a + 1) % poly.size();
        if (is_cross[a] && is_cross[b])
          surf.front.push_back({surf.vertices[poly[a]], surf.vertices[poly[b]]});
      }
    }
  for (const auto& t : surf.triangles)
    surf.area += 0.5 * norm(cross(sub(surf.vertices[t[1]], surf.vertices[t[0]]),
                                  sub(surf.vertices[t[2]], surf.vertices[t[0]])));
  return surf;
}

std::string fmt(double x) {
  std::ostringstream os;
  os.precision(12);
  os << x;
  return os.str();
}

}  // namespace

double Polyline::length() const {
  double l = 0;
  for (std::size_t k = 1; k < vertices.size(); ++k) l += norm(sub(vertices[k], vertices[k - 1]));
  return l;
}

BondCloud bond_cloud(const discretization::Points& points, const discretization::Family& family,
                     const std::vector<std::uint8_t>& mask,
                     const discretization::FamilyOptions& options) {
  if (mask.size() != family.neighbors.size())
    throw InputError("", "bond mask: " + std::to_string(mask.size()) + " flags for " +
                             std::to_string(family.neighbors.size()) + " bonds");
  const int dim = points.dim;
  const auto resolved = discretization::resolved_options(points, options);
  BondCloud c;
  c.dim = dim;
  const bool have_reverse = family.reverse.size() == family.neighbors.size();
  for (Index i = 0; i < family.num_points(); ++i)
    for (Index b = family.begin(i); b < family.end(i); ++b) {
      const Index j = family.neighbors[b];
      if (j <= i) continue;
      const bool on = mask[b] != 0 || (have_reverse && mask[family.reverse[b]] != 0);
      if (!on) continue;
      double xi[3] = {0, 0, 0};
      discretization::bond_vector(points, resolved, i, j, xi);
      double r = 0;
      for (int a = 0; a < dim; ++a) r += xi[a] * xi[a];
      r = std::sqrt(r);
      if (r <= 0) continue;
      for (int a = 0; a < dim; ++a) {
        c.midpoint.push_back(points.x[i * dim + a] + 0.5 * xi[a]);
        c.direction.push_back(xi[a] / r);
      }
      c.length.push_back(r);
      c.weight.push_back(points.spacing * points.spacing / (r * r));
    }
  return c;
}

std::vector<CrackPath> extract_paths(const BondCloud& cloud, double spacing, double horizon,
                                     const ExtractOptions& options) {
  if (cloud.dim != 2) throw InputError("", "extract_paths: 2D clouds only");
  if (!(spacing > 0) || !(horizon > 0)) throw InputError("", "extract_paths: spacing, horizon");
  const double d = spacing, delta = horizon;
  const double h = options.cell > 0 ? options.cell : 0.5 * d;
  const double R = options.fit_radius > 0 ? options.fit_radius : std::max(delta, 2.0 * d);
  const double spur = options.spur_length > 0 ? options.spur_length : delta;
  const double min_w = options.min_weight > 0 ? options.min_weight : 3.0;
  HashGrid grid(R, 2);
  for (Index k = 0; k < cloud.size(); ++k) grid.insert(cloud_point(cloud, k), k);
  std::vector<char> in_comp(static_cast<std::size_t>(cloud.size()), 0);
  std::vector<CrackPath> out;
  for (const auto& comp : components(cloud, d)) {
    double w = 0;
    for (Index k : comp) w += cloud.weight[k];
    if (w < min_w) continue;
    out.push_back(extract_component_2d(cloud, comp, grid, in_comp, d, delta, h, R, spur,
                                       options.correct_tips));
  }
  return out;
}

std::vector<CrackSurface> extract_surfaces(const BondCloud& cloud, double spacing, double horizon,
                                           const ExtractOptions& options) {
  if (cloud.dim != 3) throw InputError("", "extract_surfaces: 3D clouds only");
  if (!(spacing > 0) || !(horizon > 0)) throw InputError("", "extract_surfaces: spacing, horizon");
  const double R = options.fit_radius > 0 ? options.fit_radius : std::max(horizon, 2.0 * spacing);
  const double min_w = options.min_weight > 0 ? options.min_weight : 3.0;
  std::vector<CrackSurface> out;
  for (const auto& comp : components(cloud, spacing)) {
    double w = 0;
    for (Index k : comp) w += cloud.weight[k];
    if (w < min_w || comp.size() < 4) continue;
    out.push_back(extract_component_3d(cloud, comp, spacing, R));
  }
  return out;
}

std::vector<Polyline> growth_lines(const StepCracks& cracks, bool with_precut) {
  std::vector<Polyline> out;
  for (const auto& p : cracks.paths)
    for (const auto& b : p.branches) out.push_back(b);
  if (with_precut)
    for (const auto& p : cracks.precut)
      if (p.path.vertices.size() >= 2) out.push_back(p.path);
  return out;
}

double signed_angle(const Vec3& a, const Vec3& b) {
  return std::atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]);
}

double StepCracks::growth_size() const {
  double s = 0;
  for (const auto& p : paths) s += p.length;
  for (const auto& f : surfaces) s += f.area;
  return s;
}

StepCracks analyse_step(const io::Model& model, const std::vector<std::uint8_t>& broken, Index step,
                        double time, const ExtractOptions& options) {
  const auto& fam = model.family;
  if (broken.size() != fam.neighbors.size())
    throw InputError("", "step " + std::to_string(step) + ": broken has " +
                             std::to_string(broken.size()) + " flags for " +
                             std::to_string(fam.neighbors.size()) + " bonds");
  StepCracks sc;
  sc.step = step;
  sc.time = time;
  sc.dim = model.points.dim;
  const double d = model.points.spacing, delta = model.horizon;
  std::vector<std::uint8_t> growth(broken.size(), 0);
  for (Index i = 0; i < fam.num_points(); ++i)
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const bool pre = !fam.precut.empty() && fam.precut[b];
      growth[b] = broken[b] && !pre ? 1 : 0;
      if (fam.neighbors[b] > i) {
        sc.broken_bonds += (broken[b] || pre) ? 1 : 0;
        sc.precut_bonds += pre ? 1 : 0;
      }
    }
  discretization::FamilyOptions fo;
  fo.horizon_ratio = delta / d;
  fo.periodic = model.periodic;
  fo.period = model.period;
  const BondCloud cloud = bond_cloud(model.points, fam, growth, fo);
  for (const auto& c : model.cracks) {
    PrecutCrack pc;
    pc.name = c.name;
    if (c.dim == 2) {
      pc.path.vertices = c.vertices;
      pc.size = pc.path.length();
    } else {
      for (const auto& t : c.triangles)
        pc.size += 0.5 * norm(cross(sub(c.vertices[t[1]], c.vertices[t[0]]),
                                    sub(c.vertices[t[2]], c.vertices[t[0]])));
    }
    sc.precut.push_back(std::move(pc));
  }
  if (sc.dim == 3) {
    sc.surfaces = extract_surfaces(cloud, d, delta, options);
    return sc;
  }
  sc.paths = extract_paths(cloud, d, delta, options);
  // Growth starting at a pre-cut tip: the branch end nearest to a pre-crack end within
  // 1.5 delta (the growth band near the tip is thinned by the pre-cut bonds themselves).
  // Pairs are taken nearest first, each pre-crack end and each branch at most once: a
  // pre-crack shorter than 1.5 delta has both its ends near the growth, and only the end
  // the growth starts from (the nearer) is its kink.
  struct Candidate {
    double dist;
    std::size_t precut;
    int end;
    std::size_t path, branch;
    int branch_end;
  };
  std::vector<Candidate> cand;
  for (std::size_t c = 0; c < sc.precut.size(); ++c) {
    const auto& v = sc.precut[c].path.vertices;
    if (v.size() < 2) continue;
    for (int end = 0; end < 2; ++end) {
      const Vec3 tip = end == 0 ? v.front() : v.back();
      for (std::size_t q = 0; q < sc.paths.size(); ++q)
        for (std::size_t b = 0; b < sc.paths[q].branches.size(); ++b) {
          const auto& bv = sc.paths[q].branches[b].vertices;
          for (int e = 0; e < 2; ++e) {
            const double dist = norm(sub(e == 0 ? bv.front() : bv.back(), tip));
            if (dist < 1.5 * delta) cand.push_back({dist, c, end, q, b, e});
          }
        }
    }
  }
  std::stable_sort(cand.begin(), cand.end(),
                   [](const Candidate& a, const Candidate& b) { return a.dist < b.dist; });
  std::vector<std::array<bool, 2>> end_used(sc.precut.size(), {false, false});
  std::vector<std::vector<bool>> branch_used(sc.paths.size());
  for (std::size_t q = 0; q < sc.paths.size(); ++q)
    branch_used[q].assign(sc.paths[q].branches.size(), false);
  for (const Candidate& k : cand) {
    if (end_used[k.precut][k.end] || branch_used[k.path][k.branch]) continue;
    end_used[k.precut][k.end] = true;
    branch_used[k.path][k.branch] = true;
    const auto& pc = sc.precut[k.precut];
    const auto& v = pc.path.vertices;
    const Vec3 tip = k.end == 0 ? v.front() : v.back();
    const Vec3 dir = unit(k.end == 0 ? sub(v[0], v[1]) : sub(v.back(), v[v.size() - 2]));
    CrackPath* bp = &sc.paths[k.path];
    const Index bb = static_cast<Index>(k.branch);
    auto& bv = bp->branches[bb].vertices;
    if (k.branch_end == 1) std::reverse(bv.begin(), bv.end());  // branches run from the tip
    const double L = bp->branches[bb].length();
    // Initial direction: the chord over arclength [delta, 4 delta] (the first delta of
    // the growth band is thinned on one side by the pre-cut bonds and bends there).
    const Vec3 bdir =
        unit(sub(point_at(bv, std::min(4.0 * delta, L)), point_at(bv, std::min(delta, 0.25 * L))));
    bp->kinks.push_back({pc.name, tip, bb, signed_angle(dir, bdir)});
    auto& tips = bp->tips;
    tips.erase(std::remove_if(tips.begin(), tips.end(),
                              [&](const Vec3& t) { return norm(sub(t, bv.front())) < 1e-12 * d; }),
               tips.end());
  }
  return sc;
}

nlohmann::json to_json(const StepCracks& sc, bool with_geometry) {
  using nlohmann::json;
  auto pt = [&](const Vec3& p) {
    json a = json::array();
    for (int c = 0; c < sc.dim; ++c) a.push_back(p[c]);
    return a;
  };
  json j;
  j["step"] = sc.step;
  j["time"] = sc.time;
  j["dimension"] = sc.dim;
  j["broken_bonds"] = sc.broken_bonds;
  j["precut_bonds"] = sc.precut_bonds;
  j["precut"] = json::array();
  for (const auto& p : sc.precut) {
    json q{{"name", p.name}, {sc.dim == 2 ? "length" : "area", p.size}};
    if (sc.dim == 2 && with_geometry) {
      q["vertices"] = json::array();
      for (const auto& v : p.path.vertices) q["vertices"].push_back(pt(v));
    }
    j["precut"].push_back(q);
  }
  j["cracks"] = json::array();
  for (const auto& p : sc.paths) {
    json c{{"length", p.length}, {"bonds", p.bonds}, {"weight", p.weight}};
    c["tips"] = json::array();
    for (const auto& t : p.tips) c["tips"].push_back(pt(t));
    c["junctions"] = json::array();
    for (const auto& t : p.junctions) c["junctions"].push_back(pt(t));
    c["kinks"] = json::array();
    for (const auto& k : p.kinks)
      c["kinks"].push_back({{"precut", k.precut},
                            {"precut_tip", pt(k.precut_tip)},
                            {"branch", k.branch},
                            {"angle_rad", k.angle},
                            {"angle_deg", k.angle * 180.0 / kPi}});
    c["branches"] = json::array();
    for (const auto& b : p.branches) {
      json bj{{"length", b.length()}};
      if (with_geometry) {
        bj["vertices"] = json::array();
        for (const auto& v : b.vertices) bj["vertices"].push_back(pt(v));
      }
      c["branches"].push_back(bj);
    }
    j["cracks"].push_back(c);
  }
  for (const auto& s : sc.surfaces) {
    json c{{"area", s.area},
           {"bonds", s.bonds},
           {"weight", s.weight},
           {"normal", {s.normal[0], s.normal[1], s.normal[2]}},
           {"height_field", s.height_field}};
    double front = 0;
    for (const auto& e : s.front) front += norm(sub(e[1], e[0]));
    c["front_length"] = front;
    if (with_geometry) {
      c["vertices"] = json::array();
      for (const auto& v : s.vertices) c["vertices"].push_back(pt(v));
      c["triangles"] = s.triangles;
    }
    j["cracks"].push_back(c);
  }
  return j;
}

std::string to_csv(const StepCracks& sc) {
  std::ostringstream os;
  if (sc.dim == 2) {
    os << "crack,branch,vertex,x,y,arclength\n";
    for (std::size_t c = 0; c < sc.paths.size(); ++c)
      for (std::size_t b = 0; b < sc.paths[c].branches.size(); ++b) {
        const auto& v = sc.paths[c].branches[b].vertices;
        double s = 0;
        for (std::size_t k = 0; k < v.size(); ++k) {
          if (k > 0) s += norm(sub(v[k], v[k - 1]));
          os << c << "," << b << "," << k << "," << fmt(v[k][0]) << "," << fmt(v[k][1]) << ","
             << fmt(s) << "\n";
        }
      }
  } else {
    os << "crack,area,bonds,normal_x,normal_y,normal_z,height_field\n";
    for (std::size_t c = 0; c < sc.surfaces.size(); ++c) {
      const auto& s = sc.surfaces[c];
      os << c << "," << fmt(s.area) << "," << s.bonds << "," << fmt(s.normal[0]) << ","
         << fmt(s.normal[1]) << "," << fmt(s.normal[2]) << "," << (s.height_field ? 1 : 0) << "\n";
    }
  }
  return os.str();
}

}  // namespace ppm::post
