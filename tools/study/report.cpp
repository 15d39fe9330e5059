// Study table, orders and the SVG figure (see report.hpp).
#include "study/report.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace ppm::study {

namespace {

std::string num(double x, int precision = 8) {
  if (!std::isfinite(x)) return "";
  std::ostringstream os;
  os.precision(precision);
  os << x;
  return os.str();
}

nlohmann::json jnum(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json();
}

/// Least-squares slope of log y against log x over finite positive pairs (NaN if < 2).
double loglog_slope(const std::vector<double>& x, const std::vector<double>& y, int* used) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!(x[k] > 0) || !(y[k] > 0) || !std::isfinite(x[k]) || !std::isfinite(y[k])) continue;
    const double lx = std::log(x[k]), ly = std::log(y[k]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly, ++n;
  }
  if (used) *used = n;
  if (n < 2) return std::nan("");
  const double den = n * sxx - sx * sx;
  return std::abs(den) < 1e-300 ? std::nan("") : (n * sxy - sx * sy) / den;
}

/// Runs of a group sorted coarse -> fine.
std::vector<const RunRecord*> sorted_group(const Sweep& s, const std::vector<RunRecord>& runs,
                                           int group) {
  std::vector<const RunRecord*> g;
  for (const auto& r : runs)
    if (r.group == group) g.push_back(&r);
  std::stable_sort(g.begin(), g.end(), [&](const RunRecord* a, const RunRecord* b) {
    return s.finest_largest ? a->refine_value < b->refine_value : a->refine_value > b->refine_value;
  });
  return g;
}

int group_count(const std::vector<RunRecord>& runs) {
  int n = 0;
  for (const auto& r : runs) n = std::max(n, r.group + 1);
  return n;
}

}  // namespace

std::vector<Orders> observed_orders(const Sweep& s, const std::vector<RunRecord>& runs) {
  std::vector<Orders> out;
  for (std::size_t e = 0; e < s.errors.size(); ++e)
    for (int g = 0; g < group_count(runs); ++g) {
      const auto rs = sorted_group(s, runs, g);
      Orders o;
      o.error = s.errors[e].name;
      o.group = g;
      std::vector<double> h, t, err;
      for (const auto* r : rs) {
        if (r->status != "ok") continue;
        h.push_back(r->refine_value);
        t.push_back(r->wall_seconds);
        err.push_back(r->errors[e]);
      }
      for (std::size_t k = 0; k + 1 < h.size(); ++k) {
        const bool ok =
            err[k] > 0 && err[k + 1] > 0 && h[k] > 0 && h[k + 1] > 0 && h[k] != h[k + 1];
        o.pairwise.push_back(ok ? std::log(err[k] / err[k + 1]) / std::log(h[k] / h[k + 1])
                                : std::nan(""));
      }
      o.fit = loglog_slope(h, err, &o.points);
      o.fit_time = loglog_slope(t, err, nullptr);
      out.push_back(o);
    }
  return out;
}

std::string table_csv(const Sweep& s, const std::vector<RunRecord>& runs) {
  std::ostringstream os;
  os << "run,group";
  for (const auto& p : s.parameters) os << "," << p.key;
  os << ",status,wall_s,pre_wall_s,solve_wall_s,solve_user_s,max_rss_mib,steps,newton_mech,"
        "newton_flow,broken_bonds,water_balance,peak_load,end_time";
  for (const auto& e : s.errors) os << "," << e.name;
  os << "\n";
  for (const auto& r : runs) {
    os << r.id << "," << r.group;
    for (const auto& v : r.values) os << "," << v;
    os << "," << r.status << "," << num(r.wall_seconds, 6) << "," << num(r.pre.wall_seconds, 6)
       << "," << num(r.solve.wall_seconds, 6) << "," << num(r.solve.user_seconds, 6) << ","
       << num(r.max_rss_mib, 6) << "," << r.stats.steps << "," << r.stats.newton_mech << ","
       << r.stats.newton_flow << "," << num(r.stats.broken_bonds) << ","
       << num(r.stats.water_balance, 4) << "," << num(r.stats.peak_load, 10) << ","
       << num(r.stats.end_time, 10);
    for (double e : r.errors) os << "," << num(e, 8);
    os << "\n";
  }
  return os.str();
}

