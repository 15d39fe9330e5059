// Comparison of crack paths and load curves against references (ppm-post compare).
#pragma once

#include <string>
#include <vector>

#include "core/types.hpp"
#include "post/crack_path.hpp"

namespace ppm::post {

/// Distance from p to a set of polylines (exact point-to-segment distances).
double distance_to_polylines(const Vec3& p, const std::vector<Polyline>& lines);

/// Distance from p to the triangle (a, b, c) (exact; degenerate triangles as segments).
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// Points along the polylines: every vertex, and points at most `step` apart on each
/// segment, each with the arclength it stands for (for means).
struct Samples {
  std::vector<Vec3> x;
  std::vector<double> weight;
};
Samples sample_polylines(const std::vector<Polyline>& lines, double step);

struct PathComparison {
  double hausdorff = 0.0;       ///< symmetric Hausdorff distance [m]
  double mean_deviation = 0.0;  ///< arclength mean of the path's distance to the reference
  double max_deviation = 0.0;   ///< sup of the path's distance to the reference
  double length = 0.0;          ///< total length of the path
  double reference_length = 0.0;
  double length_ratio = 0.0;  ///< length / reference_length
  double tip_distance = 0.0;  ///< max over reference tips of the distance to the nearest tip
};

/// Compares paths with a reference. The Hausdorff distance and the deviations are
/// evaluated on samples `step` apart (the error of a sampled sup is at most step; it is
/// exact where the distance is attained at vertices, e.g. rigid shifts of straight
/// lines). Reference tips are the last vertex of every reference polyline (a reference
/// runs from the crack's origin to its tip); `tips` are the path's tips (if empty, the
/// end points of every path polyline).
PathComparison compare_paths(const std::vector<Polyline>& paths, const std::vector<Vec3>& tips,
                             const std::vector<Polyline>& reference, double step);

/// Polylines from a CSV file: one point per line, x,y[,z] (further columns ignored);
/// a first line that is not numeric is a header; a blank line starts a new polyline.
/// Throws InputError naming the file and line on a malformed row.
std::vector<Polyline> read_polyline_csv(const std::string& path);

/// A curve y(x) (load against displacement).
struct Curve {
  std::vector<double> x, y;
};

/// The two columns `xcol`, `ycol` (0-based) of a CSV file; header optional; '#' comments.
Curve read_curve_csv(const std::string& path, int xcol = 0, int ycol = 1);

struct CurveComparison {
  double peak = 0.0, peak_x = 0.0;          ///< largest |y| of the run (signed) and its x
  double ref_peak = 0.0, ref_peak_x = 0.0;  ///< same for the reference
  double peak_ratio = 0.0;                  ///< peak / ref_peak
  double rms_difference = 0.0;              ///< RMS of y - y_ref over the common x range
  double max_difference = 0.0;              ///< max |y - y_ref| there
  double relative_rms = 0.0;                ///< rms_difference / |ref_peak|
  double x_min = 0.0, x_max = 0.0;          ///< the common range
  Index samples = 0;
};

/// Peaks and the distance between two curves: both linearly interpolated at the union
/// of their x values inside the common range (x must be monotone in each curve).
CurveComparison compare_curves(const Curve& run, const Curve& reference);

}  // namespace ppm::post
