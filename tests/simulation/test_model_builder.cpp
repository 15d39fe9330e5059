// Scene geometry -> model: point counts, node sets, layers, pre-cut bonds, and the
// errors for empty sets (naming the set's line and key).
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "scene_util.hpp"

namespace ppm::simulation {
namespace {

using test::elastic_material;
using test::plate_scene;

const std::string kRest =
    "physics: {fluid: none}\nboundary_conditions:\n  - {set: bottom, displacement: {x: 0, y: "
    "0}}\ntime: {end: 1, step: 1}\n";

TEST(ModelBuilder, PlateCountsSetsAndPrecutBonds) {
  // 0.05 x 0.03 at d = 0.001: 50 x 30 points. Crack along y = 0.015 (between rows) from
  // the left edge to x = 0.0205 (between columns 20 and 21).
  const auto scene = io::parse_scene_text(
      plate_scene(0.05, 0.03, 0.001,
                  "  cracks:\n    - {name: c, polyline: [[-0.001, 0.015], [0.0205, 0.015]]}\n",
                  elastic_material(), kRest),
      "plate.yaml");
  const auto model = build_model(scene);
  EXPECT_EQ(model.points.size(), 50 * 30);
  EXPECT_EQ(model.sets.at("bottom").size(), 50u);
  EXPECT_EQ(model.sets.at("top").size(), 50u);
  EXPECT_NEAR(model.horizon, 0.003, 1e-15);
  // Brute force: a bond crosses iff its endpoints lie on both sides of y = 0.015 and its
  // crossing abscissa is <= 0.0205.
  const auto& f = model.family;
  Index expected = 0, flagged = 0;
  for (Index i = 0; i < f.num_points(); ++i)
    for (Index b = f.begin(i); b < f.end(i); ++b) {
      const Index j = f.neighbors[b];
      const double* xi = model.points.coords(i);
      const double* xj = model.points.coords(j);
      if ((xi[1] - 0.015) * (xj[1] - 0.015) < 0) {
        const double s = (0.015 - xi[1]) / (xj[1] - xi[1]);
        const double xc = xi[0] + s * (xj[0] - xi[0]);
        if (xc <= 0.0205) ++expected;
      }
      flagged += f.precut[b];
    }
  EXPECT_GT(expected, 0);
  EXPECT_EQ(flagged, expected);
  const auto s = summarize(model);
  ASSERT_EQ(s.cut_per_crack.size(), 1u);
  EXPECT_EQ(2 * s.cut_per_crack[0].second, expected);  // pairs vs directed bonds
  EXPECT_EQ(s.max_neighbors, 28);                      // full 2D family at m = 3
}

TEST(ModelBuilder, EmptySetIsAnErrorNamingTheSet) {
  std::string text = plate_scene(0.01, 0.01, 0.001, "", elastic_material(), kRest);
  const auto pos = text.find("    top:");
  text.insert(pos, "    nowhere: {box: {min: [5, 5], max: [6, 6]}}\n");
  const auto scene = io::parse_scene_text(text, "empty.yaml");
  try {
    build_model(scene);
    FAIL() << "an empty set must be an error";
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].key, "geometry.sets.nowhere");
    EXPECT_EQ(e.diagnostics()[0].file, "empty.yaml");
    EXPECT_NE(std::string(e.what()).find("selects no point"), std::string::npos);
  }
}

TEST(ModelBuilder, BoundaryLayerAddsPointsOutsideTheSide) {
  // A layer of thickness 3d above the top of a 10 x 10 plate: 3 rows of 10 points.
  const auto scene = io::parse_scene_text(
      plate_scene(0.01, 0.01, 0.001,
                  "  layers:\n    - {side: y_max, thickness: 0.003, set: top_layer}\n",
                  elastic_material(), kRest),
      "layer.yaml");
  const auto model = build_model(scene);
  EXPECT_EQ(model.points.size(), 100 + 30);
  const auto& layer = model.sets.at("top_layer");
  ASSERT_EQ(layer.size(), 30u);
  for (Index p : layer) EXPECT_GT(model.points.coords(p)[1], 0.01);
}

}  // namespace
}  // namespace ppm::simulation
