// Internal force and tangent of the peridynamic skeleton (design §6.1; paper (7)-(11),
// (18)-(23), (33), (45)-(49)).
//
// Notation, per bond b = (i -> j): xi = x_j - x_i (minimum image on periodic axes),
// eta = u_j - u_i, Y = xi + eta, rho = 1 - broken_b, omega = omega(|xi|; delta) of point
// i's material, V_j the neighbour's volume. r = reverse[b] is the bond (j -> i).
//
//  * Correspondence point i (10), (11), (45): K_i = sum_j rho omega xi (x) xi V_j,
//    wk_b = rho omega K_i^-1 xi, F_i = I + sum_j eta (x) wk_b V_j, R = Y - F_i xi,
//    Tbar_i<b> = rho omega (P_i K_i^-1 xi + s_i R) with the dimensionless stabilization of
//    design §6.1: s_i = G_s (c / delta) / omegabar0_i, omegabar0_i = omega0_i / V_H,
//    omega0_i = sum over ALL bonds of omega V_j (8), V_H = pi delta^2 (2D), 4/3 pi delta^3;
//    physics.stabilization: paper gives the paper's s_i = G C / omega0_i, C = 18 K/(pi
//    delta^4) of (7) as printed (material::StabilizationForm).
//    Small strain: P = sigma0 + lambda tr(eps) 1 + 2 mu eps, eps = sym(F - I) (2D plane
//    strain: the 3D lambda, mu on the in-plane tensors). Neo-Hookean (compressible):
//    W = mu/2 (tr C - dim) - mu ln J + lambda/2 (ln J)^2 + sigma0 : E, E = (C - 1)/2, so
//    P = mu F + (lambda ln J - mu) F^-T + F sigma0 (in 2D the out-of-plane stretch is 1,
//    which leaves the plane-strain formulas identical with 2 x 2 tensors).
//  * Water (design §6.1, (46)-(48) read consistently): S T_w,i<b> = omega (S p)_i W_i
//    K_i^-1 xi on every bond, broken or not (omega, not rho omega); W = 1 for small strain,
//    the ordinary model and degenerate points, W = J F^-T for neo-Hookean (47). The total
//    state is T = Tbar - S T_w, so sigma0 = S p 1 cancels bond by bond in an intact body.
//    MechanicsOptions::paper_water_force: the paper's (46), (49), (52) as printed — every
//    load q negated (set_water) and, on broken bonds, K_w^-1 xi replaced by the ordinary
//    kernel (dim/m0) xi (water_kxi).
//  * Ordinary (LPS) point (18)-(23): e = |Y| - |xi|, theta = (dim/m_v) sum rho omega |xi| e
//    V_j, t = rho omega [alpha e + kappa' |xi| theta + p0 dim |xi| / m_v], T = t Y/|Y|, with
//    alpha = beta G / m_v and kappa' = dim K_dim / m_v - alpha / dim, i.e.
//    t = (dim K_dim theta / m_v) omega x + (beta G / m_v) omega (e - theta x / dim):
//    3D K_dim = K, beta = 15; 2D plane strain K_dim = kappa = K + G/3, beta = 8. Initial
//    stress: only its isotropic part p0 = tr(sigma0)/dim enters (energy p0 theta).
//    Energy density W = K_dim theta^2 / 2 + alpha/2 sum rho omega e_d^2 V_j + p0 theta.
//  * Degenerate correspondence point (rcond(K) < shape_rcond_min or fewer than dim unbroken
//    bonds): no correspondence part, no initial stress; each unbroken bond gets the linear
//    spring T_i<b> = rho omega k_i ((xi . eta) / |xi|^3) xi, k_i = c V_H / (2 omega0_i): half
//    the bond-based (PMB) pair stiffness on each side, so a full family of such springs
//    has the PMB bulk modulus. Energy 1/2 sum_j rho omega k_i (xi . eta)^2 / |xi|^3 V_j.
//    Its water force uses the isotropic shape tensor K = (m0/dim) 1, m0 = sum over all
//    bonds of omega |xi|^2 V_j (30). Ordinary points keep the LPS law (finite for any
//    m_v > 0) and only their water force takes that fallback.
//  * Hanging point (deviation from design §6.1): its unbroken bonds do not span every
//    direction, i.e. fewer than dim unbroken bonds or lambda_min(K_unbroken) <= 1e-10
//    lambda_max (collinear / coplanar bonds; kHangingRcond, kept apart from the looser
//    shape_rcond_min), whatever the material model. Such a point is a mechanism (its
//    springs have no stiffness across the bonds), so it carries no water force: S T_w = 0
//    on every bond b = (i -> j) where i or j is hanging, in both directions of the pair,
//    for the bulk load S p and the fracture load S_f p_f alike (a grain surrounded by
//    water feels no net force). hw_i then sums only the bonds that carry water, and the
//    neo-Hookean W' term, the undrained coupling and the fracture-load tangent skip those
//    pairs. A scene without hanging points is unchanged bitwise. The points of a fragment
//    cut off from every support (set_detached_points; the same argument for a piece
//    surrounded by water) are treated the same way.
//  * f_int,i = -V_i sum_j V_j (T_i<ij> - T_j<ji>), gathered per point (pass 2) from the
//    per-point kinematics of pass 1; the tangent is assembled by rows the same way.
//  * Undrained coupling (WaterLoad::d_saturation_pressure_d_volumetric_strain, design
//    §6.4): with (S p)_i a function of eps_v,i = tr F_i - dim, whose derivative with
//    respect to u_b is g_ib (g_ij = V_j wk_b, g_ii = -h_i, as in dF/du), the water part of
//    f_int,i = V_i sum_j V_j (S T_w,ij - S T_w,ji) gains the rank-1 terms
//    V_i c_i (W_i hw_i) (x) g_ib (own) and -V_i V_j omega_ji c_j (W_j K_w,j^-1 xi_ji) (x) g_jb
//    (neighbour j, every bond, broken included), c = d(S p)/d eps_v.
#include "physics/mechanics.hpp"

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

enum class Kind : std::uint8_t { small, neo_hookean, ordinary, spring };

/// lambda_min / lambda_max of the unbroken shape tensor at or below which a point's
/// unbroken bonds count as not spanning every direction (a hanging point; header comment).
/// Rank-deficient tensors (collinear or coplanar bonds) give round-off, ~1e-16; kept apart
/// from the (looser) MechanicsOptions::shape_rcond_min of the spring fallback.
constexpr double kHangingRcond = 1e-10;

/// Per-material constants resolved once.
struct MaterialConstants {
  bool ordinary = false;
  material::StrainMeasure strain = material::StrainMeasure::small;
  material::Influence influence = material::Influence::constant;
  double lambda = 0.0;             ///< 3D Lame lambda = K - 2G/3
  double mu = 0.0;                 ///< G
  double k_dim = 0.0;              ///< K (3D), kappa = K + G/3 (2D)
  double beta = 0.0;               ///< 15 (3D), 8 (2D)
  double c = 0.0;                  ///< bond micromodulus
  double gs = 0.0;                 ///< G_s
  double c_paper = 0.0;            ///< the paper's C = 18 K / (pi delta^4) of (7)
  std::array<double, 9> sigma0{};  ///< dim x dim row-major, symmetrized
  double p0 = 0.0;                 ///< tr(sigma0) / dim
};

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

/// y = M x for a row-major D x D matrix.
template <int D>
inline void matvec(const double* m, const double* x, double* y) {
  for (int a = 0; a < D; ++a) y[a] = dot<D>(m + a * D, x);
}

/// Small-strain law: P = sigma0 + lambda tr(eps) 1 + 2 mu eps, W = sigma0:eps +
/// lambda/2 tr(eps)^2 + mu eps:eps; A_apqs = dP_ap / dF_qs.
template <int D>
void small_strain_law(const MaterialConstants& m, const double* f, double* p, double* a,
                      double* w) {
  double eps[D * D];
  for (int x = 0; x < D; ++x) {
    for (int y = 0; y < D; ++y) {
      eps[x * D + y] = 0.5 * (f[x * D + y] + f[y * D + x]) - (x == y ? 1.0 : 0.0);
    }
  }
  double tr = 0.0;
  for (int x = 0; x < D; ++x) tr += eps[x * D + x];
  double energy = 0.5 * m.lambda * tr * tr;
  for (int x = 0; x < D; ++x) {
    for (int y = 0; y < D; ++y) {
      const double e = eps[x * D + y];
      p[x * D + y] = m.sigma0[x * D + y] + 2.0 * m.mu * e + (x == y ? m.lambda * tr : 0.0);
      energy += m.mu * e * e + m.sigma0[x * D + y] * e;
    }
  }
  if (w) *w = energy;
  if (a) {
    for (int i = 0; i < D; ++i)
      for (int pp = 0; pp < D; ++pp)
        for (int q = 0; q < D; ++q)
          for (int s = 0; s < D; ++s) {
            double v = 0.0;
            if (i == pp && q == s) v += m.lambda;
            if (i == q && pp == s) v += m.mu;
            if (i == s && pp == q) v += m.mu;
            a[((i * D + pp) * D + q) * D + s] = v;
          }
  }
}

/// Neo-Hookean law (header comment) with the water factor wt = J F^-T and, when aw is
/// given, aw = sp d(J F^-T)/dF. Returns false when J <= 0.
template <int D>
bool neo_hookean_law(const MaterialConstants& m, const double* f, double sp, double* p, double* a,
                     double* w, double* wt, double* aw) {
  using Mat = Eigen::Matrix<double, D, D, Eigen::RowMajor>;
  const Eigen::Map<const Mat> fm(f);
  const double j = fm.determinant();
  if (!(j > 0.0)) return false;
  const Mat fit = fm.inverse().transpose();
  const double lnj = std::log(j);
  const Mat s0 = Eigen::Map<const Mat>(m.sigma0.data());
  Eigen::Map<Mat> pm(p);
  pm = m.mu * fm + (m.lambda * lnj - m.mu) * fit + fm * s0;
  if (w) {
    const Mat c = fm.transpose() * fm;
    const Mat e = 0.5 * (c - Mat::Identity());
    *w = 0.5 * m.mu * (c.trace() - D) - m.mu * lnj + 0.5 * m.lambda * lnj * lnj +
         (s0.array() * e.array()).sum();
  }
  if (wt) {
    Eigen::Map<Mat> wm(wt);
    wm = j * fit;
  }
  if (a) {
    const double b = m.lambda * lnj - m.mu;
    for (int i = 0; i < D; ++i)
      for (int pp = 0; pp < D; ++pp)
        for (int q = 0; q < D; ++q)
          for (int s = 0; s < D; ++s) {
            double v = m.lambda * fit(q, s) * fit(i, pp) - b * fit(i, s) * fit(q, pp);
            if (i == q) v += m.sigma0[s * D + pp];
            if (i == q && pp == s) v += m.mu;
            a[((i * D + pp) * D + q) * D + s] = v;
          }
  }
  if (aw) {
    for (int i = 0; i < D; ++i)
      for (int pp = 0; pp < D; ++pp)
        for (int q = 0; q < D; ++q)
          for (int s = 0; s < D; ++s) {
            aw[((i * D + pp) * D + q) * D + s] =
                sp * j * (fit(i, pp) * fit(q, s) - fit(i, s) * fit(q, pp));
          }
  }
  return true;
}

}  // namespace

