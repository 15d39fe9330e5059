// Aperture at fracture points (see aperture.hpp).
#include "post/aperture.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <limits>

#include "core/error.hpp"

namespace ppm::post {

std::array<double, 2> straight_crack_row_damage(int dim, double horizon_ratio) {
  const auto stencil = discretization::family_stencil(dim, horizon_ratio);
  if (stencil.empty()) throw InputError("", "straight_crack_row_damage: empty stencil");
  // A point of row r sits (r - 1/2) d below the crack; its bond with offset o crosses
  // when o_n >= r (normal axis = the last one).
  double first = 0, second = 0;
  for (const auto& o : stencil) {
    first += o[dim - 1] >= 1 ? 1.0 : 0.0;
    second += o[dim - 1] >= 2 ? 1.0 : 0.0;
  }
  const double n = static_cast<double>(stencil.size());
  return {first / n, second / n};
}

double default_damage_threshold(int dim, double horizon_ratio) {
  const auto r = straight_crack_row_damage(dim, horizon_ratio);
  return 0.5 * (r[0] + r[1]);
}

std::vector<double> damage_from_bonds(const discretization::Family& family,
                                      const std::vector<std::uint8_t>& broken) {
  const Index n = family.num_points();
  std::vector<double> phi(static_cast<std::size_t>(n), 0.0);
  for (Index i = 0; i < n; ++i) {
    const Index nb = family.end(i) - family.begin(i);
    if (nb == 0) continue;
    Index k = 0;
    for (Index b = family.begin(i); b < family.end(i); ++b)
      k += (broken[b] || (!family.precut.empty() && family.precut[b])) ? 1 : 0;
    phi[i] = static_cast<double>(k) / static_cast<double>(nb);
  }
  return phi;
}

ApertureField compute_aperture(const discretization::Points& points,
                               const discretization::Family& family,
                               const discretization::FamilyOptions& family_options,
                               const std::vector<std::uint8_t>& broken,
                               const std::vector<double>& displacement,
                               const std::vector<double>& damage, double horizon,
                               const ApertureOptions& options) {
  const int dim = points.dim;
  const Index n = points.size();
  if (broken.size() != family.neighbors.size())
    throw InputError("", "aperture: broken flags do not match the bonds");
  if (displacement.size() != static_cast<std::size_t>(n * dim))
    throw InputError("", "aperture: displacement must be [N x dim]");
  ApertureField f;
  f.threshold = options.threshold >= 0 ? options.threshold
                                       : default_damage_threshold(dim, horizon / points.spacing);
  f.damage = damage.empty() ? damage_from_bonds(family, broken) : damage;
  if (f.damage.size() != static_cast<std::size_t>(n))
    throw InputError("", "aperture: damage must be [N]");
  f.aperture.assign(static_cast<std::size_t>(n), std::numeric_limits<double>::quiet_NaN());
  f.normal.assign(static_cast<std::size_t>(n * dim), 0.0);
  f.broken_count.assign(static_cast<std::size_t>(n), 0);
  const auto resolved = discretization::resolved_options(points, family_options);
  auto is_broken = [&](Index b) {
    return broken[b] != 0 || (!family.precut.empty() && family.precut[b] != 0);
  };
  Index count = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : count)
  for (Index i = 0; i < n; ++i) {
    if (!(f.damage[i] >= f.threshold)) continue;
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Index nb = 0;
    for (Index b = family.begin(i); b < family.end(i); ++b) {
      if (!is_broken(b)) continue;
      Eigen::Vector3d xi = Eigen::Vector3d::Zero();
      discretization::bond_vector(points, resolved, i, family.neighbors[b], xi.data());
      xi.normalize();
      M += xi * xi.transpose();
      mean += xi;
      ++nb;
    }
    if (nb == 0) continue;
    Eigen::Vector3d nrm;
    if (mean.norm() >= 0.3 * static_cast<double>(nb)) {
      nrm = mean.normalized();
    } else {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
      nrm = es.eigenvectors().col(2);
    }
    double sum = 0;
    Index used = 0;
    for (Index b = family.begin(i); b < family.end(i); ++b) {
      if (!is_broken(b)) continue;
      const Index j = family.neighbors[b];
      Eigen::Vector3d xi = Eigen::Vector3d::Zero(), eta = Eigen::Vector3d::Zero();
      discretization::bond_vector(points, resolved, i, j, xi.data());
      for (int a = 0; a < dim; ++a) eta[a] = displacement[j * dim + a] - displacement[i * dim + a];
      if (options.paper) {
        // (43): c = |y| cos(psi) - |xi| = y . xi_hat - |xi|.
        const double r = xi.norm();
        sum += (xi + eta).dot(xi) / r - r;
        ++used;
      } else {
        const double side = xi.dot(nrm);
        if (std::abs(side) <= 1e-9 * xi.norm()) continue;
        sum += eta.dot(nrm) * (side > 0 ? 1.0 : -1.0);
        ++used;
      }
    }
    if (used == 0) continue;
    f.aperture[i] = sum / static_cast<double>(used);
    for (int a = 0; a < dim; ++a) f.normal[i * dim + a] = nrm[a];
    f.broken_count[i] = used;
    ++count;
  }
  f.fracture_points = count;
  return f;
}

