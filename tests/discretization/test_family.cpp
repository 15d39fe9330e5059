// Families: stencil sizes, equality with a brute-force distance search, symmetry and
// the reverse index, periodic wrap and minimum-image bond vectors (design §6.1).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/error.hpp"
#include "discretization/domain.hpp"
#include "discretization/family.hpp"

namespace ppm::discretization {
namespace {

/// Points on the lattice x = origin + d*k from explicit lattice indices.
Points make_points(int dim, double d, const std::vector<std::array<std::int64_t, 3>>& ks,
                   Vec3 origin = {0.25, -0.5, 0.125}) {
  Points p;
  p.dim = dim;
  p.spacing = d;
  p.origin = origin;
  for (const auto& k : ks) {
    for (int a = 0; a < dim; ++a) {
      p.lattice.push_back(k[a]);
      p.x.push_back(origin[a] + d * static_cast<double>(k[a]));
    }
    p.volume.push_back(std::pow(d, dim));
    p.region.push_back(0);
  }
  return p;
}

/// Full box of nx*ny*nz lattice sites starting at index k0, x fastest.
std::vector<std::array<std::int64_t, 3>> box_sites(int dim, std::int64_t nx, std::int64_t ny,
                                                   std::int64_t nz,
                                                   std::array<std::int64_t, 3> k0 = {0, 0, 0}) {
  std::vector<std::array<std::int64_t, 3>> ks;
  if (dim == 2) nz = 1;
  for (std::int64_t z = 0; z < nz; ++z) {
    for (std::int64_t y = 0; y < ny; ++y) {
      for (std::int64_t x = 0; x < nx; ++x) {
        ks.push_back({k0[0] + x, k0[1] + y, dim == 3 ? k0[2] + z : 0});
      }
    }
  }
  return ks;
}

/// Deterministic pseudo-random subset (LCG), keeping about `keep` of the sites.
std::vector<std::array<std::int64_t, 3>> thin(const std::vector<std::array<std::int64_t, 3>>& ks,
                                              double keep, std::uint64_t seed) {
  std::vector<std::array<std::int64_t, 3>> out;
  std::uint64_t s = seed;
  for (const auto& k : ks) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    if (static_cast<double>(s >> 11) * 0x1.0p-53 < keep) out.push_back(k);
  }
  return out;
}

/// Brute-force families: |x_j - x_i| <= m d (1 + 1e-12), O(N^2), sorted rows.
std::vector<std::vector<Index>> brute_force(const Points& p, double m) {
  const Index n = p.size();
  const double r2 = m * m * p.spacing * p.spacing * (1.0 + 1e-12);
  std::vector<std::vector<Index>> rows(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) {
    for (Index j = 0; j < n; ++j) {
      if (i == j) continue;
      double s = 0.0;
      for (int a = 0; a < p.dim; ++a) {
        const double dx = p.coords(j)[a] - p.coords(i)[a];
        s += dx * dx;
      }
      if (s <= r2) rows[static_cast<std::size_t>(i)].push_back(j);
    }
  }
  return rows;
}

void expect_equal_to_brute_force(const Points& p, const Family& f, double m) {
  const auto rows = brute_force(p, m);
  ASSERT_EQ(f.num_points(), p.size());
  for (Index i = 0; i < p.size(); ++i) {
    const std::vector<Index> got(f.neighbors.begin() + f.begin(i), f.neighbors.begin() + f.end(i));
    ASSERT_EQ(got, rows[static_cast<std::size_t>(i)]) << "point " << i;
  }
}

void expect_symmetric_with_reverse(const Family& f, bool cut = false) {
  ASSERT_EQ(f.reverse.size(), f.neighbors.size());
  ASSERT_EQ(f.precut.size(), f.neighbors.size());
  for (Index i = 0; i < f.num_points(); ++i) {
    EXPECT_TRUE(std::is_sorted(f.neighbors.begin() + f.begin(i), f.neighbors.begin() + f.end(i)));
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      const Index j = f.neighbors[b];
      const Index r = f.reverse[b];
      ASSERT_GE(r, f.begin(j));
      ASSERT_LT(r, f.end(j));
      EXPECT_EQ(f.neighbors[r], i);
      EXPECT_EQ(f.reverse[r], b);
      if (!cut) EXPECT_EQ(f.precut[b], 0);
    }
  }
}

