// Tests of ppm-post's VTK part (tools/post/vtk_*.cpp, render_*.cpp) on synthetic results:
// a 2D plate 40 x 20 points (d = 1 mm, m = 3) with a pre-cut crack along y = 9.5 d from
// the left edge to x = 19.5 d, new growth to x = 29.5 d, damage = 1 in the two rows
// beside the crack and decaying over 4 d, an opening displacement.
// - .vtu/.pvd/.vtp read back with VTK's XML readers: same points, fields, region and
//   times bit for bit; broken bonds counted per kind; crack polyline vertices exact.
// - XDMF: this VTK has no IOXdmf2/IOXdmf3 module, so the sidecar is parsed as XML and
//   every HDF reference must name a dataset of results.h5 with the declared dimensions;
//   where ParaView is installed, its XDMF reader (pvbatch) must give the same values.
// - PNG (DISPLAY unset: the private Xvfb path): not blank, colour bar present at the
//   right with the map's end colours, points with damage 1 drawn in the map's top colour
//   and undamaged ones in its bottom colour; the Xvfb process is gone afterwards.
// - 3D threshold/clip: exactly the points passing the filters are drawn.
// - SVG/PDF plots contain vector line primitives, not an embedded image.
// - Deformed x50 renders of a plate stretched 0.4 % with a full-width pre-cut crack
//   opened by w: no white pixel between the rows pulled apart, a white band where the
//   crack opened.
// - report: every number of report.md (and its HTML twin) against the results file and
//   the synthetic oracles; each figure exists and passes pixel statistics.
// - compare --png: both paths drawn where they lie over the damage map.
// - ppm-pre --preview: colour areas of the node-set and pre-cut images against the
//   model's set sizes and damaged points.
#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>
#include <zlib.h>
#include <chrono>
#include <thread>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "discretization/crack.hpp"
#include "discretization/family.hpp"
#include "io/hdf5_file.hpp"
#include "io/model_file.hpp"
#include "io/results_file.hpp"
#include "post/crack_path.hpp"
#include "post/render_display.hpp"
#include "post/render_figure.hpp"
#include "post/render_plot.hpp"
#include "post/report.hpp"
#include "post/vtk_export.hpp"

namespace fs = std::filesystem;

namespace ppm::post::testing {

namespace {

constexpr double kD = 1e-3;         // lattice spacing [m]
constexpr double kCrackY = 9.5e-3;  // crack line
constexpr double kPrecutEnd = 19.5e-3;
constexpr double kGrowthEnd = 29.5e-3;
constexpr double kOpening = 1e-5;         // [m]
constexpr double kStrain = 4e-3;          // stretched plate: uniform strain in y
constexpr double kStretchOpening = 2e-5;  // stretched plate: crack opening [m]

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// A lattice block nx x ny (x nz in 3D) with spacing d, families m = 3, and the given
/// pre-cut cracks applied.
io::Model make_model(int dim, int nx, int ny, int nz, std::vector<discretization::Crack> cracks) {
  io::Model m;
  auto& p = m.points;
  p.dim = dim;
  p.spacing = kD;
  p.origin = {0.0, 0.0, 0.0};
  for (int k = 0; k < (dim == 3 ? nz : 1); ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int idx[3] = {i, j, k};
        for (int c = 0; c < dim; ++c) {
          p.lattice.push_back(idx[c]);
          p.x.push_back(kD * idx[c]);
        }
        p.volume.push_back(std::pow(kD, dim));
        p.region.push_back(i < nx / 2 ? 0 : 1);
      }
  discretization::FamilyOptions fo;
  fo.horizon_ratio = 3.0;
  m.family = discretization::build_families(p, fo);
  discretization::cut_bonds(p, fo, cracks, m.family);
  m.horizon = 3.0 * kD;
  m.cracks = std::move(cracks);
  m.material_names = {"soil", "rock"};
  m.scene_text = "ppm: 1\n";
  m.ppm_version = "test";
  for (int i = 0; i < nx; ++i) {
    m.sets["bottom"].push_back(i);
  }
  return m;
}

/// Distance of a 2D point from the crack segment y = kCrackY, x <= x_end.
double crack_distance(double x, double y, double x_end) {
  const double dx = std::max(0.0, x - x_end);
  return std::hypot(dx, y - kCrackY);
}

/// Step of the synthetic 2D run: the crack has grown to `tip` (>= kPrecutEnd).
io::StepData make_step_2d(const io::Model& m, Index k, double time, double tip) {
  const Index n = m.points.size();
  io::StepData s;
  s.step = k;
  s.time = time;
  io::FieldData u{std::vector<double>(2 * n), 2}, dmg{std::vector<double>(n), 1},
      p{std::vector<double>(n), 1}, e{std::vector<double>(n), 1};
  for (Index i = 0; i < n; ++i) {
    const double x = m.points.x[2 * i], y = m.points.x[2 * i + 1];
    const double dist = crack_distance(x, y, tip);
    dmg.values[i] = dist < kD ? 1.0 : std::clamp(1.0 - (dist - kD) / (4 * kD), 0.0, 1.0);
    const double open = x < tip ? kOpening * (tip - x) / tip : 0.0;
    u.values[2 * i] = 1e-6 * x / 0.04 + 1e-9 * static_cast<double>(i % 7);
    u.values[2 * i + 1] = (y > kCrackY ? 0.5 : -0.5) * open;
    p.values[i] = 1e5 * std::sin(100.0 * x) + 3.0 * y;
    e.values[i] = 250.0 * dmg.values[i];
  }
  s.fields["displacement"] = u;
  s.fields["damage"] = dmg;
  s.fields["pressure"] = p;
  s.fields["dissipated_energy"] = e;
  // Broken: the pre-cut bonds plus every bond crossing the growth segment up to `tip`.
  s.broken = m.family.precut;
  if (tip > kPrecutEnd) {
    auto growth = discretization::crack_from_polyline(
        "growth", {{kPrecutEnd, kCrackY, 0.0}, {tip, kCrackY, 0.0}});
    for (Index i = 0; i < n; ++i)
      for (Index b = m.family.begin(i); b < m.family.end(i); ++b) {
        const Index j = m.family.neighbors[b];
        if (discretization::segment_crosses(growth, m.points.coords(i), m.points.coords(j), 2))
          s.broken[b] = 1;
      }
  }
  return s;
}

io::History make_history(Index rows) {
  io::History h;
  h.dim = 2;
  h.scalar_names = {"time",
                    "mean_displacement_top_y",
                    "dissipated_energy_total",
                    "step_wall_time",
                    "newton_iterations_mech",
                    "newton_iterations_flow",
                    "water_mass_balance_error"};
  for (Index t = 0; t < rows; ++t) {
    const double u = 1e-5 * t;
    h.scalars["time"].push_back(0.1 * t);
    h.scalars["step_wall_time"].push_back(0.01 * static_cast<double>(1 + t % 3));
    h.scalars["newton_iterations_mech"].push_back(static_cast<double>(2 + t % 4));
    h.scalars["newton_iterations_flow"].push_back(static_cast<double>(1 + t % 2));
    h.scalars["water_mass_balance_error"].push_back(1e-9 * static_cast<double>(t % 5) - 2e-9);
    h.scalars["mean_displacement_top_y"].push_back(u);
    h.scalars["dissipated_energy_total"].push_back(t > 10 ? 0.1 * (t - 10) : 0.0);
    // Reaction: linear rise, peak at t = 12, softening.
    const double f = t <= 12 ? 5e4 * t : 6e5 * std::exp(-(t - 12) / 5.0);
    h.reactions["top"].push_back(0.0);
    h.reactions["top"].push_back(f);
  }
  return h;
}

struct Fixture {
  fs::path dir;
  std::string results2d, results3d, results20k, stretched;
  io::Model model2d;
  std::vector<io::StepData> steps2d;
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture fx;
    fx.dir = fs::temp_directory_path() / ("ppm_post_vtk_" + std::to_string(::getpid()));
    fs::remove_all(fx.dir);
    fs::create_directories(fx.dir);
    // 2D plate with a pre-cut crack.
    auto crack = discretization::crack_from_polyline(
        "notch", {{-0.5 * kD, kCrackY, 0.0}, {kPrecutEnd, kCrackY, 0.0}});
    fx.model2d = make_model(2, 40, 20, 1, {crack});
    fx.results2d = (fx.dir / "plate.h5").string();
    {
      io::ResultsWriter w(fx.results2d, fx.model2d, "ppm: 1\n");
      const double tips[3] = {kPrecutEnd, 24.5e-3, kGrowthEnd};
      const Index ks[3] = {0, 10, 20};
      for (int q = 0; q < 3; ++q) {
        fx.steps2d.push_back(make_step_2d(fx.model2d, ks[q], 0.1 * ks[q], tips[q]));
        w.write_step(fx.steps2d.back());
      }
      w.close(make_history(21));
    }
    // 3D block 12^3 with a planar pre-cut crack z = 5.5 d, x <= 5.5 d.
    auto plane = discretization::crack_from_polygon("plane", {{-0.5 * kD, -0.5 * kD, 5.5 * kD},
                                                              {5.5 * kD, -0.5 * kD, 5.5 * kD},
                                                              {5.5 * kD, 11.5 * kD, 5.5 * kD},
                                                              {-0.5 * kD, 11.5 * kD, 5.5 * kD}});
    io::Model m3 = make_model(3, 12, 12, 12, {plane});
    fx.results3d = (fx.dir / "block.h5").string();
    {
      io::ResultsWriter w(fx.results3d, m3, "ppm: 1\n");
      io::StepData s;
      s.step = 5;
      s.time = 2.5;
      const Index n = m3.points.size();
      io::FieldData dmg{std::vector<double>(n), 1}, u{std::vector<double>(3 * n, 0.0), 3};
      for (Index i = 0; i < n; ++i) {
        const double x = m3.points.x[3 * i], z = m3.points.x[3 * i + 2];
        const double dz = std::abs(z - 5.5 * kD), dx = std::max(0.0, x - 5.5 * kD);
        dmg.values[i] = std::clamp(1.0 - (std::hypot(dx, dz) - kD) / (3 * kD), 0.0, 1.0);
        u.values[3 * i + 2] = z > 5.5 * kD ? 1e-6 : -1e-6;
      }
      s.fields["damage"] = dmg;
      s.fields["displacement"] = u;
      s.broken = m3.family.precut;
      w.write_step(s);
      w.close(make_history(3));
    }
    // 20k points (200 x 100) for the timing.
    io::Model big = make_model(2, 200, 100, 1, {});
    fx.results20k = (fx.dir / "big.h5").string();
    {
      io::ResultsWriter w(fx.results20k, big, "ppm: 1\n");
      io::StepData s;
      s.step = 1;
      s.time = 1.0;
      const Index n = big.points.size();
      io::FieldData dmg{std::vector<double>(n), 1};
      for (Index i = 0; i < n; ++i)
        dmg.values[i] = 0.5 + 0.5 * std::sin(300.0 * big.points.x[2 * i]) *
                                  std::cos(200.0 * big.points.x[2 * i + 1]);
      s.fields["damage"] = dmg;
      w.write_step(s);
      w.close(make_history(2));
    }
    // Plate stretched by kStrain in y with a full-width pre-cut crack along y = 9.5 d
    // opened by kStretchOpening: no damage, every bond intact but the pre-cut ones.
    {
      auto cut = discretization::crack_from_polyline(
          "cut", {{-0.5 * kD, kCrackY, 0.0}, {40.5 * kD, kCrackY, 0.0}});
      io::Model m = make_model(2, 40, 20, 1, {cut});
      fx.stretched = (fx.dir / "stretched.h5").string();
      io::ResultsWriter w(fx.stretched, m, "ppm: 1\n");
      io::StepData s;
      s.step = 1;
      s.time = 1.0;
      const Index n = m.points.size();
      io::FieldData u{std::vector<double>(2 * n, 0.0), 2}, dmg{std::vector<double>(n, 0.0), 1};
      for (Index i = 0; i < n; ++i) {
        const double y = m.points.x[2 * i + 1];
        u.values[2 * i + 1] = kStrain * y + (y > kCrackY ? 0.5 : -0.5) * kStretchOpening;
      }
      s.fields["displacement"] = u;
      s.fields["damage"] = dmg;
      s.broken = m.family.precut;
      w.write_step(s);
      w.close(make_history(2));
    }
    // Every render must find its own X server (the Xvfb path of DisplayGuard).
    unsetenv("DISPLAY");
    return fx;
  }();
  return f;
}

struct CleanupAtExit {
  ~CleanupAtExit() {
    if (std::getenv("PPM_POST_VTK_KEEP")) return;  // keep the files for inspection
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("ppm_post_vtk_" + std::to_string(::getpid())), ec);
  }
} cleanup_at_exit;