struct Mechanics::Impl {
  const discretization::Points& pts;
  const discretization::Family& fam;
  std::vector<MaterialConstants> mats;
  std::vector<std::int32_t> mat_of;
  MechanicsOptions opt;
  discretization::FamilyOptions fam_opt;  ///< resolved periods
  int dim = 2;
  Index n = 0;
  Index nb = 0;
  int nt = 1;
  double horizon_volume = 0.0;

  // Per bond, fixed.
  std::vector<double> xi;     ///< [nb*dim]
  std::vector<double> len;    ///< [nb] |xi|
  std::vector<double> omega;  ///< [nb]
  // Per point, fixed.
  std::vector<double> omega0;  ///< [n] sum over all bonds of omega V_j (8)
  std::vector<double> m0;      ///< [n] sum over all bonds of omega |xi|^2 V_j
  std::vector<double> hw_raw;  ///< [n*dim] sum over all bonds of omega V_j xi

  // Bond state (update_bonds).
  std::vector<std::uint8_t> broken;  ///< [nb]
  std::vector<double> wk;            ///< [nb*dim] rho omega K^-1 xi (0 at degenerate points)
  std::vector<double> kinv;          ///< [n*dim*dim] (0 at degenerate points)
  std::vector<double> kinv_w;        ///< [n*dim*dim] shape-tensor inverse of the water force
  std::vector<double> h;             ///< [n*dim] sum_j V_j wk_b (= -g_ii)
  std::vector<double> hw;            ///< [n*dim] kinv_w sum_j omega V_j xi (all bonds)
  std::vector<double> z;             ///< [n*dim] sum_j rho omega V_j xi
  std::vector<double> zb;            ///< [n*dim] sum over broken bonds of omega V_j xi
  /// Every point a correspondence point with a regular shape tensor (Kind::small or
  /// neo_hookean): the residual may take the fused path (force_fused).
  bool all_correspondence = false;
  bool all_ordinary = false;  ///< every point Kind::ordinary (force_fused_ordinary)
  /// omega of every bond equals its reverse's (the fused residuals then skip the gather).
  bool omega_symmetric = false;
  std::vector<double> wsum;            ///< [n] sum_j rho omega V_j
  std::vector<double> mv;              ///< [n] m_v = sum_j rho omega |xi|^2 V_j (20)
  std::vector<double> stab;            ///< [n] s_i
  std::vector<double> spring_k;        ///< [n] k_i
  std::vector<Kind> kind;              ///< [n]
  std::vector<std::uint8_t> shape_ok;  ///< [n]
  /// [n] unbroken bonds do not span every direction (header comment): no water force on
  /// any bond of the point, in either direction of the pair.
  std::vector<std::uint8_t> hanging;
  bool any_hanging = false;
  /// [n] or empty: points of a fragment cut off from every support (set_detached_points),
  /// treated as hanging whatever their bonds.
  std::vector<std::uint8_t> detached;
  DegeneratePoints degenerate;

  // Per-call scratch (allocated once; makes concurrent calls on one object unsafe).
  mutable std::vector<double> fm;            ///< [n*dim*dim] F
  mutable std::vector<double> pm;            ///< [n*dim*dim] P
  mutable std::vector<double> wt;            ///< [n*dim*dim] water factor W
  mutable std::vector<double> am;            ///< [n*dim^4] dP/dF
  mutable std::vector<double> awm;           ///< [n*dim^4] (S p) dW/dF
  mutable std::vector<std::uint8_t> has_aw;  ///< [n]
  /// [n*dim^4] d(J F^-T)/dF per unit load, at neo-Hookean points with a fracture-flagged
  /// bond (WaterLoad::fracture_bond): their bonds carry different loads (S p or S_f p_f),
  /// so the water-factor tangent is summed per bond instead of sp * awm.
  mutable std::vector<double> awu;
  mutable std::vector<std::uint8_t> has_awu;  ///< [n]
  mutable std::vector<double> theta;          ///< [n]
  mutable std::vector<double> zord;           ///< [n*dim] sum_j rho omega V_j |xi| n_ij
  mutable std::vector<double> bn;             ///< [nb*dim] Y/|Y| (ordinary points)
  mutable std::vector<double> by;             ///< [nb] |Y|
  mutable std::vector<double> be;             ///< [nb] e
  mutable std::vector<double> sp;             ///< [n] S p
  mutable std::vector<double> dsp;            ///< [n] d(S p)/d eps_v (undrained coupling)
  /// paper_water_force: the negated fracture loads and slopes (fsp, fdq point here).
  mutable std::vector<double> fsp_neg, fdq_neg;
  /// force_fused's per-point matrices: C = P K^-1 + s (1 - F) - (S p) W K^-1 (an intact
  /// bond's total state per unit omega is C xi + s eta) and B = -(S p) W K^-1 (a broken one).
  mutable std::vector<double> cmat, bmat;
  /// F(u) handed in with the water load (WaterLoad::deformation_gradient), or null: pass 1
  /// copies it (gradient()) instead of compute_f. Set by every set_water().
  mutable const double* f_given = nullptr;
  /// force_fused's per-point W K^-1 (only with per-bond water loads, load_correction).
  mutable std::vector<double> gmat;
  /// force_fused_ordinary's per-point coefficients: t = rho omega (oa e + oc |xi|).
  mutable std::vector<double> oa, oc;
  mutable std::vector<double> wpoint;           ///< [n] energy density
  mutable bool has_dsp = false;                 ///< the last water load carried a slope
  mutable const std::uint8_t* fbond = nullptr;  ///< WaterLoad::fracture_bond (null: none)
  mutable const double* fsp = nullptr;          ///< WaterLoad::fracture_saturation_pressure
  mutable const double* fdq = nullptr;     ///< WaterLoad::d_fracture_saturation_pressure_d_aperture
  mutable const double* fagrad = nullptr;  ///< WaterLoad::fracture_aperture_gradient
  bool any_ordinary = false;

  // Tangent pattern (built lazily, once).
  mutable bool have_pattern = false;
  mutable linalg::CsrMatrix pattern;
  mutable std::vector<Index> adj_off, adj;
  mutable Index max_adj = 0;
  mutable std::vector<std::vector<Index>> slot;
  mutable std::vector<std::vector<double>> rowbuf;

  // Tangent cache. Where every point is small-strain correspondence or a degenerate
  // point's springs and the water load carries no slope (no undrained or fracture
  // predictor tangent), K depends on the bond state alone: tangent() then re-assembles
  // only the rows whose point or a neighbour changed state since the last assembly (a
  // few hundred rows when a crack tip advances) and copies the rest from the cache. A row
  // is assembled by the same code in the same order either way, so the result equals a
  // full assembly bitwise (restarted runs, which start from a full one, stay bitwise).
  mutable std::vector<double> kcache;  ///< [nnz] K of the current bond state
  mutable bool kcache_valid = false;
  mutable std::vector<std::uint8_t> kdirty;  ///< [n] state changed since kcache
  mutable std::vector<Index> krows;          ///< scratch: the rows to re-assemble
  mutable Index krows_last = 0;              ///< points assembled by the last tangent()
  bool linear_tangent = false;               ///< no ordinary or neo-Hookean point

  Impl(const discretization::Points& p, const discretization::Family& f,
       std::vector<MechanicsMaterial> materials, std::vector<std::int32_t> mop, MechanicsOptions o);

  template <int D>
  void update_point(Index i);
  void update_all();
  void set_water(const WaterLoad& water) const;
  template <int D>
  void compute_f(Index i, const double* u, double* f) const;
  template <int D>
  void gradient(Index i, const double* u, double* f) const;
  template <int D>
  void evaluate(const double* u, bool tangent, bool all_f) const;
  template <int D>
  void bond_state(Index k, Index b, const double* eta, double* teff, double* tw) const;
  template <int D>
  void force(const double* u, double* f) const;
  template <int D>
  void force_fused(const double* u, double* f) const;
  template <int D>
  void force_fused_ordinary(const double* u, double* f) const;
  template <int D>
  void pair_forces(const double* u, bool total, double* out) const;
  template <int D>
  void pair_forces_fused(const double* u, double* out) const;
  template <int D>
  void energy(const double* u, double* w) const;
  /// sum_i V_i wpoint_i, serially in point order: deterministic for any thread count.
  double energy_sum() const {
    double e = 0.0;
    for (Index i = 0; i < n; ++i) e += pts.volume[i] * wpoint[i];
    return e;
  }
  /// Rows of `rows` (all points when null) of K into k.val.
  template <int D>
  void tangent_rows(linalg::CsrMatrix& k, const std::vector<Index>* rows) const;
  template <int D>
  void tangent_row(Index i, linalg::CsrMatrix& k) const;
  /// K into k: from the cache where it is valid (see kcache), else in full.
  template <int D>
  void assemble_tangent(linalg::CsrMatrix& k) const;
  template <int D>
  void own_tangent(Index i, double fac, double* buf, const Index* slot_of) const;
  template <int D>
  void neighbor_tangent(Index j, Index r, double fac, double* buf, const Index* slot_of) const;
  template <int D>
  void coupling_tangent(Index i, double* buf, const Index* slot_of) const;
  template <int D>
  void fracture_tangent(Index i, double* buf, const Index* slot_of) const;
  /// The water-force direction of point k on bond b per unit load: T_w = q omega (this).
  template <int D>
  void water_direction(Index k, Index b, double* out) const {
    double a[D];
    water_kxi<D>(k, b, a);
    if (kind[k] == Kind::small || kind[k] == Kind::neo_hookean) {
      matvec<D>(wt.data() + k * D * D, a, out);
    } else {
      for (int c = 0; c < D; ++c) out[c] = a[c];
    }
    for (int c = 0; c < D; ++c) out[c] *= omega[b];
  }
  /// K_w^-1 xi of point k's water force on bond b: the point's water shape tensor, or on a
  /// broken bond with paper_water_force the ordinary kernel (dim / m0_k) xi of (49), (52).
  template <int D>
  void water_kxi(Index k, Index b, double* a) const {
    const double* x = xi.data() + b * D;
    if (opt.paper_water_force && broken[b]) {
      const double s = m0[k] > 0.0 ? D / m0[k] : 0.0;
      for (int c = 0; c < D; ++c) a[c] = s * x[c];
    } else {
      matvec<D>(kinv_w.data() + k * D * D, x, a);
    }
  }
  /// paper_water_force: hw_i = sum over the bonds that carry water of omega V_j water_kxi.
  void paper_water_sums();
  void build_pattern() const;

  /// The water force (bulk and fracture) acts on bond b = (k -> l) in both directions of
  /// the pair: false where k or l is hanging.
  bool water_on(Index k, Index b) const {
    return !any_hanging || !(hanging[k] || hanging[fam.neighbors[b]]);
  }

  /// The water load S p of point k's force state on bond b (bond_state's): 0 where the
  /// water is off, S_f p_f of the flagged end on a fracture-flagged bond, else S p of k.
  double bond_load(Index k, Index b) const {
    return !water_on(k, b)       ? 0.0
           : (fbond && fbond[b]) ? fsp[fbond[b] == 2 ? fam.neighbors[b] : k]
                                 : sp[k];
  }

