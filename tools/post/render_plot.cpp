#include "post/render_plot.hpp"

#include <vtkAxis.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkDoubleArray.h>
#include <vtkGL2PSExporter.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>
#include <vtkWindowToImageFilter.h>
#include <vtkZLibDataCompressor.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <spdlog/spdlog.h>

#include "core/error.hpp"
#include "io/results_file.hpp"
#include "post/render_display.hpp"
#include "post/render_fields.hpp"

namespace ppm::post {

namespace fs = std::filesystem;

namespace {

std::string available(const io::History& h) {
  std::string s;
  for (const auto& n : h.scalar_names) s += (s.empty() ? "" : ", ") + n;
  for (const auto& [set, v] : h.reactions)
    s += (s.empty() ? "" : ", ") + ("reaction/" + set + ":c");
  return s.empty() ? std::string("none") : s;
}

std::vector<double> column_of(const io::History& h, const std::string& column,
                              const std::string& file) {
  if (column.rfind("reaction/", 0) == 0) {
    std::string set = column.substr(9);
    int comp = -1;
    if (auto colon = set.rfind(':'); colon != std::string::npos) {
      const std::string c = set.substr(colon + 1);
      set = set.substr(0, colon);
      if (c.size() == 1 && c[0] >= '0' && c[0] <= '2') comp = c[0] - '0';
      if (c.size() == 1 && c[0] >= 'x' && c[0] <= 'z') comp = c[0] - 'x';
    }
    auto it = h.reactions.find(set);
    if (it == h.reactions.end())
      throw InputError(
          file, "/history/reaction/" + set + ": no such set (columns: " + available(h) + ")");
    if (comp < 0 || comp >= h.dim)
      throw InputError(file, "--y " + column + ": give the component as reaction/" + set + ":0.." +
                                 std::to_string(h.dim - 1));
    std::vector<double> out(h.rows());
    for (Index k = 0; k < h.rows(); ++k) out[k] = it->second[k * h.dim + comp];
    return out;
  }
  auto it = h.scalars.find(column);
  if (it == h.scalars.end() && column == "step") {
    // The time-step number of each history row (1, 2, ...), when no column is named so.
    std::vector<double> out(h.rows());
    for (Index k = 0; k < h.rows(); ++k) out[k] = static_cast<double>(k + 1);
    return out;
  }
  if (it == h.scalars.end())
    throw InputError(file,
                     "/history/" + column + ": no such column (columns: " + available(h) + ")");
  return it->second;
}

std::string axis_title(const std::string& column, int dim, double factor) {
  std::string unit = history_unit(column, dim);
  std::string t = column;
  if (factor != 1.0) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%g x ", factor);
    t = buf + t;
  }
  return unit.empty() ? t : t + " [" + unit + "]";
}

/// gl2ps (as Debian builds it) writes PDF streams uncompressed, and VTK's OpenGL2
/// backend always lays the window background under the vector primitives as one RGB
/// image (1.4 MB at 800 x 600). Deflates every unfiltered image stream with a direct
/// /Length and rebuilds the cross-reference table. Returns false (file untouched) when
/// the layout is not the one gl2ps writes.
bool deflate_pdf_images(const std::string& path) {
  std::string pdf;
  {
    std::ifstream in(path, std::ios::binary);
    pdf.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  bool changed = false;
  std::size_t pos = 0;
  while ((pos = pdf.find("/Subtype /Image", pos)) != std::string::npos) {
    const std::size_t dict_end = pdf.find(">>", pos);
    const std::size_t len_at = pdf.find("/Length ", pos);
    if (dict_end == std::string::npos || len_at == std::string::npos || len_at > dict_end)
      return false;
    if (pdf.substr(pos, dict_end - pos).find("/Filter") != std::string::npos) {
      pos = dict_end;
      continue;
    }
    char* num_end = nullptr;
    const unsigned long long length = std::strtoull(pdf.c_str() + len_at + 8, &num_end, 10);
    const std::size_t len_end = static_cast<std::size_t>(num_end - pdf.c_str());
    std::size_t data_at = pdf.find("stream", dict_end);
    if (data_at == std::string::npos) return false;
    data_at += 6;
    if (pdf[data_at] == '\r') ++data_at;
    if (pdf[data_at] == '\n') ++data_at;
    if (data_at + length > pdf.size() ||
        (pdf.compare(data_at + length, 1, "\n") != 0 && pdf.compare(data_at + length, 1, "e") != 0))
      return false;
    // A zlib stream (RFC 1950), what /FlateDecode expects.
    vtkNew<vtkZLibDataCompressor> zlib;
    zlib->SetCompressionLevel(9);
    std::string packed(zlib->GetMaximumCompressionSpace(length), '\0');
    const std::size_t out_len =
        zlib->Compress(reinterpret_cast<const unsigned char*>(pdf.data() + data_at), length,
                       reinterpret_cast<unsigned char*>(packed.data()), packed.size());
    if (out_len == 0) return false;
    packed.resize(out_len);
    pdf.replace(data_at, length, packed);
    const std::string new_len = "/Filter /FlateDecode\n/Length " + std::to_string(out_len);
    pdf.replace(len_at, len_end - len_at, new_len);
    pos = data_at + packed.size() + (new_len.size() - (len_end - len_at));
    changed = true;
  }
  if (!changed) return true;
  // Rebuild the xref table: objects 1 .. size-1 start at "\n<k> 0 obj".
  const std::size_t xref_at = pdf.rfind("\nxref\n");
  const std::size_t trailer_at = pdf.rfind("trailer");
  const std::size_t size_at = pdf.find("/Size ", trailer_at);
  const std::size_t startxref_at = pdf.rfind("startxref");
  if (xref_at == std::string::npos || trailer_at == std::string::npos ||
      size_at == std::string::npos || startxref_at == std::string::npos)
    return false;
  const long size = std::strtol(pdf.c_str() + size_at + 6, nullptr, 10);
  std::ostringstream table;
  table << "xref\n0 " << size << "\n0000000000 65535 f \n";
  for (long k = 1; k < size; ++k) {
    const std::size_t at = pdf.find("\n" + std::to_string(k) + " 0 obj");
    if (at == std::string::npos || at > xref_at) return false;
    char entry[32];
    std::snprintf(entry, sizeof entry, "%010zu 00000 n \n", at + 1);
    table << entry;
  }
  const std::string tail = pdf.substr(trailer_at, startxref_at - trailer_at);
  pdf = pdf.substr(0, xref_at + 1) + table.str() + tail + "startxref\n" +
        std::to_string(xref_at + 1) + "\n%%EOF\n";
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << pdf;
  return static_cast<bool>(out);
}

}  // namespace

std::vector<double> history_column(const std::string& results, const std::string& column) {
  io::ResultsReader r(results);
  return column_of(r.history(), column, results);
}

PlotResult render_plot(const PlotOptions& o) {
  if (o.results.empty()) throw InputError("ppm-post", "plot: no results file given");
  if (o.y.empty()) throw InputError("ppm-post", "plot: give at least one --y column");
  PlotResult result;
  std::string ext = fs::path(o.output).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  if (ext == ".svg" || ext == ".pdf" || ext == ".png") {
    result.format = ext.substr(1);
  } else {
    throw InputError(o.output, "plot: output must end in .svg, .pdf or .png");
  }

  struct Line {
    std::string name;
    std::vector<double> x, y;
  };
  std::vector<Line> lines;
  int dim = 2;
  if (!o.labels.empty() && o.labels.size() != o.results.size())
    throw InputError("ppm-post", "plot: --labels needs one label per results file (" +
                                     std::to_string(o.results.size()) + "), got " +
                                     std::to_string(o.labels.size()));
  // Default names: the stems, or the folders' names when two files share a stem.
  bool stems_differ = true;
  for (std::size_t a = 0; a < o.results.size() && stems_differ; ++a)
    for (std::size_t b = a + 1; b < o.results.size() && stems_differ; ++b)
      stems_differ = fs::path(o.results[a]).stem() != fs::path(o.results[b]).stem();
  for (std::size_t file = 0; file < o.results.size(); ++file) {
    const std::string& path = o.results[file];
    const fs::path fp(path);
    const std::string name = !o.labels.empty() ? o.labels[file]
                             : stems_differ    ? fp.stem().string()
                                               : fs::absolute(fp).parent_path().filename().string();
    io::ResultsReader r(path);
    const io::History h = r.history();
    dim = h.dim;
    const std::vector<double> x = column_of(h, o.x, path);
    for (const auto& yc : o.y) {
      Line l;
      l.name = o.results.size() == 1                ? yc
               : o.y.size() > 1 || o.labels.empty() ? name + ": " + yc
                                                    : name;
      l.y = column_of(h, yc, path);
      l.x = x;
      for (double& v : l.x) v *= o.x_factor;
      for (double& v : l.y) v *= o.y_factor;
      lines.push_back(std::move(l));
    }
  }
  result.xlabel = o.xlabel.empty() ? axis_title(o.x, dim, o.x_factor) : o.xlabel;
  result.ylabel = o.ylabel.empty() ? (o.y.size() == 1 ? axis_title(o.y.front(), dim, o.y_factor)
                                                      : axis_title(o.y.front(), dim, o.y_factor))
                                   : o.ylabel;
  result.lines = static_cast<int>(lines.size());
  for (const auto& l : lines) result.names.push_back(l.name);

  DisplayGuard display(o.width, o.height, o.force_xvfb);
  result.started_xvfb = display.started_xvfb();
  {
    vtkNew<vtkContextView> view;
    vtkRenderWindow* window = view->GetRenderWindow();
    window->SetOffScreenRendering(1);
    window->SetMultiSamples(0);
    window->SetSize(o.width, o.height);
    view->GetRenderer()->SetBackground(1.0, 1.0, 1.0);
    vtkNew<vtkChartXY> chart;
    view->GetScene()->AddItem(chart);
    static const unsigned char palette[][3] = {{31, 119, 180}, {214, 39, 40},   {44, 160, 44},
                                               {255, 127, 14}, {148, 103, 189}, {140, 86, 75}};
    std::vector<vtkSmartPointer<vtkTable>> tables;
    for (std::size_t k = 0; k < lines.size(); ++k) {
      auto table = vtkSmartPointer<vtkTable>::New();
      vtkNew<vtkDoubleArray> xa, ya;
      xa->SetName(o.x.c_str());
      ya->SetName(lines[k].name.c_str());
      xa->SetNumberOfValues(static_cast<vtkIdType>(lines[k].x.size()));
      ya->SetNumberOfValues(static_cast<vtkIdType>(lines[k].y.size()));
      std::copy(lines[k].x.begin(), lines[k].x.end(), xa->GetPointer(0));
      std::copy(lines[k].y.begin(), lines[k].y.end(), ya->GetPointer(0));
      table->AddColumn(xa);
      table->AddColumn(ya);
      tables.push_back(table);
      vtkPlot* plot = chart->AddPlot(vtkChart::LINE);
      plot->SetInputData(table, 0, 1);
      const auto* c = palette[k % 6];
      plot->SetColor(c[0], c[1], c[2], 255);
      plot->SetWidth(2.0);
      plot->SetLabel(lines[k].name);
    }
    chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(result.xlabel);
    chart->GetAxis(vtkAxis::LEFT)->SetTitle(result.ylabel);
    for (int a : {vtkAxis::BOTTOM, vtkAxis::LEFT}) {
      chart->GetAxis(a)->GetTitleProperties()->SetFontSize(16);
      chart->GetAxis(a)->GetLabelProperties()->SetFontSize(14);
    }
    if (!o.title.empty()) {
      chart->SetTitle(o.title);
      chart->GetTitleProperties()->SetFontSize(18);
    }
    chart->SetShowLegend(lines.size() > 1);
    window->Render();

    const std::string tmp_stem =
        (fs::path(o.output).parent_path() / ("." + fs::path(o.output).filename().string() + ".tmp"))
            .string();
    std::string written;
    if (result.format == "png") {
      vtkNew<vtkWindowToImageFilter> grab;
      grab->SetInput(window);
      grab->SetInputBufferTypeToRGB();
      grab->ReadFrontBufferOff();
      grab->Update();
      written = tmp_stem + ".png";
      vtkNew<vtkPNGWriter> png;
      png->SetFileName(written.c_str());
      png->SetInputConnection(grab->GetOutputPort());
      png->Write();
    } else {
      vtkNew<vtkGL2PSExporter> exporter;
      exporter->SetRenderWindow(window);
      exporter->SetFilePrefix(tmp_stem.c_str());
      if (result.format == "svg")
        exporter->SetFileFormatToSVG();
      else
        exporter->SetFileFormatToPDF();
      exporter->CompressOff();  // see deflate_pdf_images()
      exporter->UsePainterSettings();
      exporter->SilentOn();
      exporter->SetTitle(o.title.empty() ? "ppm-post plot" : o.title.c_str());
      exporter->Write();
      written = tmp_stem + "." + result.format;
      if (result.format == "pdf" && fs::exists(written) && !deflate_pdf_images(written))
        spdlog::warn("{}: could not compress the background image", o.output);
    }
    std::error_code ec;
    if (!fs::exists(written) || fs::file_size(written, ec) == 0) {
      fs::remove(written, ec);
      throw InputError(o.output, "cannot write the plot");
    }
    fs::rename(written, o.output, ec);
    if (ec) throw InputError(o.output, "cannot rename " + written + ": " + ec.message());
    window->Finalize();
  }
  spdlog::info("wrote {} ({} line(s))", fs::absolute(o.output).string(), result.lines);
  return result;
}

}  // namespace ppm::post
