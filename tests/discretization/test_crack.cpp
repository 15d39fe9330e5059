// Pre-cut cracks: the touching rule, exactness of the predicates against integer
// arithmetic, cut-bond counts against brute force and against the lattice sums of a
// straight crack (design §6.2: first-row damage 11/28 in 2D at m = 3, 47/122 in 3D at
// m = 3.05), crack tips, and several cracks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/error.hpp"
#include "discretization/crack.hpp"
#include "discretization/domain.hpp"
#include "discretization/family.hpp"

namespace ppm::discretization {
namespace {

using i128 = __int128;

Points box_points(int dim, Vec3 hi, double d) {
  Domain dom;
  dom.shapes.push_back(BoxShape{{0, 0, 0}, hi});
  return fill_lattice(dom, dim, d, {0, 0, 0});
}

// ---- exact integer oracles (coordinates scaled to integers) -------------------------

int sgn(i128 v) {
  return v > 0 ? 1 : (v < 0 ? -1 : 0);
}

int orient2_int(const std::int64_t* a, const std::int64_t* b, const std::int64_t* c) {
  return sgn(static_cast<i128>(a[0] - c[0]) * (b[1] - c[1]) -
             static_cast<i128>(a[1] - c[1]) * (b[0] - c[0]));
}

/// The documented 2D rule: touching counts, collinear never does.
bool cross2_int(const std::int64_t* a, const std::int64_t* b, const std::int64_t* p,
                const std::int64_t* q) {
  const int o1 = orient2_int(p, q, a), o2 = orient2_int(p, q, b);
  if (o1 == 0 && o2 == 0) return false;
  if (o1 * o2 > 0) return false;
  return orient2_int(a, b, p) * orient2_int(a, b, q) <= 0;
}

int orient3_int(const std::int64_t* a, const std::int64_t* b, const std::int64_t* c,
                const std::int64_t* d) {
  const i128 ax = a[0] - d[0], ay = a[1] - d[1], az = a[2] - d[2];
  const i128 bx = b[0] - d[0], by = b[1] - d[1], bz = b[2] - d[2];
  const i128 cx = c[0] - d[0], cy = c[1] - d[1], cz = c[2] - d[2];
  return sgn(ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx));
}

/// The documented 3D rule on a closed triangle; coplanar never counts.
bool cross3_int(const std::int64_t* a, const std::int64_t* b, const std::int64_t* p,
                const std::int64_t* q, const std::int64_t* r) {
  const int sa = orient3_int(p, q, r, a), sb = orient3_int(p, q, r, b);
  if (sa == 0 && sb == 0) return false;
  if (sa * sb > 0) return false;
  const int e0 = orient3_int(a, b, p, q), e1 = orient3_int(a, b, q, r),
            e2 = orient3_int(a, b, r, p);
  return !((e0 > 0 || e1 > 0 || e2 > 0) && (e0 < 0 || e1 < 0 || e2 < 0));
}

std::int64_t to_int(double v, double scale) {
  return std::llround(v * scale);
}

/// Brute-force count of undirected bonds i < j cut by a crack, with an integer oracle on
/// coordinates scaled by `scale` (exact for lattices of half-integer coordinates).
Index brute_count(const Points& p, const Family& f, const Crack& c, double scale) {
  Index count = 0;
  for (Index i = 0; i < p.size(); ++i) {
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      const Index j = f.neighbors[b];
      if (j <= i) continue;
      std::int64_t a[3] = {0, 0, 0}, e[3] = {0, 0, 0};
      for (int k = 0; k < p.dim; ++k) {
        a[k] = to_int(p.coords(i)[k], scale);
        e[k] = to_int(p.coords(j)[k], scale);
      }
      bool cut = false;
      if (p.dim == 2) {
        for (std::size_t s = 0; s + 1 < c.vertices.size() && !cut; ++s) {
          const std::int64_t v0[2] = {to_int(c.vertices[s][0], scale),
                                      to_int(c.vertices[s][1], scale)};
          const std::int64_t v1[2] = {to_int(c.vertices[s + 1][0], scale),
                                      to_int(c.vertices[s + 1][1], scale)};
          cut = cross2_int(a, e, v0, v1);
        }
      } else {
        for (const auto& t : c.triangles) {
          std::int64_t v[3][3];
          for (int q = 0; q < 3; ++q) {
            for (int k = 0; k < 3; ++k) v[q][k] = to_int(c.vertices[t[q]][k], scale);
          }
          if (cross3_int(a, e, v[0], v[1], v[2])) {
            cut = true;
            break;
          }
        }
      }
      count += cut ? 1 : 0;
    }
  }
  return count;
}

