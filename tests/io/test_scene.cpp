// Valid scenes: the design §4 example parses into its numbers, defaults fill in, the
// resolved scene round-trips, alternative keys resolve, warnings fire on units.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "io/scene.hpp"

namespace ppm::io {
namespace {

namespace dz = discretization;

// The design §4 example (SI), with a box domain in place of the gmsh file.
const char* const kExample = R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.1, 0.25]}}
  spacing: 2.5e-3
  horizon_ratio: 3.0
  cracks: [{polyline: [[0, 0.125], [0.1, 0.125]]}]
  sets:
    top: {box: {min: [0, 0.2475], max: [0.1, 0.25]}}
    bottom: {plane: {point: [0, 0], normal: [0, 1]}}
  layers: [{side: top, thickness: horizon, set: top_layer}]
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 13.46e9
    shear_modulus: 10.95e9
    stabilization: 1.0
    influence: constant
    solid_density: 2000
    porosity: 0.25
    fracture: {energy_release_rate: 95}
    fluid:
      density: 1000
      viscosity: 1.0e-3
      permeability: 6.0e-21
      bulk_modulus: 2.2e9
      retention: {model: van_genuchten, n: 1.7844, air_entry: 18.6e6}
physics: {fluid: unsaturated, fracture_flow: true, inertia: true, gravity: [0, 0]}
initial: {effective_stress: 0.0, pore_pressure: 0.0}
boundary_conditions:
  - {set: bottom, displacement: {y: 0}}
  - {set: top,    displacement: {y: "2.35e-8*t"}}
  - {set: top_layer, water_flux: -1.5}
time: {end: 2000, step: 1.0, newmark: {beta1: 0.6, beta2: 0.6}, beta3: 1.0}
solver: {newton: {rtol: 1.0e-6, max_iterations: 25}, linear: cholmod}
output: {every: 10, fields: [displacement, pressure, damage, saturation, dissipated_energy]}
)";

// The smallest complete scene: everything else takes its default.
const char* const kMinimal = R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [1, 1]}}
  spacing: 0.1
materials:
  m: {bulk_modulus: 1.0e9, shear_modulus: 1.0e9}
time: {end: 1, step: 0.1}
)";

std::vector<Diagnostic> diagnostics_of(const std::string& text) {
  try {
    parse_scene_text(text, "t.yaml");
  } catch (const InputError& e) {
    return e.diagnostics();
  }
  return {};
}

