// ppm-post crack-path / aperture / compare end to end on a synthetic results.h5 written by
// io::ResultsWriter: a pre-cut notch and, at the second step, a straight growth from its
// tip at 30 degrees with a uniform opening across the notch; a load curve in /history.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/results_file.hpp"
#include "synthetic.hpp"

namespace ppm::post::testing {
namespace {

namespace fs = std::filesystem;

constexpr double kD = 0.002, kM = 3.0;

struct SyntheticRun {
  fs::path dir;
  std::string results;
  Vec3 tip, end;
  ~SyntheticRun() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run_post(const std::string& args) {
  const std::string cmd = std::string(PPM_POST_EXE) + " -q " + args;
  return std::system(cmd.c_str());
}

void make_run(SyntheticRun& r) {
  r.dir = fs::temp_directory_path() / ("ppm_post_cli_" + std::to_string(::getpid()));
  fs::create_directories(r.dir);
  r.results = (r.dir / "results.h5").string();
  io::Model model = lattice_model(2, {70, 50, 0}, kD, kM);
  r.tip = {25.2 * kD, 25.2 * kD, 0};
  const double a = 30.0 * 3.14159265358979323846 / 180.0;
  r.end = {r.tip[0] + 35 * kD * std::cos(a), r.tip[1] + 35 * kD * std::sin(a), 0};
  model.cracks = {discretization::crack_from_polyline("notch", {{0.2 * kD, 25.2 * kD, 0}, r.tip})};
  model.family.precut = crossing_bonds(model, model.cracks);
  const auto n = model.points.size();
  for (Index i = 0; i < n; ++i)
    if (i % 70 == 0) model.sets["left"].push_back(i);
  model.scene_text = "synthetic";
  io::ResultsWriter w(r.results, model, "synthetic");
  auto growth = crossing_bonds(model, {polyline_crack({r.tip, r.end})});
  const double wopen = 1e-6;
  for (int k = 0; k < 2; ++k) {
    io::StepData s;
    s.step = 10 * k;
    s.time = 0.5 * k;
    s.broken = model.family.precut;
    if (k == 1)
      for (std::size_t b = 0; b < growth.size(); ++b) s.broken[b] |= growth[b];
    io::FieldData u{std::vector<double>(static_cast<std::size_t>(2 * n), 0.0), 2};
    for (Index i = 0; i < n; ++i)
      u.values[2 * i + 1] = (model.points.x[2 * i + 1] > r.tip[1] ? 0.5 : -0.5) * wopen * k;
    s.fields["displacement"] = u;
    w.write_step(s);
  }
  io::History h;
  h.dim = 2;
  h.scalar_names = {"time", "mean_displacement_left_x", "mean_displacement_left_y"};
  for (int k = 0; k <= 20; ++k) {
    const double u = 1e-5 * k;
    h.scalars["time"].push_back(0.05 * k);
    h.scalars["mean_displacement_left_x"].push_back(0.0);
    h.scalars["mean_displacement_left_y"].push_back(u);
    h.reactions["left"].push_back(0.0);
    h.reactions["left"].push_back(1e9 * u * std::exp(-u / 8e-5));
  }
  w.close(h);
}

TEST(PostCli, CrackPathApertureCompare) {
  SyntheticRun r;
  make_run(r);
  const fs::path json = r.dir / "cracks.json", csv = r.dir / "cracks.csv",
                 tips = r.dir / "tips.csv";
  ASSERT_EQ(run_post("crack-path " + r.results + " -o " + json.string() + " --csv " + csv.string() +
                     " --tips " + tips.string()),
            0);
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["step"], 10);
  ASSERT_EQ(j["cracks"].size(), 1u);
  const auto& c = j["cracks"][0];
  ASSERT_EQ(c["kinks"].size(), 1u);
  const double kink = c["kinks"][0]["angle_deg"].get<double>();
  const double len = c["length"].get<double>();
  ASSERT_EQ(c["tips"].size(), 1u);
  const Vec3 tip{c["tips"][0][0].get<double>(), c["tips"][0][1].get<double>(), 0};
  std::printf("[cli] kink %.2f deg (30), length %.2f d (35), tip error %.3f d\n", kink, len / kD,
              dist(tip, r.end) / kD);
  EXPECT_NEAR(kink, 30.0, 3.0);
  EXPECT_LE(std::abs(len - 35 * kD), 0.02 * 35 * kD + kM * kD);
  EXPECT_LE(dist(tip, r.end), 0.5 * kM * kD);
  EXPECT_EQ(j["precut"][0]["name"], "notch");
  EXPECT_NEAR(j["precut"][0]["length"].get<double>(), 25 * kD, 1e-12);
  // Tips over time: none at step 0 (pre-cut only), one at step 10.
  const std::string t = slurp(tips);
  EXPECT_EQ(std::count(t.begin(), t.end(), '\n'), 2);
  EXPECT_EQ(t.rfind("10,0.5,0,0,", 0) != std::string::npos ||
                t.find("\n10,0.5,0,0,") != std::string::npos,
            true);
  EXPECT_NE(slurp(csv).find("crack,branch,vertex,x,y,arclength"), std::string::npos);