void expect_precut_symmetric(const Family& f) {
  for (Index b = 0; b < f.num_bonds(); ++b) ASSERT_EQ(f.precut[b], f.precut[f.reverse[b]]);
}

Index flagged_pairs(const Family& f) {
  Index n = 0;
  for (const auto v : f.precut) n += v;
  return n / 2;
}

// ---- the touching rule --------------------------------------------------------------

TEST(SegmentCrosses, TouchingRule2D) {
  const Crack c = crack_from_polyline("c", {{10, 10, 0}, {20, 10, 0}});
  auto crosses = [&](double ax, double ay, double bx, double by) {
    const double a[2] = {ax, ay}, b[2] = {bx, by};
    return segment_crosses(c, a, b, 2);
  };
  EXPECT_TRUE(crosses(15, 9.5, 15, 10.5));      // transversal
  EXPECT_TRUE(crosses(9.5, 9.5, 10.5, 10.5));   // through the tip
  EXPECT_TRUE(crosses(20.5, 9.5, 19.5, 10.5));  // through the other tip
  EXPECT_FALSE(crosses(9.5, 9.5, 9.5, 10.5));   // beside the tip
  EXPECT_FALSE(crosses(20.5, 9.5, 20.5, 10.5));
  EXPECT_TRUE(crosses(12, 10, 12, 11));       // bond end on the crack
  EXPECT_TRUE(crosses(10, 11, 10, 10));       // bond end on the tip
  EXPECT_FALSE(crosses(11, 10, 13, 10));      // collinear overlap
  EXPECT_FALSE(crosses(9, 10, 11, 10));       // collinear across the tip
  EXPECT_FALSE(crosses(5, 10, 9, 10));        // collinear, disjoint
  EXPECT_FALSE(crosses(15, 10.5, 16, 11.5));  // above
  // Through an interior vertex of a polyline, and tangent to a V's apex.
  const Crack v = crack_from_polyline("v", {{0, 0, 0}, {1, 1, 0}, {2, 0, 0}});
  const double a[2] = {1, 0.5}, b[2] = {1, 1.5};
  EXPECT_TRUE(segment_crosses(v, a, b, 2));
  const double t0[2] = {0, 1}, t1[2] = {2, 1};
  EXPECT_TRUE(segment_crosses(v, t0, t1, 2));
  EXPECT_THROW(segment_crosses(v, a, b, 3), InputError);
}

