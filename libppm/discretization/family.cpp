// Families by integer lattice offsets (design §6.1): a point j is in the family of i
// when o = k_j - k_i (minimum image on periodic axes) satisfies sum(o^2) <= m^2(1+1e-12).
#include "discretization/family.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <unordered_map>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

#include "core/error.hpp"

namespace ppm::discretization {

namespace {

constexpr double kHorizonSlack = 1e-12;

/// Resizes a vector that is about to be filled in bulk. On Linux the fresh buffer is
/// first advised for transparent huge pages: the CSR arrays of a large model run to
/// hundreds of MB, and first-touch faults on 4 KiB pages then cost more than building
/// the families (measured 0.6 s per 450 MB on a virtual machine). Purely a hint.
template <class T>
void bulk_assign(std::vector<T>& v, std::size_t n, const T& value) {
  v.clear();
  v.reserve(n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const std::size_t bytes = n * sizeof(T);
  if (bytes >= (std::size_t{4} << 20)) {
    const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
    const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t aligned = (begin + page - 1) & ~(page - 1);
    const std::uintptr_t end = begin + bytes;
    if (end > aligned) madvise(reinterpret_cast<void*>(aligned), end - aligned, MADV_HUGEPAGE);
  }
#endif
  v.assign(n, value);
}

/// Lattice index -> point index lookup over the lattice bounding box. Dense when the box
/// holds at most a few cells per point (one Index per cell), hashed otherwise.
class LatticeLookup {
 public:
  LatticeLookup(const Points& points, const std::array<std::int64_t, 3>& lo,
                const std::array<std::int64_t, 3>& extent)
      : dim_(points.dim), lo_(lo), extent_(extent) {
    const Index n = points.size();
    // Cell count of the box: both lookups key cells by their linear index in the box,
    // which must fit in 64 bits.
    long double cells = 1.0L;
    for (int a = 0; a < dim_; ++a) cells *= static_cast<long double>(extent_[a]);
    if (cells > static_cast<long double>(std::numeric_limits<std::int64_t>::max() / 4)) {
      throw InputError("", "lattice bounding box too large for family construction");
    }
    const auto num_cells = static_cast<std::int64_t>(cells);
    stride_ = {1, extent_[0], dim_ == 3 ? extent_[0] * extent_[1] : 0};
    // Dense grid: 8 bytes per cell; accepted while it costs at most ~8 cells per point
    // (or 64 MiB, whichever is larger), which covers any lattice-filled solid.
    dense_ = num_cells <= std::max<std::int64_t>(8 * n, std::int64_t{1} << 23);
    if (dense_) {
      bulk_assign<Index>(grid_, static_cast<std::size_t>(num_cells), -1);
    } else {
      map_.reserve(static_cast<std::size_t>(n) * 2);
    }
    for (Index i = 0; i < n; ++i) {
      const std::int64_t key = linear(points.lattice.data() + i * dim_);
      Index& slot = dense_ ? grid_[static_cast<std::size_t>(key)] : map_[key];
      if (dense_ ? slot >= 0 : slot != 0) {
        throw InputError("", "two points share lattice site (point " +
                                 std::to_string(dense_ ? slot : slot - 1) + " and point " +
                                 std::to_string(i) + ")");
      }
      // The hash stores i + 1 so that a default-constructed 0 means "empty".
      slot = dense_ ? i : i + 1;
    }
  }

  /// Point at lattice index k (already wrapped into the box), or -1.
  Index find(const std::int64_t* k) const {
    const std::int64_t key = linear(k);
    if (dense_) return grid_[static_cast<std::size_t>(key)];
    const auto it = map_.find(key);
    return it == map_.end() ? -1 : it->second - 1;
  }

 private:
  std::int64_t linear(const std::int64_t* k) const {
    std::int64_t key = 0;
    for (int a = 0; a < dim_; ++a) key += (k[a] - lo_[a]) * stride_[a];
    return key;
  }

  int dim_;
  std::array<std::int64_t, 3> lo_;
  std::array<std::int64_t, 3> extent_;
  std::array<std::int64_t, 3> stride_{};
  bool dense_ = true;
  std::vector<Index> grid_;
  std::unordered_map<std::int64_t, Index> map_;
};

void check_points(const Points& points) {
  if (!valid_dimension(points.dim)) {
    throw InputError("", "points: dimension must be 2 or 3, got " + std::to_string(points.dim));
  }
  const auto n = static_cast<std::size_t>(points.size());
  if (points.lattice.size() != n * static_cast<std::size_t>(points.dim)) {
    throw InputError("", "points: lattice index array does not match the number of points");
  }
}

struct LatticeBox {
  std::array<std::int64_t, 3> lo{0, 0, 0};
  std::array<std::int64_t, 3> extent{1, 1, 1};
};

LatticeBox lattice_box(const Points& points) {
  LatticeBox box;
  const Index n = points.size();
  if (n == 0) return box;
  const int dim = points.dim;
  std::array<std::int64_t, 3> hi{0, 0, 0};
  for (int a = 0; a < dim; ++a) box.lo[a] = hi[a] = points.lattice[a];
  for (Index i = 1; i < n; ++i) {
    for (int a = 0; a < dim; ++a) {
      const std::int64_t k = points.lattice[i * dim + a];
      box.lo[a] = std::min(box.lo[a], k);
      hi[a] = std::max(hi[a], k);
    }
  }
  for (int a = 0; a < dim; ++a) box.extent[a] = hi[a] - box.lo[a] + 1;
  return box;
}

/// Period per axis (0 on non-periodic axes), validated against the lattice extent and
/// the stencil reach: a period must hold the extent and exceed 2*floor(m), so that every
/// stencil offset maps to a distinct point other than the point itself.
std::array<std::int64_t, 3> resolve_periods(const FamilyOptions& options, const LatticeBox& box,
                                            int dim, std::int64_t reach) {
  std::array<std::int64_t, 3> period{0, 0, 0};
  for (int a = 0; a < dim; ++a) {
    if (!options.periodic[a]) continue;
    period[a] = options.period[a] > 0 ? options.period[a] : box.extent[a];
    if (period[a] < box.extent[a]) {
      throw InputError("", "periodic axis " + std::to_string(a) + ": period " +
                               std::to_string(period[a]) + " is smaller than the lattice extent " +
                               std::to_string(box.extent[a]));
    }
    if (period[a] < 2 * reach + 1) {
      throw InputError("", "periodic axis " + std::to_string(a) + ": period " +
                               std::to_string(period[a]) + " must be at least 2*floor(m)+1 = " +
                               std::to_string(2 * reach + 1) + " lattice spacings");
    }
  }
  return period;
}

std::int64_t floor_mod(std::int64_t a, std::int64_t p) {
  const std::int64_t r = a % p;
  return r < 0 ? r + p : r;
}

}  // namespace

std::vector<std::array<std::int64_t, 3>> family_stencil(int dim, double horizon_ratio) {
  if (!valid_dimension(dim)) {
    throw InputError("", "family stencil: dimension must be 2 or 3, got " + std::to_string(dim));
  }
  if (!(horizon_ratio > 0.0) || !std::isfinite(horizon_ratio)) {
    throw InputError(
        "", "family stencil: horizon ratio must be positive, got " + std::to_string(horizon_ratio));
  }
  const double bound = horizon_ratio * horizon_ratio * (1.0 + kHorizonSlack);
  const auto reach = static_cast<std::int64_t>(std::floor(std::sqrt(bound)));
  const std::int64_t reach_z = dim == 3 ? reach : 0;
  std::vector<std::array<std::int64_t, 3>> stencil;
  for (std::int64_t a = -reach; a <= reach; ++a) {
    for (std::int64_t b = -reach; b <= reach; ++b) {
      for (std::int64_t c = -reach_z; c <= reach_z; ++c) {
        if (a == 0 && b == 0 && c == 0) continue;
        // Integer squared length compared in double: exact for any realistic m.
        if (static_cast<double>(a * a + b * b + c * c) <= bound) stencil.push_back({a, b, c});
      }
    }
  }
  return stencil;
}

Family build_families(const Points& points, const FamilyOptions& options) {
  check_points(points);
  const int dim = points.dim;
  const Index n = points.size();
  // Stencil ordered with the last axis slowest: fill_lattice numbers points with x
  // fastest, so rows come out already sorted and the per-row sort is a linear check.
  auto stencil = family_stencil(dim, options.horizon_ratio);
  std::sort(stencil.begin(), stencil.end(), [](const auto& p, const auto& q) {
    return std::tie(p[2], p[1], p[0]) < std::tie(q[2], q[1], q[0]);
  });
  const auto reach = static_cast<std::int64_t>(
      std::floor(std::sqrt(options.horizon_ratio * options.horizon_ratio * (1.0 + kHorizonSlack))));
  const LatticeBox box = lattice_box(points);
  const auto period = resolve_periods(options, box, dim, reach);
  const LatticeLookup lookup(points, box.lo, box.extent);
  const auto ns = static_cast<Index>(stencil.size());

  // Neighbour of point i through stencil entry s, or -1. Periodic axes wrap into
  // [lo, lo + period); a wrapped index beyond the extent is an empty site.
  auto neighbour = [&](Index i, Index s) -> Index {
    std::int64_t k[3];
    for (int a = 0; a < dim; ++a) {
      std::int64_t v = points.lattice[i * dim + a] + stencil[s][a] - box.lo[a];
      if (period[a] > 0) v = floor_mod(v, period[a]);
      if (v < 0 || v >= box.extent[a]) return -1;
      k[a] = v + box.lo[a];
    }
    return lookup.find(k);
  };

  Family family;
  bulk_assign<Index>(family.offsets, static_cast<std::size_t>(n) + 1, 0);
  // Pass 1: family sizes.
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < n; ++i) {
    Index count = 0;
    for (Index s = 0; s < ns; ++s) count += neighbour(i, s) >= 0 ? 1 : 0;
    family.offsets[i + 1] = count;
  }
  for (Index i = 0; i < n; ++i) family.offsets[i + 1] += family.offsets[i];
  const Index nnz = family.offsets[n];
  bulk_assign<Index>(family.neighbors, static_cast<std::size_t>(nnz), 0);
  bulk_assign<Index>(family.reverse, static_cast<std::size_t>(nnz), 0);
  bulk_assign<std::uint8_t>(family.precut, static_cast<std::size_t>(nnz), 0);

