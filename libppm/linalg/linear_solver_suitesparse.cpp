// Direct solvers: CHOLMOD supernodal Cholesky (SPD) and UMFPACK LU (general).
// The only file of libppm that includes SuiteSparse; it uses the SuiteSparse_long
// ("_l" / "_dl") interfaces so that ppm::Index arrays are passed without conversion.
//
// BLAS threads: the constructor sets OpenBLAS's thread count to options.threads (when
// >= 1) through openblas_set_num_threads looked up with dlsym, so libppm has no hard
// dependency on OpenBLAS (with reference BLAS the call is silently skipped). The
// setting is process-wide, as OpenBLAS's own is. OPENBLAS_NUM_THREADS in the
// environment (a positive integer) wins over options.threads: it is how a user pins
// the BLAS inside the direct solvers.
//
// Determinism (issue 9, item 2): with one BLAS thread the factorizations and solves
// are bitwise reproducible and independent of the OpenMP thread count of our kernels.
// OpenBLAS's multithreaded dpotrf/dtrsm/dgemm/dsyrk (CHOLMOD supernodes, UMFPACK
// fronts) partition the blocks by thread count, so 1 and 2 BLAS threads round
// differently (measured: displacements differ in the last bits from step 1 of a
// cracking plate; fields agree to ~1e-14 relative). OPENBLAS_NUM_THREADS=1 removes it.
#include <dlfcn.h>
#include <suitesparse/cholmod.h>
#include <suitesparse/umfpack.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.hpp"
#include "linalg/linear_solver_impl.hpp"