TEST(Scene, DesignExampleParsesIntoItsNumbers) {
  const Scene s = parse_scene_text(kExample, "example.yaml");
  EXPECT_EQ(s.version, 1);
  EXPECT_EQ(s.dimension, 2);
  EXPECT_EQ(s.file, "example.yaml");
  EXPECT_EQ(s.text, kExample);
  EXPECT_TRUE(s.warnings.empty());

  const auto& g = s.geometry;
  const auto& dom = std::get<dz::Domain>(g.domain);
  ASSERT_EQ(dom.shapes.size(), 1u);
  const auto& box = std::get<dz::BoxShape>(dom.shapes[0]);
  EXPECT_EQ(box.max[0], 0.1);
  EXPECT_EQ(box.max[1], 0.25);
  EXPECT_EQ(box.max[2], 0.0);
  EXPECT_TRUE(dom.holes.empty());
  EXPECT_EQ(g.spacing, 2.5e-3);
  EXPECT_EQ(g.horizon_ratio, 3.0);
  EXPECT_DOUBLE_EQ(g.horizon(), 7.5e-3);
  ASSERT_EQ(g.cracks.size(), 1u);
  ASSERT_EQ(g.cracks[0].polyline.size(), 2u);
  EXPECT_EQ(g.cracks[0].polyline[1][0], 0.1);
  EXPECT_EQ(g.cracks[0].polyline[1][1], 0.125);
  ASSERT_EQ(g.sets.size(), 2u);
  EXPECT_EQ(g.sets[0].name, "top");
  EXPECT_EQ(g.sets[0].where.line, 9);
  EXPECT_EQ(g.sets[0].where.column, 5);
  EXPECT_EQ(std::get<dz::BoxSelector>(*g.sets[0].selector).min[1], 0.2475);
  EXPECT_EQ(g.sets[1].name, "bottom");
  const auto& plane = std::get<dz::PlaneSelector>(*g.sets[1].selector);
  EXPECT_EQ(plane.normal[1], 1.0);
  EXPECT_EQ(plane.tolerance, 0.0);  // 0 -> d/2 in the selector
  ASSERT_EQ(g.layers.size(), 1u);
  EXPECT_EQ(g.layers[0].side, dz::Side::y_max);  // `top` in 2D
  EXPECT_EQ(g.layers[0].thickness, 0.0);         // horizon
  EXPECT_EQ(g.layers[0].set, "top_layer");

  ASSERT_EQ(s.materials.size(), 1u);
  const MaterialSpec* soil = s.find_material("soil");
  ASSERT_NE(soil, nullptr);
  EXPECT_EQ(s.find_material("clay"), nullptr);
  EXPECT_EQ(soil->where.line, 13);
  const auto& ce = std::get<material::CorrespondenceElastic>(soil->model);
  EXPECT_EQ(ce.moduli.bulk, 13.46e9);
  EXPECT_EQ(ce.moduli.shear, 10.95e9);
  EXPECT_EQ(ce.stabilization, 1.0);
  EXPECT_EQ(ce.influence, material::Influence::constant);
  EXPECT_EQ(ce.strain, material::StrainMeasure::small);
  // nu = (3K - 2G) / (2(3K + G)) = (40.38 - 21.9) / (2 * 51.33) = 0.18001...
  EXPECT_NEAR(ce.moduli.poisson(), 18.48 / 102.66, 1e-12);
  EXPECT_EQ(soil->solid_density, 2000.0);
  EXPECT_EQ(soil->porosity, 0.25);
  ASSERT_TRUE(soil->fracture);
  EXPECT_EQ(soil->fracture->energy_release_rate, 95.0);
  EXPECT_EQ(soil->fracture->toughness, 0.0);
  EXPECT_EQ(soil->fracture->rule, BreakageRule::tensile);
  EXPECT_FALSE(soil->fracture->damage_threshold);
  ASSERT_TRUE(soil->fluid);
  EXPECT_EQ(soil->fluid->density, 1000.0);
  EXPECT_EQ(soil->fluid->viscosity, 1.0e-3);
  EXPECT_EQ(soil->fluid->permeability, 6.0e-21);
  EXPECT_EQ(soil->fluid->bulk_modulus, 2.2e9);
  EXPECT_EQ(soil->fluid->retention.model, RetentionModel::van_genuchten);
  EXPECT_EQ(soil->fluid->retention.n, 1.7844);
  EXPECT_EQ(soil->fluid->retention.air_entry, 18.6e6);

  EXPECT_EQ(s.physics.fluid, FluidPhysics::unsaturated);
  EXPECT_TRUE(s.physics.fracture_flow);
  EXPECT_TRUE(s.physics.inertia);
  EXPECT_FALSE(s.physics.rigid_skeleton);
  EXPECT_EQ(s.initial.pore_pressure, 0.0);
  EXPECT_FALSE(s.initial.suction);

  ASSERT_EQ(s.boundary_conditions.size(), 3u);
  const auto& b0 = s.boundary_conditions[0];
  EXPECT_EQ(b0.set, "bottom");
  EXPECT_FALSE(b0.displacement[0]);
  ASSERT_TRUE(b0.displacement[1]);
  EXPECT_TRUE(b0.displacement[1]->is_constant());
  EXPECT_EQ((*b0.displacement[1])(5.0), 0.0);
  const auto& b1 = s.boundary_conditions[1];
  ASSERT_TRUE(b1.displacement[1]);
  EXPECT_TRUE(b1.displacement[1]->depends_on_time());
  EXPECT_DOUBLE_EQ((*b1.displacement[1])(1000.0), 2.35e-5);
  EXPECT_EQ(b1.where.line, 32);
  const auto& b2 = s.boundary_conditions[2];
  ASSERT_TRUE(b2.water_flux);
  EXPECT_EQ((*b2.water_flux)(0.0), -1.5);
  EXPECT_FALSE(b2.pressure);

  EXPECT_EQ(s.time.end, 2000.0);
  EXPECT_EQ(s.time.step, 1.0);
  EXPECT_EQ(s.time.beta1, 0.6);
  EXPECT_EQ(s.time.beta2, 0.6);
  EXPECT_EQ(s.time.beta3, 1.0);
  EXPECT_EQ(s.solver.rtol, 1.0e-6);
  EXPECT_EQ(s.solver.max_iterations, 25);
  EXPECT_EQ(s.solver.linear, LinearSolverChoice::cholmod);
  EXPECT_EQ(s.output.every, 10);
  const std::vector<FieldName> fields{FieldName::displacement, FieldName::pressure,
                                      FieldName::damage, FieldName::saturation,
                                      FieldName::dissipated_energy};
  EXPECT_EQ(s.output.fields, fields);
}

