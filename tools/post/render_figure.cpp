#include "post/render_figure.hpp"

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkColorTransferFunction.h>
#include <vtkCubeSource.h>
#include <vtkDoubleArray.h>
#include <vtkGlyph3DMapper.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkOutlineSource.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkTypeInt64Array.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <unordered_map>

#include <spdlog/spdlog.h>

#include "core/error.hpp"
#include "io/results_file.hpp"
#include "post/render_display.hpp"
#include "post/render_fields.hpp"
#include "post/vtk_export.hpp"

namespace ppm::post {

namespace fs = std::filesystem;

namespace {

constexpr int kTitleHeight = 48;     // px, top strip when a title is given
constexpr int kLabelHeight = 36;     // px, panel label band
constexpr int kColorbarWidth = 150;  // px, right strip
constexpr int kPad = 12;             // px around the drawing

/// A panel's data, read before any rendering.
struct PanelData {
  std::string results;
  std::string label;  ///< the file's RenderOptions::labels entry (empty: none)
  Index step = 0;
  double time = 0.0;
  int dim = 2;
  double spacing = 0.0;
  std::vector<double> xyz;  ///< [n*3] drawn points (after threshold and clip)
  std::vector<double> value;
  std::vector<double> rect;            ///< 2D: [n*4] x0, x1, y0, y1 of each drawn rectangle
  std::array<double, 6> all_bounds{};  ///< bounds of every point (for the 3D outline)
};

/// 2D rectangles of every point (see the header): rect[4i..4i+3] = x0, x1, y0, y1 [m].
/// `x` holds the drawn coordinates [n*2]; a bond counts as intact when neither of its
/// two directed entries is flagged in `broken` (the pre-cut flags when no step flags
/// are stored).
std::vector<double> point_rectangles(const io::Model& m, const std::vector<double>& x,
                                     const std::vector<std::uint8_t>& broken, double point_size) {
  const Index n = m.points.size();
  const double d = m.points.spacing;
  const auto& fam = m.family;
  const auto& flags = broken.empty() ? fam.precut : broken;
  std::vector<double> rect(4 * n);
  const bool have_lattice = static_cast<Index>(m.points.lattice.size()) == 2 * n;
  std::unordered_map<std::int64_t, Index> at;
  std::int64_t lo[2] = {0, 0}, width = 1;
  if (have_lattice) {
    std::int64_t hi[2] = {0, 0};
    for (int a = 0; a < 2; ++a) {
      lo[a] = hi[a] = n > 0 ? m.points.lattice[a] : 0;
      for (Index i = 0; i < n; ++i) {
        lo[a] = std::min(lo[a], m.points.lattice[2 * i + a]);
        hi[a] = std::max(hi[a], m.points.lattice[2 * i + a]);
      }
    }
    width = hi[0] - lo[0] + 3;
    at.reserve(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i)
      at.emplace(
          (m.points.lattice[2 * i] - lo[0] + 1) + width * (m.points.lattice[2 * i + 1] - lo[1] + 1),
          i);
  }
  auto intact_neighbour = [&](Index i, int axis, int sign) -> Index {
    if (!have_lattice || fam.neighbors.empty()) return -1;
    std::int64_t li[2] = {m.points.lattice[2 * i] - lo[0] + 1,
                          m.points.lattice[2 * i + 1] - lo[1] + 1};
    li[axis] += sign;
    auto it = at.find(li[0] + width * li[1]);
    if (it == at.end()) return -1;
    const Index j = it->second;
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      if (fam.neighbors[b] != j) continue;
      const Index rb = fam.reverse.empty() ? b : fam.reverse[b];
      const bool cut = (!flags.empty() && (flags[b] != 0 || flags[rb] != 0));
      return cut ? -1 : j;
    }
    return -1;
  };
  for (Index i = 0; i < n; ++i)
    for (int a = 0; a < 2; ++a)
      for (int sign : {-1, 1}) {
        double h = 0.5 * d;
        if (const Index j = intact_neighbour(i, a, sign); j >= 0)
          h = std::clamp(0.5 * std::abs(x[2 * j + a] - x[2 * i + a]), 0.05 * d, 4.0 * d);
        rect[4 * i + 2 * a + (sign > 0 ? 1 : 0)] = x[2 * i + a] + sign * point_size * h;
      }
  return rect;
}

vtkSmartPointer<vtkLookupTable> make_lut(const std::string& name, double lo, double hi,
                                         const std::string& file) {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(256);
  lut->SetRange(lo, hi);
  if (name == "rainbow") {
    lut->SetHueRange(0.667, 0.0);
    lut->SetSaturationRange(1.0, 1.0);
    lut->SetValueRange(1.0, 1.0);
    lut->Build();
  } else {
    vtkNew<vtkColorTransferFunction> ctf;
    if (name == "viridis") {
      ctf->AddRGBPoint(0.00, 0.267, 0.005, 0.329);
      ctf->AddRGBPoint(0.25, 0.229, 0.322, 0.546);
      ctf->AddRGBPoint(0.50, 0.128, 0.567, 0.551);
      ctf->AddRGBPoint(0.75, 0.369, 0.789, 0.383);
      ctf->AddRGBPoint(1.00, 0.993, 0.906, 0.144);
    } else if (name == "coolwarm") {
      ctf->SetColorSpaceToDiverging();
      ctf->AddRGBPoint(0.0, 0.230, 0.299, 0.754);
      ctf->AddRGBPoint(0.5, 0.865, 0.865, 0.865);
      ctf->AddRGBPoint(1.0, 0.706, 0.016, 0.150);
    } else if (name == "gray") {
      ctf->AddRGBPoint(0.0, 1.0, 1.0, 1.0);
      ctf->AddRGBPoint(1.0, 0.0, 0.0, 0.0);
    } else {
      throw InputError(file, "--colormap " + name + ": one of rainbow, viridis, coolwarm, gray");
    }
    for (int k = 0; k < 256; ++k) {
      double rgb[3];
      ctf->GetColor(k / 255.0, rgb);
      lut->SetTableValue(k, rgb[0], rgb[1], rgb[2], 1.0);
    }
  }
  lut->SetNanColor(0.75, 0.75, 0.75, 1.0);
  return lut;
}

std::array<int, 3> rgb255(vtkLookupTable* lut, int index) {
  double c[4];
  lut->GetTableValue(index, c);
  return {static_cast<int>(std::lround(c[0] * 255)), static_cast<int>(std::lround(c[1] * 255)),
          static_cast<int>(std::lround(c[2] * 255))};
}

std::string time_text(double t) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "t = %.4g s", t);
  return buf;
}