  /// The fused residuals assume the water load S p of the point on each of its bonds;
  /// bond_load differs on fracture-flagged bonds and at hanging points. For the pair
  /// b = (i -> j), r = (j -> i), x = xi_b, the water part of T_i<b> - T_j<r> is
  ///   -omega_b q_i<b> G_i x - omega_r q_j<r> G_j x
  /// (G = W K^-1 at correspondence points, K_w^-1 at ordinary ones: bond_state's kernels),
  /// so the fused sum is short of what bond_state gives by V_j times this term with
  /// q<b> -> S p - q<b>; it adds that to acc (nothing where both loads are S p).
  template <int D>
  void load_correction(const double* g, Index i, Index b, double* acc) const {
    const Index j = fam.neighbors[b];
    const Index r = fam.reverse[b];
    const double di = sp[i] - bond_load(i, b), dj = sp[j] - bond_load(j, r);
    if (di == 0.0 && dj == 0.0) return;
    constexpr int D2 = D * D;
    const double* x = xi.data() + b * D;
    double gi[D], gj[D];
    matvec<D>(g + i * D2, x, gi);
    matvec<D>(g + j * D2, x, gj);
    const double ci = pts.volume[j] * omega[b] * di, cj = pts.volume[j] * omega[r] * dj;
    for (int c = 0; c < D; ++c) acc[c] += ci * gi[c] + cj * gj[c];
  }

  /// n = Y/|Y| (xi/|xi| at |Y| = 0), |Y| and e = |Y| - |xi| of bond b into bn, by, be.
  template <int D>
  void ordinary_kinematics(Index b, const double* ui, const double* uj) const {
    const double* x = xi.data() + b * D;
    double eta[D], yv[D];
    for (int c = 0; c < D; ++c) {
      eta[c] = uj[c] - ui[c];
      yv[c] = x[c] + eta[c];
    }
    const double y = std::sqrt(dot<D>(yv, yv));
    // e = |Y| - |xi| without cancellation.
    const double e = (2.0 * dot<D>(x, eta) + dot<D>(eta, eta)) / (y + len[b]);
    double* nv = bn.data() + b * D;
    const double inv = 1.0 / (y > 0.0 ? y : len[b]);  // one division per bond
    for (int c = 0; c < D; ++c) nv[c] = (y > 0.0 ? yv[c] : x[c]) * inv;
    by[b] = y;
    be[b] = e;
  }

  double ordinary_t(Index k, Index b, double e) const {
    const MaterialConstants& m = mats[mat_of[k]];
    const double rw = (1.0 - broken[b]) * omega[b];
    const double mvk = mv[k];
    if (rw == 0.0 || !(mvk > 0.0)) return 0.0;
    const double alpha = m.beta * m.mu / mvk;
    const double kp = dim * m.k_dim / mvk - alpha / dim;
    return rw * (alpha * e + kp * len[b] * theta[k] + m.p0 * dim * len[b] / mvk);
  }
};

Mechanics::Impl::Impl(const discretization::Points& p, const discretization::Family& f,
                      std::vector<MechanicsMaterial> materials, std::vector<std::int32_t> mop,
                      MechanicsOptions o)
    : pts(p), fam(f), mat_of(std::move(mop)), opt(o) {
  dim = pts.dim;
  if (!valid_dimension(dim)) {
    throw InputError("", "mechanics: dimension must be 2 or 3, got " + std::to_string(dim));
  }
  n = pts.size();
  if (fam.num_points() != n) throw InputError("", "mechanics: family and points differ in size");
  nb = fam.num_bonds();
  if (static_cast<Index>(fam.reverse.size()) != nb) {
    throw InputError("", "mechanics: family has no reverse-bond index");
  }
  if (static_cast<Index>(mat_of.size()) != n) {
    throw InputError("", "mechanics: material_of_point must have one entry per point");
  }
  if (materials.empty()) throw InputError("", "mechanics: no material");
  for (const auto id : mat_of) {
    if (id < 0 || id >= static_cast<std::int32_t>(materials.size())) {
      throw InputError("", "mechanics: material index " + std::to_string(id) + " out of range");
    }
  }
  if (!(opt.horizon > 0.0)) throw InputError("", "mechanics: horizon must be positive");
  nt = std::max(1, opt.threads);
  fam_opt = discretization::resolved_options(pts, opt.family);
  const double delta = opt.horizon;
  horizon_volume = dim == 2 ? std::numbers::pi * delta * delta
                            : 4.0 / 3.0 * std::numbers::pi * delta * delta * delta;

  for (const MechanicsMaterial& mm : materials) {
    MaterialConstants c;
    const material::ElasticModuli* mod = nullptr;
    if (const auto* ce = std::get_if<material::CorrespondenceElastic>(&mm.model)) {
      if (opt.paper_water_force && ce->strain != material::StrainMeasure::small) {
        throw InputError("",
                         "mechanics: the paper's water force (physics.water_force: paper) "
                         "is written for small strain; it does not support strain: "
                         "neo_hookean");
      }
      c.ordinary = false;
      c.strain = ce->strain;
      c.influence = ce->influence;
      c.gs = ce->stabilization;
      mod = &ce->moduli;
    } else {
      const auto& oe = std::get<material::OrdinaryElastic>(mm.model);
      c.ordinary = true;
      c.influence = oe.influence;
      mod = &oe.moduli;
      any_ordinary = true;
    }
    c.lambda = mod->lame_lambda();
    c.mu = mod->shear;
    c.k_dim = dim == 3 ? mod->bulk : mod->plane_strain_bulk();
    c.beta = dim == 3 ? 15.0 : 8.0;
    c.c = material::micromodulus(*mod, dim, delta);
    c.c_paper = 18.0 * mod->bulk / (std::numbers::pi * std::pow(delta, 4));
    double tr = 0.0;
    for (int a = 0; a < dim; ++a) {
      for (int b = 0; b < dim; ++b) {
        c.sigma0[a * dim + b] =
            0.5 * (mm.initial_stress[a * dim + b] + mm.initial_stress[b * dim + a]);
      }
      tr += mm.initial_stress[a * dim + a];
    }
    c.p0 = tr / dim;
    mats.push_back(c);
  }

  xi.resize(nb * dim);
  len.resize(nb);
  omega.resize(nb);
  omega0.assign(n, 0.0);
  m0.assign(n, 0.0);
  hw_raw.assign(n * dim, 0.0);
  const double* vol = pts.volume.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const MaterialConstants& m = mats[mat_of[i]];
    double w0 = 0.0, mm0 = 0.0;
    double hr[3] = {0.0, 0.0, 0.0};
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      double* x = xi.data() + b * dim;
      discretization::bond_vector(pts, fam_opt, i, j, x);
      double l2 = 0.0;
      for (int a = 0; a < dim; ++a) l2 += x[a] * x[a];
      len[b] = std::sqrt(l2);
      omega[b] = material::influence(m.influence, len[b], delta);
      w0 += omega[b] * vol[j];
      mm0 += omega[b] * l2 * vol[j];
      for (int a = 0; a < dim; ++a) hr[a] += omega[b] * vol[j] * x[a];
    }
    omega0[i] = w0;
    m0[i] = mm0;
    for (int a = 0; a < dim; ++a) hw_raw[i * dim + a] = hr[a];
  }
  omega_symmetric = true;  // one influence function for every point (one material, say)
  for (Index b = 0; b < nb && omega_symmetric; ++b)
    omega_symmetric = omega[b] == omega[fam.reverse[b]];

  const Index d2 = static_cast<Index>(dim) * dim;
  wk.assign(nb * dim, 0.0);
  kinv.assign(n * d2, 0.0);
  kinv_w.assign(n * d2, 0.0);
  h.assign(n * dim, 0.0);
  hw.assign(n * dim, 0.0);
  z.assign(n * dim, 0.0);
  zb.assign(n * dim, 0.0);
  wsum.assign(n, 0.0);
  mv.assign(n, 0.0);
  stab.assign(n, 0.0);
  spring_k.assign(n, 0.0);
  kind.assign(n, Kind::small);
  shape_ok.assign(n, 0);
  hanging.assign(n, 0);
  fm.assign(n * d2, 0.0);
  pm.assign(n * d2, 0.0);
  wt.assign(n * d2, 0.0);
  has_aw.assign(n, 0);
  theta.assign(n, 0.0);
  sp.assign(n, 0.0);
  dsp.assign(n, 0.0);
  wpoint.assign(n, 0.0);
  if (any_ordinary) {
    zord.assign(n * dim, 0.0);
    bn.assign(nb * dim, 0.0);
    by.assign(nb, 0.0);
    be.assign(nb, 0.0);
  }
  broken.assign(nb, 0);
  if (static_cast<Index>(fam.precut.size()) == nb) broken = fam.precut;
  update_all();
}

template <int D>
void Mechanics::Impl::update_point(Index i) {
  const MaterialConstants& m = mats[mat_of[i]];
  const double* vol = pts.volume.data();
  using Mat = Eigen::Matrix<double, D, D>;
  Mat k = Mat::Zero();
  double zz[D] = {};
  double ws = 0.0, mvv = 0.0;
  int unbroken = 0;
  double zbb[D] = {};
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    if (broken[b]) {
      const double wv = omega[b] * vol[fam.neighbors[b]];
      for (int a = 0; a < D; ++a) zbb[a] += wv * xi[b * D + a];
      continue;
    }
    const Index j = fam.neighbors[b];
    const double* x = xi.data() + b * D;
    const double wv = omega[b] * vol[j];
    for (int a = 0; a < D; ++a)
      for (int c = 0; c < D; ++c) k(a, c) += wv * x[a] * x[c];
    for (int a = 0; a < D; ++a) zz[a] += wv * x[a];
    ws += wv;
    mvv += wv * len[b] * len[b];
    ++unbroken;
  }
  bool ok = unbroken >= D;
  bool spans = ok;
  if (ok) {
    Eigen::SelfAdjointEigenSolver<Mat> es;
    es.computeDirect(k, Eigen::EigenvaluesOnly);
    const double lmax = es.eigenvalues()(D - 1);
    const double lmin = es.eigenvalues()(0);
    ok = lmax > 0.0 && std::isfinite(lmax) && lmin >= opt.shape_rcond_min * lmax;
    spans = lmax > 0.0 && std::isfinite(lmax) && lmin > kHangingRcond * lmax;
  }
  shape_ok[i] = ok ? 1 : 0;
  hanging[i] = spans && (detached.empty() || !detached[i]) ? 0 : 1;
  double* ki = kinv.data() + i * D * D;
  double* kw = kinv_w.data() + i * D * D;
  if (ok) {
    const Mat inv = k.inverse();
    for (int a = 0; a < D; ++a)
      for (int c = 0; c < D; ++c) ki[a * D + c] = 0.5 * (inv(a, c) + inv(c, a));
    std::copy(ki, ki + D * D, kw);
  } else {
    std::fill(ki, ki + D * D, 0.0);
    std::fill(kw, kw + D * D, 0.0);
    if (m0[i] > 0.0) {
      for (int a = 0; a < D; ++a) kw[a * D + a] = D / m0[i];
    }
  }
  double hh[D] = {};
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    double* g = wk.data() + b * D;
    if (broken[b] || !ok) {
      for (int a = 0; a < D; ++a) g[a] = 0.0;
      continue;
    }
    matvec<D>(ki, xi.data() + b * D, g);
    const double vj = vol[fam.neighbors[b]];
    for (int a = 0; a < D; ++a) {
      g[a] *= omega[b];
      hh[a] += vj * g[a];
    }
  }
  for (int a = 0; a < D; ++a) {
    h[i * D + a] = hh[a];
    z[i * D + a] = zz[a];
    zb[i * D + a] = zbb[a];
  }
  matvec<D>(kw, hw_raw.data() + i * D, hw.data() + i * D);
  wsum[i] = ws;
  mv[i] = mvv;
  const double wbar0 = omega0[i] / horizon_volume;
  if (opt.stabilization == material::StabilizationForm::paper) {
    stab[i] = omega0[i] > 0.0 ? m.gs * m.c_paper / omega0[i] : 0.0;  // (7) as printed
  } else {
    stab[i] = wbar0 > 0.0 ? m.gs * (m.c / opt.horizon) / wbar0 : 0.0;
  }
  spring_k[i] = wbar0 > 0.0 ? 0.5 * m.c / wbar0 : 0.0;
  if (m.ordinary) {
    kind[i] = Kind::ordinary;
  } else if (!ok) {
    kind[i] = Kind::spring;
  } else {
    kind[i] = m.strain == material::StrainMeasure::neo_hookean ? Kind::neo_hookean : Kind::small;
  }
}

