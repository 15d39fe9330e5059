// Bulk water flow (paper (3), (12)-(17), (84), (95)-(99); design §6.1, §6.3, §6.4). The
// residual, the flow state and its stabilization, the storage and the degenerate-point
// conductance are documented in flow.hpp.
//
// Notation per bond b = (i -> j): xi = x_j - x_i (minimum image), rho = 1 - broken_b,
// omega of point i's material, w_b = rho omega K_i^-1 xi (0 at degenerate points),
// h_i = sum_j V_j w_b, z_i = sum_j rho omega V_j xi, wsum_i = sum_j rho omega V_j,
// G_m = d grad Phi_i / d p_m = V_m w_b (m = j), -h_i (m = i). Per call, pass 1 (per point i)
// evaluates the retention state, grad Phi_i and the volume flow states Qh_b of i's bonds;
// pass 2 gathers sum_j rho (Qh_ij - Qh_ji) V_j. The tangent is assembled by rows: row i
// holds d/dp_m of the states of i (own part, m in the closed family of i) and of the
// reverse states of i's neighbours j (m in the closed family of j).
#include "physics/flow.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/error.hpp"
#include "physics/bond_stiffness.hpp"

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

struct MaterialConstants {
  double rho_w = 0.0;
  double mobility = 0.0;  ///< k / mu [m^2/(Pa s)]
  double kb = 0.0;        ///< 6 k / (mu pi delta^(dim+1)): kh_b per unit k_r
  double gs = 0.0;
  double kw = 0.0;
  double phi0 = 0.0;
  material::Influence influence = material::Influence::constant;
  material::RetentionModel retention;
  bool saturated = true;
};

}  // namespace

struct Flow::Impl {
  const discretization::Points& pts;
  const discretization::Family& fam;
  std::vector<MaterialConstants> mats;
  std::vector<std::int32_t> mat_of;
  FlowOptions opt;
  discretization::FamilyOptions fam_opt;
  int dim = 2;
  Index n = 0;
  Index nb = 0;
  int nt = 1;
  double horizon_volume = 0.0;
  bool all_saturated = true;

  // Per bond, fixed.
  std::vector<double> xi;     ///< [nb*dim]
  std::vector<double> len;    ///< [nb]
  std::vector<double> omega;  ///< [nb]
  std::vector<double> grav;   ///< [nb] rho_w g . xi [Pa]
  // Per point, fixed.
  std::vector<double> omega0;  ///< [n] sum over all bonds of omega V_j
  /// [n] c_i / k_r = G_s (kb / delta) V_H / omega0_i; physics.stabilization: paper: c_i =
  /// G K_p / (rho_w omega0_i), K_p = 6 rho_w (k/mu) / (pi delta^4) of (13) as printed, with
  /// no k_r (skr / sdkr below read 1 and 0).
  std::vector<double> cst0;
  std::vector<double> kap0;  ///< [n] kappa_i / k_r = kb V_H / (2 omega0_i)
  /// The relative permeability the stabilization carries (1 in the paper's form) and its
  /// derivative.
  double skr(Index i) const {
    return opt.stabilization == material::StabilizationForm::paper ? 1.0 : kr[i];
  }
  double sdkr(Index i) const {
    return opt.stabilization == material::StabilizationForm::paper ? 0.0 : dkr[i];
  }

  // Bond state.
  std::vector<std::uint8_t> broken;  ///< [nb]
  std::vector<double> w;             ///< [nb*dim]
  std::vector<double> h;             ///< [n*dim]
  std::vector<double> z;             ///< [n*dim]
  std::vector<double> wsum;          ///< [n]
  std::vector<std::uint8_t> ok;      ///< [n]
  std::vector<Index> degenerate;

  // Per-call scratch.
  mutable std::vector<double> sat, dsat, kr, dkr;  ///< [n] retention state
  mutable std::vector<double> d2sat;               ///< [n] d^2 S/dp^2 (paper storage)
  mutable std::vector<double> grad;                ///< [n*dim] grad Phi
  mutable std::vector<double> qh;                  ///< [nb] Qh_b
  mutable std::vector<double> rsum;          ///< [n] sum rho omega V_j R_b (regular), sum rho omega
                                             ///< V_j Phi_b / |xi_b| (degenerate)
  mutable std::vector<double> div;           ///< [n]
  mutable std::vector<double> eval_p;        ///< [n] the pressures of the last pass 1
  mutable bool eval_valid = false;           ///< eval_p and pass 1's state agree (evaluate_any)
  mutable std::vector<double> satn, satn_p;  ///< [n] S(p_n) of residual() and its p_n
  mutable std::vector<double> mass_point;    ///< [n] water_mass() per point [kg]

  // State of linearize() (tangent_product), copied so that residuals in between leave it.
  mutable bool linearized = false;
  mutable std::vector<double> lin_p, lin_grad, lin_kr, lin_dkr;  ///< [n], [n*dim], [n], [n]
  mutable std::vector<double> lin_diag;                          ///< [n] storage diagonal
  mutable std::vector<double> lin_dq;                            ///< [nb] d Qh_b along v
  mutable double lin_dt = 0.0;

  // Tangent pattern.
  mutable bool have_pattern = false;
  mutable linalg::CsrMatrix pattern;
  mutable std::vector<Index> adj_off, adj;
  mutable std::vector<std::vector<Index>> slot;
  mutable std::vector<std::vector<double>> rowbuf;

  Impl(const discretization::Points& p, const discretization::Family& f,
       std::vector<FlowMaterial> materials, std::vector<std::int32_t> mop, FlowOptions o);