nlohmann::json table_json(const Sweep& s, const std::vector<RunRecord>& runs,
                          const std::vector<Orders>& orders) {
  using nlohmann::json;
  json j{{"study", s.name},
         {"sweep", s.file},
         {"scene", s.scene},
         {"refine", s.refine},
         {"finest", s.finest_largest ? "largest" : "smallest"},
         {"threads", s.threads}};
  j["parameters"] = json::array();
  for (const auto& p : s.parameters) j["parameters"].push_back(p.key);
  j["errors"] = json::array();
  for (const auto& e : s.errors) j["errors"].push_back({{"name", e.name}, {"kind", e.kind}});
  j["runs"] = json::array();
  for (const auto& r : runs) {
    json jr{{"run", r.id},
            {"group", r.group},
            {"dir", r.dir},
            {"status", r.status},
            {"wall_s", r.wall_seconds},
            {"pre_wall_s", r.pre.wall_seconds},
            {"solve_wall_s", r.solve.wall_seconds},
            {"solve_user_s", r.solve.user_seconds},
            {"max_rss_mib", r.max_rss_mib},
            {"steps", r.stats.steps},
            {"newton_mech", r.stats.newton_mech},
            {"newton_flow", r.stats.newton_flow},
            {"broken_bonds", r.stats.broken_bonds},
            {"water_balance", r.stats.water_balance},
            {"peak_load", jnum(r.stats.peak_load)},
            {"end_time", r.stats.end_time}};
    for (std::size_t k = 0; k < s.parameters.size(); ++k)
      jr["values"][s.parameters[k].key] = r.values[k];
    for (std::size_t k = 0; k < s.errors.size(); ++k)
      jr["error"][s.errors[k].name] = jnum(r.errors[k]);
    j["runs"].push_back(jr);
  }
  j["orders"] = json::array();
  for (const auto& o : orders) {
    json a = json::array();
    for (double p : o.pairwise) a.push_back(jnum(p));
    j["orders"].push_back({{"error", o.error},
                           {"group", o.group},
                           {"pairwise", a},
                           {"fit", jnum(o.fit)},
                           {"fit_against_wall_time", jnum(o.fit_time)},
                           {"points", o.points}});
  }
  return j;
}

