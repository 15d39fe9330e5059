// The scene file (design §4): one schema table per section (scene_schema.hpp), then
// the cross-key and cross-reference checks, all diagnostics collected before throwing.
// Every key is documented in docs/scene.md; keep that page and these tables in step.
#include "io/scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/scene_schema.hpp"

namespace ppm::io {

namespace {

using namespace scene_detail;
namespace dz = discretization;

// ================================================================ shapes (domain)

/// A shape mapping {box: ...} | {polygon: ...} | {circle: ...} | {sphere: ...}, read into
/// a slot that holds the first kind given (a second kind is an error at its key).
struct ShapeSlot {
  std::optional<dz::Shape> shape;
};

void claim(Context& c, const Value& v, std::optional<dz::Shape>& slot, dz::Shape s,
           const char* kinds) {
  if (slot) {
    c.error(v.key_mark, v.path, std::string("give exactly one of ") + kinds);
    return;
  }
  slot = std::move(s);
}

const Schema<dz::BoxShape>& box_shape_schema() {
  static const Schema<dz::BoxShape> s{
      point<dz::BoxShape>("min", [](auto& b) -> auto& { return b.min; }, {.required = true}),
      point<dz::BoxShape>("max", [](auto& b) -> auto& { return b.max; }, {.required = true}),
  };
  return s;
}

const Schema<dz::SphereShape>& sphere_shape_schema() {
  static const Schema<dz::SphereShape> s{
      point<dz::SphereShape>("center", [](auto& b) -> auto& { return b.center; },
                             {.required = true}),
      number<dz::SphereShape>("radius", [](auto& b) -> auto& { return b.radius; },
                              {.required = true, .check = positive()}),
  };
  return s;
}

void check_box(Context& c, const Value& v, const Vec3& lo, const Vec3& hi) {
  // With the dimension unknown (already reported) the number of axes is unknown too.
  for (int i = 0; i < c.dimension; ++i)
    if (!(hi[i] > lo[i])) {
      c.error(v.mark(), v.path,
              "max must exceed min in every coordinate (axis " + std::string(1, "xyz"[i]) +
                  ": min " + format_number(lo[i]) + ", max " + format_number(hi[i]) + ")");
      return;
    }
}

constexpr const char* kShapeKinds = "box, polygon, circle, sphere";

/// The four shape keys, on any T with an `std::optional<dz::Shape> shape` slot. Shapes
/// are written back by emit_shape_entry / emit_domain (the dimension picks circle or sphere),
/// so these fields have no emitter of their own.
template <class T>
void add_shape_fields(Schema<T>& s) {
  s.push_back({"box", false,
               [](Context& c, const Value& v, T& t) {
                 dz::BoxShape b;
                 read_section(c, v, box_shape_schema(), b);
                 if (c.has(child_path(v.path, "min")) && c.has(child_path(v.path, "max")))
                   check_box(c, v, b.min, b.max);
                 claim(c, v, t.shape, b, kShapeKinds);
               },
               nullptr});
  s.push_back({"polygon", false,
               [](Context& c, const Value& v, T& t) {
                 if (c.dimension == 3) {
                   c.error(v.key_mark, v.path,
                           "a polygon domain is 2D; a 3D domain is a box, sphere or gmsh file");
                   return;
                 }
                 if (auto ps = read_points(c, v, 3))
                   claim(c, v, t.shape, dz::PolygonShape{*ps}, kShapeKinds);
               },
               nullptr});
  // circle and sphere are one shape: a disc in 2D, a ball in 3D.
  for (const char* key : {"circle", "sphere"}) {
    s.push_back({key, false,
                 [](Context& c, const Value& v, T& t) {
                   dz::SphereShape b;
                   read_section(c, v, sphere_shape_schema(), b);
                   claim(c, v, t.shape, b, kShapeKinds);
                 },
                 nullptr});
  }
}

/// The key and value of one Shape inside an open mapping (the dimension picks circle or
/// sphere).
void emit_shape_entry(YAML::Emitter& out, const dz::Shape& shape, int dim) {
  if (const auto* b = std::get_if<dz::BoxShape>(&shape)) {
    out << YAML::Key << "box" << YAML::Value;
    emit_section(out, box_shape_schema(), *b, dim);
  } else if (const auto* p = std::get_if<dz::PolygonShape>(&shape)) {
    out << YAML::Key << "polygon" << YAML::Value;
    emit_points(out, p->vertices, dim);
  } else {
    out << YAML::Key << (dim == 3 ? "sphere" : "circle") << YAML::Value;
    emit_section(out, sphere_shape_schema(), std::get<dz::SphereShape>(shape), dim);
  }
}

void emit_shape(YAML::Emitter& out, const dz::Shape& shape, int dim) {
  out << YAML::BeginMap;
  emit_shape_entry(out, shape, dim);
  out << YAML::EndMap;
}

const Schema<ShapeSlot>& shape_schema() {
  static const Schema<ShapeSlot> s = [] {
    Schema<ShapeSlot> t;
    add_shape_fields(t);
    return t;
  }();
  return s;
}

std::optional<dz::Shape> read_shape(Context& c, const Value& v) {
  ShapeSlot slot;
  const std::size_t before = c.errors.size();
  read_section(c, v, shape_schema(), slot);
  if (!slot.shape && v.node.IsMap() && c.errors.size() == before)
    c.error(v.mark(), v.path, std::string("expected one of ") + kShapeKinds);
  return slot.shape;
}

std::vector<dz::Shape> read_shapes(Context& c, const Value& v) {
  std::vector<dz::Shape> out;
  if (!expect_sequence(c, v)) return out;
  for (std::size_t i = 0; i < v.node.size(); ++i) {
    const YAML::Node item = v.node[i];
    if (auto s = read_shape(c, Value{item, item.Mark(), item_path(v.path, i)})) out.push_back(*s);
  }
  return out;
}

/// geometry.domain: one shape, a union of shapes, or a gmsh file; optional holes.
struct DomainInput {
  std::optional<dz::Shape> shape;
  bool has_union = false;
  std::vector<dz::Shape> union_of;
  std::string gmsh;
  std::vector<dz::Shape> holes;
};

const Schema<DomainInput>& domain_schema() {
  static const Schema<DomainInput> s = [] {
    Schema<DomainInput> t;
    add_shape_fields(t);
    t.push_back({"union", false,
                 [](Context& c, const Value& v, DomainInput& d) {
                   d.has_union = true;
                   d.union_of = read_shapes(c, v);
                 },
                 nullptr});
    t.push_back(text<DomainInput>(
        "gmsh", [](auto& d) -> auto& { return d.gmsh; }));
    t.push_back({"holes", false,
                 [](Context& c, const Value& v, DomainInput& d) { d.holes = read_shapes(c, v); },
                 nullptr});
    return t;
  }();
  return s;
}

void read_domain(Context& c, const Value& v, GeometrySpec& g) {
  DomainInput d;
  read_section(c, v, domain_schema(), d);
  if (!v.node.IsMap()) return;
  const int kinds = (d.shape ? 1 : 0) + (d.has_union ? 1 : 0) + (d.gmsh.empty() ? 0 : 1);
  if (kinds != 1) {
    c.error(v.mark(), v.path,
            kinds == 0 ? "expected one of box, polygon, circle, sphere, union, gmsh"
                       : "give exactly one of box, polygon, circle, sphere, union, gmsh");
    return;
  }
  if (!d.gmsh.empty()) {
    if (!d.holes.empty())
      c.error(c.mark(child_path(v.path, "holes")), child_path(v.path, "holes"),
              "holes apply to shape domains; cut holes in the gmsh geometry instead");
    g.domain = GmshDomain{d.gmsh};
    return;
  }
  dz::Domain dom;
  if (d.shape) dom.shapes.push_back(*d.shape);
  if (d.has_union) {
    dom.shapes = d.union_of;
    if (d.union_of.empty() && v.node["union"].IsSequence())
      c.error(c.mark(child_path(v.path, "union")), child_path(v.path, "union"),
              "a union needs at least one shape");
  }
  dom.holes = d.holes;
  g.domain = dom;
}

void emit_domain(YAML::Emitter& out, const GeometrySpec& g, int dim) {
  if (const auto* gm = std::get_if<GmshDomain>(&g.domain)) {
    out << YAML::BeginMap << YAML::Key << "gmsh" << YAML::Value << gm->file << YAML::EndMap;
    return;
  }
  const auto& dom = std::get<dz::Domain>(g.domain);
  out << YAML::BeginMap;
  if (dom.shapes.size() == 1) {
    emit_shape_entry(out, dom.shapes[0], dim);
  } else {
    out << YAML::Key << "union" << YAML::Value << YAML::BeginSeq;
    for (const auto& s : dom.shapes) emit_shape(out, s, dim);
    out << YAML::EndSeq;
  }
  if (!dom.holes.empty()) {
    out << YAML::Key << "holes" << YAML::Value << YAML::BeginSeq;
    for (const auto& s : dom.holes) emit_shape(out, s, dim);
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
}

// ================================================================ selectors (sets, regions)

const Schema<dz::BoxSelector>& box_selector_schema() {
  static const Schema<dz::BoxSelector> s{
      point<dz::BoxSelector>("min", [](auto& b) -> auto& { return b.min; }, {.required = true}),
      point<dz::BoxSelector>("max", [](auto& b) -> auto& { return b.max; }, {.required = true}),
  };
  return s;
}

const Schema<dz::PlaneSelector>& plane_selector_schema() {
  static const Schema<dz::PlaneSelector> s{
      point<dz::PlaneSelector>("point", [](auto& p) -> auto& { return p.point; },
                               {.required = true}),
      point<dz::PlaneSelector>("normal", [](auto& p) -> auto& { return p.normal; },
                               {.required = true}),
      number<dz::PlaneSelector>("tolerance", [](auto& p) -> auto& { return p.tolerance; },
                                {.check = nonnegative()}),
  };
  return s;
}

const Schema<dz::SphereSelector>& sphere_selector_schema() {
  static const Schema<dz::SphereSelector> s{
      point<dz::SphereSelector>("center", [](auto& b) -> auto& { return b.center; },
                                {.required = true}),
      number<dz::SphereSelector>("radius", [](auto& b) -> auto& { return b.radius; },
                                 {.required = true, .check = positive()}),
  };
  return s;
}

constexpr const char* kSetKinds = "box, plane, sphere, gmsh_physical, union, difference";
constexpr const char* kRegionKinds = "box, plane, sphere, gmsh_physical";

/// Selector keys (box, plane, sphere/circle) and gmsh_physical, on T with
/// `std::optional<Selector> selector` and `std::string gmsh_physical`.
template <class T>
void add_selector_fields(Schema<T>& s, const char* kinds) {
  auto claim_selector = [kinds](Context& c, const Value& v, T& t, dz::Selector sel) {
    if (t.selector || !t.gmsh_physical.empty()) {
      c.error(v.key_mark, v.path, std::string("give exactly one of ") + kinds);
      return;
    }
    t.selector = std::move(sel);
  };
  s.push_back({"box", false,
               [claim_selector](Context& c, const Value& v, T& t) {
                 dz::BoxSelector b;
                 read_section(c, v, box_selector_schema(), b);
                 if (c.has(child_path(v.path, "min")) && c.has(child_path(v.path, "max")))
                   for (int i = 0; i < (c.dimension ? c.dimension : 3); ++i)
                     if (b.max[i] < b.min[i]) {
                       c.error(v.mark(), v.path, "max must be >= min in every coordinate");
                       break;
                     }
                 claim_selector(c, v, t, b);
               },
               [](YAML::Emitter& out, const T& t, int dim) {
                 emit_section(out, box_selector_schema(), std::get<dz::BoxSelector>(*t.selector),
                              dim);
               },
               [](const T& t) {
                 return t.selector && std::holds_alternative<dz::BoxSelector>(*t.selector);
               }});
  s.push_back({"plane", false,
               [claim_selector](Context& c, const Value& v, T& t) {
                 dz::PlaneSelector p;
                 read_section(c, v, plane_selector_schema(), p);
                 const double n2 = p.normal[0] * p.normal[0] + p.normal[1] * p.normal[1] +
                                   p.normal[2] * p.normal[2];
                 if (c.has(child_path(v.path, "normal")) && !(n2 > 0))
                   c.error(c.mark(child_path(v.path, "normal")), child_path(v.path, "normal"),
                           "the normal must not be zero");
                 claim_selector(c, v, t, p);
               },
               [](YAML::Emitter& out, const T& t, int dim) {
                 emit_section(out, plane_selector_schema(),
                              std::get<dz::PlaneSelector>(*t.selector), dim);
               },
               [](const T& t) {
                 return t.selector && std::holds_alternative<dz::PlaneSelector>(*t.selector);
               }});
  for (const char* key : {"sphere", "circle"}) {
    const bool canonical = std::string(key) == "sphere";
    s.push_back({key, false,
                 [claim_selector](Context& c, const Value& v, T& t) {
                   dz::SphereSelector b;
                   read_section(c, v, sphere_selector_schema(), b);
                   claim_selector(c, v, t, b);
                 },
                 [](YAML::Emitter& out, const T& t, int dim) {
                   emit_section(out, sphere_selector_schema(),
                                std::get<dz::SphereSelector>(*t.selector), dim);
                 },
                 [canonical](const T& t) {
                   return canonical && t.selector &&
                          std::holds_alternative<dz::SphereSelector>(*t.selector);
                 }});
  }
  s.push_back({"gmsh_physical", false,
               [kinds](Context& c, const Value& v, T& t) {
                 const auto name = read_string(c, v);
                 if (!name) return;
                 if (t.selector) {
                   c.error(v.key_mark, v.path, std::string("give exactly one of ") + kinds);
                   return;
                 }
                 t.gmsh_physical = *name;
               },
               [](YAML::Emitter& out, const T& t, int) { out << t.gmsh_physical; },
               [](const T& t) { return !t.gmsh_physical.empty(); }});
}

const Schema<SetSpec>& set_schema() {
  static const Schema<SetSpec> s = [] {
    Schema<SetSpec> t;
    add_selector_fields(t, kSetKinds);
    auto names_field = [](const char* key, bool difference) -> Field<SetSpec> {
      return {key, false,
              [difference](Context& c, const Value& v, SetSpec& set) {
                const auto names = read_strings(c, v);
                if (!names) return;
                if (set.selector || !set.gmsh_physical.empty() || !set.union_of.empty()) {
                  c.error(v.key_mark, v.path, std::string("give exactly one of ") + kSetKinds);
                  return;
                }
                if (names->empty() || (difference && names->size() < 2)) {
                  c.error(v.mark(), v.path,
                          difference ? "a difference names a set and the sets to remove from it"
                                     : "a union names at least one set");
                  return;
                }
                if (difference) {
                  set.union_of.assign(names->begin(), names->begin() + 1);
                  set.minus.insert(set.minus.end(), names->begin() + 1, names->end());
                } else {
                  set.union_of = *names;
                }
              },
              difference ? nullptr
                         : std::function<void(YAML::Emitter&, const SetSpec&, int)>(
                               [](YAML::Emitter& out, const SetSpec& set, int) {
                                 emit_strings(out, set.union_of);
                               }),
              [](const SetSpec& set) { return !set.union_of.empty(); }};
    };
    t.push_back(names_field("union", false));
    t.push_back(names_field("difference", true));
    t.push_back({"minus", false,
                 [](Context& c, const Value& v, SetSpec& set) {
                   if (const auto names = read_strings(c, v))
                     set.minus.insert(set.minus.end(), names->begin(), names->end());
                 },
                 [](YAML::Emitter& out, const SetSpec& set, int) { emit_strings(out, set.minus); },
                 [](const SetSpec& set) { return !set.minus.empty(); }});
    return t;
  }();
  return s;
}

const Schema<RegionSpec>& region_schema() {
  static const Schema<RegionSpec> s = [] {
    Schema<RegionSpec> t;
    t.push_back(text<RegionSpec>("material", [](auto& r) -> auto& { return r.material; },
                                 {.required = true}));
    add_selector_fields(t, kRegionKinds);
    return t;
  }();
  return s;
}

// ================================================================ cracks, layers

const Schema<CrackSpec>& crack_schema() {
  static const Schema<CrackSpec> s{
      text<CrackSpec>(
          "name", [](auto& k) -> auto& { return k.name; }),
      {"polyline", false,
       [](Context& c, const Value& v, CrackSpec& k) {
         if (c.dimension == 3) {
           c.error(v.key_mark, v.path, "a polyline crack is 2D; in 3D use polygon");
           return;
         }
         if (auto ps = read_points(c, v, 2)) k.polyline = *ps;
       },
       [](YAML::Emitter& out, const CrackSpec& k, int dim) { emit_points(out, k.polyline, dim); },
       [](const CrackSpec& k) { return !k.polyline.empty(); }},
      {"polygon", false,
       [](Context& c, const Value& v, CrackSpec& k) {
         if (c.dimension == 2) {
           c.error(v.key_mark, v.path, "a polygon crack is 3D; in 2D use polyline");
           return;
         }
         if (auto ps = read_points(c, v, 3)) k.polygon = *ps;
       },
       [](YAML::Emitter& out, const CrackSpec& k, int dim) { emit_points(out, k.polygon, dim); },
       [](const CrackSpec& k) { return !k.polygon.empty(); }},
      text<CrackSpec>(
          "gmsh_physical", [](auto& k) -> auto& { return k.gmsh_physical; }),
  };
  return s;
}

void finish_crack(Context& c, const Value& v, CrackSpec& k) {
  const int kinds = (c.has(child_path(v.path, "polyline")) ? 1 : 0) +
                    (c.has(child_path(v.path, "polygon")) ? 1 : 0) +
                    (c.has(child_path(v.path, "gmsh_physical")) ? 1 : 0);
  if (kinds != 1)
    c.error(v.mark(), v.path,
            kinds == 0 ? "a crack needs one of polyline (2D), polygon (3D), gmsh_physical"
                       : "give exactly one of polyline, polygon, gmsh_physical");
}

const std::vector<std::pair<std::string, dz::Side>>& side_names() {
  static const std::vector<std::pair<std::string, dz::Side>> s{
      {"x_min", dz::Side::x_min}, {"x_max", dz::Side::x_max}, {"y_min", dz::Side::y_min},
      {"y_max", dz::Side::y_max}, {"z_min", dz::Side::z_min}, {"z_max", dz::Side::z_max}};
  return s;
}

const Schema<LayerSpec>& layer_schema() {
  static const Schema<LayerSpec> s{
      {"side", true,
       [](Context& c, const Value& v, LayerSpec& l) {
         const auto name = read_string(c, v);
         if (!name) return;
         // left/right/bottom/top name the outer faces of the first and last axes.
         std::string n = *name;
         if (n == "left") n = "x_min";
         if (n == "right") n = "x_max";
         if (n == "bottom") n = c.dimension == 3 ? "z_min" : "y_min";
         if (n == "top") n = c.dimension == 3 ? "z_max" : "y_max";
         std::vector<std::string> valid;
         for (const auto& [k, side] : side_names()) {
           if (k == n) {
             if (c.dimension == 2 && (side == dz::Side::z_min || side == dz::Side::z_max)) {
               c.error(v.mark(), v.path, "side '" + *name + "' does not exist in a 2D scene");
               return;
             }
             l.side = side;
             return;
           }
           valid.push_back(k);
         }
         c.error(v.mark(), v.path,
                 "unknown side '" + *name + "'" + suggestion(*name, valid, false) +
                     "; valid values: x_min, x_max, y_min, y_max, z_min, z_max, left, right, "
                     "bottom, top");
       },
       [](YAML::Emitter& out, const LayerSpec& l, int) {
         for (const auto& [k, side] : side_names())
           if (side == l.side) out << k;
       }},
      {"thickness", false,
       [](Context& c, const Value& v, LayerSpec& l) {
         if (v.node.IsScalar() && v.node.Scalar() == "horizon") {
           l.thickness = 0.0;
           return;
         }
         double x = 0.0;
         if (!v.node.IsScalar() || !YAML::convert<double>::decode(v.node, x)) {
           c.error(v.mark(), v.path, "expected a length or 'horizon', got " + describe(v.node));
           return;
         }
         if (!(x > 0) || !std::isfinite(x)) {
           c.error(v.mark(), v.path, "must be > 0 (or 'horizon'), got " + format_number(x));
           return;
         }
         l.thickness = x;
       },
       [](YAML::Emitter& out, const LayerSpec& l, int) {
         if (l.thickness == 0.0)
           out << "horizon";
         else
           emit_number(out, l.thickness);
       }},
      text<LayerSpec>("set", [](auto& l) -> auto& { return l.set; }, {.required = true}),
  };
  return s;
}

// ================================================================ geometry

void read_sets(Context& c, const Value& v, GeometrySpec& g) {
  if (!expect_mapping(c, v)) return;
  for (const auto& e : mapping_entries(c, v)) {
    SetSpec set;
    set.name = e.key;
    set.where = {e.key_node.Mark().line + 1, e.key_node.Mark().column + 1};
    const std::string path = child_path(v.path, e.key);
    c.keys[path] = e.key_node.Mark();
    const Value sv{e.value, e.key_node.Mark(), path};
    read_section(c, sv, set_schema(), set);
    if (e.value.IsMap() && !set.selector && set.gmsh_physical.empty() && set.union_of.empty() &&
        !c.has(child_path(path, "union")) && !c.has(child_path(path, "difference")))
      c.error(e.key_node.Mark(), path, std::string("a set needs one of ") + kSetKinds);
    g.sets.push_back(std::move(set));
  }
}

const Schema<GeometrySpec>& geometry_schema() {
  static const Schema<GeometrySpec> s{
      {"domain", true, read_domain, emit_domain},
      number<GeometrySpec>("spacing", [](auto& g) -> auto& { return g.spacing; },
                           {.required = true,
                            .check = positive(),
                            .warn = magnitude(1e-6, 10.0, "a lattice spacing [m]")}),
      number<GeometrySpec>("horizon_ratio", [](auto& g) -> auto& { return g.horizon_ratio; },
                           {.check = at_least(2.0), .warn = magnitude(2.0, 8.0, "m = delta/d")}),
      // horizon: delta [m], an alternative to horizon_ratio (resolved into it).
      {"horizon", false,
       [](Context& c, const Value& v, GeometrySpec& g) {
         const auto x = read_number(c, v);
         if (!x) return;
         const std::string parent = v.path.substr(0, v.path.rfind('.'));
         if (c.has(child_path(parent, "horizon_ratio"))) {
           c.error(v.key_mark, v.path, "give horizon or horizon_ratio, not both");
           return;
         }
         if (!(*x > 0)) {
           c.error(v.mark(), v.path, "must be > 0, got " + format_number(*x));
           return;
         }
         if (g.spacing > 0) {
           g.horizon_ratio = *x / g.spacing;
           if (g.horizon_ratio < 2.0)
             c.error(v.mark(), v.path,
                     "horizon / spacing = " + format_number(g.horizon_ratio) + " must be >= 2");
         }
       },
       nullptr},
      point<GeometrySpec>(
          "origin", [](auto& g) -> auto& { return g.origin; }),
      {"periodic", false,
       [](Context& c, const Value& v, GeometrySpec& g) {
         const auto axes = read_strings(c, v);
         if (!axes) return;
         for (const auto& a : *axes) {
           const int i = a == "x" ? 0 : a == "y" ? 1 : a == "z" ? 2 : -1;
           if (i < 0 || (c.dimension == 2 && i == 2))
             c.error(v.mark(), v.path,
                     "unknown axis '" + a + "' (valid: x, y" +
                         std::string(c.dimension == 2 ? "" : ", z") + ")");
           else
             g.periodic[i] = true;
         }
       },
       [](YAML::Emitter& out, const GeometrySpec& g, int) {
         std::vector<std::string> axes;
         for (int i = 0; i < 3; ++i)
           if (g.periodic[i]) axes.emplace_back(1, "xyz"[i]);
         emit_strings(out, axes);
       }},
      list<GeometrySpec, CrackSpec>(
          "cracks", [](auto& g) -> auto& { return g.cracks; }, crack_schema(), finish_crack),
      {"sets", false, read_sets,
       [](YAML::Emitter& out, const GeometrySpec& g, int dim) {
         out << YAML::BeginMap;
         for (const auto& set : g.sets) {
           out << YAML::Key << set.name << YAML::Value;
           emit_section(out, set_schema(), set, dim);
         }
         out << YAML::EndMap;
       }},
      list<GeometrySpec, LayerSpec>(
          "layers", [](auto& g) -> auto& { return g.layers; }, layer_schema()),
      list<GeometrySpec, RegionSpec>(
          "regions", [](auto& g) -> auto& { return g.regions; }, region_schema(),
          [](Context& c, const Value& v, RegionSpec& r) {
            if (!r.selector && r.gmsh_physical.empty() && !c.has(child_path(v.path, "box")) &&
                !c.has(child_path(v.path, "plane")) && !c.has(child_path(v.path, "sphere")) &&
                !c.has(child_path(v.path, "circle")) && !c.has(child_path(v.path, "gmsh_physical")))
              c.error(v.mark(), v.path, std::string("a region needs one of ") + kRegionKinds);
          }),
  };
  return s;
}

// ================================================================ materials

material::ElasticModuli& moduli(MaterialSpec& m) {
  return std::visit([](auto& x) -> material::ElasticModuli& { return x.moduli; }, m.model);
}
const material::ElasticModuli& moduli(const MaterialSpec& m) {
  return std::visit([](const auto& x) -> const material::ElasticModuli& { return x.moduli; },
                    m.model);
}
material::Influence& influence(MaterialSpec& m) {
  return std::visit([](auto& x) -> material::Influence& { return x.influence; }, m.model);
}
const material::Influence& influence(const MaterialSpec& m) {
  return std::visit([](const auto& x) -> const material::Influence& { return x.influence; },
                    m.model);
}
bool is_correspondence(const MaterialSpec& m) {
  return std::holds_alternative<material::CorrespondenceElastic>(m.model);
}

const Schema<RetentionSpec>& retention_schema() {
  static const Schema<RetentionSpec> s{
      enumeration<RetentionSpec, RetentionModel>(
          "model", [](auto& r) -> auto& { return r.model; },
          {{"van_genuchten", RetentionModel::van_genuchten}, {"gardner", RetentionModel::gardner}}),
      number<RetentionSpec>("n", [](auto& r) -> auto& { return r.n; },
                            {.check = greater_than(1.0)}),
      number<RetentionSpec>(
          "air_entry", [](auto& r) -> auto& { return r.air_entry; },
          {.check = positive(), .warn = magnitude(1e2, 1e9, "an air-entry suction s_a [Pa]")}),
      number<RetentionSpec>("residual_saturation",
                            [](auto& r) -> auto& { return r.residual_saturation; },
                            {.check = in_range(0, 1, true, false)}),
      number<RetentionSpec>("saturated_saturation",
                            [](auto& r) -> auto& { return r.saturated_saturation; },
                            {.check = in_range(0, 1, false, true)}),
      number<RetentionSpec>("alpha", [](auto& r) -> auto& { return r.gardner_alpha; },
                            {.check = nonnegative()}),
  };
  return s;
}

const Schema<FluidSpec>& fluid_schema() {
  static const Schema<FluidSpec> s{
      number<FluidSpec>(
          "density", [](auto& f) -> auto& { return f.density; },
          {.check = positive(), .warn = magnitude(100, 1e4, "a water density [kg/m^3]")}),
      number<FluidSpec>(
          "viscosity", [](auto& f) -> auto& { return f.viscosity; },
          {.check = positive(), .warn = magnitude(1e-5, 0.5, "a water viscosity [Pa s]")}),
      number<FluidSpec>("permeability", [](auto& f) -> auto& { return f.permeability; },
                        {.required = true,
                         .check = nonnegative(),
                         .warn = magnitude(1e-25, 1e-6,
                                           "an intrinsic permeability [m^2] (not a hydraulic "
                                           "conductivity in m/s)")}),
      number<FluidSpec>(
          "bulk_modulus", [](auto& f) -> auto& { return f.bulk_modulus; },
          {.check = positive(), .warn = magnitude(1e6, 1e11, "a water bulk modulus K_w [Pa]")}),
      number<FluidSpec>("stabilization", [](auto& f) -> auto& { return f.stabilization; },
                        {.check = nonnegative()}),
      subsection<FluidSpec, RetentionSpec>(
          "retention", [](auto& f) -> auto& { return f.retention; }, retention_schema()),
  };
  return s;
}

const Schema<FractureSpec>& fracture_schema() {
  static const Schema<FractureSpec> s = [] {
    Schema<FractureSpec> t{
        number<FractureSpec>("energy_release_rate",
                             [](auto& f) -> auto& { return f.energy_release_rate; },
                             {.check = positive(),
                              .warn = magnitude(1e-3, 1e6, "an energy release rate G_c [J/m^2]")}),
        number<FractureSpec>("toughness", [](auto& f) -> auto& { return f.toughness; },
                             {.check = positive(),
                              .warn = magnitude(1e2, 1e9, "a fracture toughness K_Ic [Pa m^0.5]")}),
        boolean<FractureSpec>(
            "calibrate_on_lattice", [](auto& f) -> auto& { return f.calibrate_on_lattice; }),
        enumeration<FractureSpec, BreakageRule>(
            "rule", [](auto& f) -> auto& { return f.rule; },
            {{"tensile", BreakageRule::tensile}, {"paper", BreakageRule::paper}}),
        optional_number<FractureSpec>("damage_threshold",
                                      [](auto& f) -> auto& { return f.damage_threshold; },
                                      {.check = in_range(0, 1, false, false)}),
    };
    // Only the critical-energy source given is written back.
    t[0].emitted = [](const FractureSpec& f) { return f.energy_release_rate > 0; };
    t[1].emitted = [](const FractureSpec& f) { return f.toughness > 0; };
    return t;
  }();
  return s;
}

/// A number stored in Context::numbers (an alias key converted after the section).
Field<MaterialSpec> staged_number(const char* key, Check check) {
  return {key, false,
          [check](Context& c, const Value& v, MaterialSpec&) {
            const auto x = read_number(c, v);
            if (!x) return;
            if (check)
              if (auto msg = check(*x)) {
                c.error(v.mark(), v.path, *msg);
                return;
              }
            c.numbers[v.path] = *x;
          },
          nullptr};
}

const Schema<MaterialSpec>& material_schema() {
  static const Schema<MaterialSpec> s = [] {
    const Warn modulus_warn = magnitude(1e3, 1e13, "an elastic modulus [Pa]");
    Schema<MaterialSpec> t{
        {"model", false,
         [](Context& c, const Value& v, MaterialSpec& m) {
           const auto name = read_string(c, v);
           if (!name) return;
           if (*name == "correspondence_elastic") {
             m.model = material::CorrespondenceElastic{};
           } else if (*name == "ordinary_elastic") {
             m.model = material::OrdinaryElastic{};
           } else {
             c.error(v.mark(), v.path,
                     "unknown model '" + *name + "'" +
                         suggestion(*name, {"correspondence_elastic", "ordinary_elastic"}, false) +
                         "; valid models: correspondence_elastic, ordinary_elastic");
           }
         },
         [](YAML::Emitter& out, const MaterialSpec& m, int) {
           out << (is_correspondence(m) ? "correspondence_elastic" : "ordinary_elastic");
         }},
        number<MaterialSpec>("bulk_modulus", [](auto& m) -> auto& { return moduli(m).bulk; },
                             {.check = positive(), .warn = modulus_warn}),
        number<MaterialSpec>("shear_modulus", [](auto& m) -> auto& { return moduli(m).shear; },
                             {.check = positive(), .warn = modulus_warn}),
        staged_number("young_modulus", positive()),
        staged_number("poisson_ratio", in_range(-1, 0.5, false, false)),
        {"stabilization", false,
         [](Context& c, const Value& v, MaterialSpec& m) {
           const auto x = read_number(c, v);
           if (!x) return;
           if (!is_correspondence(m)) {
             c.error(v.key_mark, v.path,
                     "stabilization applies to model correspondence_elastic only");
             return;
           }
           if (*x < 0) c.error(v.mark(), v.path, "must be >= 0, got " + format_number(*x));
           std::get<material::CorrespondenceElastic>(m.model).stabilization = *x;
         },
         [](YAML::Emitter& out, const MaterialSpec& m, int) {
           emit_number(out, std::get<material::CorrespondenceElastic>(m.model).stabilization);
         },
         is_correspondence},
        {"strain", false,
         [](Context& c, const Value& v, MaterialSpec& m) {
           const auto name = read_string(c, v);
           if (!name) return;
           if (!is_correspondence(m)) {
             c.error(v.key_mark, v.path, "strain applies to model correspondence_elastic only");
             return;
           }
           auto& cm = std::get<material::CorrespondenceElastic>(m.model);
           if (*name == "small")
             cm.strain = material::StrainMeasure::small;
           else if (*name == "neo_hookean")
             cm.strain = material::StrainMeasure::neo_hookean;
           else
             c.error(v.mark(), v.path,
                     "unknown value '" + *name + "'" +
                         suggestion(*name, {"small", "neo_hookean"}, false) +
                         "; valid values: small, neo_hookean");
         },
         [](YAML::Emitter& out, const MaterialSpec& m, int) {
           out << (std::get<material::CorrespondenceElastic>(m.model).strain ==
                           material::StrainMeasure::small
                       ? "small"
                       : "neo_hookean");
         },
         is_correspondence},
        enumeration<MaterialSpec, material::Influence>(
            "influence", [](auto& m) -> auto& { return influence(m); },
            {{"constant", material::Influence::constant},
             {"linear", material::Influence::linear},
             {"gaussian", material::Influence::gaussian}}),
        number<MaterialSpec>(
            "solid_density", [](auto& m) -> auto& { return m.solid_density; },
            {.check = positive(), .warn = magnitude(100, 3e4, "a solid density [kg/m^3]")}),
        number<MaterialSpec>("porosity", [](auto& m) -> auto& { return m.porosity; },
                             {.check = in_range(0, 1, true, false)}),
        optional_block<MaterialSpec, FractureSpec>(
            "fracture", [](auto& m) -> auto& { return m.fracture; }, fracture_schema()),
        optional_block<MaterialSpec, FluidSpec>(
            "fluid", [](auto& m) -> auto& { return m.fluid; }, fluid_schema()),
    };
    return t;
  }();
  return s;
}

/// Cross-key checks inside one material: moduli given one way, the implied Poisson
/// ratio, the fracture energy source.
void finish_material(Context& c, const std::string& path, const YAML::Mark& where,
                     MaterialSpec& m) {
  const auto key = [&](const char* k) { return child_path(path, k); };
  const bool has_k = c.has(key("bulk_modulus")), has_g = c.has(key("shear_modulus"));
  const bool has_e = c.has(key("young_modulus")), has_nu = c.has(key("poisson_ratio"));
  if ((has_e || has_nu) && (has_k || has_g)) {
    c.error(c.mark(key(has_e ? "young_modulus" : "poisson_ratio")),
            key(has_e ? "young_modulus" : "poisson_ratio"),
            "give bulk_modulus and shear_modulus, or young_modulus and poisson_ratio, not both");
  } else if (has_e || has_nu) {
    if (!has_e || !has_nu) {
      c.error(where, key(has_e ? "poisson_ratio" : "young_modulus"),
              std::string("missing required key '") + (has_e ? "poisson_ratio" : "young_modulus") +
                  "' (young_modulus and poisson_ratio go together)");
    } else if (c.numbers.count(key("young_modulus")) && c.numbers.count(key("poisson_ratio"))) {
      const double e = c.numbers[key("young_modulus")], nu = c.numbers[key("poisson_ratio")];
      moduli(m).bulk = e / (3.0 * (1.0 - 2.0 * nu));
      moduli(m).shear = e / (2.0 * (1.0 + nu));
      if (auto w = magnitude(1e3, 1e13, "an elastic modulus [Pa]")(e))
        c.warn(c.mark(key("young_modulus")), key("young_modulus"), *w);
    }
  } else {
    if (!has_k) c.error(where, key("bulk_modulus"), "missing required key 'bulk_modulus'");
    if (!has_g) c.error(where, key("shear_modulus"), "missing required key 'shear_modulus'");
  }
  const auto& mod = moduli(m);
  if (has_k && has_g && !has_e && !has_nu) {
    const double nu = mod.poisson();
    if (!(nu > -1.0 && nu < 0.5) || !std::isfinite(nu)) {
      // Only reachable with a modulus <= 0, which is already reported: name the implied
      // Poisson ratio in that diagnostic rather than adding a second one.
      const std::string text = "bulk_modulus " + format_number(mod.bulk) + " and shear_modulus " +
                               format_number(mod.shear) + " imply Poisson ratio " +
                               format_number(nu) + ", outside (-1, 0.5)";
      bool merged = false;
      for (auto& d : c.errors)
        if (!merged && (d.key == key("shear_modulus") || d.key == key("bulk_modulus"))) {
          d.message += "; " + text;
          merged = true;
        }
      if (!merged) c.error(c.mark(key("shear_modulus")), key("shear_modulus"), text);
    } else if (nu > 0.49 && mod.bulk > 0 && mod.shear > 0) {
      c.warn(c.mark(key("bulk_modulus")), key("bulk_modulus"),
             "implied Poisson ratio " + format_number(nu) +
                 " is nearly incompressible; expect a stiff, ill-conditioned system");
    }
  }
  if (m.fracture) {
    const bool g = c.has(key("fracture.energy_release_rate"));
    const bool k = c.has(key("fracture.toughness"));
    if (g == k)
      c.error(c.mark(key("fracture")), key("fracture"),
              g ? "give energy_release_rate or toughness, not both"
                : "missing energy_release_rate (G_c [J/m^2]) or toughness (K_Ic [Pa m^0.5])");
  }
  if (m.fluid) {
    const auto& r = m.fluid->retention;
    if (r.residual_saturation >= r.saturated_saturation &&
        c.has(key("fluid.retention.residual_saturation")))
      c.error(c.mark(key("fluid.retention.residual_saturation")),
              key("fluid.retention.residual_saturation"),
              "must be below saturated_saturation " + format_number(r.saturated_saturation));
    if (r.model == RetentionModel::gardner && !(r.gardner_alpha > 0))
      c.error(c.mark(key("fluid.retention")), key("fluid.retention.alpha"),
              "the gardner model needs alpha > 0 [1/Pa]");
  }
}

void read_materials(Context& c, const Value& v, Scene& scene) {
  if (!expect_mapping(c, v)) return;
  const auto entries = mapping_entries(c, v);
  if (entries.empty()) c.error(v.mark(), v.path, "at least one material is needed");
  for (const auto& e : entries) {
    MaterialSpec m;
    m.name = e.key;
    m.where = {e.key_node.Mark().line + 1, e.key_node.Mark().column + 1};
    const std::string path = child_path(v.path, e.key);
    c.keys[path] = e.key_node.Mark();
    const std::size_t before = c.errors.size();
    read_section(c, Value{e.value, e.key_node.Mark(), path}, material_schema(), m);
    if (e.value.IsMap() || c.errors.size() == before)
      finish_material(c, path, e.key_node.Mark(), m);
    scene.materials.push_back(std::move(m));
  }
}

void emit_materials(YAML::Emitter& out, const Scene& scene, int dim) {
  out << YAML::BeginMap;
  for (const auto& m : scene.materials) {
    out << YAML::Key << m.name << YAML::Value;
    emit_section(out, material_schema(), m, dim);
  }
  out << YAML::EndMap;
}

// ================================================================ physics, initial

const Schema<PhysicsSpec>& physics_schema() {
  static const Schema<PhysicsSpec> s{
      enumeration<PhysicsSpec, FluidPhysics>("fluid", [](auto& p) -> auto& { return p.fluid; },
                                             {{"none", FluidPhysics::none},
                                              {"saturated", FluidPhysics::saturated},
                                              {"unsaturated", FluidPhysics::unsaturated}}),
      boolean<PhysicsSpec>(
          "fracture_flow", [](auto& p) -> auto& { return p.fracture_flow; }),
      boolean<PhysicsSpec>(
          "inertia", [](auto& p) -> auto& { return p.inertia; }),
      boolean<PhysicsSpec>(
          "rigid_skeleton", [](auto& p) -> auto& { return p.rigid_skeleton; }),
      enumeration<PhysicsSpec, SplitScheme>("split", [](auto& p) -> auto& { return p.split; },
                                            {{"undrained", SplitScheme::undrained},
                                             {"drained", SplitScheme::drained},
                                             {"fixed_stress", SplitScheme::fixed_stress}}),
      enumeration<PhysicsSpec, FractureRetentionRule>(
          "fracture_retention", [](auto& p) -> auto& { return p.fracture_retention; },
          {{"capillary", FractureRetentionRule::capillary},
           {"paper", FractureRetentionRule::paper}}),
      enumeration<PhysicsSpec, FracturePredictor>(
          "fracture_predictor", [](auto& p) -> auto& { return p.fracture_predictor; },
          {{"implicit", FracturePredictor::implicit},
           {"explicit", FracturePredictor::explicit_rate}}),
      enumeration<PhysicsSpec, FractureForce>(
          "fracture_force", [](auto& p) -> auto& { return p.fracture_force; },
          {{"crossing", FractureForce::crossing}, {"paper", FractureForce::paper}}),
      enumeration<PhysicsSpec, FlowPredictor>(
          "flow_predictor", [](auto& p) -> auto& { return p.flow_predictor; },
          {{"limited", FlowPredictor::limited}, {"paper", FlowPredictor::paper}}),
      enumeration<PhysicsSpec, FractureScaleRule>(
          "fracture_scale", [](auto& p) -> auto& { return p.fracture_scale; },
          {{"band", FractureScaleRule::band}, {"paper", FractureScaleRule::paper}}),
      enumeration<PhysicsSpec, material::StabilizationForm>(
          "stabilization", [](auto& p) -> auto& { return p.stabilization; },
          {{"dimensionless", material::StabilizationForm::dimensionless},
           {"paper", material::StabilizationForm::paper}}),
      enumeration<PhysicsSpec, VolumeRateRule>(
          "volume_rate", [](auto& p) -> auto& { return p.volume_rate; },
          {{"beta3", VolumeRateRule::beta3}, {"paper", VolumeRateRule::paper}}),
      enumeration<PhysicsSpec, ApertureChoice>(
          "aperture", [](auto& p) -> auto& { return p.aperture; },
          {{"normal", ApertureChoice::normal}, {"paper", ApertureChoice::paper}}),
      number<PhysicsSpec>("aperture_floor", [](auto& p) -> auto& { return p.aperture_floor; },
                          {.check = in_range(0, 1, false, false)}),
      enumeration<PhysicsSpec, WaterForceRule>(
          "water_force", [](auto& p) -> auto& { return p.water_force; },
          {{"consistent", WaterForceRule::consistent}, {"paper", WaterForceRule::paper}}),
      enumeration<PhysicsSpec, StorageForm>(
          "storage", [](auto& p) -> auto& { return p.storage; },
          {{"conservative", StorageForm::conservative}, {"paper", StorageForm::paper}}),
      {"gravity", false,
       [](Context& c, const Value& v, PhysicsSpec& p) {
         const auto g = read_point(c, v);
         if (!g) return;
         p.gravity = *g;
         const double n = std::sqrt((*g)[0] * (*g)[0] + (*g)[1] * (*g)[1] + (*g)[2] * (*g)[2]);
         if (auto w = magnitude(0.1, 100, "the magnitude of gravity [m/s^2]")(n))
           c.warn(v.mark(), v.path, *w);
       },
       [](YAML::Emitter& out, const PhysicsSpec& p, int dim) { emit_point(out, p.gravity, dim); }},
  };
  return s;
}

const Schema<InitialSpec>& initial_schema() {
  static const Schema<InitialSpec> s{
      // effective_stress is written back only without zero_total_stress (which derives it).
      [] {
        auto f = number<InitialSpec>(
            "effective_stress", [](auto& i) -> auto& { return i.effective_stress; });
        f.emitted = [](const InitialSpec& i) { return !i.zero_total_stress; };
        return f;
      }(),
      // pore_pressure is written back only without suction (which implies it).
      [] {
        auto f = number<InitialSpec>(
            "pore_pressure", [](auto& i) -> auto& { return i.pore_pressure; });
        f.emitted = [](const InitialSpec& i) { return !i.suction.has_value(); };
        return f;
      }(),
      optional_number<InitialSpec>("suction", [](auto& i) -> auto& { return i.suction; },
                                   {.check = nonnegative()}),
      boolean<InitialSpec>(
          "zero_total_stress", [](auto& i) -> auto& { return i.zero_total_stress; }),
  };
  return s;
}

// ================================================================ boundary conditions

using Components = std::array<std::optional<Expression>, 3>;

Field<Components> component(int i) {
  const std::string key(1, "xyz"[i]);
  Field<Components> f{
      key, false,
      [i](Context& c, const Value& v, Components& comp) {
        if (i == 2 && c.dimension == 2) {
          c.error(v.key_mark, v.path, "no z component in a 2D scene");
          return;
        }
        if (auto e = read_expression(c, v)) comp[i] = *e;
      },
      [i](YAML::Emitter& out, const Components& comp, int) { emit_expression(out, *comp[i]); }};
  f.emitted = [i](const Components& comp) { return comp[i].has_value(); };
  return f;
}

const Schema<Components>& components_schema() {
  static const Schema<Components> s{component(0), component(1), component(2)};
  return s;
}

Field<BoundaryConditionSpec> scalar_condition(
    const char* key, std::optional<Expression> BoundaryConditionSpec::*member) {
  Field<BoundaryConditionSpec> f{key, false,
                                 [member](Context& c, const Value& v, BoundaryConditionSpec& b) {
                                   if (auto e = read_expression(c, v)) b.*member = *e;
                                 },
                                 [member](YAML::Emitter& out, const BoundaryConditionSpec& b, int) {
                                   emit_expression(out, *(b.*member));
                                 }};
  f.emitted = [member](const BoundaryConditionSpec& b) { return (b.*member).has_value(); };
  return f;
}

Field<BoundaryConditionSpec> vector_condition(const char* key,
                                              Components BoundaryConditionSpec::*member) {
  Field<BoundaryConditionSpec> f = subsection<BoundaryConditionSpec, Components>(
      key, [member](auto& b) -> auto& { return b.*member; }, components_schema());
  f.emitted = [member](const BoundaryConditionSpec& b) {
    const auto& comp = b.*member;
    return comp[0] || comp[1] || comp[2];
  };
  return f;
}

const Schema<BoundaryConditionSpec>& bc_schema() {
  static const Schema<BoundaryConditionSpec> s{
      text<BoundaryConditionSpec>("set", [](auto& b) -> auto& { return b.set; },
                                  {.required = true}),
      vector_condition("displacement", &BoundaryConditionSpec::displacement),
      vector_condition("force_density", &BoundaryConditionSpec::force_density),
      scalar_condition("pressure", &BoundaryConditionSpec::pressure),
      scalar_condition("water_flux", &BoundaryConditionSpec::water_flux),
      scalar_condition("fracture_pressure", &BoundaryConditionSpec::fracture_pressure),
      scalar_condition("fracture_injection", &BoundaryConditionSpec::fracture_injection),
  };
  return s;
}

// ================================================================ time, solver, output

/// time.adaptive: emitted only when on (max_step 0 means fixed steps and reads back as an
/// error).
Field<TimeSpec> adaptive_section() {
  Field<TimeSpec> f = section<TimeSpec>(
      "adaptive",
      {number<TimeSpec>("max_step", [](auto& t) -> auto& { return t.adaptive_max_step; },
                        {.check = positive()}),
       number<TimeSpec>("pressure_tolerance",
                        [](auto& t) -> auto& { return t.adaptive_pressure_tolerance; },
                        {.check = nonnegative()})});  // 0: automatic
  f.emitted = [](const TimeSpec& t) { return t.adaptive_max_step > 0.0; };
  return f;
}

const Schema<TimeSpec>& time_schema() {
  static const Schema<TimeSpec> s{
      number<TimeSpec>("end", [](auto& t) -> auto& { return t.end; },
                       {.required = true, .check = positive()}),
      number<TimeSpec>("step", [](auto& t) -> auto& { return t.step; },
                       {.required = true, .check = positive()}),
      section<TimeSpec>("newmark", {number<TimeSpec>(
                                        "beta1", [](auto& t) -> auto& { return t.beta1; }),
                                    number<TimeSpec>(
                                        "beta2", [](auto& t) -> auto& { return t.beta2; })}),
      number<TimeSpec>("beta3", [](auto& t) -> auto& { return t.beta3; },
                       {.check = in_range(0.5, 1.0, true, true)}),
      integer<TimeSpec>("max_cutbacks", [](auto& t) -> auto& { return t.max_cutbacks; },
                        {.check = in_range(0, 30, true, true)}),
      boolean<TimeSpec>(
          "staggered", [](auto& t) -> auto& { return t.staggered; }),
      integer<TimeSpec>("max_staggered", [](auto& t) -> auto& { return t.max_staggered; },
                        {.check = at_least(1)}),
      adaptive_section(),
  };
  return s;
}

const Schema<SolverSpec>& solver_schema() {
  static const Schema<SolverSpec> s{
      section<SolverSpec>(
          "newton",
          {number<SolverSpec>("rtol", [](auto& t) -> auto& { return t.rtol; },
                              {.check = in_range(0, 1, false, false)}),
           number<SolverSpec>("atol", [](auto& t) -> auto& { return t.atol; },
                              {.check = nonnegative()}),
           integer<SolverSpec>("max_iterations", [](auto& t) -> auto& { return t.max_iterations; },
                               {.check = at_least(1)}),
           boolean<SolverSpec>(
               "line_search", [](auto& t) -> auto& { return t.line_search; }),
           enumeration<SolverSpec, PredictorChoice>("predictor",
                                                    [](auto& t) -> auto& { return t.predictor; },
                                                    {{"none", PredictorChoice::none},
                                                     {"linear", PredictorChoice::linear},
                                                     {"quadratic", PredictorChoice::quadratic}}),
           integer<SolverSpec>("secant_memory", [](auto& t) -> auto& { return t.secant_memory; },
                               {.check = in_range(0, 16, true, true)})}),
      enumeration<SolverSpec, LinearSolverChoice>(
          "linear", [](auto& t) -> auto& { return t.linear; },
          {{"auto", LinearSolverChoice::automatic},
           {"cholmod", LinearSolverChoice::cholmod},
           {"umfpack", LinearSolverChoice::umfpack},
           {"cg", LinearSolverChoice::cg},
           {"gmres", LinearSolverChoice::gmres},
           {"pcg_bond", LinearSolverChoice::pcg_bond},
           {"cholmod_symmetric", LinearSolverChoice::cholmod_symmetric}}),
      enumeration<SolverSpec, FlowLinearChoice>("flow_linear",
                                                [](auto& t) -> auto& { return t.flow_linear; },
                                                {{"auto", FlowLinearChoice::automatic},
                                                 {"umfpack", FlowLinearChoice::umfpack},
                                                 {"conductance", FlowLinearChoice::conductance}}),
      number<SolverSpec>("linear_rtol", [](auto& t) -> auto& { return t.linear_rtol; },
                         {.check = in_range(0, 1, false, false)}),
      number<SolverSpec>("pcg_bond_radius", [](auto& t) -> auto& { return t.pcg_bond_radius; },
                         {.check = at_least(1.5)}),
      enumeration<SolverSpec, PreconditionerChoice>(
          "preconditioner", [](auto& t) -> auto& { return t.preconditioner; },
          {{"auto", PreconditionerChoice::automatic},
           {"gamg", PreconditionerChoice::gamg},
           {"hypre", PreconditionerChoice::hypre},
           {"jacobi", PreconditionerChoice::jacobi},
           {"none", PreconditionerChoice::none}}),
      section<SolverSpec>("factorization",
                          {enumeration<SolverSpec, FactorizationReuseChoice>(
                               "reuse", [](auto& t) -> auto& { return t.reuse; },
                               {{"krylov", FactorizationReuseChoice::krylov},
                                {"exact", FactorizationReuseChoice::exact},
                                {"none", FactorizationReuseChoice::none}}),
                           integer<SolverSpec>("refactorize_after",
                                               [](auto& t) -> auto& { return t.refactorize_after; },
                                               {.check = at_least(1)}),
                           boolean<SolverSpec>(
                               "matrix_free", [](auto& t) -> auto& { return t.matrix_free; })}),
      section<SolverSpec>(
          "coupling", {integer<SolverSpec>("max_iterations", [](auto& t) -> auto& {
                         return t.coupling_max_iterations;
                       },
                                           {.check = at_least(1)}),
                       number<SolverSpec>("rtol", [](auto& t) -> auto& { return t.coupling_rtol; },
                                          {.check = in_range(0, 1, false, false)})}),
      number<SolverSpec>("max_water_balance_error",
                         [](auto& t) -> auto& { return t.max_water_balance_error; },
                         {.check = in_range(0, 1, false, true)}),
      integer<SolverSpec>("threads", [](auto& t) -> auto& { return t.threads; },
                          {.check = nonnegative()}),
  };
  return s;
}

const std::vector<std::pair<std::string, FieldName>>& field_names() {
  static const std::vector<std::pair<std::string, FieldName>> s{
      {"displacement", FieldName::displacement},
      {"velocity", FieldName::velocity},
      {"pressure", FieldName::pressure},
      {"fracture_pressure", FieldName::fracture_pressure},
      {"damage", FieldName::damage},
      {"saturation", FieldName::saturation},
      {"dissipated_energy", FieldName::dissipated_energy},
      {"aperture", FieldName::aperture},
      {"broken", FieldName::broken},
      {"stress", FieldName::stress},
  };
  return s;
}

const Schema<OutputSpec>& output_schema() {
  static const Schema<OutputSpec> s{
      integer<OutputSpec>("every", [](auto& o) -> auto& { return o.every; },
                          {.check = at_least(1)}),
      {"fields", false,
       [](Context& c, const Value& v, OutputSpec& o) {
         if (!expect_sequence(c, v)) return;
         std::vector<std::string> valid;
         for (const auto& [n, f] : field_names()) valid.push_back(n);
         for (std::size_t i = 0; i < v.node.size(); ++i) {
           const YAML::Node e = v.node[i];
           const Value ev{e, e.Mark(), item_path(v.path, i)};
           const auto name = read_string(c, ev);
           if (!name) continue;
           bool found = false;
           for (const auto& [n, f] : field_names())
             if (n == *name) {
               found = true;
               if (std::find(o.fields.begin(), o.fields.end(), f) != o.fields.end())
                 c.error(ev.mark(), v.path, "field '" + n + "' listed twice");
               else
                 o.fields.push_back(f);
             }
           if (!found) {
             std::string list;
             for (const auto& n : valid) list += (list.empty() ? "" : ", ") + n;
             c.error(ev.mark(), v.path,
                     "unknown field '" + *name + "'" + suggestion(*name, valid, false) +
                         "; valid fields: " + list);
           }
         }
       },
       [](YAML::Emitter& out, const OutputSpec& o, int) {
         std::vector<std::string> names;
         for (const auto f : o.fields) names.push_back(to_string(f));
         emit_strings(out, names);
       }},
      integer<OutputSpec>("checkpoint_every", [](auto& o) -> auto& { return o.checkpoint_every; },
                          {.check = nonnegative()}),
      number<OutputSpec>("checkpoint_minutes",
                         [](auto& o) -> auto& { return o.checkpoint_minutes; },
                         {.check = nonnegative()}),
  };
  return s;
}

// ================================================================ the whole scene

const Schema<Scene>& scene_schema() {
  static const Schema<Scene> s{
      {"ppm", true,
       [](Context& c, const Value& v, Scene& sc) {
         const auto x = read_integer(c, v);
         if (!x) return;
         if (*x != 1)
           c.error(
               v.mark(), v.path,
               "unsupported schema version " + std::to_string(*x) + "; this build reads ppm: 1");
         sc.version = *x;
       },
       [](YAML::Emitter& out, const Scene& sc, int) { out << sc.version; }},
      {"dimension", true,
       [](Context& c, const Value& v, Scene& sc) {
         const auto x = read_integer(c, v);
         if (!x) return;
         if (!valid_dimension(*x)) {
           c.error(v.mark(), v.path, "must be 2 (plane strain) or 3, got " + std::to_string(*x));
           return;
         }
         sc.dimension = *x;
         c.dimension = *x;
       },
       [](YAML::Emitter& out, const Scene& sc, int) { out << sc.dimension; }},
      subsection<Scene, GeometrySpec>("geometry", [](auto& sc) -> auto& { return sc.geometry; },
                                      geometry_schema(), {.required = true}),
      {"materials", true, read_materials, emit_materials},
      subsection<Scene, PhysicsSpec>(
          "physics", [](auto& sc) -> auto& { return sc.physics; }, physics_schema()),
      subsection<Scene, InitialSpec>(
          "initial", [](auto& sc) -> auto& { return sc.initial; }, initial_schema()),
      list<Scene, BoundaryConditionSpec>(
          "boundary_conditions", [](auto& sc) -> auto& { return sc.boundary_conditions; },
          bc_schema()),
      subsection<Scene, TimeSpec>("time", [](auto& sc) -> auto& { return sc.time; }, time_schema(),
                                  {.required = true}),
      subsection<Scene, SolverSpec>(
          "solver", [](auto& sc) -> auto& { return sc.solver; }, solver_schema()),
      subsection<Scene, OutputSpec>(
          "output", [](auto& sc) -> auto& { return sc.output; }, output_schema()),
  };
  return s;
}

// ================================================================ cross-section checks

/// Reports `name` not in `names` at `path`, with a did-you-mean over `names`.
void check_reference(Context& c, const std::string& path, const std::string& what,
                     const std::string& name, const std::vector<std::string>& names) {
  if (std::find(names.begin(), names.end(), name) != names.end()) return;
  std::string hint = suggestion(name, names, false);
  if (hint.empty()) {
    hint = names.empty() ? std::string("; none is defined") : "; defined: ";
    for (std::size_t i = 0; i < names.size(); ++i) hint += (i ? ", " : "") + names[i];
  }
  c.error(c.mark(path), path, "unknown " + what + " '" + name + "'" + hint);
}

void validate_sets(Context& c, Scene& sc) {
  auto& g = sc.geometry;
  std::vector<std::string> names;
  std::map<std::string, std::string> defined_at;  // name -> path
  for (const auto& s : g.sets) {
    names.push_back(s.name);
    defined_at[s.name] = "geometry.sets." + s.name;
  }
  for (std::size_t i = 0; i < g.layers.size(); ++i) {
    const auto& l = g.layers[i];
    if (l.set.empty()) continue;
    const std::string path = item_path("geometry.layers", i) + ".set";
    if (defined_at.count(l.set))
      c.error(c.mark(path), path,
              "set name '" + l.set + "' is already defined at " + defined_at[l.set]);
    else
      defined_at[l.set] = path;
    names.push_back(l.set);
  }
  const bool gmsh_domain = std::holds_alternative<GmshDomain>(g.domain);
  // Sets are built in file order (after the layers), so a union or difference may name
  // only layer sets and sets defined above it; this also rules out cycles.
  std::vector<std::string> available;
  for (const auto& l : g.layers) available.push_back(l.set);
  for (const auto& s : g.sets) {
    const std::string path = "geometry.sets." + s.name;
    const bool diff = c.has(child_path(path, "difference"));
    auto check = [&](const std::string& ref, const std::string& key) {
      if (ref == s.name) {
        c.error(c.mark(key), key, "set '" + s.name + "' is defined through itself");
      } else if (std::find(available.begin(), available.end(), ref) == available.end() &&
                 std::find(names.begin(), names.end(), ref) != names.end()) {
        c.error(c.mark(key), key,
                "set '" + ref + "' is defined below '" + s.name +
                    "'; sets are built in file order, so move it above");
      } else {
        check_reference(c, key, "set", ref, names);
      }
    };
    for (const auto& r : s.union_of) check(r, child_path(path, diff ? "difference" : "union"));
    for (const auto& r : s.minus)
      check(r, child_path(path, c.has(child_path(path, "minus")) ? "minus" : "difference"));
    if (!s.gmsh_physical.empty() && !gmsh_domain)
      c.error(c.mark(child_path(path, "gmsh_physical")), child_path(path, "gmsh_physical"),
              "gmsh_physical needs a gmsh domain (geometry.domain: {gmsh: file})");
    available.push_back(s.name);
  }
  for (std::size_t i = 0; i < g.regions.size(); ++i) {
    const std::string path = item_path("geometry.regions", i);
    if (!g.regions[i].gmsh_physical.empty() && !gmsh_domain)
      c.error(c.mark(child_path(path, "gmsh_physical")), child_path(path, "gmsh_physical"),
              "gmsh_physical needs a gmsh domain (geometry.domain: {gmsh: file})");
  }
  for (std::size_t i = 0; i < g.cracks.size(); ++i) {
    const std::string path = item_path("geometry.cracks", i);
    if (!g.cracks[i].gmsh_physical.empty() && !gmsh_domain)
      c.error(c.mark(child_path(path, "gmsh_physical")), child_path(path, "gmsh_physical"),
              "gmsh_physical needs a gmsh domain (geometry.domain: {gmsh: file})");
  }
  // Boundary conditions name sets.
  for (std::size_t i = 0; i < sc.boundary_conditions.size(); ++i) {
    const auto& b = sc.boundary_conditions[i];
    if (!b.set.empty())
      check_reference(c, item_path("boundary_conditions", i) + ".set", "set", b.set, names);
  }
}

void validate_materials(Context& c, Scene& sc) {
  std::vector<std::string> names;
  for (const auto& m : sc.materials) names.push_back(m.name);
  for (std::size_t i = 0; i < sc.geometry.regions.size(); ++i) {
    const auto& r = sc.geometry.regions[i];
    if (!r.material.empty())
      check_reference(c, item_path("geometry.regions", i) + ".material", "material", r.material,
                      names);
  }
  const auto& p = sc.physics;
  for (const auto& m : sc.materials) {
    const std::string path = "materials." + m.name;
    if (p.fluid != FluidPhysics::none && !m.fluid && c.has(path))
      c.error(c.mark(path), path,
              "physics.fluid is '" +
                  std::string(p.fluid == FluidPhysics::saturated ? "saturated" : "unsaturated") +
                  "' but this material has no fluid block (permeability, ...)");
    if (p.fluid == FluidPhysics::none && m.fluid)
      c.warn(c.mark(path + ".fluid"), path + ".fluid",
             "ignored: physics.fluid is none (a dry scene)");
    if (p.fluid != FluidPhysics::none && m.fluid && m.porosity == 0.0)
      c.warn(c.mark(path), path + ".porosity",
             "porosity 0 in a scene with water: the storage is water compressibility only");
  }
}

void validate_physics(Context& c, Scene& sc) {
  const auto& p = sc.physics;
  const bool any_fracture = std::any_of(sc.materials.begin(), sc.materials.end(),
                                        [](const auto& m) { return m.fracture.has_value(); });
  if (p.fracture_flow && p.fluid == FluidPhysics::none)
    c.error(c.mark("physics.fracture_flow"), "physics.fracture_flow",
            "fracture flow needs physics.fluid saturated or unsaturated");
  if (p.fracture_flow && !any_fracture && !sc.materials.empty())
    c.error(c.mark("physics.fracture_flow"), "physics.fracture_flow",
            "fracture flow needs a material with a fracture block");
  if (p.rigid_skeleton && p.fluid == FluidPhysics::none)
    c.error(c.mark("physics.rigid_skeleton"), "physics.rigid_skeleton",
            "a rigid skeleton (flow only) needs physics.fluid saturated or unsaturated");
  if (p.rigid_skeleton && p.inertia)
    c.error(c.mark("physics.inertia"), "physics.inertia",
            "inertia has no meaning with a rigid skeleton");
  if (p.volume_rate == VolumeRateRule::paper && p.split == SplitScheme::fixed_stress)
    c.error(c.mark("physics.volume_rate"), "physics.volume_rate",
            "the paper's volume rate (the Newmark velocity (64)) belongs to the paper's "
            "undrained split; the fixed_stress split iterates to the backward-Euler step "
            "(use split: undrained or drained, or volume_rate: beta3)");
  if (p.water_force == WaterForceRule::paper)
    for (const auto& m : sc.materials)
      if (const auto* ce = std::get_if<material::CorrespondenceElastic>(&m.model);
          ce && ce->strain != material::StrainMeasure::small)
        c.error(c.mark("physics.water_force"), "physics.water_force",
                "the paper's water force is written for small strain; material '" + m.name +
                    "' uses strain: neo_hookean");

  // Initial state.
  const auto& in = sc.initial;
  if (c.has("initial.suction") && c.has("initial.pore_pressure"))
    c.error(c.mark("initial.suction"), "initial.suction",
            "give suction or pore_pressure, not both (suction sets pore_pressure = -suction)");
  if (in.suction) sc.initial.pore_pressure = -*in.suction;
  if ((c.has("initial.suction") || c.has("initial.pore_pressure")) &&
      p.fluid == FluidPhysics::none && in.pore_pressure != 0.0)
    c.error(c.mark(c.has("initial.suction") ? "initial.suction" : "initial.pore_pressure"),
            c.has("initial.suction") ? "initial.suction" : "initial.pore_pressure",
            "an initial water pressure needs physics.fluid saturated or unsaturated");
  if (in.zero_total_stress) {
    if (!in.suction)
      c.error(c.mark("initial.zero_total_stress"), "initial.zero_total_stress",
              "zero_total_stress derives the effective stress from initial.suction, which is "
              "missing");
    if (c.has("initial.effective_stress"))
      c.error(c.mark("initial.effective_stress"), "initial.effective_stress",
              "give effective_stress or zero_total_stress, not both");
    if (p.fluid != FluidPhysics::unsaturated)
      c.error(c.mark("initial.zero_total_stress"), "initial.zero_total_stress",
              "zero_total_stress needs physics.fluid unsaturated (a retention curve)");
  }

  // Time stepping.
  const auto& t = sc.time;
  if (c.has("time.end") && c.has("time.step") && t.step > 0 && t.end > 0 && t.end < t.step)
    c.error(c.mark("time.end"), "time.end",
            "end " + format_number(t.end) + " is shorter than one step " + format_number(t.step));
  if (t.adaptive_max_step > 0.0 && t.step > 0.0 && t.adaptive_max_step < t.step)
    c.error(c.mark("time.adaptive.max_step"), "time.adaptive.max_step",
            "max_step " + format_number(t.adaptive_max_step) + " is shorter than the base step " +
                format_number(t.step) + " (adaptive steps span whole base steps)");
  if (c.has("time.adaptive") && !c.has("time.adaptive.max_step"))
    c.error(c.mark("time.adaptive"), "time.adaptive",
            "adaptive steps need max_step, the longest step [s]");
  if (t.adaptive_max_step > 0.0 && t.step > 0.0 && t.adaptive_max_step >= 2.0 * t.step &&
      sc.output.every == 1)
    c.warn(c.mark("time.adaptive"), "time.adaptive",
           "output.every is 1: steps land on every output step, so they stay at the base "
           "step; set output.every to a multiple of max_step / step");
  if (t.adaptive_max_step > 0.0 && sc.physics.inertia)
    c.error(c.mark("time.adaptive"), "time.adaptive",
            "adaptive steps control the pressure's time error of a quasi-static scene; with "
            "physics.inertia: true the dynamics would need their own error control (use fixed "
            "steps)");
  if (t.beta2 < 0.5)
    c.error(c.mark("time.newmark.beta2"), "time.newmark.beta2",
            "Newmark needs beta1 >= beta2 >= 0.5 for unconditional stability, got beta2 = " +
                format_number(t.beta2));
  if (t.beta1 < t.beta2)
    c.error(c.mark("time.newmark.beta1"), "time.newmark.beta1",
            "Newmark needs beta1 >= beta2 >= 0.5 for unconditional stability, got beta1 = " +
                format_number(t.beta1) + " < beta2 = " + format_number(t.beta2));
}

void validate_conditions(Context& c, Scene& sc) {
  const auto& p = sc.physics;
  const bool wet = p.fluid != FluidPhysics::none;
  // (set, component) -> first boundary condition prescribing its displacement.
  std::map<std::pair<std::string, int>, std::size_t> fixed;
  for (std::size_t i = 0; i < sc.boundary_conditions.size(); ++i) {
    const auto& b = sc.boundary_conditions[i];
    const std::string path = item_path("boundary_conditions", i);
    if (!c.has(path)) continue;
    const bool any_disp = b.displacement[0] || b.displacement[1] || b.displacement[2];
    const bool any_force = b.force_density[0] || b.force_density[1] || b.force_density[2];
    const bool any_value = any_disp || any_force || b.pressure || b.water_flux ||
                           b.fracture_pressure || b.fracture_injection;
    const bool any_key = c.has(path + ".displacement") || c.has(path + ".force_density") ||
                         c.has(path + ".pressure") || c.has(path + ".water_flux") ||
                         c.has(path + ".fracture_pressure") || c.has(path + ".fracture_injection");
    if (!any_value && !any_key)
      c.error(c.mark(path), path,
              "a boundary condition needs a value: displacement, force_density, pressure, "
              "water_flux, fracture_pressure or fracture_injection");
    for (const char* vec : {"displacement", "force_density"}) {
      const std::string key = path + "." + vec;
      const auto& comp = std::string(vec) == "displacement" ? b.displacement : b.force_density;
      if (c.has(key) && !comp[0] && !comp[1] && !comp[2] && !c.has(key + ".x") &&
          !c.has(key + ".y") && !c.has(key + ".z"))
        c.error(c.mark(key), key,
                "needs at least one component x, y" + std::string(sc.dimension == 3 ? ", z" : ""));
    }
    for (int k = 0; k < 3; ++k) {
      if (b.displacement[k] && b.force_density[k]) {
        const std::string key = path + ".force_density." + std::string(1, "xyz"[k]);
        c.error(c.mark(key), key,
                std::string("component ") + "xyz"[k] +
                    " has both a displacement and a force_density; give one");
      }
      if (b.displacement[k] && !b.set.empty()) {
        const auto [it, inserted] = fixed.emplace(std::make_pair(b.set, k), i);
        if (!inserted) {
          const std::string key = path + ".displacement." + std::string(1, "xyz"[k]);
          c.error(c.mark(key), key,
                  "displacement " + std::string(1, "xyz"[k]) + " of set '" + b.set +
                      "' is already prescribed by " + item_path("boundary_conditions", it->second));
        }
      }
    }
    if (b.pressure && b.water_flux)
      c.error(c.mark(path + ".water_flux"), path + ".water_flux",
              "both a pressure and a water_flux on the same set; give one");
    if ((any_disp || any_force) && p.rigid_skeleton)
      c.error(c.mark(path + (any_disp ? ".displacement" : ".force_density")),
              path + (any_disp ? ".displacement" : ".force_density"),
              "a rigid-skeleton scene has no displacement unknowns");
    for (const char* key : {"pressure", "water_flux"}) {
      const bool given =
          std::string(key) == "pressure" ? b.pressure.has_value() : b.water_flux.has_value();
      if (given && !wet)
        c.error(c.mark(path + "." + key), path + "." + key,
                "needs physics.fluid saturated or unsaturated (this scene is dry)");
    }
    if (b.fracture_pressure && !p.fracture_flow)
      c.error(c.mark(path + ".fracture_pressure"), path + ".fracture_pressure",
              "needs physics.fracture_flow: true");
    if (b.fracture_injection && !p.fracture_flow)
      c.error(c.mark(path + ".fracture_injection"), path + ".fracture_injection",
              "needs physics.fracture_flow: true");
    if (b.fracture_pressure && b.fracture_injection)
      c.error(c.mark(path + ".fracture_injection"), path + ".fracture_injection",
              "both a fracture_pressure and a fracture_injection on the same set; give one");
  }
}

/// solver.preconditioner preconditions a Krylov method: only with linear cg or gmres.
void validate_solver(Context& c, Scene& sc) {
  const auto& v = sc.solver;
  if (v.preconditioner != PreconditionerChoice::automatic && v.linear != LinearSolverChoice::cg &&
      v.linear != LinearSolverChoice::gmres)
    c.error(c.mark("solver.preconditioner"), "solver.preconditioner",
            "a preconditioner other than auto needs solver.linear: cg or gmres (the direct "
            "solvers and pcg_bond take none)");
}

void validate_output(Context& c, Scene& sc) {
  const auto& p = sc.physics;
  const bool any_fracture = std::any_of(sc.materials.begin(), sc.materials.end(),
                                        [](const auto& m) { return m.fracture.has_value(); });
  auto& o = sc.output;
  if (!c.has("output.fields")) {
    // Default: what the scene's active physics produce (design §7).
    if (!p.rigid_skeleton) {
      o.fields.push_back(FieldName::displacement);
      o.fields.push_back(FieldName::damage);
    }
    if (p.fluid != FluidPhysics::none) o.fields.push_back(FieldName::pressure);
    if (p.fluid == FluidPhysics::unsaturated) o.fields.push_back(FieldName::saturation);
    if (p.fracture_flow) {
      o.fields.push_back(FieldName::fracture_pressure);
      o.fields.push_back(FieldName::aperture);
    }
    if (any_fracture && !p.rigid_skeleton) o.fields.push_back(FieldName::dissipated_energy);
    return;
  }
  for (const auto f : o.fields) {
    std::string need;
    if ((f == FieldName::pressure || f == FieldName::saturation) && p.fluid == FluidPhysics::none)
      need = "physics.fluid saturated or unsaturated";
    if (f == FieldName::fracture_pressure && !p.fracture_flow) need = "physics.fracture_flow: true";
    if ((f == FieldName::displacement || f == FieldName::velocity || f == FieldName::stress) &&
        p.rigid_skeleton)
      need = "a deforming skeleton (physics.rigid_skeleton: false)";
    if (!need.empty())
      c.error(c.mark("output.fields"), "output.fields",
              "field '" + to_string(f) + "' needs " + need);
  }
}

std::vector<std::string> format_warnings(const Context& c) {
  auto ws = c.warnings;
  std::stable_sort(ws.begin(), ws.end(), [](const auto& a, const auto& b) {
    return a.first.line != b.first.line ? a.first.line < b.first.line : a.second < b.second;
  });
  std::vector<std::string> out;
  for (const auto& [d, i] : ws) out.push_back(d.format());
  return out;
}

[[noreturn]] void fail(Context& c) {
  std::stable_sort(c.errors.begin(), c.errors.end(), [](const Diagnostic& a, const Diagnostic& b) {
    return a.line != b.line ? a.line < b.line : a.column < b.column;
  });
  throw InputError(std::move(c.errors));
}

}  // namespace

const MaterialSpec* Scene::find_material(const std::string& name) const {
  for (const auto& m : materials)
    if (m.name == name) return &m;
  return nullptr;
}

std::string to_string(FieldName f) {
  for (const auto& [n, v] : field_names())
    if (v == f) return n;
  return "unknown";
}

Scene parse_scene_text(const std::string& text, const std::string& file_name) {
  Context c;
  c.file = file_name;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    c.error(e.mark, "", "invalid YAML: " + e.msg);
    fail(c);
  }
  if (root.IsNull() || !root.IsDefined()) {
    c.errors.push_back(Diagnostic{file_name, 1, 1, "",
                                  "empty scene: expected a mapping with ppm, dimension, "
                                  "geometry, materials, time, ..."});
    fail(c);
  }
  if (!root.IsMap()) {
    YAML::Mark m = root.Mark();
    c.error(m, "",
            "the scene must be a mapping (key: value) at the top level, got " + describe(root));
    fail(c);
  }
  Scene scene;
  scene.file = file_name;
  scene.text = text;
  read_section(c, Value{root, YAML::Mark::null_mark(), ""}, scene_schema(), scene);
  validate_sets(c, scene);
  validate_materials(c, scene);
  validate_physics(c, scene);
  validate_conditions(c, scene);
  validate_output(c, scene);
  validate_solver(c, scene);
  if (!c.errors.empty()) fail(c);
  scene.warnings = format_warnings(c);
  return scene;
}

Scene load_scene(const std::string& path) {
  // A directory opens as an empty stream on Linux and would read as an empty scene.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path, "is a directory, not a scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open the scene file");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw InputError(path, "cannot read the scene file");
  return parse_scene_text(buf.str(), path);
}

std::string resolved_scene_yaml(const Scene& scene) {
  YAML::Emitter out;
  out.SetIndent(2);
  emit_section(out, scene_schema(), scene, scene.dimension);
  return std::string(out.c_str()) + "\n";
}

}  // namespace ppm::io