Index brute_stencil_count(int dim, double m) {
  Index count = 0;
  const int r = static_cast<int>(std::ceil(m)) + 1;
  const int rz = dim == 3 ? r : 0;
  for (int a = -r; a <= r; ++a) {
    for (int b = -r; b <= r; ++b) {
      for (int c = -rz; c <= rz; ++c) {
        const double s = a * a + b * b + c * c;
        if (s > 0 && std::sqrt(s) <= m * (1.0 + 1e-13)) ++count;
      }
    }
  }
  return count;
}

TEST(FamilyStencil, SizesMatchLatticePointCounts) {
  // Gauss circle / sphere problem counts minus the origin.
  EXPECT_EQ(family_stencil(2, 2.0).size(), 12u);
  EXPECT_EQ(family_stencil(2, 3.0).size(), 28u);
  EXPECT_EQ(family_stencil(2, 4.0).size(), 48u);
  EXPECT_EQ(family_stencil(3, 2.0).size(), 32u);
  EXPECT_EQ(family_stencil(3, 3.0).size(), 122u);
  for (const double m : {2.0, 2.5, 3.0, 3.05, 3.5, 4.0, 5.0}) {
    EXPECT_EQ(static_cast<Index>(family_stencil(2, m).size()), brute_stencil_count(2, m)) << m;
    EXPECT_EQ(static_cast<Index>(family_stencil(3, m).size()), brute_stencil_count(3, m)) << m;
  }
}

TEST(FamilyStencil, OnHorizonOffsetsIncludedSoM3EqualsM305) {
  EXPECT_EQ(family_stencil(2, 3.0), family_stencil(2, 3.05));
  EXPECT_EQ(family_stencil(3, 3.0), family_stencil(3, 3.05));
  // sqrt(10) = 3.1623 lies between 3.05 and 3.2: those offsets join at m = 3.2.
  EXPECT_EQ(family_stencil(2, 3.2).size(), 28u + 8u);
  const auto s = family_stencil(2, 3.0);
  EXPECT_TRUE(std::is_sorted(s.begin(), s.end()));
  EXPECT_NE(std::find(s.begin(), s.end(), std::array<std::int64_t, 3>{3, 0, 0}), s.end());
  EXPECT_NE(std::find(s.begin(), s.end(), std::array<std::int64_t, 3>{0, -3, 0}), s.end());
  for (const auto& o : s) EXPECT_EQ(o[2], 0);
  EXPECT_THROW(family_stencil(4, 3.0), InputError);
  EXPECT_THROW(family_stencil(2, -1.0), InputError);
}

TEST(BuildFamilies, InteriorPointsHoldTheFullStencil2D) {
  const Points p = make_points(2, 0.1, box_sites(2, 20, 15, 1));
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  const Family f = build_families(p, opt);
  Index interior = 0;
  for (Index i = 0; i < p.size(); ++i) {
    const auto* k = p.lattice.data() + 2 * i;
    if (k[0] >= 3 && k[0] <= 16 && k[1] >= 3 && k[1] <= 11) {
      EXPECT_EQ(f.end(i) - f.begin(i), 28);
      ++interior;
    } else {
      EXPECT_LT(f.end(i) - f.begin(i), 28);
    }
  }
  EXPECT_EQ(interior, 14 * 9);
  // A corner point keeps the offsets with both components >= 0: 3 + 3 + 3 + 1 = 10
  // (columns ox = 0, 1, 2, 3).
  EXPECT_EQ(f.end(0) - f.begin(0), 10);
  expect_symmetric_with_reverse(f);
}

TEST(BuildFamilies, M3AndM305GiveIdenticalFamilies) {
  const Points p = make_points(3, 0.5, box_sites(3, 9, 8, 7));
  FamilyOptions a, b;
  a.horizon_ratio = 3.0;
  b.horizon_ratio = 3.05;
  const Family fa = build_families(p, a);
  const Family fb = build_families(p, b);
  EXPECT_EQ(fa.offsets, fb.offsets);
  EXPECT_EQ(fa.neighbors, fb.neighbors);
  // The centre point (4, 4, 3) has a full 3D family of 122.
  const Index c = 4 + 9 * (4 + 8 * 3);
  EXPECT_EQ(fb.end(c) - fb.begin(c), brute_stencil_count(3, 3.05));
  EXPECT_EQ(fb.end(c) - fb.begin(c), 122);
}