  template <int D>
  void update_point(Index i);
  void update_all();
  template <int D>
  void evaluate(const double* p) const;
  /// Pass 1 at p, skipped when the last one ran at the same pressures (bitwise) on the
  /// same bonds: its state (sat ... rsum) is a function of p[0, n) and the bonds only. A
  /// Newton iteration evaluates the residual and then linearizes at the same p.
  void evaluate_any(std::span<const double> p) const {
    if (eval_valid && std::equal(p.begin(), p.begin() + n, eval_p.begin())) return;
    eval_valid = false;  // an exception below leaves the state half written
    if (dim == 2) {
      evaluate<2>(p.data());
    } else {
      evaluate<3>(p.data());
    }
    eval_p.assign(p.begin(), p.begin() + n);
    eval_valid = true;
  }
  void gather_divergence() const;
  template <int D>
  void tangent_rows(const double* p, const FlowStep& step, linalg::CsrMatrix& a) const;
  template <int D>
  void product(const double* v, double* out) const;
  double storage_diagonal(Index i, const double* p, const FlowStep& step) const;
  void build_pattern() const;
  void check_step(const FlowStep& step) const;

  double lam(Index i) const { return mats[mat_of[i]].mobility * kr[i]; }
  double dlam(Index i) const { return mats[mat_of[i]].mobility * dkr[i]; }
};

Flow::Impl::Impl(const discretization::Points& p, const discretization::Family& f,
                 std::vector<FlowMaterial> materials, std::vector<std::int32_t> mop, FlowOptions o)
    : pts(p), fam(f), mat_of(std::move(mop)), opt(o) {
  dim = pts.dim;
  if (!valid_dimension(dim)) {
    throw InputError("", "flow: dimension must be 2 or 3, got " + std::to_string(dim));
  }
  n = pts.size();
  if (fam.num_points() != n) throw InputError("", "flow: family and points differ in size");
  nb = fam.num_bonds();
  if (static_cast<Index>(fam.reverse.size()) != nb) {
    throw InputError("", "flow: family has no reverse-bond index");
  }
  if (static_cast<Index>(mat_of.size()) != n) {
    throw InputError("", "flow: material_of_point must have one entry per point");
  }
  if (materials.empty()) throw InputError("", "flow: no material");
  for (const auto id : mat_of) {
    if (id < 0 || id >= static_cast<std::int32_t>(materials.size())) {
      throw InputError("", "flow: material index " + std::to_string(id) + " out of range");
    }
  }
  if (!(opt.horizon > 0.0)) throw InputError("", "flow: horizon must be positive");
  nt = std::max(1, opt.threads);
  fam_opt = discretization::resolved_options(pts, opt.family);
  const double delta = opt.horizon;
  horizon_volume = dim == 2 ? std::numbers::pi * delta * delta
                            : 4.0 / 3.0 * std::numbers::pi * delta * delta * delta;
  for (const FlowMaterial& fm : materials) {
    auto bad = [](const std::string& what) { throw InputError("", "flow: " + what); };
    if (!(fm.density > 0.0) || !std::isfinite(fm.density)) bad("water density must be positive");
    if (fm.density != materials.front().density) {
      bad("all materials must share one water density");
    }
    if (!(fm.viscosity > 0.0) || !std::isfinite(fm.viscosity)) bad("viscosity must be positive");
    if (!(fm.permeability >= 0.0) || !std::isfinite(fm.permeability)) {
      bad("permeability must be non-negative");
    }
    if (!(fm.bulk_modulus > 0.0) || !std::isfinite(fm.bulk_modulus)) {
      bad("water bulk modulus must be positive and finite");
    }
    if (!(fm.porosity > 0.0 && fm.porosity < 1.0)) bad("porosity must lie in (0, 1)");
    if (!(fm.stabilization >= 0.0) || !std::isfinite(fm.stabilization)) {
      bad("stabilization must be non-negative");
    }
    material::validate(fm.retention);
    MaterialConstants c;
    c.rho_w = fm.density;
    c.mobility = fm.permeability / fm.viscosity;
    c.kb = 6.0 * c.mobility / (std::numbers::pi * std::pow(delta, dim + 1));
    c.gs = fm.stabilization;
    c.kw = fm.bulk_modulus;
    c.phi0 = fm.porosity;
    c.influence = fm.influence;
    c.retention = fm.retention;
    c.saturated = material::is_saturated(fm.retention);
    all_saturated = all_saturated && c.saturated;
    mats.push_back(c);
  }

  xi.resize(nb * dim);
  len.resize(nb);
  omega.resize(nb);
  grav.resize(nb);
  omega0.assign(n, 0.0);
  cst0.assign(n, 0.0);
  kap0.assign(n, 0.0);
  const double* vol = pts.volume.data();
  const double rho_g[3] = {mats.front().rho_w * opt.gravity[0], mats.front().rho_w * opt.gravity[1],
                           mats.front().rho_w * opt.gravity[2]};
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const MaterialConstants& m = mats[mat_of[i]];
    double w0 = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      double* x = xi.data() + b * dim;
      discretization::bond_vector(pts, fam_opt, i, j, x);
      double l2 = 0.0, g = 0.0;
      for (int a = 0; a < dim; ++a) {
        l2 += x[a] * x[a];
        g += rho_g[a] * x[a];
      }
      len[b] = std::sqrt(l2);
      omega[b] = material::influence(m.influence, len[b], delta);
      grav[b] = g;
      w0 += omega[b] * vol[j];
    }
    omega0[i] = w0;
    if (w0 > 0.0) {
      cst0[i] = opt.stabilization == material::StabilizationForm::paper
                    ? m.gs * 6.0 * m.mobility / (std::numbers::pi * std::pow(delta, 4)) / w0
                    : m.gs * (m.kb / delta) * horizon_volume / w0;
      kap0[i] = 0.5 * m.kb * horizon_volume / w0;
    }
  }
  w.assign(nb * dim, 0.0);
  h.assign(n * dim, 0.0);
  z.assign(n * dim, 0.0);
  wsum.assign(n, 0.0);
  ok.assign(n, 0);
  sat.assign(n, 1.0);
  dsat.assign(n, 0.0);
  d2sat.assign(n, 0.0);
  kr.assign(n, 1.0);
  dkr.assign(n, 0.0);
  grad.assign(n * dim, 0.0);
  qh.assign(nb, 0.0);
  rsum.assign(n, 0.0);
  div.assign(n, 0.0);
  broken.assign(nb, 0);
  if (static_cast<Index>(fam.precut.size()) == nb) broken = fam.precut;
  update_all();
}