void Mechanics::Impl::update_all() {
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    if (dim == 2) {
      update_point<2>(i);
    } else {
      update_point<3>(i);
    }
  }
  degenerate.points.clear();
  any_hanging = false;
  linear_tangent = true;
  all_correspondence = true;
  all_ordinary = true;
  for (Index i = 0; i < n; ++i) {
    all_ordinary = all_ordinary && kind[i] == Kind::ordinary;
    if (!shape_ok[i]) degenerate.points.push_back(i);
    any_hanging = any_hanging || hanging[i];
    linear_tangent = linear_tangent && (kind[i] == Kind::small || kind[i] == Kind::spring);
    all_correspondence =
        all_correspondence && (kind[i] == Kind::small || kind[i] == Kind::neo_hookean);
  }
  if (opt.paper_water_force) {
    paper_water_sums();
    return;
  }
  // hw without the bonds that carry no water force (0 at a hanging point); the points
  // with no hanging neighbour keep update_point's value bitwise.
  if (!any_hanging) return;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double* hwi = hw.data() + i * dim;
    if (hanging[i]) {
      std::fill(hwi, hwi + dim, 0.0);
      continue;
    }
    bool cut = false;
    for (Index b = fam.begin(i); b < fam.end(i) && !cut; ++b) cut = hanging[fam.neighbors[b]];
    if (!cut) continue;
    double raw[3] = {0.0, 0.0, 0.0};
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (hanging[fam.neighbors[b]]) continue;
      const double wv = omega[b] * pts.volume[fam.neighbors[b]];
      for (int a = 0; a < dim; ++a) raw[a] += wv * xi[b * dim + a];
    }
    const double* kw = kinv_w.data() + i * dim * dim;
    for (int a = 0; a < dim; ++a) {
      double v = 0.0;
      for (int c = 0; c < dim; ++c) v += kw[a * dim + c] * raw[c];
      hwi[a] = v;
    }
  }
}

void Mechanics::Impl::set_water(const WaterLoad& water) const {
  f_given = nullptr;
  if (!water.deformation_gradient.empty()) {
    if (static_cast<Index>(water.deformation_gradient.size()) != n * dim * dim) {
      throw InputError(
          "", "mechanics: the given deformation gradient must have dim^2 values per point");
    }
    f_given = water.deformation_gradient.data();
  }
  const auto& slope = water.d_saturation_pressure_d_volumetric_strain;
  has_dsp = !slope.empty();
  if (has_dsp) {
    if (static_cast<Index>(slope.size()) != n) {
      throw InputError("", "mechanics: water load slope must have one value per point");
    }
    std::copy(slope.begin(), slope.end(), dsp.begin());
  }
  fbond = nullptr;
  fsp = nullptr;
  fdq = nullptr;
  fagrad = nullptr;
  if (!water.d_fracture_saturation_pressure_d_aperture.empty()) {
    if (water.fracture_bond.empty() ||
        static_cast<Index>(water.d_fracture_saturation_pressure_d_aperture.size()) != n ||
        static_cast<Index>(water.fracture_aperture_gradient.size()) != nb * dim) {
      throw InputError("",
                       "mechanics: the fracture load slope needs the fracture bonds, one "
                       "value per point and one aperture gradient per bond");
    }
    fdq = water.d_fracture_saturation_pressure_d_aperture.data();
    fagrad = water.fracture_aperture_gradient.data();
  }
  if (!water.fracture_bond.empty()) {
    if (static_cast<Index>(water.fracture_bond.size()) != nb ||
        static_cast<Index>(water.fracture_saturation_pressure.size()) != n) {
      throw InputError("",
                       "mechanics: fracture water load needs one flag per bond and one "
                       "value per point");
    }
    fbond = water.fracture_bond.data();
    fsp = water.fracture_saturation_pressure.data();
  }
  if (opt.paper_water_force) {
    // The paper's signs (46), (49), (52): every water load enters negated.
    for (Index i = 0; has_dsp && i < n; ++i) dsp[i] = -dsp[i];
    if (fsp) {
      fsp_neg.resize(n);
      for (Index i = 0; i < n; ++i) fsp_neg[i] = -fsp[i];
      fsp = fsp_neg.data();
    }
    if (fdq) {
      fdq_neg.resize(n);
      for (Index i = 0; i < n; ++i) fdq_neg[i] = -fdq[i];
      fdq = fdq_neg.data();
    }
  }
  if (water.saturation_pressure.empty()) {
    std::fill(sp.begin(), sp.end(), 0.0);
    return;
  }
  if (static_cast<Index>(water.saturation_pressure.size()) != n) {
    throw InputError("", "mechanics: water load must have one value per point");
  }
  std::copy(water.saturation_pressure.begin(), water.saturation_pressure.end(), sp.begin());
  if (opt.paper_water_force)
    for (double& v : sp) v = -v;
}

void Mechanics::Impl::paper_water_sums() {
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double raw[3] = {0.0, 0.0, 0.0};
    if (!(any_hanging && hanging[i])) {
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (!water_on(i, b)) continue;
        const double wv = omega[b] * pts.volume[fam.neighbors[b]];
        double a[3];
        if (dim == 2) {
          water_kxi<2>(i, b, a);
        } else {
          water_kxi<3>(i, b, a);
        }
        for (int c = 0; c < dim; ++c) raw[c] += wv * a[c];
      }
    }
    std::copy(raw, raw + dim, hw.begin() + i * dim);
  }
}

template <int D>
void Mechanics::Impl::compute_f(Index i, const double* u, double* f) const {
  // Summed in a local array: f may alias u or the bond arrays as far as the compiler
  // knows, and would be stored and reloaded at every bond.
  double acc[D * D];
  for (int a = 0; a < D; ++a)
    for (int c = 0; c < D; ++c) acc[a * D + c] = a == c ? 1.0 : 0.0;
  if (shape_ok[i]) {
    const double* vol = pts.volume.data();
    const double* ui = u + i * D;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (broken[b]) continue;
      const Index j = fam.neighbors[b];
      const double* uj = u + j * D;
      const double* g = wk.data() + b * D;
      const double vj = vol[j];
      for (int a = 0; a < D; ++a) {
        const double eta = (uj[a] - ui[a]) * vj;
        for (int c = 0; c < D; ++c) acc[a * D + c] += eta * g[c];
      }
    }
  }
  std::copy_n(acc, D * D, f);
}

// F_i at u for pass 1: the caller's (f_given, computed by compute_f at this u) or summed.
template <int D>
void Mechanics::Impl::gradient(Index i, const double* u, double* f) const {
  if (f_given) {
    std::copy_n(f_given + i * D * D, D * D, f);
  } else {
    compute_f<D>(i, u, f);
  }
}

// Pass 1: per-point kinematics and stress (F, P, dP/dF, water factor; theta for LPS).
template <int D>
void Mechanics::Impl::evaluate(const double* u, bool tangent, bool all_f) const {
  constexpr int D2 = D * D;
  constexpr int D4 = D2 * D2;
  if (tangent && am.empty()) {
    am.assign(n * D4, 0.0);
    awm.assign(n * D4, 0.0);
  }
  if (tangent && fbond && awu.empty()) {
    awu.assign(n * D4, 0.0);
    has_awu.assign(n, 0);
  }
  std::atomic<Index> bad{-1};
  const double* vol = pts.volume.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const MaterialConstants& m = mats[mat_of[i]];
    double* f = fm.data() + i * D2;
    double* p = pm.data() + i * D2;
    double* w = wt.data() + i * D2;
    double* a = tangent ? am.data() + i * D4 : nullptr;
    double* aw = tangent ? awm.data() + i * D4 : nullptr;
    has_aw[i] = 0;
    if (!has_awu.empty()) has_awu[i] = 0;
    for (int x = 0; x < D2; ++x) w[x] = (x % (D + 1) == 0) ? 1.0 : 0.0;
    switch (kind[i]) {
      case Kind::small:
        gradient<D>(i, u, f);
        small_strain_law<D>(m, f, p, a, nullptr);
        break;
      case Kind::neo_hookean: {
        gradient<D>(i, u, f);
        const bool water = sp[i] != 0.0;
        if (!neo_hookean_law<D>(m, f, sp[i], p, a, nullptr, w, water ? aw : nullptr)) {
          store_min(bad, i);
          std::fill(p, p + D2, 0.0);
          if (a) std::fill(a, a + D4, 0.0);
        }
        has_aw[i] = (water && tangent) ? 1 : 0;
        if (tangent && fbond) {
          bool flagged = false;
          for (Index b = fam.begin(i); b < fam.end(i) && !flagged; ++b) flagged = fbond[b] != 0;
          if (flagged) {
            double pu[D2], wu[D2];
            if (neo_hookean_law<D>(m, f, 1.0, pu, nullptr, nullptr, wu, awu.data() + i * D4))
              has_awu[i] = 1;
          }
        }
        break;
      }
      case Kind::ordinary: {
        if (all_f) {
          gradient<D>(i, u, f);
        }
        const double* ui = u + i * D;
        double th = 0.0;
        double zo[D] = {};
        for (Index b = fam.begin(i); b < fam.end(i); ++b) {
          const Index j = fam.neighbors[b];
          ordinary_kinematics<D>(b, ui, u + j * D);
          const double* nv = bn.data() + b * D;
          const double e = be[b];
          if (broken[b]) continue;
          const double wv = omega[b] * vol[j];
          th += wv * len[b] * e;
          for (int c = 0; c < D; ++c) zo[c] += wv * len[b] * nv[c];
        }
        theta[i] = mv[i] > 0.0 ? D * th / mv[i] : 0.0;
        for (int c = 0; c < D; ++c) zord[i * D + c] = zo[c];
        if (all_f) {
          if (shape_ok[i]) {
            small_strain_law<D>(m, f, p, nullptr, nullptr);
          } else {
            std::fill(p, p + D2, 0.0);
          }
        }
        break;
      }
      case Kind::spring:
        gradient<D>(i, u, f);
        std::fill(p, p + D2, 0.0);
        break;
    }
  }
  if (bad.load() >= 0) {
    throw NumericalError("mechanics: det F <= 0 at point " + std::to_string(bad.load()) +
                         " (neo-Hookean)");
  }
}