namespace ppm::linalg {
namespace {

static_assert(std::is_same_v<SuiteSparse_long, Index>,
              "ppm::Index must be SuiteSparse_long to hand CSR arrays to SuiteSparse");

/// OPENBLAS_NUM_THREADS when it is a positive integer, else `threads`.
int blas_threads(int threads) {
  if (const char* env = std::getenv("OPENBLAS_NUM_THREADS")) {
    char* end = nullptr;
    const long n = std::strtol(env, &end, 10);
    if (end != env && *end == '\0' && n >= 1 && n <= 4096) return static_cast<int>(n);
  }
  return threads;
}

void set_blas_threads(int requested) {
  const int threads = blas_threads(requested);
  if (threads < 1) return;
  using SetThreads = void (*)(int);
  if (auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    f(threads);
}

void check_square(const CsrMatrix& a, const char* solver) {
  if (a.rows < 0 || static_cast<Index>(a.row_ptr.size()) != a.rows + 1 ||
      a.row_ptr[a.rows] != a.nnz() || a.val.size() != a.col.size())
    throw NumericalError(std::string(solver) + ": malformed CSR matrix");
}

// ------------------------------------------------- supernodal sweeps for preconditioning

/// The two triangular sweeps x = P^T L^-T L^-1 P b on a CHOLMOD supernodal factor L L^T =
/// P A P^T, for preconditioner applications (LinearSolver::apply_inverse): L's values kept
/// in single precision (half the memory traffic of the bandwidth-bound sweeps; the
/// preconditioner's relative error ~ sqrt(cond A) 6e-8, which GMRES/CG absorb), the
/// arithmetic in double, and the supernodal elimination tree split into two groups of
/// independent subtrees that two threads sweep at once (the separators above them
/// serially). The grouping depends on the pattern only and the groups' updates of the
/// separators are summed in group order, so the result is the same with one thread or
/// two, bit for bit. CHOLMOD's own solve (double, serial sweeps) stays the exact solve().
class SupernodalSweeps {
 public:
  /// From the symbolic structure of a supernodal LL^T factor: the tree and its grouping.
  void analyze(const cholmod_factor& f) {
    ns_ = static_cast<Index>(f.nsuper);
    n_ = static_cast<Index>(f.n);
    const auto* super = static_cast<const Index*>(f.super);
    const auto* pi = static_cast<const Index*>(f.pi);
    const auto* px = static_cast<const Index*>(f.px);
    const auto* ls = static_cast<const Index*>(f.s);
    super_.assign(super, super + ns_ + 1);
    pi_.assign(pi, pi + ns_ + 1);
    px_.assign(px, px + ns_ + 1);
    rows_.assign(ls, ls + f.ssize);
    perm_.assign(static_cast<const Index*>(f.Perm), static_cast<const Index*>(f.Perm) + n_);
    std::vector<Index> col_super(static_cast<std::size_t>(n_));
    for (Index s = 0; s < ns_; ++s)
      for (Index k = super_[s]; k < super_[s + 1]; ++k) col_super[k] = s;
    // Parent: the supernode of the first row below the diagonal block; children come
    // before their parent (CHOLMOD's supernodes are postordered).
    std::vector<Index> parent(static_cast<std::size_t>(ns_), -1);
    std::vector<double> weight(static_cast<std::size_t>(ns_), 0.0);
    max_rows_ = 0;
    for (Index s = 0; s < ns_; ++s) {
      const Index nscol = super_[s + 1] - super_[s], nsrow = pi_[s + 1] - pi_[s];
      max_rows_ = std::max(max_rows_, nsrow);
      weight[s] += static_cast<double>(nsrow) * static_cast<double>(nscol);
      if (nsrow > nscol) {
        parent[s] = col_super[rows_[pi_[s] + nscol]];
        PPM_ASSERT(parent[s] > s);
        weight[parent[s]] += weight[s];  // subtree weight (children are done first)
      }
    }
    std::vector<std::vector<Index>> children(static_cast<std::size_t>(ns_));
    std::vector<Index> candidates;
    for (Index s = 0; s < ns_; ++s) {
      if (parent[s] >= 0)
        children[parent[s]].push_back(s);
      else
        candidates.push_back(s);
    }
    // Split the heaviest subtree (its root goes to the serial top) until the two groups
    // of subtrees balance within 10 % (greedy: heaviest first to the lighter group).
    std::vector<std::uint8_t> top(static_cast<std::size_t>(ns_), 0);
    std::vector<Index> group_of_root;
    auto assign = [&](double& g0, double& g1) {
      std::vector<Index> order = candidates;
      std::stable_sort(order.begin(), order.end(),
                       [&](Index a, Index b) { return weight[a] > weight[b]; });
      g0 = g1 = 0.0;
      group_of_root.assign(static_cast<std::size_t>(ns_), -1);
      for (Index c : order) {
        const int g = g0 <= g1 ? 0 : 1;
        (g == 0 ? g0 : g1) += weight[c];
        group_of_root[c] = g;
      }
    };
    double g0 = 0.0, g1 = 0.0;
    for (int round = 0; round < 256; ++round) {
      assign(g0, g1);
      if (std::abs(g0 - g1) <= 0.1 * std::max(g0, g1)) break;
      Index heaviest = -1;
      for (Index c : candidates)
        if (heaviest < 0 || weight[c] > weight[heaviest]) heaviest = c;
      if (heaviest < 0 || children[heaviest].empty()) break;
      top[heaviest] = 1;
      candidates.erase(std::find(candidates.begin(), candidates.end(), heaviest));
      for (Index c : children[heaviest]) candidates.push_back(c);
    }
    assign(g0, g1);
    // Each supernode's group: that of its subtree's root (top supernodes: none).
    std::vector<int> group(static_cast<std::size_t>(ns_), -1);
    for (Index s = ns_ - 1; s >= 0; --s) {
      if (top[s]) continue;
      group[s] = group_of_root[s] >= 0 ? static_cast<int>(group_of_root[s]) : group[parent[s]];
    }
    for (auto& l : lists_) l.clear();
    top_.clear();
    for (Index s = 0; s < ns_; ++s) {
      if (top[s])
        top_.push_back(s);
      else
        lists_[group[s]].push_back(s);
    }
    y_.resize(static_cast<std::size_t>(n_));
    for (auto& v : yg_) v.resize(static_cast<std::size_t>(n_));
    for (auto& t : tmp_) t.resize(static_cast<std::size_t>(max_rows_));
    analyzed_ = true;
  }

  /// The values of a factorization on the analyzed structure, rounded to single precision.
  void load(const cholmod_factor& f) {
    const auto* x = static_cast<const double*>(f.x);
    lx_.resize(f.xsize);
    for (std::size_t k = 0; k < f.xsize; ++k) lx_[k] = static_cast<float>(x[k]);
  }
  bool ready() const { return analyzed_ && !lx_.empty(); }
  void invalidate() { lx_.clear(); }

  void apply(std::span<const double> b, std::span<double> x, int threads) {
    for (Index k = 0; k < n_; ++k) y_[k] = b[perm_[k]];
      // Forward, L y = P b: the groups on private copies (they update separator rows), then
      // the separators' updates summed in group order, then the top serially.
#pragma omp parallel for num_threads(threads > 1 ? 2 : 1) schedule(static, 1)
    for (int g = 0; g < 2; ++g) {
      auto& yg = yg_[g];
      std::copy(y_.begin(), y_.end(), yg.begin());
      for (Index s : lists_[g]) forward(s, yg.data(), tmp_[g].data());
    }
    for (int g = 0; g < 2; ++g)
      for (Index s : lists_[g])
        for (Index k = super_[s]; k < super_[s + 1]; ++k) y_[k] = yg_[g][k];
    for (Index s : top_)
      for (Index k = super_[s]; k < super_[s + 1]; ++k)
        y_[k] += (yg_[0][k] - y_[k]) + (yg_[1][k] - y_[k]);
    for (Index s : top_) forward(s, y_.data(), tmp_[0].data());
    // Backward, L^T z = y: the top first, then the groups (each reads its ancestors'
    // final values and writes only its own columns).
    for (auto it = top_.rbegin(); it != top_.rend(); ++it) backward(*it, y_.data(), tmp_[0].data());
#pragma omp parallel for num_threads(threads > 1 ? 2 : 1) schedule(static, 1)
    for (int g = 0; g < 2; ++g)
      for (auto it = lists_[g].rbegin(); it != lists_[g].rend(); ++it)
        backward(*it, y_.data(), tmp_[g].data());
    for (Index k = 0; k < n_; ++k) x[perm_[k]] = y_[k];
  }

 private:
  // The kernels are compiled for AVX-512 and AVX2 beside the baseline and picked at load
  // time: the single-to-double conversions and fused multiply-adds of the baseline SSE2
  // made the sweeps slower than CHOLMOD's BLAS ones (43 against 27 ms on example 1's factor).
  __attribute__((target_clones("avx512f", "avx2,fma", "default"))) void forward(Index s, double* y,
                                                                                double* t) const {
    const Index k1 = super_[s], nscol = super_[s + 1] - k1;
    const Index nsrow = pi_[s + 1] - pi_[s];
    const float* l = lx_.data() + px_[s];
    const Index* rows = rows_.data() + pi_[s];
    for (Index j = 0; j < nscol; ++j) {  // the diagonal block, column by column
      const float* c = l + j * nsrow;
      const double yj = y[k1 + j] / static_cast<double>(c[j]);
      y[k1 + j] = yj;
      double* yy = y + k1;
#pragma omp simd
      for (Index i = j + 1; i < nscol; ++i) yy[i] -= static_cast<double>(c[i]) * yj;
    }
    const Index nb = nsrow - nscol;  // the rows below: t = L21 y1, then scattered
    if (nb == 0) return;
    std::fill(t, t + nb, 0.0);
    for (Index j = 0; j < nscol; ++j) {
      const float* c = l + j * nsrow + nscol;
      const double yj = y[k1 + j];
#pragma omp simd
      for (Index i = 0; i < nb; ++i) t[i] += static_cast<double>(c[i]) * yj;
    }
    for (Index i = 0; i < nb; ++i) y[rows[nscol + i]] -= t[i];
  }
  __attribute__((target_clones("avx512f", "avx2,fma", "default"))) void backward(Index s, double* y,
                                                                                 double* t) const {
    const Index k1 = super_[s], nscol = super_[s + 1] - k1;
    const Index nsrow = pi_[s + 1] - pi_[s];
    const float* l = lx_.data() + px_[s];
    const Index* rows = rows_.data() + pi_[s];
    const Index nb = nsrow - nscol;
    for (Index i = 0; i < nb; ++i) t[i] = y[rows[nscol + i]];
    for (Index j = 0; j < nscol; ++j) {  // y1 -= L21^T y2
      const float* c = l + j * nsrow + nscol;
      double d = 0.0;
#pragma omp simd reduction(+ : d)
      for (Index i = 0; i < nb; ++i) d += static_cast<double>(c[i]) * t[i];
      y[k1 + j] -= d;
    }
    for (Index j = nscol - 1; j >= 0; --j) {  // L11^T y1 = y1
      const float* c = l + j * nsrow;
      const double* yy = y + k1;
      double d = 0.0;
#pragma omp simd reduction(+ : d)
      for (Index i = j + 1; i < nscol; ++i) d += static_cast<double>(c[i]) * yy[i];
      y[k1 + j] = (y[k1 + j] - d) / static_cast<double>(c[j]);
    }
  }

  Index n_ = 0, ns_ = 0, max_rows_ = 0;
  std::vector<Index> super_, pi_, px_, rows_, perm_;
  std::vector<float> lx_;
  std::vector<Index> lists_[2], top_;  // supernodes of each group, of the serial top
  std::vector<double> y_, yg_[2], tmp_[2];
  bool analyzed_ = false;
};

// ---------------------------------------------------------------------------- CHOLMOD

/// Cholesky A = L L^T of an SPD matrix. A symmetric CSR matrix is its own CSC, so the
/// CSR "upper" entries (col >= row) of row r are column r's lower triangle in CSC: the
/// solver keeps that triangle as a CHOLMOD matrix with stype = -1, built once per
/// pattern (analyze) and refreshed value by value at factorize through `tri_src_`.
class CholmodSolver final : public LinearSolver {
 public:
  explicit CholmodSolver(const LinearSolverOptions& options)
      : threads_(options.threads), sweeps_on_(options.single_precision_preconditioner) {
    set_blas_threads(options.threads);
    cholmod_l_start(&common_);
    common_.print = 0;  // the library prints nothing; status is checked instead
    common_.supernodal = CHOLMOD_SUPERNODAL;
    // Default ordering policy: AMD, then METIS (Debian's CHOLMOD is built with it)
    // where AMD's fill is poor; the better of the two is kept.
  }
  ~CholmodSolver() override {
    free_all();
    cholmod_l_finish(&common_);
  }
  CholmodSolver(const CholmodSolver&) = delete;
  CholmodSolver& operator=(const CholmodSolver&) = delete;

  void analyze(const CsrMatrix& a) override {
    detail::ScopedTimer timer(stats_.analyze_seconds);
    check_square(a, "cholmod");
    free_all();
    rows_ = a.rows;
    nnz_ = a.nnz();
    tri_src_.clear();
    for (Index r = 0; r < a.rows; ++r)
      for (Index k = a.row_ptr[r]; k < a.row_ptr[r + 1]; ++k)
        if (a.col[k] >= r) tri_src_.push_back(k);
    const auto n = static_cast<std::size_t>(a.rows);
    tri_ = cholmod_l_allocate_sparse(n, n, tri_src_.size(), 1, 1, -1, CHOLMOD_REAL, &common_);
    if (!tri_) throw NumericalError("cholmod: out of memory allocating the matrix");
    auto* p = static_cast<Index*>(tri_->p);
    auto* i = static_cast<Index*>(tri_->i);
    p[0] = 0;
    Index t = 0;
    for (Index r = 0; r < a.rows; ++r) {
      for (Index k = a.row_ptr[r]; k < a.row_ptr[r + 1]; ++k)
        if (a.col[k] >= r) i[t++] = a.col[k];
      p[r + 1] = t;
    }
    copy_values(a);
    factor_ = cholmod_l_analyze(tri_, &common_);
    if (!factor_ || common_.status < CHOLMOD_OK)
      throw NumericalError("cholmod: symbolic analysis failed (status " +
                           std::to_string(common_.status) + ")");
    ++stats_.analyses;
    factorized_ = false;
    sweeps_ready_ = false;
    sweeps_.invalidate();
    stats_.factorization_flops = common_.fl;
    stats_.solve_flops = 4.0 * common_.lnz;
  }

  void factorize(const CsrMatrix& a) override {
    if (!factor_) analyze(a);
    detail::ScopedTimer timer(stats_.factorize_seconds);
    if (a.rows != rows_ || a.nnz() != nnz_)
      throw NumericalError("cholmod: factorize called with a pattern other than the analyzed one");
    copy_values(a);
    factorized_ = false;
    const int ok = cholmod_l_factorize(tri_, factor_, &common_);
    ++stats_.factorizations;
    if (common_.status == CHOLMOD_NOT_POSDEF || (ok && factor_->minor < factor_->n))
      throw NumericalError("cholmod: matrix not positive definite at column " +
                           std::to_string(factor_->minor));
    if (!ok || common_.status < CHOLMOD_OK)
      throw NumericalError("cholmod: numeric factorization failed (status " +
                           std::to_string(common_.status) + ")");
    factorized_ = true;
    sweeps_.invalidate();
    if (sweeps_on_ && factor_->is_super && factor_->is_ll && factor_->xtype == CHOLMOD_REAL) {
      if (!sweeps_ready_) {
        sweeps_.analyze(*factor_);
        sweeps_ready_ = true;
      }
      sweeps_.load(*factor_);
    }
  }

  /// The preconditioner application: the single-precision supernodal sweeps (two threads
  /// when the options ask for them), or CHOLMOD's solve where they do not apply.
  void apply_inverse(std::span<const double> b, std::span<double> x) override {
    if (!factorized_ || !sweeps_.ready()) {
      solve(b, x);
      return;
    }
    detail::ScopedTimer timer(stats_.solve_seconds);
    if (static_cast<Index>(b.size()) != rows_ || static_cast<Index>(x.size()) != rows_)
      throw NumericalError("cholmod: right-hand side or solution has the wrong size");
    sweeps_.apply(b, x, threads_);
  }

  void solve(std::span<const double> b, std::span<double> x) override {
    detail::ScopedTimer timer(stats_.solve_seconds);
    if (!factorized_) throw NumericalError("cholmod: solve called without a valid factorization");
    if (static_cast<Index>(b.size()) != rows_ || static_cast<Index>(x.size()) != rows_)
      throw NumericalError("cholmod: right-hand side or solution has the wrong size");
    // A header over the caller's b: CHOLMOD only reads B.
    cholmod_dense bd{};
    bd.nrow = bd.nzmax = bd.d = static_cast<std::size_t>(rows_);
    bd.ncol = 1;
    bd.x = const_cast<double*>(b.data());
    bd.z = nullptr;
    bd.xtype = CHOLMOD_REAL;
    bd.dtype = CHOLMOD_DOUBLE;
    // X, Y, E are allocated on the first call and reused afterwards.
    if (!cholmod_l_solve2(CHOLMOD_A, factor_, &bd, nullptr, &x_, nullptr, &y_, &e_, &common_))
      throw NumericalError("cholmod: solve failed (status " + std::to_string(common_.status) + ")");
    std::memcpy(x.data(), x_->x, sizeof(double) * static_cast<std::size_t>(rows_));
  }

  const LinearSolveStats& stats() const override { return stats_; }
  std::string name() const override { return "cholmod"; }
  bool is_direct() const override { return true; }

 private:
  void copy_values(const CsrMatrix& a) {
    auto* v = static_cast<double*>(tri_->x);
    const Index* src = tri_src_.data();
    const double* av = a.val.data();
    const auto n = static_cast<Index>(tri_src_.size());
    for (Index t = 0; t < n; ++t) v[t] = av[src[t]];
  }
  void free_all() {
    if (factor_) cholmod_l_free_factor(&factor_, &common_);
    if (tri_) cholmod_l_free_sparse(&tri_, &common_);
    if (x_) cholmod_l_free_dense(&x_, &common_);
    if (y_) cholmod_l_free_dense(&y_, &common_);
    if (e_) cholmod_l_free_dense(&e_, &common_);
    factorized_ = false;
  }

  cholmod_common common_{};
  cholmod_sparse* tri_ = nullptr;
  cholmod_factor* factor_ = nullptr;
  cholmod_dense* x_ = nullptr;
  cholmod_dense* y_ = nullptr;
  cholmod_dense* e_ = nullptr;
  std::vector<Index> tri_src_;  ///< position in CsrMatrix::val of each triangle entry
  Index rows_ = 0, nnz_ = 0;
  bool factorized_ = false;
  LinearSolveStats stats_;
  int threads_ = 1;
  bool sweeps_on_ = true;
  bool sweeps_ready_ = false;  ///< sweeps_ analyzed for the current symbolic factor
  SupernodalSweeps sweeps_;
};

// ---------------------------------------------------------------------------- UMFPACK

/// LU of a general square matrix. The CSR arrays of A are the CSC arrays of A^T, so
/// UMFPACK factors A^T and solves with UMFPACK_At, which gives A x = b. A structurally
/// symmetric pattern gets the symmetric strategy (AMD/METIS on A + A^T, diagonal
/// pivots preferred): the default strategy in 3D can fail on huge memory estimates.
class UmfpackSolver final : public LinearSolver {
 public:
  explicit UmfpackSolver(const LinearSolverOptions& options) {
    set_blas_threads(options.threads);
    umfpack_dl_defaults(control_);
    control_[UMFPACK_PRL] = 0;
  }
  ~UmfpackSolver() override { free_all(); }
  UmfpackSolver(const UmfpackSolver&) = delete;
  UmfpackSolver& operator=(const UmfpackSolver&) = delete;

  void analyze(const CsrMatrix& a) override {
    detail::ScopedTimer timer(stats_.analyze_seconds);
    check_square(a, "umfpack");
    free_all();
    rows_ = a.rows;
    nnz_ = a.nnz();
    row_ptr_ = a.row_ptr;
    col_ = a.col;
    control_[UMFPACK_STRATEGY] =
        pattern_symmetric(a) ? UMFPACK_STRATEGY_SYMMETRIC : UMFPACK_STRATEGY_AUTO;
    // METIS first; AMD/COLAMD when METIS is unavailable or fails. Values are not
    // needed for the symbolic analysis (statistics only), so a zero-valued pattern
    // can be analyzed.
    Index status = UMFPACK_ERROR_internal_error;
    for (const double ordering : {double(UMFPACK_ORDERING_METIS), double(UMFPACK_ORDERING_AMD)}) {
      control_[UMFPACK_ORDERING] = ordering;
      status = umfpack_dl_symbolic(rows_, rows_, row_ptr_.data(), col_.data(), nullptr, &symbolic_,
                                   control_, info_);
      if (status == UMFPACK_OK) break;
      if (symbolic_) umfpack_dl_free_symbolic(&symbolic_);
    }
    if (status != UMFPACK_OK)
      throw NumericalError("umfpack: symbolic analysis failed (status " + std::to_string(status) +
                           ")");
    wi_.resize(static_cast<std::size_t>(rows_));
    w_.resize(5 * static_cast<std::size_t>(rows_));
    ++stats_.analyses;
  }

  void factorize(const CsrMatrix& a) override {
    if (!symbolic_) analyze(a);
    detail::ScopedTimer timer(stats_.factorize_seconds);
    if (a.rows != rows_ || a.nnz() != nnz_)
      throw NumericalError("umfpack: factorize called with a pattern other than the analyzed one");
    if (numeric_) umfpack_dl_free_numeric(&numeric_);
    val_ = a.val;  // kept for iterative refinement in solve()
    const Index status = umfpack_dl_numeric(row_ptr_.data(), col_.data(), val_.data(), symbolic_,
                                            &numeric_, control_, info_);
    ++stats_.factorizations;
    if (status == UMFPACK_WARNING_singular_matrix || !(info_[UMFPACK_RCOND] > 0.0)) {
      if (numeric_) umfpack_dl_free_numeric(&numeric_);
      throw NumericalError("umfpack: matrix is singular (zero pivot in the LU factorization)");
    }
    if (status != UMFPACK_OK) {
      if (numeric_) umfpack_dl_free_numeric(&numeric_);
      throw NumericalError("umfpack: numeric factorization failed (status " +
                           std::to_string(status) + ")");
    }
    stats_.factorization_flops = info_[UMFPACK_FLOPS];
    stats_.solve_flops = 2.0 * (info_[UMFPACK_LNZ] + info_[UMFPACK_UNZ]);
  }

  void solve(std::span<const double> b, std::span<double> x) override {
    detail::ScopedTimer timer(stats_.solve_seconds);
    if (!numeric_) throw NumericalError("umfpack: solve called without a valid factorization");
    if (static_cast<Index>(b.size()) != rows_ || static_cast<Index>(x.size()) != rows_)
      throw NumericalError("umfpack: right-hand side or solution has the wrong size");
    const double* bp = b.data();
    if (b.data() == x.data()) {  // UMFPACK needs distinct B and X
      rhs_.assign(b.begin(), b.end());
      bp = rhs_.data();
    }
    const Index status =
        umfpack_dl_wsolve(UMFPACK_At, row_ptr_.data(), col_.data(), val_.data(), x.data(), bp,
                          numeric_, control_, info_, wi_.data(), w_.data());
    if (status != UMFPACK_OK && status != UMFPACK_WARNING_singular_matrix)
      throw NumericalError("umfpack: solve failed (status " + std::to_string(status) + ")");
  }

  void apply_inverse(std::span<const double> b, std::span<double> x) override {
    const double irstep = control_[UMFPACK_IRSTEP];
    control_[UMFPACK_IRSTEP] = 0;  // no refinement: GMRES corrects
    try {
      solve(b, x);
    } catch (...) {
      control_[UMFPACK_IRSTEP] = irstep;
      throw;
    }
    control_[UMFPACK_IRSTEP] = irstep;
  }
  const LinearSolveStats& stats() const override { return stats_; }
  std::string name() const override { return "umfpack"; }
  bool is_direct() const override { return true; }

 private:
  static bool pattern_symmetric(const CsrMatrix& a) {
    for (Index r = 0; r < a.rows; ++r)
      for (Index k = a.row_ptr[r]; k < a.row_ptr[r + 1]; ++k)
        if (a.find(a.col[k], r) < 0) return false;
    return true;
  }
  void free_all() {
    if (numeric_) umfpack_dl_free_numeric(&numeric_);
    if (symbolic_) umfpack_dl_free_symbolic(&symbolic_);
  }

  double control_[UMFPACK_CONTROL];
  double info_[UMFPACK_INFO];
  void* symbolic_ = nullptr;
  void* numeric_ = nullptr;
  std::vector<Index> row_ptr_, col_;  ///< analyzed pattern (= CSC of A^T)
  std::vector<double> val_;           ///< values of the current factorization
  std::vector<Index> wi_;             ///< umfpack_dl_wsolve workspace [n]
  std::vector<double> w_;             ///< umfpack_dl_wsolve workspace [5n] (refinement)
  std::vector<double> rhs_;           ///< copy of b when b and x alias
  Index rows_ = 0, nnz_ = 0;
  LinearSolveStats stats_;
};

// ----------------------------------------------------- CHOLMOD on the symmetric part

/// Factorizes S = (A + A^T) / 2 by CHOLMOD as a preconditioner for A: the mechanical
/// tangent of the undrained split is symmetric but for the points whose water kernel
/// differs from their strain gradient (cut bonds), and CHOLMOD's supernodal sweeps apply
/// a factor of the same size ~4x faster than UMFPACK's (example 1's 2D tangent, 38 M
/// factor entries: 27 against 115 ms, tests/bench/bench_perf.cpp "tangent"). When S is
/// not positive definite, or A's pattern is not symmetric, it falls back to UMFPACK on A
/// for good (exact from then on). Deterministic: the fallback depends on the values only.
class SymmetricPartSolver final : public LinearSolver {
 public:
  explicit SymmetricPartSolver(const LinearSolverOptions& options)
      : cholmod_(options), umfpack_(options) {}

  void analyze(const CsrMatrix& a) override {
    check_square(a, "cholmod_symmetric");
    mirror_.assign(static_cast<std::size_t>(a.nnz()), -1);
    bool symmetric_pattern = true;
    for (Index r = 0; r < a.rows && symmetric_pattern; ++r)
      for (Index k = a.row_ptr[r]; k < a.row_ptr[r + 1]; ++k) {
        const Index t = a.find(a.col[k], r);
        if (t < 0) {
          symmetric_pattern = false;
          break;
        }
        mirror_[static_cast<std::size_t>(k)] = t;
      }
    lu_ = lu_ || !symmetric_pattern;
    analyzed_ = true;
    rows_ = a.rows;
    if (lu_) {
      umfpack_.analyze(a);
    } else {
      sym_ = a;
      cholmod_.analyze(sym_);
    }
    sync_stats();
  }

  void factorize(const CsrMatrix& a) override {
    if (!analyzed_) analyze(a);
    if (static_cast<Index>(mirror_.size()) != a.nnz() || rows_ != a.rows)
      throw NumericalError(
          "cholmod_symmetric: factorize called with a pattern other than the analyzed one");
    if (!lu_) {
      double asym = 0.0;
      for (std::size_t k = 0; k < mirror_.size(); ++k) {
        const double v = a.val[k], w = a.val[static_cast<std::size_t>(mirror_[k])];
        sym_.val[k] = 0.5 * (v + w);
        asym = std::max(asym, std::abs(v - w));
      }
      exact_ = !(asym > 0.0);
      try {
        cholmod_.factorize(sym_);
        sync_stats();
        return;
      } catch (const NumericalError&) {
        lu_ = true;  // not positive definite: UMFPACK on A from now on
        umfpack_.analyze(a);
      }
    }
    exact_ = true;
    umfpack_.factorize(a);
    sync_stats();
  }

  void solve(std::span<const double> b, std::span<double> x) override {
    if (lu_)
      umfpack_.solve(b, x);
    else
      cholmod_.solve(b, x);
    sync_stats();
  }
  void apply_inverse(std::span<const double> b, std::span<double> x) override {
    if (lu_)
      umfpack_.apply_inverse(b, x);
    else
      cholmod_.apply_inverse(b, x);
    sync_stats();
  }
  const LinearSolveStats& stats() const override { return stats_; }
  std::string name() const override { return lu_ ? "umfpack" : "cholmod_symmetric"; }
  bool is_direct() const override { return true; }
  bool factors_exactly() const override { return lu_ || exact_; }

 private:
  void sync_stats() {
    const auto& c = cholmod_.stats();
    const auto& u = umfpack_.stats();
    const auto& active = lu_ ? u : c;
    stats_ = active;
    stats_.analyses = c.analyses + u.analyses;
    stats_.factorizations = c.factorizations + u.factorizations;
    stats_.analyze_seconds = c.analyze_seconds + u.analyze_seconds;
    stats_.factorize_seconds = c.factorize_seconds + u.factorize_seconds;
    stats_.solve_seconds = c.solve_seconds + u.solve_seconds;
  }

  CholmodSolver cholmod_;
  UmfpackSolver umfpack_;
  CsrMatrix sym_;              ///< (A + A^T) / 2 on A's pattern
  std::vector<Index> mirror_;  ///< position of entry (c, r) for entry k = (r, c)
  bool lu_ = false;            ///< fell back to UMFPACK on A
  bool analyzed_ = false;
  Index rows_ = 0;
  bool exact_ = false;  ///< A was symmetric at the last factorization
  LinearSolveStats stats_;
};

}  // namespace

namespace detail {

std::unique_ptr<LinearSolver> make_direct_solver(const LinearSolverOptions& options) {
  if (options.kind == LinearSolverKind::cholmod) return std::make_unique<CholmodSolver>(options);
  if (options.kind == LinearSolverKind::cholmod_symmetric)
    return std::make_unique<SymmetricPartSolver>(options);
  return std::make_unique<UmfpackSolver>(options);
}

}  // namespace detail
}  // namespace ppm::linalg
