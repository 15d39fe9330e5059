// Sweep files and scene overrides (see sweep.hpp and tools/study/README.md).
#include "study/sweep.hpp"

#include <filesystem>
#include <set>
#include <sstream>

#include "core/error.hpp"

namespace ppm::study {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string& file, const YAML::Node& n, const std::string& key,
                       const std::string& message) {
  Diagnostic d;
  d.file = file;
  if (n.IsDefined()) {
    d.line = n.Mark().line + 1;
    d.column = n.Mark().column + 1;
  }
  d.key = key;
  d.message = message;
  throw InputError({d});
}

void check_keys(const std::string& file, const YAML::Node& map, const std::string& where,
                const std::set<std::string>& allowed) {
  if (!map.IsMap()) fail(file, map, where, "must be a mapping");
  for (const auto& kv : map) {
    const auto k = kv.first.as<std::string>();
    if (!allowed.count(k)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(file, kv.first, where.empty() ? k : where + "." + k,
           "unknown key (valid: " + list + ")");
    }
  }
}

template <class T>
T get(const std::string& file, const YAML::Node& n, const std::string& key) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    fail(file, n, key, "wrong type");
  }
}

ErrorSpec parse_error(const std::string& file, const YAML::Node& n, const std::string& where) {
  check_keys(file, n, where,
             {"kind", "name", "load", "drained_set", "base", "field", "component", "exact",
              "exclude_set", "set", "include_precut"});
  ErrorSpec e;
  if (!n["kind"])
    fail(file, n, where + ".kind",
         "required (terzaghi, field, field_finest, peak_load, crack_path)");
  e.kind = get<std::string>(file, n["kind"], where + ".kind");
  static const std::set<std::string> kinds{"terzaghi", "field", "field_finest", "peak_load",
                                           "crack_path"};
  if (!kinds.count(e.kind))
    fail(file, n["kind"], where + ".kind",
         "unknown error kind '" + e.kind +
             "' (terzaghi, field, field_finest, peak_load, crack_path)");
  e.name = n["name"] ? get<std::string>(file, n["name"], where + ".name") : e.kind;
  if (n["load"]) e.load = get<double>(file, n["load"], where + ".load");
  if (n["drained_set"])
    e.drained_set = get<std::string>(file, n["drained_set"], where + ".drained_set");
  if (n["base"]) e.has_base = true, e.base = get<double>(file, n["base"], where + ".base");
  if (n["field"]) e.field = get<std::string>(file, n["field"], where + ".field");
  if (n["component"]) e.component = get<int>(file, n["component"], where + ".component");
  if (n["exact"]) e.exact = get<std::string>(file, n["exact"], where + ".exact");
  if (n["exclude_set"])
    e.exclude_set = get<std::string>(file, n["exclude_set"], where + ".exclude_set");
  if (n["set"]) e.set = get<std::string>(file, n["set"], where + ".set");
  if (n["include_precut"])
    e.include_precut = get<bool>(file, n["include_precut"], where + ".include_precut");
  if (e.kind == "terzaghi") {
    if (!(e.load > 0)) fail(file, n, where + ".load", "terzaghi needs load > 0 [Pa]");
    if (e.drained_set.empty())
      fail(file, n, where + ".drained_set", "terzaghi needs the drained set");
  }
  if (e.kind == "field" && (e.field.empty() || e.exact.empty()))
    fail(file, n, where, "field needs `field` and `exact`");
  if (e.kind == "field_finest" && e.field.empty())
    fail(file, n, where, "field_finest needs `field`");
  return e;
}

/// Splits "a.b[2].c" into ("a"), ("b", 2), ("c").
struct Step {
  std::string name;
  int index = -1;
};

std::vector<Step> split_key(const std::string& key, const std::string& file) {
  std::vector<Step> out;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) {
    Step s;
    const auto b = part.find('[');
    if (b != std::string::npos) {
      const auto e = part.find(']', b);
      if (e == std::string::npos || e + 1 != part.size())
        throw InputError(file, key + ": malformed list index");
      try {
        s.index = std::stoi(part.substr(b + 1, e - b - 1));
      } catch (const std::exception&) {
        throw InputError(file, key + ": malformed list index");
      }
      part = part.substr(0, b);
    }
    if (part.empty()) throw InputError(file, key + ": empty key component");
    s.name = part;
    out.push_back(s);
  }
  if (out.empty()) throw InputError(file, "empty key");
  return out;
}

}  // namespace

std::string value_text(const YAML::Node& v) {
  if (v.IsScalar()) return v.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << v;
  return e.c_str();
}

void set_key(YAML::Node& root, const std::string& key, const YAML::Node& value,
             const std::string& file) {
  const auto steps = split_key(key, file);
  // yaml-cpp nodes are handles: walk with fresh handles, never reassigning one (which
  // would overwrite the node it refers to).
  std::vector<YAML::Node> chain{root};
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const YAML::Node& cur = chain.back();
    if (cur.IsDefined() && !cur.IsNull() && !cur.IsMap())
      throw InputError(file, key + ": '" + steps[k].name + "' is inside a value, not a mapping");
    YAML::Node next = chain.back()[steps[k].name];
    if (steps[k].index >= 0) {
      if (!next.IsSequence() || steps[k].index >= static_cast<int>(next.size()))
        throw InputError(
            file, key + ": '" + steps[k].name + "' has no item " + std::to_string(steps[k].index));
      YAML::Node item = next[steps[k].index];
      if (k + 1 == steps.size()) {
        item = value;
        return;
      }
      chain.push_back(item);
      continue;
    }
    if (k + 1 == steps.size()) {
      next = value;
      return;
    }
    chain.push_back(next);
  }
}