  // Compare against the true growth (from the notch tip to the end).
  const fs::path ref = r.dir / "ref.csv", cmp = r.dir / "cmp.json";
  std::ofstream(ref) << "x,y\n"
                     << r.tip[0] << "," << r.tip[1] << "\n"
                     << r.end[0] << "," << r.end[1] << "\n";
  ASSERT_EQ(
      run_post("compare " + r.results + " --reference " + ref.string() + " -o " + cmp.string()), 0);
  const auto p = nlohmann::json::parse(slurp(cmp))["path"];
  std::printf("[cli] compare: Hausdorff %.3f d, mean %.3f d, length ratio %.4f, tip %.3f d\n",
              p["hausdorff"].get<double>() / kD, p["mean_deviation"].get<double>() / kD,
              p["length_ratio"].get<double>(), p["tip_distance"].get<double>() / kD);
  EXPECT_LE(p["hausdorff"].get<double>(), kM * kD);
  EXPECT_LE(p["mean_deviation"].get<double>(), 0.25 * kD);
  EXPECT_NEAR(p["length_ratio"].get<double>(), 1.0, 0.02 + kM / 35.0);
  EXPECT_LE(p["tip_distance"].get<double>(), 0.5 * kM * kD);
  // The run against itself: zero.
  ASSERT_EQ(run_post("compare " + r.results + " --reference " + r.results + " -o " + cmp.string()),
            0);
  const auto self = nlohmann::json::parse(slurp(cmp))["path"];
  EXPECT_EQ(self["hausdorff"].get<double>(), 0.0);
  EXPECT_EQ(self["tip_distance"].get<double>(), 0.0);

  // Load curve against its own values written as a CSV, and against 1.25x the load.
  const fs::path lc = r.dir / "load.csv";
  {
    std::ofstream out(lc);
    out.precision(17);
    for (int k = 0; k <= 20; ++k) {
      const double u = 1e-5 * k;
      out << u << "," << 1.25 * 1e9 * u * std::exp(-u / 8e-5) << "\n";
    }
  }
  ASSERT_EQ(
      run_post("compare " + r.results + " --load-curve " + lc.string() + " -o " + cmp.string()), 0);
  const auto l = nlohmann::json::parse(slurp(cmp))["load_curve"];
  EXPECT_EQ(l["set"], "left");
  EXPECT_EQ(l["component"], "y");
  EXPECT_NEAR(l["peak_ratio"].get<double>(), 0.8, 1e-12);
  EXPECT_NEAR(l["peak_displacement"].get<double>(), 8e-5, 1e-15);
  EXPECT_NEAR(l["relative_rms"].get<double>(), 0.2 * 0.8 * std::sqrt(1.0), 0.2);

  // Aperture: every fracture point along the notch away from its ends reads the opening.
  const fs::path ap = r.dir / "aperture.csv", prof = r.dir / "profile.csv";
  ASSERT_EQ(run_post("aperture " + r.results + " --step 10 -o " + ap.string() + " --profile " +
                     prof.string()),
            0);
  std::ifstream in(ap);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "point,x,y,damage,aperture");
  int inside = 0;
  double worst = 0;
  while (std::getline(in, line)) {
    double x, y, dmg, a;
    long long id;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lld,%lf,%lf,%lf,%lf", &id, &x, &y, &dmg, &a), 5);
    if (x < 4 * kD || x > r.tip[0] - 2 * kM * kD || std::abs(y - r.tip[1]) > kD) continue;
    worst = std::max(worst, std::abs(a - 1e-6) / 1e-6);
    ++inside;
  }
  std::printf("[cli] aperture: %d notch fracture points, max |a - w|/w %.2e\n", inside, worst);
  EXPECT_GE(inside, 28);
  EXPECT_LE(worst, 0.01);
  EXPECT_NE(slurp(prof).find("crack,branch,arclength"), std::string::npos);
  // A step that is not stored: bad input, exit code 2.
  EXPECT_EQ(WEXITSTATUS(
                run_post("aperture " + r.results + " --step 3 -o " + ap.string() + " 2>/dev/null")),
            2);
}

}  // namespace
}  // namespace ppm::post::testing
