#include "post/vtk_export.hpp"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIdTypeArray.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>
#include <vtkTypeInt32Array.h>
#include <vtkTypeInt64Array.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>
#include <vtkXMLWriter.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "common/cli.hpp"
#include "core/error.hpp"

namespace ppm::post {

namespace fs = std::filesystem;

namespace {

std::string padded(Index step) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06lld", static_cast<long long>(step));
  return buf;
}

std::string real(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// Point coordinates as VTK points (3 components, z = 0 in 2D), optionally displaced by
/// scale * u.
vtkSmartPointer<vtkPoints> make_points(const io::Model& m, const std::vector<double>* u,
                                       double scale) {
  const int dim = m.points.dim;
  const Index n = m.points.size();
  auto data = vtkSmartPointer<vtkDoubleArray>::New();
  data->SetNumberOfComponents(3);
  data->SetNumberOfTuples(n);
  double* p = data->GetPointer(0);
  for (Index i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      double v = c < dim ? m.points.x[i * dim + c] : 0.0;
      if (u && c < dim) v += scale * (*u)[i * dim + c];
      p[3 * i + c] = v;
    }
  }
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetData(data);
  return pts;
}

/// A field as a VTK array: `columns == dim` becomes a 3-component vector (z = 0 in 2D),
/// any other column count is kept as is.
vtkSmartPointer<vtkDoubleArray> field_array(const std::string& name, const io::FieldData& f,
                                            Index n, int dim) {
  auto a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(name.c_str());
  const int cols = f.columns;
  const int out_cols = (cols == dim && dim == 2) ? 3 : cols;
  a->SetNumberOfComponents(out_cols);
  a->SetNumberOfTuples(n);
  double* p = a->GetPointer(0);
  for (Index i = 0; i < n; ++i)
    for (int c = 0; c < out_cols; ++c)
      p[i * out_cols + c] = c < cols ? f.values[i * cols + c] : 0.0;
  return a;
}

template <class Writer>
void write_vtk_atomic(Writer* writer, const std::string& path, std::vector<std::string>& files) {
  const std::string tmp = path + ".tmp";
  writer->SetFileName(tmp.c_str());
  writer->SetDataModeToAppended();
  writer->EncodeAppendedDataOff();
  writer->SetCompressorTypeToZLib();
  if (writer->Write() != 1 || writer->GetErrorCode() != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(path, "cannot write VTK file");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(path, "cannot rename " + tmp + ": " + ec.message());
  files.push_back(fs::absolute(path).string());
}

std::string pvd_document(const std::vector<std::pair<double, std::string>>& entries) {
  std::ostringstream os;
  os << "<?xml version=\"1.0\"?>\n"
     << "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
     << "  <Collection>\n";
  for (const auto& [t, file] : entries)
    os << "    <DataSet timestep=\"" << real(t) << "\" group=\"\" part=\"0\" file=\""
       << xml_escape(file) << "\"/>\n";
  os << "  </Collection>\n</VTKFile>\n";
  return os.str();
}

vtkSmartPointer<vtkUnstructuredGrid> step_grid(const io::Model& m, const io::StepData& s,
                                               vtkPoints* pts) {
  const Index n = m.points.size();
  const int dim = m.points.dim;
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(pts);
  // One vtkVertex per point: offsets 0..N, connectivity 0..N-1.
  vtkNew<vtkTypeInt64Array> offsets, conn;
  offsets->SetNumberOfValues(n + 1);
  conn->SetNumberOfValues(n);
  for (Index i = 0; i < n; ++i) offsets->SetValue(i, i), conn->SetValue(i, i);
  offsets->SetValue(n, n);
  vtkNew<vtkCellArray> cells;
  cells->SetData(offsets, conn);
  grid->SetCells(VTK_VERTEX, cells);
  for (const auto& [name, f] : s.fields)
    grid->GetPointData()->AddArray(field_array(name, f, n, dim));
  if (s.fields.count("damage")) grid->GetPointData()->SetActiveScalars("damage");
  if (s.fields.count("displacement")) grid->GetPointData()->SetActiveVectors("displacement");
  vtkNew<vtkTypeInt32Array> region;
  region->SetName("region");
  region->SetNumberOfValues(n);
  for (Index i = 0; i < n; ++i)
    region->SetValue(i, m.points.region.empty() ? 0 : m.points.region[i]);
  grid->GetPointData()->AddArray(region);
  vtkNew<vtkDoubleArray> time;
  time->SetName("TimeValue");
  time->InsertNextValue(s.time);
  grid->GetFieldData()->AddArray(time);
  return grid;
}

/// Undirected broken bonds (i < j) as lines between compacted end points.
vtkSmartPointer<vtkPolyData> broken_bonds(const io::Model& m, const io::StepData& s,
                                          vtkPoints* all_pts) {
  const auto& fam = m.family;
  const Index n = m.points.size();
  const bool have = !s.broken.empty();
  std::vector<Index> new_id(n, -1);
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetDataTypeToDouble();
  vtkNew<vtkCellArray> lines;
  vtkNew<vtkUnsignedCharArray> precut;
  precut->SetName("precut");
  vtkNew<vtkTypeInt64Array> bond;
  bond->SetName("bond");
  auto id_of = [&](Index i) {
    if (new_id[i] < 0) new_id[i] = pts->InsertNextPoint(all_pts->GetPoint(i));
    return new_id[i];
  };
  for (Index i = 0; i < n; ++i)
    for (Index b = fam.begin(i); b < fam.end(i); ++b) {
      const Index j = fam.neighbors[b];
      if (j <= i) continue;
      const Index rb = fam.reverse.empty() ? b : fam.reverse[b];
      const bool pre = fam.precut[b] != 0 || fam.precut[rb] != 0;
      const bool is_broken = have ? (s.broken[b] != 0 || s.broken[rb] != 0) : pre;
      if (!is_broken) continue;
      const vtkIdType ends[2] = {id_of(i), id_of(j)};
      lines->InsertNextCell(2, ends);
      precut->InsertNextValue(pre ? 1 : 0);
      bond->InsertNextValue(b);
    }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetLines(lines);
  pd->GetCellData()->AddArray(precut);
  pd->GetCellData()->AddArray(bond);
  pd->GetCellData()->SetActiveScalars("precut");
  vtkNew<vtkDoubleArray> time;
  time->SetName("TimeValue");
  time->InsertNextValue(s.time);
  pd->GetFieldData()->AddArray(time);
  return pd;
}

/// Pre-cut cracks: 2D polylines, 3D triangles; cell array crack_id.
vtkSmartPointer<vtkPolyData> crack_polydata(const io::Model& m) {
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetDataTypeToDouble();
  vtkNew<vtkCellArray> lines, polys;
  vtkNew<vtkTypeInt32Array> line_id, poly_id;
  vtkNew<vtkStringArray> names;
  names->SetName("crack_names");
  for (std::size_t k = 0; k < m.cracks.size(); ++k) {
    const auto& c = m.cracks[k];
    names->InsertNextValue(c.name);
    const vtkIdType base = pts->GetNumberOfPoints();
    for (const auto& v : c.vertices) pts->InsertNextPoint(v[0], v[1], v[2]);
    if (c.dim == 2) {
      std::vector<vtkIdType> ids(c.vertices.size());
      for (std::size_t q = 0; q < ids.size(); ++q) ids[q] = base + static_cast<vtkIdType>(q);
      lines->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
      line_id->InsertNextValue(static_cast<int>(k));
    } else {
      for (const auto& t : c.triangles) {
        const vtkIdType ids[3] = {base + t[0], base + t[1], base + t[2]};
        polys->InsertNextCell(3, ids);
        poly_id->InsertNextValue(static_cast<int>(k));
      }
    }
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetLines(lines);
  pd->SetPolys(polys);
  // VTK orders cell data as verts, lines, polys, strips.
  vtkNew<vtkTypeInt32Array> crack_id;
  crack_id->SetName("crack_id");
  for (vtkIdType q = 0; q < line_id->GetNumberOfValues(); ++q)
    crack_id->InsertNextValue(line_id->GetValue(q));
  for (vtkIdType q = 0; q < poly_id->GetNumberOfValues(); ++q)
    crack_id->InsertNextValue(poly_id->GetValue(q));
  pd->GetCellData()->AddArray(crack_id);
  pd->GetFieldData()->AddArray(names);
  return pd;
}

}  // namespace

std::vector<Index> parse_steps(const std::string& text, const std::vector<Index>& stored,
                               const std::string& file) {
  if (text.empty() || text == "all") return {};
  auto stored_list = [&]() {
    std::string s;
    for (Index k : stored) s += (s.empty() ? "" : ",") + std::to_string(k);
    return s.empty() ? std::string("none") : s;
  };
  if (stored.empty()) throw InputError(file, "/steps: the file holds no output step");
  if (text == "last") return {stored.back()};
  if (text == "first") return {stored.front()};
  std::vector<Index> out;
  std::istringstream is(text);
  std::string item;
  while (std::getline(is, item, ',')) {
    if (item.empty()) continue;
    Index k = 0;
    try {
      std::size_t used = 0;
      k = std::stoll(item, &used);
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError(
          file, "--steps: '" + item + "' is not a step number (stored: " + stored_list() + ")");
    }
    if (k < 0) k = stored[std::max<Index>(0, static_cast<Index>(stored.size()) + k)];
    if (!std::binary_search(stored.begin(), stored.end(), k))
      throw InputError(file, "/steps/" + std::to_string(k) +
                                 ": no such output step (stored: " + stored_list() + ")");
    out.push_back(k);
  }
  if (out.empty()) throw InputError(file, "--steps: no step given");
  return out;
}

std::string xdmf_document(const io::ResultsReader& reader, const std::string& h5_ref,
                          const std::vector<Index>& steps) {
  const auto& m = reader.model();
  const Index n = m.points.size();
  const int dim = m.points.dim;
  const std::string ref = xml_escape(h5_ref);
  auto item = [&](const std::string& path, const std::string& dims, const char* type,
                  int precision) {
    std::ostringstream os;
    os << "<DataItem Dimensions=\"" << dims << "\" NumberType=\"" << type << "\" Precision=\""
       << precision << "\" Format=\"HDF\">" << ref << ":" << xml_escape(path) << "</DataItem>";
    return os.str();
  };
  std::ostringstream os;
  os << "<?xml version=\"1.0\" ?>\n"
     << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
     << "<Xdmf Version=\"2.0\">\n  <Domain>\n"
     << "    <Grid Name=\"ppm\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (Index k : steps) {
    const io::StepData s = reader.read_step(k);
    os << "      <Grid Name=\"step_" << k << "\" GridType=\"Uniform\">\n"
       << "        <Time Value=\"" << real(s.time) << "\"/>\n"
       << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
       << "\" NodesPerElement=\"1\"/>\n"
       << "        <Geometry GeometryType=\"" << (dim == 2 ? "XY" : "XYZ") << "\">\n          "
       << item("/model/points/x", std::to_string(n) + " " + std::to_string(dim), "Float", 8)
       << "\n        </Geometry>\n"
       << "        <Attribute Name=\"region\" AttributeType=\"Scalar\" Center=\"Node\">\n          "
       << item("/model/points/region", std::to_string(n), "Int", 4) << "\n        </Attribute>\n";
    for (const auto& [name, f] : s.fields) {
      const char* type = f.columns == 1 ? "Scalar" : f.columns == 3 ? "Vector" : "Matrix";
      const std::string dims =
          f.columns == 1 ? std::to_string(n) : std::to_string(n) + " " + std::to_string(f.columns);
      os << "        <Attribute Name=\"" << xml_escape(name) << "\" AttributeType=\"" << type
         << "\" Center=\"Node\">\n          "
         << item("/steps/" + std::to_string(k) + "/" + name, dims, "Float", 8)
         << "\n        </Attribute>\n";
    }
    os << "      </Grid>\n";
  }
  os << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return os.str();
}

VtkExportSummary export_vtk(const std::string& results_path, const std::string& out_dir,
                            const VtkExportOptions& options) {
  io::ResultsReader reader(results_path);
  const auto& m = reader.model();
  const auto stored = reader.steps();
  VtkExportSummary summary;
  summary.steps = options.steps.empty() ? stored : options.steps;
  for (Index k : summary.steps)
    if (!std::binary_search(stored.begin(), stored.end(), k))
      throw InputError(results_path, "/steps/" + std::to_string(k) + ": no such output step");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir, "cannot create output folder: " + ec.message());
  const std::string stem = fs::path(results_path).stem().string();
  const fs::path dir(out_dir);

