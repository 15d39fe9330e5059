// `ppm-post render`: off-screen contour maps of a field over the points (reference or
// deformed configuration), one panel per (results file, step), PNG output.
//
// Each point is drawn as a rectangle (2D, flat colours: the pixel colour is exactly the
// colour map's entry) or a cube of side point_size * d (3D, lit). In 2D the rectangle
// of point i reaches, along each axis and on each side, half-way to its lattice
// neighbour there when the bond to it is intact (in the drawn, possibly magnified
// deformed configuration), and d/2 otherwise (no neighbour, or the bond is broken):
// rows pulled apart by a magnified elastic stretch stay closed, a crack opens as a gap.
// Both half-widths are multiplied by point_size; in the reference configuration every
// rectangle is the square of side point_size * d. One colour map and one
// range for all panels; the colour bar at the right is titled "<field> [<unit>]"; panels
// are labelled "(a) t = ... s", "(b) ..." when there are several, "t = ... s" otherwise.
// 3D views: a camera (azimuth/elevation about the model centre, zoom), a threshold on any
// field (e.g. damage >= 0.3 shows crack surfaces inside a block) and a clipping plane.
#pragma once

#include <sys/types.h>

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace ppm::post {

/// A polyline drawn over every 2D panel (crack paths), world coordinates [m] of the
/// drawn configuration, in front of the points.
struct Overlay {
  std::vector<std::array<double, 3>> vertices;
  std::array<double, 3> color{0.0, 0.0, 0.0};  ///< RGB 0..1
  double width = 3.0;                          ///< line width [px]
  std::string label;  ///< legend entry (drawn in `color` at the panel's top right)
};

struct RenderOptions {
  std::vector<std::string> results;  ///< one or more results.h5 files (>= 1)
  std::vector<std::string> labels;   ///< one per results file (or none): "(a) LABEL, t = ..."
  std::string field = "damage";      ///< see scalar_field() in render_fields.hpp
  std::string steps = "last";        ///< "last", "first", "all" or "a,b,c" (per file)
  bool deformed = false;
  double scale = 1.0;  ///< displacement magnification for deformed views
  std::string output;  ///< .png
  std::string title;   ///< figure title (top strip); empty = no title strip
  std::optional<std::pair<double, double>> range;  ///< colour range; default: data range
  std::string units;                               ///< display unit (kPa, MPa, mm, ...)
  std::string colormap = "rainbow";                ///< rainbow | viridis | coolwarm | gray
  int panel_width = 800;
  int panel_height = 600;
  int columns = 0;          ///< panels per row; 0 = all in one row (up to 4)
  double point_size = 1.0;  ///< glyph side in units of the lattice spacing d
  // 3D view.
  double azimuth = 30.0;    ///< degrees about the vertical axis, from the -y side
  double elevation = 20.0;  ///< degrees above the horizontal
  double zoom = 1.0;
  std::string threshold_field;  ///< empty = none; show points with value in [min, max]
  double threshold_min = -std::numeric_limits<double>::infinity();
  double threshold_max = std::numeric_limits<double>::infinity();
  std::optional<std::array<double, 6>> clip;  ///< origin, normal: removes (x-o).n > 0
  /// 2D: xmin, xmax, ymin, ymax [m]: only the points inside are drawn, and the view fits
  /// them (a zoom on a crack tip, say).
  std::optional<std::array<double, 4>> window;
  bool force_xvfb = false;        ///< start a private Xvfb even when $DISPLAY works
  std::vector<Overlay> overlays;  ///< 2D only; polylines on every panel
};

/// Where a panel's model landed in the image (display pixels, origin bottom-left as
/// vtkPNGReader returns it). 2D only: the mapping world -> pixel is affine per axis.
struct PanelInfo {
  std::string label;    ///< "(a) t = ..." or "t = ..."
  std::string results;  ///< file of this panel
  Index step = 0;
  double time = 0.0;
  std::array<double, 4> world{};     ///< xmin, xmax, ymin, ymax of the drawn points [m]
  std::array<double, 4> pixel{};     ///< the same corners in display pixels
  std::array<int, 4> viewport_px{};  ///< x0, y0, x1, y1 of the panel in pixels
  Index points_drawn = 0;
};

struct RenderResult {
  int width = 0, height = 0;
  std::vector<PanelInfo> panels;
  std::pair<double, double> range;    ///< colour range used (display units)
  std::array<int, 3> top_color{};     ///< RGB 0..255 of the range's top
  std::array<int, 3> bottom_color{};  ///< RGB 0..255 of the range's bottom
  std::array<int, 4> colorbar_px{};   ///< x0, y0, x1, y1 of the colour-bar renderer
  std::string colorbar_title;
  bool started_xvfb = false;
  pid_t xvfb_pid = 0;
  double render_seconds = 0.0;  ///< scene build + render + PNG capture (no file reading)
};

/// Renders the figure and writes options.output atomically. Throws ppm::InputError on a
/// missing field/step, a threshold/clip that leaves no point, or no X server obtainable.
RenderResult render_figure(const RenderOptions& options);

}  // namespace ppm::post