/// Reads every panel: coordinates (deformed if asked), the scalar values, threshold, clip.
std::vector<PanelData> read_panels(const RenderOptions& o, std::string& unit_title) {
  std::vector<PanelData> panels;
  for (std::size_t file = 0; file < o.results.size(); ++file) {
    const std::string& path = o.results[file];
    io::ResultsReader reader(path);
    const auto& m = reader.model();
    const int dim = m.points.dim;
    const Index n = m.points.size();
    std::vector<Index> steps = parse_steps(o.steps, reader.steps(), path);
    if (steps.empty()) steps = reader.steps();
    for (Index k : steps) {
      const io::StepData s = reader.read_step(k);
      const ScalarField f = scalar_field(s, o.field, dim, o.units, path);
      unit_title = f.title();
      std::vector<double> thr;
      if (!o.threshold_field.empty())
        thr = scalar_field(s, o.threshold_field, dim, "", path).values;
      const std::vector<double>* u = nullptr;
      if (o.deformed) {
        auto it = s.fields.find("displacement");
        if (it == s.fields.end())
          throw InputError(path, "/steps/" + std::to_string(k) +
                                     "/displacement: needed for --deformed, not stored");
        u = &it->second.values;
      }
      PanelData p;
      p.results = path;
      if (!o.labels.empty()) p.label = o.labels[file];
      p.step = k;
      p.time = s.time;
      p.dim = dim;
      p.spacing = m.points.spacing;
      p.all_bounds = {1e300, -1e300, 1e300, -1e300, 1e300, -1e300};
      p.xyz.reserve(3 * n);
      p.value.reserve(n);
      std::vector<Index> kept;
      kept.reserve(n);
      for (Index i = 0; i < n; ++i) {
        double x[3] = {0.0, 0.0, 0.0};
        for (int c = 0; c < dim; ++c) {
          x[c] = m.points.x[i * dim + c];
          if (u) x[c] += o.scale * (*u)[i * dim + c];
        }
        for (int c = 0; c < 3; ++c) {
          p.all_bounds[2 * c] = std::min(p.all_bounds[2 * c], x[c]);
          p.all_bounds[2 * c + 1] = std::max(p.all_bounds[2 * c + 1], x[c]);
        }
        if (!thr.empty() && !(thr[i] >= o.threshold_min && thr[i] <= o.threshold_max)) continue;
        if (o.clip) {
          const auto& q = *o.clip;
          const double side = (x[0] - q[0]) * q[3] + (x[1] - q[1]) * q[4] + (x[2] - q[2]) * q[5];
          if (side > 0.0) continue;
        }
        if (o.window) {
          const auto& w = *o.window;
          if (x[0] < w[0] || x[0] > w[1] || x[1] < w[2] || x[1] > w[3]) continue;
        }
        p.xyz.insert(p.xyz.end(), x, x + 3);
        p.value.push_back(f.values[i]);
        kept.push_back(i);
      }
      if (p.value.empty())
        throw InputError(path, "/steps/" + std::to_string(k) +
                                   ": no point left to draw after --threshold/--clip/--window");
      if (dim == 2) {
        // Rectangles from every point's drawn position, then kept for the drawn ones.
        std::vector<double> x2(2 * n);
        for (Index i = 0; i < n; ++i)
          for (int c = 0; c < 2; ++c)
            x2[2 * i + c] = m.points.x[2 * i + c] + (u ? o.scale * (*u)[2 * i + c] : 0.0);
        const std::vector<double> all = point_rectangles(m, x2, s.broken, o.point_size);
        p.rect.reserve(4 * p.value.size());
        for (Index i : kept) p.rect.insert(p.rect.end(), &all[4 * i], &all[4 * i] + 4);
      }
      panels.push_back(std::move(p));
    }
  }
  return panels;
}

}  // namespace