  // Pass 2: fill and sort each row (rows are independent, so the output does not depend
  // on the thread count).
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < n; ++i) {
    Index b = family.offsets[i];
    for (Index s = 0; s < ns; ++s) {
      const Index j = neighbour(i, s);
      if (j >= 0) family.neighbors[b++] = j;
    }
    const auto first = family.neighbors.begin() + family.offsets[i];
    const auto last = family.neighbors.begin() + family.offsets[i + 1];
    if (!std::is_sorted(first, last)) std::sort(first, last);
  }

  // Pass 3: reverse bond index. Rows are sorted, so the entries j -> i with i < j sit in
  // row j in ascending i: sweeping i upwards, the reverse of i -> j (j > i) is the next
  // unclaimed entry of row j. One sequential O(nnz) pass, no searching.
  // The stencil is symmetric (o in S <=> -o in S) and wrapping is an involution, so the
  // check only fails on a broken invariant.
  std::vector<Index> cursor(family.offsets.begin(), family.offsets.end() - 1);
  for (Index i = 0; i < n; ++i) {
    for (Index b = family.offsets[i]; b < family.offsets[i + 1]; ++b) {
      const Index j = family.neighbors[b];
      if (j < i) continue;
      const Index r = cursor[j]++;
      if (r >= family.offsets[j + 1] || family.neighbors[r] != i) {
        throw NumericalError("build_families: asymmetric family (internal error)");
      }
      family.reverse[b] = r;
      family.reverse[r] = b;
    }
  }
  return family;
}

