// Writes the corrupted model.h5 / results.h5 variants of the hostile-file corpus
// (tests/hostile/manifest.txt) from a valid model and a valid results file: wrong types,
// wrong shapes, out-of-range indices, absurd attributes, declared sizes far beyond the
// data, foreign and newer-schema files. Byte-level damage (truncation, garbage) is done by
// hostile_test.sh. Usage: make_hostile_h5 MODEL.h5 RESULTS.h5 OUT_DIR
// Every variant differs from its valid base in exactly one object, so the expected
// message (the manifest's keyword) can only come from that object.
#include <hdf5.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "io/hdf5_file.hpp"

namespace fs = std::filesystem;
using ppm::io::h5::File;
using I64 = std::int64_t;

namespace {

/// Copies `base` to `out/name`, opens it for writing and applies `edit`.
void variant(const fs::path& base, const fs::path& out, const std::string& name,
             const std::function<void(File&)>& edit) {
  const fs::path path = out / name;
  fs::copy_file(base, path, fs::copy_options::overwrite_existing);
  File f(path.string(), File::Mode::read_write);
  edit(f);
  f.close();
}

template <class T>
void replace(File& f, const std::string& path, const std::vector<T>& v, ppm::Index cols = 0) {
  if (f.exists(path)) f.remove(path);
  if (cols > 0)
    f.write<T>(path, std::span<const T>(v), cols);
  else
    f.write<T>(path, std::span<const T>(v));
}

/// (Closes `f` and edits the file with the C API.)
/// A chunked float64 / int64 dataset that declares `n` elements but stores none (every
/// chunk unwritten): a reader that trusts the extent allocates n * 8 bytes.
void huge_unwritten(File& f, const std::string& path, hsize_t n, hid_t type) {
  if (f.exists(path)) f.remove(path);
  f.close();
  const hid_t file = H5Fopen(f.path().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hsize_t chunk = 1024;
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(dcpl, 1, &chunk);
  const hid_t d = H5Dcreate2(file, path.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (d < 0) std::fprintf(stderr, "make_hostile_h5: cannot create %s\n", path.c_str());
  H5Dclose(d), H5Pclose(dcpl), H5Sclose(space), H5Fclose(file);
}

/// A scalar (rank 0) float64 dataset at `path`.
void scalar_dataset(File& f, const std::string& path) {
  if (f.exists(path)) f.remove(path);
  f.close();
  const hid_t file = H5Fopen(f.path().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t space = H5Screate(H5S_SCALAR);
  const double v = 1.0;
  const hid_t d =
      H5Dcreate2(file, path.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v);
  H5Dclose(d), H5Sclose(space), H5Fclose(file);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: make_hostile_h5 MODEL.h5 RESULTS.h5 OUT_DIR\n");
    return 2;
  }
  const fs::path model = argv[1], results = argv[2], out = argv[3];
  fs::create_directories(out);
  try {
    const File m(model.string(), File::Mode::read);
    const auto x = m.read<double>("/points/x", 2);
    const auto volume = m.read_1d<double>("/points/volume");
    const auto offsets = m.read_1d<I64>("/families/offsets");
    const auto neighbors = m.read_1d<I64>("/families/neighbors");
    const auto precut = m.read_1d<std::uint8_t>("/families/precut");
    const auto reverse = m.read_1d<I64>("/families/reverse");
    const auto sets = m.children("/sets");
    const std::string set = "/sets/" + sets.at(0);
    const auto set_points = m.read_1d<I64>(set);
    const I64 n = static_cast<I64>(volume.size());
    const I64 dim = x.cols;
    const double nan = std::numeric_limits<double>::quiet_NaN();

    // ---- model.h5: schema and attributes
    variant(model, out, "model_foreign.h5", [](File& f) {
      // An HDF5 file of someone else's: no ppm attributes at all.
      f.remove("/points");
      f.remove("/families");
      f.close();
      const hid_t id = H5Fopen(f.path().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      for (const char* a : {"schema_version", "ppm_file", "dimension"}) H5Adelete(id, a);
      H5Fclose(id);
    });
    variant(model, out, "model_schema_99.h5",
            [](File& f) { f.write_attribute("/", "schema_version", I64{99}); });
    variant(model, out, "model_schema_string.h5",
            [](File& f) { f.write_attribute("/", "schema_version", std::string("one")); });
    variant(model, out, "model_dimension_7.h5",
            [](File& f) { f.write_attribute("/", "dimension", I64{7}); });
    variant(model, out, "model_dimension_huge.h5",
            [](File& f) { f.write_attribute("/", "dimension", std::numeric_limits<I64>::max()); });
    variant(model, out, "model_spacing_negative.h5",
            [](File& f) { f.write_attribute("/", "spacing", -1.0); });
    variant(model, out, "model_spacing_nan.h5",
            [&](File& f) { f.write_attribute("/", "spacing", nan); });
    variant(model, out, "model_spacing_string.h5",
            [](File& f) { f.write_attribute("/", "spacing", std::string("0.002")); });
    variant(model, out, "model_horizon_zero.h5",
            [](File& f) { f.write_attribute("/", "horizon", 0.0); });
    variant(model, out, "model_periodic_wrong_length.h5", [](File& f) {
      const std::vector<I64> p{0, 0};
      f.write_attribute("/", "periodic", std::span<const I64>(p));
    });
    variant(model, out, "model_num_points_wrong.h5",
            [&](File& f) { f.write_attribute("/", "num_points", n + 1); });
    // ---- model.h5: datasets
    variant(model, out, "model_x_int64.h5", [&](File& f) {
      replace<I64>(f, "/points/x", std::vector<I64>(x.values.size(), 1), dim);
    });
    variant(model, out, "model_x_1d.h5",
            [&](File& f) { replace<double>(f, "/points/x", x.values); });
    variant(model, out, "model_x_wrong_columns.h5", [&](File& f) {
      replace<double>(f, "/points/x", std::vector<double>(static_cast<std::size_t>(n * 3), 0.0), 3);
    });
    variant(model, out, "model_x_nan.h5", [&](File& f) {
      auto v = x.values;
      v[v.size() / 2] = nan;
      replace<double>(f, "/points/x", v, dim);
    });
    variant(model, out, "model_x_missing.h5", [](File& f) { f.remove("/points/x"); });
    variant(model, out, "model_volume_negative.h5", [&](File& f) {
      auto v = volume;
      v[0] = -v[0];
      replace<double>(f, "/points/volume", v);
    });
    variant(model, out, "model_volume_scalar.h5",
            [](File& f) { scalar_dataset(f, "/points/volume"); });
    variant(model, out, "model_volume_extra_row.h5", [&](File& f) {
      auto v = volume;
      v.push_back(v[0]);
      replace<double>(f, "/points/volume", v);
    });
    variant(model, out, "model_volume_huge_extent.h5",
            [](File& f) { huge_unwritten(f, "/points/volume", hsize_t{1} << 40, H5T_IEEE_F64LE); });
    variant(model, out, "model_volume_large_extent.h5", [](File& f) {
      // 16 GiB declared, nothing stored: refused from the file's size, not by allocating.
      huge_unwritten(f, "/points/volume", hsize_t{1} << 31, H5T_IEEE_F64LE);
    });
    variant(model, out, "model_region_out_of_range.h5", [&](File& f) {
      replace<std::int32_t>(f, "/points/region", std::vector<std::int32_t>(volume.size(), 1000));
    });
    variant(model, out, "model_neighbors_out_of_range.h5", [&](File& f) {
      auto v = neighbors;
      v[v.size() / 3] = std::int64_t{1} << 60;
      replace<I64>(f, "/families/neighbors", v);
    });
    variant(model, out, "model_neighbors_negative.h5", [&](File& f) {
      auto v = neighbors;
      v[0] = -1;
      replace<I64>(f, "/families/neighbors", v);
    });
    variant(model, out, "model_neighbors_int32.h5", [&](File& f) {
      replace<std::int32_t>(f, "/families/neighbors",
                            std::vector<std::int32_t>(neighbors.begin(), neighbors.end()));
    });
    variant(model, out, "model_neighbors_huge_extent.h5", [](File& f) {
      huge_unwritten(f, "/families/neighbors", hsize_t{1} << 40, H5T_STD_I64LE);
    });
    variant(model, out, "model_offsets_decreasing.h5", [&](File& f) {
      auto v = offsets;
      std::swap(v[1], v[2]);
      v[1] += 5;
      replace<I64>(f, "/families/offsets", v);
    });
    variant(model, out, "model_offsets_huge.h5", [&](File& f) {
      auto v = offsets;
      v.back() = std::numeric_limits<I64>::max();
      replace<I64>(f, "/families/offsets", v);
    });
    variant(model, out, "model_offsets_short.h5", [&](File& f) {
      replace<I64>(f, "/families/offsets", std::vector<I64>(offsets.begin(), offsets.end() - 2));
    });
    variant(model, out, "model_precut_not_flag.h5", [&](File& f) {
      auto v = precut;
      v[0] = 7;
      replace<std::uint8_t>(f, "/families/precut", v);
    });
    variant(model, out, "model_reverse_wrong.h5", [&](File& f) {
      auto v = reverse;
      std::swap(v[0], v[1]);
      replace<I64>(f, "/families/reverse", v);
    });
    variant(model, out, "model_families_missing.h5", [](File& f) { f.remove("/families"); });
    variant(model, out, "model_families_is_dataset.h5", [](File& f) {
      f.remove("/families");
      replace<double>(f, "/families", std::vector<double>{1.0, 2.0});
    });
    variant(model, out, "model_set_out_of_range.h5", [&](File& f) {
      auto v = set_points;
      v.back() = n + 10;
      replace<I64>(f, set, v);
    });
    variant(model, out, "model_set_float.h5", [&](File& f) {
      replace<double>(f, set, std::vector<double>(set_points.begin(), set_points.end()));
    });
    variant(model, out, "model_crack_bad_name.h5",
            [](File& f) { f.create_group("/cracks/first"); });
    // ---- results.h5
    const File r(results.string(), File::Mode::read);
    const auto steps = r.children("/steps");
    const std::string step = "/steps/" + steps.at(0);
    const auto u = r.read<double>(step + "/displacement", 2);
    const auto broken = r.read_1d<std::uint8_t>(step + "/broken");
    const auto time = r.read_1d<double>("/history/time");
    variant(results, out, "results_model_x_int64.h5", [&](File& f) {
      replace<I64>(f, "/model/points/x", std::vector<I64>(x.values.size(), 1), dim);
    });
    variant(results, out, "results_step_name.h5",
            [&](File& f) { f.create_group("/steps/latest"); });
    variant(results, out, "results_displacement_rows.h5", [&](File& f) {
      auto v = u.values;
      v.resize(v.size() - static_cast<std::size_t>(dim));
      replace<double>(f, step + "/displacement", v, dim);
    });
    variant(results, out, "results_displacement_string.h5", [&](File& f) {
      f.remove(step + "/displacement");
      f.write_attribute(step, "displacement", std::string("see elsewhere"));
      replace<I64>(f, step + "/displacement", std::vector<I64>(u.values.size(), 0), dim);
    });
    variant(results, out, "results_broken_not_flag.h5", [&](File& f) {
      auto v = broken;
      v[0] = 9;
      replace<std::uint8_t>(f, step + "/broken", v);
    });
    variant(results, out, "results_broken_short.h5", [&](File& f) {
      replace<std::uint8_t>(f, step + "/broken", std::vector<std::uint8_t>(3, 0));
    });
    variant(results, out, "results_history_ragged.h5", [&](File& f) {
      auto v = time;
      v.push_back(1e9);
      replace<double>(f, "/history/time", v);
    });
    variant(results, out, "results_history_dim_zero.h5",
            [](File& f) { f.write_attribute("/history", "dim", I64{0}); });
    variant(results, out, "results_history_huge_extent.h5",
            [](File& f) { huge_unwritten(f, "/history/time", hsize_t{1} << 40, H5T_IEEE_F64LE); });
    variant(results, out, "results_no_checkpoint.h5", [](File& f) {
      if (f.exists("/checkpoint")) f.remove("/checkpoint");
    });
    variant(results, out, "results_as_model_kind.h5",
            [](File& f) { f.write_attribute("/", "ppm_file", std::string("model")); });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_hostile_h5: %s\n", e.what());
    return 1;
  }
  return 0;
}
