// Tests of the readers' screen (io/hdf5_file.cpp, class Screen; issue 9): a file opened for
// reading is checked on its raw bytes before libhdf5 decodes the structures that libhdf5
// 1.10.8 trusts. Each test damages one such structure of the golden model file
// (tests/files/model_v1.h5) the way a fuzzer found libhdf5 crashing or hanging on it, and
// requires one InputError naming the file instead; the regression inputs of the fuzzers
// (tests/fuzz/regressions/*.h5, from tests/fuzz/known_hangs and later fuzz runs) must all
// be refused the same way. Without the screen these tests crash (ASan: heap overflow in
// H5O__attr_decode's strdup, H5HG_read), hang (H5HG__cache_heap_deserialize) or allocate
// gigabytes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/model_file.hpp"
#include "io/results_file.hpp"

namespace fs = std::filesystem;

namespace ppm::io::testing {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes golden() {
  std::ifstream in(std::string(PPM_SOURCE_DIR) + "/tests/files/model_v1.h5", std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Offset of the first occurrence of `pattern` in `f` at or after `from`, or f.size().
std::size_t search(const Bytes& f, const Bytes& pattern, std::size_t from = 0) {
  const auto it = std::search(f.begin() + static_cast<std::ptrdiff_t>(std::min(from, f.size())),
                              f.end(), pattern.begin(), pattern.end());
  return static_cast<std::size_t>(it - f.begin());
}

/// As search; the test fails when the pattern is absent.
std::size_t find(const Bytes& f, const Bytes& pattern, std::size_t from = 0) {
  const std::size_t at = search(f, pattern, from);
  EXPECT_LT(at, f.size()) << "pattern not in the golden file";
  return at;
}

Bytes text(const char* s, std::size_t n) {
  return Bytes(s, s + n);
}

Bytes le(std::uint64_t v, int bytes) {
  Bytes out;
  for (int b = 0; b < bytes; ++b) out.push_back(static_cast<std::uint8_t>(v >> (8 * b)));
  return out;
}

void put(Bytes& f, std::size_t at, const Bytes& b) {
  ASSERT_LE(at + b.size(), f.size());
  std::copy(b.begin(), b.end(), f.begin() + static_cast<std::ptrdiff_t>(at));
}

/// Offset of the address field of the first variable-length string element that refers
/// to the global heap collection at `gcol`: {length (4), address (8), index (4)}.
std::size_t vlen_ref(const Bytes& f, std::size_t gcol) {
  for (std::size_t at = search(f, le(gcol, 8)); at + 12 <= f.size();
       at = search(f, le(gcol, 8), at + 1)) {
    if (at < 4) continue;
    const std::uint32_t len = f[at - 4] | (f[at - 3] << 8) | (f[at - 2] << 16) | (f[at - 1] << 24);
    const std::uint32_t idx =
        f[at + 8] | (f[at + 9] << 8) | (f[at + 10] << 16) | (f[at + 11] << 24);
    if (at != gcol && len > 1 && len < 100000 && idx >= 1 && idx < 1000) return at;
  }
  ADD_FAILURE() << "no string element refers to the heap";
  return 0;
}

class Hdf5Screen : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = golden();
    ASSERT_GT(base_.size(), 4096u);
    path_ = (fs::temp_directory_path() /
             ("ppm_screen_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".h5"))
                .string();
  }
  void TearDown() override { fs::remove(path_); }

  /// Writes `f`, reads it as a model and as a results file: both must throw one
  /// InputError naming the file whose text contains `want`.
  void expect_refused(const Bytes& f, const std::string& want) {
    {
      std::ofstream out(path_, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
    }
    expect_input_error([&] { (void)read_model(path_); }, path_, want);
    expect_input_error([&] { ResultsReader r(path_); }, path_, want);
  }

  template <class Body>
  static void expect_input_error(Body&& body, const std::string& file, const std::string& want) {
    try {
      body();
      ADD_FAILURE() << "no error for " << file;
    } catch (const InputError& e) {
      ASSERT_FALSE(e.diagnostics().empty());
      EXPECT_EQ(e.diagnostics()[0].file, file) << e.what();
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos)
          << "wanted '" << want << "' in: " << e.what();
    }
  }

  Bytes base_;
  std::string path_;
};

TEST_F(Hdf5Screen, TheGoldenFileItselfPasses) {
  std::ofstream(path_, std::ios::binary)
      .write(reinterpret_cast<const char*>(base_.data()),
             static_cast<std::streamsize>(base_.size()));
  const Model m = read_model(path_);
  EXPECT_EQ(m.points.size(), 30);
  EXPECT_EQ(m.material_names.size(), 2u);
}

// libhdf5 strdup's an attribute name without a bound (H5O__attr_decode via H5Aexists).
TEST_F(Hdf5Screen, AttributeNameWithoutItsNulIsRefused) {
  Bytes f = base_;
  const std::size_t at = find(f, text("ppm_file\0", 9));
  std::fill(f.begin() + static_cast<std::ptrdiff_t>(at) + 8,
            f.begin() + static_cast<std::ptrdiff_t>(at) + 16, 'x');
  expect_refused(f, "attribute name not NUL-terminated");
}

// The 13 GB malloc: an attribute's dataspace declares far more data than its message holds.
TEST_F(Hdf5Screen, AttributeDataBeyondItsMessageIsRefused) {
  Bytes f = base_;
  // "origin": 1-D dataspace of 3 (version 1: version, rank 1, flags, 5 reserved, dims).
  const std::size_t name = find(f, text("origin\0", 7));
  const std::size_t dims = find(f, le(3, 8), name);
  ASSERT_LT(dims - name, 64u);
  put(f, dims, le(std::uint64_t{1} << 40, 8));
  if (search(f, le(3, 8), dims) == dims + 8)
    put(f, dims + 8, le(std::uint64_t{1} << 40, 8));  // max
  expect_refused(f, "attribute 'origin': data of");
}

// The hang: a global heap object of size 0 at index 0 (free space) never advances
// H5HG__cache_heap_deserialize's loop.
TEST_F(Hdf5Screen, GlobalHeapThatDoesNotTileIsRefused) {
  Bytes f = base_;
  const std::size_t gcol = find(f, text("GCOL", 4));
  put(f, gcol + 16, le(0, 2));  // object index 0: free space
  put(f, gcol + 24, le(0, 8));  // of size 0
  expect_refused(f, "does not tile the collection");
}

// H5HG_read uses a variable-length string's object index without checking it.
TEST_F(Hdf5Screen, StringNamingAMissingHeapObjectIsRefused) {
  Bytes f = base_;
  const std::size_t gcol = find(f, text("GCOL", 4));
  const std::size_t ref = vlen_ref(f, gcol);
  ASSERT_GT(ref, 0u);
  put(f, ref + 8, le(40000, 4));
  expect_refused(f, "missing from global heap");
}

// H5HG_read copies the whole object into a buffer of the string's length.
TEST_F(Hdf5Screen, HeapObjectLongerThanItsStringIsRefused) {
  Bytes f = base_;
  const std::size_t gcol = find(f, text("GCOL", 4));
  const std::size_t ref = vlen_ref(f, gcol);
  ASSERT_GT(ref, 0u);
  const std::uint32_t len = f[ref - 4] | (f[ref - 3] << 8);
  put(f, ref - 4, le(len - 1, 4));
  expect_refused(f, "refers to a heap object of");
}

// H5T__bit_find overflows on float types whose bit fields lie outside the element.
TEST_F(Hdf5Screen, FloatTypeThatIsNotIeeeIsRefused) {
  Bytes f = base_;
  // IEEE binary64 LE: class 1 v1, bits 0x3f20, size 8, offset 0, precision 64, exponent
  // at 52 (11 bits), mantissa at 0 (52 bits), bias 1023.
  const Bytes f64{0x11, 0x20, 0x3f, 0x00, 8, 0, 0, 0, 0, 0, 64, 0, 52, 11, 0, 52, 0xff, 0x03, 0, 0};
  const std::size_t at = find(f, f64);
  f[at + 10] = 0xff;  // precision 0x40ff bits
  f[at + 11] = 0x40;
  expect_refused(f, "not IEEE binary32 or binary64");
}

// Every regression input of the fuzzers: refused with one InputError, never a crash.
TEST_F(Hdf5Screen, FuzzRegressionFilesAreRefusedCleanly) {
  const fs::path dir = fs::path(PPM_SOURCE_DIR) / "tests/fuzz/regressions";
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".h5") continue;
    ++files;
    const std::string file = entry.path().string();
    SCOPED_TRACE(file);
    expect_input_error([&] { (void)read_model(file); }, file, "");
    expect_input_error(
        [&] {
          ResultsReader r(file);
          for (auto s : r.steps()) (void)r.read_step(s);
          (void)r.history();
          if (r.has_checkpoint()) (void)r.checkpoint();
        },
        file, "");
  }
  EXPECT_GE(files, 4);
}

}  // namespace
}  // namespace ppm::io::testing
