#include "io/scene_schema.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

namespace ppm::io::scene_detail {

std::size_t edit_distance(const std::string& a, const std::string& b) {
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

std::string suggestion(const std::string& name, const std::vector<std::string>& candidates,
                       bool list_all) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& n : candidates) {
    const std::size_t d = edit_distance(name, n);
    if (d < best_d) {
      best_d = d;
      best = n;
    }
  }
  // Close means at most a third of the longer name edited (at least one edit allowed),
  // or one name is a prefix of the other (`bulk` for `bulk_modulus`).
  const std::size_t longer = std::max(name.size(), best.size());
  const bool prefix = !name.empty() && !best.empty() &&
                      (best.rfind(name, 0) == 0 || name.rfind(best, 0) == 0) &&
                      std::min(name.size(), best.size()) >= 3;
  if (!best.empty() && (best_d <= std::max<std::size_t>(1, longer / 3) || prefix))
    return " (did you mean '" + best + "'?)";
  if (!list_all || candidates.empty()) return "";
  std::string out = "; valid keys: ";
  for (std::size_t i = 0; i < candidates.size(); ++i) out += (i ? ", " : "") + candidates[i];
  return out;
}

std::string format_number(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return "nothing";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a mapping";
  }
  return "nothing";
}

namespace {
Diagnostic make(const std::string& file, const YAML::Mark& m, const std::string& key,
                const std::string& message) {
  const bool known = m.line >= 0 && m.pos >= 0;
  return Diagnostic{file, known ? m.line + 1 : 0, known ? m.column + 1 : 0, key, message};
}
}  // namespace

void Context::error(const YAML::Mark& m, const std::string& key, const std::string& message) {
  errors.push_back(make(file, m, key, message));
}

void Context::warn(const YAML::Mark& m, const std::string& key, const std::string& message) {
  warnings.emplace_back(make(file, m, key, message), static_cast<int>(warnings.size()));
}

YAML::Mark Context::mark(const std::string& path) const {
  std::string p = path;
  while (!p.empty()) {
    const auto it = keys.find(p);
    if (it != keys.end()) return it->second;
    const auto cut = p.find_last_of(".[");
    if (cut == std::string::npos) break;
    p.resize(cut);
  }
  return YAML::Mark::null_mark();
}

std::string child_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string item_path(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

bool expect_sequence(Context& c, const Value& v) {
  if (v.node.IsSequence()) return true;
  c.error(v.mark(), v.path, "expected a list, got " + describe(v.node));
  return false;
}

bool expect_mapping(Context& c, const Value& v) {
  if (v.node.IsMap()) return true;
  c.error(v.mark(), v.path, "expected a mapping (key: value, ...), got " + describe(v.node));
  return false;
}

std::optional<double> read_number(Context& c, const Value& v) {
  double x = 0.0;
  if (!v.node.IsScalar() || !YAML::convert<double>::decode(v.node, x)) {
    c.error(v.mark(), v.path, "expected a number, got " + describe(v.node));
    return std::nullopt;
  }
  if (!std::isfinite(x)) {
    c.error(v.mark(), v.path, "expected a finite number, got " + describe(v.node));
    return std::nullopt;
  }
  return x;
}

std::optional<int> read_integer(Context& c, const Value& v) {
  int x = 0;
  if (v.node.IsScalar() && YAML::convert<int>::decode(v.node, x)) return x;
  c.error(v.mark(), v.path, "expected an integer, got " + describe(v.node));
  return std::nullopt;
}

std::optional<bool> read_bool(Context& c, const Value& v) {
  bool x = false;
  if (v.node.IsScalar() && YAML::convert<bool>::decode(v.node, x)) return x;
  c.error(v.mark(), v.path, "expected true or false, got " + describe(v.node));
  return std::nullopt;
}

std::optional<std::string> read_string(Context& c, const Value& v) {
  if (v.node.IsScalar() && !v.node.Scalar().empty()) return v.node.Scalar();
  c.error(v.mark(), v.path, "expected a name, got " + describe(v.node));
  return std::nullopt;
}

std::optional<Vec3> read_point(Context& c, const Value& v) {
  if (!v.node.IsSequence()) {
    c.error(v.mark(), v.path,
            "expected a list of " +
                (c.dimension ? std::to_string(c.dimension) : std::string("2 or 3")) +
                " numbers, got " + describe(v.node));
    return std::nullopt;
  }
  const std::size_t n = v.node.size();
  const bool ok_len = c.dimension ? n == static_cast<std::size_t>(c.dimension) : (n == 2 || n == 3);
  if (!ok_len) {
    c.error(v.mark(), v.path,
            "expected " + (c.dimension ? std::to_string(c.dimension) : std::string("2 or 3")) +
                " coordinates (dimension " + std::to_string(c.dimension) + "), got " +
                std::to_string(n));
    return std::nullopt;
  }
  Vec3 p{0, 0, 0};
  bool ok = true;
  for (std::size_t i = 0; i < n; ++i) {
    const YAML::Node e = v.node[i];
    const auto x = read_number(c, Value{e, v.mark(), item_path(v.path, i)});
    if (x)
      p[i] = *x;
    else
      ok = false;
  }
  if (!ok) return std::nullopt;
  return p;
}

std::optional<std::vector<Vec3>> read_points(Context& c, const Value& v, std::size_t min_count) {
  if (!expect_sequence(c, v)) return std::nullopt;
  if (v.node.size() < min_count) {
    c.error(v.mark(), v.path,
            "expected at least " + std::to_string(min_count) + " points, got " +
                std::to_string(v.node.size()));
    return std::nullopt;
  }
  std::vector<Vec3> out;
  bool ok = true;
  for (std::size_t i = 0; i < v.node.size(); ++i) {
    const YAML::Node e = v.node[i];
    const auto p = read_point(c, Value{e, e.Mark(), item_path(v.path, i)});
    if (p)
      out.push_back(*p);
    else
      ok = false;
  }
  if (!ok) return std::nullopt;
  return out;
}

std::optional<std::vector<std::string>> read_strings(Context& c, const Value& v) {
  // A single name is accepted where a list of names is expected.
  if (v.node.IsScalar()) {
    if (auto s = read_string(c, v)) return std::vector<std::string>{*s};
    return std::nullopt;
  }
  if (!v.node.IsSequence()) {
    c.error(v.mark(), v.path, "expected a list of names, got " + describe(v.node));
    return std::nullopt;
  }
  std::vector<std::string> out;
  bool ok = true;
  for (std::size_t i = 0; i < v.node.size(); ++i) {
    const YAML::Node e = v.node[i];
    const auto s = read_string(c, Value{e, e.Mark(), item_path(v.path, i)});
    if (s)
      out.push_back(*s);
    else
      ok = false;
  }
  if (!ok) return std::nullopt;
  return out;
}

std::optional<Expression> read_expression(Context& c, const Value& v) {
  if (!v.node.IsScalar() || v.node.Scalar().empty()) {
    c.error(v.mark(), v.path,
            "expected a number or an expression in t, x, y, z, got " + describe(v.node));
    return std::nullopt;
  }
  const std::string& s = v.node.Scalar();
  // A plain scalar that reads as a number is a constant (exactly that double).
  double x = 0.0;
  if (v.node.Tag() != "!" && YAML::convert<double>::decode(v.node, x)) {
    if (!std::isfinite(x)) {
      c.error(v.mark(), v.path, "expected a finite number, got " + describe(v.node));
      return std::nullopt;
    }
    return Expression::constant(x);
  }
  try {
    return Expression::parse(s);
  } catch (const ExpressionError& e) {
    YAML::Mark m = v.mark();
    // Column of the character inside the value: the quote (tag "!") shifts by one.
    // Only where the scalar sits on one line (plain or quoted flow scalar).
    if (m.line >= 0 && s.find('\n') == std::string::npos) {
      m.column += static_cast<int>(e.position()) + (v.node.Tag() == "!" ? 1 : 0);
    }
    c.error(m, v.path, "in expression \"" + s + "\": " + e.what());
    return std::nullopt;
  }
}

std::vector<Entry> mapping_entries(Context& c, const Value& v) {
  std::vector<Entry> out;
  for (auto it = v.node.begin(); it != v.node.end(); ++it) {
    const YAML::Node k = it->first;
    if (!k.IsScalar()) {
      c.error(k.Mark(), v.path, "expected a name as key, got " + describe(k));
      continue;
    }
    const std::string key = k.Scalar();
    for (const auto& e : out)
      if (e.key == key) {
        c.error(k.Mark(), child_path(v.path, key),
                "duplicate key '" + key + "' (first at line " +
                    std::to_string(e.key_node.Mark().line + 1) + ")");
      }
    out.push_back(Entry{key, k, it->second});
  }
  return out;
}

void emit_number(YAML::Emitter& out, double v) {
  out << format_number(v);
}

void emit_point(YAML::Emitter& out, const Vec3& p, int dim) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < (dim ? dim : 3); ++i) emit_number(out, p[i]);
  out << YAML::EndSeq;
}