bool same_bits(const double* a, const double* b, std::size_t n) {
  return std::memcmp(a, b, n * sizeof(double)) == 0;
}

/// Undirected broken bonds (i < j) of a step: {precut count, growth count}.
std::pair<Index, Index> count_broken(const io::Model& m, const io::StepData& s) {
  Index pre = 0, grow = 0;
  for (Index i = 0; i < m.points.size(); ++i)
    for (Index b = m.family.begin(i); b < m.family.end(i); ++b) {
      const Index j = m.family.neighbors[b];
      if (j <= i) continue;
      const Index rb = m.family.reverse[b];
      if (!(s.broken[b] || s.broken[rb])) continue;
      (m.family.precut[b] || m.family.precut[rb] ? pre : grow) += 1;
    }
  return {pre, grow};
}

struct Image {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;  // row 0 = bottom (VTK image order)
  std::array<int, 3> at(int x, int y) const {
    const unsigned char* p = &rgb[3 * (static_cast<std::size_t>(y) * w + x)];
    return {p[0], p[1], p[2]};
  }
};

Image read_png(const std::string& path) {
  vtkNew<vtkPNGReader> r;
  r->SetFileName(path.c_str());
  r->Update();
  vtkImageData* img = r->GetOutput();
  Image out;
  int dims[3];
  img->GetDimensions(dims);
  out.w = dims[0], out.h = dims[1];
  const int nc = img->GetNumberOfScalarComponents();
  out.rgb.resize(static_cast<std::size_t>(3) * out.w * out.h);
  auto* src = static_cast<unsigned char*>(img->GetScalarPointer());
  for (std::size_t k = 0; k < static_cast<std::size_t>(out.w) * out.h; ++k)
    for (int c = 0; c < 3; ++c) out.rgb[3 * k + c] = src[nc * k + c];
  return out;
}

bool near(const std::array<int, 3>& a, const std::array<int, 3>& b, int tol) {
  for (int c = 0; c < 3; ++c)
    if (std::abs(a[c] - b[c]) > tol) return false;
  return true;
}

/// Every stream of a PDF as (dictionary, data), FlateDecode streams inflated.
std::vector<std::pair<std::string, std::string>> pdf_streams(const std::string& pdf) {
  std::vector<std::pair<std::string, std::string>> out;
  std::size_t pos = 0;
  while ((pos = pdf.find("stream", pos)) != std::string::npos) {
    if (pos >= 3 && pdf.compare(pos - 3, 3, "end") == 0) {
      pos += 6;
      continue;
    }
    const std::size_t dict_begin = pdf.rfind("<<", pos);
    std::string dict = pdf.substr(dict_begin, pos - dict_begin);
    std::size_t begin = pos + 6;
    if (pdf[begin] == '\r') ++begin;
    if (pdf[begin] == '\n') ++begin;
    const std::size_t end = pdf.find("endstream", begin);
    std::string data = pdf.substr(begin, end - begin);
    while (!data.empty() && (data.back() == '\n' || data.back() == '\r')) data.pop_back();
    if (dict.find("/FlateDecode") != std::string::npos) {
      std::string inflated;
      z_stream z{};
      inflateInit(&z);
      z.next_in = reinterpret_cast<Bytef*>(data.data());
      z.avail_in = static_cast<uInt>(data.size());
      char buf[65536];
      int rc = Z_OK;
      while (rc == Z_OK) {
        z.next_out = reinterpret_cast<Bytef*>(buf);
        z.avail_out = sizeof buf;
        rc = inflate(&z, Z_NO_FLUSH);
        inflated.append(buf, sizeof buf - z.avail_out);
      }
      inflateEnd(&z);
      data = inflated;
    }
    out.emplace_back(dict, data);
    pos = end + 9;
  }
  return out;
}

bool process_gone(pid_t pid) {
  return kill(pid, 0) == -1 && errno == ESRCH;
}

}  // namespace

