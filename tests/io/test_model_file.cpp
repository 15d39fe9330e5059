// Tests of the HDF5 wrapper (io/hdf5_file.hpp) and of model.h5 (io/model_file.hpp):
// exact (bitwise) round trips, storage layout (chunking, shuffle, deflate 4, UTF-8
// strings), atomic writes, and one InputError naming file and dataset for every kind of
// damaged or foreign file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/hdf5_file.hpp"
#include "io/model_file.hpp"

namespace fs = std::filesystem;

namespace ppm::io::testing {

/// A fresh directory under the system temp dir, removed with its contents at the end.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string name = std::string("ppm_io_") + (info ? info->name() : "x") + "_" +
                             std::to_string(::getpid()) + "_" + std::to_string(counter++);
    path_ = fs::temp_directory_path() / name;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

/// A 2-D model on an nx x ny lattice (periodic in x), horizon m*d, with families by
/// brute force on lattice offsets, bonds crossing the notch y = 7.5 d (x < 10 d) pre-cut,
/// two sets, two materials, a 2-D and a 3-D crack.
Model make_synthetic_model(int nx, int ny, double m) {
  Model model;
  auto& p = model.points;
  p.dim = 2;
  p.spacing = 0.01;
  p.origin = {0.005, -0.02, 0.0};
  const Index n = static_cast<Index>(nx) * ny;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      p.lattice.push_back(i);
      p.lattice.push_back(j);
      p.x.push_back(p.origin[0] + p.spacing * i);
      p.x.push_back(p.origin[1] + p.spacing * j);
      p.volume.push_back(p.spacing * p.spacing);
      p.region.push_back(i < nx / 2 ? 0 : 1);
    }
  }
  model.horizon = m * p.spacing;
  model.periodic = {true, false, false};
  model.period = {nx, 0, 0};
  model.material_names = {"soil",
                          "r\xc3\xb6"
                          "ck"};  // UTF-8 "röck"
  model.scene_text = "ppm: 1\ndimension: 2\n# \xce\xb4 = 3 d, unicode in comments\n";
  model.ppm_version = "0.1.0-test";

  auto& f = model.family;
  f.offsets.push_back(0);
  const double notch_y = 7.5;
  const double notch_x_end = 10.0;
  for (Index a = 0; a < n; ++a) {
    const std::int64_t ia = p.lattice[2 * a];
    const std::int64_t ja = p.lattice[2 * a + 1];
    for (Index b = 0; b < n; ++b) {
      if (b == a) continue;
      std::int64_t dx = p.lattice[2 * b] - ia;
      if (dx >= nx / 2) dx -= nx;  // minimum image in x
      if (dx < -nx / 2) dx += nx;
      const std::int64_t dy = p.lattice[2 * b + 1] - ja;
      if (static_cast<double>(dx * dx + dy * dy) > m * m * (1 + 1e-12)) continue;
      f.neighbors.push_back(b);
      bool cut = false;
      if ((ja < notch_y) != (ja + dy < notch_y)) {
        const double t = (notch_y - static_cast<double>(ja)) / static_cast<double>(dy);
        cut = static_cast<double>(ia) + t * static_cast<double>(dx) <= notch_x_end;
      }
      f.precut.push_back(cut ? 1 : 0);
    }
    f.offsets.push_back(static_cast<Index>(f.neighbors.size()));
  }
  for (Index a = 0; a < n; ++a) {
    for (Index e = f.offsets[a]; e < f.offsets[a + 1]; ++e) {
      const Index b = f.neighbors[e];
      for (Index r = f.offsets[b]; r < f.offsets[b + 1]; ++r) {
        if (f.neighbors[r] == a) f.reverse.push_back(r);
      }
    }
  }
  for (int i = 0; i < nx; ++i) {
    model.sets["bottom"].push_back(i);
    model.sets["top"].push_back(static_cast<Index>(ny - 1) * nx + i);
  }

  discretization::Crack notch;
  notch.name = "notch";
  notch.dim = 2;
  notch.vertices = {{-0.001, 0.055, 0.0}, {0.05, 0.055, 0.0}, {0.1, 0.0551, 0.0}};
  discretization::Crack disk;
  disk.name = "penny \xe2\x88\x85";  // "penny ∅"
  disk.dim = 3;
  disk.vertices = {{0, 0, 0.1}, {1, 0, 0.1}, {1, 1, 0.1}, {0, 1, 0.1 + 1e-17}};
  disk.triangles = {{0, 1, 2}, {0, 2, 3}};
  model.cracks = {notch, disk};
  return model;
}

