// The initial guess of a Newton: the last accepted solutions extrapolated
// in time (Lagrange through up to three of them; docs/numerics.md, "Predictor"). Smooth
// loading makes the extrapolated state equilibrated to within the Newton tolerance, so a
// step needs no tangent and no linear solve; Newton::solve() keeps it only when its
// residual is smaller than that of the plain start.
#pragma once

#include <span>
#include <vector>

#include "core/types.hpp"

namespace ppm::solver {

class Extrapolator {
 public:
  /// order 0: no prediction; 1: linear (two states); 2: quadratic (three states).
  explicit Extrapolator(int order = 2) : order_(order < 0 ? 0 : (order > 2 ? 2 : order)) {}
  int order() const { return order_; }
  /// Forget the history (a state that does not continue the previous ones).
  void reset() { count_ = 0; }
  /// An accepted state x at time t (later than the previous one), copied.
  void push(double t, std::span<const double> x);
  /// The extrapolation to time t of the last min(order, states - 1) + 1 states into out;
  /// false (out untouched) when fewer than two states are kept or the order is 0.
  bool predict(double t, std::span<double> out) const;
  /// States kept (at most order + 1), oldest first: for checkpoints.
  int size() const { return count_; }
  double time(int k) const { return t_[slot(k)]; }
  const std::vector<double>& state(int k) const { return x_[slot(k)]; }

 private:
  int slot(int k) const { return (head_ + 3 - count_ + 1 + k) % 3; }
  int order_;
  int count_ = 0;
  int head_ = 2;  // slot of the newest state
  double t_[3] = {0, 0, 0};
  std::vector<double> x_[3];
};

}  // namespace ppm::solver
