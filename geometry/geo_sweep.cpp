#include "geometry/geo_sweep.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "core/error.hpp"
#include "geometry/cad_backend.hpp"
#include "geometry/gmsh_model.hpp"

namespace ppm::geometry {

const char* to_string(SweepEntry::Outcome outcome) {
  switch (outcome) {
    case SweepEntry::Outcome::taken:
      return "taken";
    case SweepEntry::Outcome::skipped:
      return "skipped";
    case SweepEntry::Outcome::failed:
      return "failed";
  }
  return "?";
}

std::vector<SweepEntry> sweep_geo_files(const std::string& directory, const SweepOptions& options) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  std::error_code ec;
  const auto add = [&](const fs::directory_entry& e) {
    if (e.is_regular_file(ec) && e.path().extension() == ".geo") files.push_back(e.path().string());
  };
  if (options.recursive) {
    for (const auto& e : fs::recursive_directory_iterator(directory, ec)) add(e);
  } else {
    for (const auto& e : fs::directory_iterator(directory, ec)) add(e);
  }
  if (ec) throw InputError(directory, "cannot list the directory: " + ec.message());
  std::sort(files.begin(), files.end());

  std::vector<SweepEntry> out;
  for (const auto& file : files) {
    SweepEntry entry;
    entry.file = file;
    const std::string rel = fs::path(file).lexically_relative(directory).generic_string();
    const auto skip = std::find_if(options.skip.begin(), options.skip.end(),
                                   [&](const auto& s) { return s.first == rel; });
    if (skip != options.skip.end()) {
      entry.reason = skip->second;
      out.push_back(std::move(entry));
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    GmshProbe probe;
    try {
      probe = probe_gmsh_file(file);
    } catch (const InputError& e) {
      entry.reason = e.what();
      out.push_back(std::move(entry));
      continue;
    }
    if (probe.volumes > 0) {
      entry.dim = 3;
    } else if (probe.surfaces > 0 && probe.planar) {
      entry.dim = 2;
    } else {
      entry.reason = probe.surfaces > 0 ? "surfaces outside the plane z = 0 and no volume"
                                        : "only curves: no surface or volume";
      out.push_back(std::move(entry));
      continue;
    }
    double box = 1.0, extent = 0.0;
    for (int a = 0; a < entry.dim; ++a) {
      box *= std::max(probe.hi[a] - probe.lo[a], 1e-300);
      extent = std::max(extent, probe.hi[a] - probe.lo[a]);
    }
    if (options.points_along_extent > 0) {
      entry.spacing =
          std::max(extent / static_cast<double>(options.points_along_extent),
                   std::pow(box / static_cast<double>(std::max<Index>(options.max_points, 1)),
                            1.0 / entry.dim));
    } else {
      const double target =
          static_cast<double>(entry.dim == 2 ? options.target_points_2d : options.target_points_3d);
      entry.spacing = std::pow(box / target, 1.0 / entry.dim);
    }
    try {
      const auto cad = CadDomain::load(file, entry.dim, entry.spacing);
      entry.points = cad->fill(probe.lo).size();
      entry.measure = cad->measure();
      entry.outcome = entry.points > 0 ? SweepEntry::Outcome::taken : SweepEntry::Outcome::failed;
      entry.reason = entry.points > 0 ? std::to_string(cad->num_cells()) + " cell(s)"
                                      : "the domain holds no lattice point";
    } catch (const Error& e) {
      entry.outcome = SweepEntry::Outcome::failed;
      entry.reason = e.what();
    }
    entry.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.push_back(std::move(entry));
  }
  return out;
}

}  // namespace ppm::geometry