template <int D>
void Flow::Impl::update_point(Index i) {
  using Mat = Eigen::Matrix<double, D, D>;
  const double* vol = pts.volume.data();
  Mat k = Mat::Zero();
  double zz[D] = {};
  double ws = 0.0;
  int unbroken = 0;
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    if (broken[b]) continue;
    const double* x = xi.data() + b * D;
    const double wv = omega[b] * vol[fam.neighbors[b]];
    for (int a = 0; a < D; ++a)
      for (int c = 0; c < D; ++c) k(a, c) += wv * x[a] * x[c];
    for (int a = 0; a < D; ++a) zz[a] += wv * x[a];
    ws += wv;
    ++unbroken;
  }
  bool good = unbroken >= D;
  if (good) {
    Eigen::SelfAdjointEigenSolver<Mat> es;
    es.computeDirect(k, Eigen::EigenvaluesOnly);
    const double lmax = es.eigenvalues()(D - 1);
    const double lmin = es.eigenvalues()(0);
    good = lmax > 0.0 && std::isfinite(lmax) && lmin >= opt.shape_rcond_min * lmax;
  }
  ok[i] = good ? 1 : 0;
  Mat inv = Mat::Zero();
  if (good) {
    inv = k.inverse();
    inv = (0.5 * (inv + inv.transpose())).eval();
  }
  double hh[D] = {};
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    double* g = w.data() + b * D;
    if (broken[b] || !good) {
      for (int a = 0; a < D; ++a) g[a] = 0.0;
      continue;
    }
    const double* x = xi.data() + b * D;
    const double vj = vol[fam.neighbors[b]];
    for (int a = 0; a < D; ++a) {
      double s = 0.0;
      for (int c = 0; c < D; ++c) s += inv(a, c) * x[c];
      g[a] = omega[b] * s;
      hh[a] += vj * g[a];
    }
  }
  for (int a = 0; a < D; ++a) {
    h[i * D + a] = hh[a];
    z[i * D + a] = zz[a];
  }
  wsum[i] = ws;
}

void Flow::Impl::update_all() {
  eval_valid = false;  // new bonds: pass 1's state is stale
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    if (dim == 2) {
      update_point<2>(i);
    } else {
      update_point<3>(i);
    }
  }
  degenerate.clear();
  for (Index i = 0; i < n; ++i) {
    if (!ok[i]) degenerate.push_back(i);
  }
}

// Pass 1: retention state, grad Phi_i, Qh_b of i's bonds and rsum_i.
template <int D>
void Flow::Impl::evaluate(const double* p) const {
  const double* vol = pts.volume.data();
  std::atomic<Index> bad{-1};
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const MaterialConstants& m = mats[mat_of[i]];
    const double pi = p[i];
    if (!std::isfinite(pi)) store_min(bad, i);
    if (!m.saturated) {
      const material::RetentionState rs = material::evaluate(m.retention, pi);
      sat[i] = rs.saturation;
      dsat[i] = rs.d_saturation;
      d2sat[i] = rs.d2_saturation;
      kr[i] = rs.relative_permeability;
      dkr[i] = rs.d_relative_permeability;
    }
    double* gi = grad.data() + i * D;
    if (ok[i]) {
      double g[D] = {};
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const double phi = p[fam.neighbors[b]] - pi - grav[b];
        const double wv = phi * vol[fam.neighbors[b]];
        const double* wb = w.data() + b * D;
        for (int a = 0; a < D; ++a) g[a] += wv * wb[a];
      }
      for (int a = 0; a < D; ++a) gi[a] = g[a];
      const double lami = m.mobility * kr[i];
      const double ci = cst0[i] * skr(i);
      double rs = 0.0;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) {
          qh[b] = 0.0;
          continue;
        }
        const Index j = fam.neighbors[b];
        const double phi = p[j] - pi - grav[b];
        const double r = phi - dot<D>(g, xi.data() + b * D);
        qh[b] = -lami * dot<D>(g, w.data() + b * D) - omega[b] * ci * r;
        rs += omega[b] * vol[j] * r;
      }
      rsum[i] = rs;
    } else {
      for (int a = 0; a < D; ++a) gi[a] = 0.0;
      const double kap = kap0[i] * kr[i];
      double rs = 0.0;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) {
          qh[b] = 0.0;
          continue;
        }
        const Index j = fam.neighbors[b];
        const double phil = (p[j] - pi - grav[b]) / len[b];
        qh[b] = -omega[b] * kap * phil;
        rs += omega[b] * vol[j] * phil;
      }
      rsum[i] = rs;
    }
  }
  if (bad.load() >= 0) {
    throw NumericalError("flow: non-finite pressure at point " + std::to_string(bad.load()));
  }
}

// Pass 2: D_i = sum_j rho (Qh_ij - Qh_ji) V_j.
void Flow::Impl::gather_divergence() const {
  const double* vol = pts.volume.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double s = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (broken[b]) continue;
      s += (qh[b] - qh[fam.reverse[b]]) * vol[fam.neighbors[b]];
    }
    div[i] = s;
  }
}

