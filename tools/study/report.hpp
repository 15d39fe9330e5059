// The study table: one record per run; observed orders; CSV, JSON and a log-log SVG.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "study/measures.hpp"
#include "study/runner.hpp"
#include "study/sweep.hpp"

namespace ppm::study {

struct RunRecord {
  int id = 0;
  std::string dir;
  std::vector<std::string> values;  ///< parameter values as text, in Sweep::parameters order
  double refine_value = 0.0;        ///< numeric value of the refinement parameter (NaN if not)
  int group = 0;                    ///< runs with equal non-refinement parameters share a group
  std::string status = "ok";        ///< ok, pre failed (rc), solve failed (rc), timeout
  ChildResult pre, solve;
  double wall_seconds = 0.0;  ///< pre + solve
  double max_rss_mib = 0.0;   ///< max over pre and solve
  RunStats stats;
  std::vector<double> errors;  ///< one per ErrorSpec; NaN where not measured
};

/// Observed order of one error measure along the refinement parameter in one group.
struct Orders {
  std::string error;
  int group = 0;
  std::vector<double> pairwise;    ///< log(e_i/e_{i+1}) / log(h_i/h_{i+1}), coarse -> fine
  double fit = std::nan("");       ///< least-squares slope of log e against log h
  double fit_time = std::nan("");  ///< least-squares slope of log e against log wall time
  int points = 0;
};

std::vector<Orders> observed_orders(const Sweep& s, const std::vector<RunRecord>& runs);

std::string table_csv(const Sweep& s, const std::vector<RunRecord>& runs);
nlohmann::json table_json(const Sweep& s, const std::vector<RunRecord>& runs,
                          const std::vector<Orders>& orders);
/// One row per error measure: error against the refinement parameter and against wall
/// time, log-log, one line per group, with the fitted slopes in the legend.
std::string plot_svg(const Sweep& s, const std::vector<RunRecord>& runs,
                     const std::vector<Orders>& orders);

}  // namespace ppm::study
