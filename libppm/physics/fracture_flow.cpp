// Fracture flow (paper (55)-(62), (85), (96), (100)-(102); design §6.2, §6.3). The model,
// the residual and the coupling to the bulk are documented in fracture_flow.hpp.
//
// Notation per Gamma_flow bond b = (i -> j) of fracture point i (unknown f): wf_b = omega
// Kf_i^+ xi, hf_f = sum_Gamma V_j wf_b, zf_f = sum_Gamma omega V_j xi, wsf_f = sum_Gamma
// omega V_j, so d grad Phi_f,i / d p_f,j = V_j wf_b and d / d p_f,i = -hf_f. The tangent of
// the fracture rows follows the bulk's (flow.cpp): row f holds the own states of f and the
// reverse states of its Gamma neighbours.
#include "physics/fracture_flow.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <string>
#include <variant>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/error.hpp"

namespace ppm::physics {

namespace {

/// Records the smallest failing index, so that the point named in an error does not
/// depend on the thread count or schedule (integer atomic; issue 9, item 2).
inline void store_min(std::atomic<Index>& bad, Index i) {
  Index cur = bad.load();
  while ((cur < 0 || i < cur) && !bad.compare_exchange_weak(cur, i)) {
  }
}

inline int thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

template <int D>
inline double dot(const double* a, const double* b) {
  double s = 0.0;
  for (int k = 0; k < D; ++k) s += a[k] * b[k];
  return s;
}

struct Constants {
  double rho_w = 0.0;
  double mu = 0.0;
  double mobility = 0.0;  ///< k / mu (leak-off)
  double kw = 0.0;
  double gs = 0.0;
  material::Influence influence = material::Influence::constant;
  material::RetentionModel bulk_retention;
  bool bulk_saturated = true;
  material::RetentionModel retention;  ///< fracture space
  bool saturated = true;
  double suction_scale = 0.0;  ///< s_ref of `retention` [Pa] (0: none)
};

/// s_ref of a retention curve: van Genuchten s_a, Gardner 1/alpha, 0 when saturated.
double suction_scale_of(const material::RetentionModel& r) {
  if (const auto* vg = std::get_if<material::VanGenuchten>(&r)) return vg->air_entry;
  if (const auto* g = std::get_if<material::Gardner>(&r)) return 1.0 / g->alpha;
  return 0.0;
}

void fail(const std::string& what) {
  throw InputError("", "fracture flow: " + what);
}

}  // namespace

StraightCrackDamage straight_crack_row_damage(int dim, double horizon_ratio,
                                              material::Influence influence) {
  if (!valid_dimension(dim)) fail("dimension must be 2 or 3");
  if (!(horizon_ratio >= 1.0) || !std::isfinite(horizon_ratio)) {
    fail("horizon ratio must be at least 1");
  }
  const auto stencil = discretization::family_stencil(dim, horizon_ratio);
  double total = 0.0;
  std::int64_t reach = 0;
  for (const auto& o : stencil) {
    double l2 = 0.0;
    for (int a = 0; a < dim; ++a) l2 += static_cast<double>(o[a] * o[a]);
    total += material::influence(influence, std::sqrt(l2), horizon_ratio);
    reach = std::max(reach, o[dim - 1]);
  }
  StraightCrackDamage out;
  // Row r sits (r + 1/2) d below the crack: its bond with normal offset o crosses when
  // o >= r + 1.
  for (std::int64_t r = 0; r < reach; ++r) {
    double cut = 0.0;
    for (const auto& o : stencil) {
      if (o[dim - 1] < r + 1) continue;
      double l2 = 0.0;
      for (int a = 0; a < dim; ++a) l2 += static_cast<double>(o[a] * o[a]);
      cut += material::influence(influence, std::sqrt(l2), horizon_ratio);
    }
    out.rows.push_back(cut / total);
  }
  out.first_row = out.rows.empty() ? 0.0 : out.rows[0];
  out.second_row = out.rows.size() > 1 ? out.rows[1] : 0.0;
  return out;
}

double default_damage_threshold(int dim, double horizon_ratio, material::Influence influence) {
  const StraightCrackDamage s = straight_crack_row_damage(dim, horizon_ratio, influence);
  return 0.5 * (s.first_row + s.second_row);
}

double straight_crack_band_thickness(int dim, double horizon_ratio, material::Influence influence,
                                     double damage_threshold, double spacing) {
  const StraightCrackDamage s = straight_crack_row_damage(dim, horizon_ratio, influence);
  int rows = 0;
  for (const double v : s.rows) rows += v >= damage_threshold ? 1 : 0;
  return std::max(1, 2 * rows) * spacing;
}

struct FractureFlow::Impl {
  const discretization::Points& pts;
  const discretization::Family& fam;
  std::vector<Constants> mats;
  std::vector<std::int32_t> mat_of;
  FractureFlowOptions opt;
  discretization::FamilyOptions fam_opt;
  int dim = 2;
  Index n = 0;
  Index nb = 0;
  int nt = 1;
  double d = 0.0;
  double phi_cr = 0.0;
  double hb = 0.0;
  double leak_coef = 0.0;  ///< A / l_x = d^(dim-1) / (d/2) [m^(dim-2)]

  // Per bond, fixed.
  std::vector<double> xi, len, omega, grav;
  // Per point, fixed.
  std::vector<double> omega0;  ///< sum over all bonds of omega V_j
  std::vector<double> cst;     ///< cf_i / T_i = G_s 6 / (pi delta^(dim+2)) V_H / omega0_i

  // Bond state and fracture set.
  std::vector<std::uint8_t> broken;
  std::vector<double> dmg;
  std::vector<Index> fidx;  ///< [n] unknown or -1
  std::vector<Index> fpts;  ///< [P_f]
  std::vector<Index> created;
  std::vector<std::uint8_t> gflow, gforce, gload;
  std::vector<double> wf;           ///< [nb*dim] (Gamma bonds of fracture points)
  std::vector<double> hf, zf, wsf;  ///< [P_f*dim], [P_f*dim], [P_f]
  std::vector<double> af;           ///< [P_f] flow aperture
  Index version = 0;                ///< bumps when the fracture set changes

  // Per-call scratch.
  mutable std::vector<double> sf, dsf, tr, dtr, grad, rsum, div;  ///< per unknown
  mutable std::vector<double> qh;                                 ///< [nb]

