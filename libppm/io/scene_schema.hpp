// Table-driven reading and writing of the scene file's YAML (internal to io/scene*.cpp).
//
// Each section of the scene is a Schema<T>: an ordered list of Field<T>, one per key,
// each with a reader (type and range checks, writing into T) and an emitter (writing
// the resolved value back as YAML). A capability adds a key by adding one Field to the
// table of its section; the engine here handles unknown keys (with a did-you-mean
// hint), duplicate keys, wrong types and missing required keys, and records every
// diagnostic without stopping. Fields are read in table order (not file order), so a
// field may depend on one read before it (a material's `model` before its moduli).
#pragma once

#include <yaml-cpp/yaml.h>

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/expression.hpp"
#include "core/types.hpp"

namespace ppm::io::scene_detail {

/// Levenshtein distance.
std::size_t edit_distance(const std::string& a, const std::string& b);
/// " (did you mean 'x'?)" when one candidate is close to `name`, else "; valid: a, b, ..."
/// (or "" when `list_all` is false and nothing is close).
std::string suggestion(const std::string& name, const std::vector<std::string>& candidates,
                       bool list_all = true);
/// Shortest decimal text that reads back to the same double (std::to_chars).
std::string format_number(double v);
/// "a string 'abc'", "a list", "a mapping", "nothing".
std::string describe(const YAML::Node& node);

/// Everything collected while reading one scene.
struct Context {
  std::string file;
  int dimension = 0;  ///< 2 or 3 once known; 0 accepts either length for points
  std::vector<Diagnostic> errors;
  std::vector<std::pair<Diagnostic, int>> warnings;  ///< with insertion order
  /// Mark of every key present in the file, by dotted path ("time.newmark.beta1").
  std::map<std::string, YAML::Mark> keys;
  /// Values read for keys that have no field of their own in the target (aliases such
  /// as young_modulus), by dotted path, for the cross-key step that converts them.
  std::map<std::string, double> numbers;

