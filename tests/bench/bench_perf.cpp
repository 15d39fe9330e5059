// Whole-run performance benchmark (issue 8), driven by run_benchmarks.sh; writes one JSON
// object to stdout. Sections (argv[1]):
//   machine  STREAM triad bandwidth (a = b + s c, 24 bytes per element counted, 1 and 2
//            threads) and a peak-flop kernel (independent FMA chains), both in this run.
//   residual dim n [models]  residual (internal force) evaluations of an n^dim box,
//            d = 1 mm, horizon 3.05 d, 1 and 2 threads, bonds/s, with the kernel's bytes and flops
//            per bond.
//   tangent dim n threads  tangent assembly, CHOLMOD analyze/factorize, solve times.
//   step n threads steps [linear] [predictor]  quasi-static 2D steps of a clamped,
//            stretched elastic box through Simulation: s/step. linear: solver.linear (auto =
//            CHOLMOD, factorization reused; pcg_bond for sizes a direct factor cannot hold);
//            predictor: solver.newton.predictor (the default quadratic makes every step after
//            the second converge at its predicted state on this linear ramp; none times the
//            solve path).
//   solver3d n threads  3D cracked correspondence block: CHOLMOD, Jacobi-CG, pcg_bond,
//            matrix-free CG (plain and bond-preconditioned): iterations and times.
//   precond dim n threads m r...  a cracked n^dim block at horizon m d (solver3d's in 3D
//            at m = 3), matrix-free CG preconditioned by the bond stiffness of the bonds no
//            longer than r d (r = m: the whole family): factor, apply and CG times and
//            iterations per r.
// Every timing repeats until 0.4 s or 3 repetitions and keeps the minimum.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <sys/resource.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "io/scene.hpp"
#include "linalg/linear_solver.hpp"
#include "linalg/preconditioned_cg.hpp"
#include "material/elastic.hpp"
#include "physics/bond_stiffness.hpp"
#include "physics/mechanics.hpp"
#include "simulation/model_builder.hpp"
#include "simulation/simulation.hpp"