TEST(VtkExport, VtuPvdVtpReadBackBitwise) {
  auto& fx = fixture();
  const fs::path out = fx.dir / "vtk_ref";
  VtkExportOptions opt;
  const auto summary = export_vtk(fx.results2d, out.string(), opt);
  ASSERT_EQ(summary.steps, (std::vector<Index>{0, 10, 20}));
  const auto& m = fx.model2d;
  const Index n = m.points.size();
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_NE(e.path().extension(), ".tmp") << "temporary file left: " << e.path();

  for (std::size_t q = 0; q < fx.steps2d.size(); ++q) {
    const io::StepData& s = fx.steps2d[q];
    char name[64];
    std::snprintf(name, sizeof name, "plate_%06lld.vtu", static_cast<long long>(s.step));
    vtkNew<vtkXMLUnstructuredGridReader> r;
    r->SetFileName((out / name).c_str());
    r->Update();
    vtkUnstructuredGrid* g = r->GetOutput();
    ASSERT_EQ(g->GetNumberOfPoints(), n) << name;
    ASSERT_EQ(g->GetNumberOfCells(), n);
    for (vtkIdType c = 0; c < n; c += 97) EXPECT_EQ(g->GetCellType(c), VTK_VERTEX);
    // Points: reference coordinates, z = 0, bit for bit.
    vtkDataArray* pts = g->GetPoints()->GetData();
    ASSERT_EQ(pts->GetDataType(), VTK_DOUBLE);
    auto* pp = static_cast<double*>(pts->GetVoidPointer(0));
    bool points_same = true;
    for (Index i = 0; i < n; ++i) {
      points_same &= same_bits(pp + 3 * i, &m.points.x[2 * i], 2);
      points_same &= pp[3 * i + 2] == 0.0;
    }
    EXPECT_TRUE(points_same);
    // Every field, bit for bit; the 2-column displacement as a 3-component vector.
    for (const auto& [field, f] : s.fields) {
      vtkDataArray* a = g->GetPointData()->GetArray(field.c_str());
      ASSERT_NE(a, nullptr) << field;
      ASSERT_EQ(a->GetDataType(), VTK_DOUBLE);
      ASSERT_EQ(a->GetNumberOfTuples(), n);
      const int nc = a->GetNumberOfComponents();
      EXPECT_EQ(nc, f.columns == 2 ? 3 : f.columns) << field;
      auto* v = static_cast<double*>(a->GetVoidPointer(0));
      bool same = true;
      for (Index i = 0; i < n; ++i) {
        same &= same_bits(v + nc * i, &f.values[f.columns * i], f.columns);
        for (int c = f.columns; c < nc; ++c) same &= v[nc * i + c] == 0.0;
      }
      EXPECT_TRUE(same) << field;
    }
    EXPECT_EQ(g->GetPointData()->GetVectors()->GetName(), std::string("displacement"));
    vtkDataArray* region = g->GetPointData()->GetArray("region");
    ASSERT_NE(region, nullptr);
    for (Index i = 0; i < n; i += 13) EXPECT_EQ(region->GetTuple1(i), m.points.region[i]);
    vtkDataArray* tv = g->GetFieldData()->GetArray("TimeValue");
    ASSERT_NE(tv, nullptr);
    EXPECT_EQ(tv->GetTuple1(0), s.time);

    // Broken bonds: per kind, and each line joins the two end points of its bond.
    std::snprintf(name, sizeof name, "broken_bonds_%06lld.vtp", static_cast<long long>(s.step));
    vtkNew<vtkXMLPolyDataReader> pr;
    pr->SetFileName((out / name).c_str());
    pr->Update();
    vtkPolyData* pd = pr->GetOutput();
    const auto [pre, grow] = count_broken(m, s);
    EXPECT_GT(pre, 0);
    if (q == 0) {
      EXPECT_EQ(grow, 0);
    } else {
      EXPECT_GT(grow, 0);
    }
    ASSERT_EQ(pd->GetNumberOfLines(), pre + grow) << name;
    vtkDataArray* precut = pd->GetCellData()->GetArray("precut");
    vtkDataArray* bond = pd->GetCellData()->GetArray("bond");
    ASSERT_NE(precut, nullptr);
    ASSERT_NE(bond, nullptr);
    Index pre_read = 0;
    bool ends_ok = true;
    vtkIdType npts = 0;
    const vtkIdType* ids = nullptr;
    vtkCellArray* lines = pd->GetLines();
    lines->InitTraversal();
    for (vtkIdType c = 0; lines->GetNextCell(npts, ids); ++c) {
      pre_read += precut->GetTuple1(c) != 0.0;
      const Index b = static_cast<Index>(bond->GetTuple1(c));
      Index i = 0;
      while (m.family.end(i) <= b) ++i;
      const Index j = m.family.neighbors[b];
      double a[3], e[3];
      pd->GetPoint(ids[0], a);
      pd->GetPoint(ids[1], e);
      ends_ok &=
          npts == 2 && same_bits(a, &m.points.x[2 * i], 2) && same_bits(e, &m.points.x[2 * j], 2);
      ends_ok &= (precut->GetTuple1(c) != 0.0) == (m.family.precut[b] != 0);
    }
    EXPECT_EQ(pre_read, pre);
    EXPECT_TRUE(ends_ok);
  }

  // The .pvd lists the three steps with their exact times.
  vtkNew<vtkXMLDataParser> parser;
  parser->SetFileName((out / "plate.pvd").c_str());
  ASSERT_EQ(parser->Parse(), 1);
  vtkXMLDataElement* coll = parser->GetRootElement()->FindNestedElementWithName("Collection");
  ASSERT_NE(coll, nullptr);
  ASSERT_EQ(coll->GetNumberOfNestedElements(), 3);
  for (int q = 0; q < 3; ++q) {
    vtkXMLDataElement* ds = coll->GetNestedElement(q);
    EXPECT_EQ(std::strtod(ds->GetAttribute("timestep"), nullptr), fx.steps2d[q].time);
    EXPECT_TRUE(fs::exists(out / ds->GetAttribute("file")));
  }

  // Pre-cut crack: one polyline through the crack's two vertices.
  vtkNew<vtkXMLPolyDataReader> cr;
  cr->SetFileName((out / "cracks.vtp").c_str());
  cr->Update();
  vtkPolyData* cp = cr->GetOutput();
  ASSERT_EQ(cp->GetNumberOfLines(), 1);
  ASSERT_EQ(cp->GetNumberOfPoints(), 2);
  double v0[3], v1[3];
  cp->GetPoint(0, v0);
  cp->GetPoint(1, v1);
  EXPECT_EQ(v0[0], -0.5 * kD);
  EXPECT_EQ(v0[1], kCrackY);
  EXPECT_EQ(v1[0], kPrecutEnd);
  EXPECT_EQ(cp->GetCellData()->GetArray("crack_id")->GetTuple1(0), 0.0);
}

TEST(VtkExport, DeformedConfigurationAndStepSelection) {
  auto& fx = fixture();
  const fs::path out = fx.dir / "vtk_def";
  VtkExportOptions opt;
  opt.deformed = true;
  opt.scale = 50.0;
  opt.steps = parse_steps("20", {0, 10, 20}, fx.results2d);
  opt.xdmf = false;
  export_vtk(fx.results2d, out.string(), opt);
  EXPECT_FALSE(fs::exists(out / "plate_000000.vtu"));
  EXPECT_FALSE(fs::exists(out / "plate.xmf"));
  vtkNew<vtkXMLUnstructuredGridReader> r;
  r->SetFileName((out / "plate_000020.vtu").c_str());
  r->Update();
  vtkUnstructuredGrid* g = r->GetOutput();
  const auto& m = fx.model2d;
  const auto& u = fx.steps2d[2].fields.at("displacement").values;
  bool same = true;
  for (Index i = 0; i < m.points.size(); ++i)
    for (int c = 0; c < 2; ++c) {
      const double expect = m.points.x[2 * i + c] + 50.0 * u[2 * i + c];
      same &= g->GetPoint(i)[c] == expect;
    }
  EXPECT_TRUE(same);
  // Opening: a point just above the crack near the left edge moved up by 25 * w.
  const double dy = g->GetPoint(10 * 40 + 0)[1] - m.points.x[2 * (10 * 40) + 1];
  EXPECT_NEAR(dy, 50.0 * 0.5 * kOpening, 1e-12);
  // Step selection errors name the stored steps.
  try {
    parse_steps("7", {0, 10, 20}, fx.results2d);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("0,10,20"), std::string::npos) << e.what();
  }
}

TEST(VtkExport, XdmfReferencesResolveInResultsFile) {
  auto& fx = fixture();
  const fs::path out = fx.dir / "vtk_ref";
  if (!fs::exists(out / "plate.xmf")) export_vtk(fx.results2d, out.string(), {});
  vtkNew<vtkXMLDataParser> parser;
  parser->SetFileName((out / "plate.xmf").c_str());
  ASSERT_EQ(parser->Parse(), 1);
  vtkXMLDataElement* root = parser->GetRootElement();
  ASSERT_STREQ(root->GetName(), "Xdmf");
  vtkXMLDataElement* coll =
      root->FindNestedElementWithName("Domain")->FindNestedElementWithName("Grid");
  ASSERT_NE(coll, nullptr);
  EXPECT_STREQ(coll->GetAttribute("CollectionType"), "Temporal");
  ASSERT_EQ(coll->GetNumberOfNestedElements(), 3);
  io::h5::File h5(fx.results2d, io::h5::File::Mode::read);
  const Index n = fx.model2d.points.size();
  int items = 0;
  for (int q = 0; q < 3; ++q) {
    vtkXMLDataElement* grid = coll->GetNestedElement(q);
    EXPECT_EQ(std::strtod(grid->FindNestedElementWithName("Time")->GetAttribute("Value"), nullptr),
              fx.steps2d[q].time);
    vtkXMLDataElement* topo = grid->FindNestedElementWithName("Topology");
    EXPECT_STREQ(topo->GetAttribute("TopologyType"), "Polyvertex");
    EXPECT_EQ(std::atoll(topo->GetAttribute("NumberOfElements")), n);
    EXPECT_STREQ(grid->FindNestedElementWithName("Geometry")->GetAttribute("GeometryType"), "XY");
    std::set<std::string> attributes;
    for (int c = 0; c < grid->GetNumberOfNestedElements(); ++c) {
      vtkXMLDataElement* el = grid->GetNestedElement(c);
      if (std::string(el->GetName()) == "Attribute") attributes.insert(el->GetAttribute("Name"));
      vtkXMLDataElement* item = el->FindNestedElementWithName("DataItem");
      if (!item) continue;
      ++items;
      // "<file relative to the .xmf>:<dataset>" must resolve, with the declared shape.
      std::string text = item->GetCharacterData();
      text.erase(0, text.find_first_not_of(" \n\t"));
      text.erase(text.find_last_not_of(" \n\t") + 1);
      const auto colon = text.find(':');
      ASSERT_NE(colon, std::string::npos) << text;
      EXPECT_TRUE(fs::equivalent(out / text.substr(0, colon), fx.results2d)) << text;
      const std::string dataset = text.substr(colon + 1);
      ASSERT_TRUE(h5.is_dataset(dataset)) << dataset;
      const auto info = h5.info(dataset);
      std::istringstream dims(item->GetAttribute("Dimensions"));
      std::vector<Index> declared;
      for (Index v; dims >> v;) declared.push_back(v);
      EXPECT_EQ(declared, info.dims) << dataset;
      const std::string type = item->GetAttribute("NumberType");
      const int precision = std::atoi(item->GetAttribute("Precision"));
      EXPECT_TRUE(info.type == "float64" || info.type == "int32") << dataset;
      EXPECT_EQ(type, info.type == "float64" ? "Float" : "Int") << dataset;
      EXPECT_EQ(precision, info.type == "float64" ? 8 : 4) << dataset;
    }
    std::set<std::string> expected{"region"};
    for (const auto& [name, f] : fx.steps2d[q].fields) expected.insert(name);
    EXPECT_EQ(attributes, expected);
  }
  EXPECT_EQ(items, 3 * (1 + 1 + 4));  // geometry, region, four fields per step
}

