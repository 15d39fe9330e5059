#include "post/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>

#include <spdlog/spdlog.h>

#include "common/cli.hpp"
#include "core/error.hpp"
#include "io/results_file.hpp"
#include "post/crack_path.hpp"
#include "post/load_curve.hpp"
#include "post/render_display.hpp"
#include "post/render_fields.hpp"
#include "post/render_figure.hpp"
#include "post/render_plot.hpp"

namespace ppm::post {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  if (!std::isfinite(v)) return "n/a";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

/// Markdown table cell: a '|' would end the cell.
std::string md_cell(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

const std::vector<double>* column(const io::History& h, const std::string& name) {
  auto it = h.scalars.find(name);
  return it == h.scalars.end() || it->second.empty() ? nullptr : &it->second;
}

double sum_of(const std::vector<double>* v) {
  if (!v) return kNaN;
  double s = 0.0;
  for (double x : *v) s += x;
  return s;
}

/// The page as blocks, emitted once as Markdown and once as HTML.
struct Row {
  std::string quantity, value, unit;
};
struct Block {
  enum Kind { heading, paragraph, table, figure } kind;
  std::string text;       ///< heading / paragraph text, figure caption
  std::string file;       ///< figure file
  std::string vector;     ///< figure's SVG twin (may be empty)
  std::vector<Row> rows;  ///< table
};

std::string markdown_of(const std::string& title, const std::vector<Block>& blocks) {
  std::ostringstream os;
  os << "# " << title << "\n";
  for (const auto& b : blocks) {
    switch (b.kind) {
      case Block::heading:
        os << "\n## " << b.text << "\n";
        break;
      case Block::paragraph:
        os << "\n" << b.text << "\n";
        break;
      case Block::table:
        os << "\n| quantity | value | unit |\n|---|---:|---|\n";
        for (const auto& r : b.rows)
          os << "| " << md_cell(r.quantity) << " | " << md_cell(r.value) << " | " << md_cell(r.unit)
             << " |\n";
        break;
      case Block::figure:
        os << "\n![" << b.text << "](" << b.file << ")\n\n*" << b.text << "*"
           << (b.vector.empty() ? "" : " ([vector](" + b.vector + "))") << "\n";
        break;
    }
  }
  return os.str();
}

std::string html_of(const std::string& title, const std::vector<Block>& blocks) {
  std::ostringstream os;
  os << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
     << html_escape(title)
     << "</title>\n<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:0.2em 0.6em}"
        "td.v{text-align:right}img{max-width:100%}</style>\n</head>\n<body>\n<h1>"
     << html_escape(title) << "</h1>\n";
  for (const auto& b : blocks) {
    switch (b.kind) {
      case Block::heading:
        os << "<h2>" << html_escape(b.text) << "</h2>\n";
        break;
      case Block::paragraph:
        os << "<p>" << html_escape(b.text) << "</p>\n";
        break;
      case Block::table:
        os << "<table>\n<tr><th>quantity</th><th>value</th><th>unit</th></tr>\n";
        for (const auto& r : b.rows)
          os << "<tr><td>" << html_escape(r.quantity) << "</td><td class=\"v\">"
             << html_escape(r.value) << "</td><td>" << html_escape(r.unit) << "</td></tr>\n";
        os << "</table>\n";
        break;
      case Block::figure:
        os << "<figure><img src=\"" << html_escape(b.file) << "\" alt=\"" << html_escape(b.text)
           << "\"><figcaption>" << html_escape(b.text);
        if (!b.vector.empty()) os << " (<a href=\"" << html_escape(b.vector) << "\">vector</a>)";
        os << "</figcaption></figure>\n";
        break;
    }
  }
  os << "</body>\n</html>\n";
  return os.str();
}

}  // namespace

ReportNumbers report_numbers(const std::string& results) {
  io::ResultsReader r(results);
  const auto& m = r.model();
  const auto steps = r.steps();
  if (steps.empty()) throw InputError(results, "/steps: no output steps stored");
  const io::History h = r.history();
  ReportNumbers n;
  n.dim = m.points.dim;
  n.points = m.points.size();
  n.bonds = m.family.num_bonds() / 2;
  n.time_steps = h.rows();
  n.output_steps = static_cast<Index>(steps.size());
  n.last_step = steps.back();
  const io::StepData s = r.read_step(n.last_step);
  const auto* t = column(h, "time");
  n.final_time = t ? t->back() : s.time;
  n.wall_time = sum_of(column(h, "step_wall_time"));
  n.newton_mech = sum_of(column(h, "newton_iterations_mech"));
  n.newton_flow = sum_of(column(h, "newton_iterations_flow"));
  if (!h.reactions.empty()) {
    const LoadCurve c = load_curve_of(h, results);
    n.load_set = c.set;
    n.load_component = c.component;
    n.peak_load = c.peak_load();
    n.peak_displacement = c.peak_displacement();
  } else {
    n.peak_load = n.peak_displacement = kNaN;
  }
  const auto* d = column(h, "dissipated_energy_total");
  n.final_dissipation = d ? d->back() : kNaN;
  if (const auto* e = column(h, "water_mass_balance_error")) {
    n.max_mass_balance_error = 0.0;
    for (double x : *e) n.max_mass_balance_error = std::max(n.max_mass_balance_error, std::abs(x));
  } else {
    n.max_mass_balance_error = kNaN;
  }
  const std::vector<std::uint8_t>& broken = s.broken.empty() ? m.family.precut : s.broken;
  if (broken.empty()) {
    n.broken_bonds = n.precut_bonds = -1;
    n.crack_size = kNaN;
    return n;
  }
  const StepCracks sc = analyse_step(m, broken, s.step, s.time);
  n.broken_bonds = sc.broken_bonds;
  n.precut_bonds = sc.precut_bonds;
  n.crack_size = sc.growth_size();
  for (const auto& p : sc.paths) n.tips.insert(n.tips.end(), p.tips.begin(), p.tips.end());
  return n;
}

ReportResult write_report(const ReportOptions& o) {
  if (o.output_dir.empty()) throw InputError("ppm-post", "report: -o/--output is required");
  ReportResult result;
  result.numbers = report_numbers(o.results);
  const ReportNumbers& n = result.numbers;
  io::ResultsReader reader(o.results);
  const io::History h = reader.history();
  const io::StepData last = reader.read_step(n.last_step);
  std::error_code ec;
  fs::create_directories(o.output_dir, ec);
  if (ec) throw InputError(o.output_dir, "cannot create output folder: " + ec.message());
  const fs::path dir(o.output_dir);
  const std::string stem = fs::path(o.results).stem().string();
  const int dim = n.dim;
  auto hu = [&](const std::string& c) {
    const std::string u = history_unit(c, dim);
    return u.empty() ? std::string("-") : u;
  };

  // Key numbers.
  std::vector<Row> rows;
  rows.push_back({"dimension", std::to_string(dim), "-"});
  rows.push_back({"points", std::to_string(n.points), "-"});
  rows.push_back({"bonds", std::to_string(n.bonds), "-"});
  rows.push_back({"time steps", std::to_string(n.time_steps), "-"});
  rows.push_back({"output steps", std::to_string(n.output_steps), "-"});
  rows.push_back({"final time", num(n.final_time), "s"});
  rows.push_back({"wall time", num(n.wall_time), "s"});
  rows.push_back({"Newton iterations (mechanics)", num(n.newton_mech), "-"});
  if (std::isfinite(n.newton_flow))
    rows.push_back({"Newton iterations (flow)", num(n.newton_flow), "-"});
  const std::string load_label = n.load_set.empty()
                                     ? std::string("none")
                                     : n.load_set + ", " + std::string(1, "xyz"[n.load_component]);
  rows.push_back({"peak load (" + load_label + ")", num(n.peak_load), hu("reaction/")});
  rows.push_back({"displacement at peak load", num(n.peak_displacement), "m"});
  auto count = [](Index k) { return k < 0 ? std::string("n/a") : std::to_string(k); };
  rows.push_back({"broken bonds", count(n.broken_bonds), "-"});
  rows.push_back({"pre-cut bonds", count(n.precut_bonds), "-"});
  rows.push_back({"final dissipation", num(n.final_dissipation), hu("dissipated_energy_total")});
  rows.push_back({dim == 2 ? "crack length (new growth)" : "crack area (new growth)",
                  num(n.crack_size), dim == 2 ? "m" : "m^2"});
  for (std::size_t k = 0; k < n.tips.size(); ++k)
    rows.push_back(
        {"crack tip " + std::to_string(k + 1), num(n.tips[k][0]) + ", " + num(n.tips[k][1]), "m"});
  if (std::isfinite(n.max_mass_balance_error))
    rows.push_back({"max water mass balance error", num(n.max_mass_balance_error), "kg"});

  std::vector<Block> blocks;
  char when[160];
  std::snprintf(when, sizeof when, "Maps and crack numbers at output step %lld (t = %s s).",
                static_cast<long long>(n.last_step), num(last.time).c_str());
  blocks.push_back({Block::paragraph,
                    "Results file: " + fs::absolute(o.results).string() + " (ppm " +
                        reader.model().ppm_version + "). " + when,
                    "",
                    "",
                    {}});
  if (last.broken.empty())
    blocks.push_back({Block::paragraph,
                      "Step " + std::to_string(n.last_step) +
                          " stores no bond flags: the broken-bond and crack numbers count the "
                          "pre-cut bonds only.",
                      "",
                      "",
                      {}});
  blocks.push_back({Block::heading, "Key numbers", "", "", {}});
  blocks.push_back({Block::table, "", "", "", rows});

  // One X display for every figure (each renderer reuses it).
  DisplayGuard display(1200, 900, o.force_xvfb);
  auto add_figure = [&](const std::string& file, const std::string& caption,
                        const std::string& vector) {
    blocks.push_back({Block::figure, caption, file, vector, {}});
    result.figures.push_back({file, caption});
    if (!vector.empty()) result.vectors.push_back(vector);
  };
  auto missing = [&](const std::string& what) {
    blocks.push_back({Block::paragraph, what, "", "", {}});
    result.missing.push_back(what);
  };

  blocks.push_back({Block::heading, "Fields", "", "", {}});
  const bool can_deform = o.deformed && last.fields.count("displacement");
  char magn[64];
  std::snprintf(magn, sizeof magn, ", deformed x%g", o.scale);
  const std::string config = can_deform ? std::string(magn) : std::string(", reference");
  auto field_map = [&](const std::string& field, const std::string& file,
                       const std::string& units) {
    RenderOptions r;
    r.results = {o.results};
    r.field = field;
    r.steps = std::to_string(n.last_step);
    r.deformed = can_deform;
    r.scale = o.scale;
    r.units = units;
    r.output = (dir / file).string();
    r.title = stem + ": " + field + config;
    if (field == "pressure") r.colormap = "coolwarm";
    render_figure(r);
    add_figure(file,
               field + " at t = " + num(last.time) + " s (step " + std::to_string(n.last_step) +
                   config + ")",
               "");
  };
  if (last.fields.count("damage"))
    field_map("damage", "damage.png", "");
  else
    missing("Damage map: /steps/" + std::to_string(n.last_step) + "/damage is not stored.");
  if (last.fields.count("pressure")) field_map("pressure", "pressure.png", "kPa");

  auto plot = [&](const std::string& x, const std::vector<std::string>& y, const std::string& name,
                  const std::string& title, bool with_svg, const std::string& ylabel = "") {
    PlotOptions p;
    p.ylabel = ylabel;
    p.results = {o.results};
    p.x = x;
    p.y = y;
    p.title = title;
    p.width = 800, p.height = 500;
    p.output = (dir / (name + ".png")).string();
    render_plot(p);
    std::string svg;
    if (with_svg) {
      p.output = (dir / (name + ".svg")).string();
      render_plot(p);
      svg = name + ".svg";
    }
    add_figure(name + ".png", title, svg);
  };
  if (!n.load_set.empty()) {
    const LoadCurve c = load_curve_of(h, o.results);
    const std::string ycol = "reaction/" + c.set + ":" + std::string(1, "xyz"[c.component]);
    plot(c.u_column, {ycol}, "load_curve",
         "Load curve: reaction of " + c.set + " against its mean displacement (peak " +
             num(n.peak_load) + " " + hu("reaction/") + " at " + num(n.peak_displacement) + " m)",
         true);
  } else {
    missing("Load curve: /history/reaction holds no displacement-controlled set.");
  }
  if (column(h, "dissipated_energy_total"))
    plot("time", {"dissipated_energy_total"}, "dissipation", "Dissipated energy against time",
         true);
  else
    missing("Dissipation: /history/dissipated_energy_total is not stored.");

  blocks.push_back({Block::heading, "History", "", "", {}});
  std::vector<std::string> newton;
  for (const char* c : {"newton_iterations_mech", "newton_iterations_flow"})
    if (column(h, c)) newton.push_back(c);
  if (!newton.empty())
    plot("step", newton, "newton", "Newton iterations per time step", false,
         "Newton iterations [-]");
  else
    missing("Newton iterations: not in /history.");
  if (column(h, "step_wall_time"))
    plot("step", {"step_wall_time"}, "step_time", "Wall time per time step", false);
  else
    missing("Step wall time: /history/step_wall_time is not stored.");
  if (column(h, "water_mass_balance_error"))
    plot("step", {"water_mass_balance_error"}, "mass_balance",
         "Water mass balance error per time step", false);
  else
    missing("Water mass balance error: not in /history (a run without flow).");

  const std::string title = "ppm run report: " + stem;
  result.markdown = (dir / "report.md").string();
  result.html = (dir / "report.html").string();
  cli::write_text_atomic(result.markdown, markdown_of(title, blocks));
  cli::write_text_atomic(result.html, html_of(title, blocks));
  spdlog::info("wrote {} and report.html ({} figures)", fs::absolute(result.markdown).string(),
               result.figures.size());
  return result;
}

}  // namespace ppm::post