  std::vector<std::pair<double, std::string>> vtu_entries, bond_entries;
  vtkSmartPointer<vtkPoints> reference = make_points(m, nullptr, 0.0);
  for (Index k : summary.steps) {
    const io::StepData s = reader.read_step(k);
    vtkSmartPointer<vtkPoints> pts = reference;
    if (options.deformed) {
      auto it = s.fields.find("displacement");
      if (it == s.fields.end())
        throw InputError(results_path, "/steps/" + std::to_string(k) +
                                           "/displacement: needed for --deformed, not stored");
      pts = make_points(m, &it->second.values, options.scale);
    }
    const std::string vtu = stem + "_" + padded(k) + ".vtu";
    vtkNew<vtkXMLUnstructuredGridWriter> w;
    w->SetInputData(step_grid(m, s, pts));
    write_vtk_atomic(w.Get(), (dir / vtu).string(), summary.files);
    vtu_entries.emplace_back(s.time, vtu);

    const std::string vtp = "broken_bonds_" + padded(k) + ".vtp";
    vtkNew<vtkXMLPolyDataWriter> pw;
    pw->SetInputData(broken_bonds(m, s, pts));
    write_vtk_atomic(pw.Get(), (dir / vtp).string(), summary.files);
    bond_entries.emplace_back(s.time, vtp);
  }
  const std::string pvd = (dir / (stem + ".pvd")).string();
  cli::write_text_atomic(pvd, pvd_document(vtu_entries));
  summary.files.push_back(fs::absolute(pvd).string());
  const std::string bpvd = (dir / "broken_bonds.pvd").string();
  cli::write_text_atomic(bpvd, pvd_document(bond_entries));
  summary.files.push_back(fs::absolute(bpvd).string());

  vtkNew<vtkXMLPolyDataWriter> cw;
  cw->SetInputData(crack_polydata(m));
  write_vtk_atomic(cw.Get(), (dir / "cracks.vtp").string(), summary.files);

  if (options.xdmf) {
    const fs::path abs_h5 = fs::absolute(results_path);
    const fs::path abs_dir = fs::absolute(dir);
    std::string ref = fs::relative(abs_h5, abs_dir, ec).string();
    if (ec || ref.empty()) ref = abs_h5.string();
    const std::string xmf = (dir / (stem + ".xmf")).string();
    cli::write_text_atomic(xmf, xdmf_document(reader, ref, summary.steps));
    summary.files.push_back(fs::absolute(xmf).string());
  }
  return summary;
}

}  // namespace ppm::post