// Force state of point k on its bond b (k -> l) at eta = u_l - u_k: effective part teff
// and the water part tw = S T_w (total T = teff - tw). Needs pass 1.
template <int D>
void Mechanics::Impl::bond_state(Index k, Index b, const double* eta, double* teff,
                                 double* tw) const {
  const double* x = xi.data() + b * D;
  const double rw = (1.0 - broken[b]) * omega[b];
  const double spk = bond_load(k, b);
  switch (kind[k]) {
    case Kind::small:
    case Kind::neo_hookean: {
      double a[D], pa[D], fx[D];
      matvec<D>(kinv.data() + k * D * D, x, a);
      if (rw != 0.0) {
        matvec<D>(pm.data() + k * D * D, a, pa);
        matvec<D>(fm.data() + k * D * D, x, fx);
        const double s = stab[k];
        for (int c = 0; c < D; ++c) teff[c] = rw * (pa[c] + s * (x[c] + eta[c] - fx[c]));
      } else {
        for (int c = 0; c < D; ++c) teff[c] = 0.0;
      }
      if (spk != 0.0) {
        double wa[D];
        if (opt.paper_water_force && broken[b]) water_kxi<D>(k, b, a);
        matvec<D>(wt.data() + k * D * D, a, wa);
        for (int c = 0; c < D; ++c) tw[c] = omega[b] * spk * wa[c];
      } else {
        for (int c = 0; c < D; ++c) tw[c] = 0.0;
      }
      return;
    }
    case Kind::ordinary: {
      if (rw != 0.0) {
        double yv[D];
        for (int c = 0; c < D; ++c) yv[c] = x[c] + eta[c];
        const double y = std::sqrt(dot<D>(yv, yv));
        const double e = (2.0 * dot<D>(x, eta) + dot<D>(eta, eta)) / (y + len[b]);
        const double t = ordinary_t(k, b, e);
        for (int c = 0; c < D; ++c) teff[c] = t * (y > 0.0 ? yv[c] / y : x[c] / len[b]);
      } else {
        for (int c = 0; c < D; ++c) teff[c] = 0.0;
      }
      break;
    }
    case Kind::spring: {
      const double l = len[b];
      const double coef = rw * spring_k[k] * dot<D>(x, eta) / (l * l * l);
      for (int c = 0; c < D; ++c) teff[c] = coef * x[c];
      break;
    }
  }
  if (spk != 0.0) {
    double a[D];
    water_kxi<D>(k, b, a);
    for (int c = 0; c < D; ++c) tw[c] = omega[b] * spk * a[c];
  } else {
    for (int c = 0; c < D; ++c) tw[c] = 0.0;
  }
}

// Pass 2: f_int,i = -V_i sum_j V_j (T_i<ij> - T_j<ji>).
template <int D>
void Mechanics::Impl::force(const double* u, double* f) const {
  // The fused path covers the common case: correspondence points everywhere (or ordinary
  // points everywhere) and the consistent water force; bonds whose water load is not their
  // point's S p (fracture-flagged bonds, bonds at hanging points) add a correction.
  if (opt.fused_residual && !opt.paper_water_force) {
    if (all_correspondence) {
      force_fused<D>(u, f);
      return;
    }
    if (all_ordinary) {
      force_fused_ordinary<D>(u, f);
      return;
    }
  }
  const double* vol = pts.volume.data();
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double acc[D] = {};
    const double* ui = u + i * D;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      const Index r = fam.reverse[b];
      const double* uj = u + j * D;
      double eta[D], meta[D], te[D], tw[D], re[D], rw[D];
      for (int c = 0; c < D; ++c) {
        eta[c] = uj[c] - ui[c];
        meta[c] = -eta[c];
      }
      bond_state<D>(i, b, eta, te, tw);
      bond_state<D>(j, r, meta, re, rw);
      const double vj = vol[j];
      for (int c = 0; c < D; ++c) acc[c] += vj * ((te[c] - tw[c]) - (re[c] - rw[c]));
    }
    for (int c = 0; c < D; ++c) f[i * D + c] = -vol[i] * acc[c];
  }
}

// The residual of force() with the pair's two force states folded into per-point matrices
// (cmat, bmat): for the pair b = (i -> j), r = (j -> i), x = xi_b = -xi_r, eta = u_j - u_i,
//   T_i<b> - T_j<r> = omega_b M_i x + omega_r M_j x + rho (omega_b s_i + omega_r s_j) eta,
// M = C on intact bonds (rho = 1) and B on broken ones, so that
//   f_int,i = -V_i [C_i z_i + B_i zb_i + sum_b V_j (omega_r M_j x + rho (omega_b s_i +
//             omega_r s_j) eta)]
// (z, zb: the intact and broken sums of omega V_j xi). One D x D mat-vec per bond instead
// of six; the same numbers as bond_state's to round-off (a different summation order).
template <int D>
void Mechanics::Impl::force_fused(const double* u, double* f) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  cmat.resize(static_cast<std::size_t>(n) * D2);
  bmat.resize(static_cast<std::size_t>(n) * D2);
  const bool per_bond_load = fbond || any_hanging;
  if (per_bond_load) gmat.resize(static_cast<std::size_t>(n) * D2);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index k = 0; k < n; ++k) {
    const double* ki = kinv.data() + k * D2;
    const double* pk = pm.data() + k * D2;
    const double* fk = fm.data() + k * D2;
    const double* wk3 = wt.data() + k * D2;
    const double s = stab[k], q = sp[k];
    double* c = cmat.data() + k * D2;
    double* bq = bmat.data() + k * D2;
    for (int a = 0; a < D; ++a)
      for (int e = 0; e < D; ++e) {
        double pa = 0.0, wa = 0.0;
        for (int g = 0; g < D; ++g) {
          pa += pk[a * D + g] * ki[g * D + e];
          wa += wk3[a * D + g] * ki[g * D + e];
        }
        bq[a * D + e] = -q * wa;
        c[a * D + e] = pa + s * ((a == e ? 1.0 : 0.0) - fk[a * D + e]) - q * wa;
        if (per_bond_load) gmat[k * D2 + a * D + e] = wa;
      }
  }
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double acc[D];
    {
      double own[D];
      matvec<D>(cmat.data() + i * D2, z.data() + i * D, acc);
      matvec<D>(bmat.data() + i * D2, zb.data() + i * D, own);
      for (int c = 0; c < D; ++c) acc[c] += own[c];
    }
    const double* ui = u + i * D;
    const double si = stab[i];
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      const double vj = vol[j];
      const double wr = omega_symmetric ? omega[b] : omega[fam.reverse[b]];
      const double* x = xi.data() + b * D;
      double mx[D];
      if (broken[b]) {
        matvec<D>(bmat.data() + j * D2, x, mx);
        for (int c = 0; c < D; ++c) acc[c] += vj * wr * mx[c];
      } else {
        matvec<D>(cmat.data() + j * D2, x, mx);
        const double* uj = u + j * D;
        const double se = omega[b] * si + wr * stab[j];
        for (int c = 0; c < D; ++c) acc[c] += vj * (wr * mx[c] + se * (uj[c] - ui[c]));
      }
      if (per_bond_load) load_correction<D>(gmat.data(), i, b, acc);
    }
    for (int c = 0; c < D; ++c) f[i * D + c] = -vol[i] * acc[c];
  }
}

// The ordinary (LPS) residual with the pair's two states folded (all points ordinary): for
// the pair b = (i -> j), r = (j -> i), Y_r = -Y_b, so with pass 1's n = Y/|Y| and e
//   Tbar_i<b> - Tbar_j<r> = rho (omega_b t'_i + omega_r t'_j) n_b,  t'_k = oa_k e + oc_k |xi|
// (ordinary_t: oa = alpha, oc = kappa' theta + p0 dim / m_v), and the water part (the
// isotropic-fallback kernel K_w^-1 of bond_state) gives
//   f_int,i = -V_i [sum_b V_j rho (omega_b t'_i + omega_r t'_j) n_b
//             - (S p)_i K_w,i^-1 hw_raw_i - sum_b V_j omega_r (S p)_j K_w,j^-1 xi_b].
template <int D>
void Mechanics::Impl::force_fused_ordinary(const double* u, double* f) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  oa.resize(n);
  oc.resize(n);
  const bool per_bond_load = fbond || any_hanging;
  bool wet = false;
  for (Index k = 0; k < n; ++k) {
    const MaterialConstants& m = mats[mat_of[k]];
    const double mvk = mv[k];
    wet = wet || sp[k] != 0.0;
    if (!(mvk > 0.0)) {
      oa[k] = oc[k] = 0.0;
      continue;
    }
    const double alpha = m.beta * m.mu / mvk;
    const double kp = dim * m.k_dim / mvk - alpha / dim;
    oa[k] = alpha;
    oc[k] = kp * theta[k] + m.p0 * dim / mvk;
  }
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    double acc[D] = {};
    const double ai = oa[i], ci = oc[i];
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      const double wr = omega_symmetric ? omega[b] : omega[fam.reverse[b]];
      const double vj = vol[j];
      if (!broken[b]) {
        const double e = be[b], l = len[b];
        const double t = omega[b] * (ai * e + ci * l) + wr * (oa[j] * e + oc[j] * l);
        const double* nv = bn.data() + b * D;
        for (int c = 0; c < D; ++c) acc[c] += vj * t * nv[c];
      }
      if (wet && sp[j] != 0.0) {
        double a[D];
        matvec<D>(kinv_w.data() + j * D2, xi.data() + b * D, a);
        const double w = vj * wr * sp[j];
        for (int c = 0; c < D; ++c) acc[c] -= w * a[c];
      }
      if (per_bond_load) load_correction<D>(kinv_w.data(), i, b, acc);
    }
    if (sp[i] != 0.0) {
      double a[D];
      matvec<D>(kinv_w.data() + i * D2, hw_raw.data() + i * D, a);
      for (int c = 0; c < D; ++c) acc[c] -= sp[i] * a[c];
    }
    for (int c = 0; c < D; ++c) f[i * D + c] = -vol[i] * acc[c];
  }
}

template <int D>
void Mechanics::Impl::pair_forces(const double* u, bool total, double* out) const {
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const double* ui = u + i * D;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      const Index r = fam.reverse[b];
      const double* uj = u + j * D;
      double eta[D], meta[D], te[D], tw[D], re[D], rw[D];
      for (int c = 0; c < D; ++c) {
        eta[c] = uj[c] - ui[c];
        meta[c] = -eta[c];
      }
      bond_state<D>(i, b, eta, te, tw);
      bond_state<D>(j, r, meta, re, rw);
      for (int c = 0; c < D; ++c) {
        out[b * D + c] = total ? (te[c] - tw[c]) - (re[c] - rw[c]) : te[c] - re[c];
      }
    }
  }
}