TEST(BuildFamilies, EqualsBruteForce2DThinnedLattice) {
  const auto sites = thin(box_sites(2, 37, 23, 1, {-11, 5, 0}), 0.7, 12345);
  const Points p = make_points(2, 0.013, sites);
  for (const double m : {2.0, 3.0, 3.05, 4.5}) {
    FamilyOptions opt;
    opt.horizon_ratio = m;
    const Family f = build_families(p, opt);
    expect_equal_to_brute_force(p, f, m);
    expect_symmetric_with_reverse(f);
  }
}

TEST(BuildFamilies, EqualsBruteForce3DThinnedLattice) {
  const auto sites = thin(box_sites(3, 13, 11, 9, {3, -7, 2}), 0.6, 777);
  const Points p = make_points(3, 0.2, sites);
  for (const double m : {2.0, 3.05}) {
    FamilyOptions opt;
    opt.horizon_ratio = m;
    const Family f = build_families(p, opt);
    expect_equal_to_brute_force(p, f, m);
    expect_symmetric_with_reverse(f);
  }
}

TEST(BuildFamilies, EqualsBruteForceOnFilledDomainWithHole) {
  Domain dom;
  dom.shapes.push_back(SphereShape{{0.0, 0.0, 0.0}, 1.0});
  dom.holes.push_back(BoxShape{{-0.3, -0.2, 0}, {0.4, 0.1, 0}});
  const Points p = fill_lattice(dom, 2, 0.07, {0.01, -0.02, 0});
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  const Family f = build_families(p, opt);
  expect_equal_to_brute_force(p, f, 3.0);
  expect_symmetric_with_reverse(f);
}

TEST(BuildFamilies, SparseLatticeUsesHashAndMatchesBruteForce) {
  // Two clusters 10^7 lattice spacings apart: the bounding box is far too large for a
  // dense grid, so the hash lookup is exercised.
  auto sites = box_sites(2, 9, 7, 1, {0, 0, 0});
  const auto far = box_sites(2, 6, 8, 1, {10000000, -5000000, 0});
  sites.insert(sites.end(), far.begin(), far.end());
  // d = 0.5 and origin 0 keep the far coordinates exact for the brute-force distances.
  const Points p = make_points(2, 0.5, sites, {0, 0, 0});
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  const Family f = build_families(p, opt);
  expect_equal_to_brute_force(p, f, 3.0);
  expect_symmetric_with_reverse(f);
}

TEST(BuildFamilies, DuplicateLatticeSiteIsAnInputError) {
  const Points p = make_points(2, 1.0, {{0, 0, 0}, {1, 0, 0}, {0, 0, 0}});
  EXPECT_THROW(build_families(p, FamilyOptions{}), InputError);
}

TEST(BuildFamilies, PeriodicFamiliesAreFullEverywhere) {
  const Points p = make_points(2, 0.5, box_sites(2, 12, 10, 1));
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  opt.periodic = {true, true, false};
  const Family f = build_families(p, opt);
  const FamilyOptions resolved = resolved_options(p, opt);
  EXPECT_EQ(resolved.period[0], 12);
  EXPECT_EQ(resolved.period[1], 10);
  for (Index i = 0; i < p.size(); ++i) {
    ASSERT_EQ(f.end(i) - f.begin(i), 28) << i;
    // The bond vectors of a full family are exactly the stencil (times d).
    std::vector<std::array<std::int64_t, 3>> offs;
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      double xi[3];
      bond_vector(p, opt, i, f.neighbors[b], xi);
      offs.push_back({std::llround(xi[0] / 0.5), std::llround(xi[1] / 0.5), 0});
      EXPECT_NEAR(xi[0], 0.5 * static_cast<double>(offs.back()[0]), 1e-15);
    }
    std::sort(offs.begin(), offs.end());
    EXPECT_EQ(offs, family_stencil(2, 3.0));
  }
  expect_symmetric_with_reverse(f);
}

