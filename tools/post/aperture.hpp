// Aperture at fracture points (design §6.2) and profiles along extracted crack paths.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "post/crack_path.hpp"

namespace ppm::post {

/// Damage (38) of the first and second row of points next to a straight lattice crack
/// (a plane between two lattice rows normal to an axis) when only crossing bonds break:
/// the fraction of the stencil's offsets o with o_n >= 1 and o_n >= 2.
std::array<double, 2> straight_crack_row_damage(int dim, double horizon_ratio);

/// Default fracture-point threshold phi_cr(m): the midpoint of the two row damages
/// (design §6.2: 2D 0.21, 0.30, ... for m = 2, 3, ...).
double default_damage_threshold(int dim, double horizon_ratio);

/// Damage (38) with equal point volumes: broken (or pre-cut) bonds / family size.
std::vector<double> damage_from_bonds(const discretization::Family& family,
                                      const std::vector<std::uint8_t>& broken);

struct ApertureOptions {
  double threshold = -1.0;  ///< phi_cr; negative = default_damage_threshold(dim, m)
  bool paper = false;       ///< the paper's (43)-(44) instead of the normal opening
};

struct ApertureField {
  double threshold = 0.0;
  std::vector<double> damage;       ///< [N]
  std::vector<double> aperture;     ///< [N] [m]; NaN where not a fracture point
  std::vector<double> normal;       ///< [N*dim] estimated crack normal (0 where none)
  std::vector<Index> broken_count;  ///< [N] broken bonds used per point
  Index fracture_points = 0;
};

/// Aperture per point. A fracture point has damage >= phi_cr and at least one broken
/// bond. Default (design §6.2): the crack normal n is the mean direction of its broken
/// bonds' xi_hat (they all point across the crack; where they point both ways, |mean| <
/// 0.3 per bond, the principal direction of sum xi_hat (x) xi_hat), and the aperture the
/// mean over those bonds of the displacement jump (u_j - u_i) . n sign(xi . n) (bonds with
/// xi . n = 0 skipped): a uniform opening w across the crack gives w. `paper`: (43)-(44)
/// with c = |y| cos(psi) - |xi|, psi the angle between y = xi + eta and xi, averaged over
/// the broken bonds. `broken` holds the per-bond flags (pre-cut bonds count as broken
/// too); `damage` may be empty (then computed from the bonds). `displacement` is [N*dim].
ApertureField compute_aperture(const discretization::Points& points,
                               const discretization::Family& family,
                               const discretization::FamilyOptions& family_options,
                               const std::vector<std::uint8_t>& broken,
                               const std::vector<double>& displacement,
                               const std::vector<double>& damage, double horizon,
                               const ApertureOptions& options = {});

struct ProfileSample {
  double s = 0.0;  ///< arclength along the branch [m]
  Vec3 x{};
  double aperture = 0.0;           ///< NaN where no fracture point is near
  double fracture_pressure = 0.0;  ///< NaN where none (or no field)
  Index points = 0;                ///< fracture points that contributed
};

/// Profile along a polyline, sampled every `step` of arclength: Gaussian-weighted mean
/// (sigma = radius/2, cut at radius) of the aperture, and of the fracture pressure when
/// `fracture_pressure` is non-empty, over the fracture points within `radius`.
std::vector<ProfileSample> aperture_profile(const Polyline& path,
                                            const discretization::Points& points,
                                            const ApertureField& field,
                                            const std::vector<double>& fracture_pressure,
                                            double step, double radius);

}  // namespace ppm::post
