// Output fields (design §5, docs/file-schema.md): `stress` is written as the effective
// stress per point, row-major dim x dim [Pa], and means something: a plate stretched on
// rollers (uniaxial stress in plane strain) has sigma_yy = E' eps, E' = (lambda + 2 mu) -
// lambda^2 / (lambda + 2 mu), and sigma_xx = 0 in its interior, and sigma_yy summed over a
// cross-section carries the top grip's reaction (equilibrium).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "io/results_file.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace ppm::simulation {
namespace {

TEST(OutputFields, StressIsWrittenAndCarriesTheReaction) {
  // 20 x 20 mm, d = 1 mm; bottom row on rollers (u_y = 0, one point pinned in x), top row
  // pulled 2 um (u_x free). K = 1 GPa, G = 0.6 GPa: lambda = 0.6 GPa, mu = 0.6 GPa,
  // E' = 1.8 - 0.2 = 1.6 GPa; eps = 2 um / 19 mm (the rows' distance).
  const std::string text = R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.02, 0.02]}}
  spacing: 0.001
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1], max: [2, 0.00101]}}
    top: {box: {min: [-1, 0.01899], max: [2, 2]}}
    pin: {box: {min: [0.0100, -1], max: [0.0110, 0.00101]}}
materials:
  rock:
    model: correspondence_elastic
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
    porosity: 0.0
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {y: 0}}
  - {set: pin, displacement: {x: 0}}
  - {set: top, displacement: {y: "2.0e-6*t"}}
time: {end: 1, step: 1}
output: {every: 1, fields: [displacement, stress], checkpoint_minutes: 0}
)";
  const auto scene = io::parse_scene_text(text, "stress.yaml");
  const auto model = build_model(scene);
  const std::string path =
      (std::filesystem::temp_directory_path() / "ppm_test_output_stress.h5").string();
  std::filesystem::remove(path);
  Simulation sim(scene, model);
  RunOptions ro;
  ro.output_path = path;
  sim.run(ro);
  const auto sigma = sim.effective_stress();
  ASSERT_EQ(sigma.size(), static_cast<std::size_t>(model.points.size()) * 4);
  const io::ResultsReader rr(path);
  const auto steps = rr.steps();
  ASSERT_EQ(steps.size(), 2u);
  const auto sd = rr.read_step(steps.back());
  ASSERT_EQ(sd.fields.count("stress"), 1u);
  const auto& f = sd.fields.at("stress");
  EXPECT_EQ(f.columns, 4);
  ASSERT_EQ(f.values.size(), sigma.size());
  for (std::size_t k = 0; k < sigma.size(); ++k) EXPECT_EQ(f.values[k], sigma[k]);
  // The row y = 10.5 mm: sum sigma_yy d = the top grip's reaction (N/m); its points more
  // than delta from the free sides: sigma_yy = E' eps, sigma_xx = 0.
  const double expected = 1.6e9 * 2.0e-6 / 0.019;
  double line = 0.0, worst_yy = 0.0, worst_xx = 0.0;
  for (Index i = 0; i < model.points.size(); ++i) {
    const double x = model.points.x[2 * i], y = model.points.x[2 * i + 1];
    if (std::abs(y - 0.0105) > 1e-9) continue;
    line += sigma[4 * i + 3] * 0.001;
    if (x > 0.0035 && x < 0.0165) {
      worst_yy = std::max(worst_yy, std::abs(sigma[4 * i + 3] / expected - 1.0));
      worst_xx = std::max(worst_xx, std::abs(sigma[4 * i + 0] / expected));
    }
  }
  const double reaction = sim.reaction("top")[1];
  std::cout << "row y = 10.5 mm: sum sigma_yy d = " << line << " N/m, top reaction " << reaction
            << " N/m; interior: max |sigma_yy / (E' eps) - 1| = " << worst_yy
            << ", max |sigma_xx| / (E' eps) = " << worst_xx << "\n";
  EXPECT_GT(reaction, 0.0);
  EXPECT_NEAR(line / reaction, 1.0, 0.03);
  // Measured 3.2 % and 1.3 %: the strain is not quite uniform (the grips' rows and the free
  // sides are peridynamic surface layers, softer than the bulk).
  EXPECT_LT(worst_yy, 0.05);
  EXPECT_LT(worst_xx, 0.03);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ppm::simulation