  // Coupled pattern.
  mutable Index pattern_for = -1;
  mutable Index bulk_rows = -1;
  mutable Index exact_for = -1;  ///< pattern_builds when `pattern` was built
  mutable Index pattern_builds = 0;
  mutable linalg::CsrMatrix pattern;
  mutable linalg::CsrMatrix bulk_tan;
  /// linearize(): the fracture rows of the pattern alone (the bulk rows empty, so row
  /// n + f sits where fracture_rows() writes it), their values at the state, and the
  /// leak-off slopes dt dL/dp, dt dL/dp_f per unknown.
  mutable linalg::CsrMatrix frac_rows;
  mutable Index frac_rows_for = -1;
  mutable std::vector<double> lin_dw, lin_df;
  mutable Index lin_unknowns = -1;
  /// coupled_pattern(): over another bulk block, for the pattern build and block size.
  mutable linalg::CsrMatrix over_pattern;
  mutable Index over_for = -1, over_nnz = -1;
  mutable std::vector<Index> fadj_off, fadj;  ///< fracture 2 delta stencil (unknowns)
  mutable std::vector<std::vector<Index>> slot;
  mutable std::vector<std::vector<double>> rowbuf;

  Impl(const discretization::Points& p, const discretization::Family& f,
       std::vector<FlowMaterial> materials, std::vector<std::int32_t> mop, FractureFlowOptions o);

  Index pf() const { return static_cast<Index>(fpts.size()); }
  const Constants& mat(Index i) const { return mats[mat_of[i]]; }
  double scale(double a) const { return opt.scale == FractureScale::band ? a / hb : 1.0; }
  /// Fracture retention state at p_f and flow aperture a (FractureRetention): the curve at
  /// lambda p, its pressure derivatives times lambda.
  material::RetentionState fracture_state(const Constants& m, double p, double a) const {
    if (m.saturated) return {};
    const double lam = opt.retention_rule == FractureRetention::capillary && m.suction_scale > 0.0
                           ? a * m.suction_scale / (2.0 * opt.surface_tension)
                           : 1.0;
    material::RetentionState rs = material::evaluate(m.retention, lam * p);
    rs.d_saturation *= lam;
    rs.d_relative_permeability *= lam;
    return rs;
  }
  /// Crack normal at fracture point i from its broken bonds (header comment: their mean
  /// direction when they lie on one side, else the principal axis); false without any.
  bool crack_normal(Index i, Eigen::Vector3d& nrm) const {
    Eigen::Matrix3d mm = Eigen::Matrix3d::Zero();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Index nbk = 0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!broken[b]) continue;
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      for (int a = 0; a < dim; ++a) x[a] = xi[b * dim + a] / len[b];
      mm += x * x.transpose();
      mean += x;
      ++nbk;
    }
    if (nbk == 0) return false;
    if (mean.norm() >= 0.3 * static_cast<double>(nbk)) {
      nrm = mean.normalized();
    } else {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(mm);
      nrm = es.eigenvectors().col(2);
    }
    return true;
  }
  void update_damage();
  void grow_set();
  void rebuild_geometry();
  template <int D>
  void geometry_of(Index f);
  template <int D>
  void evaluate(const double* pfv) const;
  void evaluate_any(std::span<const double> pfv) const {
    if (dim == 2) {
      evaluate<2>(pfv.data());
    } else {
      evaluate<3>(pfv.data());
    }
  }
  void gather() const;
  void leak(Index f, double pw, double pfv, double& l, double& dl_dpw, double& dl_dpf) const;
  /// The fracture stencil (fadj) of the current set; pattern_builds counts its builds.
  void build_stencil() const;
  /// The coupled pattern over a bulk block pattern `bp` (N x N) and the fracture stencil.
  linalg::CsrMatrix coupled_over(const linalg::CsrMatrix& bp) const;
  /// build_stencil() and the exact coupled pattern over the bulk's 2 delta tangent pattern
  /// (built only when asked for: the 3D conductance preconditioner never needs it).
  void build_pattern(const Flow& bulk) const;
  template <int D>
  void fracture_rows(const double* pfv, const FlowStep& step, linalg::CsrMatrix& a) const;
  /// The fracture rows (frac_rows) and leak-off slopes (lin_dw, lin_df) at x.
  void fracture_block(std::span<const double> x, const FlowStep& step) const;
  /// `a` (the coupled pattern over bulk_block's) = bulk_block + leak-off + fracture rows.
  void couple_into(const linalg::CsrMatrix& bulk_block, linalg::CsrMatrix& a) const;
  void check(const Flow& bulk, std::span<const double> x, const FractureStep& fs) const;
};

