// ppm-study: runs a scene over a sweep of scene keys (d, m, dt, solver options), records
// wall time and peak memory of every run, measures its error against an exact solution
// or the finest run, and writes a table (CSV, JSON), a log-log SVG and the observed
// orders. `ppm-study override` writes one derived scene (used by examples/*/run.sh).
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "common/cli.hpp"
#include "config.hpp"
#include "core/error.hpp"
#include "study/measures.hpp"
#include "study/report.hpp"
#include "study/runner.hpp"
#include "study/sweep.hpp"

namespace fs = std::filesystem;
using namespace ppm::study;

namespace {

std::string self_dir() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

std::pair<std::string, YAML::Node> parse_assignment(const std::string& a) {
  const auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ppm::InputError("--set", "'" + a + "': expected KEY=VALUE");
  YAML::Node v;
  try {
    v = YAML::Load(a.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ppm::InputError("--set", "'" + a + "': value is not YAML: " + e.what());
  }
  return {a.substr(0, eq), v};
}

double numeric(const std::string& t) {
  try {
    std::size_t used = 0;
    const double v = std::stod(t, &used);
    return used == t.size() ? v : std::nan("");
  } catch (const std::exception&) {
    return std::nan("");
  }
}

/// Hausdorff distance of a run's grown crack path to the reference run's, from
/// `ppm-post compare` (NaN and a warning when either has no crack growth).
double crack_path_error(const std::string& post, const RunRecord& run, const RunRecord& ref,
                        const ErrorSpec& e) {
  const std::string out = run.dir + "/compare-" + e.name + ".json";
  std::vector<std::string> argv{
      post, "compare", run.dir + "/results.h5", "--reference", ref.dir + "/results.h5", "-o", out};
  if (e.include_precut) argv.push_back("--include-precut");
  const auto c = run_child(argv, run.dir + "/post.log", 0);
  if (c.exit_code != 0) {
    spdlog::warn("run {}: ppm-post compare failed (exit {}), see {}/post.log", run.id, c.exit_code,
                 run.dir);
    return std::nan("");
  }
  std::ifstream in(out);
  const auto j = nlohmann::json::parse(in);
  return j.at("path").at("hausdorff").get<double>();
}

int run_study(const std::string& sweep_path, std::string out, std::string bin, bool keep) {
  const Sweep s = load_sweep(sweep_path);
  if (out.empty()) out = "study-" + s.name;
  if (bin.empty()) bin = self_dir();
  fs::create_directories(out);
  const auto points = expand(s);
  std::size_t refine_k = 0;
  for (std::size_t k = 0; k < s.parameters.size(); ++k)
    if (s.parameters[k].key == s.refine) refine_k = k;
  spdlog::info("study '{}': {} runs of {} (refining {}), output in {}", s.name, points.size(),
               s.scene, s.refine, fs::absolute(out).string());
  std::vector<RunRecord> runs;
  std::map<std::string, int> groups;
  ppm::cli::Progress progress(10.0);
  for (std::size_t k = 0; k < points.size(); ++k) {
    RunRecord r;
    r.id = static_cast<int>(k);
    r.dir = (fs::path(out) / ("run-" + std::to_string(k))).string();
    fs::create_directories(r.dir);
    auto overrides = s.fixed;
    std::string group_key;
    for (std::size_t p = 0; p < s.parameters.size(); ++p) {
      const auto& v = s.parameters[p].values[points[k].index[p]];
      overrides.emplace_back(s.parameters[p].key, v);
      r.values.push_back(value_text(v));
      if (p != refine_k) group_key += s.parameters[p].key + "=" + r.values.back() + ";";
    }
    r.refine_value = numeric(r.values[refine_k]);
    r.group = groups.emplace(group_key, static_cast<int>(groups.size())).first->second;
    const std::string scene = r.dir + "/scene.yaml";
    ppm::cli::write_text_atomic(scene, derive_scene(s.scene, overrides));
    for (const char* f : {"/pre.log", "/solve.log", "/post.log"}) fs::remove(r.dir + f);
    progress.update(static_cast<double>(k) / points.size(),
                    "run " + std::to_string(k + 1) + "/" + std::to_string(points.size()));
    r.pre = run_child({bin + "/ppm-pre", scene, "-o", r.dir + "/model.h5"}, r.dir + "/pre.log",
                      s.timeout);
    if (r.pre.exit_code != 0) {
      r.status = "pre failed (" + std::to_string(r.pre.exit_code) + ")";
    } else {
      r.solve = run_child({bin + "/ppm-solve", scene, "--model", r.dir + "/model.h5", "-o",
                           r.dir + "/results.h5", "--threads", std::to_string(s.threads)},
                          r.dir + "/solve.log", s.timeout);
      if (r.solve.exit_code == 124)
        r.status = "timeout";
      else if (r.solve.exit_code != 0)
        r.status = "solve failed (" + std::to_string(r.solve.exit_code) + ")";
    }
    r.wall_seconds = r.pre.wall_seconds + r.solve.wall_seconds;
    r.max_rss_mib = std::max(r.pre.max_rss_mib, r.solve.max_rss_mib);
    r.errors.assign(s.errors.size(), std::nan(""));
    if (r.status == "ok") {
      const std::string res = r.dir + "/results.h5";
      std::string set;
      int comp = -1;
      for (const auto& e : s.errors)
        if (e.kind == "peak_load") set = e.set, comp = e.component;
      r.stats = read_stats(res, set, comp);
      for (std::size_t e = 0; e < s.errors.size(); ++e) {
        if (s.errors[e].kind == "terzaghi") r.errors[e] = terzaghi_error(res, s.errors[e]);
        if (s.errors[e].kind == "field") r.errors[e] = field_error(res, s.errors[e]);
      }
    } else {
      spdlog::warn("run {}: {} (logs in {})", k, r.status, r.dir);
    }
    spdlog::info("run {}: {} {:.2f} s, {:.0f} MiB, {} steps, Newton {} + {}", k, r.status,
                 r.wall_seconds, r.max_rss_mib, r.stats.steps, r.stats.newton_mech,
                 r.stats.newton_flow);
    runs.push_back(r);
  }
  progress.finish();
  // Errors against the finest run of each group.
  for (int g = 0; g < static_cast<int>(groups.size()); ++g) {
    const RunRecord* finest = nullptr;
    for (const auto& r : runs) {
      if (r.group != g || r.status != "ok") continue;
      if (!finest || (s.finest_largest ? r.refine_value > finest->refine_value
                                       : r.refine_value < finest->refine_value))
        finest = &r;
    }
    if (!finest) continue;
    for (auto& r : runs) {
      if (r.group != g || r.status != "ok" || &r == finest) continue;
      for (std::size_t e = 0; e < s.errors.size(); ++e) {
        const auto& es = s.errors[e];
        if (es.kind == "peak_load")
          r.errors[e] = std::abs(r.stats.peak_load - finest->stats.peak_load) /
                        std::abs(finest->stats.peak_load);
        if (es.kind == "crack_path")
          r.errors[e] = crack_path_error(bin + "/ppm-post", r, *finest, es);
        if (es.kind == "field_finest")
          r.errors[e] = field_difference(r.dir + "/results.h5", finest->dir + "/results.h5", es);
      }
    }
  }
  const auto orders = observed_orders(s, runs);
  ppm::cli::write_text_atomic(out + "/study.csv", table_csv(s, runs));
  ppm::cli::write_text_atomic(out + "/study.json", table_json(s, runs, orders).dump(1) + "\n");
  ppm::cli::write_text_atomic(out + "/study.svg", plot_svg(s, runs, orders));
  // The table and the orders on stdout.
  std::ostringstream os;
  os << "run";
  for (const auto& p : s.parameters) os << "  " << p.key;
  os << "  status  wall[s]  rss[MiB]  steps  newton";
  for (const auto& e : s.errors) os << "  " << e.name;
  os << "\n";
  for (const auto& r : runs) {
    os << r.id;
    for (const auto& v : r.values) os << "  " << v;
    os << "  " << r.status << "  " << r.wall_seconds << "  " << r.max_rss_mib << "  "
       << r.stats.steps << "  " << r.stats.newton_mech << "+" << r.stats.newton_flow;
    for (double e : r.errors) os << "  " << e;
    os << "\n";
  }
  for (const auto& o : orders) {
    os << "observed order of " << o.error << " in " << s.refine << " (group " << o.group << "):";
    for (double p : o.pairwise) os << " " << p;
    os << "; fit " << o.fit << " over " << o.points << " runs; against wall time " << o.fit_time
       << "\n";
  }
  std::cout << os.str();
  if (!keep)
    for (const auto& r : runs) fs::remove(r.dir + "/model.h5");
  int failed = 0;
  for (const auto& r : runs) failed += r.status != "ok";
  return failed ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ppm-study: error against run time over a sweep of scene keys; scene overrides.\n"
      "Exit codes: 0 success, 1 a run failed, 2 bad input."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("ppm-study ") + PPM_VERSION);
  int verbose = 0, quiet = 0;
  app.add_flag("-v,--verbose", verbose, "more log output");
  app.add_flag("-q,--quiet", quiet, "warnings and errors only");

  auto* run = app.add_subcommand("run", "run a sweep file: table, plot and observed orders");
  std::string sweep, out, bin;
  bool keep = false;
  run->add_option("sweep", sweep, "sweep YAML (tools/study/README.md)")->required();
  run->add_option("-o,--output", out, "output folder (default: study-<name>)");
  run->add_option("--bin", bin, "folder of ppm-pre/ppm-solve/ppm-post (default: beside ppm-study)");
  run->add_flag("--keep", keep, "keep every run's model.h5 (results.h5 are always kept)");

  auto* ovr = app.add_subcommand("override", "write a scene with some keys replaced");
  std::string scene, scene_out;
  std::vector<std::string> sets;
  ovr->add_option("scene", scene, "scene YAML")->required();
  ovr->add_option("-s,--set", sets, "KEY=VALUE (dotted key, list items as key[i]; YAML value)");
  ovr->add_option("-o,--output", scene_out, "derived scene (default: stdout)");

  auto* sum = app.add_subcommand(
      "summary", "the numbers the example tests assert: peak load, bonds, water balance, cracks");
  std::string sum_results, sum_cracks, sum_out, sum_set;
  int sum_component = -1;
  sum->add_option("results", sum_results, "results.h5")->required();
  sum->add_option("--cracks", sum_cracks, "cracks.json of `ppm-post crack-path` (crack length)");
  sum->add_option("--set", sum_set, "reaction set (default: the set that moves most)");
  sum->add_option("--component", sum_component, "reaction component (default: largest)");
  sum->add_option("-o,--output", sum_out, "JSON file (default: stdout)");

  if (const int rc = ppm::cli::parse(app, argc, argv); rc >= 0) return rc;
  ppm::cli::setup_logging("ppm-study", verbose, quiet);
  return ppm::cli::guarded_main("ppm-study", [&]() {
    if (run->parsed()) return run_study(sweep, out, bin, keep);
    if (sum->parsed()) {
      const auto st = read_stats(sum_results, sum_set, sum_component);
      nlohmann::json j{{"results", sum_results},           {"steps", st.steps},
                       {"end_time", st.end_time},          {"newton_mech", st.newton_mech},
                       {"newton_flow", st.newton_flow},    {"broken_bonds", st.broken_bonds},
                       {"water_balance", st.water_balance}};
      auto number = [](double v) {
        return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
      };
      j["peak_load"] = number(st.peak_load);
      j["dissipated_energy"] = st.dissipated_energy;
      if (st.fracture_points >= 0) {
        j["fracture_points"] = st.fracture_points;
        j["fracture_pressure_min"] = number(st.fracture_pressure_min);
        j["fracture_pressure_max"] = number(st.fracture_pressure_max);
      }
      if (std::isfinite(st.max_aperture)) j["max_aperture"] = st.max_aperture;
      if (!sum_cracks.empty()) {
        std::ifstream in(sum_cracks);
        if (!in) throw ppm::InputError(sum_cracks, "cannot open");
        const auto c = nlohmann::json::parse(in);
        // Grown crack size: path length in 2D [m], surface area in 3D [m^2].
        double size = 0.0;
        int count = 0;
        for (const auto& k : c.at("cracks")) {
          size += k.contains("length") ? k["length"].get<double>() : k.value("area", 0.0);
          ++count;
        }
        j[c.value("dimension", 2) == 2 ? "crack_length" : "crack_area"] = size;
        j["cracks"] = count;
      }
      const std::string text = j.dump(1) + "\n";
      if (sum_out.empty() || sum_out == "-")
        std::cout << text;
      else
        ppm::cli::write_text_atomic(sum_out, text);
      return 0;
    }
    std::vector<std::pair<std::string, YAML::Node>> o;
    for (const auto& a : sets) o.push_back(parse_assignment(a));
    const std::string text = derive_scene(scene, o);
    if (scene_out.empty() || scene_out == "-")
      std::cout << text;
    else
      ppm::cli::write_text_atomic(scene_out, text);
    return 0;
  });
}