std::string derive_scene(const std::string& scene_path,
                         const std::vector<std::pair<std::string, YAML::Node>>& overrides) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(scene_path);
  } catch (const YAML::Exception& e) {
    throw InputError(scene_path, std::string("cannot read the scene: ") + e.what());
  }
  if (!root.IsMap()) throw InputError(scene_path, "a scene must be a mapping");
  if (root["geometry"] && root["geometry"]["domain"] && root["geometry"]["domain"]["gmsh"]) {
    const fs::path g = root["geometry"]["domain"]["gmsh"].as<std::string>();
    if (g.is_relative()) {
      const auto abs = fs::absolute(fs::path(scene_path).parent_path() / g).lexically_normal();
      set_key(root, "geometry.domain.gmsh", YAML::Node(abs.string()), scene_path);
    }
  }
  for (const auto& [k, v] : overrides) set_key(root, k, v, scene_path);
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << root;
  return std::string(e.c_str()) + "\n";
}

Sweep load_sweep(const std::string& path) {
  YAML::Node n;
  try {
    n = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError(path, std::string("cannot read the sweep: ") + e.what());
  }
  check_keys(path, n, "",
             {"scene", "name", "parameters", "combine", "refine", "finest", "threads", "timeout",
              "error", "set"});
  Sweep s;
  s.file = path;
  if (!n["scene"]) fail(path, n, "scene", "required: the scene file, relative to this file");
  s.scene = fs::absolute(fs::path(path).parent_path() / get<std::string>(path, n["scene"], "scene"))
                .lexically_normal()
                .string();
  if (!fs::exists(s.scene)) fail(path, n["scene"], "scene", "no such file: " + s.scene);
  s.name = n["name"] ? get<std::string>(path, n["name"], "name") : fs::path(path).stem().string();
  if (!n["parameters"] || !n["parameters"].IsMap() || n["parameters"].size() == 0)
    fail(path, n["parameters"], "parameters", "required: a mapping of scene keys to value lists");
  for (const auto& kv : n["parameters"]) {
    Parameter p;
    p.key = kv.first.as<std::string>();
    if (!kv.second.IsSequence() || kv.second.size() == 0)
      fail(path, kv.second, "parameters." + p.key, "must be a non-empty list of values");
    for (const auto& v : kv.second) p.values.push_back(YAML::Clone(v));
    s.parameters.push_back(p);
  }
  if (n["combine"]) {
    const auto c = get<std::string>(path, n["combine"], "combine");
    if (c != "product" && c != "zip") fail(path, n["combine"], "combine", "product or zip");
    s.zip = c == "zip";
  }
  if (s.zip)
    for (const auto& p : s.parameters)
      if (p.values.size() != s.parameters.front().values.size())
        fail(path, n["parameters"][p.key], "parameters." + p.key,
             "combine: zip needs lists of one length");
  s.refine = n["refine"] ? get<std::string>(path, n["refine"], "refine") : s.parameters.front().key;
  bool found = false;
  for (const auto& p : s.parameters) found |= p.key == s.refine;
  if (!found) fail(path, n["refine"], "refine", "must be one of the parameters");
  if (n["finest"]) {
    const auto f = get<std::string>(path, n["finest"], "finest");
    if (f != "smallest" && f != "largest") fail(path, n["finest"], "finest", "smallest or largest");
    s.finest_largest = f == "largest";
  }
  if (n["threads"]) s.threads = get<int>(path, n["threads"], "threads");
  if (s.threads < 0) fail(path, n["threads"], "threads", "must be >= 0");
  if (n["timeout"]) s.timeout = get<double>(path, n["timeout"], "timeout");
  if (n["set"]) {
    if (!n["set"].IsMap()) fail(path, n["set"], "set", "must be a mapping of scene keys to values");
    for (const auto& kv : n["set"])
      s.fixed.emplace_back(kv.first.as<std::string>(), YAML::Clone(kv.second));
  }
  if (!n["error"]) fail(path, n, "error", "required: how the error of a run is measured");
  if (n["error"].IsSequence()) {
    for (std::size_t k = 0; k < n["error"].size(); ++k)
      s.errors.push_back(parse_error(path, n["error"][k], "error[" + std::to_string(k) + "]"));
  } else {
    s.errors.push_back(parse_error(path, n["error"], "error"));
  }
  return s;
}

std::vector<RunPoint> expand(const Sweep& sweep) {
  std::vector<RunPoint> out;
  const std::size_t np = sweep.parameters.size();
  if (sweep.zip) {
    for (std::size_t k = 0; k < sweep.parameters.front().values.size(); ++k)
      out.push_back({std::vector<std::size_t>(np, k)});
    return out;
  }
  std::vector<std::size_t> idx(np, 0);
  while (true) {
    out.push_back({idx});
    std::size_t p = np;
    while (p > 0) {
      --p;
      if (++idx[p] < sweep.parameters[p].values.size()) break;
      idx[p] = 0;
      if (p == 0) return out;
    }
  }
}

}  // namespace ppm::study