void Flow::Impl::check_step(const FlowStep& step) const {
  auto need = [&](std::span<const double> s, bool required, const char* what) {
    if ((required || !s.empty()) && static_cast<Index>(s.size()) != n) {
      throw InputError("", std::string("flow: ") + what + " must have one value per point");
    }
  };
  if (!(step.dt > 0.0)) throw InputError("", "flow: time step must be positive");
  need(step.pressure_n, true, "pressure_n");
  need(step.volumetric_strain_n, false, "volumetric_strain_n");
  need(step.volumetric_rate, false, "volumetric_rate");
  need(step.source, false, "source");
  need(step.drained_compliance, false, "drained_compliance");
  need(step.pressure_reference, !step.drained_compliance.empty(), "pressure_reference");
  if (!(step.beta3 > 0.0 && step.beta3 <= 1.0)) {
    throw InputError("", "flow: beta3 must lie in (0, 1]");
  }
}

void Flow::Impl::build_pattern() const {
  if (have_pattern) return;
  adj_off.assign(n + 1, 0);
  std::vector<std::vector<Index>> mark(nt, std::vector<Index>(n, -1));
  // The 2 delta stencil {i} U H_i U (U_{j in H_i} H_j), counted then listed.
  for (int pass = 0; pass < 2; ++pass) {
    for (auto& mk : mark) std::fill(mk.begin(), mk.end(), -1);
#pragma omp parallel for num_threads(nt) schedule(dynamic, 64)
    for (Index i = 0; i < n; ++i) {
      Index* mk = mark[thread_id()].data();
      Index count = 0;
      Index pos = pass == 1 ? adj_off[i] : 0;
      auto visit = [&](Index q) {
        if (mk[q] != i) {
          mk[q] = i;
          if (pass == 1) {
            adj[pos++] = q;
          } else {
            ++count;
          }
        }
      };
      visit(i);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const Index j = fam.neighbors[b];
        visit(j);
        for (Index d = fam.begin(j); d < fam.end(j); ++d) visit(fam.neighbors[d]);
      }
      if (pass == 0) {
        adj_off[i + 1] = count;
      } else {
        std::sort(adj.begin() + adj_off[i], adj.begin() + adj_off[i + 1]);
      }
    }
    if (pass == 0) {
      for (Index i = 0; i < n; ++i) adj_off[i + 1] += adj_off[i];
      adj.assign(adj_off[n], 0);
    }
  }
  Index max_adj = 0;
  for (Index i = 0; i < n; ++i) max_adj = std::max(max_adj, adj_off[i + 1] - adj_off[i]);
  pattern = linalg::block_pattern(adj_off, adj, 1);
  for (Index i = 0; i < n; ++i) {
    if (pattern.row_ptr[i + 1] - pattern.row_ptr[i] != adj_off[i + 1] - adj_off[i] ||
        (adj_off[i + 1] > adj_off[i] && pattern.col[pattern.row_ptr[i]] != adj[adj_off[i]])) {
      throw NumericalError("flow: unexpected tangent pattern layout");
    }
  }
  slot.assign(nt, std::vector<Index>(n, -1));
  rowbuf.assign(nt, std::vector<double>(max_adj, 0.0));
  have_pattern = true;
}

// Storage and volume coupling of row i: V_i (A_n + dt vdot) m'(p), m' = C (1 + p/K_w) +
// S/K_w (retention state of evaluate(p)).
double Flow::Impl::storage_diagonal(Index i, const double* p, const FlowStep& step) const {
  const MaterialConstants& m = mats[mat_of[i]];
  const double vi = pts.volume[i];
  const double an = m.phi0 + (step.volumetric_strain_n.empty() ? 0.0 : step.volumetric_strain_n[i]);
  const double vd = step.volumetric_rate.empty() ? 0.0 : step.volumetric_rate[i];
  double dv = step.dt * vd;
  double d = 0.0;
  if (opt.paper_storage) {
    // d/dp [A_n C(p) (p - p_n) + S(p) dv(p)], C = S' + S/K_w.
    const double cap = dsat[i] + sat[i] / m.kw;
    const double dcap = d2sat[i] + dsat[i] / m.kw;
    if (!step.drained_compliance.empty()) {
      const double cb = step.drained_compliance[i] / step.beta3;
      dv += cb * (p[i] - step.pressure_reference[i]);
      d += vi * sat[i] * cb;
    }
    d += vi * (an * (dcap * (p[i] - step.pressure_n[i]) + cap) + dsat[i] * dv);
  } else {
    const double mp = dsat[i] * (1.0 + p[i] / m.kw) + sat[i] / m.kw;
    if (!step.drained_compliance.empty()) {
      const double cb = step.drained_compliance[i] / step.beta3;
      dv += cb * (p[i] - step.pressure_reference[i]);
      d += vi * sat[i] * (1.0 + p[i] / m.kw) * cb;
    }
    d += vi * (an + dv) * mp;
  }
  return d;
}

