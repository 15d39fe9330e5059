#include "parallel/partition.hpp"

#include <algorithm>
#include <numeric>

#include "core/error.hpp"

namespace ppm::parallel {

namespace {

/// Assigns parts [first_part, first_part + parts) to the points in ids (recursively).
void bisect(const discretization::Points& pts, std::vector<Index>& ids, std::size_t begin,
            std::size_t end, int first_part, int parts, std::vector<int>& owner) {
  if (parts <= 1 || end - begin <= 1) {
    for (std::size_t k = begin; k < end; ++k) owner[ids[k]] = first_part;
    return;
  }
  const int dim = pts.dim;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (int c = 0; c < dim; ++c) {
    lo[c] = hi[c] = pts.x[ids[begin] * dim + c];
  }
  for (std::size_t k = begin; k < end; ++k)
    for (int c = 0; c < dim; ++c) {
      lo[c] = std::min(lo[c], pts.x[ids[k] * dim + c]);
      hi[c] = std::max(hi[c], pts.x[ids[k] * dim + c]);
    }
  int axis = 0;
  for (int c = 1; c < dim; ++c)
    if (hi[c] - lo[c] > hi[axis] - lo[axis]) axis = c;
  std::sort(ids.begin() + static_cast<std::ptrdiff_t>(begin),
            ids.begin() + static_cast<std::ptrdiff_t>(end), [&](Index a, Index b) {
              const double xa = pts.x[a * dim + axis], xb = pts.x[b * dim + axis];
              return xa != xb ? xa < xb : a < b;
            });
  const int left_parts = parts / 2;
  const std::size_t n = end - begin;
  const std::size_t split =
      begin + static_cast<std::size_t>((static_cast<long double>(n) * left_parts) / parts);
  bisect(pts, ids, begin, split, first_part, left_parts, owner);
  bisect(pts, ids, split, end, first_part + left_parts, parts - left_parts, owner);
}

}  // namespace

Partition partition_rcb(const discretization::Points& points, int parts) {
  if (parts < 1) throw Error("partition_rcb: parts must be >= 1");
  Partition p;
  p.parts = parts;
  p.owner.assign(points.size(), 0);
  std::vector<Index> ids(points.size());
  std::iota(ids.begin(), ids.end(), Index{0});
  bisect(points, ids, 0, ids.size(), 0, parts, p.owner);
  return p;
}

LocalModel build_local_model(const discretization::Points& points,
                             const discretization::Family& family, const Partition& partition,
                             int rank, int ghost_hops) {
  const Index n = points.size();
  LocalModel lm;
  std::vector<std::uint8_t> in(n, 0);
  std::vector<Index> front;
  for (Index g = 0; g < n; ++g)
    if (partition.owner[g] == rank) {
      in[g] = 1;
      front.push_back(g);
    }
  for (int hop = 0; hop < ghost_hops; ++hop) {
    std::vector<Index> next;
    for (Index g : front)
      for (Index b = family.begin(g); b < family.end(g); ++b) {
        const Index j = family.neighbors[b];
        if (!in[j]) {
          in[j] = 1;
          next.push_back(j);
        }
      }
    front.swap(next);
  }
  lm.local_of_global.assign(n, -1);
  for (Index g = 0; g < n; ++g)
    if (in[g]) {
      lm.local_of_global[g] = static_cast<Index>(lm.global_point.size());
      lm.global_point.push_back(g);
    }
  const Index nl = lm.num_local();
  const int dim = points.dim;
  auto& lp = lm.points;
  lp.dim = dim;
  lp.spacing = points.spacing;
  lp.origin = points.origin;
  lp.x.resize(nl * dim);
  lp.lattice.resize(points.lattice.empty() ? 0 : nl * dim);
  lp.volume.resize(nl);
  lp.region.resize(nl);
  lm.owned.assign(nl, 0);
  for (Index l = 0; l < nl; ++l) {
    const Index g = lm.global_point[l];
    for (int c = 0; c < dim; ++c) {
      lp.x[l * dim + c] = points.x[g * dim + c];
      if (!points.lattice.empty()) lp.lattice[l * dim + c] = points.lattice[g * dim + c];
    }
    lp.volume[l] = points.volume[g];
    lp.region[l] = points.region[g];
    if (partition.owner[g] == rank) {
      lm.owned[l] = 1;
      lm.owned_points.push_back(l);
    }
  }
  auto& f = lm.family;
  f.offsets.assign(nl + 1, 0);
  for (Index l = 0; l < nl; ++l) {
    const Index g = lm.global_point[l];
    for (Index b = family.begin(g); b < family.end(g); ++b) {
      const Index j = lm.local_of_global[family.neighbors[b]];
      if (j < 0) continue;
      f.neighbors.push_back(j);
      f.precut.push_back(family.precut[b]);
      lm.global_bond.push_back(b);
    }
    f.offsets[l + 1] = static_cast<Index>(f.neighbors.size());
  }
  // Reverse bonds by binary search in the (sorted) local rows.
  f.reverse.assign(f.neighbors.size(), -1);
  for (Index i = 0; i < nl; ++i)
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      const Index j = f.neighbors[b];
      const auto first = f.neighbors.begin() + f.begin(j), last = f.neighbors.begin() + f.end(j);
      const auto it = std::lower_bound(first, last, i);
      if (it == last || *it != i) throw Error("build_local_model: family is not symmetric");
      f.reverse[b] = static_cast<Index>(it - f.neighbors.begin());
    }
  return lm;
}

Numbering make_numbering(const Partition& partition) {
  const Index n = static_cast<Index>(partition.owner.size());
  Numbering num;
  num.first.assign(partition.parts + 1, 0);
  for (Index g = 0; g < n; ++g) ++num.first[partition.owner[g] + 1];
  for (int r = 0; r < partition.parts; ++r) num.first[r + 1] += num.first[r];
  std::vector<Index> next(num.first.begin(), num.first.end() - 1);
  num.petsc_of_global.assign(n, 0);
  num.global_of_petsc.assign(n, 0);
  for (Index g = 0; g < n; ++g) {
    const Index p = next[partition.owner[g]]++;
    num.petsc_of_global[g] = p;
    num.global_of_petsc[p] = g;
  }
  return num;
}

}  // namespace ppm::parallel
