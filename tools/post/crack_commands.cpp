// crack-path, aperture, compare: crack geometry from broken bonds (design §6.2), aperture
// at fracture points and profiles along the cracks, comparison with references.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "common/cli.hpp"
#include "core/error.hpp"
#include "io/results_file.hpp"
#include "post/aperture.hpp"
#include "post/commands.hpp"
#include "post/compare.hpp"
#include "post/crack_path.hpp"
#if PPM_POST_VTK
#include "post/render_figure.hpp"
#endif

namespace ppm::post {

namespace {

void emit(const std::string& output, const std::string& text) {
  if (output.empty() || output == "-") {
    std::cout << text;
  } else {
    cli::write_text_atomic(output, text);
    spdlog::info("wrote {}", std::filesystem::absolute(output).string());
  }
}

std::string num(double x) {
  std::ostringstream os;
  os.precision(12);
  os << x;
  return os.str();
}

/// The requested step (default: the last stored one); InputError when absent.
Index pick_step(const io::ResultsReader& r, const std::string& file, Index requested) {
  const auto steps = r.steps();
  if (steps.empty()) throw InputError(file, "/steps: no output steps stored");
  if (requested < 0) return steps.back();
  for (Index s : steps)
    if (s == requested) return s;
  throw InputError(file, "/steps/" + std::to_string(requested) + ": no such output step (" +
                             std::to_string(steps.front()) + " .. " + std::to_string(steps.back()) +
                             ")");
}

/// Broken flags of a step; pre-cut bonds only when the step stores none.
std::vector<std::uint8_t> broken_of(const io::StepData& s, const io::Model& m,
                                    const std::string& file) {
  if (!s.broken.empty()) return s.broken;
  if (m.family.precut.empty())
    throw InputError(file, "/steps/" + std::to_string(s.step) + "/broken: not stored");
  spdlog::warn("{}: step {} stores no bond flags; using the pre-cut bonds only", file, s.step);
  return m.family.precut;
}

discretization::FamilyOptions family_options(const io::Model& m) {
  discretization::FamilyOptions fo;
  fo.horizon_ratio = m.horizon / m.points.spacing;
  fo.periodic = m.periodic;
  fo.period = m.period;
  return fo;
}

StepCracks cracks_at(const io::ResultsReader& r, const std::string& file, Index step,
                     const ExtractOptions& eo) {
  const auto s = r.read_step(step);
  return analyse_step(r.model(), broken_of(s, r.model(), file), s.step, s.time, eo);
}

std::vector<Vec3> growth_tips(const StepCracks& sc) {
  std::vector<Vec3> t;
  for (const auto& p : sc.paths) t.insert(t.end(), p.tips.begin(), p.tips.end());
  return t;
}

}  // namespace

Command add_crack_path(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "crack-path",
      "crack paths (2D polylines) or surfaces (3D) from broken bonds: JSON, CSV, tips over time");
  struct Opts {
    std::string path, output, csv, tips;
    Index step = -1;
    bool no_geometry = false;
    double spur = 0.0;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("results", o->path, "results.h5")->required();
  sub->add_option("--step", o->step, "output step (default: the last)");
  sub->add_option("-o,--output", o->output, "JSON file (default: stdout)");
  sub->add_option("--csv", o->csv, "CSV of the branch vertices (2D) or surfaces (3D)");
  sub->add_option("--tips", o->tips, "CSV of the crack tips (2D) or areas (3D) at every step");
  sub->add_option("--spur", o->spur, "prune branches shorter than this [m] (default: horizon)");
  sub->add_flag("--no-geometry", o->no_geometry, "JSON without vertex lists");
  return {sub, [o]() {
            io::ResultsReader r(o->path);
            ExtractOptions eo;
            eo.spur_length = o->spur;
            const Index step = pick_step(r, o->path, o->step);
            const StepCracks sc = cracks_at(r, o->path, step, eo);
            nlohmann::json j = to_json(sc, !o->no_geometry);
            j["file"] = o->path;
            if (!o->tips.empty()) {
              std::ostringstream os;
              const int dim = r.model().points.dim;
              os << (dim == 2 ? "step,time,crack,tip,x,y,length\n" : "step,time,crack,area\n");
              nlohmann::json hist = nlohmann::json::array();
              for (Index k : r.steps()) {
                const StepCracks s = cracks_at(r, o->path, k, eo);
                nlohmann::json row{{"step", k}, {"time", s.time}, {"size", s.growth_size()}};
                row["tips"] = nlohmann::json::array();
                for (std::size_t c = 0; c < s.paths.size(); ++c)
                  for (std::size_t t = 0; t < s.paths[c].tips.size(); ++t) {
                    const auto& p = s.paths[c].tips[t];
                    os << k << "," << num(s.time) << "," << c << "," << t << "," << num(p[0]) << ","
                       << num(p[1]) << "," << num(s.paths[c].length) << "\n";
                    row["tips"].push_back({p[0], p[1]});
                  }
                for (std::size_t c = 0; c < s.surfaces.size(); ++c)
                  os << k << "," << num(s.time) << "," << c << "," << num(s.surfaces[c].area)
                     << "\n";
                hist.push_back(row);
              }
              j["history"] = hist;
              emit(o->tips, os.str());
            }
            if (!o->csv.empty()) emit(o->csv, to_csv(sc));
            emit(o->output, j.dump(1) + "\n");
            return 0;
          }};
}

Command add_aperture(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "aperture", "aperture at fracture points (CSV) and profiles along the extracted cracks");
  struct Opts {
    std::string path, output, profile;
    Index step = -1;
    double threshold = -1.0;
    bool paper = false;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("results", o->path, "results.h5")->required();
  sub->add_option("--step", o->step, "output step (default: the last)");
  sub->add_option("-o,--output", o->output, "CSV of the fracture points (default: stdout)");
  sub->add_option("--profile", o->profile,
                  "CSV profile along every crack branch: arclength, aperture, fracture_pressure");
  sub->add_option("--threshold", o->threshold,
                  "fracture-point damage phi_cr (default: phi_cr(m) of the lattice, design 6.2)");
  sub->add_flag("--paper", o->paper, "the paper's per-bond aperture (43)-(44)");
  return {sub, [o]() {
            io::ResultsReader r(o->path);
            const auto& m = r.model();
            const int dim = m.points.dim;
            const Index step = pick_step(r, o->path, o->step);
            const auto s = r.read_step(step);
            auto it = s.fields.find("displacement");
            if (it == s.fields.end())
              throw InputError(o->path, "/steps/" + std::to_string(step) +
                                            "/displacement: not stored (needed for apertures)");
            const auto broken = broken_of(s, m, o->path);
            std::vector<double> damage;
            if (auto d = s.fields.find("damage"); d != s.fields.end()) damage = d->second.values;
            std::vector<double> pf;
            if (auto p = s.fields.find("fracture_pressure"); p != s.fields.end())
              pf = p->second.values;
            ApertureOptions ao;
            ao.threshold = o->threshold;
            ao.paper = o->paper;
            const ApertureField f = compute_aperture(m.points, m.family, family_options(m), broken,
                                                     it->second.values, damage, m.horizon, ao);
            spdlog::info("step {}: {} fracture points (phi_cr = {:.4f})", step, f.fracture_points,
                         f.threshold);
            std::ostringstream os;
            os << "point,x,y" << (dim == 3 ? ",z" : "") << ",damage,aperture"
               << (pf.empty() ? "" : ",fracture_pressure") << "\n";
            for (Index i = 0; i < m.points.size(); ++i) {
              if (!std::isfinite(f.aperture[i])) continue;
              os << i;
              for (int a = 0; a < dim; ++a) os << "," << num(m.points.x[i * dim + a]);
              os << "," << num(f.damage[i]) << "," << num(f.aperture[i]);
              if (!pf.empty()) os << "," << num(pf[i]);
              os << "\n";
            }
            emit(o->output, os.str());
            if (!o->profile.empty()) {
              if (dim != 2) throw InputError(o->path, "--profile: 2D models only");
              const StepCracks sc = analyse_step(m, broken, s.step, s.time);
              std::ostringstream ps;
              ps << "crack,branch,arclength,x,y,aperture,fracture_pressure,points\n";
              const double d = m.points.spacing;
              for (std::size_t c = 0; c < sc.paths.size(); ++c)
                for (std::size_t b = 0; b < sc.paths[c].branches.size(); ++b)
                  for (const auto& q : aperture_profile(sc.paths[c].branches[b], m.points, f, pf,
                                                        0.5 * d, std::max(d, 0.5 * m.horizon)))
                    ps << c << "," << b << "," << num(q.s) << "," << num(q.x[0]) << ","
                       << num(q.x[1]) << "," << num(q.aperture) << "," << num(q.fracture_pressure)
                       << "," << q.points << "\n";
              emit(o->profile, ps.str());
            }
            return 0;
          }};
}

Command add_compare(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "compare",
      "crack path against a reference (CSV polyline or results.h5) and load curve against a "
      "reference CSV (JSON)");
  struct Opts {
    std::string path, reference, load_curve, set, output, png;
    Index step = -1, reference_step = -1;
    int component = -1;
    bool include_precut = false, abs = false;
    double sample = 0.0, load_scale = 1.0, displacement_scale = 1.0;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("results", o->path, "results.h5")->required();
  sub->add_option("--reference", o->reference, "reference crack path: CSV x,y[,z] or results.h5");
  sub->add_option("--step", o->step, "output step of results (default: the last)");
  sub->add_option("--reference-step", o->reference_step,
                  "output step of a reference results.h5 (default: the last)");
  sub->add_flag("--include-precut", o->include_precut,
                "count the pre-cut cracks as part of the path (both files)");
  sub->add_option("--sample", o->sample, "sampling step of the distances [m] (default d/20)");
  sub->add_option("--load-curve", o->load_curve, "reference load curve CSV: displacement,load");
  sub->add_option("--set", o->set, "node set of the load curve (default: the one that moves most)");
  sub->add_option("--component", o->component, "0 = x, 1 = y, 2 = z (default: largest reaction)");
  sub->add_option("--load-scale", o->load_scale, "factor applied to the reference loads");
  sub->add_option("--displacement-scale", o->displacement_scale,
                  "factor applied to the reference displacements");
  sub->add_flag("--abs", o->abs, "compare magnitudes |load| against |displacement|");
  sub->add_option("-o,--output", o->output, "JSON file (default: stdout)");
#if PPM_POST_VTK
  sub->add_option("--png", o->png,
                  "draw the run's path (black) and the reference (magenta) over the damage map");
#endif
  return {sub, [o]() {
            if (o->reference.empty() && o->load_curve.empty())
              throw InputError(o->path, "compare: give --reference and/or --load-curve");
            if (!o->png.empty() && o->reference.empty())
              throw InputError(o->path, "compare --png: draws crack paths, give --reference");
            io::ResultsReader r(o->path);
            const auto& m = r.model();
            nlohmann::json j{{"file", o->path}};
            if (!o->reference.empty()) {
              const StepCracks sc = cracks_at(r, o->path, pick_step(r, o->path, o->step), {});
              if (sc.dim != 2) throw InputError(o->path, "compare --reference: 2D paths only");
              std::vector<Polyline> ref;
              const std::string ext = std::filesystem::path(o->reference).extension().string();
              if (ext == ".h5" || ext == ".hdf5") {
                io::ResultsReader rr(o->reference);
                const StepCracks rs =
                    cracks_at(rr, o->reference, pick_step(rr, o->reference, o->reference_step), {});
                ref = growth_lines(rs, o->include_precut);
                // A reference run's tips are its free ends: put them last.
                for (auto& l : ref) {
                  const auto tips = growth_tips(rs);
                  double df = 1e300, db = 1e300;
                  for (const auto& t : tips) {
                    auto dd = [](const Vec3& a, const Vec3& b) {
                      return std::hypot(a[0] - b[0], a[1] - b[1]);
                    };
                    df = std::min(df, dd(t, l.vertices.front()));
                    db = std::min(db, dd(t, l.vertices.back()));
                  }
                  if (df < db) std::reverse(l.vertices.begin(), l.vertices.end());
                }
              } else {
                ref = read_polyline_csv(o->reference);
              }
              const auto lines = growth_lines(sc, o->include_precut);
              if (lines.empty()) throw InputError(o->path, "compare: no crack growth found");
              const double step = o->sample > 0 ? o->sample : m.points.spacing / 20.0;
              const auto c = compare_paths(lines, growth_tips(sc), ref, step);
              j["path"] = {{"step", sc.step},
                           {"reference", o->reference},
                           {"hausdorff", c.hausdorff},
                           {"mean_deviation", c.mean_deviation},
                           {"max_deviation", c.max_deviation},
                           {"length", c.length},
                           {"reference_length", c.reference_length},
                           {"length_ratio", c.length_ratio},
                           {"tip_distance", c.tip_distance}};
#if PPM_POST_VTK
              if (!o->png.empty()) {
                RenderOptions ro;
                ro.results = {o->path};
                ro.field = "damage";
                ro.steps = std::to_string(sc.step);
                ro.output = o->png;
                char title[160];
                std::snprintf(title, sizeof title,
                              "crack path vs reference: Hausdorff %.3g m, tip distance %.3g m",
                              c.hausdorff, c.tip_distance);
                ro.title = title;
                auto add = [&](const std::vector<Polyline>& ls, const std::array<double, 3>& rgb,
                               const std::string& label) {
                  for (std::size_t k = 0; k < ls.size(); ++k) {
                    Overlay ov;
                    ov.vertices = ls[k].vertices;
                    ov.color = rgb;
                    ov.label = k == 0 ? label : std::string();
                    ro.overlays.push_back(std::move(ov));
                  }
                };
                add(ref, {1.0, 0.0, 1.0}, "reference");
                add(lines, {0.0, 0.0, 0.0}, "run");
                const RenderResult rr = render_figure(ro);
                const PanelInfo& p = rr.panels.at(0);
                j["figure"] = {{"file", o->png},
                               {"size", {rr.width, rr.height}},
                               {"world", p.world},
                               {"pixel", p.pixel}};
              }
#endif
            }
            if (!o->load_curve.empty()) {
              const auto h = r.history();
              if (h.reactions.empty())
                throw InputError(o->path, "/history/reaction: no displacement-controlled set");
              std::string set = o->set;
              if (set.empty()) {
                double best = -1.0;
                for (const auto& [name, v] : h.reactions)
                  for (int c = 0; c < h.dim; ++c) {
                    auto col = h.scalars.find("mean_displacement_" + name + "_" + "xyz"[c]);
                    if (col == h.scalars.end()) continue;
                    for (double x : col->second)
                      if (std::abs(x) > best) best = std::abs(x), set = name;
                  }
                if (set.empty()) set = h.reactions.begin()->first;
              }
              auto it = h.reactions.find(set);
              if (it == h.reactions.end())
                throw InputError(o->path, "/history/reaction/" + set + ": no such set");
              int comp = o->component;
              if (comp < 0) {
                double best = -1;
                for (int c = 0; c < h.dim; ++c)
                  for (Index k = 0; k < h.rows(); ++k)
                    if (std::abs(it->second[k * h.dim + c]) > best)
                      best = std::abs(it->second[k * h.dim + c]), comp = c;
              }
              if (comp >= h.dim) throw InputError(o->path, "--component: must be < dimension");
              const std::string ucol = "mean_displacement_" + set + "_" + "xyz"[comp];
              auto u = h.scalars.find(ucol);
              if (u == h.scalars.end())
                throw InputError(o->path, "/history/" + ucol + ": not in the results");
              Curve run;
              for (Index k = 0; k < h.rows(); ++k) {
                run.x.push_back(o->abs ? std::abs(u->second[k]) : u->second[k]);
                const double f = it->second[k * h.dim + comp];
                run.y.push_back(o->abs ? std::abs(f) : f);
              }
              Curve ref = read_curve_csv(o->load_curve);
              for (std::size_t k = 0; k < ref.x.size(); ++k) {
                ref.x[k] *= o->displacement_scale;
                ref.y[k] *= o->load_scale;
                if (o->abs) ref.x[k] = std::abs(ref.x[k]), ref.y[k] = std::abs(ref.y[k]);
              }
              const auto c = [&] {
                try {
                  return compare_curves(run, ref);
                } catch (const InputError& e) {  // compare_curves knows no file names
                  const std::string msg = e.diagnostics().at(0).message;
                  const bool run_side = run.x.size() < 2 || msg.find("the run") != msg.npos;
                  throw InputError(run_side ? o->path : o->load_curve, msg);
                }
              }();
              j["load_curve"] = {{"set", set},
                                 {"component", std::string(1, "xyz"[comp])},
                                 {"reference", o->load_curve},
                                 {"peak_load", c.peak},
                                 {"peak_displacement", c.peak_x},
                                 {"reference_peak_load", c.ref_peak},
                                 {"reference_peak_displacement", c.ref_peak_x},
                                 {"peak_ratio", c.peak_ratio},
                                 {"rms_difference", c.rms_difference},
                                 {"relative_rms", c.relative_rms},
                                 {"max_difference", c.max_difference},
                                 {"common_range", {c.x_min, c.x_max}},
                                 {"samples", c.samples}};
            }
            emit(o->output, j.dump(1) + "\n");
            return 0;
          }};
}

}  // namespace ppm::post
