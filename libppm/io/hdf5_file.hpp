// A thin RAII wrapper over the HDF5 C API for model.h5 and results.h5 (design §5,
// docs/file-schema.md). HDF5 stays a private dependency of ppm::io: this header does not
// include <hdf5.h>. The library's automatic error printing is switched off; every failing
// call throws ppm::InputError whose diagnostic names the file (Diagnostic::file), the
// object path (Diagnostic::key) and what went wrong, with HDF5's innermost reason where
// it gives one. A file opened for reading is screened first (class Screen in the .cpp):
// every HDF5 structure that libhdf5 would decode for one of our reads (superblock, the
// object header of every path before it is opened, attribute messages, datatypes,
// dataspaces, layouts, filter pipelines, the global heap objects of variable-length
// strings) is checked on the raw bytes against the subset of the format ppm's files use,
// and anything else is an InputError; libhdf5 1.10.8 overflows buffers, hangs or makes
// absurd allocations on some damaged structures it does not validate itself
// (tests/fuzz/README.md). Not thread-safe (the Debian HDF5 build is serial): use one File per
// thread at most and never share one.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace ppm::io::h5 {

class Screen;  // raw-byte checks of a file opened for reading (hdf5_file.cpp)

/// The element types ppm's files use. On disk they are little-endian IEEE float64 and
/// two's-complement int64/int32/uint8; any byte order is accepted on read.
enum class ElementType { float64, int64, int32, uint8 };

/// "float64", "int64", "int32", "uint8".
const char* to_string(ElementType type);

/// What a dataset holds, as HDF5 reports it.
struct DatasetInfo {
  int rank = 0;             ///< 0 = scalar dataspace, -1 = null dataspace
  std::vector<Index> dims;  ///< [rank]
  std::string type;         ///< "float64", "int32", "uint16", "float32", "string", ...
  bool chunked = false;
  std::vector<Index> chunk_dims;     ///< [rank] when chunked
  std::vector<std::string> filters;  ///< pipeline in order: "shuffle", "deflate", ...
  int deflate_level = -1;            ///< -1 when not deflated
  Index elements() const;
};

/// A dataset read into memory, row-major: rows x cols (cols = 1 for a 1-D dataset).
template <class T>
struct Array {
  std::vector<T> values;
  Index rows = 0;
  Index cols = 1;
  int rank = 1;
};

/// Datasets above this many bytes are chunked, shuffled and deflated (level 4);
/// smaller ones are stored contiguous (compression would not pay for the chunk index).
inline constexpr Index kCompressAboveBytes = 4096;
/// Target chunk size in bytes: whole rows, at most this much (fits HDF5's 1 MiB cache).
inline constexpr Index kChunkBytes = 256 * 1024;
inline constexpr int kDeflateLevel = 4;

class File {
 public:
  enum class Mode {
    read,        ///< existing file, read-only
    read_write,  ///< existing file, for modification
    create,      ///< new file, truncating any existing one
  };

  /// Opens or creates `path`. Opening checks, with clear messages, that the file
  /// exists, is a regular non-empty file and is HDF5 (a truncated file fails here).
  File(std::string path, Mode mode);
  ~File();  ///< closes without throwing (errors on this path are ignored)
  File(File&& other) noexcept;
  File& operator=(File&& other) noexcept;
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  const std::string& path() const { return path_; }
  bool is_open() const { return id_ >= 0; }

  /// Flushes and closes; throws when HDF5 cannot finish writing the file.
  void close();
  /// Writes buffered data to disk (the file stays open).
  void flush();

  // ------------------------------------------------------------------ structure
  /// Creates a group and any missing parent groups; an existing group is fine.
  void create_group(const std::string& path);
  /// True when every component of `path` exists ("/" always does).
  bool exists(const std::string& path) const;
  bool is_group(const std::string& path) const;
  bool is_dataset(const std::string& path) const;
  /// Throws "missing group" / "is not a group" unless `path` is a group.
  void require_group(const std::string& path) const;
  /// Names of the direct children of a group, in HDF5's name order.
  std::vector<std::string> children(const std::string& group) const;
  /// Unlinks a group or dataset (the space is not reclaimed in the file).
  void remove(const std::string& path);

  // ------------------------------------------------------------------ datasets
  /// Writes a 1-D dataset of data.size() elements (zero-length allowed).
  template <class T>
  void write(const std::string& path, std::span<const T> data);
  /// Writes a 2-D dataset [data.size()/cols x cols], row-major; cols >= 1 and must
  /// divide data.size() (zero rows allowed).
  template <class T>
  void write(const std::string& path, std::span<const T> data, Index cols);

  /// Rank, dimensions, element type and storage of a dataset; throws when missing.
  DatasetInfo info(const std::string& path) const;

  /// Reads a dataset of element type T (exact class, size and sign; byte order free).
  /// rank: 1 or 2 required, 0 = either. cols: required column count of a 2-D dataset,
  /// -1 = any. A mismatch throws e.g. "expected 1-D int64, found 2-D float64".
  template <class T>
  Array<T> read(const std::string& path, int rank = 0, Index cols = -1) const;
  template <class T>
  std::vector<T> read_1d(const std::string& path) const {
    return read<T>(path, 1).values;
  }

  // ------------------------------------------------------------------ attributes
  // Attributes hang on an object (group or dataset) named by `object` ("/" = root).
  // Strings are variable-length UTF-8 (h5py reads them as str); string arrays are 1-D
  // arrays of those. Empty numeric/string arrays use a null dataspace.
  bool has_attribute(const std::string& object, const std::string& name) const;
  void write_attribute(const std::string& object, const std::string& name, double value);
  void write_attribute(const std::string& object, const std::string& name, std::int64_t value);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::string& value);
  void write_attribute(const std::string& object, const std::string& name,
                       std::span<const double> values);
  void write_attribute(const std::string& object, const std::string& name,
                       std::span<const std::int64_t> values);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<std::string>& values);

  /// Readers check presence and class (any float / any integer / any string, fixed or
  /// variable length); a scalar reader also takes a one-element array. `length` >= 0
  /// requires that many elements.
  double read_attribute_f64(const std::string& object, const std::string& name) const;
  std::int64_t read_attribute_i64(const std::string& object, const std::string& name) const;
  std::string read_attribute_string(const std::string& object, const std::string& name) const;
  std::vector<double> read_attribute_f64s(const std::string& object, const std::string& name,
                                          Index length = -1) const;
  std::vector<std::int64_t> read_attribute_i64s(const std::string& object, const std::string& name,
                                                Index length = -1) const;
  std::vector<std::string> read_attribute_strings(const std::string& object,
                                                  const std::string& name) const;

  /// Throws ppm::InputError{file = path(), key = object, message}.
  [[noreturn]] void fail(const std::string& object, const std::string& message) const;

 private:
  /// Mode::read: checks the object header at `path` (a hard link that exists) before
  /// libhdf5 opens it; throws InputError{path} when it is damaged or of a kind ppm's files
  /// never use. No-op in the write modes.
  void screen_object(const std::string& path) const;

  std::string path_;
  std::int64_t id_ = -1;            ///< hid_t (int64_t in HDF5 >= 1.10, checked in the .cpp)
  std::unique_ptr<Screen> screen_;  ///< Mode::read only
};

/// Joins an HDF5 base path and a relative name: join("/", "points/x") = "/points/x",
/// join("/model", "points/x") = "/model/points/x".
std::string join(const std::string& base, const std::string& name);

}  // namespace ppm::io::h5