// ParaView's XDMF (Xdmf2) reader, through pvbatch, when ParaView and its Python module
// are on the machine; skipped otherwise. (On Debian bookworm python3-paraview conflicts
// with python3-vtk9 and so with libvtk9-dev: it cannot sit beside this build.)
TEST(VtkExport, XdmfOpensInParaViewWhenInstalled) {
  auto& fx = fixture();
  const fs::path out = fx.dir / "vtk_ref";
  if (!fs::exists(out / "plate.xmf")) export_vtk(fx.results2d, out.string(), {});
  if (std::system("command -v pvbatch > /dev/null 2>&1") != 0) GTEST_SKIP() << "no pvbatch";
  const fs::path script = fx.dir / "xdmf_check.py";
  const fs::path log = fx.dir / "xdmf_check.log";
  std::ofstream(script) << R"(import sys
try:
    from paraview import simple, servermanager
except ImportError:
    print("NOPARAVIEW"); sys.exit(0)
r = simple.XDMFReader(FileNames=[sys.argv[1]])
r.UpdatePipelineInformation()
print("times", " ".join("%.17g" % t for t in r.TimestepValues))
r.UpdatePipeline(2.0)
d = servermanager.Fetch(r)
b = d.GetBlock(0) if d.IsA("vtkMultiBlockDataSet") else d
print("sizes", b.GetNumberOfPoints(), b.GetNumberOfCells())
a = b.GetPointData().GetArray("damage")
print("damage", " ".join("%.17g" % a.GetValue(i) for i in range(0, b.GetNumberOfPoints(), 37)))
p = b.GetPoint(41)
print("point41", " ".join("%.17g" % v for v in p))
)";
  const std::string cmd = "cd " + fx.dir.string() + " && pvbatch " + script.string() + " " +
                          fs::absolute(out / "plate.xmf").string() + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string text = read_text(log);
  if (text.find("NOPARAVIEW") != std::string::npos) GTEST_SKIP() << "no paraview module";
  ASSERT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("times 0 1 2\n"), std::string::npos) << text;
  EXPECT_NE(text.find("sizes 800 800"), std::string::npos) << text;
  std::ostringstream damage;
  damage << "damage";
  const auto& dmg = fx.steps2d[2].fields.at("damage").values;
  for (std::size_t i = 0; i < dmg.size(); i += 37) {
    char buf[40];
    std::snprintf(buf, sizeof buf, " %.17g", dmg[i]);
    damage << buf;
  }
  EXPECT_NE(text.find(damage.str()), std::string::npos) << text << "\nexpected: " << damage.str();
  char point41[96];
  std::snprintf(point41, sizeof point41, "point41 %.17g %.17g 0\n", fx.model2d.points.x[82],
                fx.model2d.points.x[83]);
  EXPECT_NE(text.find(point41), std::string::npos) << text << "\nexpected: " << point41;
}

TEST(Render, DamageMapOnXvfbPixelStatistics) {
  auto& fx = fixture();
  ASSERT_EQ(std::getenv("DISPLAY"), nullptr);
  RenderOptions o;
  o.results = {fx.results2d};
  o.field = "damage";
  o.steps = "20";
  o.output = (fx.dir / "damage.png").string();
  o.title = "plate, damage";
  const RenderResult r = render_figure(o);
  EXPECT_TRUE(r.started_xvfb);
  EXPECT_TRUE(process_gone(r.xvfb_pid)) << "Xvfb " << r.xvfb_pid << " still running";
  EXPECT_EQ(std::getenv("DISPLAY"), nullptr) << "DISPLAY restored to unset";
  EXPECT_EQ(r.colorbar_title, "damage [-]");
  EXPECT_EQ(r.top_color, (std::array<int, 3>{255, 0, 0}));
  EXPECT_EQ(r.bottom_color, (std::array<int, 3>{0, 0, 255}));
  EXPECT_FALSE(fs::exists(o.output + ".tmp"));

  const Image img = read_png(o.output);
  ASSERT_EQ(img.w, r.width);
  ASSERT_EQ(img.h, r.height);
  // Not blank: many distinct colours.
  std::set<int> colours;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < img.w; ++x) {
      const auto c = img.at(x, y);
      colours.insert(c[0] << 16 | c[1] << 8 | c[2]);
    }
  EXPECT_GT(colours.size(), 100u);

  // Colour bar: a column in the right strip whose colours vary over >= 100 distinct
  // values, with the map's top colour at its top and bottom colour at its bottom.
  int best_distinct = 0;
  std::array<int, 3> top{}, bottom{};
  for (int x = r.colorbar_px[0]; x < r.colorbar_px[2]; ++x) {
    std::set<int> col;
    int y_top = -1, y_bot = -1;
    for (int y = r.colorbar_px[1]; y < r.colorbar_px[3]; ++y) {
      const auto c = img.at(x, y);
      const bool saturated = std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}) > 200;
      if (!saturated) continue;
      col.insert(c[0] << 16 | c[1] << 8 | c[2]);
      if (y_bot < 0) y_bot = y;
      y_top = y;
    }
    if (static_cast<int>(col.size()) > best_distinct) {
      best_distinct = static_cast<int>(col.size());
      top = img.at(x, y_top);
      bottom = img.at(x, y_bot);
    }
  }
  EXPECT_GE(best_distinct, 100);
  EXPECT_TRUE(near(top, r.top_color, 8)) << top[0] << "," << top[1] << "," << top[2];
  EXPECT_TRUE(near(bottom, r.bottom_color, 8)) << bottom[0] << "," << bottom[1] << "," << bottom[2];

  // The crack region: every point with damage 1 is drawn in the top colour, every point
  // with damage 0 in the bottom colour (pixel at the point's centre).
  ASSERT_EQ(r.panels.size(), 1u);
  const PanelInfo& p = r.panels[0];
  EXPECT_EQ(p.label, "t = 2 s");
  const auto& m = fx.model2d;
  const auto& dmg = fx.steps2d[2].fields.at("damage").values;
  auto pixel_of = [&](Index i) {
    const double x = m.points.x[2 * i], y = m.points.x[2 * i + 1];
    const double px =
        p.pixel[0] + (x - p.world[0]) / (p.world[1] - p.world[0]) * (p.pixel[1] - p.pixel[0]);
    const double py =
        p.pixel[2] + (y - p.world[2]) / (p.world[3] - p.world[2]) * (p.pixel[3] - p.pixel[2]);
    return img.at(static_cast<int>(std::lround(px)), static_cast<int>(std::lround(py)));
  };
  Index damaged = 0, damaged_ok = 0, intact = 0, intact_ok = 0;
  for (Index i = 0; i < m.points.size(); ++i) {
    if (dmg[i] == 1.0) ++damaged, damaged_ok += near(pixel_of(i), r.top_color, 2);
    if (dmg[i] == 0.0) ++intact, intact_ok += near(pixel_of(i), r.bottom_color, 2);
  }
  EXPECT_EQ(damaged, 2 * 31);  // two rows beside the crack, x = 0 .. 30 d (tip at 29.5 d)
  EXPECT_EQ(damaged_ok, damaged);
  EXPECT_GT(intact, 400);
  EXPECT_EQ(intact_ok, intact);
  // Outside the model the background stays white.
  EXPECT_EQ(img.at(p.viewport_px[0] + 2, p.viewport_px[1] + 2),
            (std::array<int, 3>{255, 255, 255}));
}

