#include "post/vtk_commands.hpp"

#include <filesystem>
#include <memory>

#include <spdlog/spdlog.h>

#include "core/error.hpp"
#include "io/results_file.hpp"
#include "post/crack_path.hpp"
#include "post/render_figure.hpp"
#include "post/render_plot.hpp"
#include "post/report.hpp"
#include "post/vtk_export.hpp"

namespace ppm::post {

namespace {

Command add_vtk(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "vtk",
      "VTK XML output: .vtu per step + .pvd, broken bonds and pre-cut cracks as .vtp, "
      "and an XDMF sidecar (.xmf) for opening results.h5 in ParaView");
  struct Opts {
    std::string path, out, steps = "all";
    bool deformed = false, no_xdmf = false;
    double scale = 1.0;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("results", o->path, "results.h5")->required();
  sub->add_option("-o,--output", o->out, "output folder (created when missing)")->required();
  sub->add_flag("--deformed", o->deformed, "points at x + scale * displacement");
  sub->add_option("--scale", o->scale, "displacement magnification with --deformed")
      ->check(CLI::PositiveNumber);
  sub->add_option("--steps", o->steps, "all (default), last, or a list: 0,10,20");
  sub->add_flag("--no-xdmf", o->no_xdmf, "skip the XDMF sidecar");
  return {sub, [o]() {
            VtkExportOptions opt;
            opt.deformed = o->deformed;
            opt.scale = o->scale;
            opt.xdmf = !o->no_xdmf;
            {
              io::ResultsReader r(o->path);
              opt.steps = parse_steps(o->steps, r.steps(), o->path);
            }
            const auto summary = export_vtk(o->path, o->out, opt);
            spdlog::info("wrote {} files for {} step(s) into {}", summary.files.size(),
                         summary.steps.size(), std::filesystem::absolute(o->out).string());
            return 0;
          }};
}

Command add_render(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "render",
      "off-screen contour map of a field to PNG (several steps or files as panels (a), (b), ...)");
  struct Opts {
    RenderOptions r;
    Index step = -1;
    std::vector<double> range, clip, size, window;
    std::vector<std::string> threshold;
    double threshold_max = std::numeric_limits<double>::infinity();
    std::vector<std::string> crack_paths, crack_labels;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("results", o->r.results, "results.h5 (several: one panel row per file)")
      ->required();
  sub->add_option("--labels", o->r.labels,
                  "name of each results file in its panels' labels, in order");
  sub->add_option("--field", o->r.field,
                  "damage (default), pressure, suction, saturation, dissipated_energy, "
                  "aperture, fracture_pressure, u_x, u_y, u_z, u_mag, name:k");
  auto* step = sub->add_option("--step", o->step, "one output step (default: the last)");
  sub->add_option("--steps", o->r.steps, "several steps as panels: a,b,c (or all, last)")
      ->excludes(step);
  sub->add_flag("--deformed", o->r.deformed, "draw on the deformed configuration");
  sub->add_option("--scale", o->r.scale, "displacement magnification (the paper uses 50)")
      ->check(CLI::PositiveNumber);
  sub->add_option("-o,--output", o->r.output, "PNG file")->required();
  sub->add_option("--title", o->r.title, "figure title");
  sub->add_option("--range", o->range, "colour range: LO HI (display units)")->expected(2);
  sub->add_option("--units", o->r.units, "display unit: kPa, MPa (pressure), mm, um, kJ/m^3");
  sub->add_option("--colormap", o->r.colormap, "rainbow (default), viridis, coolwarm, gray");
  sub->add_option("--size", o->size, "panel size in pixels: W H (default 800 600)")->expected(2);
  sub->add_option("--columns", o->r.columns, "panels per row (default: up to 4 in one row)");
  sub->add_option("--point-size", o->r.point_size, "glyph side in lattice spacings (default 1)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--azimuth", o->r.azimuth, "3D camera azimuth [deg] (default 30)");
  sub->add_option("--elevation", o->r.elevation, "3D camera elevation [deg] (default 20)");
  sub->add_option("--zoom", o->r.zoom, "3D camera zoom (default 1)")->check(CLI::PositiveNumber);
  sub->add_option("--threshold", o->threshold,
                  "FIELD MIN: draw only points with FIELD >= MIN (e.g. damage 0.3)")
      ->expected(2);
  sub->add_option("--threshold-max", o->threshold_max, "upper bound of --threshold");
  sub->add_option("--clip", o->clip,
                  "OX OY OZ NX NY NZ: remove the half-space the normal points into")
      ->expected(6);
  sub->add_option("--window", o->window,
                  "XMIN XMAX YMIN YMAX [m]: draw only this part of a 2D model (a zoom)")
      ->expected(4);
  sub->add_option("--crack-paths", o->crack_paths,
                  "results.h5 files whose grown crack paths (last step) are drawn over every "
                  "panel, one colour each (2D)");
  sub->add_option("--crack-labels", o->crack_labels,
                  "legend names of the --crack-paths files (default: their folders' names)");
  sub->add_flag("--xvfb", o->r.force_xvfb, "always render in a private Xvfb");
  return {
      sub, [o]() {
        RenderOptions r = o->r;
        if (!o->crack_labels.empty() && o->crack_labels.size() != o->crack_paths.size())
          throw InputError("ppm-post", "--crack-labels: one label per --crack-paths file (" +
                                           std::to_string(o->crack_paths.size()) + "), got " +
                                           std::to_string(o->crack_labels.size()));
        // One colour per file, readable over the rainbow map and on the white label band.
        static constexpr std::array<std::array<double, 3>, 6> palette{{{0.0, 0.0, 0.0},
                                                                       {1.0, 0.0, 1.0},
                                                                       {1.0, 0.5, 0.0},
                                                                       {0.0, 0.7, 0.0},
                                                                       {0.6, 0.3, 0.0},
                                                                       {0.5, 0.5, 0.5}}};
        for (std::size_t k = 0; k < o->crack_paths.size(); ++k) {
          const std::string& path = o->crack_paths[k];
          io::ResultsReader rr(path);
          const auto steps = rr.steps();
          if (steps.empty()) throw InputError(path, "/steps: no output steps stored");
          const io::StepData s = rr.read_step(steps.back());
          const auto& broken = s.broken.empty() ? rr.model().family.precut : s.broken;
          if (broken.empty())
            throw InputError(path, "/steps/" + std::to_string(s.step) + "/broken: not stored");
          const StepCracks sc = analyse_step(rr.model(), broken, s.step, s.time);
          const auto lines = growth_lines(sc, false);
          const std::string label =
              o->crack_labels.empty()
                  ? std::filesystem::absolute(path).parent_path().filename().string()
                  : o->crack_labels[k];
          if (lines.empty()) spdlog::warn("{}: no crack growth at its last step", path);
          for (std::size_t q = 0; q < lines.size(); ++q) {
            Overlay ov;
            ov.vertices = lines[q].vertices;
            ov.color = palette[k % palette.size()];
            ov.label = q == 0 ? label : std::string();
            r.overlays.push_back(std::move(ov));
          }
        }
        if (o->step >= 0) r.steps = std::to_string(o->step);
        if (o->range.size() == 2) {
          if (!(o->range[1] > o->range[0])) throw InputError("ppm-post", "--range: need LO < HI");
          r.range = std::make_pair(o->range[0], o->range[1]);
        }
        if (o->window.size() == 4) {
          if (!(o->window[1] > o->window[0] && o->window[3] > o->window[2]))
            throw InputError("ppm-post", "--window: need XMIN < XMAX and YMIN < YMAX");
          r.window = std::array<double, 4>{o->window[0], o->window[1], o->window[2], o->window[3]};
        }
        if (o->size.size() == 2) {
          if (o->size[0] < 64 || o->size[1] < 64)
            throw InputError("ppm-post", "--size: panels must be at least 64 x 64 pixels");
          r.panel_width = static_cast<int>(o->size[0]);
          r.panel_height = static_cast<int>(o->size[1]);
        }
        if (o->threshold.size() == 2) {
          r.threshold_field = o->threshold[0];
          try {
            r.threshold_min = std::stod(o->threshold[1]);
          } catch (const std::exception&) {
            throw InputError("ppm-post", "--threshold: '" + o->threshold[1] + "' is not a number");
          }
          r.threshold_max = o->threshold_max;
        }
        if (o->clip.size() == 6) {
          std::array<double, 6> c;
          std::copy(o->clip.begin(), o->clip.end(), c.begin());
          if (c[3] == 0.0 && c[4] == 0.0 && c[5] == 0.0)
            throw InputError("ppm-post", "--clip: the normal must not be zero");
          r.clip = c;
        }
        render_figure(r);
        return 0;
      }};
}

Command add_plot(CLI::App& app) {
  auto* sub =
      app.add_subcommand("plot", "line plot of /history columns to vector SVG/PDF (gl2ps) or PNG");
  auto o = std::make_shared<PlotOptions>();
  auto size = std::make_shared<std::vector<int>>();
  sub->add_option("results", o->results, "results.h5 (several: one line per file)")->required();
  sub->add_option("--labels", o->labels, "legend name of each results file, in order");
  sub->add_option("--x", o->x, "x column (default: time)");
  sub->add_option("--y", o->y, "y column(s): a history column or reaction/<set>:<c>")->required();
  sub->add_option("-o,--output", o->output, "curve.svg | curve.pdf | curve.png")->required();
  sub->add_option("--title", o->title, "plot title");
  sub->add_option("--xlabel", o->xlabel, "x-axis title (default: column [unit])");
  sub->add_option("--ylabel", o->ylabel, "y-axis title (default: column [unit])");
  sub->add_option("--x-scale", o->x_factor, "multiply x by this (e.g. 1000 for mm)");
  sub->add_option("--y-scale", o->y_factor, "multiply y by this (e.g. -1)");
  sub->add_option("--size", *size, "W H in pixels (default 800 600)")->expected(2);
  sub->add_flag("--xvfb", o->force_xvfb, "always render in a private Xvfb");
  return {sub, [o, size]() {
            PlotOptions p = *o;
            if (size->size() == 2) p.width = (*size)[0], p.height = (*size)[1];
            render_plot(p);
            return 0;
          }};
}

Command add_report(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "report",
      "one page per run (report.md + report.html) with the field maps, load curve, "
      "dissipation, history plots and the key numbers, rendered off-screen");
  auto o = std::make_shared<ReportOptions>();
  sub->add_option("results", o->results, "results.h5")->required();
  sub->add_option("-o,--output", o->output_dir, "output folder (created when missing)")->required();
  sub->add_flag("--deformed", o->deformed, "field maps on the deformed configuration");
  sub->add_option("--scale", o->scale, "displacement magnification (the paper uses 50)")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--xvfb", o->force_xvfb, "always render in a private Xvfb");
  return {sub, [o]() {
            write_report(*o);
            return 0;
          }};
}

}  // namespace

std::vector<Command> add_vtk_commands(CLI::App& app) {
  std::vector<Command> out;
  out.push_back(add_vtk(app));
  out.push_back(add_render(app));
  out.push_back(add_plot(app));
  out.push_back(add_report(app));
  return out;
}

}  // namespace ppm::post
