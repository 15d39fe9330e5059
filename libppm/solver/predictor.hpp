// The initial guess of a Newton: the last accepted solutions extrapolated
// in time (Lagrange through up to three of them; docs/numerics.md, "Predictor"). Smooth
// loading makes the extrapolated state equilibrated to within the Newton tolerance, so a
// step needs no tangent and no linear solve; Newton::solve() keeps it only when its
// residual is smaller than that of the plain start.
#pragma once

#include <cstdint>
#include <functional>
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

/// Secant memory of a sequence of similar nonlinear solves (the time steps of one stage):
/// pairs (s_j, y_j) with s_j = x_end - x_start of an earlier converged solve and y_j =
/// R(x_end) - R(x_start) ~ J s_j, both free of cost (Newton has the two residuals). Under
/// smooth loading the error of the polynomial predictor changes slowly from step to step,
/// so the span of the last few corrections s_j holds most of the next one: correct()
/// moves a start x by S c with c = argmin |R(x) + Y c| (a multisecant least-squares step,
/// no linear solve), and Newton keeps the result only when its residual is smaller
/// (docs/numerics.md, "Predictor"). The pairs stay valid while the Jacobian changes
/// little: the owner clears them when it jumps (bonds broke, a new step size in a stage
/// whose Jacobian holds 1/dt).
class SecantMemory {
 public:
  explicit SecantMemory(int capacity = 0) : capacity_(capacity < 0 ? 0 : capacity) {}
  int capacity() const { return capacity_; }
  int size() const { return static_cast<int>(s_.size()); }
  void clear() {
    s_.clear();
    y_.clear();
  }
  /// Adds a pair (copied; the oldest goes beyond the capacity). Entries flagged in
  /// `constrained` are stored as zero. Pairs of a different length clear the memory first.
  void push(std::span<const double> s, std::span<const double> y,
            std::span<const std::uint8_t> constrained);
  /// x += S c, c = argmin |r + Y c| over the unconstrained entries (pairs whose y adds
  /// less than 1e-8 of its norm to the span of the others are skipped). False (x
  /// untouched) when there is nothing to correct with.
  /// `dot` (when given) is the inner product the least squares use, for distributed
  /// vectors: the sum over the owned, unconstrained entries of every rank; by default the
  /// sum over the unconstrained entries.
  using Dot = std::function<double(std::span<const double>, std::span<const double>)>;
  bool correct(std::span<double> x, std::span<const double> r,
               std::span<const std::uint8_t> constrained, const Dot& dot = {}) const;
  /// For checkpoints: pair k, oldest first.
  const std::vector<double>& s(int k) const { return s_[static_cast<std::size_t>(k)]; }
  const std::vector<double>& y(int k) const { return y_[static_cast<std::size_t>(k)]; }

 private:
  int capacity_;
  std::vector<std::vector<double>> s_, y_;
  // correct()'s workspace (Q's columns, R, the used pairs, c): no allocation per call once
  // sized, so one object serves one caller at a time.
  mutable std::vector<std::vector<double>> q_;
  mutable std::vector<double> rr_, c_;
  mutable std::vector<int> used_;
};

}  // namespace ppm::solver
