#include "solver/predictor.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace ppm::solver {

void Extrapolator::push(double t, std::span<const double> x) {
  if (order_ <= 0) return;
  if (count_ > 0 && !(t > t_[head_])) reset();  // not a continuation: start again
  if (count_ > 0 && x.size() != x_[head_].size()) reset();
  head_ = (head_ + 1) % 3;
  t_[head_] = t;
  x_[head_].assign(x.begin(), x.end());
  count_ = std::min(count_ + 1, std::min(order_ + 1, 3));
}

bool Extrapolator::predict(double t, std::span<double> out) const {
  if (order_ <= 0 || count_ < 2) return false;
  const int k = std::min(order_, count_ - 1) + 1;  // states used, newest last
  double tk[3], w[3];
  const std::vector<double>* xk[3];
  for (int i = 0; i < k; ++i) {
    const int s = slot(count_ - k + i);
    tk[i] = t_[s];
    xk[i] = &x_[s];
    if (xk[i]->size() != out.size()) return false;
  }
  for (int i = 0; i < k; ++i) {  // Lagrange weights at t
    w[i] = 1.0;
    for (int j = 0; j < k; ++j)
      if (j != i) w[i] *= (t - tk[j]) / (tk[i] - tk[j]);
  }
  const std::size_t n = out.size();
  for (std::size_t q = 0; q < n; ++q) {
    double s = 0.0;
    for (int i = 0; i < k; ++i) s += w[i] * (*xk[i])[q];
    out[q] = s;
  }
  return true;
}

void SecantMemory::push(std::span<const double> s, std::span<const double> y,
                        std::span<const std::uint8_t> constrained) {
  if (capacity_ == 0) return;
  PPM_ASSERT(s.size() == y.size() && s.size() == constrained.size());
  if (!s_.empty() && s_.front().size() != s.size()) clear();
  double sn = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!constrained[i]) sn += s[i] * s[i];
  if (!(sn > 0.0) || !std::isfinite(sn)) return;  // nothing moved: no information
  // Full: the oldest pair's storage takes the new one (no allocation once full).
  if (static_cast<int>(s_.size()) == capacity_) {
    std::rotate(s_.begin(), s_.begin() + 1, s_.end());
    std::rotate(y_.begin(), y_.begin() + 1, y_.end());
  } else {
    s_.emplace_back(s.size());
    y_.emplace_back(y.size());
  }
  auto& sv = s_.back();
  auto& yv = y_.back();
  for (std::size_t i = 0; i < s.size(); ++i) {
    sv[i] = constrained[i] ? 0.0 : s[i];
    yv[i] = constrained[i] ? 0.0 : y[i];
  }
}

bool SecantMemory::correct(std::span<double> x, std::span<const double> r,
                           std::span<const std::uint8_t> constrained, const Dot& dot) const {
  const int k = size();
  if (k == 0) return false;
  const std::size_t n = x.size();
  if (s_.front().size() != n || r.size() != n || constrained.size() != n) return false;
  auto inner = [&](std::span<const double> a, std::span<const double> b) {
    if (dot) return dot(a, b);
    double d = 0.0;
    for (std::size_t p = 0; p < n; ++p)
      if (!constrained[p]) d += a[p] * b[p];
    return d;
  };
  // Modified Gram-Schmidt on the y_j: Y = Q R, c = -R^-1 Q^T r; a y_j nearly in the span
  // of the earlier ones is dropped. Q, R and c live in the workspace (sized once).
  if (q_.size() < static_cast<std::size_t>(k)) q_.resize(static_cast<std::size_t>(k));
  used_.clear();
  rr_.assign(static_cast<std::size_t>(k * k), 0.0);  // R, column-major k x k
  for (int j = 0; j < k; ++j) {
    const int col = static_cast<int>(used_.size());
    std::vector<double>& v = q_[static_cast<std::size_t>(col)];
    v.assign(y_[static_cast<std::size_t>(j)].begin(), y_[static_cast<std::size_t>(j)].end());
    const double norm0 = std::sqrt(inner(v, v));
    if (!(norm0 > 0.0) || !std::isfinite(norm0)) continue;
    for (int i = 0; i < col; ++i) {
      const auto& qi = q_[static_cast<std::size_t>(i)];
      const double d = inner(qi, v);
      rr_[static_cast<std::size_t>(col * k + i)] = d;
      for (std::size_t p = 0; p < n; ++p) v[p] -= d * qi[p];
    }
    const double norm = std::sqrt(inner(v, v));
    if (!(norm > 1e-8 * norm0)) continue;
    for (double& e : v) e /= norm;
    rr_[static_cast<std::size_t>(col * k + col)] = norm;
    used_.push_back(j);
  }
  const int m = static_cast<int>(used_.size());
  if (m == 0) return false;
  c_.assign(static_cast<std::size_t>(m), 0.0);
  for (int i = m - 1; i >= 0; --i) {  // R c = -Q^T r
    double t = -inner(q_[static_cast<std::size_t>(i)], r);
    for (int j = i + 1; j < m; ++j)
      t -= rr_[static_cast<std::size_t>(j * k + i)] * c_[static_cast<std::size_t>(j)];
    c_[static_cast<std::size_t>(i)] = t / rr_[static_cast<std::size_t>(i * k + i)];
  }
  for (double ci : c_)
    if (!std::isfinite(ci)) return false;
  for (int i = 0; i < m; ++i) {
    const auto& sv = s_[static_cast<std::size_t>(used_[static_cast<std::size_t>(i)])];
    const double ci = c_[static_cast<std::size_t>(i)];
    for (std::size_t p = 0; p < n; ++p) x[p] += ci * sv[p];
  }
  return true;
}

}  // namespace ppm::solver