FractureFlow::Impl::Impl(const discretization::Points& p, const discretization::Family& f,
                         std::vector<FlowMaterial> materials, std::vector<std::int32_t> mop,
                         FractureFlowOptions o)
    : pts(p), fam(f), mat_of(std::move(mop)), opt(std::move(o)) {
  dim = pts.dim;
  if (!valid_dimension(dim)) fail("dimension must be 2 or 3");
  n = pts.size();
  if (fam.num_points() != n) fail("family and points differ in size");
  nb = fam.num_bonds();
  if (static_cast<Index>(fam.reverse.size()) != nb) fail("family has no reverse-bond index");
  if (static_cast<Index>(mat_of.size()) != n) fail("material_of_point needs one entry per point");
  if (materials.empty()) fail("no material");
  for (const auto id : mat_of) {
    if (id < 0 || id >= static_cast<std::int32_t>(materials.size())) {
      fail("material index out of range");
    }
  }
  if (!(opt.horizon > 0.0)) fail("horizon must be positive");
  d = pts.spacing;
  if (!(d > 0.0)) fail("point spacing must be positive");
  if (!(opt.aperture_floor >= 0.0) || !std::isfinite(opt.aperture_floor)) {
    fail("aperture_floor must be non-negative");
  }
  if (!(opt.pinv_rcond > 0.0 && opt.pinv_rcond < 1.0)) fail("pinv_rcond must lie in (0, 1)");
  if (opt.retention) material::validate(*opt.retention);
  if (!(opt.surface_tension > 0.0) || !std::isfinite(opt.surface_tension)) {
    fail("surface_tension must be positive");
  }
  nt = std::max(1, opt.threads);
  fam_opt = discretization::resolved_options(pts, opt.family);
  const double delta = opt.horizon;
  const double ratio = delta / d;
  const material::Influence infl0 = materials.front().influence;
  phi_cr = opt.damage_threshold >= 0.0 ? opt.damage_threshold
                                       : default_damage_threshold(dim, ratio, infl0);
  if (!(phi_cr > 0.0 && phi_cr <= 1.0)) fail("damage threshold must lie in (0, 1]");
  hb = opt.band_thickness > 0.0 ? opt.band_thickness
                                : straight_crack_band_thickness(dim, ratio, infl0, phi_cr, d);
  leak_coef = std::pow(d, dim - 1) / (0.5 * d);
  for (const FlowMaterial& fm : materials) {
    if (!(fm.density > 0.0) || fm.density != materials.front().density) {
      fail("all materials must share one positive water density");
    }
    if (!(fm.viscosity > 0.0) || !std::isfinite(fm.viscosity)) fail("viscosity must be positive");
    if (!(fm.permeability >= 0.0) || !std::isfinite(fm.permeability)) {
      fail("permeability must be non-negative");
    }
    if (!(fm.bulk_modulus > 0.0) || !std::isfinite(fm.bulk_modulus)) {
      fail("water bulk modulus must be positive");
    }
    material::validate(fm.retention);
    Constants c;
    c.rho_w = fm.density;
    c.mu = fm.viscosity;
    c.mobility = fm.permeability / fm.viscosity;
    c.kw = fm.bulk_modulus;
    c.gs = fm.stabilization;
    c.influence = fm.influence;
    c.bulk_retention = fm.retention;
    c.bulk_saturated = material::is_saturated(fm.retention);
    c.retention = opt.retention ? *opt.retention : fm.retention;
    c.saturated = material::is_saturated(c.retention);
    c.suction_scale = suction_scale_of(c.retention);
    mats.push_back(c);
  }
  const double vh = dim == 2 ? std::numbers::pi * delta * delta
                             : 4.0 / 3.0 * std::numbers::pi * delta * delta * delta;
  xi.resize(nb * dim);
  len.resize(nb);
  omega.resize(nb);
  grav.resize(nb);
  omega0.assign(n, 0.0);
  cst.assign(n, 0.0);
  const double* vol = pts.volume.data();
  const double rg[3] = {mats.front().rho_w * opt.gravity[0], mats.front().rho_w * opt.gravity[1],
                        mats.front().rho_w * opt.gravity[2]};
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const Constants& m = mats[mat_of[i]];
    double w0 = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      double* x = xi.data() + b * dim;
      discretization::bond_vector(pts, fam_opt, i, j, x);
      double l2 = 0.0, g = 0.0;
      for (int a = 0; a < dim; ++a) {
        l2 += x[a] * x[a];
        g += rg[a] * x[a];
      }
      len[b] = std::sqrt(l2);
      omega[b] = material::influence(m.influence, len[b], delta);
      grav[b] = g;
      w0 += omega[b] * vol[j];
    }
    omega0[i] = w0;
    if (w0 > 0.0) {
      cst[i] = m.gs * 6.0 / (std::numbers::pi * std::pow(delta, dim + 2)) * vh / w0;
    }
  }
  broken.assign(nb, 0);
  if (static_cast<Index>(fam.precut.size()) == nb) {
    for (Index b = 0; b < nb; ++b) broken[b] = fam.precut[b] ? 1 : 0;
  }
  dmg.assign(n, 0.0);
  fidx.assign(n, -1);
  gflow.assign(nb, 0);
  gforce.assign(nb, 0);
  gload.assign(nb, 0);
  wf.assign(nb * dim, 0.0);
  qh.assign(nb, 0.0);
  update_damage();
  grow_set();
  rebuild_geometry();
}

void FractureFlow::Impl::update_damage() {
  const double* vol = pts.volume.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double intact = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!broken[b]) intact += omega[b] * vol[fam.neighbors[b]];
    }
    dmg[i] = omega0[i] > 0.0 ? 1.0 - intact / omega0[i] : 0.0;
  }
}

void FractureFlow::Impl::grow_set() {
  created.clear();
  for (Index i = 0; i < n; ++i) {
    if (fidx[i] < 0 && dmg[i] >= phi_cr) {
      fidx[i] = pf();
      created.push_back(pf());
      fpts.push_back(i);
    }
  }
  if (!created.empty()) {
    af.resize(fpts.size(), opt.aperture_floor * d);
    ++version;
  }
}

template <int D>
void FractureFlow::Impl::geometry_of(Index f) {
  using Mat = Eigen::Matrix<double, D, D>;
  const Index i = fpts[f];
  const double* vol = pts.volume.data();
  Mat k = Mat::Zero();
  double zz[D] = {};
  double ws = 0.0;
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    if (!gflow[b]) continue;
    const double* x = xi.data() + b * D;
    const double wv = omega[b] * vol[fam.neighbors[b]];
    for (int a = 0; a < D; ++a)
      for (int c = 0; c < D; ++c) k(a, c) += wv * x[a] * x[c];
    for (int a = 0; a < D; ++a) zz[a] += wv * x[a];
    ws += wv;
  }
  Mat pinv = Mat::Zero();
  if (ws > 0.0) {
    Eigen::SelfAdjointEigenSolver<Mat> es(k);
    const auto& ev = es.eigenvalues();
    const double lmax = ev(D - 1);
    if (lmax > 0.0 && std::isfinite(lmax)) {
      for (int a = 0; a < D; ++a) {
        if (ev(a) > opt.pinv_rcond * lmax) {
          const auto v = es.eigenvectors().col(a);
          pinv += (v * v.transpose()) / ev(a);
        }
      }
    }
  }
  double hh[D] = {};
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    double* g = wf.data() + b * D;
    if (!gflow[b]) {
      for (int a = 0; a < D; ++a) g[a] = 0.0;
      continue;
    }
    const double* x = xi.data() + b * D;
    const double vj = vol[fam.neighbors[b]];
    for (int a = 0; a < D; ++a) {
      double s = 0.0;
      for (int c = 0; c < D; ++c) s += pinv(a, c) * x[c];
      g[a] = omega[b] * s;
      hh[a] += vj * g[a];
    }
  }
  for (int a = 0; a < D; ++a) {
    hf[f * D + a] = hh[a];
    zf[f * D + a] = zz[a];
  }
  wsf[f] = ws;
}

void FractureFlow::Impl::rebuild_geometry() {
  for (Index b = 0; b < nb; ++b) {
    const Index i = fam.neighbors[fam.reverse[b]];
    const Index j = fam.neighbors[b];
    gflow[b] = (fidx[i] >= 0 && fidx[j] >= 0) ? 1 : 0;
    gforce[b] = (gflow[b] && broken[b]) ? 1 : 0;
    // Crossing load (FractureForce::crossing): every broken bond with a fracture-point end
    // carries S_f p_f, the own end's (1) or, from a point behind the fracture points, the
    // neighbour's (2).
    gload[b] = !broken[b] ? 0 : fidx[i] >= 0 ? 1 : fidx[j] >= 0 ? 2 : 0;
  }
  const Index p = pf();
  hf.assign(p * dim, 0.0);
  zf.assign(p * dim, 0.0);
  wsf.assign(p, 0.0);
  sf.assign(p, 1.0);
  dsf.assign(p, 0.0);
  tr.assign(p, 0.0);
  dtr.assign(p, 0.0);
  grad.assign(p * dim, 0.0);
  rsum.assign(p, 0.0);
  div.assign(p, 0.0);
  std::fill(wf.begin(), wf.end(), 0.0);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index f = 0; f < p; ++f) {
    if (dim == 2) {
      geometry_of<2>(f);
    } else {
      geometry_of<3>(f);
    }
  }
}

