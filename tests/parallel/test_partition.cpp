// Recursive coordinate bisection and the local sub-model (serial, no MPI): balance,
// determinism, and that the local families of owned points and first-layer ghosts are
// the global ones (what the owned rows of the 2 delta tangent read).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "io/scene.hpp"
#include "parallel/partition.hpp"
#include "simulation/model_builder.hpp"

namespace ppm::parallel {
namespace {

io::Model plate(int nx, int ny, double d) {
  const std::string text =
      "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" +
      std::to_string(nx * d) + ", " + std::to_string(ny * d) +
      "]}}\n  spacing: " + std::to_string(d) +
      "\n  horizon_ratio: 3\nmaterials:\n  rock:\n    model: correspondence_elastic\n"
      "    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\ntime: {end: 1, step: 1}\n";
  return simulation::build_model(io::parse_scene_text(text, "plate.yaml"));
}

TEST(Partition, RcbIsBalancedAndSplitsTheLongestAxis) {
  const auto m = plate(40, 20, 0.001);
  ASSERT_EQ(m.points.size(), 800);
  for (int parts : {1, 2, 3, 4, 7}) {
    const auto p = partition_rcb(m.points, parts);
    std::vector<Index> count(parts, 0);
    for (int o : p.owner) ++count[o];
    const auto [lo, hi] = std::minmax_element(count.begin(), count.end());
    EXPECT_LE(*hi - *lo, 1) << parts << " parts";
    EXPECT_EQ(partition_rcb(m.points, parts).owner, p.owner) << "deterministic";
  }
  // Two parts of a 40 x 20 plate: the cut is across x at x = 20 d.
  const auto p2 = partition_rcb(m.points, 2);
  for (Index g = 0; g < m.points.size(); ++g)
    EXPECT_EQ(p2.owner[g], m.points.coords(g)[0] < 0.02 - 1e-9 ? 0 : 1);
}

TEST(Partition, LocalModelKeepsCompleteFamiliesOutToOneGhostLayer) {
  const auto m = plate(30, 12, 0.001);
  const auto p = partition_rcb(m.points, 3);
  const auto num = make_numbering(p);
  Index owned_total = 0;
  for (int rank = 0; rank < 3; ++rank) {
    const auto lm = build_local_model(m.points, m.family, p, rank, 2);
    owned_total += lm.num_owned();
    EXPECT_GT(lm.num_ghosts(), 0);
    EXPECT_TRUE(std::is_sorted(lm.global_point.begin(), lm.global_point.end()));
    // Ghosts: at most 2 hops (m = 3 -> 6 lattice rows) beyond the owned block in x.
    std::set<Index> owned_or_first;  // owned and 1-hop points
    for (Index l : lm.owned_points) {
      const Index g = lm.global_point[l];
      owned_or_first.insert(g);
      for (Index b = m.family.begin(g); b < m.family.end(g); ++b)
        owned_or_first.insert(m.family.neighbors[b]);
    }
    for (Index g : owned_or_first) {
      const Index l = lm.local_of_global[g];
      ASSERT_GE(l, 0);
      ASSERT_EQ(lm.family.end(l) - lm.family.begin(l), m.family.end(g) - m.family.begin(g));
      for (Index b = lm.family.begin(l); b < lm.family.end(l); ++b) {
        const Index gb = lm.global_bond[b];
        EXPECT_EQ(lm.global_point[lm.family.neighbors[b]], m.family.neighbors[gb]);
        EXPECT_EQ(lm.global_bond[lm.family.reverse[b]], m.family.reverse[gb]);
      }
    }
    for (Index l = 0; l < lm.num_local(); ++l) {
      EXPECT_DOUBLE_EQ(lm.points.x[l * 2], m.points.x[lm.global_point[l] * 2]);
      EXPECT_EQ(lm.owned[l] != 0, p.owner[lm.global_point[l]] == rank);
    }
    // PETSc numbering: this rank's owned points are one contiguous, ordered range.
    for (Index q = 0; q < lm.num_owned(); ++q)
      EXPECT_EQ(num.petsc_of_global[lm.global_point[lm.owned_points[q]]], num.first[rank] + q);
  }
  EXPECT_EQ(owned_total, m.points.size());
}

}  // namespace
}  // namespace ppm::parallel
