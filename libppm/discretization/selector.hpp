// Node-set selectors on points (YAML: box, plane with tolerance, sphere, union,
// difference).
#pragma once

#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "core/types.hpp"
#include "discretization/points.hpp"

namespace ppm::discretization {

struct BoxSelector {
  Vec3 min{0, 0, 0};
  Vec3 max{0, 0, 0};
};  ///< closed box, inclusive with tolerance 1e-9*d
struct PlaneSelector {
  Vec3 point{0, 0, 0};
  Vec3 normal{0, 0, 0};
  double tolerance = 0.0;  ///< |n.(x - p)| <= tolerance + 1e-9*d (n normalized); 0 -> d/2
};
struct SphereSelector {
  Vec3 center{0, 0, 0};
  double radius = 0.0;
};  ///< closed ball (disc in 2D), |x - c| <= radius + 1e-9*d
/// Union/difference of named or inline selectors, resolved by the scene layer into
/// point index lists before calling combine().
using Selector = std::variant<BoxSelector, PlaneSelector, SphereSelector>;

/// Sorted indices of the points a selector picks. Throws InputError on a zero plane
/// normal, a negative tolerance or radius, or a box with max < min.
std::vector<Index> select(const Points& points, const Selector& selector);

/// Sorted union / difference of sorted index lists (duplicates removed).
std::vector<Index> set_union(const std::vector<Index>& a, const std::vector<Index>& b);
std::vector<Index> set_difference(const std::vector<Index>& a, const std::vector<Index>& b);

}  // namespace ppm::discretization