// Per unknown: fracture retention state, T_i, grad Phi_f, the states Qh_f of its Gamma
// bonds and rsum.
template <int D>
void FractureFlow::Impl::evaluate(const double* pfv) const {
  const double* vol = pts.volume.data();
  std::atomic<Index> bad{-1};
  const Index p = pf();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index f = 0; f < p; ++f) {
    const Index i = fpts[f];
    const Constants& m = mat(i);
    const double pi = pfv[f];
    if (!std::isfinite(pi)) store_min(bad, f);
    double kr = 1.0, dkr = 0.0;
    if (!m.saturated) {
      const material::RetentionState rs = fracture_state(m, pi, af[f]);
      sf[f] = rs.saturation;
      dsf[f] = rs.d_saturation;
      kr = rs.relative_permeability;
      dkr = rs.d_relative_permeability;
    } else {
      sf[f] = 1.0;
      dsf[f] = 0.0;
    }
    const double a = af[f];
    const double t0 = scale(a) * a * a / (12.0 * m.mu);
    tr[f] = t0 * kr;
    dtr[f] = t0 * dkr;
    double g[D] = {};
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!gflow[b]) continue;
      const Index j = fam.neighbors[b];
      const double phi = pfv[fidx[j]] - pi - grav[b];
      const double wv = phi * vol[j];
      const double* wb = wf.data() + b * D;
      for (int c = 0; c < D; ++c) g[c] += wv * wb[c];
    }
    for (int c = 0; c < D; ++c) grad[f * D + c] = g[c];
    const double ci = cst[i] * tr[f];
    double rs = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!gflow[b]) continue;
      const Index j = fam.neighbors[b];
      const double phi = pfv[fidx[j]] - pi - grav[b];
      const double r = phi - dot<D>(g, xi.data() + b * D);
      qh[b] = -tr[f] * dot<D>(g, wf.data() + b * D) - omega[b] * ci * r;
      rs += omega[b] * vol[j] * r;
    }
    rsum[f] = rs;
  }
  if (bad.load() >= 0) {
    throw NumericalError("fracture flow: non-finite fracture pressure at unknown " +
                         std::to_string(bad.load()));
  }
}

void FractureFlow::Impl::gather() const {
  const double* vol = pts.volume.data();
  const Index p = pf();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index f = 0; f < p; ++f) {
    const Index i = fpts[f];
    double s = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!gflow[b]) continue;
      s += (qh[b] - qh[fam.reverse[b]]) * vol[fam.neighbors[b]];
    }
    div[f] = s;
  }
}

void FractureFlow::Impl::leak(Index f, double pw, double pfv, double& l, double& dl_dpw,
                              double& dl_dpf) const {
  const Constants& m = mat(fpts[f]);
  const double c = leak_coef * m.mobility;
  double kr = 1.0, dkr = 0.0;
  const bool bulk_up = pw >= pfv;
  if (!m.bulk_saturated) {
    const material::RetentionState rs = material::evaluate(m.bulk_retention, bulk_up ? pw : pfv);
    kr = rs.relative_permeability;
    dkr = rs.d_relative_permeability;
  }
  const double dp = pw - pfv;
  l = c * kr * dp;
  dl_dpw = c * (kr + (bulk_up ? dkr * dp : 0.0));
  dl_dpf = c * (-kr + (bulk_up ? 0.0 : dkr * dp));
}

void FractureFlow::Impl::check(const Flow& bulk, std::span<const double> x,
                               const FractureStep& fs) const {
  if (bulk.num_points() != n) fail("bulk flow has a different point count");
  if (static_cast<Index>(x.size()) != n + pf()) fail("x must have N + P_f entries");
  auto need = [&](std::size_t size, bool required, const char* what) {
    if ((required || size != 0) && static_cast<Index>(size) != pf()) {
      fail(std::string(what) + " must have one value per fracture unknown");
    }
  };
  need(fs.pressure_n.size(), pf() > 0, "pressure_n");
  need(fs.aperture_n.size(), false, "aperture_n");
  need(fs.created.size(), false, "created");
  need(fs.source.size(), false, "source");
}

void FractureFlow::Impl::build_stencil() const {
  if (pattern_for == version && bulk_rows == n) return;
  const Index p = pf();
  // Fracture 2 delta stencil over Gamma_flow bonds, in unknown indices.
  fadj_off.assign(p + 1, 0);
  fadj.clear();
  std::vector<Index> mark(p, -1);
  std::vector<Index> row;
  for (Index f = 0; f < p; ++f) {
    row.clear();
    auto visit = [&](Index q) {
      if (mark[q] != f) {
        mark[q] = f;
        row.push_back(q);
      }
    };
    visit(f);
    const Index i = fpts[f];
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!gflow[b]) continue;
      const Index j = fam.neighbors[b];
      visit(fidx[j]);
      for (Index e = fam.begin(j); e < fam.end(j); ++e) {
        if (gflow[e]) visit(fidx[fam.neighbors[e]]);
      }
    }
    std::sort(row.begin(), row.end());
    fadj.insert(fadj.end(), row.begin(), row.end());
    fadj_off[f + 1] = static_cast<Index>(fadj.size());
  }
  Index max_adj = 1;
  for (Index f = 0; f < p; ++f) max_adj = std::max(max_adj, fadj_off[f + 1] - fadj_off[f]);
  slot.assign(nt, std::vector<Index>(std::max<Index>(p, 1), -1));
  rowbuf.assign(nt, std::vector<double>(max_adj, 0.0));
  pattern_for = version;
  bulk_rows = n;
  ++pattern_builds;
}

linalg::CsrMatrix FractureFlow::Impl::coupled_over(const linalg::CsrMatrix& bp) const {
  const Index p = pf();
  linalg::CsrMatrix a;
  a.rows = n + p;
  a.row_ptr.assign(n + p + 1, 0);
  for (Index i = 0; i < n; ++i) {
    a.row_ptr[i + 1] = a.row_ptr[i] + (bp.row_ptr[i + 1] - bp.row_ptr[i]) + (fidx[i] >= 0 ? 1 : 0);
  }
  for (Index f = 0; f < p; ++f) {
    a.row_ptr[n + f + 1] = a.row_ptr[n + f] + 1 + (fadj_off[f + 1] - fadj_off[f]);
  }
  a.col.resize(a.row_ptr[n + p]);
  for (Index i = 0; i < n; ++i) {
    Index pos = a.row_ptr[i];
    for (Index k = bp.row_ptr[i]; k < bp.row_ptr[i + 1]; ++k) a.col[pos++] = bp.col[k];
    if (fidx[i] >= 0) a.col[pos++] = n + fidx[i];
  }
  for (Index f = 0; f < p; ++f) {
    Index pos = a.row_ptr[n + f];
    a.col[pos++] = fpts[f];
    for (Index k = fadj_off[f]; k < fadj_off[f + 1]; ++k) a.col[pos++] = n + fadj[k];
  }
  a.val.assign(a.col.size(), 0.0);
  return a;
}