TEST(SegmentCrosses, TouchingRule3D) {
  const Crack c = crack_from_polygon("t", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  ASSERT_EQ(c.triangles.size(), 1u);
  auto crosses = [&](Vec3 a, Vec3 b) { return segment_crosses(c, a.data(), b.data(), 3); };
  EXPECT_TRUE(crosses({0.2, 0.2, -1}, {0.2, 0.2, 1}));
  EXPECT_TRUE(crosses({0.5, 0, -1}, {0.5, 0, 1}));      // through an edge
  EXPECT_TRUE(crosses({0, 0, -1}, {0, 0, 1}));          // through a vertex
  EXPECT_TRUE(crosses({0.5, 0.5, -1}, {0.5, 0.5, 1}));  // through the hypotenuse
  EXPECT_FALSE(crosses({0.6, 0.6, -1}, {0.6, 0.6, 1}));
  EXPECT_TRUE(crosses({0.2, 0.2, 0}, {0.2, 0.2, 1}));   // end on the triangle
  EXPECT_FALSE(crosses({0.1, 0.1, 0}, {0.3, 0.2, 0}));  // coplanar, inside
  EXPECT_FALSE(crosses({-1, 0.2, 0}, {2, 0.2, 0}));     // coplanar, through
  EXPECT_FALSE(crosses({0.2, 0.2, 0.1}, {0.2, 0.2, 1}));
  EXPECT_TRUE(crosses({-0.5, -0.5, -1}, {1.0, 1.0, 2}));  // oblique through (0, 0, 0)
  // A quad is fanned into two triangles; a bond through the shared diagonal counts.
  const Crack q = crack_from_polygon("q", {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
  ASSERT_EQ(q.triangles.size(), 2u);
  const Vec3 a{0.5, 0.5, -1}, b{0.5, 0.5, 1};
  EXPECT_TRUE(segment_crosses(q, a.data(), b.data(), 3));
  EXPECT_THROW(crack_from_polygon("bad", {{0, 0, 0}, {1, 0, 0}}), InputError);
  EXPECT_THROW(crack_from_polyline("bad", {{0, 0, 0}}), InputError);
}

// ---- exactness -----------------------------------------------------------------------

struct Lcg {
  std::uint64_t s;
  double uniform() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(s >> 11) * 0x1.0p-53;
  }
};

TEST(SegmentCrosses, ExactNearDegenerate2D) {
  // Coordinates in [0.25, 1) are integers times 2^-54, so scaled by 2^60 they are exact
  // int64 values and the oracle is exact in 128-bit arithmetic. Bond ends are rounded
  // points of the crack line, nudged by a few ulps: floating evaluation alone cannot
  // decide most of these.
  Lcg rng{42};
  const double scale = 0x1.0p60;
  int disagreements = 0, cases = 0, touching = 0;
  for (int t = 0; t < 4000; ++t) {
    // Crack ends on a 2^-40 grid, so that their midpoint is exact (every third case).
    auto grid = [&]() { return std::round((0.25 + 0.7 * rng.uniform()) * 0x1.0p40) / 0x1.0p40; };
    const double px = grid(), py = grid(), qx = grid(), qy = grid();
    const double s = t % 3 == 0 ? 0.5 : rng.uniform();
    double ax = px + s * (qx - px), ay = py + s * (qy - py);
    if (t % 3 == 0) {
      ax = 0.5 * (px + qx);
      ay = 0.5 * (py + qy);
    }
    const int nudge = t % 3 == 0 ? 0 : static_cast<int>(rng.uniform() * 5) - 2;
    for (int k = 0; k < std::abs(nudge); ++k) ay = std::nextafter(ay, nudge > 0 ? 2.0 : 0.0);
    // The other end: on the far side, or also on the line (then the bond is collinear).
    double bx = 0.25 + 0.7 * rng.uniform(), by = 0.25 + 0.7 * rng.uniform();
    if (t % 5 == 0) {
      const double u = rng.uniform();
      bx = px + u * (qx - px);
      by = py + u * (qy - py);
    }
    const Crack c = crack_from_polyline("c", {{px, py, 0}, {qx, qy, 0}});
    const double a[2] = {ax, ay}, b[2] = {bx, by};
    const std::int64_t ia[2] = {to_int(ax, scale), to_int(ay, scale)};
    const std::int64_t ib[2] = {to_int(bx, scale), to_int(by, scale)};
    const std::int64_t ip[2] = {to_int(px, scale), to_int(py, scale)};
    const std::int64_t iq[2] = {to_int(qx, scale), to_int(qy, scale)};
    const bool expect = cross2_int(ia, ib, ip, iq);
    touching += orient2_int(ip, iq, ia) == 0 ? 1 : 0;
    disagreements += segment_crosses(c, a, b, 2) != expect ? 1 : 0;
    ++cases;
  }
  EXPECT_EQ(disagreements, 0) << "of " << cases;
  EXPECT_GT(touching, 0);  // some bond ends lie exactly on the crack line
}

TEST(SegmentCrosses, ExactNearDegenerate3D) {
  // Vertices on a 2^-35 grid in [0, 1); bond ends on a 2^-38 grid: exactly on an edge
  // (at k/8 of it, k = 1..7), one grid step off it, or rounded points near the triangle.
  // Products of differences need ~80 bits and triple products ~120, far beyond double
  // precision; the oracle is exact in 128-bit integers on coordinates scaled by 2^38.
  Lcg rng{7};
  const double scale = 0x1.0p38;
  auto grid = [](double v, double g) { return std::round(v * g) / g; };
  int disagreements = 0, on_plane = 0;
  for (int t = 0; t < 4000; ++t) {
    Vec3 v[3];
    for (auto& p : v) {
      for (auto& c : p) c = grid(rng.uniform(), 0x1.0p35);
    }
    Vec3 a;
    const int e = static_cast<int>(rng.uniform() * 3);
    const Vec3& p0 = v[e];
    const Vec3& p1 = v[(e + 1) % 3];
    const double frac = static_cast<double>(1 + static_cast<int>(rng.uniform() * 7)) / 8.0;
    for (int k = 0; k < 3; ++k) a[k] = p0[k] + frac * (p1[k] - p0[k]);
    if (t % 4 == 1) {
      a[static_cast<int>(rng.uniform() * 3)] += (rng.uniform() < 0.5 ? -1.0 : 1.0) / scale;
    } else if (t % 4 >= 2) {
      const double u = rng.uniform() * 1.2 - 0.1, w = rng.uniform() * (1.2 - u) - 0.1;
      for (int k = 0; k < 3; ++k) {
        a[k] = grid(v[0][k] + u * (v[1][k] - v[0][k]) + w * (v[2][k] - v[0][k]), scale);
      }
    }
    Vec3 b;
    for (auto& c : b) c = grid(rng.uniform(), scale);
    const Crack c = crack_from_polygon("t", {v[0], v[1], v[2]});
    std::int64_t ia[3], ib[3], iv[3][3];
    for (int k = 0; k < 3; ++k) {
      ia[k] = to_int(a[k], scale);
      ib[k] = to_int(b[k], scale);
      for (int q = 0; q < 3; ++q) iv[q][k] = to_int(v[q][k], scale);
    }
    const bool expect = cross3_int(ia, ib, iv[0], iv[1], iv[2]);
    on_plane += orient3_int(iv[0], iv[1], iv[2], ia) == 0 ? 1 : 0;
    disagreements += segment_crosses(c, a.data(), b.data(), 3) != expect ? 1 : 0;
  }
  EXPECT_EQ(disagreements, 0);
  EXPECT_GE(on_plane, 1000);  // the points on edges
}

// ---- cut bonds ------------------------------------------------------------------------

TEST(CutBonds, StraightCrack2DEqualsBruteForceAndRespectsTips) {
  const Points p = box_points(2, {40, 20, 0}, 1.0);  // centres at half-integers
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  Family f = build_families(p, opt);
  // Tips at x = 10 and x = 30 lie on the lines half-way between columns, so bonds pass
  // exactly through them (and count, by the touching rule).
  const Crack c = crack_from_polyline("c", {{10, 10, 0}, {30, 10, 0}});
  const auto counts = cut_bonds(p, opt, {c}, f);
  ASSERT_EQ(counts.size(), 1u);
  EXPECT_EQ(counts[0], brute_count(p, f, c, 2.0));
  EXPECT_EQ(counts[0], flagged_pairs(f));
  expect_precut_symmetric(f);
  // 18 bonds cross a unit length of a lattice line at m = 3 (sum of o_y over o_y > 0),
  // so 20 * 18 = 360 away from the tips, plus the bonds through the tips' fans.
  EXPECT_GT(counts[0], 360);
  EXPECT_LT(counts[0], 360 + 2 * 28);
  // The bond (9.5, 9.5) -> (10.5, 10.5) passes through the tip: cut.
  bool through_tip = false;
  const double delta = 3.0;
  for (Index i = 0; i < p.size(); ++i) {
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      if (!f.precut[b]) continue;
      const double* xa = p.coords(i);
      const double* xb = p.coords(f.neighbors[b]);
      const double mid = 0.5 * (xa[0] + xb[0]);
      EXPECT_GE(mid, 10.0 - delta);
      EXPECT_LE(mid, 30.0 + delta);
      // The crossing point lies on the crack itself, between the tips.
      const double t = (10.0 - xa[1]) / (xb[1] - xa[1]);
      const double xc = xa[0] + t * (xb[0] - xa[0]);
      EXPECT_GE(xc, 10.0);
      EXPECT_LE(xc, 30.0);
      through_tip |= xa[0] == 9.5 && xa[1] == 9.5 && xb[0] == 10.5 && xb[1] == 10.5;
    }
  }
  EXPECT_TRUE(through_tip);
}

TEST(CutBonds, TipOffTheLatticeLines) {
  const Points p = box_points(2, {30, 16, 0}, 0.5);
  FamilyOptions opt;
  opt.horizon_ratio = 4.0;
  Family f = build_families(p, opt);
  // A kinked polyline with tips at quarter-spacings; scale 4 / 0.5 = 8 keeps it exact.
  const Crack c = crack_from_polyline("k", {{4.125, 7.75, 0}, {15.0, 8.25, 0}, {21.375, 5.5, 0}});
  const auto counts = cut_bonds(p, opt, {c}, f);
  EXPECT_EQ(counts[0], brute_count(p, f, c, 8.0));
  expect_precut_symmetric(f);
  const double delta = 2.0;
  for (Index i = 0; i < p.size(); ++i) {
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      if (!f.precut[b]) continue;
      const double mid = 0.5 * (p.coords(i)[0] + p.coords(f.neighbors[b])[0]);
      EXPECT_GE(mid, 4.125 - delta);
      EXPECT_LE(mid, 21.375 + delta);
    }
  }
}

