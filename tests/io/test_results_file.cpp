// Tests of results.h5 (io/results_file.hpp): a model, three steps written out of name
// order and a history round-trip bitwise; the writer is atomic (nothing at `path` until
// close(), no temp file left when destroyed early); the reader checks shapes and names
// the file and dataset of every problem.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/hdf5_file.hpp"
#include "io/results_file.hpp"

namespace fs = std::filesystem;

namespace ppm::io::testing {

// Defined in test_model_file.cpp (same executable).
Model make_synthetic_model();
void expect_models_equal(const Model& a, const Model& b);

namespace {

fs::path temp_dir() {
  static int counter = 0;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  fs::path p =
      fs::temp_directory_path() / ("ppm_results_" + std::string(info ? info->name() : "x") + "_" +
                                   std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

struct Cleanup {
  fs::path path;
  ~Cleanup() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Step k of a made-up run: fields whose values encode (k, point, column), a NaN
/// fracture pressure away from the notch, and a growing set of broken bonds.
StepData make_step(const Model& model, Index k) {
  const Index n = model.points.size();
  const Index nnz = model.family.num_bonds();
  StepData s;
  s.step = k;
  s.time = 0.1 * static_cast<double>(k) + 1e-3;
  FieldData u{std::vector<double>(static_cast<std::size_t>(2 * n)), 2};
  FieldData p{std::vector<double>(static_cast<std::size_t>(n)), 1};
  FieldData pf{std::vector<double>(static_cast<std::size_t>(n)), 1};
  for (Index i = 0; i < n; ++i) {
    u.values[2 * i] = 1e-6 * static_cast<double>(k) * model.points.x[2 * i];
    u.values[2 * i + 1] = -1e-7 * static_cast<double>(k + i);
    p.values[i] = 1e3 * std::sin(static_cast<double>(i + k));
    pf.values[i] = i % 7 == 0 ? 2.5 * static_cast<double>(k) : std::nan("");
  }
  s.fields["displacement"] = u;
  s.fields["pressure"] = p;
  s.fields["fracture_pressure"] = pf;
  s.broken = model.family.precut;
  for (Index b = 0; b < nnz; b += 50 - k) s.broken[b] = 1;
  return s;
}

History make_history(Index rows) {
  History h;
  h.dim = 2;
  // Deliberately not alphabetical: the order must survive the round trip.
  h.scalar_names = {"time", "step_wall_time", "newton_iterations_mech", "broken_bonds"};
  for (const auto& name : h.scalar_names) {
    auto& col = h.scalars[name];
    for (Index t = 0; t < rows; ++t) col.push_back(static_cast<double>(name.size()) * 0.37 * t);
  }
  for (const char* set : {"top", "bottom"}) {
    auto& r = h.reactions[set];
    for (Index t = 0; t < rows; ++t) {
      r.push_back(-1.25e3 * t);
      r.push_back(std::ldexp(1.0, -static_cast<int>(t)));
    }
  }
  return h;
}

template <class Fn>
std::string expect_input_error(Fn&& fn, const std::string& file, const std::string& key) {
  try {
    fn();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    EXPECT_NE(what.find(key), std::string::npos) << what;
    return what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ppm::InputError, got: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected ppm::InputError naming " << file << " and " << key;
  return {};
}

}  // namespace

TEST(ResultsFile, ThreeStepsAndHistoryRoundTripBitwise) {
  const Cleanup dir{temp_dir()};
  const std::string path = (dir.path / "results.h5").string();
  const Model model = make_synthetic_model();
  const std::string scene = "ppm: 1\ntime: {end: 2000, step: 1.0}\n";
  const std::vector<Index> written{0, 10, 2};  // HDF5 name order would be 0, 10, 2
  const History history = make_history(3);
  {
    ResultsWriter writer(path, model, scene);
    EXPECT_TRUE(fs::exists(path + ".tmp"));
    for (Index k : written) writer.write_step(make_step(model, k));
    EXPECT_FALSE(fs::exists(path)) << "nothing appears at path before close()";
    writer.close(history);
  }
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));

  const ResultsReader reader(path);
  expect_models_equal(model, reader.model());
  EXPECT_EQ(reader.resolved_scene(), scene);
  EXPECT_EQ(reader.steps(), (std::vector<Index>{0, 2, 10}));
  for (Index k : written) {
    const StepData expected = make_step(model, k);
    const StepData got = reader.read_step(k);
    EXPECT_EQ(got.step, k);
    EXPECT_EQ(std::memcmp(&got.time, &expected.time, sizeof(double)), 0);
    ASSERT_EQ(got.fields.size(), expected.fields.size());
    for (const auto& [name, field] : expected.fields) {
      ASSERT_EQ(got.fields.count(name), 1u) << name;
      EXPECT_EQ(got.fields.at(name).columns, field.columns) << name;
      EXPECT_TRUE(same_bits(got.fields.at(name).values, field.values)) << name;
    }
    EXPECT_EQ(got.broken, expected.broken);
  }
  const History back = reader.history();
  EXPECT_EQ(back.dim, 2);
  EXPECT_EQ(back.rows(), 3);
  EXPECT_EQ(back.scalar_names, history.scalar_names);
  for (const auto& [name, col] : history.scalars) {
    EXPECT_TRUE(same_bits(back.scalars.at(name), col)) << name;
  }
  ASSERT_EQ(back.reactions.size(), 2u);
  for (const auto& [set, r] : history.reactions) {
    EXPECT_TRUE(same_bits(back.reactions.at(set), r)) << set;
  }

  // Layout facts that h5py scripts rely on (docs/file-schema.md).
  const h5::File f(path, h5::File::Mode::read);
  EXPECT_EQ(f.read_attribute_string("/", "ppm_file"), "results");
  EXPECT_EQ(f.read_attribute_i64("/steps/10", "step"), 10);
  EXPECT_EQ(f.read_attribute_f64("/steps/10", "time"), 0.1 * 10 + 1e-3);
  EXPECT_EQ(f.info("/steps/2/displacement").dims, (std::vector<Index>{300, 2}));
  EXPECT_EQ(f.info("/steps/2/pressure").dims, (std::vector<Index>{300}));
  EXPECT_EQ(f.info("/steps/2/broken").type, "uint8");
  EXPECT_EQ(f.info("/history/reaction/top").dims, (std::vector<Index>{3, 2}));
  EXPECT_EQ(f.info("/model/families/neighbors").dims,
            (std::vector<Index>{model.family.num_bonds()}));
}

TEST(ResultsFile, EmptyRunHasNoStepsAndAnEmptyHistory) {
  const Cleanup dir{temp_dir()};
  const std::string path = (dir.path / "results.h5").string();
  const Model model = make_synthetic_model();
  {
    ResultsWriter writer(path, model, "");
    writer.close(History{});
  }
  const ResultsReader reader(path);
  EXPECT_TRUE(reader.steps().empty());
  const History h = reader.history();
  EXPECT_EQ(h.rows(), 0);
  EXPECT_TRUE(h.scalars.empty());
  EXPECT_TRUE(h.reactions.empty());
}

TEST(ResultsFile, WriterDestroyedWithoutCloseLeavesNothingAndKeepsTheOldFile) {
  const Cleanup dir{temp_dir()};
  const std::string path = (dir.path / "results.h5").string();
  const Model model = make_synthetic_model();
  {
    ResultsWriter writer(path, model, "first");
    writer.write_step(make_step(model, 0));
    writer.close(make_history(1));
  }
  const std::string before = read_bytes(path);
  {
    ResultsWriter writer(path, model, "second");
    writer.write_step(make_step(model, 0));
    writer.write_step(make_step(model, 1));
    // Destroyed here without close(), as when the solver throws mid-run.
  }
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(read_bytes(path), before);
  EXPECT_EQ(ResultsReader(path).resolved_scene(), "first");

  const std::string nowhere = "/nonexistent-ppm-dir/results.h5";
  expect_input_error([&] { ResultsWriter w(nowhere, model, ""); }, nowhere, "cannot create");
  EXPECT_FALSE(fs::exists(nowhere + ".tmp"));
}

TEST(ResultsFile, BadStepsAreRefusedBeforeAnythingIsWritten) {
  const Cleanup dir{temp_dir()};
  const std::string path = (dir.path / "results.h5").string();
  const Model model = make_synthetic_model();
  ResultsWriter writer(path, model, "");
  StepData short_field = make_step(model, 3);
  short_field.fields["pressure"].values.pop_back();
  expect_input_error([&] { writer.write_step(short_field); }, path + ": /steps/3/pressure",
                     "expected 300 values (N = 300 x 1 columns), found 299");
  StepData bad_broken = make_step(model, 3);
  bad_broken.broken.push_back(0);
  expect_input_error([&] { writer.write_step(bad_broken); }, path, "/steps/3/broken");
  writer.write_step(make_step(model, 3));  // the refused attempts left no /steps/3
  expect_input_error([&] { writer.write_step(make_step(model, 3)); }, path,
                     "/steps/3: step written twice");
  History ragged = make_history(2);
  ragged.scalars["time"].push_back(9.0);
  expect_input_error([&] { writer.close(ragged); }, path, "/history/");
  writer.close(make_history(2));  // still usable after the refused close
  const ResultsReader reader(path);
  EXPECT_EQ(reader.steps(), (std::vector<Index>{3}));
  EXPECT_EQ(reader.history().rows(), 2);
}

TEST(ResultsFile, ReaderChecksShapesAndNamesFileAndDataset) {
  const Cleanup dir{temp_dir()};
  const std::string path = (dir.path / "results.h5").string();
  const Model model = make_synthetic_model();
  {
    ResultsWriter writer(path, model, "");
    writer.write_step(make_step(model, 0));
    writer.write_step(make_step(model, 5));
    writer.close(make_history(2));
  }
  {
    const ResultsReader reader(path);
    expect_input_error([&] { reader.read_step(4); }, path, "/steps/4: no such step (stored: 0, 5)");
  }
  {
    h5::File f(path, h5::File::Mode::read_write);
    f.remove("/steps/5/pressure");
    const std::vector<double> short_field(299, 1.0);
    f.write("/steps/5/pressure", std::span<const double>(short_field));
    f.close();
  }
  {
    const ResultsReader reader(path);
    EXPECT_EQ(reader.read_step(0).fields.size(), 3u);
    expect_input_error([&] { reader.read_step(5); }, path,
                       "/steps/5/pressure: expected 300 rows (points in /model/points), found 299");
  }
  {
    h5::File f(path, h5::File::Mode::read_write);
    f.remove("/history/time");
    const std::vector<double> long_column(3, 1.0);
    f.write("/history/time", std::span<const double>(long_column));
    f.close();
  }
  expect_input_error([&] { ResultsReader(path).history(); }, path, "/history/");
  {
    h5::File f(path, h5::File::Mode::read_write);
    f.remove("/model/families/offsets");
    f.close();
  }
  expect_input_error([&] { ResultsReader r(path); }, path,
                     "/model/families/offsets: missing dataset");
}

TEST(ResultsFile, ModelAndResultsFilesAreNotConfused) {
  const Cleanup dir{temp_dir()};
  const std::string results = (dir.path / "results.h5").string();
  const std::string model_path = (dir.path / "model.h5").string();
  const Model model = make_synthetic_model();
  write_model(model_path, model);
  {
    ResultsWriter writer(results, model, "");
    writer.close(History{});
  }
  expect_input_error([&] { read_model(results); }, results,
                     ": /: this is a ppm results file, expected a model file");
  expect_input_error([&] { ResultsReader r(model_path); }, model_path,
                     ": /: this is a ppm model file, expected a results file");
  // A truncated results file is refused like a truncated model.
  const std::string bytes = read_bytes(results);
  {
    std::ofstream out(results, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  expect_input_error([&] { ResultsReader r(results); }, results, "truncated");
}

}  // namespace ppm::io::testing