// The tangent-linear of evaluate() + gather_divergence() at the linearize() state, along
// v. Pass 1 per point i: the gradient's change G_i = sum_b V_j w_b (v_j - v_i) and, per
// bond, dQh_b = -dlam_i v_i g_i . w_b - lam_i G_i . w_b - omega_b (dc_i v_i r_b + c_i dr_b),
// dr_b = (v_j - v_i) - G_i . xi_b (bond-based at degenerate points); pass 2 the storage
// diagonal and dt V_i sum_b (dQh_b - dQh_r) V_j, as the residual gathers Qh.
template <int D>
void Flow::Impl::product(const double* v, double* out) const {
  const double* vol = pts.volume.data();
  const double* p = lin_p.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const MaterialConstants& m = mats[mat_of[i]];
    const double pi = p[i], vi = v[i];
    if (ok[i]) {
      const double* hi = h.data() + i * D;
      const double* gi = lin_grad.data() + i * D;
      double gv[D];
      for (int a = 0; a < D; ++a) gv[a] = -hi[a] * vi;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        const double s = vol[j] * v[j];
        const double* wb = w.data() + b * D;
        for (int a = 0; a < D; ++a) gv[a] += s * wb[a];
      }
      // As skr() / sdkr(): the paper's stabilization carries no k_r.
      const bool paper = opt.stabilization == material::StabilizationForm::paper;
      const double lami = m.mobility * lin_kr[i];
      const double dlami = m.mobility * lin_dkr[i] * vi;
      const double ci = cst0[i] * (paper ? 1.0 : lin_kr[i]);
      const double dci = paper ? 0.0 : cst0[i] * lin_dkr[i] * vi;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) {
          lin_dq[b] = 0.0;
          continue;
        }
        const Index j = fam.neighbors[b];
        const double* wb = w.data() + b * D;
        const double* xb = xi.data() + b * D;
        const double r = p[j] - pi - grav[b] - dot<D>(gi, xb);
        const double dr = v[j] - vi - dot<D>(gv, xb);
        lin_dq[b] =
            -dlami * dot<D>(gi, wb) - lami * dot<D>(gv, wb) - omega[b] * (dci * r + ci * dr);
      }
    } else {
      const double kap = kap0[i] * lin_kr[i];
      const double dkap = kap0[i] * lin_dkr[i] * vi;
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) {
          lin_dq[b] = 0.0;
          continue;
        }
        const Index j = fam.neighbors[b];
        const double phi = p[j] - pi - grav[b];
        lin_dq[b] = -omega[b] * (dkap * phi + kap * (v[j] - vi)) / len[b];
      }
    }
  }
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double s = 0.0;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (broken[b]) continue;
      s += (lin_dq[b] - lin_dq[fam.reverse[b]]) * vol[fam.neighbors[b]];
    }
    out[i] = lin_diag[i] * v[i] + lin_dt * vol[i] * s;
  }
}

template <int D>
void Flow::Impl::tangent_rows(const double* p, const FlowStep& step, linalg::CsrMatrix& a) const {
  const double* vol = pts.volume.data();
  const double dt = step.dt;
#pragma omp parallel for num_threads(nt) schedule(dynamic, 16)
  for (Index i = 0; i < n; ++i) {
    const int t = thread_id();
    Index* slot_of = slot[t].data();
    double* buf = rowbuf[t].data();
    const Index a0 = adj_off[i];
    const Index na = adj_off[i + 1] - a0;
    for (Index s = 0; s < na; ++s) slot_of[adj[a0 + s]] = s;
    std::fill(buf, buf + na, 0.0);
    auto at = [&](Index q) -> double& { return buf[slot_of[q]]; };
    const double vi = vol[i];
    at(i) += storage_diagonal(i, p, step);
    const double fac = dt * vi;
    // Own states Qh_b, b = (i -> j).
    if (ok[i]) {
      const double* hi = h.data() + i * D;
      const double* zi = z.data() + i * D;
      const double* gi = grad.data() + i * D;
      const double lami = lam(i);
      const double ci = cst0[i] * skr(i);
      const double dci = cst0[i] * sdkr(i);
      at(i) += fac * (lami * dot<D>(hi, hi) - dlam(i) * dot<D>(gi, hi) +
                      ci * (wsum[i] - dot<D>(hi, zi)) - dci * rsum[i]);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        const double vj = vol[j];
        const double* wb = w.data() + b * D;
        at(j) += fac * vj * (-lami * dot<D>(wb, hi) - ci * (omega[b] - dot<D>(wb, zi)));
      }
    } else {
      const double kap = kap0[i] * kr[i];
      double diag = -kap0[i] * dkr[i] * rsum[i];
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        const double c = omega[b] * kap * vol[j] / len[b];
        at(j) -= fac * c;
        diag += c;
      }
      at(i) += fac * diag;
    }
    // Reverse states Qh_r, r = (j -> i), of the neighbours (entering with a minus sign).
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (broken[b]) continue;
      const Index j = fam.neighbors[b];
      const Index r = fam.reverse[b];
      const double f = -fac * vol[j];
      const double phir = p[i] - p[j] - grav[r];
      if (ok[j]) {
        const double* hj = h.data() + j * D;
        const double* gj = grad.data() + j * D;
        const double* wr = w.data() + r * D;
        const double* xr = xi.data() + r * D;
        const double lamj = lam(j);
        const double cj = cst0[j] * skr(j);
        const double dcj = cst0[j] * sdkr(j);
        const double rr = phir - dot<D>(gj, xr);
        at(j) += f * (lamj * dot<D>(hj, wr) - dlam(j) * dot<D>(gj, wr) +
                      omega[r] * cj * (1.0 - dot<D>(hj, xr)) - dcj * omega[r] * rr);
        // Through grad Phi_j (p_l, l in the family of j): f (-lam_j V_l w_d . w_r -
        // omega_r c_j (delta_li - V_l w_d . x_r)) = V_l w_d . u - f omega_r c_j delta_li
        // with u = f (omega_r c_j x_r - lam_j w_r); r itself is intact, so l = i occurs.
        double u[D];
        for (int c = 0; c < D; ++c) u[c] = f * (omega[r] * cj * xr[c] - lamj * wr[c]);
        at(i) -= f * omega[r] * cj;
        for (Index d = fam.begin(j); d < fam.end(j); ++d) {
          if (broken[d]) continue;
          const Index l = fam.neighbors[d];
          at(l) += vol[l] * dot<D>(w.data() + d * D, u);
        }
      } else {
        const double kap = kap0[j] * kr[j];
        const double c = omega[r] * kap / len[r];
        at(i) += f * (-c);
        at(j) += f * (c - kap0[j] * dkr[j] * omega[r] * phir / len[r]);
      }
    }
    double* out = a.val.data() + a.row_ptr[i];
    std::copy(buf, buf + na, out);
  }
}