RenderResult render_figure(const RenderOptions& o) {
  if (o.results.empty()) throw InputError("ppm-post", "render: no results file given");
  if (o.output.empty()) throw InputError("ppm-post", "render: -o/--output is required");
  if (!o.labels.empty() && o.labels.size() != o.results.size())
    throw InputError("ppm-post", "render: --labels needs one label per results file (" +
                                     std::to_string(o.results.size()) + "), got " +
                                     std::to_string(o.labels.size()));
  RenderResult result;
  std::string bar_title;
  std::vector<PanelData> panels = read_panels(o, bar_title);
  result.colorbar_title = bar_title;

  // One range for every panel.
  double lo = 0.0, hi = 1.0;
  if (o.range) {
    lo = o.range->first, hi = o.range->second;
  } else if (o.field != "damage") {
    lo = 1e300, hi = -1e300;
    for (const auto& p : panels)
      for (double v : p.value)
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    if (lo > hi) lo = 0.0, hi = 1.0;
  }
  if (!(hi > lo)) {
    const double pad = lo == 0.0 ? 0.5 : 0.01 * std::abs(lo);
    lo -= pad, hi += pad;
  }
  result.range = {lo, hi};
  auto lut = make_lut(o.colormap, lo, hi, o.results.front());
  result.top_color = rgb255(lut, 255);
  result.bottom_color = rgb255(lut, 0);

  const int np = static_cast<int>(panels.size());
  const int cols = o.columns > 0 ? std::min(o.columns, np) : std::min(np, 4);
  const int rows = (np + cols - 1) / cols;
  const int title_h = o.title.empty() ? 0 : kTitleHeight;
  const int pw = o.panel_width, ph = o.panel_height;
  const int width = cols * pw + kColorbarWidth;
  const int height = rows * ph + title_h;
  result.width = width, result.height = height;

  // The X display must outlive every VTK rendering object below.
  DisplayGuard display(width, height, o.force_xvfb);
  result.started_xvfb = display.started_xvfb();
  result.xvfb_pid = display.xvfb_pid();
  const auto t0 = std::chrono::steady_clock::now();
  {
    vtkNew<vtkRenderWindow> window;
    window->SetOffScreenRendering(1);
    window->SetMultiSamples(0);
    window->SetSize(width, height);
    window->SetAlphaBitPlanes(0);

    std::vector<vtkSmartPointer<vtkRenderer>> renderers;
    for (int q = 0; q < np; ++q) {
      const PanelData& p = panels[q];
      const int r = q / cols, c = q % cols;
      const int x0 = c * pw, y1 = height - title_h - r * ph, y0 = y1 - ph;
      auto ren = vtkSmartPointer<vtkRenderer>::New();
      ren->SetViewport(double(x0) / width, double(y0) / height, double(x0 + pw) / width,
                       double(y1) / height);
      ren->SetBackground(1.0, 1.0, 1.0);
      window->AddRenderer(ren);
      renderers.push_back(ren);

      const Index n = static_cast<Index>(p.value.size());
      vtkNew<vtkDoubleArray> coords;
      coords->SetNumberOfComponents(3);
      coords->SetNumberOfTuples(n);
      std::copy(p.xyz.begin(), p.xyz.end(), coords->GetPointer(0));
      vtkNew<vtkPoints> pts;
      pts->SetData(coords);
      vtkNew<vtkDoubleArray> vals;
      vals->SetName("value");
      vals->SetNumberOfTuples(n);
      std::copy(p.value.begin(), p.value.end(), vals->GetPointer(0));
      vtkNew<vtkPolyData> pd;
      pd->SetPoints(pts);
      pd->GetPointData()->SetScalars(vals);

      const double side = o.point_size * p.spacing;
      vtkNew<vtkActor> actor;
      // Drawn extent of the points' rectangles (2D) or cubes (3D), for the camera fit.
      std::array<double, 4> drawn = {1e300, -1e300, 1e300, -1e300};
      if (p.dim == 2) {
        // One flat quad per point, coloured by its cell scalar.
        vtkNew<vtkDoubleArray> corners;
        corners->SetNumberOfComponents(3);
        corners->SetNumberOfTuples(4 * n);
        double* c = corners->GetPointer(0);
        vtkNew<vtkTypeInt64Array> offsets, conn;
        offsets->SetNumberOfValues(n + 1);
        conn->SetNumberOfValues(4 * n);
        for (Index i = 0; i < n; ++i) {
          const double* r = &p.rect[4 * i];
          const double qx[4] = {r[0], r[1], r[1], r[0]}, qy[4] = {r[2], r[2], r[3], r[3]};
          for (int v = 0; v < 4; ++v) {
            c[12 * i + 3 * v] = qx[v], c[12 * i + 3 * v + 1] = qy[v], c[12 * i + 3 * v + 2] = 0.0;
            conn->SetValue(4 * i + v, 4 * i + v);
          }
          offsets->SetValue(i, 4 * i);
          drawn[0] = std::min(drawn[0], r[0]), drawn[1] = std::max(drawn[1], r[1]);
          drawn[2] = std::min(drawn[2], r[2]), drawn[3] = std::max(drawn[3], r[3]);
        }
        offsets->SetValue(n, 4 * n);
        vtkNew<vtkPoints> qpts;
        qpts->SetData(corners);
        vtkNew<vtkCellArray> quads;
        quads->SetData(offsets, conn);
        vtkNew<vtkPolyData> qd;
        qd->SetPoints(qpts);
        qd->SetPolys(quads);
        qd->GetCellData()->SetScalars(vals);
        vtkNew<vtkPolyDataMapper> mapper;
        mapper->SetInputData(qd);
        mapper->SetLookupTable(lut);
        mapper->SetScalarRange(lo, hi);
        mapper->SetScalarModeToUseCellData();
        mapper->ScalarVisibilityOn();
        mapper->SetUseLookupTableScalarRange(true);
        actor->SetMapper(mapper);
        actor->GetProperty()->LightingOff();
        // Overlays in front of the quads (the camera looks down -z).
        int legend_line = 0;
        for (std::size_t k = 0; k < o.overlays.size(); ++k) {
          const Overlay& ov = o.overlays[k];
          if (ov.vertices.size() < 2) continue;
          vtkNew<vtkPoints> lp;
          lp->SetDataTypeToDouble();
          std::vector<vtkIdType> ids;
          for (const auto& v : ov.vertices)
            ids.push_back(lp->InsertNextPoint(v[0], v[1], 0.25 * side));
          vtkNew<vtkCellArray> line;
          line->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
          vtkNew<vtkPolyData> ld;
          ld->SetPoints(lp);
          ld->SetLines(line);
          vtkNew<vtkPolyDataMapper> lm;
          lm->SetInputData(ld);
          lm->ScalarVisibilityOff();
          vtkNew<vtkActor> la;
          la->SetMapper(lm);
          la->GetProperty()->SetColor(ov.color[0], ov.color[1], ov.color[2]);
          la->GetProperty()->SetLineWidth(static_cast<float>(ov.width));
          la->GetProperty()->LightingOff();
          ren->AddActor(la);
          if (!ov.label.empty()) {
            vtkNew<vtkTextActor> legend;
            legend->SetInput(ov.label.c_str());
            auto* tp = legend->GetTextProperty();
            tp->SetColor(ov.color[0], ov.color[1], ov.color[2]);
            tp->SetFontSize(16);
            tp->SetJustificationToRight();
            tp->SetVerticalJustificationToTop();
            legend->SetPosition(pw - kPad, ph - 8 - 20.0 * legend_line++);
            ren->AddActor2D(legend);
          }
        }
      } else {
        vtkNew<vtkGlyph3DMapper> mapper;
        mapper->SetInputData(pd);
        vtkNew<vtkCubeSource> cube;
        cube->SetXLength(side), cube->SetYLength(side), cube->SetZLength(side);
        cube->Update();
        mapper->SetSourceData(cube->GetOutput());
        mapper->SetScaling(false);
        mapper->SetOrient(false);
        mapper->SetLookupTable(lut);
        mapper->SetScalarRange(lo, hi);
        mapper->SetScalarModeToUsePointData();
        mapper->ScalarVisibilityOn();
        mapper->SetUseLookupTableScalarRange(true);
        actor->SetMapper(mapper);
        actor->GetProperty()->SetAmbient(0.35);
        actor->GetProperty()->SetDiffuse(0.65);
      }
      ren->AddActor(actor);

      // Drawn extent.
      std::array<double, 6> b = {1e300, -1e300, 1e300, -1e300, 1e300, -1e300};
      for (Index i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) {
          b[2 * a] = std::min(b[2 * a], p.xyz[3 * i + a]);
          b[2 * a + 1] = std::max(b[2 * a + 1], p.xyz[3 * i + a]);
        }
      PanelInfo info;
      info.results = p.results;
      info.step = p.step;
      info.time = p.time;
      info.points_drawn = n;
      info.world = {b[0], b[1], b[2], b[3]};
      info.viewport_px = {x0, y0, x0 + pw, y1};
      const std::string text =
          p.label.empty() ? time_text(p.time) : p.label + ", " + time_text(p.time);
      info.label =
          np > 1 ? "(" + std::string(1, static_cast<char>('a' + q % 26)) + ") " + text : text;

      vtkCamera* cam = ren->GetActiveCamera();
      if (p.dim == 2) {
        // Parallel projection fitting the drawn rectangles below the label band (one
        // more legend line per overlay beyond the first).
        const int legend_lines =
            static_cast<int>(std::count_if(o.overlays.begin(), o.overlays.end(),
                                           [](const Overlay& v) { return !v.label.empty(); }));
        const int label_h = kLabelHeight + 20 * std::max(0, legend_lines - 1);
        const double wx = drawn[1] - drawn[0], wy = drawn[3] - drawn[2];
        const double s = std::max(wx / (pw - 2.0 * kPad), wy / (ph - label_h - 2.0 * kPad));
        const double cx = 0.5 * (drawn[0] + drawn[1]),
                     cy = 0.5 * (drawn[2] + drawn[3]) + s * label_h / 2;
        cam->ParallelProjectionOn();
        cam->SetFocalPoint(cx, cy, 0.0);
        cam->SetPosition(cx, cy, 1.0);
        cam->SetViewUp(0.0, 1.0, 0.0);
        cam->SetParallelScale(s * ph / 2.0);
        ren->ResetCameraClippingRange(drawn[0] - side, drawn[1] + side, drawn[2] - side,
                                      drawn[3] + side, -side, side);
      } else {
        // Context: the outline of the whole model when points are hidden.
        if (!o.threshold_field.empty() || o.clip) {
          vtkNew<vtkOutlineSource> outline;
          outline->SetBounds(p.all_bounds.data());
          vtkNew<vtkPolyDataMapper> om;
          om->SetInputConnection(outline->GetOutputPort());
          vtkNew<vtkActor> oa;
          oa->SetMapper(om);
          oa->GetProperty()->SetColor(0.2, 0.2, 0.2);
          oa->GetProperty()->LightingOff();
          ren->AddActor(oa);
        }
        const double* ab = p.all_bounds.data();
        const double cx = 0.5 * (ab[0] + ab[1]), cy = 0.5 * (ab[2] + ab[3]),
                     cz = 0.5 * (ab[4] + ab[5]);
        cam->SetFocalPoint(cx, cy, cz);
        cam->SetPosition(cx, cy - 1.0, cz);
        cam->SetViewUp(0.0, 0.0, 1.0);
        ren->ResetCamera(p.all_bounds.data());
        cam->Azimuth(o.azimuth);
        cam->Elevation(o.elevation);
        cam->OrthogonalizeViewUp();
        cam->Zoom(o.zoom);
        ren->ResetCameraClippingRange(p.all_bounds.data());
      }

      vtkNew<vtkTextActor> label;
      label->SetInput(info.label.c_str());
      label->GetTextProperty()->SetColor(0.0, 0.0, 0.0);
      label->GetTextProperty()->SetFontSize(20);
      label->GetTextProperty()->SetVerticalJustificationToTop();
      label->SetPosition(kPad, ph - 8);
      ren->AddActor2D(label);
      result.panels.push_back(info);
    }

    // Colour bar strip at the right.
    auto bar_ren = vtkSmartPointer<vtkRenderer>::New();
    const int bx0 = cols * pw, by1 = height - title_h;
    bar_ren->SetViewport(double(bx0) / width, 0.0, 1.0, double(by1) / height);
    bar_ren->SetBackground(1.0, 1.0, 1.0);
    result.colorbar_px = {bx0, 0, width, by1};
    vtkNew<vtkScalarBarActor> bar;
    bar->SetLookupTable(lut);
    bar->SetMaximumNumberOfColors(256);
    bar->SetTitle(bar_title.c_str());
    bar->SetNumberOfLabels(5);
    bar->SetOrientationToVertical();
    bar->SetUnconstrainedFontSize(true);
    bar->SetBarRatio(0.3);
    bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    bar->GetPositionCoordinate()->SetValue(0.08, 0.08);
    bar->SetWidth(0.84);
    bar->SetHeight(0.84);
    for (vtkTextProperty* tp : {bar->GetTitleTextProperty(), bar->GetLabelTextProperty()}) {
      tp->SetColor(0.0, 0.0, 0.0);
      tp->ShadowOff();
      tp->ItalicOff();
      tp->BoldOff();
    }
    bar->GetTitleTextProperty()->SetFontSize(16);
    bar->GetLabelTextProperty()->SetFontSize(14);
    bar_ren->AddActor2D(bar);
    window->AddRenderer(bar_ren);

    if (title_h > 0) {
      auto title_ren = vtkSmartPointer<vtkRenderer>::New();
      title_ren->SetViewport(0.0, double(height - title_h) / height, 1.0, 1.0);
      title_ren->SetBackground(1.0, 1.0, 1.0);
      vtkNew<vtkTextActor> title;
      title->SetInput(o.title.c_str());
      title->GetTextProperty()->SetColor(0.0, 0.0, 0.0);
      title->GetTextProperty()->SetFontSize(24);
      title->GetTextProperty()->SetJustificationToCentered();
      title->GetTextProperty()->SetVerticalJustificationToCentered();
      title->SetPosition(width / 2.0, title_h / 2.0);
      title_ren->AddActor2D(title);
      window->AddRenderer(title_ren);
    }

    window->Render();
    // Where the panels' extents landed (2D; affine per axis).
    for (int q = 0; q < np; ++q) {
      auto& info = result.panels[q];
      vtkRenderer* ren = renderers[q];
      double d0[3], d1[3];
      ren->SetWorldPoint(info.world[0], info.world[2], 0.0, 1.0);
      ren->WorldToDisplay();
      ren->GetDisplayPoint(d0);
      ren->SetWorldPoint(info.world[1], info.world[3], 0.0, 1.0);
      ren->WorldToDisplay();
      ren->GetDisplayPoint(d1);
      info.pixel = {d0[0], d1[0], d0[1], d1[1]};
    }

    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(window);
    grab->SetInputBufferTypeToRGB();
    grab->ReadFrontBufferOff();
    grab->Update();
    const std::string tmp = o.output + ".tmp";
    vtkNew<vtkPNGWriter> png;
    png->SetFileName(tmp.c_str());
    png->SetInputConnection(grab->GetOutputPort());
    png->Write();
    std::error_code ec;
    if (png->GetErrorCode() != 0 || !fs::exists(tmp)) {
      fs::remove(tmp, ec);
      throw InputError(o.output, "cannot write PNG");
    }
    fs::rename(tmp, o.output, ec);
    if (ec) throw InputError(o.output, "cannot rename " + tmp + ": " + ec.message());
    window->Finalize();
  }
  result.render_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("wrote {} ({}x{}, {} panel(s), {:.2f} s)", fs::absolute(o.output).string(), width,
               height, np, result.render_seconds);
  return result;
}

}  // namespace ppm::post