void FractureFlow::Impl::build_pattern(const Flow& bulk) const {
  build_stencil();
  if (exact_for == pattern_builds) return;
  const linalg::CsrMatrix& bp = bulk.tangent_pattern();
  pattern = coupled_over(bp);
  bulk_tan = bp;
  exact_for = pattern_builds;
}

template <int D>
void FractureFlow::Impl::fracture_rows(const double* pfv, const FlowStep& step,
                                       linalg::CsrMatrix& a) const {
  const double* vol = pts.volume.data();
  const double dt = step.dt;
  const Index p = pf();
#pragma omp parallel for num_threads(nt) schedule(dynamic, 16)
  for (Index f = 0; f < p; ++f) {
    const int t = thread_id();
    Index* slot_of = slot[t].data();
    double* buf = rowbuf[t].data();
    const Index a0 = fadj_off[f];
    const Index na = fadj_off[f + 1] - a0;
    for (Index s = 0; s < na; ++s) slot_of[fadj[a0 + s]] = s;
    std::fill(buf, buf + na, 0.0);
    auto at = [&](Index q) -> double& { return buf[slot_of[q]]; };
    const Index i = fpts[f];
    const Constants& m = mat(i);
    const double vi = vol[i];
    // Storage: V_i c(a) [dS_f/dp (1 + p/K_w) + S_f/K_w].
    at(f) += vi * scale(af[f]) * (dsf[f] * (1.0 + pfv[f] / m.kw) + sf[f] / m.kw);
    const double fac = dt * vi;
    {
      const double* hi = hf.data() + f * D;
      const double* zi = zf.data() + f * D;
      const double* gi = grad.data() + f * D;
      const double lam = tr[f];
      const double ci = cst[i] * tr[f];
      const double dci = cst[i] * dtr[f];
      at(f) += fac * (lam * dot<D>(hi, hi) - dtr[f] * dot<D>(gi, hi) +
                      ci * (wsf[f] - dot<D>(hi, zi)) - dci * rsum[f]);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (!gflow[b]) continue;
        const Index j = fam.neighbors[b];
        const double* wb = wf.data() + b * D;
        at(fidx[j]) += fac * vol[j] * (-lam * dot<D>(wb, hi) - ci * (omega[b] - dot<D>(wb, zi)));
      }
    }
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (!gflow[b]) continue;
      const Index j = fam.neighbors[b];
      const Index g = fidx[j];
      const Index r = fam.reverse[b];
      const double fc = -fac * vol[j];
      const double phir = pfv[f] - pfv[g] - grav[r];
      const double* hj = hf.data() + g * D;
      const double* gj = grad.data() + g * D;
      const double* wr = wf.data() + r * D;
      const double* xr = xi.data() + r * D;
      const double lamj = tr[g];
      const double cj = cst[j] * tr[g];
      const double dcj = cst[j] * dtr[g];
      const double rr = phir - dot<D>(gj, xr);
      at(g) += fc * (lamj * dot<D>(hj, wr) - dtr[g] * dot<D>(gj, wr) +
                     omega[r] * cj * (1.0 - dot<D>(hj, xr)) - dcj * omega[r] * rr);
      for (Index e = fam.begin(j); e < fam.end(j); ++e) {
        if (!gflow[e]) continue;
        const Index l = fam.neighbors[e];
        const double* we = wf.data() + e * D;
        const double vl = vol[l];
        at(fidx[l]) += fc * (-lamj * vl * dot<D>(we, wr) -
                             omega[r] * cj * ((l == i ? 1.0 : 0.0) - vl * dot<D>(we, xr)));
      }
    }
    double* out = a.val.data() + a.row_ptr[n + f] + 1;
    std::copy(buf, buf + na, out);
  }
}

void FractureFlow::Impl::fracture_block(std::span<const double> x, const FlowStep& step) const {
  const Index p = pf();
  lin_dw.assign(p, 0.0);
  lin_df.assign(p, 0.0);
  if (p == 0) return;
  if (frac_rows_for != pattern_builds) {
    // The pattern's fracture rows alone: the bulk rows empty, so row n + f sits where
    // fracture_rows() writes it.
    frac_rows.rows = n + p;
    frac_rows.row_ptr.assign(n + p + 1, 0);
    frac_rows.col.clear();
    for (Index f = 0; f < p; ++f) {
      frac_rows.col.push_back(fpts[f]);
      for (Index k = fadj_off[f]; k < fadj_off[f + 1]; ++k) frac_rows.col.push_back(n + fadj[k]);
      frac_rows.row_ptr[n + f + 1] = static_cast<Index>(frac_rows.col.size());
    }
    frac_rows.val.assign(frac_rows.col.size(), 0.0);
    frac_rows_for = pattern_builds;
  }
  const double* pfv = x.data() + n;
  evaluate_any(x.subspan(n, p));
  if (dim == 2) {
    fracture_rows<2>(pfv, step, frac_rows);
  } else {
    fracture_rows<3>(pfv, step, frac_rows);
  }
  const double dt = step.dt;
  for (Index f = 0; f < p; ++f) {
    double l, dw, df;
    leak(f, x[fpts[f]], pfv[f], l, dw, df);
    lin_dw[f] = dt * dw;
    lin_df[f] = dt * df;
    frac_rows.val[frac_rows.row_ptr[n + f]] = -dt * dw;
    frac_rows.val[frac_rows.find(n + f, n + f)] -= dt * df;
  }
}

void FractureFlow::Impl::couple_into(const linalg::CsrMatrix& bulk_block,
                                     linalg::CsrMatrix& a) const {
  const Index p = pf();
  for (Index i = 0; i < n; ++i) {
    const Index len = bulk_block.row_ptr[i + 1] - bulk_block.row_ptr[i];
    std::copy_n(bulk_block.val.data() + bulk_block.row_ptr[i], len, a.val.data() + a.row_ptr[i]);
    if (fidx[i] >= 0) a.val[a.row_ptr[i] + len] = 0.0;
  }
  if (p == 0) return;
  std::copy(frac_rows.val.begin(), frac_rows.val.end(), a.val.begin() + a.row_ptr[n]);
  for (Index f = 0; f < p; ++f) {
    const Index i = fpts[f];
    const Index len = bulk_block.row_ptr[i + 1] - bulk_block.row_ptr[i];
    a.val[a.find(i, i)] += lin_dw[f];
    a.val[a.row_ptr[i] + len] += lin_df[f];
  }
}

// ---------------------------------------------------------------------------------------