// pair_forces(u, false, out) with the pair's two effective states folded (all points
// correspondence points): for b = (i -> j), r = (j -> i), x = xi_b = -xi_r, eta = u_j - u_i,
//   Teff_i<b> - Teff_j<r> = rho [(omega_b C'_i + omega_r C'_j) x + (omega_b s_i + omega_r s_j)
//   eta],
// C'_k = P_k K_k^-1 + s_k (I - F_k) (force_fused's C without the water part). Two D x D
// mat-vecs per bond instead of six; the same numbers as bond_state's to round-off.
template <int D>
void Mechanics::Impl::pair_forces_fused(const double* u, double* out) const {
  constexpr int D2 = D * D;
  cmat.resize(static_cast<std::size_t>(n) * D2);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index k = 0; k < n; ++k) {
    const double* ki = kinv.data() + k * D2;
    const double* pk = pm.data() + k * D2;
    const double* fk = fm.data() + k * D2;
    const double s = stab[k];
    double* c = cmat.data() + k * D2;
    for (int a = 0; a < D; ++a)
      for (int e = 0; e < D; ++e) {
        double pa = 0.0;
        for (int g = 0; g < D; ++g) pa += pk[a * D + g] * ki[g * D + e];
        c[a * D + e] = pa + s * ((a == e ? 1.0 : 0.0) - fk[a * D + e]);
      }
  }
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const double* ui = u + i * D;
    const double* ci = cmat.data() + i * D2;
    const double si = stab[i];
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      double* o = out + b * D;
      if (broken[b]) {
        for (int c = 0; c < D; ++c) o[c] = 0.0;
        continue;
      }
      const Index j = fam.neighbors[b];
      const double wb = omega[b];
      const double wr = omega_symmetric ? wb : omega[fam.reverse[b]];
      const double* x = xi.data() + b * D;
      const double* uj = u + j * D;
      double mi[D], mj[D];
      matvec<D>(ci, x, mi);
      matvec<D>(cmat.data() + j * D2, x, mj);
      const double se = wb * si + wr * stab[j];
      for (int c = 0; c < D; ++c) o[c] = wb * mi[c] + wr * mj[c] + se * (uj[c] - ui[c]);
    }
  }
}

template <int D>
void Mechanics::Impl::energy(const double* u, double* w) const {
  const double* vol = pts.volume.data();
  std::atomic<Index> bad{-1};
#pragma omp parallel for num_threads(nt) schedule(static)
  for (Index i = 0; i < n; ++i) {
    const MaterialConstants& m = mats[mat_of[i]];
    const double* ui = u + i * D;
    double wi = 0.0;
    switch (kind[i]) {
      case Kind::small:
      case Kind::neo_hookean: {
        const double* f = fm.data() + i * D * D;
        double p[D * D];
        if (kind[i] == Kind::small) {
          small_strain_law<D>(m, f, p, nullptr, &wi);
        } else if (!neo_hookean_law<D>(m, f, 0.0, p, nullptr, &wi, nullptr, nullptr)) {
          store_min(bad, i);
        }
        double ws = 0.0;
        const double s = stab[i];
        for (Index b = fam.begin(i); b < fam.end(i); ++b) {
          if (broken[b]) continue;
          const Index j = fam.neighbors[b];
          const double* x = xi.data() + b * D;
          const double* uj = u + j * D;
          double fx[D];
          matvec<D>(f, x, fx);
          double r2 = 0.0;
          for (int c = 0; c < D; ++c) {
            const double rr = x[c] + uj[c] - ui[c] - fx[c];
            r2 += rr * rr;
          }
          ws += omega[b] * r2 * vol[j];
        }
        wi += 0.5 * s * ws;
        break;
      }
      case Kind::ordinary: {
        const double mvi = mv[i];
        if (!(mvi > 0.0)) break;
        const double th = theta[i];
        const double alpha = m.beta * m.mu / mvi;
        double sd = 0.0;
        for (Index b = fam.begin(i); b < fam.end(i); ++b) {
          if (broken[b]) continue;
          const double ed = be[b] - th * len[b] / D;
          sd += omega[b] * ed * ed * vol[fam.neighbors[b]];
        }
        wi = 0.5 * m.k_dim * th * th + 0.5 * alpha * sd + m.p0 * th;
        break;
      }
      case Kind::spring: {
        double ss = 0.0;
        for (Index b = fam.begin(i); b < fam.end(i); ++b) {
          if (broken[b]) continue;
          const Index j = fam.neighbors[b];
          const double* x = xi.data() + b * D;
          const double* uj = u + j * D;
          double s = 0.0;
          for (int c = 0; c < D; ++c) s += x[c] * (uj[c] - ui[c]);
          const double l = len[b];
          ss += omega[b] * s * s / (l * l * l) * vol[j];
        }
        wi = 0.5 * spring_k[i] * ss;
        break;
      }
    }
    w[i] = wi;
  }
  if (bad.load() >= 0) {
    throw NumericalError("mechanics: det F <= 0 at point " + std::to_string(bad.load()) +
                         " (neo-Hookean)");
  }
}

// Adds fac * sum_j V_j dT_i<ij>/du_b to block b of row i, for b in the closed family of i
// (the own-state part of row i; fac = -V_i). The stress part collapses over j:
// sum_j V_j rho omega A:(K^-1 xi_ij, G_b) = A:(h_i, G_b), and the water part to
// (S p) W':(hw_i, G_b).
template <int D>
void Mechanics::Impl::own_tangent(Index i, double fac, double* buf, const Index* slot_of) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  auto blk = [&](Index p) { return buf + slot_of[p] * D2; };
  switch (kind[i]) {
    case Kind::small:
    case Kind::neo_hookean: {
      const double* a = am.data() + i * D2 * D2;
      const double* hi = h.data() + i * D;
      double bt[D * D * D];  // bt[(x*D + q)*D + s] = fac sum_p A_xpqs h_p - Aw_xpqs hw_p
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q)
          for (int s = 0; s < D; ++s) {
            double v = 0.0;
            for (int p = 0; p < D; ++p) v += a[((x * D + p) * D + q) * D + s] * hi[p];
            bt[(x * D + q) * D + s] = fac * v;
          }
      if (!has_awu.empty() && has_awu[i]) {
        // Per-bond loads: (sum_b q_b omega_b V_j K^-1 xi_b) in place of S p hw_i.
        double raw[D] = {}, hq[D];
        for (Index b = fam.begin(i); b < fam.end(i); ++b) {
          const double q = bond_load(i, b);
          if (q == 0.0) continue;
          const double c = q * omega[b] * vol[fam.neighbors[b]];
          const double* x = xi.data() + b * D;
          for (int p = 0; p < D; ++p) raw[p] += c * x[p];
        }
        matvec<D>(kinv_w.data() + i * D2, raw, hq);
        const double* aw = awu.data() + i * D2 * D2;
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q)
            for (int s = 0; s < D; ++s) {
              double v = 0.0;
              for (int p = 0; p < D; ++p) v += aw[((x * D + p) * D + q) * D + s] * hq[p];
              bt[(x * D + q) * D + s] -= fac * v;
            }
      } else if (has_aw[i]) {
        const double* aw = awm.data() + i * D2 * D2;
        const double* hwi = hw.data() + i * D;
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q)
            for (int s = 0; s < D; ++s) {
              double v = 0.0;
              for (int p = 0; p < D; ++p) v += aw[((x * D + p) * D + q) * D + s] * hwi[p];
              bt[(x * D + q) * D + s] -= fac * v;
            }
      }
      const double s = fac * stab[i];
      const double* zi = z.data() + i * D;
      auto add = [&](double* kb, const double* g, double diag) {
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q) {
            const double* row = bt + (x * D + q) * D;
            kb[x * D + q] += dot<D>(row, g);
          }
        for (int x = 0; x < D; ++x) kb[x * D + x] += diag;
      };
      double g[D];
      for (int c = 0; c < D; ++c) g[c] = -hi[c];
      add(blk(i), g, s * (-wsum[i] - dot<D>(g, zi)));
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        const double vj = vol[j];
        const double* w = wk.data() + b * D;
        for (int c = 0; c < D; ++c) g[c] = vj * w[c];
        add(blk(j), g, s * (vj * omega[b] - dot<D>(g, zi)));
      }
      return;
    }
    case Kind::ordinary: {
      const double mvi = mv[i];
      if (!(mvi > 0.0)) return;
      const MaterialConstants& m = mats[mat_of[i]];
      const double alpha = m.beta * m.mu / mvi;
      const double kp = D * m.k_dim / mvi - alpha / D;
      const double* zo = zord.data() + i * D;
      double* ki = blk(i);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        const double vj = vol[j];
        const double* nv = bn.data() + b * D;
        const double t = ordinary_t(i, b, be[b]);
        const double rw = omega[b];
        const double c1 = fac * vj * rw * alpha;
        const double c2 = by[b] > 0.0 ? fac * vj * t / by[b] : 0.0;
        const double qc = fac * kp * D / mvi * rw * len[b] * vj;
        double* kj = blk(j);
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q) {
            const double nn = nv[x] * nv[q];
            const double sv = c1 * nn + c2 * ((x == q ? 1.0 : 0.0) - nn);
            kj[x * D + q] += sv + qc * zo[x] * nv[q];
            ki[x * D + q] -= sv;
          }
      }
      const double qs = -fac * kp * D / mvi;
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q) ki[x * D + q] += qs * zo[x] * zo[q];
      return;
    }
    case Kind::spring: {
      double* ki = blk(i);
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (broken[b]) continue;
        const Index j = fam.neighbors[b];
        const double* x = xi.data() + b * D;
        const double l = len[b];
        const double c = fac * vol[j] * omega[b] * spring_k[i] / (l * l * l);
        double* kj = blk(j);
        for (int a = 0; a < D; ++a)
          for (int q = 0; q < D; ++q) {
            const double v = c * x[a] * x[q];
            kj[a * D + q] += v;
            ki[a * D + q] -= v;
          }
      }
      return;
    }
  }
}