std::array<std::int64_t, 3> lattice_periods(const Points& points, const FamilyOptions& options) {
  check_points(points);
  std::array<std::int64_t, 3> period{0, 0, 0};
  bool need_box = false;
  for (int a = 0; a < points.dim; ++a) {
    if (!options.periodic[a]) continue;
    if (options.period[a] > 0) {
      period[a] = options.period[a];
    } else {
      need_box = true;
    }
  }
  if (need_box) {
    const LatticeBox box = lattice_box(points);
    for (int a = 0; a < points.dim; ++a) {
      if (options.periodic[a] && options.period[a] <= 0) period[a] = box.extent[a];
    }
  }
  return period;
}

FamilyOptions resolved_options(const Points& points, const FamilyOptions& options) {
  FamilyOptions resolved = options;
  resolved.period = lattice_periods(points, options);
  return resolved;
}

void bond_vector(const Points& points, const FamilyOptions& options, Index i, Index j, double* xi) {
  const int dim = points.dim;
  bool need_period = false;
  for (int a = 0; a < dim; ++a) need_period |= options.periodic[a] && options.period[a] <= 0;
  const std::array<std::int64_t, 3> period =
      need_period ? lattice_periods(points, options) : options.period;
  for (int a = 0; a < dim; ++a) {
    if (options.periodic[a]) {
      // Minimum image of the lattice offset: exact integer arithmetic, then one product.
      const std::int64_t p = period[a];
      std::int64_t o = floor_mod(points.lattice[j * dim + a] - points.lattice[i * dim + a], p);
      if (2 * o > p) o -= p;
      xi[a] = points.spacing * static_cast<double>(o);
    } else {
      xi[a] = points.x[j * dim + a] - points.x[i * dim + a];
    }
  }
}