// ---------------------------------------------------------------------------------------

Flow::Flow(const discretization::Points& points, const discretization::Family& family,
           std::vector<FlowMaterial> materials, std::vector<std::int32_t> material_of_point,
           FlowOptions options)
    : impl_(std::make_unique<Impl>(points, family, std::move(materials),
                                   std::move(material_of_point), options)) {}

Flow::~Flow() = default;
Flow::Flow(Flow&&) noexcept = default;
Flow& Flow::operator=(Flow&&) noexcept = default;

int Flow::dim() const {
  return impl_->dim;
}
Index Flow::num_points() const {
  return impl_->n;
}
Index Flow::num_dofs() const {
  return impl_->n;
}

const std::vector<Index>& Flow::update_bonds(std::span<const std::uint8_t> broken) {
  Impl& m = *impl_;
  if (static_cast<Index>(broken.size()) != m.nb) {
    throw InputError("", "flow: bond state must have one flag per bond");
  }
  for (Index b = 0; b < m.nb; ++b) m.broken[b] = broken[b] ? 1 : 0;
  m.update_all();
  return m.degenerate;
}

const std::vector<Index>& Flow::degenerate_points() const {
  return impl_->degenerate;
}

namespace {
void check_size(std::size_t size, Index n, const char* what) {
  if (static_cast<Index>(size) != n) {
    throw InputError("", std::string("flow: ") + what + " has the wrong length");
  }
}
}  // namespace

void Flow::residual(std::span<const double> p, const FlowStep& step, std::span<double> r) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  check_size(r.size(), m.n, "residual");
  m.check_step(step);
  m.evaluate_any(p);
  m.gather_divergence();
  const double* vol = m.pts.volume.data();
  const double dt = step.dt;
  // S(p_n): once per step (the residuals of a step share p_n; kept with the p_n it is of).
  if (!(m.satn_p.size() == step.pressure_n.size() &&
        std::equal(step.pressure_n.begin(), step.pressure_n.end(), m.satn_p.begin()))) {
    m.satn.resize(m.n);
#pragma omp parallel for num_threads(m.nt) schedule(static)
    for (Index i = 0; i < m.n; ++i) {
      const MaterialConstants& c = m.mats[m.mat_of[i]];
      m.satn[i] =
          c.saturated ? 1.0 : material::evaluate(c.retention, step.pressure_n[i], false).saturation;
    }
    m.satn_p.assign(step.pressure_n.begin(), step.pressure_n.end());
  }
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    const MaterialConstants& c = m.mats[m.mat_of[i]];
    const double an =
        c.phi0 + (step.volumetric_strain_n.empty() ? 0.0 : step.volumetric_strain_n[i]);
    const double vd = step.volumetric_rate.empty() ? 0.0 : step.volumetric_rate[i];
    const double src = step.source.empty() ? 0.0 : step.source[i];
    const double pn = step.pressure_n[i];
    const double sn = m.satn[i];
    // m(p) - m(p_n) = (S - S_n) + (S p - S_n p_n)/K_w: no cancellation of the 1 in
    // 1 + p/K_w, so a saturated residual keeps its digits.
    const double mass = m.sat[i] * (1.0 + p[i] / c.kw);
    const double dmass = (m.sat[i] - sn) + (m.sat[i] * p[i] - sn * pn) / c.kw;
    double dv = dt * vd;
    if (!step.drained_compliance.empty())
      dv += step.drained_compliance[i] * (p[i] - step.pressure_reference[i]) / step.beta3;
    if (m.opt.paper_storage) {
      const double cap = m.dsat[i] + m.sat[i] / c.kw;  // C(p) = dS/dp + S/K_w
      r[i] = vol[i] * (an * cap * (p[i] - pn) + m.sat[i] * dv + dt * (m.div[i] - src));
    } else {
      r[i] = vol[i] * (an * dmass + mass * dv + dt * (m.div[i] - src));
    }
  }
}

const linalg::CsrMatrix& Flow::tangent_pattern() const {
  impl_->build_pattern();
  return impl_->pattern;
}

void Flow::tangent(std::span<const double> p, const FlowStep& step, linalg::CsrMatrix& a) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  m.check_step(step);
  m.build_pattern();
  if (a.rows != m.pattern.rows || a.nnz() != m.pattern.nnz() ||
      static_cast<Index>(a.val.size()) != m.pattern.nnz()) {
    throw InputError("", "flow: tangent matrix does not have tangent_pattern()");
  }
  m.evaluate_any(p);
  if (m.dim == 2) {
    m.tangent_rows<2>(p.data(), step, a);
  } else {
    m.tangent_rows<3>(p.data(), step, a);
  }
}

void Flow::linearize(std::span<const double> p, const FlowStep& step) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  m.check_step(step);
  m.evaluate_any(p);
  m.lin_p.assign(p.begin(), p.end());
  m.lin_grad = m.grad;
  m.lin_kr = m.kr;
  m.lin_dkr = m.dkr;
  m.lin_diag.resize(m.n);
  m.lin_dq.resize(m.nb);
  m.lin_dt = step.dt;
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) m.lin_diag[i] = m.storage_diagonal(i, p.data(), step);
  m.linearized = true;
}