TEST(Render, PanelsOfSeveralStepsOnDeformedConfiguration) {
  auto& fx = fixture();
  RenderOptions o;
  o.results = {fx.results2d};
  o.field = "damage";
  o.steps = "0,20";
  o.deformed = true;
  o.scale = 50.0;
  o.panel_width = 400;
  o.panel_height = 300;
  o.output = (fx.dir / "panels.png").string();
  const RenderResult r = render_figure(o);
  ASSERT_EQ(r.panels.size(), 2u);
  EXPECT_EQ(r.width, 2 * 400 + 150);
  EXPECT_EQ(r.height, 300);
  EXPECT_EQ(r.panels[0].label, "(a) t = 0 s");
  EXPECT_EQ(r.panels[1].label, "(b) t = 2 s");
  // Deformed: the drawn extent in y grew by the magnified opening (50 * w at x = 0).
  EXPECT_NEAR(r.panels[1].world[3] - r.panels[1].world[2], 19 * kD + 50.0 * kOpening, 1e-9);
  // Panel (b) has a longer crack: more pixels in the top colour than panel (a).
  const Image img = read_png(o.output);
  Index red[2] = {0, 0};
  for (int q = 0; q < 2; ++q) {
    const auto& v = r.panels[q].viewport_px;
    for (int y = v[1]; y < v[3]; ++y)
      for (int x = v[0]; x < v[2]; ++x) red[q] += near(img.at(x, y), r.top_color, 2);
  }
  EXPECT_GT(red[0], 0);
  EXPECT_GT(red[1], red[0] * 14 / 10);
}

TEST(Render, PressureUnitsAndErrors) {
  auto& fx = fixture();
  RenderOptions o;
  o.results = {fx.results2d};
  o.field = "pressure";
  o.units = "kPa";
  o.colormap = "viridis";
  o.panel_width = 320;
  o.panel_height = 240;
  o.output = (fx.dir / "pressure.png").string();
  const RenderResult r = render_figure(o);
  EXPECT_EQ(r.colorbar_title, "pressure [kPa]");
  // Range = data range in kPa.
  double lo = 1e300, hi = -1e300;
  for (double v : fx.steps2d[2].fields.at("pressure").values)
    lo = std::min(lo, v * 1e-3), hi = std::max(hi, v * 1e-3);
  EXPECT_DOUBLE_EQ(r.range.first, lo);
  EXPECT_DOUBLE_EQ(r.range.second, hi);
  o.field = "saturation";
  try {
    render_figure(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("damage"), std::string::npos) << e.what();
  }
  o.field = "damage";
  o.units = "kPa";
  EXPECT_THROW(render_figure(o), InputError);
}

TEST(Render, ThreeDimensionalThresholdAndClip) {
  auto& fx = fixture();
  io::ResultsReader reader(fx.results3d);
  const auto& m = reader.model();
  const auto s = reader.read_step(5);
  const auto& dmg = s.fields.at("damage").values;
  Index expect_thr = 0, expect_clip = 0;
  for (Index i = 0; i < m.points.size(); ++i) {
    if (dmg[i] >= 0.3) ++expect_thr;
    if (dmg[i] >= 0.3 && m.points.x[3 * i + 1] <= 6 * kD) ++expect_clip;
  }
  ASSERT_GT(expect_thr, expect_clip);
  RenderOptions o;
  o.results = {fx.results3d};
  o.threshold_field = "damage";
  o.threshold_min = 0.3;
  o.panel_width = 400;
  o.panel_height = 400;
  o.output = (fx.dir / "block.png").string();
  RenderResult r = render_figure(o);
  EXPECT_EQ(r.panels.at(0).points_drawn, expect_thr);
  Image img = read_png(o.output);
  Index reddish = 0, blue = 0;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < 400; ++x) {
      const auto c = img.at(x, y);
      reddish += c[0] > 80 && c[1] < 40 && c[2] < 40;
      blue += c[2] > 80 && c[0] < 30 && c[1] < 30;
    }
  EXPECT_GT(reddish, 500) << "crack surface (damage 1) drawn in shades of the top colour";
  EXPECT_EQ(blue, 0) << "nothing below the threshold drawn";
  o.clip = std::array<double, 6>{0.0, 6 * kD, 0.0, 0.0, 1.0, 0.0};
  r = render_figure(o);
  EXPECT_EQ(r.panels.at(0).points_drawn, expect_clip);
  o.threshold_min = 2.0;
  EXPECT_THROW(render_figure(o), InputError);
}

TEST(Render, TwentyThousandPointsTiming) {
  auto& fx = fixture();
  RenderOptions o;
  o.results = {fx.results20k};
  o.output = (fx.dir / "big.png").string();
  const RenderResult r = render_figure(o);
  EXPECT_EQ(r.panels.at(0).points_drawn, 20000);
  EXPECT_LT(r.render_seconds, 10.0);
  RecordProperty("render_seconds_20k", std::to_string(r.render_seconds));
  std::printf("[ timing ] render of 20000 points (800x600 + colour bar): %.3f s\n",
              r.render_seconds);
  const Image img = read_png(o.output);
  std::set<int> colours;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < 800; ++x) {
      const auto c = img.at(x, y);
      colours.insert(c[0] << 16 | c[1] << 8 | c[2]);
    }
  EXPECT_GT(colours.size(), 200u);
}

TEST(Plot, SvgAndPdfAreVectorGraphics) {
  auto& fx = fixture();
  PlotOptions o;
  o.results = {fx.results2d};
  o.x = "mean_displacement_top_y";
  o.y = {"reaction/top:1"};
  o.output = (fx.dir / "curve.svg").string();
  const PlotResult r = render_plot(o);
  EXPECT_EQ(r.xlabel, "mean_displacement_top_y [m]");
  EXPECT_EQ(r.ylabel, "reaction/top:1 [N/m]");
  EXPECT_TRUE(r.started_xvfb);
  const std::string svg = read_text(o.output);
  ASSERT_NE(svg.find("<svg"), std::string::npos);
  std::size_t paths = 0;
  for (const char* tag : {"<path", "<polyline", "<line", "<polygon"})
    for (auto pos = svg.find(tag); pos != std::string::npos; pos = svg.find(tag, pos + 1)) ++paths;
  EXPECT_GT(paths, 20u) << "line and axes as vector elements";
  EXPECT_EQ(svg.find("<image"), std::string::npos) << "no raster inside the SVG";
  EXPECT_NE(svg.find("mean_displacement_top_y"), std::string::npos) << "axis title as text";

  // PDF: the OpenGL2 backend always lays the window background under the vector
  // primitives as one raster image; it must be blank (white), and the curve and axes
  // must be path operators in the (deflated) content streams.
  o.output = (fx.dir / "curve.pdf").string();
  render_plot(o);
  const std::string pdf = read_text(o.output);
  ASSERT_EQ(pdf.rfind("%PDF", 0), 0u);
  EXPECT_LT(pdf.size(), 200000u) << "compressed";
  std::size_t line_ops = 0, stroke_ops = 0, images = 0;
  bool image_blank = true;
  for (const auto& [dict, data] : pdf_streams(pdf)) {
    if (dict.find("/Subtype /Image") != std::string::npos) {
      ++images;
      for (unsigned char c : data) image_blank &= c == 255;
      continue;
    }
    std::istringstream ops(data);
    for (std::string tok; ops >> tok;) line_ops += tok == "l", stroke_ops += tok == "S";
  }
  EXPECT_GT(line_ops, 20u) << "line segments as PDF path operators";
  EXPECT_GT(stroke_ops, 5u);
  EXPECT_LE(images, 1u);
  EXPECT_TRUE(image_blank) << "the only raster is the white background";

  o.output = (fx.dir / "curve.png").string();
  render_plot(o);
  const Image img = read_png(o.output);
  EXPECT_EQ(img.w, 800);
  o.y = {"reaction/top"};
  EXPECT_THROW(render_plot(o), InputError);
  o.y = {"no_such_column"};
  EXPECT_THROW(render_plot(o), InputError);
}

TEST(Plot, LegendNamesTellRunFoldersApart) {
  auto& fx = fixture();
  // Study runs: results.h5 in one folder per run; the legend names the folders.
  std::vector<std::string> runs;
  for (const char* name : {"delta-11mm", "delta-7mm"}) {
    const auto dir = fx.dir / "legend" / name;
    std::filesystem::create_directories(dir);
    std::filesystem::copy_file(fx.results2d, dir / "results.h5",
                               std::filesystem::copy_options::overwrite_existing);
    runs.push_back((dir / "results.h5").string());
  }
  PlotOptions o;
  o.results = runs;
  o.y = {"reaction/top:1"};
  o.output = (fx.dir / "legend.svg").string();
  PlotResult r = render_plot(o);
  EXPECT_EQ(r.names,
            (std::vector<std::string>{"delta-11mm: reaction/top:1", "delta-7mm: reaction/top:1"}));
  o.labels = {"11.3 mm", "7.5 mm"};
  r = render_plot(o);
  EXPECT_EQ(r.names, (std::vector<std::string>{"11.3 mm", "7.5 mm"}));
  EXPECT_NE(read_text(o.output).find("11.3 mm"), std::string::npos) << "legend as text";
  o.labels = {"one"};
  EXPECT_THROW(render_plot(o), InputError);
  // Distinct stems keep naming the lines.
  o.results = {fx.results2d, runs[0]};
  o.labels.clear();
  r = render_plot(o);
  EXPECT_EQ(r.names.at(0), "plate: reaction/top:1");
}

