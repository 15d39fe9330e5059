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

}  // namespace ppm::post