// Adds fac * dT_j<r>/du_b (r = j -> i) to block b of row i for b in the closed family of
// j (the neighbour-state part of row i; fac = V_i V_j).
template <int D>
void Mechanics::Impl::neighbor_tangent(Index j, Index r, double fac, double* buf,
                                       const Index* slot_of) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  auto blk = [&](Index p) { return buf + slot_of[p] * D2; };
  const Index i = fam.neighbors[r];
  const double rw = (1.0 - broken[r]) * omega[r];
  const double* xr = xi.data() + r * D;
  switch (kind[j]) {
    case Kind::small:
    case Kind::neo_hookean: {
      const bool per_bond = !has_awu.empty() && has_awu[j];
      const double qr = per_bond ? bond_load(j, r) : 0.0;
      const bool water = per_bond ? qr != 0.0 : has_aw[j] && water_on(j, r);
      if (rw == 0.0 && !water) return;
      const double* a = am.data() + j * D2 * D2;
      double av[D];
      matvec<D>(kinv.data() + j * D2, xr, av);
      double bt[D * D * D];
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q)
          for (int s = 0; s < D; ++s) {
            double v = 0.0;
            for (int p = 0; p < D; ++p) v += a[((x * D + p) * D + q) * D + s] * av[p];
            bt[(x * D + q) * D + s] = fac * rw * v;
          }
      if (water) {
        const double* aw = (per_bond ? awu.data() : awm.data()) + j * D2 * D2;
        const double c = fac * omega[r] * (per_bond ? qr : 1.0);
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q)
            for (int s = 0; s < D; ++s) {
              double v = 0.0;
              for (int p = 0; p < D; ++p) v += aw[((x * D + p) * D + q) * D + s] * av[p];
              bt[(x * D + q) * D + s] -= c * v;
            }
      }
      const double s = fac * rw * stab[j];
      auto add = [&](double* kb, const double* g, double diag) {
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q) kb[x * D + q] += dot<D>(bt + (x * D + q) * D, g);
        for (int x = 0; x < D; ++x) kb[x * D + x] += diag;
      };
      double g[D];
      const double* hj = h.data() + j * D;
      for (int c = 0; c < D; ++c) g[c] = -hj[c];
      add(blk(j), g, s * (-1.0 - dot<D>(g, xr)));
      for (Index d = fam.begin(j); d < fam.end(j); ++d) {
        if (broken[d]) continue;
        const Index b = fam.neighbors[d];
        const double vb = vol[b];
        const double* w = wk.data() + d * D;
        for (int c = 0; c < D; ++c) g[c] = vb * w[c];
        add(blk(b), g, s * ((d == r ? 1.0 : 0.0) - dot<D>(g, xr)));
      }
      return;
    }
    case Kind::ordinary: {
      if (rw == 0.0) return;
      const double mvj = mv[j];
      if (!(mvj > 0.0)) return;
      const MaterialConstants& m = mats[mat_of[j]];
      const double alpha = m.beta * m.mu / mvj;
      const double kp = D * m.k_dim / mvj - alpha / D;
      const double* nr = bn.data() + r * D;
      const double t = ordinary_t(j, r, be[r]);
      const double c1 = fac * rw * alpha;
      const double c2 = by[r] > 0.0 ? fac * t / by[r] : 0.0;
      double* ki = blk(i);
      double* kj = blk(j);
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q) {
          const double nn = nr[x] * nr[q];
          const double sv = c1 * nn + c2 * ((x == q ? 1.0 : 0.0) - nn);
          ki[x * D + q] += sv;
          kj[x * D + q] -= sv;
        }
      // theta part: fac rw kappa' |xi| n_r (x) dtheta_j/du_b.
      double v[D];
      const double cv = fac * rw * kp * len[r] * D / mvj;
      for (int c = 0; c < D; ++c) v[c] = cv * nr[c];
      const double* zo = zord.data() + j * D;
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q) kj[x * D + q] -= v[x] * zo[q];
      for (Index d = fam.begin(j); d < fam.end(j); ++d) {
        if (broken[d]) continue;
        const Index b = fam.neighbors[d];
        const double* nd = bn.data() + d * D;
        const double qd = omega[d] * len[d] * vol[b];
        double* kb = blk(b);
        for (int x = 0; x < D; ++x)
          for (int q = 0; q < D; ++q) kb[x * D + q] += qd * v[x] * nd[q];
      }
      return;
    }
    case Kind::spring: {
      if (rw == 0.0) return;
      const double l = len[r];
      const double c = fac * rw * spring_k[j] / (l * l * l);
      double* ki = blk(i);
      double* kj = blk(j);
      for (int a = 0; a < D; ++a)
        for (int q = 0; q < D; ++q) {
          const double v = c * xr[a] * xr[q];
          ki[a * D + q] += v;
          kj[a * D + q] -= v;
        }
      return;
    }
  }
}

// Adds the undrained-coupling rows of point i (header comment): d f_int,i / d u_b through
// (S p)(eps_v(u)) at i and at each neighbour j. W is the water factor of pass 1 (identity
// except neo-Hookean); degenerate points have g = 0 (F = I), so they add nothing.
template <int D>
void Mechanics::Impl::coupling_tangent(Index i, double* buf, const Index* slot_of) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  auto blk = [&](Index p) { return buf + slot_of[p] * D2; };
  // Adds v (x) g_kb over the closed family of point k.
  auto spread = [&](Index k, const double* v) {
    const double* hk = h.data() + k * D;
    double* kk = blk(k);
    for (int x = 0; x < D; ++x)
      for (int q = 0; q < D; ++q) kk[x * D + q] -= v[x] * hk[q];
    for (Index d = fam.begin(k); d < fam.end(k); ++d) {
      if (broken[d]) continue;
      const double vb = vol[fam.neighbors[d]];
      const double* g = wk.data() + d * D;
      double* kb = blk(fam.neighbors[d]);
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q) kb[x * D + q] += v[x] * vb * g[q];
    }
  };
  const double vi = vol[i];
  if (shape_ok[i] && dsp[i] != 0.0 && !(any_hanging && hanging[i])) {
    double v[D];
    if (fbond) {
      // hw_i without the fracture bonds (their water force does not depend on eps_v);
      // hw_i already lacks the bonds to hanging neighbours.
      double hwe[D];
      for (int x = 0; x < D; ++x) hwe[x] = hw[i * D + x];
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        if (!fbond[b] || !water_on(i, b)) continue;
        const double wv = omega[b] * vol[fam.neighbors[b]];
        double a[D];
        water_kxi<D>(i, b, a);
        for (int x = 0; x < D; ++x) hwe[x] -= wv * a[x];
      }
      matvec<D>(wt.data() + i * D2, hwe, v);
    } else {
      matvec<D>(wt.data() + i * D2, hw.data() + i * D, v);
    }
    for (int x = 0; x < D; ++x) v[x] *= vi * dsp[i];
    spread(i, v);
  }
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    const Index j = fam.neighbors[b];
    if (!shape_ok[j] || dsp[j] == 0.0 || !water_on(i, b)) continue;
    const Index r = fam.reverse[b];
    if (fbond && fbond[r]) continue;
    double a[D], v[D];
    water_kxi<D>(j, r, a);
    matvec<D>(wt.data() + j * D2, a, v);
    const double c = -vi * vol[j] * omega[r] * dsp[j];
    for (int x = 0; x < D; ++x) v[x] *= c;
    spread(j, v);
  }
}

// Adds the undrained fracture-load rows of point i (WaterLoad::
// d_fracture_saturation_pressure_d_aperture): the fracture water part of
//   f_int,i = V_i sum_j V_j [Gf_b q_i tw_i<b> - Gf_r q_j tw_j<r>]   (tw: water_direction)
// with q_k = q_k(a_k(u)), d a_k / d u_l = c_d for the bonds d = (k -> l), -sum_d c_d at k,
// gains V_i (sum_b Gf_b V_j tw_i<b>) (x) dq_i and -V_i V_j tw_j<r> (x) dq_j per flagged bond.
template <int D>
void Mechanics::Impl::fracture_tangent(Index i, double* buf, const Index* slot_of) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  auto blk = [&](Index p) { return buf + slot_of[p] * D2; };
  // Adds dq_k/da_k v (x) d a_k / d u over the closed family of point k.
  auto spread = [&](Index k, const double* v) {
    const double dq = fdq[k];
    double own[D] = {};
    for (Index d = fam.begin(k); d < fam.end(k); ++d) {
      const double* c = fagrad + d * D;
      bool any = false;
      for (int q = 0; q < D; ++q) any = any || c[q] != 0.0;
      if (!any) continue;
      double* kb = blk(fam.neighbors[d]);
      for (int x = 0; x < D; ++x)
        for (int q = 0; q < D; ++q) kb[x * D + q] += dq * v[x] * c[q];
      for (int q = 0; q < D; ++q) own[q] += c[q];
    }
    double* kk = blk(k);
    for (int x = 0; x < D; ++x)
      for (int q = 0; q < D; ++q) kk[x * D + q] -= dq * v[x] * own[q];
  };
  const double vi = vol[i];
  double vown[D] = {};  // the terms that move with q_i
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    const Index j = fam.neighbors[b];
    const Index r = fam.reverse[b];
    if (!water_on(i, b)) continue;  // no water force either way on the pair
    if (fbond[b]) {
      // Own bond: + V_i V_j tw_i<b> q, q of i (flag 1) or of j (flag 2).
      const Index k = fbond[b] == 2 ? j : i;
      if (fdq[k] != 0.0) {
        double w[D];
        water_direction<D>(i, b, w);
        if (k == i) {
          for (int x = 0; x < D; ++x) vown[x] += vol[j] * w[x];
        } else {
          for (int x = 0; x < D; ++x) w[x] *= vi * vol[j];
          spread(j, w);
        }
      }
    }
    if (fbond[r]) {
      // Neighbour's bond r = (j -> i): - V_i V_j tw_j<r> q, q of j (flag 1) or of i (2).
      const Index k = fbond[r] == 2 ? i : j;
      if (fdq[k] != 0.0) {
        double w[D];
        water_direction<D>(j, r, w);
        if (k == i) {
          for (int x = 0; x < D; ++x) vown[x] -= vol[j] * w[x];
        } else {
          for (int x = 0; x < D; ++x) w[x] *= -vi * vol[j];
          spread(j, w);
        }
      }
    }
  }
  if (fdq[i] != 0.0) {
    for (int x = 0; x < D; ++x) vown[x] *= vi;
    spread(i, vown);
  }
}

void Mechanics::Impl::build_pattern() const {
  if (have_pattern) return;
  adj_off.assign(n + 1, 0);
  std::vector<std::vector<Index>> mark(nt, std::vector<Index>(n, -1));
  // Pass 1: count the points of {i} U H_i U (U_{j in H_i} H_j) (the 2-delta stencil).
#pragma omp parallel for num_threads(nt) schedule(dynamic, 64)
  for (Index i = 0; i < n; ++i) {
    Index* mk = mark[thread_id()].data();
    Index count = 0;
    auto visit = [&](Index p) {
      if (mk[p] != i) {
        mk[p] = i;
        ++count;
      }
    };
    visit(i);
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      visit(j);
      for (Index d = fam.begin(j); d < fam.end(j); ++d) visit(fam.neighbors[d]);
    }
    adj_off[i + 1] = count;
  }
  for (Index i = 0; i < n; ++i) adj_off[i + 1] += adj_off[i];
  adj.assign(adj_off[n], 0);
  for (auto& mk : mark) std::fill(mk.begin(), mk.end(), -1);
#pragma omp parallel for num_threads(nt) schedule(dynamic, 64)
  for (Index i = 0; i < n; ++i) {
    Index* mk = mark[thread_id()].data();
    Index pos = adj_off[i];
    auto visit = [&](Index p) {
      if (mk[p] != i) {
        mk[p] = i;
        adj[pos++] = p;
      }
    };
    visit(i);
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      visit(j);
      for (Index d = fam.begin(j); d < fam.end(j); ++d) visit(fam.neighbors[d]);
    }
    std::sort(adj.begin() + adj_off[i], adj.begin() + adj_off[i + 1]);
  }
  max_adj = 0;
  for (Index i = 0; i < n; ++i) max_adj = std::max(max_adj, adj_off[i + 1] - adj_off[i]);
  pattern = linalg::block_pattern(adj_off, adj, dim);
  // The row assembly writes blocks by position: row (i, x) holds, for the s-th point of
  // i's adjacency, the columns (adj[s], 0..dim-1) contiguously.
  for (Index i = 0; i < n; ++i) {
    for (int x = 0; x < dim; ++x) {
      const Index row = i * dim + x;
      if (pattern.row_ptr[row + 1] - pattern.row_ptr[row] != (adj_off[i + 1] - adj_off[i]) * dim ||
          pattern.col[pattern.row_ptr[row]] != adj[adj_off[i]] * dim) {
        throw NumericalError("mechanics: unexpected block pattern layout");
      }
    }
  }
  slot.assign(nt, std::vector<Index>(n, -1));
  rowbuf.assign(nt, std::vector<double>(max_adj * dim * dim, 0.0));
  have_pattern = true;
}