namespace {

using ppm::Index;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Minimum wall time of f over repetitions (at least 3 or 0.4 s, at most `max_reps`).
double time_min(const std::function<void()>& f, int max_reps = 50) {
  double best = 1e300, total = 0.0;
  for (int r = 0; r < max_reps; ++r) {
    const auto t0 = Clock::now();
    f();
    const double t = seconds_since(t0);
    best = std::min(best, t);
    total += t;
    if (r >= 2 && total > 0.4) break;
  }
  return best;
}

// ------------------------------------------------------------------ machine roofs

double stream_triad(int threads) {
  const Index n = 20'000'000;  // 3 x 160 MB, far beyond the caches
  std::vector<double> a(n), b(n), c(n);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (Index i = 0; i < n; ++i) {
    a[i] = 0.0;
    b[i] = 1.0;
    c[i] = 2.0;
  }
  const double s = 3.0;
  const double t = time_min(
      [&] {
#pragma omp parallel for num_threads(threads) schedule(static)
        for (Index i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
      },
      10);
  if (a[n / 2] != 7.0) std::abort();
  return 24.0 * static_cast<double>(n) / t;
}

/// 2 flops per FMA, 32 independent chains per thread (enough to hide FMA latency once
/// the compiler vectorizes the inner loop over k).
double peak_flops(int threads) {
  const long iters = 20'000'000;
  constexpr int kChains = 32;
  double sink = 0.0;
  const double t = time_min(
      [&] {
        double tot = 0.0;
#pragma omp parallel num_threads(threads) reduction(+ : tot)
        {
          double acc[kChains];
          for (int k = 0; k < kChains; ++k) acc[k] = 1.0 + 1e-3 * k;
          const double m = 0.999999, a = 1e-7;
          for (long it = 0; it < iters; ++it)
#pragma omp simd
            for (int k = 0; k < kChains; ++k) acc[k] = acc[k] * m + a;
          for (int k = 0; k < kChains; ++k) tot += acc[k];
        }
        sink += tot;
      },
      5);
  if (!std::isfinite(sink)) std::abort();
  return 2.0 * kChains * static_cast<double>(iters) * threads / t;
}

// ------------------------------------------------------------------ lattices

struct Lattice {
  ppm::io::Scene scene;
  ppm::io::Model model;
};

std::string vec(int dim, double v) {
  std::string s = "[" + std::to_string(v);
  for (int c = 1; c < dim; ++c) s += ", " + std::to_string(v);
  return s + "]";
}

/// n^dim box, d = 1 mm, horizon_ratio m; extra YAML appended (sets, BCs, ...).
std::unique_ptr<Lattice> make_lattice(int dim, int n, double m, const std::string& model,
                                      const std::string& extra = "") {
  const double w = n * 1e-3;
  const std::string yaml = "ppm: 1\ndimension: " + std::to_string(dim) +
                           "\ngeometry:\n  domain: {box: {min: " + vec(dim, 0.0) +
                           ", max: " + vec(dim, w) +
                           "}}\n  spacing: 0.001\n  horizon_ratio: " + std::to_string(m) + "\n" +
                           extra + "materials:\n  rock:\n    model: " + model +
                           "\n    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\n" +
                           (model == "correspondence_elastic" ? "    stabilization: 1.0\n" : "") +
                           "    solid_density: 2000\n" + "time: {end: 1, step: 1}\n";
  auto l = std::make_unique<Lattice>();
  l->scene = ppm::io::parse_scene_text(yaml, "bench.yaml");
  l->model = ppm::simulation::build_model(l->scene);
  return l;
}

std::unique_ptr<ppm::physics::Mechanics> make_mechanics(const Lattice& l, int threads) {
  ppm::physics::MechanicsMaterial mat;
  mat.model = l.scene.materials[0].model;
  ppm::physics::MechanicsOptions mo;
  mo.horizon = l.model.horizon;
  mo.family.horizon_ratio = l.scene.geometry.horizon_ratio;
  mo.threads = threads;
  return std::make_unique<ppm::physics::Mechanics>(l.model.points, l.model.family, std::vector{mat},
                                                   l.model.points.region, mo);
}

std::vector<double> smooth_field(const Lattice& l) {
  const auto& pts = l.model.points;
  std::vector<double> u(pts.size() * pts.dim);
  for (Index i = 0; i < pts.size(); ++i)
    for (int c = 0; c < pts.dim; ++c)
      u[i * pts.dim + c] = 1e-6 * std::sin(300.0 * pts.coords(i)[c] + c);
  return u;
}

/// Operation counts per bond (one bond i -> j of f_int) of the fused residuals of
/// mechanics.cpp (force_fused, force_fused_ordinary; dry). Correspondence: pass 1 (F_i)
/// eta and the D x D update; pass 2 one D x D mat-vec C_j xi and the stabilized eta term.
/// Ordinary: pass 1 eta, Y, |Y| (sqrt counted 1), e (one division), n (one division),
/// theta and z sums; pass 2 the folded pair scalar t and t n. Bytes: the per-bond arrays
/// streamed from memory (neighbors twice, xi, wk or len/omega, broken twice, and for the
/// ordinary model n, |Y|, e written in pass 1 and n, e re-read in pass 2); the per-point
/// arrays (u, F, P, C, K^-1) are reused from cache across a point's ~100 bonds.
json kernel_counts(int dim, bool ordinary) {
  const int d = dim;
  double flops, bytes;
  if (!ordinary) {
    const double pass1 = 2 * d + 2 * d * d;
    const double pass2 = 2 * d * d + 4 * d + 3;
    flops = pass1 + pass2;
    bytes = (8 + 8 * d + 1) + (8 + 8 * d + 8 + 1);
  } else {
    const double pass1 = 2 * d + 2 * d + 1 + (4 * d + 3) + (d + 1) + 3 + 2 * d;
    const double pass2 = 8 + 2 * d;
    flops = pass1 + pass2;
    bytes = (8 + 8 * d + 8 + 8 + 1 + 8 * d + 16) + (8 + 8 + 1 + 8 + 8 + 8 * d);
  }
  return {{"flops_per_bond", flops}, {"bytes_per_bond", bytes}};
}

/// Residual evaluations at 1 and 2 threads for each model ("correspondence", "ordinary")
/// on one lattice (built once).
json residual(int dim, int n, const std::vector<std::string>& models) {
  const auto t0 = Clock::now();
  const auto l = make_lattice(dim, n, 3.05, "correspondence_elastic");
  const double build_s = seconds_since(t0);
  const auto u = smooth_field(*l);
  std::vector<double> f(u.size());
  const double bonds = static_cast<double>(l->model.family.num_bonds());
  json runs = json::array();
  for (const std::string& model : models) {
    for (int threads : {1, 2}) {
      ppm::physics::MechanicsMaterial mat;
      if (model == "ordinary") {
        ppm::material::OrdinaryElastic oe;
        oe.moduli =
            std::get<ppm::material::CorrespondenceElastic>(l->scene.materials[0].model).moduli;
        mat.model = oe;
      } else {
        mat.model = l->scene.materials[0].model;
      }
      ppm::physics::MechanicsOptions mo;
      mo.horizon = l->model.horizon;
      mo.family.horizon_ratio = l->scene.geometry.horizon_ratio;
      mo.threads = threads;
      ppm::physics::Mechanics mech(l->model.points, l->model.family, std::vector{mat},
                                   l->model.points.region, mo);
      const double t = time_min([&] { mech.internal_force(u, {}, f); }, 10);
      json r = {{"model", model}, {"threads", threads}, {"seconds", t}, {"bonds_per_s", bonds / t}};
      r.update(kernel_counts(dim, model == "ordinary"));
      runs.push_back(r);
    }
  }
  return {{"dim", dim},
          {"n", n},
          {"points", l->model.points.size()},
          {"bonds", bonds},
          {"bonds_per_point", bonds / static_cast<double>(l->model.points.size())},
          {"build_model_s", build_s},
          {"runs", runs}};
}

json tangent(int dim, int n, int threads) {
  const auto l = make_lattice(dim, n, 3.0, "correspondence_elastic");
  const auto mech = make_mechanics(*l, threads);
  const auto u = smooth_field(*l);
  auto t0 = Clock::now();
  ppm::linalg::CsrMatrix k = mech->tangent_pattern();
  const double pattern_s = seconds_since(t0);
  // A (zero) undrained slope makes every call a full assembly: without it a dry small-strain
  // tangent is copied from the operator's cache after the first call (physics::Mechanics).
  const std::vector<double> zero(l->model.points.size(), 0.0);
  const ppm::physics::WaterLoad full{zero, zero};
  const double assemble_s = time_min([&] { mech->tangent(u, full, k); }, 5);
  const double cached_s = time_min([&] { mech->tangent(u, {}, k); }, 5);
  // Clamp the x = 0 face so that K is SPD.
  const int d = dim;
  std::vector<std::uint8_t> fixed(k.rows, 0);
  for (Index i = 0; i < l->model.points.size(); ++i)
    if (l->model.points.lattice[i * d] == 0)
      for (int c = 0; c < d; ++c) fixed[i * d + c] = 1;
  double diag = 0.0;
  for (Index r = 0; r < k.rows; ++r) diag += k.val[k.find(r, r)];
  ppm::linalg::apply_dirichlet(k, fixed, diag / static_cast<double>(k.rows));
  ppm::linalg::LinearSolverOptions o;
  o.threads = threads;
  auto solver = ppm::linalg::make_linear_solver(o);
  solver->analyze(k);
  solver->factorize(k);
  std::vector<double> b(k.rows, 1.0), x(k.rows);
  const double solve_s = time_min([&] { solver->solve(b, x); }, 10);
  // The preconditioner application: single-precision supernodal sweeps (two subtree
  // groups, threads >= 2 run them at once).
  const double apply_s = time_min([&] { solver->apply_inverse(b, x); }, 10);
  const auto& st = solver->stats();
  // The same matrix under UMFPACK (the solver of a non-symmetric coupled tangent): one
  // application of the factor without refinement, as GMRES uses it.
  o.kind = ppm::linalg::LinearSolverKind::umfpack;
  auto lu = ppm::linalg::make_linear_solver(o);
  lu->analyze(k);
  lu->factorize(k);
  const double lu_apply_s = time_min([&] { lu->apply_inverse(b, x); }, 10);
  const auto& su = lu->stats();
  return {{"dim", dim},
          {"cholmod_apply_s", apply_s},
          {"umfpack_factorize_s", su.factorize_seconds},
          {"umfpack_apply_s", lu_apply_s},
          {"umfpack_solve_flops", su.solve_flops},
          {"cholmod_solve_flops", st.solve_flops},
          {"n", n},
          {"points", l->model.points.size()},
          {"threads", threads},
          {"nnz", k.nnz()},
          {"pattern_s", pattern_s},
          {"assemble_s", assemble_s},
          {"cached_s", cached_s},
          {"analyze_s", st.analyze_seconds},
          {"factorize_s", st.factorize_seconds},
          {"solve_s", solve_s}};
}

/// Peak resident memory of this process so far [GiB] (getrusage: ru_maxrss in KiB).
double peak_rss_gib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / (1024.0 * 1024.0);
}

struct StepObserver : ppm::simulation::Observer {
  std::vector<ppm::simulation::StepReport> reports;
  void on_step(const ppm::simulation::StepReport& r, double) override { reports.push_back(r); }
};

json step(int n, int threads, int steps, const std::string& linear, const std::string& predictor) {
  // Clamped bottom, top pulled up linearly in time: a linear elastic quasi-static run
  // with no breakage. Time per step after the first (which analyzes and factorizes).
  const double w = n * 1e-3;
  const std::string sets =
      "  sets:\n    bottom: {box: {min: [-1, -1], max: [1, 0.0005]}}\n"
      "    top: {box: {min: [-1, " +
      std::to_string(w - 1.5e-3) + "], max: [1, 1]}}\n";
  auto l = make_lattice(2, n, 3.0, "correspondence_elastic", sets);
  std::string yaml = "ppm: 1\ndimension: 2\ngeometry:\n  domain: {box: {min: [0, 0], max: [" +
                     std::to_string(w) + ", " + std::to_string(w) +
                     "]}}\n  spacing: 0.001\n  horizon_ratio: 3.0\n" + sets +
                     "materials:\n  rock:\n    model: correspondence_elastic\n"
                     "    bulk_modulus: 1.0e9\n    shear_modulus: 0.6e9\n"
                     "    stabilization: 1.0\n    solid_density: 2000\n"
                     "physics: {inertia: false}\n"
                     "boundary_conditions:\n  - {set: bottom, displacement: {x: 0, y: 0}}\n"
                     "  - {set: top, displacement: {x: 0, y: \"1e-7*t\"}}\n"
                     "time: {end: " +
                     std::to_string(steps) +
                     ", step: 1}\n"
                     "solver: {newton: {rtol: 1.0e-8, max_iterations: 10, predictor: " +
                     predictor + "}, linear: " + linear + "}\n";
  l->scene = ppm::io::parse_scene_text(yaml, "step.yaml");
  l->model = ppm::simulation::build_model(l->scene);
  auto t0 = Clock::now();
  ppm::simulation::Simulation sim(l->scene, l->model, threads);
  const double setup_s = seconds_since(t0);
  StepObserver obs;
  ppm::simulation::RunOptions ro;
  ro.threads = threads;
  ro.observer = &obs;
  t0 = Clock::now();
  sim.run(ro);
  const double run_s = seconds_since(t0);
  double later = 0.0;
  int newton = 0, fact = 0, linear_its = 0;
  for (std::size_t s = 1; s < obs.reports.size(); ++s) {
    later += obs.reports[s].wall_seconds;
    linear_its += obs.reports[s].linear_iterations;
    newton += obs.reports[s].newton_iterations;
    fact += obs.reports[s].factorizations;
  }
  const double ns = static_cast<double>(obs.reports.size()) - 1.0;
  return {{"n", n},
          {"points", l->model.points.size()},
          {"threads", threads},
          {"linear", linear},
          {"predictor", predictor},
          {"peak_rss_gib", peak_rss_gib()},
          {"steps", obs.reports.size()},
          {"setup_s", setup_s},
          {"run_s", run_s},
          {"first_step_s", obs.reports.empty() ? 0.0 : obs.reports[0].wall_seconds},
          {"factorizations_first_step", obs.reports.empty() ? 0 : obs.reports[0].factorizations},
          {"seconds_per_step", ns > 0 ? later / ns : 0.0},
          {"newton_per_step", ns > 0 ? newton / ns : 0.0},
          {"linear_iterations_per_step", ns > 0 ? linear_its / ns : 0.0},
          {"factorizations_later_steps", fact}};
}

// ------------------------------------------------------------------ 3D solver study

// A cracked n^dim correspondence block at horizon m d: bonds crossing the last axis'
// mid-plane (z in 3D, y in 2D) with both ends at x < n d / 2 pre-cut, the two lowest rows
// clamped, the top row loaded (x: 1, last axis: 0.5), and the matrix-free operator
// K v = f_int(v) - f_int(0) (f_int is linear for small strain), Dirichlet rows identity.
struct CrackedBlock {
  std::unique_ptr<Lattice> l;
  std::unique_ptr<ppm::physics::Mechanics> mech;
  Index np = 0, nd = 0;
  std::vector<std::uint8_t> fixed;
  std::vector<double> rhs, f0, tmp;
  void apply(std::span<const double> v, std::span<double> y) {
    for (Index r = 0; r < nd; ++r) tmp[r] = fixed[r] ? 0.0 : v[r];
    mech->internal_force(tmp, {}, y);
    for (Index r = 0; r < nd; ++r) y[r] = fixed[r] ? v[r] : y[r] - f0[r];
  }
};

CrackedBlock cracked_block(int dim, int n, double m, int threads) {
  CrackedBlock cb;
  cb.l = make_lattice(dim, n, m, "correspondence_elastic");
  auto& pts = cb.l->model.points;
  auto& fam = cb.l->model.family;
  const int ax = dim - 1;
  const double d = 1e-3, zc = (n / 2 - 0.5) * d + pts.origin[ax], xc = 0.5 * n * d + pts.origin[0];
  fam.precut.assign(fam.num_bonds(), 0);
  for (Index i = 0; i < pts.size(); ++i)
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const double* xi = pts.coords(i);
      const double* xj = pts.coords(fam.neighbors[b]);
      if ((xi[ax] - zc) * (xj[ax] - zc) < 0.0 && xi[0] < xc && xj[0] < xc) fam.precut[b] = 1;
    }
  cb.mech = make_mechanics(*cb.l, threads);
  cb.np = pts.size();
  cb.nd = cb.np * dim;
  std::int64_t zmin = pts.lattice[ax], zmax = pts.lattice[ax];
  for (Index i = 0; i < cb.np; ++i) {
    zmin = std::min(zmin, pts.lattice[i * dim + ax]);
    zmax = std::max(zmax, pts.lattice[i * dim + ax]);
  }
  cb.fixed.assign(cb.nd, 0);
  cb.rhs.assign(cb.nd, 0.0);
  for (Index i = 0; i < cb.np; ++i) {
    const auto z = pts.lattice[i * dim + ax];
    for (int c = 0; c < dim; ++c) {
      if (z <= zmin + 1) cb.fixed[i * dim + c] = 1;
      if (z == zmax) cb.rhs[i * dim + c] = c == 0 ? 1.0 : c == ax ? 0.5 : 0.0;
    }
  }
  const std::vector<double> zero(cb.nd, 0.0);
  cb.f0.assign(cb.nd, 0.0);
  cb.tmp.assign(cb.nd, 0.0);
  cb.mech->internal_force(zero, {}, cb.f0);
  return cb;
}