TEST(Scene, DefaultsFillEverythingNotGiven) {
  const Scene s = parse_scene_text(kMinimal, "");
  EXPECT_EQ(s.geometry.horizon_ratio, 3.0);
  EXPECT_EQ(s.geometry.origin, (Vec3{0, 0, 0}));
  EXPECT_EQ(s.geometry.periodic, (std::array<bool, 3>{false, false, false}));
  EXPECT_TRUE(s.geometry.cracks.empty());
  EXPECT_TRUE(s.geometry.regions.empty());
  const auto& m = s.materials.at(0);
  ASSERT_TRUE(std::holds_alternative<material::CorrespondenceElastic>(m.model));
  const auto& ce = std::get<material::CorrespondenceElastic>(m.model);
  EXPECT_EQ(ce.stabilization, 1.0);
  EXPECT_EQ(ce.influence, material::Influence::constant);
  EXPECT_EQ(ce.strain, material::StrainMeasure::small);
  EXPECT_EQ(m.solid_density, 2000.0);
  EXPECT_EQ(m.porosity, 0.0);
  EXPECT_FALSE(m.fracture);
  EXPECT_FALSE(m.fluid);
  EXPECT_EQ(s.physics.fluid, FluidPhysics::none);
  EXPECT_FALSE(s.physics.inertia);
  EXPECT_EQ(s.physics.split, SplitScheme::undrained);
  EXPECT_EQ(s.physics.gravity, (Vec3{0, 0, 0}));
  EXPECT_EQ(s.initial.effective_stress, 0.0);
  EXPECT_FALSE(s.initial.zero_total_stress);
  EXPECT_TRUE(s.boundary_conditions.empty());
  EXPECT_EQ(s.time.beta1, 0.6);
  EXPECT_EQ(s.time.beta2, 0.6);
  EXPECT_EQ(s.time.beta3, 1.0);
  EXPECT_EQ(s.time.max_cutbacks, 6);
  EXPECT_FALSE(s.time.staggered);
  EXPECT_EQ(s.solver.rtol, 1e-6);
  EXPECT_EQ(s.solver.atol, 0.0);
  EXPECT_EQ(s.solver.max_iterations, 25);
  EXPECT_TRUE(s.solver.line_search);
  EXPECT_EQ(s.solver.linear, LinearSolverChoice::automatic);
  EXPECT_EQ(s.solver.threads, 0);
  EXPECT_EQ(s.output.every, 1);
  EXPECT_EQ(s.output.checkpoint_every, 0);
  EXPECT_EQ(s.output.checkpoint_minutes, 10.0);
  // Default fields follow the active physics: a dry scene without fracture.
  EXPECT_EQ(s.output.fields, (std::vector<FieldName>{FieldName::displacement, FieldName::damage}));
  // The example's physics (unsaturated, fracture flow, a fracture block) add theirs.
  std::string wet = kExample;
  wet = wet.substr(0, wet.find("output:"));
  const Scene w = parse_scene_text(wet, "");
  EXPECT_EQ(w.output.fields,
            (std::vector<FieldName>{FieldName::displacement, FieldName::damage, FieldName::pressure,
                                    FieldName::saturation, FieldName::fracture_pressure,
                                    FieldName::aperture, FieldName::dissipated_energy}));
}