template <int D>
void Mechanics::Impl::tangent_row(Index i, linalg::CsrMatrix& k) const {
  constexpr int D2 = D * D;
  const double* vol = pts.volume.data();
  const int t = thread_id();
  Index* slot_of = slot[t].data();
  double* buf = rowbuf[t].data();
  const Index a0 = adj_off[i];
  const Index na = adj_off[i + 1] - a0;
  for (Index s = 0; s < na; ++s) slot_of[adj[a0 + s]] = s;
  std::fill(buf, buf + na * D2, 0.0);
  const double vi = vol[i];
  own_tangent<D>(i, -vi, buf, slot_of);
  for (Index b = fam.begin(i); b < fam.end(i); ++b) {
    const Index j = fam.neighbors[b];
    neighbor_tangent<D>(j, fam.reverse[b], vi * vol[j], buf, slot_of);
  }
  if (has_dsp) coupling_tangent<D>(i, buf, slot_of);
  if (fdq) fracture_tangent<D>(i, buf, slot_of);
  for (int x = 0; x < D; ++x) {
    double* out = k.val.data() + k.row_ptr[i * D + x];
    for (Index s = 0; s < na; ++s)
      for (int q = 0; q < D; ++q) out[s * D + q] = buf[s * D2 + x * D + q];
  }
}

template <int D>
void Mechanics::Impl::tangent_rows(linalg::CsrMatrix& k, const std::vector<Index>* rows) const {
  const Index count = rows ? static_cast<Index>(rows->size()) : n;
#pragma omp parallel for num_threads(nt) schedule(dynamic, 16)
  for (Index r = 0; r < count; ++r) tangent_row<D>(rows ? (*rows)[r] : r, k);
}

template <int D>
void Mechanics::Impl::assemble_tangent(linalg::CsrMatrix& k) const {
  const bool cacheable = linear_tangent && !has_dsp && !fdq;
  if (!cacheable) {
    kcache_valid = false;
    kcache.clear();
    kcache.shrink_to_fit();
    tangent_rows<D>(k, nullptr);
    krows_last = n;
    return;
  }
  if (kcache_valid) {
    // Row i reads the states of i and of its family (own_tangent, neighbor_tangent).
    krows.clear();
    for (Index i = 0; i < n; ++i) {
      bool touched = kdirty[i] != 0;
      for (Index b = fam.begin(i); b < fam.end(i) && !touched; ++b)
        touched = kdirty[fam.neighbors[b]] != 0;
      if (touched) krows.push_back(i);
    }
    if (2 * static_cast<Index>(krows.size()) < n) {
      tangent_rows<D>(k, &krows);
      // k holds the new rows; the rest come from the cache, and the cache takes the new.
      std::size_t next = 0;
      for (Index i = 0; i < n; ++i) {
        const Index lo = k.row_ptr[i * D], hi = k.row_ptr[(i + 1) * D];
        double* kv = k.val.data();
        if (next < krows.size() && krows[next] == i) {
          std::copy(kv + lo, kv + hi, kcache.data() + lo);
          ++next;
        } else {
          std::copy(kcache.data() + lo, kcache.data() + hi, kv + lo);
        }
      }
      std::fill(kdirty.begin(), kdirty.end(), 0);
      krows_last = static_cast<Index>(krows.size());
      return;
    }
  }
  tangent_rows<D>(k, nullptr);
  kcache.assign(k.val.begin(), k.val.end());
  kcache_valid = true;
  kdirty.assign(n, 0);
  krows_last = n;
}

// ---------------------------------------------------------------------------------------

Mechanics::Mechanics(const discretization::Points& points, const discretization::Family& family,
                     std::vector<MechanicsMaterial> materials,
                     std::vector<std::int32_t> material_of_point, MechanicsOptions options)
    : impl_(std::make_unique<Impl>(points, family, std::move(materials),
                                   std::move(material_of_point), options)) {}

Mechanics::~Mechanics() = default;
Mechanics::Mechanics(Mechanics&&) noexcept = default;
Mechanics& Mechanics::operator=(Mechanics&&) noexcept = default;

int Mechanics::dim() const {
  return impl_->dim;
}
Index Mechanics::num_points() const {
  return impl_->n;
}
Index Mechanics::num_dofs() const {
  return impl_->n * impl_->dim;
}

const DegeneratePoints& Mechanics::update_bonds(std::span<const std::uint8_t> broken) {
  Impl& m = *impl_;
  if (static_cast<Index>(broken.size()) != m.nb) {
    throw InputError("", "mechanics: bond state must have one flag per bond");
  }
  if (m.kcache_valid) {
    for (Index i = 0; i < m.n; ++i)
      for (Index b = m.fam.begin(i); b < m.fam.end(i); ++b)
        if ((m.broken[b] != 0) != (broken[b] != 0)) m.kdirty[i] = 1;
  }
  for (Index b = 0; b < m.nb; ++b) m.broken[b] = broken[b] ? 1 : 0;
  m.update_all();
  return m.degenerate;
}

void Mechanics::set_detached_points(std::span<const std::uint8_t> detached) {
  Impl& m = *impl_;
  if (!detached.empty() && static_cast<Index>(detached.size()) != m.n)
    throw InputError("", "mechanics: detached points need one flag per point");
  const bool none = std::none_of(detached.begin(), detached.end(), [](auto f) { return f != 0; });
  if (none && m.detached.empty()) return;
  if (!none && static_cast<Index>(m.detached.size()) == m.n &&
      std::equal(detached.begin(), detached.end(), m.detached.begin(),
                 [](auto a, auto b) { return (a != 0) == (b != 0); }))
    return;
  if (none) {
    m.detached.clear();
  } else {
    m.detached.assign(m.n, 0);
    for (Index i = 0; i < m.n; ++i) m.detached[i] = detached[i] ? 1 : 0;
  }
  m.kcache_valid = false;
  m.update_all();
}

const DegeneratePoints& Mechanics::degenerate_points() const {
  return impl_->degenerate;
}

namespace {
void check_size(std::span<const double> s, Index n, const char* what) {
  if (static_cast<Index>(s.size()) != n) {
    throw InputError("", std::string("mechanics: ") + what + " has the wrong length");
  }
}
void check_size(std::span<double> s, Index n, const char* what) {
  if (static_cast<Index>(s.size()) != n) {
    throw InputError("", std::string("mechanics: ") + what + " has the wrong length");
  }
}
}  // namespace

void Mechanics::internal_force(std::span<const double> u, const WaterLoad& water,
                               std::span<double> f_int) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  check_size(f_int, num_dofs(), "f_int");
  m.set_water(water);
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), false, false);
    m.force<2>(u.data(), f_int.data());
  } else {
    m.evaluate<3>(u.data(), false, false);
    m.force<3>(u.data(), f_int.data());
  }
}

const linalg::CsrMatrix& Mechanics::tangent_pattern() const {
  impl_->build_pattern();
  return impl_->pattern;
}

void Mechanics::tangent(std::span<const double> u, const WaterLoad& water,
                        linalg::CsrMatrix& k) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  m.build_pattern();
  if (k.rows != m.pattern.rows || k.nnz() != m.pattern.nnz() ||
      static_cast<Index>(k.val.size()) != m.pattern.nnz()) {
    throw InputError("", "mechanics: tangent matrix does not have tangent_pattern()");
  }
  m.set_water(water);
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), true, false);
    m.assemble_tangent<2>(k);
  } else {
    m.evaluate<3>(u.data(), true, false);
    m.assemble_tangent<3>(k);
  }
}

Index Mechanics::tangent_points_assembled() const {
  return impl_->krows_last;
}

void Mechanics::bond_pair_forces(std::span<const double> u, std::span<double> out,
                                 double* stored_energy) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  check_size(out, m.nb * m.dim, "bond force output");
  m.set_water(WaterLoad{});
  const bool fused = m.opt.fused_residual && m.all_correspondence;
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), false, false);
    if (fused) {
      m.pair_forces_fused<2>(u.data(), out.data());
    } else {
      m.pair_forces<2>(u.data(), false, out.data());
    }
  } else {
    m.evaluate<3>(u.data(), false, false);
    if (fused) {
      m.pair_forces_fused<3>(u.data(), out.data());
    } else {
      m.pair_forces<3>(u.data(), false, out.data());
    }
  }
  if (stored_energy) {
    if (m.dim == 2) {
      m.energy<2>(u.data(), m.wpoint.data());
    } else {
      m.energy<3>(u.data(), m.wpoint.data());
    }
    *stored_energy = m.energy_sum();
  }
}

void Mechanics::bond_total_pair_forces(std::span<const double> u, const WaterLoad& water,
                                       std::span<double> out) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  check_size(out, m.nb * m.dim, "bond force output");
  m.set_water(water);
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), false, false);
    m.pair_forces<2>(u.data(), true, out.data());
  } else {
    m.evaluate<3>(u.data(), false, false);
    m.pair_forces<3>(u.data(), true, out.data());
  }
}

void Mechanics::energy_density(std::span<const double> u, std::span<double> w) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  check_size(w, m.n, "energy density output");
  m.set_water(WaterLoad{});
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), false, false);
    m.energy<2>(u.data(), w.data());
  } else {
    m.evaluate<3>(u.data(), false, false);
    m.energy<3>(u.data(), w.data());
  }
}

double Mechanics::stored_energy(std::span<const double> u) const {
  const Impl& m = *impl_;
  energy_density(u, m.wpoint);
  return m.energy_sum();
}

void Mechanics::deformation_gradient(std::span<const double> u, std::span<double> f) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  check_size(f, m.n * m.dim * m.dim, "deformation gradient output");
#pragma omp parallel for num_threads(m.nt) schedule(static)
  for (Index i = 0; i < m.n; ++i) {
    if (m.dim == 2) {
      m.compute_f<2>(i, u.data(), f.data() + i * 4);
    } else {
      m.compute_f<3>(i, u.data(), f.data() + i * 9);
    }
  }
}

void Mechanics::stress(std::span<const double> u, std::span<double> p) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  const Index d2 = static_cast<Index>(m.dim) * m.dim;
  check_size(p, m.n * d2, "stress output");
  m.set_water(WaterLoad{});
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), false, true);
  } else {
    m.evaluate<3>(u.data(), false, true);
  }
  std::copy(m.pm.begin(), m.pm.end(), p.begin());
}

void Mechanics::dilatation(std::span<const double> u, std::span<double> theta) const {
  const Impl& m = *impl_;
  check_size(u, num_dofs(), "u");
  check_size(theta, m.n, "dilatation output");
  m.set_water(WaterLoad{});
  if (m.dim == 2) {
    m.evaluate<2>(u.data(), false, false);
  } else {
    m.evaluate<3>(u.data(), false, false);
  }
  for (Index i = 0; i < m.n; ++i) {
    if (m.kind[i] == Kind::ordinary) {
      theta[i] = m.theta[i];
    } else if (m.kind[i] == Kind::spring) {
      theta[i] = 0.0;
    } else {
      double tr = 0.0;
      for (int a = 0; a < m.dim; ++a) tr += m.fm[i * m.dim * m.dim + a * (m.dim + 1)] - 1.0;
      theta[i] = tr;
    }
  }
}

}  // namespace ppm::physics