FractureFlow::FractureFlow(const discretization::Points& points,
                           const discretization::Family& family,
                           std::vector<FlowMaterial> materials,
                           std::vector<std::int32_t> material_of_point, FractureFlowOptions options)
    : impl_(std::make_unique<Impl>(points, family, std::move(materials),
                                   std::move(material_of_point), std::move(options))) {}

FractureFlow::~FractureFlow() = default;
FractureFlow::FractureFlow(FractureFlow&&) noexcept = default;
FractureFlow& FractureFlow::operator=(FractureFlow&&) noexcept = default;

double FractureFlow::damage_threshold() const {
  return impl_->phi_cr;
}
double FractureFlow::band_thickness() const {
  return impl_->hb;
}
Index FractureFlow::num_points() const {
  return impl_->n;
}
Index FractureFlow::num_fracture_points() const {
  return impl_->pf();
}
Index FractureFlow::num_unknowns() const {
  return impl_->n + impl_->pf();
}

const std::vector<Index>& FractureFlow::update_bonds(std::span<const std::uint8_t> broken) {
  Impl& m = *impl_;
  if (static_cast<Index>(broken.size()) != m.nb) fail("bond state must have one flag per bond");
  for (Index b = 0; b < m.nb; ++b) m.broken[b] = broken[b] ? 1 : 0;
  m.update_damage();
  m.grow_set();
  m.rebuild_geometry();
  return m.created;
}

void FractureFlow::set_fracture_points(std::span<const Index> points) {
  Impl& m = *impl_;
  std::vector<Index> idx(m.n, -1);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Index i = points[k];
    if (i < 0 || i >= m.n || idx[i] >= 0) fail("fracture point list has a bad or repeated point");
    idx[i] = static_cast<Index>(k);
  }
  m.fidx = std::move(idx);
  m.fpts.assign(points.begin(), points.end());
  m.created.clear();
  m.af.assign(m.fpts.size(), flow_aperture(0.0));
  ++m.version;
  m.rebuild_geometry();
}

const std::vector<Index>& FractureFlow::fracture_points() const {
  return impl_->fpts;
}
const std::vector<Index>& FractureFlow::fracture_index() const {
  return impl_->fidx;
}
const std::vector<double>& FractureFlow::damage() const {
  return impl_->dmg;
}
const std::vector<std::uint8_t>& FractureFlow::gamma_flow() const {
  return impl_->gflow;
}
const std::vector<std::uint8_t>& FractureFlow::gamma_force() const {
  return impl_->gforce;
}
const std::vector<std::uint8_t>& FractureFlow::crossing_load_bonds() const {
  return impl_->gload;
}

// a_f(raw) with a = aperture_floor d: a for raw <= 0, a + raw^2 / (4 a) on (0, 2a), raw from
// 2a: C1 (slope 0 -> 1 across the blend), so the implicit fracture load has a continuous
// slope where a crack leaves its floor (with max(raw, a) the mechanical Newton cycled there).
double FractureFlow::flow_aperture(double raw) const {
  const double a = impl_->opt.aperture_floor * impl_->d;
  if (raw <= 0.0) return a;
  if (raw >= 2.0 * a) return raw;
  return a + raw * raw / (4.0 * a);
}

double FractureFlow::flow_aperture_slope(double raw) const {
  const double a = impl_->opt.aperture_floor * impl_->d;
  if (raw <= 0.0) return 0.0;
  if (raw >= 2.0 * a) return 1.0;
  return raw / (2.0 * a);
}

void FractureFlow::aperture(std::span<const double> u, std::span<double> out) const {
  const Impl& m = *impl_;
  const int dim = m.dim;
  if (static_cast<Index>(u.size()) != m.n * dim) fail("displacement must be N x dim");
  if (static_cast<Index>(out.size()) != m.pf()) fail("aperture output must be P_f long");
  const bool paper = m.opt.aperture_rule == ApertureRule::paper;
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index f = 0; f < m.pf(); ++f) {
    const Index i = m.fpts[f];
    Eigen::Vector3d nrm;
    out[f] = 0.0;
    if (!m.crack_normal(i, nrm)) continue;
    double sum = 0.0;
    Index used = 0;
    for (Index b = m.fam.begin(i); b < m.fam.end(i); ++b) {
      if (!m.broken[b]) continue;
      const Index j = m.fam.neighbors[b];
      Eigen::Vector3d x = Eigen::Vector3d::Zero(), eta = Eigen::Vector3d::Zero();
      for (int a = 0; a < dim; ++a) {
        x[a] = m.xi[b * dim + a];
        eta[a] = u[j * dim + a] - u[i * dim + a];
      }
      if (paper) {
        sum += (x + eta).dot(x) / m.len[b] - m.len[b];
        ++used;
      } else {
        const double side = x.dot(nrm);
        if (std::abs(side) <= 1e-9 * m.len[b]) continue;
        sum += eta.dot(nrm) * (side > 0.0 ? 1.0 : -1.0);
        ++used;
      }
    }
    out[f] = used > 0 ? sum / static_cast<double>(used) : 0.0;
  }
}

void FractureFlow::aperture_gradient(std::span<double> per_bond) const {
  const Impl& m = *impl_;
  const int dim = m.dim;
  if (static_cast<Index>(per_bond.size()) != m.fam.num_bonds() * dim) {
    fail("aperture_gradient needs one dim-vector per bond");
  }
  std::fill(per_bond.begin(), per_bond.end(), 0.0);
  const bool paper = m.opt.aperture_rule == ApertureRule::paper;
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index f = 0; f < m.pf(); ++f) {
    const Index i = m.fpts[f];
    Eigen::Vector3d nrm;
    if (!m.crack_normal(i, nrm)) continue;
    Index used = 0;
    for (Index b = m.fam.begin(i); b < m.fam.end(i); ++b) {
      if (!m.broken[b]) continue;
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      for (int a = 0; a < dim; ++a) x[a] = m.xi[b * dim + a];
      Eigen::Vector3d c;
      if (paper) {
        c = x / m.len[b];
      } else {
        const double side = x.dot(nrm);
        if (std::abs(side) <= 1e-9 * m.len[b]) continue;
        c = side > 0.0 ? nrm : Eigen::Vector3d(-nrm);
      }
      for (int a = 0; a < dim; ++a) per_bond[b * dim + a] = c[a];
      ++used;
    }
    if (used == 0) continue;
    const double inv = 1.0 / static_cast<double>(used);
    for (Index b = m.fam.begin(i); b < m.fam.end(i); ++b)
      for (int a = 0; a < dim; ++a) per_bond[b * dim + a] *= inv;
  }
}

double FractureFlow::fracture_mass_density(Index f, double p, double a) const {
  const Impl& m = *impl_;
  if (f < 0 || f >= m.pf()) fail("fracture unknown out of range");
  const Constants& c = m.mat(m.fpts[f]);
  return m.scale(a) * m.fracture_state(c, p, a).saturation * (1.0 + p / c.kw);
}

