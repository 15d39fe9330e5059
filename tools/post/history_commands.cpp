// info, load-curve, energy, history: text/CSV outputs from /history and /steps.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <spdlog/spdlog.h>

#include "common/cli.hpp"
#include "core/error.hpp"
#include "io/results_file.hpp"
#include "post/commands.hpp"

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

const std::vector<double>& column(const io::History& h, const std::string& name,
                                  const std::string& file) {
  auto it = h.scalars.find(name);
  if (it == h.scalars.end())
    throw InputError(file, "/history/" + name + ": not in the results (run without it?)");
  return it->second;
}

}  // namespace

Command add_info(CLI::App& app) {
  auto* sub = app.add_subcommand("info", "summary of a results file: model, steps, history");
  auto path = std::make_shared<std::string>();
  sub->add_option("results", *path, "results.h5")->required();
  return {sub, [path]() {
            io::ResultsReader r(*path);
            const auto& m = r.model();
            const auto steps = r.steps();
            const auto h = r.history();
            std::ostringstream os;
            os << "file: " << *path << "\n"
               << "dimension: " << m.points.dim << "\npoints: " << m.points.size()
               << "\nbonds: " << m.family.num_bonds() << "\nspacing: " << m.points.spacing
               << "\nhorizon: " << m.horizon << "\nsets:";
            for (const auto& [name, idx] : m.sets) os << " " << name << "(" << idx.size() << ")";
            os << "\noutput steps: " << steps.size();
            if (!steps.empty()) os << " (" << steps.front() << " .. " << steps.back() << ")";
            os << "\nhistory rows: " << h.rows() << "\nhistory columns:";
            for (const auto& n : h.scalar_names) os << " " << n;
            for (const auto& [set, v] : h.reactions) os << " reaction/" << set;
            os << "\n";
            std::cout << os.str();
            return 0;
          }};
}

Command add_load_curve(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "load-curve", "reaction of a displacement-controlled set against its displacement (CSV)");
  struct Opts {
    std::string path, set, output;
    int component = -1;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("results", o->path, "results.h5")->required();
  sub->add_option("--set", o->set, "node set (default: the first reaction set)");
  sub->add_option("--component", o->component, "0 = x, 1 = y, 2 = z (default: largest)");
  sub->add_option("-o,--output", o->output, "CSV file (default: stdout)");
  return {sub, [o]() {
            io::ResultsReader r(o->path);
            const auto h = r.history();
            if (h.reactions.empty())
              throw InputError(o->path, "/history/reaction: no displacement-controlled set");
            // Default: the set that moves most (the loaded one, not the support).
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
            const int dim = h.dim;
            const auto& rv = it->second;
            const auto& t = column(h, "time", o->path);
            int comp = o->component;
            if (comp < 0) {
              double best = -1;
              for (int c = 0; c < dim; ++c) {
                double mx = 0;
                for (Index k = 0; k < h.rows(); ++k) mx = std::max(mx, std::abs(rv[k * dim + c]));
                if (mx > best) best = mx, comp = c;
              }
            }
            if (comp >= dim) throw InputError(o->path, "--component: must be < dimension");
            // The set's mean displacement per row is a history column written by
            // ppm-solve for every reaction set.
            const std::string ucol = "mean_displacement_" + set + "_" + "xyz"[comp];
            const auto& u = column(h, ucol, o->path);
            std::ostringstream os;
            os.precision(10);
            os << "time,displacement_"
               << "xyz"[comp] << ",reaction_"
               << "xyz"[comp] << "\n";
            for (Index k = 0; k < h.rows(); ++k)
              os << t[k] << "," << u[k] << "," << rv[k * dim + comp] << "\n";
            emit(o->output, os.str());
            return 0;
          }};
}

Command add_energy(CLI::App& app) {
  auto* sub = app.add_subcommand("energy",
                                 "external work, stored and dissipated energy against time (CSV)");
  auto o = std::make_shared<std::pair<std::string, std::string>>();
  sub->add_option("results", o->first, "results.h5")->required();
  sub->add_option("-o,--output", o->second, "CSV file (default: stdout)");
  return {sub, [o]() {
            io::ResultsReader r(o->first);
            const auto h = r.history();
            const auto& t = column(h, "time", o->first);
            const auto& d = column(h, "dissipated_energy_total", o->first);
            const auto& w = column(h, "external_work", o->first);
            const auto& e = column(h, "stored_energy", o->first);
            std::ostringstream os;
            os.precision(10);
            os << "time,external_work,stored_energy,dissipated_energy,balance_error\n";
            for (Index k = 0; k < h.rows(); ++k)
              os << t[k] << "," << w[k] << "," << e[k] << "," << d[k] << "," << (w[k] - e[k] - d[k])
                 << "\n";
            emit(o->second, os.str());
            return 0;
          }};
}