TEST(Render, CrackPathsOfOtherRunsDrawnOverThePanel) {
  auto& fx = fixture();
  const fs::path plain = fx.dir / "paths-none.png", drawn = fx.dir / "paths.png";
  const std::string base =
      std::string("'") + PPM_POST_EXE + "' -q render '" + fx.results2d + "' --size 400 300 -o ";
  ASSERT_EQ(std::system((base + "'" + plain.string() + "'").c_str()), 0);
  const std::string cmd = base + "'" + drawn.string() + "' --crack-paths '" + fx.results2d +
                          "' --crack-labels 'the run'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  // The path (black, the first colour) adds dark pixels along the grown crack.
  auto dark = [](const Image& img) {
    Index n = 0;
    for (int y = 0; y < img.h; ++y)
      for (int x = 0; x < img.w; ++x) n += near(img.at(x, y), {0, 0, 0}, 10);
    return n;
  };
  EXPECT_GT(dark(read_png(drawn.string())), dark(read_png(plain.string())) + 50);
  // One label per file, or exit 2 and nothing written.
  const fs::path bad = fx.dir / "paths-bad.png";
  const std::string wrong =
      base + "'" + bad.string() + "' --crack-paths '" + fx.results2d + "' --crack-labels a b";
  EXPECT_EQ(WEXITSTATUS(std::system(wrong.c_str())), 2);
  EXPECT_FALSE(fs::exists(bad));
}

TEST(Render, WindowDrawsOnlyItsPointsAndFitsTheView) {
  auto& fx = fixture();
  RenderOptions o;
  o.results = {fx.results2d};
  o.panel_width = 300;
  o.panel_height = 300;
  o.output = (fx.dir / "window.png").string();
  const RenderResult all = render_figure(o);
  o.window = std::array<double, 4>{2 * kD, 8 * kD, 2 * kD, 8 * kD};
  const RenderResult r = render_figure(o);
  const auto& p = r.panels.at(0);
  EXPECT_LT(p.points_drawn, all.panels.at(0).points_drawn / 2);
  EXPECT_GT(p.points_drawn, 0);
  // The view is the window's points (centres within it, squares half a spacing beyond).
  EXPECT_GE(p.world[0], 1.5 * kD - 1e-12);
  EXPECT_LE(p.world[1], 8.5 * kD + 1e-12);
  EXPECT_GE(p.world[2], 1.5 * kD - 1e-12);
  EXPECT_LE(p.world[3], 8.5 * kD + 1e-12);
  o.window = std::array<double, 4>{1.0, 2.0, 1.0, 2.0};  // outside the model
  EXPECT_THROW(render_figure(o), InputError);
}

TEST(Render, LabelsNameEachFilesPanels) {
  auto& fx = fixture();
  RenderOptions o;
  o.results = {fx.results2d, fx.results2d};
  o.labels = {"d = 1 mm", "d = 2 mm"};
  o.panel_width = 300;
  o.panel_height = 200;
  o.output = (fx.dir / "labelled.png").string();
  const RenderResult r = render_figure(o);
  ASSERT_EQ(r.panels.size(), 2u);
  EXPECT_EQ(r.panels[0].label, "(a) d = 1 mm, t = 2 s");
  EXPECT_EQ(r.panels[1].label, "(b) d = 2 mm, t = 2 s");
  o.labels = {"d = 1 mm"};
  EXPECT_THROW(render_figure(o), InputError);
}

TEST(Display, UsesWorkingDisplayAndStartsXvfbOtherwise) {
  fixture();
  setenv("DISPLAY", ":9999", 1);  // nothing listens there
  {
    DisplayGuard g(640, 480);
    EXPECT_TRUE(g.started_xvfb());
    EXPECT_NE(g.display(), ":9999");
    bool usable = false;  // a loaded machine may refuse a connection for a moment
    for (int k = 0; k < 10 && !usable; ++k) {
      usable = display_usable(g.display());
      if (!usable) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    EXPECT_TRUE(usable);
    // A second guard reuses the working display.
    DisplayGuard inner(640, 480);
    EXPECT_FALSE(inner.started_xvfb());
    EXPECT_EQ(inner.display(), g.display());
  }
  EXPECT_STREQ(std::getenv("DISPLAY"), ":9999");
  unsetenv("DISPLAY");
}

TEST(Render, DeformedStretchLeavesNoGapsBetweenRows) {
  auto& fx = fixture();
  RenderOptions o;
  o.results = {fx.stretched};
  o.deformed = true;
  o.scale = 50.0;
  o.output = (fx.dir / "stretched.png").string();
  const RenderResult r = render_figure(o);
  const Image img = read_png(o.output);
  const PanelInfo& p = r.panels.at(0);
  auto px = [&](double x) {
    return p.pixel[0] + (x - p.world[0]) / (p.world[1] - p.world[0]) * (p.pixel[1] - p.pixel[0]);
  };
  auto py = [&](double y) {
    return p.pixel[2] + (y - p.world[2]) / (p.world[3] - p.world[2]) * (p.pixel[3] - p.pixel[2]);
  };
  // Drawn (x50) position of lattice row j.
  auto row_y = [&](int j) {
    const double y = j * kD;
    return y + 50.0 * (kStrain * y + (y > kCrackY ? 0.5 : -0.5) * kStretchOpening);
  };
  auto white = [](const std::array<int, 3>& c) {
    return c[0] >= 250 && c[1] >= 250 && c[2] >= 250;
  };
  // White share of the pixels inside a world rectangle (shrunk by `inset` pixels).
  auto white_share = [&](double x0, double x1, double y0, double y1, double inset) {
    Index total = 0, w = 0;
    for (int y = static_cast<int>(std::ceil(py(y0) + inset)); y <= std::floor(py(y1) - inset); ++y)
      for (int x = static_cast<int>(std::ceil(px(x0) + inset)); x <= std::floor(px(x1) - inset);
           ++x)
        ++total, w += white(img.at(x, y));
    EXPECT_GT(total, 100);
    return total > 0 ? static_cast<double>(w) / static_cast<double>(total) : 1.0;
  };
  // Rows are 1.2 d apart; squares of side d would leave 1/6 of this area white.
  const double below = white_share(0.0, 39 * kD, row_y(0), row_y(9), 0.0);
  const double above = white_share(0.0, 39 * kD, row_y(10), row_y(19), 0.0);
  EXPECT_EQ(below, 0.0) << "gaps between the stretched rows below the crack";
  EXPECT_EQ(above, 0.0) << "gaps between the stretched rows above the crack";
  // The opened crack: rows 9 and 10 keep their d/2 half-widths towards it, a gap of
  // 0.2 d (stretch) + 50 w = 1.2 d that stays white.
  const double gap = white_share(kD, 38 * kD, row_y(9) + 0.5 * kD, row_y(10) - 0.5 * kD, 1.5);
  EXPECT_GT(gap, 0.99) << "the crack opening is drawn as a gap";
  std::printf("[ pixels ] stretched x50: white share between rows %.4f / %.4f, in the crack %.4f\n",
              below, above, gap);
}

/// The table rows of a report page: quantity -> {value, unit}.
std::map<std::string, std::pair<std::string, std::string>> md_table(const std::string& md) {
  std::map<std::string, std::pair<std::string, std::string>> out;
  std::istringstream is(md);
  for (std::string line; std::getline(is, line);) {
    if (line.rfind("| ", 0) != 0 || line.rfind("| quantity", 0) == 0) continue;
    std::vector<std::string> cells;
    std::size_t pos = 2;
    for (std::size_t bar; (bar = line.find(" | ", pos)) != std::string::npos; pos = bar + 3)
      cells.push_back(line.substr(pos, bar - pos));
    cells.push_back(line.substr(pos, line.size() - pos - 2));
    if (cells.size() == 3) out[cells[0]] = {cells[1], cells[2]};
  }
  return out;
}

/// Pixels of `img` (x < x_end) within `tol` of `rgb`.
Index count_colour(const Image& img, const std::array<int, 3>& rgb, int tol, int x_end) {
  Index k = 0;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < std::min(x_end, img.w); ++x) k += near(img.at(x, y), rgb, tol);
  return k;
}

std::size_t distinct_colours(const Image& img, int x_end) {
  std::set<int> colours;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < std::min(x_end, img.w); ++x) {
      const auto c = img.at(x, y);
      colours.insert(c[0] << 16 | c[1] << 8 | c[2]);
    }
  return colours.size();
}

