#include "solver/predictor.hpp"

#include <algorithm>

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

}  // namespace ppm::solver
