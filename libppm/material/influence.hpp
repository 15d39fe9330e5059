// Influence functions omega(|xi|; delta) (the paper's omega in (7), (8), (10), (20)).
#pragma once

#include <cmath>

namespace ppm::material {

enum class Influence {
  constant,  ///< omega = 1
  linear,    ///< omega = 1 - r/delta (conical)
  gaussian,  ///< omega = exp(-(r/delta)^2 * 4): smooth, decays to e^-4 at the horizon
};

/// omega for bond length r and horizon delta (r <= delta within a family).
inline double influence(Influence kind, double r, double delta) {
  switch (kind) {
    case Influence::constant:
      return 1.0;
    case Influence::linear:
      return 1.0 - r / delta;
    case Influence::gaussian: {
      const double q = r / delta;
      return std::exp(-4.0 * q * q);
    }
  }
  return 1.0;
}

}  // namespace ppm::material