json solver3d(int n, int threads, bool with_direct) {
  CrackedBlock cb = cracked_block(3, n, 3.0, threads);
  const auto& l = cb.l;
  auto& pts = l->model.points;
  auto& fam = l->model.family;
  const auto& mech = cb.mech;
  const Index np = cb.np, nd = cb.nd;
  const auto& fixed = cb.fixed;
  const auto& rhs = cb.rhs;
  json out = {{"n", n}, {"points", np}, {"dofs", nd}, {"threads", threads}};
  const double rtol = 1e-8;
  ppm::linalg::LinearSolverOptions o;
  o.threads = threads;
  o.rtol = rtol;
  o.max_iterations = 20000;

  // Bond-based preconditioner (delta stencil).
  auto t0 = Clock::now();
  ppm::linalg::CsrMatrix p = ppm::physics::bond_stiffness_pattern(pts, fam);
  const double c = ppm::material::micromodulus(
      std::get<ppm::material::CorrespondenceElastic>(l->scene.materials[0].model).moduli, 3,
      l->model.horizon);
  ppm::physics::bond_stiffness(pts, fam, {}, fam.precut, std::vector<double>(np, c), p, threads);
  out["bond_stiffness_s"] = seconds_since(t0);
  out["bond_stiffness_nnz"] = p.nnz();

  auto mf_apply = [&](std::span<const double> v, std::span<double> y) { cb.apply(v, y); };
  const std::vector<double> zero(nd, 0.0);
  {
    // The eliminated P (same Dirichlet rows, unit diagonal there), factorized by CHOLMOD.
    ppm::linalg::CsrMatrix pe = p;
    ppm::linalg::apply_dirichlet(pe, fixed, 1.0);
    auto chol = ppm::linalg::make_linear_solver(o);
    t0 = Clock::now();
    chol->factorize(pe);
    const double pf = seconds_since(t0);
    std::vector<double> x(nd);
    t0 = Clock::now();
    auto r = ppm::linalg::preconditioned_cg(
        mf_apply, [&](std::span<const double> in, std::span<double> y) { chol->solve(in, y); }, rhs,
        x, rtol, 5000, threads);
    out["matrix_free_pcg_bond"] = {{"iterations", r.iterations},
                                   {"converged", r.converged},
                                   {"factorize_s", pf},
                                   {"solve_s", seconds_since(t0)}};
    t0 = Clock::now();
    r = ppm::linalg::preconditioned_cg(mf_apply, {}, rhs, x, rtol, 5000, threads);
    out["matrix_free_cg"] = {
        {"iterations", r.iterations}, {"converged", r.converged}, {"solve_s", seconds_since(t0)}};
  }

  // Assembled 2 delta tangent.
  t0 = Clock::now();
  ppm::linalg::CsrMatrix k = mech->tangent_pattern();
  mech->tangent(zero, {}, k);
  out["tangent_assemble_s"] = seconds_since(t0);
  out["tangent_nnz"] = k.nnz();
  out["tangent_mib"] = static_cast<double>(k.nnz()) * 16.0 / 1048576.0;
  ppm::linalg::apply_dirichlet(k, fixed, 1.0);
  std::vector<double> x_ref(nd), x(nd);
  auto run = [&](ppm::linalg::LinearSolver& s, const char* key) {
    t0 = Clock::now();
    s.analyze(k);
    s.factorize(k);
    const double f = seconds_since(t0);
    t0 = Clock::now();
    s.solve(rhs, x);
    out[key] = {
        {"iterations", s.stats().iterations}, {"setup_s", f}, {"solve_s", seconds_since(t0)}};
  };
  if (with_direct) {
    auto chol = ppm::linalg::make_linear_solver(o);
    run(*chol, "cholmod");
    x_ref = x;
  }
  {
    ppm::linalg::BondPreconditionedCg pcg(o);
    t0 = Clock::now();
    pcg.set_preconditioner_matrix(p);
    run(pcg, "pcg_bond");
    if (with_direct) {
      double e = 0, r = 0;
      for (Index i = 0; i < nd; ++i) {
        e += (x[i] - x_ref[i]) * (x[i] - x_ref[i]);
        r += x_ref[i] * x_ref[i];
      }
      out["pcg_bond"]["relative_error_vs_cholmod"] = std::sqrt(e / r);
    }
  }
  {
    auto oj = o;
    oj.kind = ppm::linalg::LinearSolverKind::cg;
    oj.preconditioner = ppm::linalg::Preconditioner::jacobi;
    auto cg = ppm::linalg::make_linear_solver(oj);
    run(*cg, "jacobi_cg");
  }
  return out;
}

}  // namespace

