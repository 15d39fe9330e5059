// Expressions of t, x, y, z in boundary values ("2.35e-8*t"), parsed once at load time.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

namespace ppm {

/// Syntax error in an expression: `position` is the 0-based character offset.
class ExpressionError : public std::runtime_error {
 public:
  ExpressionError(std::size_t position, const std::string& message)
      : std::runtime_error(message), position_(position) {}
  std::size_t position() const { return position_; }

 private:
  std::size_t position_;
};

/// A parsed scalar expression. Grammar (recursive descent): numbers (1, 2.5, 1e-3),
/// variables t x y z, constants pi e, + - * / ^ (right-assoc), unary -, parentheses,
/// functions sin cos tan exp log sqrt abs min(a,b) max(a,b) step(a) (Heaviside,
/// step(0) = 1) ramp(a) (= max(a, 0)). Evaluation is a flat postfix program, no
/// allocation. Copyable value type.
class Expression {
 public:
  Expression();  ///< the constant 0
  static Expression parse(std::string_view text);  ///< throws ExpressionError
  static Expression constant(double value);

  double operator()(double t, double x = 0, double y = 0, double z = 0) const;
  bool depends_on_time() const;
  bool depends_on_space() const;
  bool is_constant() const { return !depends_on_time() && !depends_on_space(); }
  const std::string& text() const;

 private:
  struct Program;
  std::shared_ptr<const Program> program_;
};

}  // namespace ppm