FractureFlow::UndrainedFracture FractureFlow::undrained_fracture(
    Index f, const FractureBalance& bal, double a, double start,
    const double* fixed_pressure) const {
  const Impl& m = *impl_;
  if (f < 0 || f >= m.pf()) fail("fracture unknown out of range");
  if (!(a > 0.0) || !std::isfinite(a)) fail("fracture predictor needs a positive aperture");
  const Index i = m.fpts[f];
  const Constants& c = m.mat(i);
  const double vol = m.pts.volume[i];
  const double ca = m.scale(a);
  const double dca = m.opt.scale == FractureScale::band ? 1.0 / m.hb : 0.0;
  const bool capillary =
      m.opt.retention_rule == FractureRetention::capillary && c.suction_scale > 0.0;
  const bool leaky = bal.dt > 0.0;
  // R(p) / V and its p-derivative at fixed a (increasing: storage and leak-off both grow).
  auto eval = [&](double p, material::RetentionState& rs, double& g, double& gp) {
    rs = m.fracture_state(c, p, a);
    g = ca * rs.saturation * (1.0 + p / c.kw) - bal.mass_n;
    gp = ca * (rs.d_saturation * (1.0 + p / c.kw) + rs.saturation / c.kw);
    if (leaky) {
      double l, dw, dfp;
      m.leak(f, bal.bulk_pressure, p, l, dw, dfp);
      g += bal.dt * (bal.inflow_n - l) / vol;
      gp -= bal.dt * dfp / vol;
    }
  };
  UndrainedFracture out;
  material::RetentionState rs;
  double p = 0.0, g = 0.0, gp = 0.0;
  if (fixed_pressure) {
    p = *fixed_pressure;
    eval(p, rs, g, gp);
  } else if (!leaky && (c.saturated || (eval(0.0, rs, g, gp), g <= 0.0))) {
    // Fixed water on the saturated branch (S_f = 1 at every p for a saturated material,
    // S_sat for p >= 0 otherwise): m_f = c(a) S_f (1 + p/K_w), closed form (p > -K_w).
    eval(0.0, rs, g, gp);
    p = c.kw * (bal.mass_n / (ca * rs.saturation) - 1.0);
    eval(p, rs, g, gp);
  } else {
    // Safeguarded Newton on a bracket [lo, hi] of the increasing R (bisection when a step
    // leaves it); the bracket grows upwards from max(start, 0) until R >= 0.
    double lo = -0.5 * c.kw, hi = std::max(start, 0.0);
    material::RetentionState rlo;
    double glo, gplo;
    eval(lo, rlo, glo, gplo);
    if (glo >= 0.0) {
      out.bounded = true;
      p = lo;
      rs = rlo;
    } else {
      double ghi, gphi;
      material::RetentionState rhi;
      eval(hi, rhi, ghi, gphi);
      for (int k = 0; ghi < 0.0 && k < 200; ++k) {
        lo = hi;
        hi = 2.0 * hi + 1e5;
        eval(hi, rhi, ghi, gphi);
      }
      p = std::clamp(start, lo, hi);
      const double tol = 1e-13 * std::max(bal.mass_n, ca);
      for (int it = 0; it < 200; ++it) {
        eval(p, rs, g, gp);
        if (std::abs(g) <= tol) break;
        if (g > 0.0) {
          hi = p;
        } else {
          lo = p;
        }
        if (hi - lo <= 1e-15 * std::max(std::abs(lo), std::abs(hi))) break;
        double next = gp > 0.0 ? p - g / gp : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        p = next;
      }
    }
  }
  out.pressure = p;
  out.load = rs.saturation * p;
  if (out.bounded) return out;
  // dS_f/da at fixed p: capillary S_f = S(lambda p) with lambda proportional to a.
  const double dsa = capillary ? rs.d_saturation * p / a : 0.0;
  double dpa = 0.0;
  if (!fixed_pressure && gp > 0.0) {
    const double ga = (dca * rs.saturation + ca * dsa) * (1.0 + p / c.kw);  // dR/da / V
    dpa = -ga / gp;
  }
  out.d_load_d_aperture = (rs.saturation + p * rs.d_saturation) * dpa + p * dsa;
  return out;
}

void FractureFlow::set_aperture(std::span<const double> a_f) {
  Impl& m = *impl_;
  if (static_cast<Index>(a_f.size()) != m.pf()) fail("aperture must be P_f long");
  for (Index f = 0; f < m.pf(); ++f) {
    if (!(a_f[f] > 0.0) || !std::isfinite(a_f[f])) fail("flow apertures must be positive");
    m.af[f] = a_f[f];
  }
}

void FractureFlow::residual(const Flow& bulk, std::span<const double> x, const FlowStep& step,
                            const FractureStep& fstep, std::span<double> r) const {
  const Impl& m = *impl_;
  m.check(bulk, x, fstep);
  if (r.size() != x.size()) fail("residual must have N + P_f entries");
  const Index n = m.n, p = m.pf();
  bulk.residual(x.subspan(0, n), step, r.subspan(0, n));
  if (p == 0) return;
  const double* pfv = x.data() + n;
  m.evaluate_any(x.subspan(n, p));
  m.gather();
  const double dt = step.dt;
  const double* vol = m.pts.volume.data();
  for (Index f = 0; f < p; ++f) {
    const Index i = m.fpts[f];
    const Constants& c = m.mat(i);
    double l, dw, df;
    m.leak(f, x[i], pfv[f], l, dw, df);
    const double pn = fstep.pressure_n[f];
    const double an = fstep.aperture_n.empty() ? m.af[f] : fstep.aperture_n[f];
    const double sn = m.fracture_state(c, pn, an).saturation;
    const double ca = m.scale(m.af[f]), cn = m.scale(an);
    const double mass_n = cn * sn * (1.0 + pn / c.kw);
    const double dmass =
        ca * (m.sf[f] - sn) + (ca - cn) * sn + (ca * m.sf[f] * pfv[f] - cn * sn * pn) / c.kw;
    const double src = fstep.source.empty() ? 0.0 : fstep.source[f];
    const bool is_new = !fstep.created.empty() && fstep.created[f];
    r[i] += dt * l + (is_new ? vol[i] * mass_n : 0.0);
    r[n + f] = vol[i] * dmass + dt * (vol[i] * m.div[f] - l - vol[i] * src);
  }
}

const linalg::CsrMatrix& FractureFlow::tangent_pattern(const Flow& bulk) const {
  impl_->build_pattern(bulk);
  return impl_->pattern;
}

Index FractureFlow::pattern_version() const {
  return impl_->pattern_builds;
}