// The bond preconditioner on a reduced stencil (issue 8): the bond stiffness of the bonds
// no longer than r (r = delta: the whole family), micromodulus of horizon r, against the
// matrix-free correspondence operator of a cracked block (cracked_block; solver3d's in 3D
// at m = 3): factor flops, factorize and apply times, CG iterations and solve time per r.
json precond(int dim, int n, int threads, double m, const std::vector<double>& radii) {
  CrackedBlock cb = cracked_block(dim, n, m, threads);
  const auto& l = cb.l;
  auto& pts = l->model.points;
  auto& fam = l->model.family;
  const Index np = cb.np, nd = cb.nd;
  const auto& fixed = cb.fixed;
  const auto& rhs = cb.rhs;
  const double d = 1e-3;
  auto mf_apply = [&](std::span<const double> v, std::span<double> y) { cb.apply(v, y); };
  json out = {{"n", n},     {"points", np},
              {"dofs", nd}, {"threads", threads},
              {"m", m},     {"bonds_per_point", static_cast<double>(fam.num_bonds()) / np}};
  ppm::linalg::LinearSolverOptions o;
  o.threads = threads;
  const auto& moduli =
      std::get<ppm::material::CorrespondenceElastic>(l->scene.materials[0].model).moduli;
  for (const double ratio : radii) {
    const double r = ratio * d;
    // The sub-family of bonds with |xi| <= r, its reverse index remapped.
    ppm::discretization::Family sub;
    std::vector<Index> map(fam.num_bonds(), -1);
    sub.offsets.push_back(0);
    for (Index i = 0; i < np; ++i) {
      for (Index b = fam.begin(i); b < fam.end(i); ++b) {
        const double* xi = pts.coords(i);
        const double* xj = pts.coords(fam.neighbors[b]);
        double len2 = 0.0;
        for (int c = 0; c < dim; ++c) len2 += (xj[c] - xi[c]) * (xj[c] - xi[c]);
        if (len2 > r * r * (1.0 + 1e-9)) continue;
        map[b] = sub.num_bonds();
        sub.neighbors.push_back(fam.neighbors[b]);
        sub.precut.push_back(fam.precut[b]);
      }
      sub.offsets.push_back(sub.num_bonds());
    }
    sub.reverse.resize(sub.num_bonds());
    for (Index b = 0; b < fam.num_bonds(); ++b)
      if (map[b] >= 0) sub.reverse[map[b]] = map[fam.reverse[b]];
    ppm::linalg::CsrMatrix p = ppm::physics::bond_stiffness_pattern(pts, sub);
    const double c = ppm::material::micromodulus(moduli, dim, r);
    ppm::physics::bond_stiffness(pts, sub, {}, sub.precut, std::vector<double>(np, c), p, threads);
    ppm::linalg::apply_dirichlet(p, fixed, 1.0);
    auto chol = ppm::linalg::make_linear_solver(o);
    auto t0 = Clock::now();
    try {
      chol->analyze(p);
      chol->factorize(p);
    } catch (const ppm::NumericalError& e) {  // too few bonds for a stable spring lattice
      out["radii"].push_back({{"radius_over_d", ratio}, {"error", e.what()}});
      continue;
    }
    const double pf = seconds_since(t0);
    std::vector<double> x(nd), y(nd);
    t0 = Clock::now();
    int reps = 0;
    do {
      chol->solve(rhs, y);
      ++reps;
    } while (seconds_since(t0) < 0.4 && reps < 3);
    const double apply = seconds_since(t0) / reps;
    t0 = Clock::now();
    const auto res = ppm::linalg::preconditioned_cg(
        mf_apply, [&](std::span<const double> in, std::span<double> yy) { chol->solve(in, yy); },
        rhs, x, 1e-8, 5000, threads);
    out["radii"].push_back({{"radius_over_d", ratio},
                            {"bonds_per_point", static_cast<double>(sub.num_bonds()) / np},
                            {"nnz", p.nnz()},
                            {"factor_flops", chol->stats().factorization_flops},
                            {"solve_flops", chol->stats().solve_flops},
                            {"factorize_s", pf},
                            {"apply_s", apply},
                            {"cg_iterations", res.iterations},
                            {"converged", res.converged},
                            {"cg_solve_s", seconds_since(t0)}});
  }
  return out;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_perf machine|residual|tangent|step|solver3d|precond ...\n");
    return 2;
  }
  const std::string what = argv[1];
  auto arg = [&](int i) { return std::atoi(argv[i]); };
  json out;
  if (what == "machine") {
    out = {{"stream_triad_bytes_per_s_1t", stream_triad(1)},
           {"stream_triad_bytes_per_s_2t", stream_triad(2)},
           {"peak_flops_1t", peak_flops(1)},
           {"peak_flops_2t", peak_flops(2)}};
  } else if (what == "residual" && argc >= 4) {
    std::vector<std::string> models;
    for (int i = 4; i < argc; ++i) models.emplace_back(argv[i]);
    if (models.empty()) models = {"correspondence"};
    out = residual(arg(2), arg(3), models);
  } else if (what == "tangent" && argc >= 5) {
    out = tangent(arg(2), arg(3), arg(4));
  } else if (what == "step" && argc >= 5) {
    out =
        step(arg(2), arg(3), arg(4), argc > 5 ? argv[5] : "auto", argc > 6 ? argv[6] : "quadratic");
  } else if (what == "precond" && argc >= 7) {
    std::vector<double> radii;
    for (int i = 6; i < argc; ++i) radii.push_back(std::atof(argv[i]));
    out = precond(arg(2), arg(3), arg(4), std::atof(argv[5]), radii);
  } else if (what == "solver3d" && argc >= 5) {
    out = solver3d(arg(2), arg(3), arg(4) != 0);
  } else {
    std::fprintf(stderr, "bench_perf: bad arguments\n");
    return 2;
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}
