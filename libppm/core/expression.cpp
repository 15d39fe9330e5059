// Expressions of t, x, y, z: recursive-descent parser to a flat postfix program and a
// stack evaluator with a fixed-size stack (no allocation per evaluation).
#include "core/expression.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace ppm {

namespace {

enum class Op : std::uint8_t {
  constant,
  var_t,
  var_x,
  var_y,
  var_z,
  neg,
  add,
  sub,
  mul,
  div,
  pow,
  sin,
  cos,
  tan,
  exp,
  log,
  sqrt,
  abs,
  min,
  max,
  step,
  ramp,
};

struct Instruction {
  Op op;
  double value;  ///< only for Op::constant
};

/// Evaluation stack depth a program may need; deeper expressions are rejected at parse
/// time so that evaluation runs on a fixed array.
constexpr int kMaxStack = 64;

struct FunctionInfo {
  const char* name;
  Op op;
  int arity;
};

constexpr std::array<FunctionInfo, 11> kFunctions{{
    {"sin", Op::sin, 1},
    {"cos", Op::cos, 1},
    {"tan", Op::tan, 1},
    {"exp", Op::exp, 1},
    {"log", Op::log, 1},
    {"sqrt", Op::sqrt, 1},
    {"abs", Op::abs, 1},
    {"min", Op::min, 2},
    {"max", Op::max, 2},
    {"step", Op::step, 1},
    {"ramp", Op::ramp, 1},
}};

/// Levenshtein distance, for did-you-mean hints.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  // Optimal-string-alignment distance: insertions, deletions, substitutions and
  // transpositions of neighbours ("setp" -> "step") each cost 1.
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::size_t> d((n + 1) * (m + 1));
  const auto at = [m](std::size_t i, std::size_t j) { return i * (m + 1) + j; };
  for (std::size_t i = 0; i <= n; ++i) d[at(i, 0)] = i;
  for (std::size_t j = 0; j <= m; ++j) d[at(0, j)] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[at(i, j)] =
          std::min({d[at(i - 1, j)] + 1, d[at(i, j - 1)] + 1, d[at(i - 1, j - 1)] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[at(i, j)] = std::min(d[at(i, j)], d[at(i - 2, j - 2)] + 1);
    }
  return d[at(n, m)];
}

std::string format_number(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

bool is_ident_start(char c) {
  return std::isalpha(static_cast<unsigned char>(c)) || c == '_';
}
bool is_ident_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
}
bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

class Parser {
 public:
  explicit Parser(std::string_view text) : text_(text) {}

  std::vector<Instruction> run() {
    skip_space();
    if (pos_ >= text_.size()) throw ExpressionError(pos_, "empty expression at " + at(pos_));
    expression();
    skip_space();
    if (pos_ < text_.size()) unexpected();
    return std::move(code_);
  }

  bool uses_time = false;
  bool uses_space = false;

 private:
  static std::string at(std::size_t p) { return std::to_string(p); }

  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  char peek() {
    skip_space();
    return pos_ < text_.size() ? text_[pos_] : '\0';
  }

  [[noreturn]] void unexpected() {
    skip_space();
    if (pos_ >= text_.size())
      throw ExpressionError(pos_, "unexpected end of expression at " + at(pos_));
    // Name the whole offending token (a number or a name), else the single character.
    std::size_t end = pos_ + 1;
    if (is_ident_start(text_[pos_])) {
      while (end < text_.size() && is_ident_char(text_[end])) ++end;
    } else if (is_digit(text_[pos_]) || text_[pos_] == '.') {
      while (end < text_.size() && (is_digit(text_[end]) || text_[end] == '.')) ++end;
    }
    throw ExpressionError(
        pos_, "unexpected '" + std::string(text_.substr(pos_, end - pos_)) + "' at " + at(pos_));
  }

  void emit(Op op, double value = 0.0) { code_.push_back({op, value}); }

  // expr := term (('+' | '-') term)*
  void expression() {
    // Bounds the parser's own recursion (parentheses, calls), before the stack check.
    if (++nesting_ > 2 * kMaxStack)
      throw ExpressionError(pos_, "expression nested too deeply at " + at(pos_));
    term();
    for (char c = peek(); c == '+' || c == '-'; c = peek()) {
      ++pos_;
      term();
      emit(c == '+' ? Op::add : Op::sub);
    }
    --nesting_;
  }

  // term := unary (('*' | '/') unary)*
  void term() {
    unary();
    for (char c = peek(); c == '*' || c == '/'; c = peek()) {
      ++pos_;
      unary();
      emit(c == '*' ? Op::mul : Op::div);
    }
  }