TEST(Report, NumbersMatchResultsAndFiguresPassPixelStatistics) {
  auto& fx = fixture();
  const fs::path out = fx.dir / "report";
  ReportOptions o;
  o.results = fx.results2d;
  o.output_dir = out.string();
  const ReportResult r = write_report(o);
  const std::string md = read_text(out / "report.md");
  const std::string html = read_text(out / "report.html");
  ASSERT_FALSE(md.empty());
  ASSERT_NE(html.find("<html"), std::string::npos);
  const auto rows = md_table(md);
  auto value = [&](const std::string& q) {
    auto it = rows.find(q);
    EXPECT_NE(it, rows.end()) << "row '" << q << "' missing in\n" << md;
    return it == rows.end() ? std::string("nan") : it->second.first;
  };
  auto number = [&](const std::string& q) { return std::strtod(value(q).c_str(), nullptr); };
  auto unit = [&](const std::string& q) {
    auto it = rows.find(q);
    return it == rows.end() ? std::string() : it->second.second;
  };
  // Every row of the Markdown table is in the HTML twin with the same value.
  // (No quantity, value or unit of this page needs HTML escaping.)
  for (const auto& [q, vu] : rows) {
    EXPECT_NE(html.find("<td>" + q + "</td><td class=\"v\">" + vu.first + "</td><td>" + vu.second +
                        "</td>"),
              std::string::npos)
        << q;
  }

  // Against the results file and the synthetic history (make_history(21)).
  const auto& m = fx.model2d;
  const auto& s = fx.steps2d[2];
  EXPECT_EQ(value("dimension"), "2");
  EXPECT_EQ(value("points"), std::to_string(m.points.size()));
  EXPECT_EQ(value("bonds"), std::to_string(m.family.num_bonds() / 2));
  EXPECT_EQ(value("time steps"), "21");
  EXPECT_EQ(value("output steps"), "3");
  EXPECT_NEAR(number("final time"), 2.0, 1e-12);
  EXPECT_EQ(unit("final time"), "s");
  double wall = 0.0, mech = 0.0, flow = 0.0;
  for (int t = 0; t <= 20; ++t) wall += 0.01 * (1 + t % 3), mech += 2 + t % 4, flow += 1 + t % 2;
  EXPECT_NEAR(number("wall time"), wall, 1e-5 * wall);
  EXPECT_EQ(number("Newton iterations (mechanics)"), mech);
  EXPECT_EQ(number("Newton iterations (flow)"), flow);
  // Peak of the synthetic reaction: 5e4 * 12 N/m at t = 12 (u = 1.2e-4 m).
  EXPECT_NEAR(number("peak load (top, y)"), 6e5, 1e-6 * 6e5);
  EXPECT_EQ(unit("peak load (top, y)"), "N/m");
  EXPECT_NEAR(number("displacement at peak load"), 1.2e-4, 1e-9);
  const auto [pre, grow] = count_broken(m, s);
  EXPECT_EQ(value("broken bonds"), std::to_string(pre + grow));
  EXPECT_EQ(value("pre-cut bonds"), std::to_string(pre));
  EXPECT_NEAR(number("final dissipation"), 1.0, 1e-9);
  EXPECT_EQ(unit("final dissipation"), "J/m");
  EXPECT_NEAR(number("max water mass balance error"), 2e-9, 1e-14);
  // Crack: the page reports the extraction of the last step, which is within the
  // extraction's contract (length within 2 % + delta, tip within delta/2) of the truth:
  // growth from x = 19.5 d to 29.5 d along y = 9.5 d.
  const StepCracks sc = analyse_step(m, s.broken, s.step, s.time);
  const double length = number("crack length (new growth)");
  EXPECT_NEAR(length, sc.growth_size(), 1e-5 * sc.growth_size());
  const double delta = 3 * kD;
  EXPECT_NEAR(length, kGrowthEnd - kPrecutEnd, 0.02 * (kGrowthEnd - kPrecutEnd) + delta);
  ASSERT_EQ(r.numbers.tips.size(), 1u);
  const std::string tip = value("crack tip 1");
  const double tx = std::strtod(tip.c_str(), nullptr);
  const double ty = std::strtod(tip.substr(tip.find(',') + 1).c_str(), nullptr);
  EXPECT_LT(std::hypot(tx - kGrowthEnd, ty - kCrackY), 0.5 * delta) << tip;
  EXPECT_EQ(rows.count("crack tip 2"), 0u);

  // Figures: every one embedded in both pages, present, and with the expected content.
  const std::vector<std::string> expected{"damage.png",      "pressure.png", "load_curve.png",
                                          "dissipation.png", "newton.png",   "step_time.png",
                                          "mass_balance.png"};
  std::vector<std::string> got;
  for (const auto& f : r.figures) got.push_back(f.file);
  EXPECT_EQ(got, expected);
  EXPECT_TRUE(r.missing.empty());
  for (const auto& f : expected) {
    EXPECT_NE(md.find("](" + f + ")"), std::string::npos) << f;
    EXPECT_NE(html.find("<img src=\"" + f + "\""), std::string::npos) << f;
  }
  for (const char* svg : {"load_curve.svg", "dissipation.svg"}) {
    const std::string text = read_text(out / svg);
    EXPECT_NE(text.find("<svg"), std::string::npos) << svg;
    EXPECT_EQ(text.find("<image"), std::string::npos) << svg;
  }
  // Damage map: the colour bar strip at the right, and damage-1 points drawn in the
  // map's top colour (red) over an area that matches their share of the points.
  const Image dmg = read_png((out / "damage.png").string());
  const int panel_end = dmg.w - 150;
  EXPECT_GT(distinct_colours(dmg, dmg.w), 100u);
  Index coloured = 0;
  for (int y = 0; y < dmg.h; ++y)
    for (int x = 0; x < panel_end; ++x) {
      const auto c = dmg.at(x, y);
      coloured += std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}) > 150;
    }
  const Index red = count_colour(dmg, {255, 0, 0}, 2, panel_end);
  const auto& dv = s.fields.at("damage").values;
  const double ones = static_cast<double>(std::count(dv.begin(), dv.end(), 1.0));
  const double share = ones / static_cast<double>(dv.size());
  EXPECT_NEAR(static_cast<double>(red) / static_cast<double>(coloured), share, 0.25 * share)
      << red << " red of " << coloured;
  Index bar_colours = 0;
  {
    std::set<int> col;
    for (int x = panel_end; x < dmg.w; ++x)
      for (int y = 0; y < dmg.h; ++y) {
        const auto c = dmg.at(x, y);
        if (std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}) > 200)
          col.insert(c[0] << 16 | c[1] << 8 | c[2]);
      }
    bar_colours = static_cast<Index>(col.size());
  }
  EXPECT_GE(bar_colours, 100) << "colour bar";
  const Image pres = read_png((out / "pressure.png").string());
  EXPECT_GT(distinct_colours(pres, pres.w - 150), 100u) << "pressure map";
  // Line plots: the first line's colour (and the second's for the two Newton series)
  // over a stretch of pixels, on a mostly white background.
  const std::array<int, 3> first{31, 119, 180}, second{214, 39, 40};
  for (const char* f :
       {"load_curve.png", "dissipation.png", "newton.png", "step_time.png", "mass_balance.png"}) {
    const Image img = read_png((out / f).string());
    EXPECT_EQ(img.w, 800) << f;
    EXPECT_EQ(img.h, 500) << f;
    EXPECT_GT(count_colour(img, first, 30, img.w), 300) << f;
    EXPECT_GT(count_colour(img, {255, 255, 255}, 0, img.w), img.w * img.h / 2) << f;
    if (std::string(f) == "newton.png") {
      EXPECT_GT(count_colour(img, second, 30, img.w), 300);
    }
  }
  std::printf(
      "[ report ] %zu figures; damage map: %lld red of %lld coloured px (share %.4f, "
      "points %.4f); colour bar %lld colours\n",
      r.figures.size(), static_cast<long long>(red), static_cast<long long>(coloured),
      static_cast<double>(red) / static_cast<double>(coloured), share,
      static_cast<long long>(bar_colours));
}

TEST(Report, CommandLineWritesThePageAndListsMissingData) {
  auto& fx = fixture();
  // A run with damage only: no reaction set, no flow, no bond flags, no pre-cut crack,
  // and a history of time alone.
  const std::string bare = (fx.dir / "bare.h5").string();
  {
    io::Model m = make_model(2, 12, 8, 1, {});
    io::ResultsWriter w(bare, m, "ppm: 1\n");
    io::StepData s;
    s.step = 3;
    s.time = 0.5;
    s.fields["damage"] = {std::vector<double>(m.points.size(), 0.25), 1};
    w.write_step(s);
    io::History h;
    h.dim = 2;
    h.scalar_names = {"time"};
    h.scalars["time"] = {0.25, 0.5};
    w.close(h);
  }
  const fs::path out = fx.dir / "report_bare";
  const std::string cmd =
      std::string("'") + PPM_POST_EXE + "' -q report '" + bare + "' -o '" + out.string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::string md = read_text(out / "report.md");
  const auto rows = md_table(md);
  ASSERT_TRUE(rows.count("points")) << md;
  EXPECT_EQ(rows.at("points").first, "96");
  EXPECT_EQ(rows.at("time steps").first, "2");
  EXPECT_EQ(rows.at("final time").first, "0.5");
  EXPECT_EQ(rows.at("wall time").first, "n/a");
  ASSERT_TRUE(rows.count("peak load (none)")) << md;
  EXPECT_EQ(rows.at("peak load (none)").first, "n/a");
  EXPECT_EQ(rows.at("broken bonds").first, "0");
  EXPECT_NE(md.find("Step 3 stores no bond flags: the broken-bond and crack numbers count the "
                    "pre-cut bonds only."),
            std::string::npos);
  EXPECT_EQ(rows.count("Newton iterations (flow)"), 0u);
  for (const char* line : {"Load curve: /history/reaction holds no displacement-controlled set.",
                           "Dissipation: /history/dissipated_energy_total is not stored.",
                           "Newton iterations: not in /history.",
                           "Step wall time: /history/step_wall_time is not stored.",
                           "Water mass balance error: not in /history (a run without flow)."})
    EXPECT_NE(md.find(line), std::string::npos) << line;
  // The damage map (uniform 0.25: one colour of the map over the whole model).
  const Image img = read_png((out / "damage.png").string());
  EXPECT_GT(count_colour(img, {0, 0, 0}, 255, img.w - 150) -
                count_colour(img, {255, 255, 255}, 0, img.w - 150),
            0);
  std::set<int> model_colours;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < img.w - 150; ++x) {
      const auto c = img.at(x, y);
      if (std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}) > 150)
        model_colours.insert(c[0] << 16 | c[1] << 8 | c[2]);
    }
  EXPECT_EQ(model_colours.size(), 1u) << "one flat colour for damage 0.25";
  EXPECT_FALSE(fs::exists(out / "pressure.png"));
  EXPECT_FALSE(fs::exists(out / "load_curve.png"));
  EXPECT_FALSE(fs::exists(out / "newton.png"));
  const std::string html = read_text(out / "report.html");
  EXPECT_NE(html.find("Load curve: /history/reaction holds no displacement-controlled set."),
            std::string::npos);
}