namespace {

struct Axis {
  double lo = 0, hi = 1;  ///< log10 range
  void fit(const std::vector<double>& v) {
    double a = 1e300, b = -1e300;
    for (double x : v)
      if (x > 0 && std::isfinite(x)) a = std::min(a, std::log10(x)), b = std::max(b, std::log10(x));
    if (a > b) a = 0, b = 1;
    lo = std::floor(a + 1e-9);
    hi = std::ceil(b - 1e-9);
    if (hi <= lo) hi = lo + 1;
  }
};

std::string esc(const std::string& t) {
  std::string o;
  for (char c : t) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

}  // namespace

std::string plot_svg(const Sweep& s, const std::vector<RunRecord>& runs,
                     const std::vector<Orders>& orders) {
  const int pw = 380, ph = 280, ml = 70, mr = 20, mt = 40, mb = 50;
  const int rows = static_cast<int>(s.errors.size());
  const int W = 2 * (ml + pw + mr), H = rows * (mt + ph + mb);
  std::ostringstream os;
  os << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
     << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
        "fill=\"white\"/>\n";
  const int groups = group_count(runs);
  for (int e = 0; e < rows; ++e)
    for (int panel = 0; panel < 2; ++panel) {
      const int x0 = panel * (ml + pw + mr) + ml, y0 = e * (mt + ph + mb) + mt;
      std::vector<double> xs, ys;
      for (const auto& r : runs) {
        if (r.status != "ok" || !(r.errors[e] > 0)) continue;
        xs.push_back(panel == 0 ? r.refine_value : r.wall_seconds);
        ys.push_back(r.errors[e]);
      }
      Axis ax, ay;
      ax.fit(xs);
      ay.fit(ys);
      auto X = [&](double v) { return x0 + pw * (std::log10(v) - ax.lo) / (ax.hi - ax.lo); };
      auto Y = [&](double v) { return y0 + ph - ph * (std::log10(v) - ay.lo) / (ay.hi - ay.lo); };
      os << "<rect x=\"" << x0 << "\" y=\"" << y0 << "\" width=\"" << pw << "\" height=\"" << ph
         << "\" fill=\"none\" stroke=\"black\"/>\n";
      for (double d = ax.lo; d <= ax.hi + 1e-9; d += 1) {
        const double px = x0 + pw * (d - ax.lo) / (ax.hi - ax.lo);
        os << "<line x1=\"" << px << "\" y1=\"" << y0 << "\" x2=\"" << px << "\" y2=\"" << y0 + ph
           << "\" stroke=\"#ddd\"/>\n<text x=\"" << px << "\" y=\"" << y0 + ph + 16
           << "\" text-anchor=\"middle\">1e" << d << "</text>\n";
      }
      for (double d = ay.lo; d <= ay.hi + 1e-9; d += 1) {
        const double py = y0 + ph - ph * (d - ay.lo) / (ay.hi - ay.lo);
        os << "<line x1=\"" << x0 << "\" y1=\"" << py << "\" x2=\"" << x0 + pw << "\" y2=\"" << py
           << "\" stroke=\"#ddd\"/>\n<text x=\"" << x0 - 6 << "\" y=\"" << py + 4
           << "\" text-anchor=\"end\">1e" << d << "</text>\n";
      }
      os << "<text x=\"" << x0 + pw / 2 << "\" y=\"" << y0 + ph + 36 << "\" text-anchor=\"middle\">"
         << esc(panel == 0 ? s.refine : "wall time [s]") << "</text>\n";
      os << "<text x=\"" << x0 + pw / 2 << "\" y=\"" << y0 - 12
         << "\" text-anchor=\"middle\" font-weight=\"bold\">" << esc(s.name) << ": "
         << esc(s.errors[e].name)
         << (panel == 0 ? " against " + esc(s.refine) : " against wall time") << "</text>\n";
      for (int g = 0; g < groups; ++g) {
        const auto rs = sorted_group(s, runs, g);
        const char* col = kColours[g % 6];
        std::ostringstream pts;
        int np = 0;
        for (const auto* r : rs) {
          if (r->status != "ok" || !(r->errors[e] > 0)) continue;
          const double xv = panel == 0 ? r->refine_value : r->wall_seconds;
          if (!(xv > 0)) continue;
          pts << X(xv) << "," << Y(r->errors[e]) << " ";
          os << "<circle cx=\"" << X(xv) << "\" cy=\"" << Y(r->errors[e]) << "\" r=\"3.5\" fill=\""
             << col << "\"/>\n";
          ++np;
        }
        if (np >= 2)
          os << "<polyline points=\"" << pts.str() << "\" fill=\"none\" stroke=\"" << col
             << "\" stroke-width=\"1.5\"/>\n";
        for (const auto& o : orders)
          if (o.group == g && o.error == s.errors[e].name) {
            const double slope = panel == 0 ? o.fit : o.fit_time;
            os << "<text x=\"" << x0 + 8 << "\" y=\"" << y0 + 16 + 14 * g << "\" fill=\"" << col
               << "\">group " << g << ": slope " << num(slope, 3) << "</text>\n";
          }
      }
    }
  os << "</svg>\n";
  return os.str();
}

}  // namespace ppm::study