  // unary := ('-' | '+') unary | power. Unary minus binds looser than ^: -2^2 = -4.
  void unary() {
    const char c = peek();
    if (c == '-' || c == '+') {
      ++pos_;
      if (++nesting_ > 2 * kMaxStack)
        throw ExpressionError(pos_, "expression nested too deeply at " + at(pos_));
      unary();
      --nesting_;
      if (c == '-') emit(Op::neg);
      return;
    }
    power();
  }

  // power := primary ['^' unary]   (right-associative: 2^3^2 = 2^9; 2^-1 = 0.5)
  void power() {
    primary();
    if (peek() == '^') {
      ++pos_;
      unary();
      emit(Op::pow);
    }
  }

  void primary() {
    const char c = peek();
    const std::size_t start = pos_;
    if (is_digit(c) || (c == '.' && pos_ + 1 < text_.size() && is_digit(text_[pos_ + 1]))) {
      number();
      return;
    }
    if (c == '(') {
      ++pos_;
      expression();
      if (peek() != ')') {
        if (pos_ >= text_.size())
          throw ExpressionError(
              pos_, "missing ')' for '(' at " + at(start) + " before end at " + at(pos_));
        unexpected();
      }
      ++pos_;
      return;
    }
    if (is_ident_start(c)) {
      name(start);
      return;
    }
    unexpected();
  }

  void number() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && is_digit(text_[pos_])) ++pos_;
    if (pos_ < text_.size() && text_[pos_] == '.') {
      ++pos_;
      while (pos_ < text_.size() && is_digit(text_[pos_])) ++pos_;
    }
    // Exponent only when digits follow ("2e" stays the number 2 followed by the name e).
    if (pos_ < text_.size() && (text_[pos_] == 'e' || text_[pos_] == 'E')) {
      std::size_t q = pos_ + 1;
      if (q < text_.size() && (text_[q] == '+' || text_[q] == '-')) ++q;
      if (q < text_.size() && is_digit(text_[q])) {
        pos_ = q;
        while (pos_ < text_.size() && is_digit(text_[pos_])) ++pos_;
      }
    }
    double value = 0.0;
    const auto res = std::from_chars(text_.data() + start, text_.data() + pos_, value);
    if (res.ec != std::errc() || !std::isfinite(value))
      throw ExpressionError(start, "number '" + std::string(text_.substr(start, pos_ - start)) +
                                       "' out of range at " + at(start));
    emit(Op::constant, value);
  }

  void name(std::size_t start) {
    while (pos_ < text_.size() && is_ident_char(text_[pos_])) ++pos_;
    const std::string id(text_.substr(start, pos_ - start));
    const bool call = peek() == '(';
    const FunctionInfo* fn = nullptr;
    for (const auto& f : kFunctions)
      if (id == f.name) fn = &f;

    if (!call) {
      if (id == "t") {
        uses_time = true;
        emit(Op::var_t);
      } else if (id == "x" || id == "y" || id == "z") {
        uses_space = true;
        emit(id == "x" ? Op::var_x : id == "y" ? Op::var_y : Op::var_z);
      } else if (id == "pi") {
        emit(Op::constant, 3.14159265358979323846);
      } else if (id == "e") {
        emit(Op::constant, 2.71828182845904523536);
      } else if (fn != nullptr) {
        throw ExpressionError(start, "function '" + id + "' needs '(' after it at " + at(pos_));
      } else {
        throw ExpressionError(start, "unknown variable '" + id + "'" +
                                         hint(id, {"t", "x", "y", "z", "pi", "e"}) +
                                         " (variables: t x y z, constants: pi e)");
      }
      return;
    }
    if (fn == nullptr) {
      if (id == "t" || id == "x" || id == "y" || id == "z" || id == "pi" || id == "e")
        throw ExpressionError(start, "'" + id +
                                         "' is not a function (no implicit "
                                         "multiplication: write '" +
                                         id + "*(...)')");
      std::vector<std::string> names;
      for (const auto& f : kFunctions) names.emplace_back(f.name);
      throw ExpressionError(start, "unknown function '" + id + "'" + hint(id, names));
    }
    ++pos_;  // '('
    int args = 0;
    if (peek() != ')') {
      expression();
      ++args;
      while (peek() == ',') {
        ++pos_;
        expression();
        ++args;
      }
    }
    if (peek() != ')') unexpected();
    ++pos_;
    if (args != fn->arity)
      throw ExpressionError(start, "function '" + id + "' takes " + std::to_string(fn->arity) +
                                       (fn->arity == 1 ? " argument" : " arguments") + ", got " +
                                       std::to_string(args));
    emit(fn->op);
  }

  /// " (did you mean 'x'?)" when one name is close, else "".
  static std::string hint(const std::string& id, const std::vector<std::string>& names) {
    if (id.size() < 2) return "";
    std::string best;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    for (const auto& n : names) {
      const std::size_t d = edit_distance(id, n);
      if (d < best_d) {
        best_d = d;
        best = n;
      }
    }
    const std::size_t limit = id.size() <= 3 ? 1 : 2;
    return best_d <= limit ? " (did you mean '" + best + "'?)" : "";
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  int nesting_ = 0;
  std::vector<Instruction> code_;
};