TEST(Scene, ResolvedYamlRoundTripsToAnEqualScene) {
  // The resolved text writes every field of Scene (each table's emitter mirrors its
  // reader), so equal resolved texts mean equal scenes; the second pass is a fixed point.
  std::vector<std::string> texts{kExample, kMinimal};
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(PPM_SOURCE_DIR) + "/tests/scenes/valid"))
    if (entry.path().extension() == ".yaml") {
      std::ifstream in(entry.path());
      texts.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
  ASSERT_GE(texts.size(), 5u);
  for (const auto& text : texts) {
    const Scene a = parse_scene_text(text, "a.yaml");
    const std::string ra = resolved_scene_yaml(a);
    const Scene b = parse_scene_text(ra, "resolved.yaml");
    const std::string rb = resolved_scene_yaml(b);
    EXPECT_EQ(ra, rb);
    // Spot checks on the typed values, exact to the last bit.
    EXPECT_EQ(a.dimension, b.dimension);
    EXPECT_EQ(a.geometry.spacing, b.geometry.spacing);
    EXPECT_EQ(a.geometry.horizon_ratio, b.geometry.horizon_ratio);
    ASSERT_EQ(a.materials.size(), b.materials.size());
    for (std::size_t i = 0; i < a.materials.size(); ++i) {
      const auto ka = std::visit([](const auto& m) { return m.moduli.bulk; }, a.materials[i].model);
      const auto kb = std::visit([](const auto& m) { return m.moduli.bulk; }, b.materials[i].model);
      EXPECT_EQ(ka, kb);
      EXPECT_EQ(a.materials[i].model.index(), b.materials[i].model.index());
    }
    ASSERT_EQ(a.boundary_conditions.size(), b.boundary_conditions.size());
    for (std::size_t i = 0; i < a.boundary_conditions.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const auto& ea = a.boundary_conditions[i].displacement[k];
        const auto& eb = b.boundary_conditions[i].displacement[k];
        ASSERT_EQ(ea.has_value(), eb.has_value());
        if (ea) {
          for (double t : {0.0, 0.7, 123.0})
            EXPECT_EQ((*ea)(t, 0.1, 0.2, 0.3), (*eb)(t, 0.1, 0.2, 0.3));
        }
      }
    EXPECT_EQ(a.output.fields, b.output.fields);
    EXPECT_EQ(a.time.end, b.time.end);
    EXPECT_EQ(a.time.adaptive_max_step, b.time.adaptive_max_step);
    EXPECT_EQ(a.time.adaptive_pressure_tolerance, b.time.adaptive_pressure_tolerance);
  }
  // time.adaptive is written only when on (consolidation_flow.yaml has it).
  const Scene c =
      load_scene(std::string(PPM_SOURCE_DIR) + "/tests/scenes/valid/consolidation_flow.yaml");
  EXPECT_EQ(c.time.adaptive_max_step, 50.0);
  EXPECT_EQ(c.time.adaptive_pressure_tolerance, 200.0);
  EXPECT_NE(resolved_scene_yaml(c).find("adaptive"), std::string::npos);
  EXPECT_EQ(resolved_scene_yaml(parse_scene_text(kMinimal, "")).find("adaptive"),
            std::string::npos);
  EXPECT_TRUE(c.warnings.empty());
  // Adaptive steps with output.every = 1 (the default) cannot grow: a warning says so.
  std::string a = kMinimal;
  a.replace(a.find("time: {end: 1, step: 0.1}"), 25,
            "time: {end: 1, step: 0.1, adaptive: {max_step: 0.4}}");
  const Scene sa = parse_scene_text(a, "a.yaml");
  ASSERT_EQ(sa.warnings.size(), 1u);
  EXPECT_NE(sa.warnings[0].find("time.adaptive: output.every is 1"), std::string::npos)
      << sa.warnings[0];
}