std::vector<ProfileSample> aperture_profile(const Polyline& path,
                                            const discretization::Points& points,
                                            const ApertureField& field,
                                            const std::vector<double>& fracture_pressure,
                                            double step, double radius) {
  const int dim = points.dim;
  const auto& v = path.vertices;
  std::vector<ProfileSample> out;
  if (v.size() < 2 || !(step > 0)) return out;
  std::vector<Index> frac;
  for (Index i = 0; i < points.size(); ++i)
    if (std::isfinite(field.aperture[i])) frac.push_back(i);
  const double L = path.length();
  const Index ns = std::max<Index>(1, static_cast<Index>(std::ceil(L / step)));
  const double sigma2 = 0.25 * radius * radius;
  std::size_t seg = 1;
  double seg_start = 0;
  for (Index k = 0; k <= ns; ++k) {
    const double s = L * static_cast<double>(k) / static_cast<double>(ns);
    while (seg + 1 < v.size()) {
      double l = 0;
      for (int a = 0; a < 3; ++a) l += (v[seg][a] - v[seg - 1][a]) * (v[seg][a] - v[seg - 1][a]);
      l = std::sqrt(l);
      if (s <= seg_start + l) break;
      seg_start += l;
      ++seg;
    }
    double l = 0;
    for (int a = 0; a < 3; ++a) l += (v[seg][a] - v[seg - 1][a]) * (v[seg][a] - v[seg - 1][a]);
    l = std::sqrt(l);
    const double t = l > 0 ? std::clamp((s - seg_start) / l, 0.0, 1.0) : 0.0;
    ProfileSample p;
    p.s = s;
    for (int a = 0; a < 3; ++a) p.x[a] = v[seg - 1][a] + t * (v[seg][a] - v[seg - 1][a]);
    double sw = 0, sa = 0, swp = 0, sp = 0;
    for (Index i : frac) {
      double r2 = 0;
      for (int a = 0; a < dim; ++a) {
        const double dx = points.x[i * dim + a] - p.x[a];
        r2 += dx * dx;
      }
      if (r2 > radius * radius) continue;
      const double w = std::exp(-r2 / sigma2);
      sw += w;
      sa += w * field.aperture[i];
      ++p.points;
      if (!fracture_pressure.empty() && std::isfinite(fracture_pressure[i]))
        swp += w, sp += w * fracture_pressure[i];
    }
    p.aperture = sw > 0 ? sa / sw : std::numeric_limits<double>::quiet_NaN();
    p.fracture_pressure = swp > 0 ? sp / swp : std::numeric_limits<double>::quiet_NaN();
    out.push_back(p);
  }
  return out;
}

}  // namespace ppm::post