void Flow::tangent_product(std::span<const double> v, std::span<double> out) const {
  const Impl& m = *impl_;
  if (!m.linearized) throw InputError("", "flow: tangent_product before linearize");
  check_size(v.size(), m.n, "v");
  check_size(out.size(), m.n, "product");
  if (m.dim == 2) {
    m.product<2>(v.data(), out.data());
  } else {
    m.product<3>(v.data(), out.data());
  }
}

linalg::CsrMatrix Flow::conductance_pattern(const discretization::Family& sub) const {
  if (sub.num_points() != impl_->n) throw InputError("", "flow: sub-family of another size");
  return family_pattern(sub, 1);
}

void Flow::conductance_matrix(const discretization::Family& sub, std::span<const Index> parent,
                              linalg::CsrMatrix& a) const {
  const Impl& m = *impl_;
  if (!m.linearized) throw InputError("", "flow: conductance_matrix before linearize");
  if (sub.num_points() != m.n || static_cast<Index>(parent.size()) != sub.num_bonds() ||
      a.rows != m.n) {
    throw InputError("",
                     "flow: conductance_matrix needs a sub-family, its parents and its pattern");
  }
  const double* vol = m.pts.volume.data();
  std::vector<double> kappa(m.n, 0.0);
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    double s = 0.0;
    for (Index k = sub.begin(i); k < sub.end(i); ++k) s += m.len[parent[k]] * vol[sub.neighbors[k]];
    if (s > 0.0) kappa[i] = m.dim * m.mats[m.mat_of[i]].mobility * m.lin_kr[i] / s;
  }
  std::atomic<Index> missing{-1};
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    for (Index q = a.row_ptr[i]; q < a.row_ptr[i + 1]; ++q) a.val[q] = 0.0;
    const Index di = a.find(i, i);
    if (di < 0) {
      store_min(missing, i);
      continue;
    }
    double diag = m.lin_diag[i];
    for (Index k = sub.begin(i); k < sub.end(i); ++k) {
      const Index b = parent[k];
      if (m.broken[b]) continue;
      const Index j = sub.neighbors[k];
      const double c = m.lin_dt * vol[i] * vol[j] * (kappa[i] + kappa[j]) / m.len[b];
      const Index q = a.find(i, j);
      if (q < 0) {
        store_min(missing, i);
        break;
      }
      a.val[q] -= c;
      diag += c;
    }
    a.val[di] += diag;
  }
  if (missing.load() >= 0) {
    throw InputError("", "flow: conductance matrix pattern lacks row " +
                             std::to_string(missing.load()) + "'s entries");
  }
}

void Flow::divergence(std::span<const double> p, std::span<double> out) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  check_size(out.size(), m.n, "divergence output");
  m.evaluate_any(p);
  m.gather_divergence();
  std::copy(m.div.begin(), m.div.end(), out.begin());
}

void Flow::potential_gradient(std::span<const double> p, std::span<double> out) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  check_size(out.size(), m.n * m.dim, "gradient output");
  m.evaluate_any(p);
  std::copy(m.grad.begin(), m.grad.end(), out.begin());
}

void Flow::flux(std::span<const double> p, std::span<double> out) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  check_size(out.size(), m.n * m.dim, "flux output");
  m.evaluate_any(p);
  for (Index i = 0; i < m.n; ++i) {
    const double l = m.lam(i);
    for (int a = 0; a < m.dim; ++a) out[i * m.dim + a] = -l * m.grad[i * m.dim + a];
  }
}

double Flow::water_mass(std::span<const double> p, std::span<const double> eps_v) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  if (!eps_v.empty()) check_size(eps_v.size(), m.n, "eps_v");
  // The points' water on the threads, summed serially in point order (deterministic).
  m.mass_point.resize(m.n);
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    const MaterialConstants& c = m.mats[m.mat_of[i]];
    const double s = c.saturated ? 1.0 : material::evaluate(c.retention, p[i], false).saturation;
    const double a = c.phi0 + (eps_v.empty() ? 0.0 : eps_v[i]);
    m.mass_point[i] = c.rho_w * a * s * (1.0 + p[i] / c.kw) * m.pts.volume[i];
  }
  double total = 0.0;
  for (Index i = 0; i < m.n; ++i) total += m.mass_point[i];
  return total;
}

void Flow::saturation(std::span<const double> p, std::span<double> out) const {
  const Impl& m = *impl_;
  check_size(p.size(), m.n, "p");
  check_size(out.size(), m.n, "saturation output");
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    const MaterialConstants& c = m.mats[m.mat_of[i]];
    out[i] = c.saturated ? 1.0 : material::evaluate(c.retention, p[i], false).saturation;
  }
}

void Flow::porosity(std::span<const double> eps_v, std::span<double> out) const {
  const Impl& m = *impl_;
  if (!eps_v.empty()) check_size(eps_v.size(), m.n, "eps_v");
  check_size(out.size(), m.n, "porosity output");
  for (Index i = 0; i < m.n; ++i) {
    const double phi0 = m.mats[m.mat_of[i]].phi0;
    out[i] = eps_v.empty() ? phi0 : physics::porosity(phi0, eps_v[i]);
  }
}

