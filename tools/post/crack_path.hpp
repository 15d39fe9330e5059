// Crack paths from broken bonds (design §6.2: "crack paths are extracted from broken
// bonds, not a damage threshold"). 2D: every crack as a tree of polylines (branches,
// tips, junctions, length, kink angle at a pre-cut tip). 3D: every crack as a
// triangulated surface (area, front). Pre-cut bonds are broken from the start; the new
// growth of a step is the set of bonds broken and not pre-cut.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/types.hpp"
#include "discretization/family.hpp"
#include "discretization/points.hpp"
#include "io/model_file.hpp"

namespace ppm::post {

/// The undirected bonds (i < j) flagged in a per-bond mask, as a cloud of midpoints.
/// weight = (d/|xi|)^2: a short bond crossing the crack near perpendicular locates it
/// best, and a bond of length r crosses a given crack element with probability ~r.
struct BondCloud {
  int dim = 2;
  std::vector<double> midpoint;   ///< [K*dim] (x_i + x_j)/2 [m]
  std::vector<double> direction;  ///< [K*dim] unit xi
  std::vector<double> length;     ///< [K] |xi| [m]
  std::vector<double> weight;     ///< [K]
  Index size() const { return static_cast<Index>(weight.size()); }
};

/// Bonds with mask[b] != 0 (mask indexed like family.neighbors). A bond counts when
/// either of its two directed entries is flagged. Bond vectors are x_j - x_i (open
/// axes; results files of periodic models use the minimum image via `options`).
BondCloud bond_cloud(const discretization::Points& points, const discretization::Family& family,
                     const std::vector<std::uint8_t>& mask,
                     const discretization::FamilyOptions& options);

/// Tuning of the extraction; zero = the documented default.
struct ExtractOptions {
  double cell = 0.0;         ///< thinning grid cell [m]; default d/2
  double fit_radius = 0.0;   ///< moving-least-squares radius [m]; default max(delta, 2d)
  double spur_length = 0.0;  ///< MST spurs shorter than this are pruned [m]; default delta
  double min_weight = 0.0;   ///< components lighter than this are dropped; default 3
  bool correct_tips = true;  ///< place tips by the mass balance of the band (see .cpp)
};

struct Polyline {
  std::vector<Vec3> vertices;
  double length() const;
};

/// A growth branch that starts at the tip of a pre-cut crack (2D).
struct Kink {
  std::string precut;  ///< name of the pre-cut crack
  Vec3 precut_tip{};   ///< its end point that the branch starts from
  Index branch = -1;   ///< index into CrackPath::branches
  double angle = 0.0;  ///< signed angle [rad] from the pre-crack direction (pointing
                       ///< out of the tip) to the branch's initial direction, (-pi, pi]
};

/// One connected 2D crack: a tree of branches split at junctions.
struct CrackPath {
  std::vector<Polyline> branches;
  std::vector<Vec3> tips;       ///< free branch ends (not junctions, not pre-cut tips)
  std::vector<Vec3> junctions;  ///< branch points (degree >= 3)
  std::vector<Kink> kinks;
  double length = 0.0;  ///< sum of branch lengths [m]
  double weight = 0.0;  ///< total bond weight of the component
  Index bonds = 0;      ///< undirected bonds in the component
};

/// One connected 3D crack surface (height field over its best-fit plane).
struct CrackSurface {
  std::vector<Vec3> vertices;
  std::vector<std::array<Index, 3>> triangles;
  std::vector<std::array<Vec3, 2>> front;  ///< boundary segments of the surface
  Vec3 normal{};                           ///< best-fit plane normal
  double area = 0.0;                       ///< [m^2]
  bool height_field = true;  ///< false when the surface folds over its plane (area approximate)
  double weight = 0.0;
  Index bonds = 0;
};

/// 2D: medial polylines of the midpoint band. Method: components of a d-grid of the
/// midpoints; per-cell weighted centroids on a `cell` grid, each moved onto the band's
/// centre line by a local weighted quadratic fit (moving least squares, radius
/// fit_radius); Euclidean minimum spanning tree of the moved centroids; spurs shorter
/// than spur_length pruned; split at junctions; each branch smoothed lightly; free ends
/// placed where the band's mass balance puts the end of a uniform crossing density.
std::vector<CrackPath> extract_paths(const BondCloud& cloud, double spacing, double horizon,
                                     const ExtractOptions& options = {});

/// 3D: per component, a height field over the weighted best-fit plane: on a d/2 grid,
/// the kernel density of midpoints and a local weighted linear fit of the height
/// (radius fit_radius); the surface is the part where the density exceeds half its
/// interior value (marching squares), triangulated.
std::vector<CrackSurface> extract_surfaces(const BondCloud& cloud, double spacing, double horizon,
                                           const ExtractOptions& options = {});

/// A pre-cut crack as stored in the model (2D polyline / 3D triangles).
struct PrecutCrack {
  std::string name;
  Polyline path;      ///< 2D
  double size = 0.0;  ///< length (2D) or area (3D) [m or m^2]
};

/// Cracks of one step, pre-cut separated from new growth.
struct StepCracks {
  Index step = 0;
  double time = 0.0;
  int dim = 2;
  Index broken_bonds = 0;  ///< undirected, pre-cut included
  Index precut_bonds = 0;  ///< undirected
  std::vector<PrecutCrack> precut;
  std::vector<CrackPath> paths;        ///< 2D growth
  std::vector<CrackSurface> surfaces;  ///< 3D growth
  double growth_size() const;          ///< total growth length (2D) or area (3D)
};

/// Extracts the growth of one step: bonds with broken[b] && !precut[b]; attaches kinks
/// to branches starting within horizon of a pre-cut crack's end (2D).
StepCracks analyse_step(const io::Model& model, const std::vector<std::uint8_t>& broken, Index step,
                        double time, const ExtractOptions& options = {});

/// The 2D growth of a step as polylines (every branch of every path), then the pre-cut
/// cracks' paths when with_precut.
std::vector<Polyline> growth_lines(const StepCracks& cracks, bool with_precut);

/// Signed angle [rad] from direction a to direction b (2D, first two components).
double signed_angle(const Vec3& a, const Vec3& b);

nlohmann::json to_json(const StepCracks& cracks, bool with_geometry = true);
/// CSV of every branch's vertices (2D: crack,branch,vertex,x,y,arclength) or every
/// surface's summary (3D: crack,area,bonds,normal_x,normal_y,normal_z,height_field).
std::string to_csv(const StepCracks& cracks);

}  // namespace ppm::post