TEST(CutBonds, LongCrackFirstAndSecondRowDamage2D) {
  // Periodic in x, crack across the whole width (its ends beyond the lattice): every
  // bond crossing y = 10 is cut, 18 per unit length, and the rows next to the crack lose
  // 11/28 and 6/28 of their bonds (design §6.2: 0.39 and about 0.2).
  const Points p = box_points(2, {20, 20, 0}, 1.0);
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  opt.periodic = {true, false, false};
  Family f = build_families(p, opt);
  const Crack c = crack_from_polyline("c", {{-10, 10, 0}, {30, 10, 0}});
  const auto counts = cut_bonds(p, opt, {c}, f);
  EXPECT_EQ(counts[0], 18 * 20);
  expect_precut_symmetric(f);
  for (Index i = 0; i < p.size(); ++i) {
    Index cut = 0;
    for (Index b = f.begin(i); b < f.end(i); ++b) cut += f.precut[b];
    const double y = p.coords(i)[1];
    const Index expect = (y == 9.5 || y == 10.5)   ? 11
                         : (y == 8.5 || y == 11.5) ? 6
                         : (y == 7.5 || y == 12.5) ? 1
                                                   : 0;
    EXPECT_EQ(cut, expect) << "y = " << y;
  }
}

TEST(CutBonds, PlanarCrack3DEqualsBruteForce) {
  const Points p = box_points(3, {16, 16, 12}, 1.0);
  FamilyOptions opt;
  opt.horizon_ratio = 3.05;
  Family f = build_families(p, opt);
  // Square crack z = 6, [4, 12]^2, edges on lattice mid-planes (bonds graze them).
  const Crack c = crack_from_polygon("sq", {{4, 4, 6}, {12, 4, 6}, {12, 12, 6}, {4, 12, 6}});
  const auto counts = cut_bonds(p, opt, {c}, f);
  EXPECT_EQ(counts[0], brute_count(p, f, c, 2.0));
  EXPECT_EQ(counts[0], flagged_pairs(f));
  expect_precut_symmetric(f);
  // 70 bonds cross a unit area of a lattice mid-plane at m = 3.05 (sum of o_z over
  // o_z > 0: 25 + 2*21 + 3*1), so at least 64 * 70 inside the square.
  EXPECT_GT(counts[0], 64 * 70);
}