Model make_synthetic_model() {
  return make_synthetic_model(20, 15, 3.0);
}

template <class T>
bool bitwise_equal(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

/// Asserts that every stored field of two models is bitwise identical.
void expect_models_equal(const Model& a, const Model& b) {
  EXPECT_EQ(a.points.dim, b.points.dim);
  EXPECT_EQ(std::memcmp(&a.points.spacing, &b.points.spacing, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.points.origin.data(), b.points.origin.data(), sizeof(Vec3)), 0);
  EXPECT_TRUE(bitwise_equal(a.points.x, b.points.x));
  EXPECT_TRUE(bitwise_equal(a.points.lattice, b.points.lattice));
  EXPECT_TRUE(bitwise_equal(a.points.volume, b.points.volume));
  EXPECT_TRUE(bitwise_equal(a.points.region, b.points.region));
  EXPECT_TRUE(bitwise_equal(a.family.offsets, b.family.offsets));
  EXPECT_TRUE(bitwise_equal(a.family.neighbors, b.family.neighbors));
  EXPECT_TRUE(bitwise_equal(a.family.precut, b.family.precut));
  EXPECT_TRUE(bitwise_equal(a.family.reverse, b.family.reverse));
  EXPECT_EQ(a.sets, b.sets);
  ASSERT_EQ(a.cracks.size(), b.cracks.size());
  for (std::size_t k = 0; k < a.cracks.size(); ++k) {
    EXPECT_EQ(a.cracks[k].name, b.cracks[k].name);
    EXPECT_EQ(a.cracks[k].dim, b.cracks[k].dim);
    EXPECT_EQ(a.cracks[k].triangles, b.cracks[k].triangles);
    ASSERT_EQ(a.cracks[k].vertices.size(), b.cracks[k].vertices.size());
    EXPECT_EQ(std::memcmp(a.cracks[k].vertices.data(), b.cracks[k].vertices.data(),
                          a.cracks[k].vertices.size() * sizeof(Vec3)),
              0);
  }
  EXPECT_EQ(std::memcmp(&a.horizon, &b.horizon, sizeof(double)), 0);
  EXPECT_EQ(a.periodic, b.periodic);
  EXPECT_EQ(a.period, b.period);
  EXPECT_EQ(a.material_names, b.material_names);
  EXPECT_EQ(a.scene_text, b.scene_text);
  EXPECT_EQ(a.ppm_version, b.ppm_version);
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Runs `fn`, expects an InputError whose message names `file` and `key`, and returns
/// the message (for further checks).
template <class Fn>
std::string expect_input_error(Fn&& fn, const std::string& file, const std::string& key) {
  try {
    fn();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    EXPECT_NE(what.find(key), std::string::npos) << what;
    EXPECT_EQ(e.exit_code(), ExitCode::bad_input);
    return what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ppm::InputError, got: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected ppm::InputError naming " << file << " and " << key;
  return {};
}

// ====================================================================== wrapper

TEST(Hdf5File, DatasetsOfEveryTypeRoundTripIncludingZeroLength) {
  TempDir dir;
  const std::string path = dir.file("t.h5");
  const std::vector<double> f64{1.5,
                                -0.0,
                                std::numeric_limits<double>::quiet_NaN(),
                                std::numeric_limits<double>::infinity(),
                                1e-310,
                                6.0};
  const std::vector<std::int64_t> i64{std::numeric_limits<std::int64_t>::min(), -1, 0,
                                      std::numeric_limits<std::int64_t>::max()};
  const std::vector<std::int32_t> i32{-7, 2147483647, 0};
  const std::vector<std::uint8_t> u8{0, 1, 255};
  {
    h5::File f(path, h5::File::Mode::create);
    f.write("/a/f64", std::span<const double>(f64));
    f.write("/a/f64_2d", std::span<const double>(f64), 3);
    f.write("/b/c/i64", std::span<const std::int64_t>(i64));
    f.write("/i32", std::span<const std::int32_t>(i32));
    f.write("/u8", std::span<const std::uint8_t>(u8));
    f.write("/empty", std::span<const double>());
    f.write("/empty_2d", std::span<const std::int64_t>(), 3);
    f.close();
  }
  const h5::File f(path, h5::File::Mode::read);
  EXPECT_TRUE(bitwise_equal(f.read_1d<double>("/a/f64"), f64));
  const auto m = f.read<double>("/a/f64_2d", 2, 3);
  EXPECT_EQ(m.rows, 2);
  EXPECT_EQ(m.cols, 3);
  EXPECT_TRUE(bitwise_equal(m.values, f64));
  EXPECT_EQ(f.read_1d<std::int64_t>("/b/c/i64"), i64);
  EXPECT_EQ(f.read_1d<std::int32_t>("/i32"), i32);
  EXPECT_EQ(f.read_1d<std::uint8_t>("/u8"), u8);
  EXPECT_TRUE(f.read_1d<double>("/empty").empty());
  const auto e2 = f.read<std::int64_t>("/empty_2d", 2, 3);
  EXPECT_EQ(e2.rows, 0);
  EXPECT_EQ(e2.cols, 3);
  EXPECT_TRUE(f.is_group("/b/c"));
  EXPECT_TRUE(f.is_dataset("/b/c/i64"));
  EXPECT_FALSE(f.exists("/b/x/i64"));
  EXPECT_FALSE(f.exists("/u8/child"));
  EXPECT_EQ(f.children("/"),
            (std::vector<std::string>{"a", "b", "empty", "empty_2d", "i32", "u8"}));
}

TEST(Hdf5File, LargeDatasetsAreChunkedShuffledAndDeflatedLevel4) {
  TempDir dir;
  const std::string path = dir.file("big.h5");
  const Index n = 1000000;
  std::vector<std::int64_t> ramp(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) ramp[i] = i;
  const std::vector<double> small(100, 1.0);  // 800 bytes: below kCompressAboveBytes
  {
    h5::File f(path, h5::File::Mode::create);
    f.write("/ramp", std::span<const std::int64_t>(ramp), 2);
    f.write("/small", std::span<const double>(small));
    f.close();
  }
  const h5::File f(path, h5::File::Mode::read);
  const auto big = f.info("/ramp");
  EXPECT_EQ(big.rank, 2);
  EXPECT_EQ(big.dims, (std::vector<Index>{n / 2, 2}));
  EXPECT_EQ(big.type, "int64");
  ASSERT_TRUE(big.chunked);
  // Whole rows, kChunkBytes per chunk: 256 KiB / 16 B = 16384 rows.
  EXPECT_EQ(big.chunk_dims, (std::vector<Index>{h5::kChunkBytes / 16, 2}));
  EXPECT_EQ(big.filters, (std::vector<std::string>{"shuffle", "deflate"}));
  EXPECT_EQ(big.deflate_level, 4);
  const auto tiny = f.info("/small");
  EXPECT_FALSE(tiny.chunked);
  EXPECT_TRUE(tiny.filters.empty());
  // 8 MB of a ramp compresses well below a quarter with shuffle + deflate.
  EXPECT_LT(fs::file_size(path), static_cast<std::uintmax_t>(n * 8 / 4));
  expect_input_error([&] { f.read_1d<std::int64_t>("/ramp"); }, path,
                     "/ramp: expected 1-D int64, found 2-D int64 [500000 x 2]");
}

TEST(Hdf5File, AttributesRoundTrip) {
  TempDir dir;
  const std::string path = dir.file("attr.h5");
  const std::vector<double> origin{0.25, -1e-300, 3.0};
  const std::vector<std::int64_t> period{4, 0, -9};
  const std::vector<std::string> names{"soil", "", "\xce\xb4-layer"};
  const std::string big(200000, 'x');  // beyond the 64 KiB compact-attribute limit
  {
    h5::File f(path, h5::File::Mode::create);
    f.create_group("/g");
    f.write_attribute("/", "d", 0.1);
    f.write_attribute("/", "i", std::int64_t{-42});
    f.write_attribute("/", "s", std::string("caf\xc3\xa9"));
    f.write_attribute("/", "empty_s", std::string());
    f.write_attribute("/", "big", big);
    f.write_attribute("/g", "origin", std::span<const double>(origin));
    f.write_attribute("/g", "period", std::span<const std::int64_t>(period));
    f.write_attribute("/g", "names", names);
    f.write_attribute("/g", "none", std::vector<std::string>{});
    f.write_attribute("/g", "no_values", std::span<const double>());
    f.write_attribute("/", "i", std::int64_t{7});  // replaced
    f.close();
  }
  const h5::File f(path, h5::File::Mode::read);
  EXPECT_EQ(f.read_attribute_f64("/", "d"), 0.1);
  EXPECT_EQ(f.read_attribute_i64("/", "i"), 7);
  EXPECT_EQ(f.read_attribute_string("/", "s"), "caf\xc3\xa9");
  EXPECT_EQ(f.read_attribute_string("/", "empty_s"), "");
  EXPECT_EQ(f.read_attribute_string("/", "big"), big);
  EXPECT_EQ(f.read_attribute_f64s("/g", "origin", 3), origin);
  EXPECT_EQ(f.read_attribute_i64s("/g", "period"), period);
  EXPECT_EQ(f.read_attribute_strings("/g", "names"), names);
  EXPECT_TRUE(f.read_attribute_strings("/g", "none").empty());
  EXPECT_TRUE(f.read_attribute_f64s("/g", "no_values").empty());
  EXPECT_TRUE(f.has_attribute("/g", "names"));
  EXPECT_FALSE(f.has_attribute("/g", "nothing"));
  EXPECT_FALSE(f.has_attribute("/missing", "names"));
  expect_input_error([&] { f.read_attribute_f64s("/g", "origin", 2); }, path,
                     "/g: attribute 'origin': expected 2 values, found 3");
  expect_input_error([&] { f.read_attribute_i64("/", "d"); }, path,
                     "/: attribute 'd': expected integer, found float64");
  expect_input_error([&] { f.read_attribute_string("/g", "nothing"); }, path,
                     "/g: attribute 'nothing' missing");
}

TEST(Hdf5File, MismatchedDatasetsGiveOneClearMessage) {
  TempDir dir;
  const std::string path = dir.file("model.h5");
  const std::vector<double> values(6, 1.0);
  {
    h5::File f(path, h5::File::Mode::create);
    f.write("/families/neighbors", std::span<const double>(values), 2);
    f.write("/points/x", std::span<const double>(values), 3);
    f.close();
  }
  const h5::File f(path, h5::File::Mode::read);
  const std::string what = expect_input_error(
      [&] { f.read_1d<std::int64_t>("/families/neighbors"); }, path, "/families/neighbors");
  EXPECT_NE(what.find(path + ": /families/neighbors: expected 1-D int64, found 2-D float64"),
            std::string::npos)
      << what;
  expect_input_error([&] { f.read<double>("/points/x", 2, 2); }, path,
                     "/points/x: expected 2-D float64 with 2 columns, found [2 x 3]");
  expect_input_error([&] { f.read_1d<double>("/points/volume"); }, path,
                     "/points/volume: missing dataset");
  expect_input_error([&] { f.read_1d<double>("/points"); }, path,
                     "/points: is a group, expected a dataset");
}

TEST(Hdf5File, CreateInMissingDirectoryThrowsNamingTheFile) {
  const std::string path = "/nonexistent-ppm-dir/sub/out.h5";
  expect_input_error([&] { h5::File f(path, h5::File::Mode::create); }, path,
                     "cannot create HDF5 file");
  EXPECT_FALSE(fs::exists(path));
}

// h5dump (hdf5-tools) is an independent reader: it must see UTF-8 variable-length
// strings, the shuffle + deflate pipeline and the stored values.
TEST(Hdf5File, H5dumpSeesUtf8StringsAndCompression) {
  if (!fs::exists("/usr/bin/h5dump")) GTEST_SKIP() << "h5dump not installed";
  TempDir dir;
  const std::string path = dir.file("model.h5");
  write_model(path, make_synthetic_model());
  const std::string out = dir.file("dump.txt");
  const std::string cmd = "/usr/bin/h5dump -p -H " + path + " > " + out + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string header = read_bytes(out);
  EXPECT_NE(header.find("STRSIZE H5T_VARIABLE"), std::string::npos);
  EXPECT_NE(header.find("CSET H5T_CSET_UTF8"), std::string::npos);
  EXPECT_NE(header.find("SHUFFLE"), std::string::npos);
  EXPECT_NE(header.find("COMPRESSION DEFLATE { LEVEL 4 }"), std::string::npos);
  const std::string cmd2 = "/usr/bin/h5dump -a /dimension -a /horizon " + path + " > " + out;
  ASSERT_EQ(std::system(cmd2.c_str()), 0);
  const std::string attrs = read_bytes(out);
  EXPECT_NE(attrs.find("H5T_STD_I64LE"), std::string::npos) << attrs;
  EXPECT_NE(attrs.find("(0): 2\n"), std::string::npos) << attrs;
  EXPECT_NE(attrs.find("(0): 0.03"), std::string::npos) << attrs;
}

// ====================================================================== model.h5

TEST(ModelFile, SyntheticModelRoundTripsBitwise) {
  TempDir dir;
  const std::string path = dir.file("model.h5");
  const Model model = make_synthetic_model();
  ASSERT_EQ(model.points.size(), 300);
  Index cut = 0;
  for (auto c : model.family.precut) cut += c;
  ASSERT_GT(cut, 0);
  write_model(path, model);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const Model back = read_model(path);
  expect_models_equal(model, back);
  // Schema facts a script relies on (docs/file-schema.md).
  const h5::File f(path, h5::File::Mode::read);
  EXPECT_EQ(f.read_attribute_i64("/", "schema_version"), kSchemaVersion);
  EXPECT_EQ(f.read_attribute_i64("/", "dimension"), 2);
  EXPECT_EQ(f.read_attribute_i64("/", "num_points"), 300);
  EXPECT_EQ(f.read_attribute_i64("/", "num_bonds"), model.family.num_bonds());
  EXPECT_EQ(f.info("/points/x").dims, (std::vector<Index>{300, 2}));
  EXPECT_EQ(f.info("/points/region").type, "int32");
  EXPECT_EQ(f.info("/families/precut").type, "uint8");
  EXPECT_EQ(f.info("/families/neighbors").filters,
            (std::vector<std::string>{"shuffle", "deflate"}));
  EXPECT_EQ(f.info("/cracks/0/triangles").dims, (std::vector<Index>{0, 3}));
  EXPECT_EQ(f.read_attribute_string("/cracks/1", "name"), "penny \xe2\x88\x85");
}

TEST(ModelFile, DerivedArraysAreRecomputedWhenAbsent) {
  TempDir dir;
  const std::string path = dir.file("model.h5");
  const Model model = make_synthetic_model();
  Model bare = model;
  bare.points.lattice.clear();
  bare.family.reverse.clear();
  write_model(path, bare);
  // Written from derived values: equal to the brute-force ones.
  expect_models_equal(model, read_model(path));
  {
    h5::File f(path, h5::File::Mode::read_write);
    f.remove("/points/lattice");
    f.remove("/families/reverse");
    f.close();
  }
  expect_models_equal(model, read_model(path));
  EXPECT_EQ(reverse_bonds(model.family, path), model.family.reverse);
}

TEST(ModelFile, AsymmetricFamilyIsRefused) {
  Model model = make_synthetic_model(6, 5, 1.5);
  model.family.reverse.clear();
  // Drop the last bond of point 0 (and shift offsets): its reverse bond is now orphaned.
  const Index drop = model.family.offsets[1] - 1;
  model.family.neighbors.erase(model.family.neighbors.begin() + drop);
  model.family.precut.erase(model.family.precut.begin() + drop);
  for (std::size_t i = 1; i < model.family.offsets.size(); ++i) --model.family.offsets[i];
  TempDir dir;
  const std::string path = dir.file("asym.h5");
  expect_input_error([&] { write_model(path, model); }, path, "family is not symmetric");
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST(ModelFile, FailedWritesLeaveNoFileAndKeepTheOldOne) {
  const Model model = make_synthetic_model();
  // Unwritable location (missing directory: also unwritable for root).
  const std::string nowhere = "/nonexistent-ppm-dir/model.h5";
  expect_input_error([&] { write_model(nowhere, model); }, nowhere, "cannot create");
  EXPECT_FALSE(fs::exists(nowhere));
  EXPECT_FALSE(fs::exists(nowhere + ".tmp"));

  TempDir dir;
  const std::string path = dir.file("model.h5");
  write_model(path, model);
  const std::string before = read_bytes(path);
  ASSERT_GT(before.size(), 1000u);

  // An invalid model is refused before anything is written.
  Model bad = model;
  bad.family.neighbors[7] = 300;
  expect_input_error([&] { write_model(path, bad); }, path, "/families/neighbors");
  EXPECT_EQ(read_bytes(path), before);
  EXPECT_FALSE(fs::exists(path + ".tmp"));

  // The temporary file cannot be created (its name is taken by a directory).
  fs::create_directory(path + ".tmp");
  expect_input_error([&] { write_model(path, model); }, path + ".tmp", "cannot create");
  EXPECT_EQ(read_bytes(path), before);
  fs::remove(path + ".tmp");

  // The final rename fails (target is a non-empty directory): the temp file is removed.
  const std::string dir_target = dir.file("occupied");
  fs::create_directories(dir_target + "/inside");
  expect_input_error([&] { write_model(dir_target, model); }, dir_target, "cannot rename");
  EXPECT_FALSE(fs::exists(dir_target + ".tmp"));
  EXPECT_TRUE(fs::is_directory(dir_target + "/inside"));

  // A successful write replaces the old file completely.
  Model other = model;
  other.scene_text = "replaced";
  write_model(path, other);
  EXPECT_EQ(read_model(path).scene_text, "replaced");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

// ---------------------------------------------------------------- damaged files

class DamagedModel : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.file("model.h5");
    model_ = make_synthetic_model();
    write_model(path_, model_);
  }
  /// Opens the valid file for modification, applies `edit`, closes it.
  template <class Fn>
  void edit(Fn&& fn) {
    h5::File f(path_, h5::File::Mode::read_write);
    fn(f);
    f.close();
  }
  std::string expect_refused(const std::string& key) {
    return expect_input_error([&] { read_model(path_); }, path_, key);
  }
  TempDir dir_;
  std::string path_;
  Model model_;
};

TEST_F(DamagedModel, EmptyFile) {
  write_bytes(path_, "");
  expect_refused(": /: empty file");
}

TEST_F(DamagedModel, GarbageBytes) {
  std::string garbage(4096, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>(i * 131 + 7);
  write_bytes(path_, garbage);
  expect_refused(": /: not an HDF5 file");
}

TEST_F(DamagedModel, TruncatedToHalf) {
  const std::string bytes = read_bytes(path_);
  write_bytes(path_, bytes.substr(0, bytes.size() / 2));
  const std::string what = expect_refused(": /: cannot open HDF5 file");
  EXPECT_NE(what.find("truncated"), std::string::npos) << what;
}

TEST_F(DamagedModel, MissingFile) {
  fs::remove(path_);
  expect_refused(": /: no such file");
}

TEST_F(DamagedModel, ForeignHdf5File) {
  {
    h5::File f(path_, h5::File::Mode::create);
    const std::vector<double> data{1, 2, 3};
    f.write("/data", std::span<const double>(data));
    f.write_attribute("/", "creator", std::string("someone else"));
    f.close();
  }
  expect_refused(": /: not a ppm model file: attribute 'schema_version' missing");
}

TEST_F(DamagedModel, NewerSchemaVersion) {
  edit([&](h5::File& f) {
    f.write_attribute("/", "schema_version", std::int64_t{kSchemaVersion + 1});
  });
  expect_refused(": /: written with schema version 2, newer than this build");
}

TEST_F(DamagedModel, WrongShapedPoints) {
  edit([&](h5::File& f) {
    f.remove("/points/x");
    const std::vector<double> x(300 * 3, 0.5);
    f.write("/points/x", std::span<const double>(x), 3);
  });
  expect_refused("/points/x: expected 2-D float64 with 2 columns, found [300 x 3]");
}

TEST_F(DamagedModel, TooFewRowsInPoints) {
  edit([&](h5::File& f) {
    f.remove("/points/x");
    const std::vector<double> x(model_.points.x.begin(), model_.points.x.end() - 2);
    f.write("/points/x", std::span<const double>(x), 2);
  });
  expect_refused("/points/x: expected 300 rows (N, from points/volume), found 299");
}

TEST_F(DamagedModel, NeighborOutOfRange) {
  edit([&](h5::File& f) {
    auto neighbors = model_.family.neighbors;
    neighbors[model_.family.offsets[299 + 1] - 1] = 300;
    f.remove("/families/neighbors");
    f.write("/families/neighbors", std::span<const Index>(neighbors));
  });
  expect_refused("/families/neighbors: neighbor 300 of bond");
}

TEST_F(DamagedModel, OffsetsNotMonotone) {
  edit([&](h5::File& f) {
    auto offsets = model_.family.offsets;
    std::swap(offsets[10], offsets[12]);
    f.remove("/families/offsets");
    f.write("/families/offsets", std::span<const Index>(offsets));
  });
  expect_refused("/families/offsets: offsets must be non-decreasing");
}

TEST_F(DamagedModel, PrecutLengthDiffersFromBondCount) {
  edit([&](h5::File& f) {
    auto precut = model_.family.precut;
    precut.pop_back();
    f.remove("/families/precut");
    f.write("/families/precut", std::span<const std::uint8_t>(precut));
  });
  expect_refused("/families/precut: expected " + std::to_string(model_.family.num_bonds()) +
                 " values (one per bond), found " + std::to_string(model_.family.num_bonds() - 1));
}

TEST_F(DamagedModel, WrongDtype) {
  edit([&](h5::File& f) {
    std::vector<double> as_double(model_.family.neighbors.begin(), model_.family.neighbors.end());
    f.remove("/families/neighbors");
    f.write("/families/neighbors", std::span<const double>(as_double));
  });
  expect_refused("/families/neighbors: expected 1-D int64, found 1-D float64");
}

TEST_F(DamagedModel, RegionStoredAsInt64) {
  edit([&](h5::File& f) {
    std::vector<std::int64_t> wide(model_.points.region.begin(), model_.points.region.end());
    f.remove("/points/region");
    f.write("/points/region", std::span<const std::int64_t>(wide));
  });
  expect_refused("/points/region: expected 1-D int32, found 1-D int64");
}

TEST_F(DamagedModel, MissingDataset) {
  edit([&](h5::File& f) { f.remove("/families/precut"); });
  expect_refused("/families/precut: missing dataset");
}

TEST_F(DamagedModel, MissingGroup) {
  edit([&](h5::File& f) { f.remove("/cracks"); });
  expect_refused("/cracks: missing group");
}

TEST_F(DamagedModel, UnsortedSet) {
  edit([&](h5::File& f) {
    auto top = model_.sets.at("top");
    std::swap(top[0], top[1]);
    f.remove("/sets/top");
    f.write("/sets/top", std::span<const Index>(top));
  });
  expect_refused("/sets/top: point indices must be sorted ascending and unique");
}

TEST_F(DamagedModel, SetIndexOutOfRange) {
  edit([&](h5::File& f) {
    const std::vector<Index> set{0, 5, 300};
    f.write("/sets/extra", std::span<const Index>(set));
  });
  expect_refused("/sets/extra: point index 300 is out of range [0, 300)");
}

TEST_F(DamagedModel, BadReverseIndex) {
  edit([&](h5::File& f) {
    auto reverse = model_.family.reverse;
    std::swap(reverse[3], reverse[4]);
    f.remove("/families/reverse");
    f.write("/families/reverse", std::span<const Index>(reverse));
  });
  expect_refused("/families/reverse: reverse[3] = ");
}

TEST_F(DamagedModel, BadDimension) {
  edit([&](h5::File& f) { f.write_attribute("/", "dimension", std::int64_t{4}); });
  expect_refused(": /: attribute 'dimension' must be 2 or 3, found 4");
}

TEST_F(DamagedModel, CrackTriangleOutOfRange) {
  edit([&](h5::File& f) {
    const std::vector<Index> tri{0, 1, 2, 0, 2, 4};
    f.remove("/cracks/1/triangles");
    f.write("/cracks/1/triangles", std::span<const Index>(tri), 3);
  });
  expect_refused("/cracks/1/triangles: vertex index 4 of triangle 1 is out of range [0, 4)");
}

TEST_F(DamagedModel, RegionBeyondMaterials) {
  edit([&](h5::File& f) {
    f.write_attribute("/", "material_names", std::vector<std::string>{"soil"});
  });
  expect_refused("/points/region: region 1 of point");
}

// ---------------------------------------------------------------- golden file

// tests/files/model_v1.h5 was written by schema version 1 from make_synthetic_model(6, 5,
// 1.5); every later build must still read it to the same bits. PPM_WRITE_GOLDEN=1
// rewrites it (only when the schema version is deliberately raised).
TEST(ModelFile, ReadsTheSchemaV1GoldenFile) {
  const std::string golden = std::string(PPM_SOURCE_DIR) + "/tests/files/model_v1.h5";
  const Model expected = make_synthetic_model(6, 5, 1.5);
  if (const char* w = std::getenv("PPM_WRITE_GOLDEN"); w != nullptr && std::string(w) == "1") {
    write_model(golden, expected);
  }
  ASSERT_TRUE(fs::exists(golden)) << golden;
  const Model back = read_model(golden);
  expect_models_equal(expected, back);
  // |o|^2 <= 2.25 gives 8 neighbours; x is periodic, so only the 2 x 6 points of the
  // bottom and top rows lose 3 each.
  EXPECT_EQ(back.family.num_bonds(), 30 * 8 - 2 * 6 * 3);
}

}  // namespace ppm::io::testing