TEST(Scene, AlternativeKeysResolve) {
  const std::string base = kMinimal;
  // horizon: delta in metres instead of m = delta/d.
  std::string h = base;
  h.replace(h.find("  spacing: 0.1\n"), 15, "  spacing: 0.1\n  horizon: 0.4\n");
  EXPECT_DOUBLE_EQ(parse_scene_text(h, "").geometry.horizon_ratio, 4.0);
  // young_modulus + poisson_ratio -> K = E/(3(1-2nu)), G = E/(2(1+nu)).
  std::string e = base;
  e.replace(e.find("{bulk_modulus: 1.0e9, shear_modulus: 1.0e9}"), 43,
            "{young_modulus: 1.0e9, poisson_ratio: 0.25}");
  const Scene se = parse_scene_text(e, "");
  const auto& mod = std::get<material::CorrespondenceElastic>(se.materials[0].model).moduli;
  EXPECT_DOUBLE_EQ(mod.bulk, 1.0e9 / 1.5);
  EXPECT_DOUBLE_EQ(mod.shear, 4.0e8);
  EXPECT_DOUBLE_EQ(mod.poisson(), 0.25);
  // A difference [a, b, c] is a minus b minus c.
  const Scene s3 = load_scene(std::string(PPM_SOURCE_DIR) + "/tests/scenes/valid/box_3d.yaml");
  const auto& sets = s3.geometry.sets;
  ASSERT_EQ(sets.size(), 5u);
  EXPECT_EQ(sets[2].union_of, (std::vector<std::string>{"bottom", "top"}));
  EXPECT_EQ(sets[4].union_of, (std::vector<std::string>{"bottom"}));
  EXPECT_EQ(sets[4].minus, (std::vector<std::string>{"corner"}));
  EXPECT_TRUE(s3.geometry.periodic[0]);
  EXPECT_FALSE(s3.geometry.periodic[1]);
  EXPECT_EQ(s3.geometry.cracks[0].polygon.size(), 4u);
  EXPECT_EQ(s3.geometry.cracks[0].polygon[2][2], 0.05);
  EXPECT_TRUE(std::holds_alternative<material::OrdinaryElastic>(s3.materials[0].model));
  EXPECT_EQ(s3.materials[0].fracture->toughness, 1.0e6);
  EXPECT_EQ(*s3.materials[0].fracture->damage_threshold, 0.3);
  EXPECT_EQ(s3.solver.linear, LinearSolverChoice::cg);
  EXPECT_DOUBLE_EQ((*s3.boundary_conditions[2].displacement[2])(80.0), 5.0e-6);
}

TEST(Scene, DomainKindsAndInitialSuction) {
  const std::string dir = std::string(PPM_SOURCE_DIR) + "/tests/scenes/valid/";
  const Scene inf = load_scene(dir + "infiltration_rigid.yaml");
  const auto& dom = std::get<dz::Domain>(inf.geometry.domain);
  ASSERT_EQ(dom.shapes.size(), 1u);
  EXPECT_EQ(std::get<dz::PolygonShape>(dom.shapes[0]).vertices.size(), 4u);
  ASSERT_EQ(dom.holes.size(), 1u);
  EXPECT_EQ(std::get<dz::SphereShape>(dom.holes[0]).radius, 0.05);
  EXPECT_EQ(inf.initial.suction.value(), 2.0e4);
  EXPECT_EQ(inf.initial.pore_pressure, -2.0e4);  // suction sets p_w0 = -s_0
  EXPECT_TRUE(inf.physics.rigid_skeleton);
  EXPECT_EQ(inf.physics.gravity[1], -9.81);
  EXPECT_EQ(inf.materials[0].fluid->retention.model, RetentionModel::gardner);
  EXPECT_EQ(inf.materials[0].fluid->retention.gardner_alpha, 1.0e-4);
  EXPECT_EQ(inf.geometry.layers[0].thickness, 0.04);
  const auto& flux = *inf.boundary_conditions[0].water_flux;
  EXPECT_DOUBLE_EQ(flux(100.0), 2.0e-3);
  EXPECT_DOUBLE_EQ(flux(4000.0), 0.0);
  EXPECT_EQ(inf.output.fields,
            (std::vector<FieldName>{FieldName::pressure, FieldName::saturation}));

  const Scene gm = load_scene(dir + "gmsh_regions.yaml");
  EXPECT_EQ(std::get<GmshDomain>(gm.geometry.domain).file, "specimen.geo");
  EXPECT_EQ(gm.geometry.cracks[0].gmsh_physical, "notch");
  EXPECT_EQ(gm.geometry.sets[1].gmsh_physical, "edge");
  EXPECT_EQ(gm.geometry.sets[1].minus, (std::vector<std::string>{"clamp"}));
  ASSERT_EQ(gm.geometry.regions.size(), 2u);
  EXPECT_EQ(gm.geometry.regions[0].material, "stiff");
  EXPECT_EQ(gm.geometry.regions[0].gmsh_physical, "inclusion");
  EXPECT_TRUE(gm.geometry.regions[1].selector.has_value());
  EXPECT_EQ(gm.materials[0].name, "soft");  // file order
  EXPECT_EQ(std::get<material::CorrespondenceElastic>(gm.materials[0].model).strain,
            material::StrainMeasure::neo_hookean);
  EXPECT_TRUE(gm.initial.zero_total_stress);

  // A union of shapes in 3D, with a sphere.
  const Scene u = parse_scene_text(R"(ppm: 1
dimension: 3
geometry:
  domain:
    union:
      - {box: {min: [0, 0, 0], max: [1, 1, 1]}}
      - {sphere: {center: [1, 0.5, 0.5], radius: 0.5}}
  spacing: 0.05
materials: {m: {bulk_modulus: 1.0e9, shear_modulus: 1.0e9}}
time: {end: 1, step: 1}
)",
                                   "");
  const auto& ud = std::get<dz::Domain>(u.geometry.domain);
  ASSERT_EQ(ud.shapes.size(), 2u);
  EXPECT_EQ(std::get<dz::SphereShape>(ud.shapes[1]).center[2], 0.5);
  EXPECT_EQ(resolved_scene_yaml(parse_scene_text(resolved_scene_yaml(u), "")),
            resolved_scene_yaml(u));
}