void FractureFlow::tangent(const Flow& bulk, std::span<const double> x, const FlowStep& step,
                           const FractureStep& fstep, linalg::CsrMatrix& a) const {
  const Impl& m = *impl_;
  m.check(bulk, x, fstep);
  m.build_pattern(bulk);
  if (a.rows != m.pattern.rows || a.nnz() != m.pattern.nnz() ||
      static_cast<Index>(a.val.size()) != m.pattern.nnz()) {
    fail("tangent matrix does not have tangent_pattern()");
  }
  bulk.tangent(x.subspan(0, m.n), step, m.bulk_tan);
  m.fracture_block(x, step);
  m.couple_into(m.bulk_tan, a);
  m.lin_unknowns = -1;  // the fracture block is now x's: a linearization ends here
}

void FractureFlow::linearize(const Flow& bulk, std::span<const double> x, const FlowStep& step,
                             const FractureStep& fstep) const {
  const Impl& m = *impl_;
  m.check(bulk, x, fstep);
  m.build_stencil();
  const Index n = m.n, p = m.pf();
  bulk.linearize(x.subspan(0, n), step);
  m.fracture_block(x, step);
  m.lin_unknowns = n + p;
}

void FractureFlow::tangent_product(const Flow& bulk, std::span<const double> v,
                                   std::span<double> out) const {
  const Impl& m = *impl_;
  const Index n = m.n, p = m.pf();
  if (m.lin_unknowns != n + p) fail("tangent_product before linearize (or the set changed)");
  if (static_cast<Index>(v.size()) != n + p || out.size() != v.size()) {
    fail("tangent_product needs N + P_f values");
  }
  bulk.tangent_product(v.subspan(0, n), out.subspan(0, n));
  const linalg::CsrMatrix& fr = m.frac_rows;
  for (Index f = 0; f < p; ++f) {
    const Index i = m.fpts[f];
    out[i] += m.lin_dw[f] * v[i] + m.lin_df[f] * v[n + f];
    double s = 0.0;
    for (Index k = fr.row_ptr[n + f]; k < fr.row_ptr[n + f + 1]; ++k) s += fr.val[k] * v[fr.col[k]];
    out[n + f] = s;
  }
}

const linalg::CsrMatrix& FractureFlow::coupled_pattern(const Flow& bulk,
                                                       const linalg::CsrMatrix& bulk_block) const {
  const Impl& m = *impl_;
  if (bulk.num_points() != m.n || bulk_block.rows != m.n) {
    fail("coupled_pattern needs an N x N bulk block");
  }
  m.build_stencil();
  if (m.over_for == m.pattern_builds && m.over_nnz == bulk_block.nnz()) return m.over_pattern;
  m.over_pattern = m.coupled_over(bulk_block);
  m.over_for = m.pattern_builds;
  m.over_nnz = bulk_block.nnz();
  return m.over_pattern;
}

void FractureFlow::couple(const linalg::CsrMatrix& bulk_block, linalg::CsrMatrix& a) const {
  const Impl& m = *impl_;
  const Index n = m.n, p = m.pf();
  if (m.lin_unknowns != n + p) fail("couple before linearize (or the set changed)");
  if (a.rows != n + p || a.nnz() != m.over_pattern.nnz() || bulk_block.rows != n) {
    fail("couple needs a matrix with coupled_pattern(bulk, bulk_block)");
  }
  m.couple_into(bulk_block, a);
}

void FractureFlow::fracture_divergence(std::span<const double> p_f, std::span<double> out) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(p_f.size()) != m.pf() || out.size() != p_f.size()) {
    fail("fracture_divergence needs P_f values");
  }
  if (m.pf() == 0) return;
  m.evaluate_any(p_f);
  m.gather();
  for (Index f = 0; f < m.pf(); ++f) out[f] = m.pts.volume[m.fpts[f]] * m.div[f];
}

void FractureFlow::leak_off(std::span<const double> x, std::span<double> out) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(x.size()) != m.n + m.pf() || static_cast<Index>(out.size()) != m.pf()) {
    fail("leak_off needs x of N + P_f and P_f outputs");
  }
  for (Index f = 0; f < m.pf(); ++f) {
    double dw, df;
    m.leak(f, x[m.fpts[f]], x[m.n + f], out[f], dw, df);
  }
}

void FractureFlow::fracture_gradient(std::span<const double> p_f, std::span<double> out) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(p_f.size()) != m.pf() ||
      static_cast<Index>(out.size()) != m.pf() * m.dim) {
    fail("fracture_gradient needs P_f values and P_f x dim outputs");
  }
  if (m.pf() == 0) return;
  m.evaluate_any(p_f);
  std::copy(m.grad.begin(), m.grad.end(), out.begin());
}

double FractureFlow::fracture_water_mass(std::span<const double> p_f) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(p_f.size()) != m.pf()) fail("fracture_water_mass needs P_f values");
  double total = 0.0;
  for (Index f = 0; f < m.pf(); ++f) {
    const Index i = m.fpts[f];
    const Constants& c = m.mat(i);
    const double s = m.fracture_state(c, p_f[f], m.af[f]).saturation;
    total += c.rho_w * m.scale(m.af[f]) * s * (1.0 + p_f[f] / c.kw) * m.pts.volume[i];
  }
  return total;
}

double FractureFlow::water_mass(const Flow& bulk, std::span<const double> x,
                                std::span<const double> eps_v) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(x.size()) != m.n + m.pf()) fail("x must have N + P_f entries");
  return bulk.water_mass(x.subspan(0, m.n), eps_v) + fracture_water_mass(x.subspan(m.n));
}

void FractureFlow::fracture_saturation(std::span<const double> p_f, std::span<double> out) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(p_f.size()) != m.pf() || out.size() != p_f.size()) {
    fail("fracture_saturation needs P_f values");
  }
  for (Index f = 0; f < m.pf(); ++f) {
    const Constants& c = m.mat(m.fpts[f]);
    out[f] = m.fracture_state(c, p_f[f], m.af[f]).saturation;
  }
}

void FractureFlow::fracture_saturation_pressure(std::span<const double> p_f_tilde,
                                                std::span<double> per_point) const {
  const Impl& m = *impl_;
  if (static_cast<Index>(p_f_tilde.size()) != m.pf() ||
      static_cast<Index>(per_point.size()) != m.n) {
    fail("fracture_saturation_pressure needs P_f values and N outputs");
  }
  std::fill(per_point.begin(), per_point.end(), 0.0);
  for (Index f = 0; f < m.pf(); ++f) {
    const Constants& c = m.mat(m.fpts[f]);
    const double s = m.fracture_state(c, p_f_tilde[f], m.af[f]).saturation;
    per_point[m.fpts[f]] = s * p_f_tilde[f];
  }
}

}  // namespace ppm::physics