TEST(Compare, PngDrawsBothPathsOverTheDamageMap) {
  auto& fx = fixture();
  const double shift = 3 * kD;
  const fs::path ref = fx.dir / "shifted.csv";
  {
    std::ofstream f(ref);
    f.precision(17);
    f << "x,y\n"
      << kPrecutEnd << "," << kCrackY + shift << "\n"
      << kGrowthEnd << "," << kCrackY + shift << "\n";
  }
  const fs::path png = fx.dir / "compare.png", json = fx.dir / "compare.json";
  const std::string cmd = std::string("'") + PPM_POST_EXE + "' -q compare '" + fx.results2d +
                          "' --reference '" + ref.string() + "' --png '" + png.string() + "' -o '" +
                          json.string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const auto j = nlohmann::json::parse(read_text(json));
  EXPECT_NEAR(j["path"]["hausdorff"].get<double>(), shift, 0.5 * kD);
  const auto world = j["figure"]["world"].get<std::array<double, 4>>();
  const auto pixel = j["figure"]["pixel"].get<std::array<double, 4>>();
  const Image img = read_png(png.string());
  EXPECT_EQ(img.w, j["figure"]["size"][0].get<int>());
  auto to_px = [&](double x, double y) {
    return std::array<int, 2>{
        static_cast<int>(
            std::lround(pixel[0] + (x - world[0]) / (world[1] - world[0]) * (pixel[1] - pixel[0]))),
        static_cast<int>(std::lround(pixel[2] + (y - world[2]) / (world[3] - world[2]) *
                                                    (pixel[3] - pixel[2])))};
  };
  auto found_near = [&](double x, double y, const std::array<int, 3>& rgb) {
    const auto q = to_px(x, y);
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx)
        if (near(img.at(q[0] + dx, q[1] + dy), rgb, 10)) return true;
    return false;
  };
  // The reference (magenta) along its whole length.
  int ref_samples = 0, ref_hits = 0;
  for (double x = kPrecutEnd + 0.5 * kD; x <= kGrowthEnd - 0.5 * kD; x += 0.25 * kD)
    ++ref_samples, ref_hits += found_near(x, kCrackY + shift, {255, 0, 255});
  EXPECT_EQ(ref_hits, ref_samples);
  // The run's extracted path (black) along every branch, where it lies.
  const StepCracks sc = analyse_step(fx.model2d, fx.steps2d[2].broken, 20, 2.0);
  int run_samples = 0, run_hits = 0, far_from_ref = 0;
  for (const auto& p : sc.paths)
    for (const auto& b : p.branches)
      for (std::size_t k = 0; k + 1 < b.vertices.size(); ++k) {
        const auto& a = b.vertices[k];
        const auto& e = b.vertices[k + 1];
        const double len = std::hypot(e[0] - a[0], e[1] - a[1]);
        for (double t = 0; t < len; t += 0.25 * kD) {
          const double x = a[0] + (e[0] - a[0]) * t / len, y = a[1] + (e[1] - a[1]) * t / len;
          ++run_samples, run_hits += found_near(x, y, {0, 0, 0});
          far_from_ref += !found_near(x, y, {255, 0, 255});
        }
      }
  EXPECT_GT(run_samples, 30);
  EXPECT_EQ(run_hits, run_samples);
  EXPECT_EQ(far_from_ref, run_samples) << "the two paths are drawn apart";
  // The damage map under them: the crack band in the map's top colour.
  EXPECT_GT(count_colour(img, {255, 0, 0}, 2, img.w - 150), 1000);
}

TEST(Preview, PpmPreImagesShowSetsAndPrecutBonds) {
  auto& fx = fixture();
  const fs::path dir = fx.dir / "preview";
  fs::create_directories(dir);
  const fs::path scene = dir / "scene.yaml";
  std::ofstream(scene) << R"(ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0.0, 0.0], max: [0.04, 0.02]}}
  spacing: 1.0e-3
  horizon_ratio: 3.0
  cracks:
    - {name: notch, polyline: [[-0.001, 0.0101], [0.02, 0.0101]]}
  sets:
    top: {box: {min: [-1.0, 0.0175], max: [1.0, 1.0]}}
    bottom: {box: {min: [-1.0, -1.0], max: [1.0, 0.0045]}}
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 13.46e9
    shear_modulus: 10.95e9
    stabilization: 1.0
    influence: constant
    solid_density: 2000
    porosity: 0.25
    fracture: {energy_release_rate: 95}
physics: {fluid: none, inertia: false}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: 0, y: "1.0e-8*t"}}
time: {end: 10, step: 1}
output: {every: 1, fields: [displacement, damage]}
)";
  const fs::path model = dir / "model.h5", png = dir / "preview.png";
  const std::string cmd = std::string("'") + PPM_PRE_EXE + "' -q '" + scene.string() + "' -o '" +
                          model.string() + "' --preview '" + png.string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const io::Model m = io::read_model(model.string());
  const Index n = m.points.size();
  // Expected shares: set value k (1-based in name order, the last set wins) per point;
  // damaged = points with at least one pre-cut bond.
  std::vector<int> set_of(n, 0);
  int k = 0;
  for (const auto& [name, members] : m.sets) {
    ++k;
    for (Index i : members) set_of[i] = k;
  }
  ASSERT_EQ(k, 2);
  double share[3] = {0, 0, 0};
  for (int v : set_of) share[v] += 1.0 / static_cast<double>(n);
  Index damaged = 0;
  for (Index i = 0; i < n; ++i) {
    bool cut = false;
    for (Index b = m.family.begin(i); b < m.family.end(i); ++b) cut |= m.family.precut[b] != 0;
    damaged += cut;
  }
  ASSERT_GT(damaged, 0);

  // Node sets on a rainbow over [0, 2]: none blue, bottom (1) green, top (2) red.
  const Image sets = read_png(png.string());
  const int panel_end = sets.w - 150;
  const double blue = static_cast<double>(count_colour(sets, {0, 0, 255}, 30, panel_end));
  const double green = static_cast<double>(count_colour(sets, {0, 255, 0}, 30, panel_end));
  const double red = static_cast<double>(count_colour(sets, {255, 0, 0}, 30, panel_end));
  const double all = blue + green + red;
  ASSERT_GT(all, 10000.0);
  EXPECT_NEAR(blue / all, share[0], 0.03);
  EXPECT_NEAR(green / all, share[1], 0.03);
  EXPECT_NEAR(red / all, share[2], 0.03);
  // Pre-cut bonds: the points with a cut bond coloured (not the bottom blue) over their
  // share of the drawn area.
  const Image cracks = read_png(png.string() + ".cracks.png");
  Index saturated = 0, pure_blue = 0;
  for (int y = 0; y < cracks.h; ++y)
    for (int x = 0; x < panel_end; ++x) {
      const auto c = cracks.at(x, y);
      if (std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}) <= 150) continue;
      ++saturated;
      pure_blue += near(c, {0, 0, 255}, 2);
    }
  const double cut_share = static_cast<double>(damaged) / static_cast<double>(n);
  EXPECT_NEAR(1.0 - static_cast<double>(pure_blue) / static_cast<double>(saturated), cut_share,
              0.03);
  EXPECT_FALSE(fs::exists(png.string() + ".preview.h5")) << "temporary results file removed";
  std::printf(
      "[ preview ] sets: blue %.4f (%.4f) green %.4f (%.4f) red %.4f (%.4f); "
      "cut points %.4f of area vs %.4f of points\n",
      blue / all, share[0], green / all, share[1], red / all, share[2],
      1.0 - static_cast<double>(pure_blue) / static_cast<double>(saturated), cut_share);
}

}  // namespace ppm::post::testing