  void error(const YAML::Mark& m, const std::string& key, const std::string& message);
  void warn(const YAML::Mark& m, const std::string& key, const std::string& message);
  bool has(const std::string& path) const { return keys.count(path) != 0; }
  /// Mark of `path`, or of its nearest present parent, or a null mark.
  YAML::Mark mark(const std::string& path) const;
};

/// A value in the file: its node, the mark of its key, and its dotted path.
struct Value {
  YAML::Node node;
  YAML::Mark key_mark;
  std::string path;
  /// Where to report a problem with this value: the value's own mark, or for a missing
  /// value (`key:` with nothing after it, whose mark points at the next token) the key's.
  YAML::Mark mark() const { return node.IsNull() ? key_mark : node.Mark(); }
};

std::string child_path(const std::string& parent, const std::string& key);
std::string item_path(const std::string& parent, std::size_t index);

// ------------------------------------------------------------------ scalar readers
/// Each returns nullopt (after recording a diagnostic) when the value is unusable.
std::optional<double> read_number(Context& c, const Value& v);
std::optional<int> read_integer(Context& c, const Value& v);
std::optional<bool> read_bool(Context& c, const Value& v);
std::optional<std::string> read_string(Context& c, const Value& v);
/// A point/vector of `c.dimension` numbers (z = 0 in 2D).
std::optional<Vec3> read_point(Context& c, const Value& v);
std::optional<std::vector<Vec3>> read_points(Context& c, const Value& v, std::size_t min_count);
std::optional<std::vector<std::string>> read_strings(Context& c, const Value& v);
/// A number, or a string parsed as an Expression; syntax errors are reported at the
/// column of the offending character inside the value.
std::optional<Expression> read_expression(Context& c, const Value& v);
/// Whether `v` is a sequence; records "expected a list" otherwise.
bool expect_sequence(Context& c, const Value& v);
bool expect_mapping(Context& c, const Value& v);

// ------------------------------------------------------------------ emit helpers
void emit_number(YAML::Emitter& out, double v);
void emit_point(YAML::Emitter& out, const Vec3& p, int dim);
void emit_points(YAML::Emitter& out, const std::vector<Vec3>& ps, int dim);
void emit_strings(YAML::Emitter& out, const std::vector<std::string>& s);
void emit_expression(YAML::Emitter& out, const Expression& e);

// ------------------------------------------------------------------ range checks
/// A check returns an error message for a bad value, or nullopt.
using Check = std::function<std::optional<std::string>(double)>;
Check positive();
Check nonnegative();
Check at_least(double lo);
Check greater_than(double lo);
/// lo <= v < hi, lo <= v <= hi, ... as the flags say.
Check in_range(double lo, double hi, bool lo_closed, bool hi_closed);
/// Off-by-orders-of-magnitude warnings: message when v < lo or v > hi.
using Warn = std::function<std::optional<std::string>(double)>;
Warn magnitude(double lo, double hi, std::string quantity);

// ------------------------------------------------------------------ the table
/// Options on scalar fields (a designated-initializer aggregate).
struct Opts {
  bool required = false;
  Check check = nullptr;
  Warn warn = nullptr;
};

/// One key of a section whose target is T.
template <class T>
struct Field {
  std::string key;
  bool required = false;
  std::function<void(Context&, const Value&, T&)> read;
  std::function<void(YAML::Emitter&, const T&, int dim)> emit;  ///< null: never emitted (alias)
  std::function<bool(const T&)> emitted = nullptr;              ///< null: always emitted
};

template <class T>
using Schema = std::vector<Field<T>>;

template <class T>
std::vector<std::string> key_names(const Schema<T>& schema) {
  std::vector<std::string> out;
  for (const auto& f : schema) out.push_back(f.key);
  return out;
}

/// The entries of a mapping in file order: reports duplicate keys and non-string keys.
struct Entry {
  std::string key;
  YAML::Node key_node;
  YAML::Node value;
};
std::vector<Entry> mapping_entries(Context& c, const Value& v);

/// Reads a mapping with `schema` into `target`: unknown keys (did-you-mean over the
/// table's keys), duplicates, required keys that are missing (reported at the mapping).
template <class T>
void read_section(Context& c, const Value& v, const Schema<T>& schema, T& target) {
  if (!expect_mapping(c, v)) return;
  const std::vector<Entry> entries = mapping_entries(c, v);
  const std::vector<std::string> names = key_names(schema);
  for (const auto& e : entries) {
    bool known = false;
    for (const auto& n : names) known = known || n == e.key;
    if (!known)
      c.error(e.key_node.Mark(), child_path(v.path, e.key),
              "unknown key '" + e.key + "'" + suggestion(e.key, names));
  }
  for (const auto& f : schema) {
    const Entry* found = nullptr;
    for (const auto& e : entries)
      if (e.key == f.key) found = &e;  // the last one of duplicates (already reported)
    const std::string path = child_path(v.path, f.key);
    if (found == nullptr) {
      if (f.required)
        c.error(v.key_mark.line >= 0 ? v.key_mark : v.node.Mark(), path,
                "missing required key '" + f.key + "'");
      continue;
    }
    c.keys[path] = found->key_node.Mark();
    f.read(c, Value{found->value, found->key_node.Mark(), path}, target);
  }
}

template <class T>
void emit_section(YAML::Emitter& out, const Schema<T>& schema, const T& source, int dim) {
  out << YAML::BeginMap;
  for (const auto& f : schema) {
    if (!f.emit || (f.emitted && !f.emitted(source))) continue;
    out << YAML::Key << f.key << YAML::Value;
    f.emit(out, source, dim);
  }
  out << YAML::EndMap;
}

// Field builders. `get` is a generic lambda `[](auto& t) -> auto& { return t.member; }`
// giving the target (const or not) inside T.

template <class T, class Get>
Field<T> number(std::string key, Get get, Opts o = {}) {
  return {std::move(key), o.required,
          [get, o](Context& c, const Value& v, T& t) {
            const auto x = read_number(c, v);
            if (!x) return;
            if (o.check)
              if (auto msg = o.check(*x)) c.error(v.mark(), v.path, *msg);
            if (o.warn)
              if (auto msg = o.warn(*x)) c.warn(v.mark(), v.path, *msg);
            get(t) = *x;
          },
          [get](YAML::Emitter& out, const T& t, int) { emit_number(out, get(t)); }};
}

/// std::optional<double> target: emitted only when set.
template <class T, class Get>
Field<T> optional_number(std::string key, Get get, Opts o = {}) {
  Field<T> f{std::move(key), o.required,
             [get, o](Context& c, const Value& v, T& t) {
               const auto x = read_number(c, v);
               if (!x) return;
               if (o.check)
                 if (auto msg = o.check(*x)) c.error(v.mark(), v.path, *msg);
               if (o.warn)
                 if (auto msg = o.warn(*x)) c.warn(v.mark(), v.path, *msg);
               get(t) = *x;
             },
             [get](YAML::Emitter& out, const T& t, int) { emit_number(out, *get(t)); }};
  f.emitted = [get](const T& t) { return get(t).has_value(); };
  return f;
}

template <class T, class Get>
Field<T> integer(std::string key, Get get, Opts o = {}) {
  return {std::move(key), o.required,
          [get, o](Context& c, const Value& v, T& t) {
            const auto x = read_integer(c, v);
            if (!x) return;
            if (o.check)
              if (auto msg = o.check(*x)) c.error(v.mark(), v.path, *msg);
            get(t) = *x;
          },
          [get](YAML::Emitter& out, const T& t, int) { out << get(t); }};
}

template <class T, class Get>
Field<T> boolean(std::string key, Get get) {
  return {std::move(key), false,
          [get](Context& c, const Value& v, T& t) {
            if (const auto x = read_bool(c, v)) get(t) = *x;
          },
          [get](YAML::Emitter& out, const T& t, int) { out << (get(t) ? "true" : "false"); }};
}

/// A non-empty string; emitted unless empty.
template <class T, class Get>
Field<T> text(std::string key, Get get, Opts o = {}) {
  Field<T> f{std::move(key), o.required,
             [get](Context& c, const Value& v, T& t) {
               if (const auto x = read_string(c, v)) get(t) = *x;
             },
             [get](YAML::Emitter& out, const T& t, int) { out << get(t); }};
  f.emitted = [get](const T& t) { return !get(t).empty(); };
  return f;
}

/// A named enumeration; an unknown name lists the valid ones (or hints the nearest).
template <class T, class E, class Get>
Field<T> enumeration(std::string key, Get get, std::vector<std::pair<std::string, E>> names,
                     Opts o = {}) {
  return {std::move(key), o.required,
          [get, names](Context& c, const Value& v, T& t) {
            const auto x = read_string(c, v);
            if (!x) return;
            std::vector<std::string> valid;
            for (const auto& [n, e] : names) {
              if (n == *x) {
                get(t) = e;
                return;
              }
              valid.push_back(n);
            }
            std::string list;
            for (const auto& n : valid) list += (list.empty() ? "" : ", ") + n;
            c.error(v.mark(), v.path,
                    "unknown value '" + *x + "'" + suggestion(*x, valid, false) +
                        "; valid values: " + list);
          },
          [get, names](YAML::Emitter& out, const T& t, int) {
            for (const auto& [n, e] : names)
              if (e == get(t)) {
                out << n;
                return;
              }
          }};
}

template <class T, class Get>
Field<T> point(std::string key, Get get, Opts o = {}) {
  return {std::move(key), o.required,
          [get](Context& c, const Value& v, T& t) {
            if (const auto p = read_point(c, v)) get(t) = *p;
          },
          [get](YAML::Emitter& out, const T& t, int dim) { emit_point(out, get(t), dim); }};
}

/// A nested mapping whose keys write into the same target T (time.newmark -> TimeSpec).
template <class T>
Field<T> section(std::string key, Schema<T> schema) {
  return {std::move(key), false,
          [schema](Context& c, const Value& v, T& t) { read_section(c, v, schema, t); },
          [schema](YAML::Emitter& out, const T& t, int dim) { emit_section(out, schema, t, dim); }};
}

/// A nested mapping with its own target U inside T.
template <class T, class U, class Get>
Field<T> subsection(std::string key, Get get, Schema<U> schema, Opts o = {}) {
  return {std::move(key), o.required,
          [get, schema](Context& c, const Value& v, T& t) {
            read_section(c, v, schema, static_cast<U&>(get(t)));
          },
          [get, schema](YAML::Emitter& out, const T& t, int dim) {
            emit_section(out, schema, get(t), dim);
          }};
}

/// An optional nested block (std::optional<U> inside T): present when the key is.
template <class T, class U, class Get>
Field<T> optional_block(std::string key, Get get, Schema<U> schema) {
  Field<T> f{std::move(key), false,
             [get, schema](Context& c, const Value& v, T& t) {
               auto& slot = get(t);
               slot.emplace();
               read_section(c, v, schema, *slot);
             },
             [get, schema](YAML::Emitter& out, const T& t, int dim) {
               emit_section(out, schema, *get(t), dim);
             }};
  f.emitted = [get](const T& t) { return get(t).has_value(); };
  return f;
}

template <class U>
concept HasWhere = requires(U u) {
  u.where.line;
};

/// A list of mappings, each read with `schema` into a U appended to a vector in T.
/// `finish` (optional) runs on each item after its keys are read (cross-key checks).
template <class T, class U, class Get>
Field<T> list(std::string key, Get get, Schema<U> schema,
              std::function<void(Context&, const Value&, U&)> finish = nullptr) {
  return {std::move(key), false,
          [get, schema, finish](Context& c, const Value& v, T& t) {
            if (!expect_sequence(c, v)) return;
            auto& items = get(t);
            for (std::size_t i = 0; i < v.node.size(); ++i) {
              const YAML::Node item = v.node[i];
              U u;
              if constexpr (HasWhere<U>) {
                u.where.line = item.Mark().line + 1;
                u.where.column = item.Mark().column + 1;
              }
              const std::string path = item_path(v.path, i);
              if (item.IsMap()) c.keys[path] = item.Mark();  // present = a usable item
              const Value iv{item, item.Mark(), path};
              read_section(c, iv, schema, u);
              if (finish && item.IsMap()) finish(c, iv, u);
              items.push_back(std::move(u));
            }
          },
          [get, schema](YAML::Emitter& out, const T& t, int dim) {
            if (get(t).empty()) out << YAML::Flow;
            out << YAML::BeginSeq;
            for (const auto& u : get(t)) emit_section(out, schema, u, dim);
            out << YAML::EndSeq;
          }};
}

}  // namespace ppm::io::scene_detail