TEST(BuildFamilies, PeriodicOneAxis3D) {
  const Points p = make_points(3, 1.0, box_sites(3, 8, 9, 10));
  FamilyOptions opt;
  opt.horizon_ratio = 3.05;
  opt.periodic = {false, false, true};
  const Family f = build_families(p, opt);
  // Points with x, y at least 3 from the faces are full whatever their z.
  for (Index i = 0; i < p.size(); ++i) {
    const auto* k = p.lattice.data() + 3 * i;
    if (k[0] >= 3 && k[0] <= 4 && k[1] >= 3 && k[1] <= 5) {
      EXPECT_EQ(f.end(i) - f.begin(i), 122) << i;
    }
  }
  expect_symmetric_with_reverse(f);
}

TEST(BuildFamilies, ExplicitPeriodLargerThanExtentLeavesAGap) {
  // 12 points on a ring of 15 sites: the 3 empty sites shorten the families at the ends.
  const Points p = make_points(2, 1.0, box_sites(2, 12, 1, 1));
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  opt.periodic = {true, false, false};
  opt.period = {15, 0, 0};
  const Family f = build_families(p, opt);
  // In 1D rows the stencil reduces to offsets -3..3 on the x axis.
  EXPECT_EQ(f.end(0) - f.begin(0), 3);    // 1, 2, 3; -1..-3 hit sites 14, 13, 12 (empty)
  EXPECT_EQ(f.end(6) - f.begin(6), 6);    // interior
  EXPECT_EQ(f.end(11) - f.begin(11), 3);  // 8, 9, 10
  opt.period = {16, 0, 0};
  EXPECT_EQ(build_families(p, opt).end(0), 3);
  // Period 13: point 0 reaches 11 through the wrap (offset -2), and 12 is empty.
  opt.period = {13, 0, 0};
  const Family g = build_families(p, opt);
  EXPECT_EQ(g.end(0) - g.begin(0), 5);
  double xi[3];
  bond_vector(p, opt, 0, 11, xi);
  EXPECT_DOUBLE_EQ(xi[0], -2.0);
  bond_vector(p, resolved_options(p, opt), 11, 0, xi);
  EXPECT_DOUBLE_EQ(xi[0], 2.0);
  expect_symmetric_with_reverse(g);
}

TEST(BuildFamilies, PeriodTooSmallIsAnInputError) {
  const Points p = make_points(2, 1.0, box_sites(2, 6, 6, 1));
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  opt.periodic = {true, false, false};
  EXPECT_THROW(build_families(p, opt), InputError);  // 6 < 2*3 + 1
  opt.periodic = {false, false, false};
  EXPECT_NO_THROW(build_families(p, opt));
  opt.periodic = {true, false, false};
  opt.period = {5, 0, 0};  // smaller than the extent
  EXPECT_THROW(build_families(p, opt), InputError);
}

// The bond preconditioner's reduced stencil (sub_family): on a periodic 3D lattice every
// point keeps the 18 (r = 1.5 d) or 26 (r = 1.75 d) lattice neighbours of the stencil, the
// reverse index pairs the kept bonds, parent names the same bond (neighbour and pre-cut
// flag) in the family, and r = delta keeps the family itself.
TEST(SubFamily, KeepsTheBondsWithinTheRadiusWithTheirReverse) {
  const double d = 0.5;
  const Points p = make_points(3, d, box_sites(3, 9, 8, 10));
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  opt.periodic = {true, true, true};
  Family f = build_families(p, opt);
  f.precut.assign(f.num_bonds(), 0);
  for (Index b = 0; b < f.num_bonds(); b += 5) f.precut[b] = 1;
  for (const auto& [ratio, count] :
       std::vector<std::pair<double, std::size_t>>{{1.5, 18}, {1.75, 26}, {3.0, 122}}) {
    ASSERT_EQ(family_stencil(3, ratio).size(), count);
    std::vector<Index> parent;
    const Family s = sub_family(p, f, opt, ratio * d, parent);
    ASSERT_EQ(s.num_points(), p.size());
    ASSERT_EQ(static_cast<Index>(parent.size()), s.num_bonds());
    for (Index i = 0; i < p.size(); ++i) {
      ASSERT_EQ(static_cast<std::size_t>(s.end(i) - s.begin(i)), count) << "r " << ratio;
      for (Index k = s.begin(i); k < s.end(i); ++k) {
        const Index b = parent[k];
        EXPECT_TRUE(b >= f.begin(i) && b < f.end(i));
        EXPECT_EQ(s.neighbors[k], f.neighbors[b]);
        EXPECT_EQ(s.precut[k], f.precut[b]);
        EXPECT_EQ(parent[s.reverse[k]], f.reverse[b]);
        double xi[3];
        bond_vector(p, opt, i, s.neighbors[k], xi);
        EXPECT_LE(std::hypot(xi[0], xi[1], xi[2]), ratio * d * (1 + 1e-12));
      }
    }
    expect_symmetric_with_reverse(s, true);
    if (ratio == 3.0) {
      EXPECT_EQ(s.neighbors, f.neighbors);
      EXPECT_EQ(s.reverse, f.reverse);
    }
  }
}