void emit_points(YAML::Emitter& out, const std::vector<Vec3>& ps, int dim) {
  out << YAML::Flow << YAML::BeginSeq;
  for (const auto& p : ps) emit_point(out, p, dim);
  out << YAML::EndSeq;
}

void emit_strings(YAML::Emitter& out, const std::vector<std::string>& s) {
  out << YAML::Flow << YAML::BeginSeq;
  for (const auto& x : s) out << x;
  out << YAML::EndSeq;
}

void emit_expression(YAML::Emitter& out, const Expression& e) {
  if (e.is_constant())
    emit_number(out, e(0.0));
  else
    out << YAML::DoubleQuoted << e.text();
}

Check positive() {
  return [](double v) -> std::optional<std::string> {
    if (v > 0) return std::nullopt;
    return "must be > 0, got " + format_number(v);
  };
}

Check nonnegative() {
  return [](double v) -> std::optional<std::string> {
    if (v >= 0) return std::nullopt;
    return "must be >= 0, got " + format_number(v);
  };
}

Check at_least(double lo) {
  return [lo](double v) -> std::optional<std::string> {
    if (v >= lo) return std::nullopt;
    return "must be >= " + format_number(lo) + ", got " + format_number(v);
  };
}

Check greater_than(double lo) {
  return [lo](double v) -> std::optional<std::string> {
    if (v > lo) return std::nullopt;
    return "must be > " + format_number(lo) + ", got " + format_number(v);
  };
}

Check in_range(double lo, double hi, bool lo_closed, bool hi_closed) {
  return [=](double v) -> std::optional<std::string> {
    const bool ok = (lo_closed ? v >= lo : v > lo) && (hi_closed ? v <= hi : v < hi);
    if (ok) return std::nullopt;
    return std::string("must be in ") + (lo_closed ? "[" : "(") + format_number(lo) + ", " +
           format_number(hi) + (hi_closed ? "]" : ")") + ", got " + format_number(v);
  };
}

Warn magnitude(double lo, double hi, std::string quantity) {
  return [=](double v) -> std::optional<std::string> {
    if (v == 0.0 || (std::abs(v) >= lo && std::abs(v) <= hi)) return std::nullopt;
    return format_number(v) + " is unusual for " + quantity + " (expected " + format_number(lo) +
           " to " + format_number(hi) + " in SI units); check the units";
  };
}

}  // namespace ppm::io::scene_detail