/// Stack depth the program reaches; every instruction's effect is known statically.
int stack_depth(const std::vector<Instruction>& code) {
  int depth = 0, max_depth = 0;
  for (const auto& in : code) {
    switch (in.op) {
      case Op::constant:
      case Op::var_t:
      case Op::var_x:
      case Op::var_y:
      case Op::var_z:
        ++depth;
        break;
      case Op::add:
      case Op::sub:
      case Op::mul:
      case Op::div:
      case Op::pow:
      case Op::min:
      case Op::max:
        --depth;
        break;
      default:
        break;
    }
    max_depth = std::max(max_depth, depth);
  }
  return max_depth;
}

}  // namespace

struct Expression::Program {
  std::vector<Instruction> code;
  bool time = false;
  bool space = false;
  std::string text;

  double run(double t, double x, double y, double z) const {
    // Fixed stack, depth checked at parse time; every program leaves one value in s[0].
    std::array<double, kMaxStack> s;
    s[0] = 0.0;
    int top = -1;
    for (const auto& in : code) {
      switch (in.op) {
        case Op::constant:
          s[++top] = in.value;
          break;
        case Op::var_t:
          s[++top] = t;
          break;
        case Op::var_x:
          s[++top] = x;
          break;
        case Op::var_y:
          s[++top] = y;
          break;
        case Op::var_z:
          s[++top] = z;
          break;
        case Op::neg:
          s[top] = -s[top];
          break;
        case Op::add:
          --top;
          s[top] += s[top + 1];
          break;
        case Op::sub:
          --top;
          s[top] -= s[top + 1];
          break;
        case Op::mul:
          --top;
          s[top] *= s[top + 1];
          break;
        case Op::div:
          --top;
          s[top] /= s[top + 1];
          break;
        case Op::pow:
          --top;
          s[top] = std::pow(s[top], s[top + 1]);
          break;
        case Op::min:
          --top;
          s[top] = std::min(s[top], s[top + 1]);
          break;
        case Op::max:
          --top;
          s[top] = std::max(s[top], s[top + 1]);
          break;
        case Op::sin:
          s[top] = std::sin(s[top]);
          break;
        case Op::cos:
          s[top] = std::cos(s[top]);
          break;
        case Op::tan:
          s[top] = std::tan(s[top]);
          break;
        case Op::exp:
          s[top] = std::exp(s[top]);
          break;
        case Op::log:
          s[top] = std::log(s[top]);
          break;
        case Op::sqrt:
          s[top] = std::sqrt(s[top]);
          break;
        case Op::abs:
          s[top] = std::abs(s[top]);
          break;
        case Op::step:
          s[top] = s[top] >= 0.0 ? 1.0 : 0.0;
          break;
        case Op::ramp:
          s[top] = std::max(s[top], 0.0);
          break;
      }
    }
    return s[0];
  }
};

Expression::Expression() {
  // One shared program for every default-constructed (zero) expression.
  static const std::shared_ptr<const Program> zero = std::make_shared<const Program>(
      Program{{Instruction{Op::constant, 0.0}}, false, false, format_number(0.0)});
  program_ = zero;
}

Expression Expression::constant(double value) {
  auto p = std::make_shared<Program>();
  p->code.push_back({Op::constant, value});
  p->text = format_number(value);
  Expression e;
  e.program_ = std::move(p);
  return e;
}

Expression Expression::parse(std::string_view text) {
  Parser parser(text);
  auto p = std::make_shared<Program>();
  p->code = parser.run();
  p->time = parser.uses_time;
  p->space = parser.uses_space;
  p->text = std::string(text);
  if (stack_depth(p->code) > kMaxStack)
    throw ExpressionError(0, "expression nested too deeply (evaluation stack limit " +
                                 std::to_string(kMaxStack) + ")");
  // Fold a constant expression into one instruction; its text stays as written.
  if (!p->time && !p->space) {
    const double v = p->run(0, 0, 0, 0);
    p->code.assign(1, Instruction{Op::constant, v});
  }
  Expression e;
  e.program_ = std::move(p);
  return e;
}

double Expression::operator()(double t, double x, double y, double z) const {
  return program_->run(t, x, y, z);
}

bool Expression::depends_on_time() const {
  return program_->time;
}
bool Expression::depends_on_space() const {
  return program_->space;
}
const std::string& Expression::text() const {
  return program_->text;
}

}  // namespace ppm