TEST(BondVector, OpenAxesUseCoordinates) {
  const Points p = make_points(3, 0.3, box_sites(3, 4, 4, 4));
  double xi[3];
  bond_vector(p, FamilyOptions{}, 0, 63, xi);
  for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(xi[a], p.coords(63)[a] - p.coords(0)[a]);
}

// Fragments (issue 3): on a 12 x 10 lattice (m = 3) break every bond that crosses the
// closed square x, y in (3.5, 6.5) (lattice units): the 9 points inside form a component
// of their own, held by no support; the frame outside holds the anchored row y = 0.
TEST(DetachedPoints, ACutOutSquareIsDetachedAndTheFrameIsNot) {
  const Points p = make_points(2, 1.0, box_sites(2, 12, 10, 1), {0, 0, 0});
  FamilyOptions o;
  o.horizon_ratio = 3.0;
  const Family f = build_families(p, o);
  auto inside = [&](Index i) {
    const double x = p.coords(i)[0], y = p.coords(i)[1];
    return x > 3.5 && x < 6.5 && y > 3.5 && y < 6.5;
  };
  std::vector<std::uint8_t> broken(f.num_bonds(), 0);
  for (Index i = 0; i < p.size(); ++i)
    for (Index b = f.begin(i); b < f.end(i); ++b) broken[b] = inside(i) != inside(f.neighbors[b]);
  std::vector<std::uint8_t> anchored(p.size(), 0);
  for (Index i = 0; i < p.size(); ++i) anchored[i] = p.coords(i)[1] < 0.5;
  const auto d = detached_points(f, broken, anchored);
  ASSERT_EQ(d.size(), static_cast<std::size_t>(p.size()));
  Index count = 0;
  for (Index i = 0; i < p.size(); ++i) {
    EXPECT_EQ(d[i], inside(i) ? 1 : 0) << "point " << i;
    count += d[i];
  }
  EXPECT_EQ(count, 9);
  // Anchor one inside point: nothing is detached.
  for (Index i = 0; i < p.size(); ++i)
    if (inside(i)) {
      auto a2 = anchored;
      a2[i] = 1;
      const auto d2 = detached_points(f, broken, a2);
      EXPECT_EQ(std::count(d2.begin(), d2.end(), 1), 0);
      break;
    }
  // No anchor anywhere: the largest component (the frame) keeps its place.
  const std::vector<std::uint8_t> none(p.size(), 0);
  EXPECT_EQ(detached_points(f, broken, none), d);
  // One bond left joins the square to the frame: one component, nothing detached.
  for (Index i = 0; i < p.size(); ++i) {
    if (!inside(i)) continue;
    const Index b = f.begin(i);
    broken[b] = broken[f.reverse[b]] = 0;
    break;
  }
  const auto d3 = detached_points(f, broken, anchored);
  EXPECT_EQ(std::count(d3.begin(), d3.end(), 1), 0);
  // A point with every bond broken is a fragment of its own.
  for (Index b = f.begin(0); b < f.end(0); ++b) broken[b] = broken[f.reverse[b]] = 1;
  anchored[0] = 0;
  const auto d4 = detached_points(f, broken, anchored);
  EXPECT_EQ(d4[0], 1);
  EXPECT_EQ(std::count(d4.begin(), d4.end(), 1), 1);
  EXPECT_THROW(detached_points(f, std::vector<std::uint8_t>(3, 0), anchored), InputError);
}

}  // namespace
}  // namespace ppm::discretization