Family sub_family(const Points& points, const Family& family, const FamilyOptions& options,
                  double radius, std::vector<Index>& parent) {
  const int dim = points.dim;
  const Index n = family.num_points();
  const FamilyOptions fo = resolved_options(points, options);
  const double r2 = radius * radius * (1.0 + 1e-12);
  Family sub;
  sub.offsets.reserve(n + 1);
  sub.offsets.push_back(0);
  parent.clear();
  std::vector<Index> index(family.num_bonds(), -1);
  for (Index i = 0; i < n; ++i) {
    for (Index b = family.begin(i); b < family.end(i); ++b) {
      double xi[3] = {0.0, 0.0, 0.0};
      bond_vector(points, fo, i, family.neighbors[b], xi);
      double l2 = 0.0;
      for (int a = 0; a < dim; ++a) l2 += xi[a] * xi[a];
      if (l2 > r2) continue;
      index[b] = static_cast<Index>(parent.size());
      parent.push_back(b);
    }
    sub.offsets.push_back(static_cast<Index>(parent.size()));
  }
  const Index nb = static_cast<Index>(parent.size());
  sub.neighbors.resize(nb);
  sub.precut.resize(nb);
  sub.reverse.resize(nb);
  for (Index k = 0; k < nb; ++k) {
    const Index b = parent[k];
    sub.neighbors[k] = family.neighbors[b];
    sub.precut[k] = family.precut.empty() ? 0 : family.precut[b];
    sub.reverse[k] = family.reverse.empty() ? -1 : index[family.reverse[b]];
  }
  return sub;
}

std::vector<std::uint8_t> detached_points(const Family& family,
                                          std::span<const std::uint8_t> broken,
                                          std::span<const std::uint8_t> anchored) {
  const Index n = family.num_points();
  if (static_cast<Index>(broken.size()) != family.num_bonds() ||
      static_cast<Index>(anchored.size()) != n)
    throw InputError("", "detached_points: broken needs one flag per bond, anchored one per point");
  // Union-find with path halving; the root of a component is its smallest point index
  // (union by index keeps the result independent of the bond order).
  std::vector<Index> parent(n);
  for (Index i = 0; i < n; ++i) parent[i] = i;
  auto find = [&](Index i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];
      i = parent[i];
    }
    return i;
  };
  for (Index i = 0; i < n; ++i) {
    for (Index b = family.begin(i); b < family.end(i); ++b) {
      if (broken[b]) continue;
      Index ri = find(i), rj = find(family.neighbors[b]);
      if (ri == rj) continue;
      if (rj < ri) std::swap(ri, rj);
      parent[rj] = ri;
    }
  }
  std::vector<std::uint8_t> held(n, 0);  // per root: the component holds an anchored point
  std::vector<Index> size(n, 0);         // per root: points in the component
  bool any_anchor = false;
  for (Index i = 0; i < n; ++i) {
    const Index r = find(i);
    ++size[r];
    if (anchored[i]) held[r] = 1, any_anchor = true;
  }
  if (!any_anchor && n > 0) {
    Index best = 0;
    for (Index i = 1; i < n; ++i)
      if (size[i] > size[best]) best = i;
    held[best] = 1;
  }
  std::vector<std::uint8_t> out(n, 0);
  for (Index i = 0; i < n; ++i) out[i] = held[find(i)] ? 0 : 1;
  return out;
}

}  // namespace ppm::discretization
