// What ppm-study reads back from one run's results.h5: its error measures and its
// Newton statistics.
#pragma once

#include <limits>
#include <string>

#include "study/sweep.hpp"

namespace ppm::study {

struct RunStats {
  long steps = 0;              ///< history rows (accepted time steps)
  long newton_mech = 0;        ///< sum of mechanical Newton iterations
  long newton_flow = 0;        ///< sum of flow Newton iterations
  double broken_bonds = 0.0;   ///< at the last step
  double water_balance = 0.0;  ///< max |water_mass_balance_error| over the run
  double peak_load = std::numeric_limits<double>::quiet_NaN();  ///< max |reaction| [N/m in 2D]
  double end_time = 0.0;           ///< time the run reached (history's last row) [s]
  double dissipated_energy = 0.0;  ///< dissipated_energy_total at the last step [J/m in 2D]
  /// Fracture flow at the last output step (-1 / NaN when `fracture_pressure` or
  /// `aperture` is not stored): number of fracture points (finite fracture pressures),
  /// the range of their pressures [Pa] and the largest aperture [m].
  long fracture_points = -1;
  double fracture_pressure_min = std::numeric_limits<double>::quiet_NaN();
  double fracture_pressure_max = std::numeric_limits<double>::quiet_NaN();
  double max_aperture = std::numeric_limits<double>::quiet_NaN();
};

/// Newton statistics, fracture-flow numbers and the peak load (of `set`/`component`, defaults as
/// ppm-post load-curve: the set that moves most and its largest component) of a results file.
RunStats read_stats(const std::string& results, const std::string& set, int component);

/// Terzaghi pressure error at the last output step: max over points outside the drained
/// set of |p - p_series(z, t)| / p0, with the series of oracles.md (K_v = K + 4G/3,
/// 1/M = phi/K_w, c = (k/mu) K_v M/(K_v + M), p0 = q M/(K_v + M)); z is the last
/// coordinate, h = (lowest z of the drained set) - base.
double terzaghi_error(const std::string& results, const ErrorSpec& e);

/// max_i |f_i - exact(t, x_i)| / max_i |exact| at the last output step.
double field_error(const std::string& results, const ErrorSpec& e);

/// max_i |f_i - f_ref,i| / max_i |f_ref,i| of field `e.field`, column `e.component`, at the
/// last output steps of `results` and `reference` (field_finest). InputError when the two
/// runs have different point counts or end times (not the same lattice or horizon).
double field_difference(const std::string& results, const std::string& reference,
                        const ErrorSpec& e);

}  // namespace ppm::study
