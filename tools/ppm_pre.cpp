// ppm-pre SCENE.yaml [-o model.h5]: the scene's geometry section -> model.h5 (design §5):
// uniform mixed points, node sets, boundary layers, families with pre-cut bonds.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "common/cli.hpp"
#include "config.hpp"
#include "io/model_file.hpp"
#include "io/results_file.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/resources.hpp"
#if PPM_WITH_GEOMETRY
#include "geometry/cad_backend.hpp"
#endif

namespace {

/// The model as a one-step results file (field node_set: 1-based index of the last set
/// holding each point, 0 for none; damage: the pre-cut bonds' share), drawn by
/// `ppm-post render` next to this executable — rendering lives in the post-processing code.
void write_preview(const ppm::io::Model& model, const std::string& png, const char* argv0) {
  namespace fs = std::filesystem;
  const std::string tmp = png + ".preview.h5";
  {
    ppm::io::StepData step;
    const auto n = model.points.size();
    std::vector<double> set_id(n, 0.0), damage(n, 0.0);
    double k = 0;
    for (const auto& [name, members] : model.sets) {
      k += 1;
      for (auto i : members) set_id[i] = k;
    }
    const auto& f = model.family;
    for (ppm::Index i = 0; i < n; ++i) {
      const auto nb = f.end(i) - f.begin(i);
      ppm::Index cut = 0;
      for (auto b = f.begin(i); b < f.end(i); ++b) cut += f.precut[b];
      damage[i] = nb > 0 ? static_cast<double>(cut) / static_cast<double>(nb) : 0.0;
    }
    step.fields["node_set"] = {set_id, 1};
    step.fields["damage"] = {damage, 1};
    ppm::io::ResultsWriter w(tmp, model, model.scene_text);
    w.write_step(step);
    ppm::io::History h;
    h.dim = model.points.dim;
    w.close(h);
  }
  const fs::path post = fs::path(argv0).parent_path() / "ppm-post";
  std::string sets;
  int k = 0;
  for (const auto& entry : model.sets) {
    ++k;
    sets += (k > 1 ? ", " : "") + std::to_string(k) + " = " + entry.first;
  }
  const std::string cmd = "'" + post.string() + "' -q render '" + tmp +
                          "' --field node_set --title 'node sets: " + sets + "' -o '" + png +
                          "' && '" + post.string() + "' -q render '" + tmp +
                          "' --field damage --title 'pre-cut bonds' -o '" + png + ".cracks.png'";
  const int rc = std::system(cmd.c_str());
  std::error_code ec;
  fs::remove(tmp, ec);
  if (rc != 0) throw ppm::Error("--preview: ppm-post render failed (is ppm-post built with VTK?)");
  spdlog::info("preview: {} (node sets), {}.cracks.png (pre-cut bonds)", fs::absolute(png).string(),
               png);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ppm-pre: builds model.h5 (points, node sets, layers, families, pre-cut bonds) "
      "from a scene's geometry section.\nExit codes: 0 success, 2 bad input."};
  std::string scene_path, output = "model.h5", preview;
  int verbose = 0, quiet = 0;
  app.add_option("scene", scene_path, "scene file (YAML, SI units)")->required();
  app.add_option("-o,--output", output, "model file")->capture_default_str();
  app.add_option("--preview", preview,
                 "draw the points coloured by node set, with the pre-cut cracks (damage of the "
                 "pre-cut bonds) as a second panel, into this PNG (needs ppm-post with VTK)");
  app.add_flag("-v,--verbose", verbose, "more log output");
  app.add_flag("-q,--quiet", quiet, "warnings and errors only");
  app.set_version_flag("--version", std::string("ppm-pre ") + PPM_VERSION);
  if (const int rc = ppm::cli::parse(app, argc, argv); rc >= 0) return rc;
  ppm::cli::setup_logging("ppm-pre", verbose, quiet);

  return ppm::cli::guarded_main("ppm-pre", [&]() {
    const auto scene = ppm::io::load_scene(scene_path);
    for (const auto& w : scene.warnings) spdlog::warn("{}", w);
    if (const auto n = ppm::simulation::estimate_point_count(scene); n > 0) {
      auto e = ppm::simulation::estimate_memory(scene, n);
      e.tangent_bytes = e.factor_bytes = 0;  // ppm-pre builds families only
      ppm::simulation::check_memory(scene, e);
    }
#if PPM_WITH_GEOMETRY
    const auto cad = ppm::geometry::cad_backend();
    auto model = ppm::simulation::build_model(scene, &cad);
#else
    auto model = ppm::simulation::build_model(scene);
#endif
    model.ppm_version = PPM_VERSION;
    const auto s = ppm::simulation::summarize(model);
    spdlog::info("points: {}, bonds: {}, neighbours per point: min {} / mean {:.1f} / max {}",
                 s.points, s.bonds, s.min_neighbors, s.mean_neighbors, s.max_neighbors);
    for (const auto& [name, n] : s.cut_per_crack) spdlog::info("crack '{}': {} bonds cut", name, n);
    for (const auto& [name, n] : s.set_sizes) spdlog::info("set '{}': {} points", name, n);
    ppm::io::write_model(output, model);
    spdlog::info("model: {}", std::filesystem::absolute(output).string());
    if (!preview.empty()) write_preview(model, preview, argv[0]);
    return 0;
  });
}