Command add_history(CLI::App& app) {
  auto* sub = app.add_subcommand("history", "every /history column as CSV");
  auto o = std::make_shared<std::pair<std::string, std::string>>();
  sub->add_option("results", o->first, "results.h5")->required();
  sub->add_option("-o,--output", o->second, "CSV file (default: stdout)");
  return {sub, [o]() {
            io::ResultsReader r(o->first);
            const auto h = r.history();
            std::ostringstream os;
            os.precision(10);
            bool first = true;
            for (const auto& n : h.scalar_names) os << (first ? "" : ",") << n, first = false;
            for (const auto& [set, v] : h.reactions)
              for (int c = 0; c < h.dim; ++c)
                os << ",reaction_" << set << "_"
                   << "xyz"[c];
            os << "\n";
            for (Index k = 0; k < h.rows(); ++k) {
              first = true;
              for (const auto& n : h.scalar_names)
                os << (first ? "" : ",") << h.scalars.at(n)[k], first = false;
              for (const auto& [set, v] : h.reactions)
                for (int c = 0; c < h.dim; ++c) os << "," << v[k * h.dim + c];
              os << "\n";
            }
            emit(o->second, os.str());
            return 0;
          }};
}

Command add_diff(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "diff",
      "compare two results files: steps, every field, bond flags and history; exit 0 when "
      "they agree within --rtol (default: bitwise), 1 when they differ");
  struct Opts {
    std::string a, b;
    double rtol = 0.0;
  };
  auto o = std::make_shared<Opts>();
  sub->add_option("a", o->a, "results.h5")->required();
  sub->add_option("b", o->b, "results.h5")->required();
  sub->add_option("--rtol", o->rtol, "relative tolerance (to each array's max |value|)");
  return {sub, [o]() {
            io::ResultsReader ra(o->a), rb(o->b);
            int differences = 0;
            auto report = [&](const std::string& what, const std::vector<double>& x,
                              const std::vector<double>& y) {
              if (x.size() != y.size()) {
                std::cout << what << ": lengths differ (" << x.size() << " vs " << y.size()
                          << ")\n";
                ++differences;
                return;
              }
              double scale = 0.0, diff = 0.0;
              bool bitwise = true;
              for (std::size_t k = 0; k < x.size(); ++k) {
                scale = std::max(scale, std::abs(x[k]));
                const double d = std::abs(x[k] - y[k]);
                if (!(x[k] == y[k]) && !(std::isnan(x[k]) && std::isnan(y[k]))) {
                  bitwise = false;
                  diff = std::max(diff, std::isfinite(d) ? d : HUGE_VAL);
                }
              }
              const bool ok = bitwise || (o->rtol > 0 && diff <= o->rtol * scale);
              if (!ok) {
                std::cout << what << ": max |difference| " << diff << " (max |value| " << scale
                          << ")\n";
                ++differences;
              }
            };
            if (ra.steps() != rb.steps()) {
              std::cout << "stored steps differ\n";
              ++differences;
            } else {
              for (Index k : ra.steps()) {
                const auto sa = ra.read_step(k), sb = rb.read_step(k);
                if (sa.broken != sb.broken) {
                  std::cout << "step " << k << ": broken-bond sets differ\n";
                  ++differences;
                }
                for (const auto& [name, f] : sa.fields) {
                  auto it = sb.fields.find(name);
                  if (it == sb.fields.end()) {
                    std::cout << "step " << k << ": field " << name << " only in " << o->a << "\n";
                    ++differences;
                    continue;
                  }
                  report("step " + std::to_string(k) + " " + name, f.values, it->second.values);
                }
              }
            }
            const auto ha = ra.history(), hb = rb.history();
            for (const auto& [name, col] : ha.scalars) {
              if (name == "step_wall_time") continue;  // wall time is never reproducible
              auto it = hb.scalars.find(name);
              if (it == hb.scalars.end()) {
                std::cout << "history " << name << " only in " << o->a << "\n";
                ++differences;
                continue;
              }
              report("history " + name, col, it->second);
            }
            for (const auto& [set, col] : ha.reactions) {
              auto it = hb.reactions.find(set);
              if (it == hb.reactions.end()) {
                std::cout << "history reaction/" << set << " only in " << o->a << "\n";
                ++differences;
                continue;
              }
              report("history reaction/" + set, col, it->second);
            }
            std::cout << (differences == 0 ? "identical" : "different") << " ("
                      << (o->rtol > 0 ? "rtol " + std::to_string(o->rtol) : std::string("bitwise"))
                      << ")\n";
            return differences == 0 ? 0 : 1;
          }};
}

}  // namespace ppm::post
