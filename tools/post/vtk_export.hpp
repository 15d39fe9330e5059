// `ppm-post vtk`: results.h5 (design §5, docs/file-schema.md) as VTK XML files for
// ParaView and an XDMF sidecar that lets ParaView open results.h5 itself.
//
// Files written into the output folder (each to a temporary name, then renamed):
//   <stem>_<step>.vtu        one per output step: every point as a vtkVertex cell, every
//                            stored float64 field as point data (a field with dim columns,
//                            e.g. displacement, becomes a 3-component vector, z = 0 in 2D),
//                            plus "region" (int32); field data "TimeValue" = step time [s].
//   <stem>.pvd               time series of the .vtu files.
//   broken_bonds_<step>.vtp  broken bonds as lines (each undirected bond i < j once), cell
//                            arrays "precut" (uint8: 1 = pre-cut crack, 0 = new growth) and
//                            "bond" (int64, index of the i -> j bond in the CSR family).
//   broken_bonds.pvd         time series of those.
//   cracks.vtp               the model's pre-cut cracks: polylines (2D) or triangles (3D),
//                            cell array "crack_id" (int32, index in /model/cracks).
//   <stem>.xmf               XDMF 2 sidecar referring to the datasets in results.h5.
// <stem> is the results file name without extension; <step> is zero-padded to 6 digits.
#pragma once

#include <string>
#include <vector>

#include "core/types.hpp"
#include "io/results_file.hpp"

namespace ppm::post {

struct VtkExportOptions {
  bool deformed = false;     ///< place points at x + scale * displacement
  double scale = 1.0;        ///< displacement magnification (deformed only)
  std::vector<Index> steps;  ///< output steps to write; empty = all
  bool xdmf = true;          ///< write the XDMF sidecar
};

struct VtkExportSummary {
  std::vector<std::string> files;  ///< every file written (absolute paths)
  std::vector<Index> steps;        ///< steps exported
};

/// Writes the files above into `out_dir` (created when missing). Throws
/// ppm::InputError on an unreadable results file, a requested step that is not stored,
/// --deformed without a displacement field, or a write failure.
VtkExportSummary export_vtk(const std::string& results_path, const std::string& out_dir,
                            const VtkExportOptions& options);

/// The XDMF 2 document for a results file (reference configuration): a temporal
/// collection with one Uniform grid per step (Polyvertex topology with the default
/// connectivity 0..N-1, Geometry XY/XYZ = /model/points/x, each float64 field of the
/// step as a node-centred Attribute: Scalar for one column, Vector for three, Matrix
/// otherwise, plus /model/points/region). `h5_ref` is how the document names the HDF5
/// file (a path relative to the .xmf's folder).
std::string xdmf_document(const io::ResultsReader& reader, const std::string& h5_ref,
                          const std::vector<Index>& steps);

/// Parses "all" (or "") into {} and "0,10,20" into the listed steps; every listed step
/// must be stored in the file (InputError naming the stored steps otherwise).
std::vector<Index> parse_steps(const std::string& text, const std::vector<Index>& stored,
                               const std::string& file);

}  // namespace ppm::post