void Flow::undrained_coefficients(const UndrainedStep& step, std::span<double> base,
                                  std::span<double> slope) const {
  const Impl& m = *impl_;
  check_size(base.size(), m.n, "predictor base");
  check_size(slope.size(), m.n, "predictor slope");
  check_size(step.pressure_n.size(), m.n, "pressure_n");
  auto opt_size = [&](std::span<const double> s, const char* what) {
    if (!s.empty()) check_size(s.size(), m.n, what);
  };
  opt_size(step.pressure_rate_n, "pressure_rate_n");
  opt_size(step.volumetric_strain_n, "volumetric_strain_n");
  opt_size(step.volumetric_rate_n, "volumetric_rate_n");
  opt_size(step.source_n, "source_n");
  opt_size(step.skeleton_compliance, "skeleton_compliance");
  opt_size(step.volumetric_acceleration_n, "volumetric_acceleration_n");
  if (step.newmark_volume_rate && !(step.beta1 >= 0.5 && step.beta2 >= 0.5)) {
    throw InputError("", "flow: Newmark beta1, beta2 must be >= 0.5");
  }
  if (!(step.dt > 0.0)) throw InputError("", "flow: time step must be positive");
  if (!(step.beta3 > 0.0 && step.beta3 <= 1.0)) {
    throw InputError("", "flow: beta3 must lie in (0, 1]");
  }
  m.evaluate_any(step.pressure_n);  // retention state at p_n, D_n
  m.gather_divergence();
  const double dt = step.dt, b3 = step.beta3;
  for (Index i = 0; i < m.n; ++i) {
    const MaterialConstants& c = m.mats[m.mat_of[i]];
    const double eps = step.volumetric_strain_n.empty() ? 0.0 : step.volumetric_strain_n[i];
    const double phi = physics::porosity(c.phi0, eps);
    const double storage = phi * (m.dsat[i] + m.sat[i] / c.kw);
    if (!(storage > 0.0) || !std::isfinite(storage)) {
      throw NumericalError("flow: non-positive undrained storage at point " + std::to_string(i));
    }
    const double vdn = step.volumetric_rate_n.empty() ? 0.0 : step.volumetric_rate_n[i];
    const double pdn = step.pressure_rate_n.empty() ? 0.0 : step.pressure_rate_n[i];
    const double src = step.source_n.empty() ? 0.0 : step.source_n[i];
    const double sn = m.sat[i];
    // beta3 dt vdot_n+1 = g d eps_v + h: g = 1, h = -(1 - beta3) dt vdot_n (design §6.4), or
    // the Newmark velocity (64) (UndrainedStep::newmark_volume_rate).
    double g = 1.0, h = -(1.0 - b3) * dt * vdn;
    if (step.newmark_volume_rate) {
      const double r = step.beta2 / step.beta1;
      const double van =
          step.volumetric_acceleration_n.empty() ? 0.0 : step.volumetric_acceleration_n[i];
      g = 2.0 * r * b3;
      h = -b3 * dt * ((2.0 * r - 1.0) * vdn + dt * (r - 1.0) * van);
    }
    slope[i] = -sn * g / storage;
    const double pn = step.pressure_n[i];
    double flux = step.explicit_flow ? b3 * dt * m.div[i] : 0.0;  // (71): outflow positive
    if (step.explicit_flow && step.limit_explicit_flow) {
      // UndrainedStep::limit_explicit_flow: the drained pressure of the flux kept within
      // the bounds.
      const double lo = std::min(pn, step.pressure_bounds[0]);
      const double hi = std::max(pn, step.pressure_bounds[1]);
      const double drained =
          storage +
          (step.skeleton_compliance.empty() ? 0.0 : sn * sn * step.skeleton_compliance[i]);
      const double pd = std::clamp(pn - flux / drained, lo, hi);
      flux = (pn - pd) * drained;
    }
    const double p_flux = pn - flux / storage;
    base[i] = p_flux + (-sn * h + (step.explicit_flow ? b3 * dt * src : 0.0)) / storage +
              (1.0 - b3) * dt * pdn;
  }
}

void volume_rates(std::span<const double> increment, double dt, double beta1, double beta2,
                  double beta3, std::span<const double> rate_n,
                  std::span<const double> acceleration_n, std::span<double> rate,
                  std::span<double> acceleration) {
  const std::size_t n = increment.size();
  if (acceleration_n.empty()) {
    for (std::size_t i = 0; i < n; ++i) rate[i] = beta3_rate(increment[i], dt, beta3, rate_n[i]);
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    rate[i] = newmark_rate(increment[i], dt, beta1, beta2, rate_n[i], acceleration_n[i]);
    acceleration[i] = newmark_acceleration(increment[i], dt, beta1, rate_n[i], acceleration_n[i]);
  }
}

void Flow::predictor(const UndrainedStep& step, std::span<const double> deps_v,
                     std::span<double> p_tilde, std::span<double> dp_deps) const {
  const Impl& m = *impl_;
  check_size(deps_v.size(), m.n, "deps_v");
  undrained_coefficients(step, p_tilde, dp_deps);
  for (Index i = 0; i < m.n; ++i) p_tilde[i] += dp_deps[i] * deps_v[i];
}

void Flow::saturation_pressure(std::span<const double> p_tilde, std::span<const double> dp_deps,
                               std::span<double> sp, std::span<double> dsp) const {
  const Impl& m = *impl_;
  check_size(p_tilde.size(), m.n, "p_tilde");
  check_size(dp_deps.size(), m.n, "dp_deps");
  check_size(sp.size(), m.n, "sp");
  check_size(dsp.size(), m.n, "dsp");
  // Per point, on the flow's threads (every mechanical residual of the undrained split
  // evaluates it); no k_r.
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    const MaterialConstants& c = m.mats[m.mat_of[i]];
    material::RetentionState rs;
    if (!c.saturated) rs = material::evaluate(c.retention, p_tilde[i], false);
    sp[i] = rs.saturation * p_tilde[i];
    dsp[i] = (rs.saturation + p_tilde[i] * rs.d_saturation) * dp_deps[i];
  }
}

}  // namespace ppm::physics