TEST(Scene, UnitMistakesWarnButParse) {
  std::string text = kExample;
  text.replace(text.find("bulk_modulus: 13.46e9"), 21, "bulk_modulus: 13.46");   // GPa as Pa
  text.replace(text.find("permeability: 6.0e-21"), 21, "permeability: 1.0e-3");  // m/s?
  text.replace(text.find("spacing: 2.5e-3"), 15, "spacing: 25.0");               // mm as m
  text.replace(text.find("max: [0.1, 0.25]}}\n"), 19, "max: [1000, 2500]}}\n");
  const Scene s = parse_scene_text(text, "w.yaml");
  ASSERT_EQ(s.warnings.size(), 3u);
  // In line order, each as file:line:col: key: message.
  EXPECT_EQ(s.warnings[0].rfind("w.yaml:5:12: geometry.spacing: 25 is unusual", 0), 0u)
      << s.warnings[0];
  EXPECT_EQ(s.warnings[1].rfind("w.yaml:15:19: materials.soil.bulk_modulus: 13.46 is unusual", 0),
            0u)
      << s.warnings[1];
  EXPECT_NE(s.warnings[2].find("materials.soil.fluid.permeability"), std::string::npos);
  EXPECT_EQ(s.geometry.spacing, 25.0);
}

TEST(Scene, DiagnosticsNameFileLineColumnAndKey) {
  std::string text = kExample;
  text.replace(text.find("porosity: 0.25"), 14, "porosity: 1.25");
  const auto ds = diagnostics_of(text);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].format(), "t.yaml:20:15: materials.soil.porosity: must be in [0, 1), got 1.25");
  // A syntax error in an expression points at the offending character: the ')' is the
  // character at offset 9 inside the quotes that open at column 37 of line 32.
  std::string expr = kExample;
  expr.replace(expr.find("\"2.35e-8*t\""), 11, "\"2.35e-8*t)\"");
  const auto de = diagnostics_of(expr);
  ASSERT_EQ(de.size(), 1u);
  EXPECT_EQ(de[0].line, 32);
  EXPECT_EQ(de[0].column, 37 + 1 + 9);
  EXPECT_EQ(de[0].key, "boundary_conditions[1].displacement.y");
  // A missing file is an InputError naming it.
  try {
    load_scene("/nonexistent/scene.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics().at(0).file, "/nonexistent/scene.yaml");
  }
}

TEST(Scene, FieldNamesRoundTrip) {
  EXPECT_EQ(to_string(FieldName::dissipated_energy), "dissipated_energy");
  EXPECT_EQ(to_string(FieldName::fracture_pressure), "fracture_pressure");
  EXPECT_EQ(to_string(FieldName::stress), "stress");
}

}  // namespace
}  // namespace ppm::io
