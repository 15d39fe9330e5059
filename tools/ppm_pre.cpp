// ppm-pre SCENE.yaml [-o model.h5]: the scene's geometry section -> model.h5 (design §5):
// uniform mixed points, node sets, boundary layers, families with pre-cut bonds.
#include <CLI/CLI.hpp>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "common/cli.hpp"
#include "config.hpp"
#include "io/model_file.hpp"
#include "io/scene.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/resources.hpp"
#if PPM_WITH_GEOMETRY
#include "geometry/cad_backend.hpp"
#endif

int main(int argc, char** argv) {
  CLI::App app{
      "ppm-pre: builds model.h5 (points, node sets, layers, families, pre-cut bonds) "
      "from a scene's geometry section.\nExit codes: 0 success, 2 bad input."};
  std::string scene_path, output = "model.h5";
  int verbose = 0, quiet = 0;
  app.add_option("scene", scene_path, "scene file (YAML, SI units)")->required();
  app.add_option("-o,--output", output, "model file")->capture_default_str();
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
    return 0;
  });
}