TEST(CutBonds, LongPlanarCrack3DRowDamage) {
  const Points p = box_points(3, {10, 10, 12}, 1.0);
  FamilyOptions opt;
  opt.horizon_ratio = 3.05;
  opt.periodic = {true, true, false};
  Family f = build_families(p, opt);
  const Crack c = crack_from_polygon("plane", {{-5, -5, 6}, {15, -5, 6}, {15, 15, 6}, {-5, 15, 6}});
  const auto counts = cut_bonds(p, opt, {c}, f);
  EXPECT_EQ(counts[0], 70 * 100);
  for (Index i = 0; i < p.size(); ++i) {
    Index cut = 0;
    for (Index b = f.begin(i); b < f.end(i); ++b) cut += f.precut[b];
    const double z = p.coords(i)[2];
    if (z >= 3.5 && z <= 8.5) {
      EXPECT_EQ(f.end(i) - f.begin(i), 122);
    }
    if (z == 5.5 || z == 6.5) {
      EXPECT_EQ(cut, 47);  // 47/122 = 0.385 (design §6.2)
    } else if (z == 4.5 || z == 7.5) {
      EXPECT_EQ(cut, 22);  // offsets with o_z >= 2: 21 + 1
    }
  }
}

TEST(CutBonds, TiltedTriangleMatchesFloatingBruteForce) {
  // Generic position (no lattice point near the plane or the edges): a plain floating
  // Moller-Trumbore test is a valid oracle here.
  const Points p = box_points(3, {12, 12, 10}, 1.0);
  FamilyOptions opt;
  opt.horizon_ratio = 3.05;
  Family f = build_families(p, opt);
  const Vec3 v0{2.137, 3.311, 3.913}, v1{10.71, 2.093, 6.217}, v2{4.419, 10.53, 5.771};
  const Crack c = crack_from_polygon("tilt", {v0, v1, v2});
  const auto counts = cut_bonds(p, opt, {c}, f);
  Index brute = 0;
  for (Index i = 0; i < p.size(); ++i) {
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      const Index j = f.neighbors[b];
      if (j <= i) continue;
      const double* o = p.coords(i);
      double dir[3], e1[3], e2[3], s[3];
      for (int k = 0; k < 3; ++k) {
        dir[k] = p.coords(j)[k] - o[k];
        e1[k] = v1[k] - v0[k];
        e2[k] = v2[k] - v0[k];
        s[k] = o[k] - v0[k];
      }
      auto cross = [](const double* x, const double* y, double* z) {
        z[0] = x[1] * y[2] - x[2] * y[1];
        z[1] = x[2] * y[0] - x[0] * y[2];
        z[2] = x[0] * y[1] - x[1] * y[0];
      };
      auto dot = [](const double* x, const double* y) {
        return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
      };
      double h[3], qv[3];
      cross(dir, e2, h);
      const double det = dot(e1, h);
      if (std::abs(det) < 1e-12) continue;
      const double u = dot(s, h) / det;
      cross(s, e1, qv);
      const double v = dot(dir, qv) / det;
      const double t = dot(e2, qv) / det;
      if (u >= 0 && v >= 0 && u + v <= 1 && t >= 0 && t <= 1) ++brute;
    }
  }
  EXPECT_EQ(counts[0], brute);
  EXPECT_GT(brute, 1000);
  expect_precut_symmetric(f);
}

