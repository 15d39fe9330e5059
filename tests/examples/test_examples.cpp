// Issue 7: the examples' --smoke runs against golden numbers (peak load, broken bonds,
// crack length/area, dissipated energy, water balance, fracture points;
// tests/examples/golden/*.json), and ppm-study on a tiny Terzaghi sweep (the pressure at
// T_v = 0.5 converges at first order in dt with the fixed-stress split).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/wait.h>
#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << p;
  return nlohmann::json::parse(in);
}

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(PPM_BINARY_DIR) / "tests" / "examples" / "out" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Runs an example's --smoke driver and checks summary.json against the golden file
/// tests/examples/golden/<golden_name>.json: {"key": {"value": v, "rtol": r} | {"value": v,
/// "atol": a} | {"max": m} | {"min": m}}; "max" bounds |v|, "min" bounds v from below.
/// "options" (a string) is passed to run.sh; other non-object keys are comments.
void check_smoke(const std::string& example, const std::string& golden_name) {
  const auto golden = read_json(fs::path(PPM_SOURCE_DIR) / "tests" / "examples" / "golden" /
                                (golden_name + ".json"));
  const std::string options = golden.value("options", std::string());
  const fs::path out = scratch(golden_name);
  const std::string cmd = "bash " + std::string(PPM_SOURCE_DIR) + "/examples/" + example +
                          "/run.sh --smoke " + options + " --threads 2 --bin " + PPM_TOOLS_DIR +
                          " --out " + out.string() + " > " + (out / "run.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\nsee " << (out / "run.log");
  const auto got = read_json(out / "summary.json");
  for (const auto& [key, want] : golden.items()) {
    if (!want.is_object()) continue;
    ASSERT_TRUE(got.contains(key) && got[key].is_number()) << example << ": no " << key;
    const double v = got[key].get<double>();
    std::cout << example << ": " << key << " = " << v << "\n";
    if (want.contains("max")) {
      EXPECT_LE(std::abs(v), want["max"].get<double>()) << example << ": " << key;
      continue;
    }
    if (want.contains("min")) {
      EXPECT_GE(v, want["min"].get<double>()) << example << ": " << key;
      continue;
    }
    const double ref = want["value"].get<double>();
    const double tol = want.contains("rtol") ? want["rtol"].get<double>() * std::abs(ref)
                                             : want["atol"].get<double>();
    EXPECT_NEAR(v, ref, tol) << example << ": " << key;
  }
}

// Example 1 with fracture flow (the implicit fracture predictor; with the paper's explicit
// one the pre-crack's fracture pressure and aperture oscillated and thousands of bonds
// broke at t = 500 s, issue 4): the same crack as without fracture flow.
TEST(ExampleSmoke, ModeI) {
  check_smoke("01-mode-i", "01-mode-i");
}

// Example 1 with the fixed-stress split and fracture flow: the coupling converges with the
// implicit fracture predictor in every pass, and the run gives the undrained split's crack
// (it failed the first step; golden file "about").
TEST(ExampleSmoke, ModeIFixedStress) {
  check_smoke("01-mode-i", "01-mode-i-fixed-stress");
}

// Example 2 likewise (with the explicit predictor 1,936 bonds broke at once at t = 6 s).
TEST(ExampleSmoke, ModeII) {
  check_smoke("02-mode-ii", "02-mode-ii");
}

// Example 3 with fracture flow under vertical compression at d = 2.5 mm: wing cracks from
// both flaw tips (golden file "about").
TEST(ExampleSmoke, WingCracks) {
  check_smoke("03-wing-cracks", "03-wing-cracks");
}

// Example 4 with fracture flow under the default tensile rule: drying cracks appear
// (two surfaces normal to x) and no point becomes a fracture point by t = 60 s.
TEST(ExampleSmoke, DryingCracks3dTensileRule) {
  check_smoke("04-3d-nonplanar", "04-3d-nonplanar");
}

// ppm-study on Terzaghi (examples/study/terzaghi/sweep-dt-fixed-stress.yaml): four time
// steps halving from 0.05 t_c to T_v = 0.5 on a 40-row column (320 points) with the
// fixed-stress split, whose step is the fully implicit one (first order in dt). Measured
// 2026-12-12: pressure against the finest run 0.0804, 0.0353, 0.0119 (pairwise orders
// 1.19, 1.57: against the finest run the last pair is inflated; against dt - dt_finest the
// ratios are 2.28 and 2.97 for 2.33 and 3.0, i.e. order 1), fitted 1.38; against the series
// 0.0306, 0.0448, 0.0522, 0.0559 (the spatial error of the column, about 0.058, which the
// temporal error partly cancels at the larger steps). The default undrained split is not
// used here: on this column its pressure at T_v = 0.5 is not monotone in dt (series error
// 0.178, 0.144, 0.204, 0.066; against the finest run 0.51, 0.43, 0.59).
// Example 3's studies script (the cheapest of the three studies.sh; they share
// examples/common.sh's study_run/study_panels): five smoke-size runs, the figures, and the
// physics the README reports: the higher the initial suction, the later the wings start
// and the fewer bonds break (55, 14, 9 measured); the sealed specimen does not feel k.
TEST(ExampleStudies, WingCrackSuctionAndPermeability) {
  const fs::path out = scratch("03-wing-cracks-studies");
  const std::string cmd = "BIN=" + std::string(PPM_TOOLS_DIR) + " THREADS=2 bash " +
                          std::string(PPM_SOURCE_DIR) + "/examples/03-wing-cracks/studies.sh " +
                          out.string() + " > " + (out / "studies.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\nsee " << (out / "studies.log");
  auto bonds = [&](const std::string& run) {
    return read_json(out / run / "summary.json")["broken_bonds"].get<double>();
  };
  const double b50 = bonds("base"), b100 = bonds("suction-100kPa"), b200 = bonds("suction-200kPa");
  std::cout << "broken bonds at 50 / 100 / 200 kPa: " << b50 << " / " << b100 << " / " << b200
            << "\n";
  EXPECT_GT(b50, 2 * b100);
  EXPECT_GE(b100, b200);
  EXPECT_GT(b200, 0.0);
  for (const char* k : {"k-1e-14", "k-1e-13"}) EXPECT_NEAR(bonds(k), b50, 0.1 * b50) << k;
  const bool vtk = fs::exists(out / "base" / "damage.png");  // a build with VTK draws
  for (const char* f :
       {"suction-damage.png", "suction-pressure.png", "suction-load.svg", "permeability-damage.png",
        "permeability-pressure.png", "permeability-load.svg"})
    if (vtk) EXPECT_TRUE(fs::exists(out / f)) << f;
}

TEST(Study, TerzaghiFixedStressConvergesInTheTimeStep) {
  const fs::path out = scratch("terzaghi-dt");
  const std::string cmd = std::string(PPM_TOOLS_DIR) + "/ppm-study run " + PPM_SOURCE_DIR +
                          "/examples/study/terzaghi/sweep-dt-fixed-stress.yaml -o " + out.string() +
                          " > " + (out / "study.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\nsee " << (out / "study.log");
  const auto j = read_json(out / "study.json");
  ASSERT_EQ(j["runs"].size(), 4u);
  double previous = 1e300;
  for (std::size_t k = 0; k < 4; ++k) {
    const auto& r = j["runs"][k];
    ASSERT_EQ(r["status"], "ok");
    EXPECT_GT(r["wall_s"].get<double>(), 0.0);
    EXPECT_GT(r["max_rss_mib"].get<double>(), 1.0);
    const double series = r["error"]["terzaghi"].get<double>();
    std::cout << "dt = " << r["values"]["time.step"] << ": error against the series " << series
              << ", against the finest run " << r["error"]["pressure_vs_finest"] << ", "
              << r["wall_s"] << " s, " << r["max_rss_mib"] << " MiB\n";
    // Bounded by the column's spatial error (0.058) plus a little.
    EXPECT_GT(series, 0.02);
    EXPECT_LT(series, 0.065);
    if (k == 3) break;  // the finest run is the reference
    const double e = r["error"]["pressure_vs_finest"].get<double>();
    EXPECT_LT(e, 0.5 * previous);  // at least halves per halving of dt
    previous = e;
    if (k == 0) {
      EXPECT_NEAR(e, 0.0804, 0.008);
    }
    if (k == 2) {
      EXPECT_NEAR(e, 0.0119, 0.002);
    }
  }
  const auto& orders = j["orders"];
  ASSERT_EQ(orders.size(), 2u);
  ASSERT_EQ(orders[1]["error"], "pressure_vs_finest");
  const double order = orders[1]["fit"].get<double>();
  std::cout << "observed order in dt against the finest run: " << order << "\n";
  EXPECT_GT(order, 1.1);
  EXPECT_LT(order, 1.7);
  // The table and the plot are written.
  EXPECT_GT(fs::file_size(out / "study.csv"), 100u);
  std::ifstream svg(out / "study.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("<polyline"), std::string::npos);
}

// ppm-study summary's end_time is the time the run reached (the history's last row), not the
// last output step: a neo-Hookean plate whose load starts at t = 3 s under a one-iteration
// Newton with no cut-backs fails at t = 4 s; with output every 10 steps only t = 0 is stored.
TEST(Study, SummaryEndTimeIsTheTimeTheRunReached) {
  const fs::path out = scratch("summary-end-time");
  {
    std::ofstream y(out / "fail.yaml");
    y << "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [0.01, 0.01]}}\n"
         "  spacing: 0.001\n  horizon_ratio: 3\n  sets:\n"
         "    bottom: {box: {min: [-1, -1], max: [1, 0.00101]}}\n"
         "    top: {box: {min: [-1, 0.00899], max: [1, 1]}}\n"
         "materials:\n  rock: {bulk_modulus: 1.0e9, shear_modulus: 0.6e9, strain: neo_hookean}\n"
         "physics: {fluid: none, inertia: false}\nboundary_conditions:\n"
         "  - {set: bottom, displacement: {x: 0, y: 0}}\n"
         "  - {set: top, displacement: {x: 0, y: \"1.0e-4*max(0, t - 3)\"}}\n"
         "time: {end: 10, step: 1, max_cutbacks: 0}\nsolver: {newton: {max_iterations: 1}}\n"
         "output: {every: 10}\n";
  }
  const std::string tools = PPM_TOOLS_DIR;
  const std::string solve = tools + "/ppm-solve " + (out / "fail.yaml").string() + " -o " +
                            (out / "results.h5").string() + " > " + (out / "solve.log").string() +
                            " 2>&1";
  const int rc = std::system(solve.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  ASSERT_EQ(WEXITSTATUS(rc), 1) << "the run must fail (numerical failure); see "
                                << (out / "solve.log");
  const std::string summary = tools + "/ppm-study summary " + (out / "results.h5").string() +
                              " -o " + (out / "summary.json").string();
  ASSERT_EQ(std::system(summary.c_str()), 0) << summary;
  const auto j = read_json(out / "summary.json");
  EXPECT_EQ(j["steps"].get<long>(), 3);
  EXPECT_DOUBLE_EQ(j["end_time"].get<double>(), 3.0);
}

}  // namespace