TEST(CutBonds, TwoCracksCountEachAndFlagTheUnion) {
  const Points p = box_points(2, {30, 30, 0}, 1.0);
  FamilyOptions opt;
  opt.horizon_ratio = 3.0;
  const Crack a = crack_from_polyline("a", {{5, 15, 0}, {25, 15, 0}});
  const Crack b = crack_from_polyline("b", {{15, 5, 0}, {15, 25, 0}});
  Family fa = build_families(p, opt);
  Family fb = build_families(p, opt);
  Family fab = build_families(p, opt);
  const Index na = cut_bonds(p, opt, {a}, fa)[0];
  const Index nb = cut_bonds(p, opt, {b}, fb)[0];
  const auto nab = cut_bonds(p, opt, {a, b}, fab);
  EXPECT_EQ(nab[0], na);
  EXPECT_EQ(nab[1], nb);
  Index both = 0;
  for (Index k = 0; k < fab.num_bonds(); ++k) {
    EXPECT_EQ(fab.precut[k], fa.precut[k] | fb.precut[k]);
    both += fa.precut[k] & fb.precut[k];
  }
  EXPECT_GT(both, 0);  // bonds near the crossing cut by both cracks
  EXPECT_EQ(flagged_pairs(fab), na + nb - both / 2);
  EXPECT_EQ(na, brute_count(p, fa, a, 2.0));
}

TEST(CutBonds, RejectsMismatchedDimension) {
  const Points p = box_points(2, {5, 5, 0}, 1.0);
  FamilyOptions opt;
  Family f = build_families(p, opt);
  const Crack c3 = crack_from_polygon("t", {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}});
  EXPECT_THROW(cut_bonds(p, opt, {c3}, f), InputError);
}

}  // namespace
}  // namespace ppm::discretization
