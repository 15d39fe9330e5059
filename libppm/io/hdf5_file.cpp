// RAII wrapper over the HDF5 C API (hdf5_file.hpp). Every hid_t lives in a Handle that
// closes it with the matching H5?close; every failing call becomes ppm::InputError via
// File::fail, with the innermost message of HDF5's error stack appended.
#include "io/hdf5_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <type_traits>
#include <utility>

#include "core/error.hpp"

static_assert(std::is_same_v<hid_t, std::int64_t>, "HDF5 >= 1.10 is required (64-bit hid_t)");

namespace ppm::io::h5 {
namespace {

/// Owns one HDF5 identifier; closes it with `closer` (H5Fclose, H5Dclose, ...).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      closer_ = o.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset() {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = -1;
  }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

/// Turns off HDF5's printing of error stacks (per thread in thread-safe builds, so it is
/// repeated for every File).
void silence_hdf5() {
  H5open();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

herr_t innermost_error(unsigned /*n*/, const H5E_error2_t* err, void* data) {
  auto* out = static_cast<std::string*>(data);
  if (err != nullptr && err->desc != nullptr && err->desc[0] != '\0') *out = err->desc;
  return 0;
}

/// The innermost (most specific) message on HDF5's error stack, then clears the stack.
std::string take_hdf5_error() {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, innermost_error, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

std::string with_detail(std::string message) {
  const std::string detail = take_hdf5_error();
  if (!detail.empty()) message += " (HDF5: " + detail + ")";
  return message;
}

template <class T>
struct TypeTraits;
template <>
struct TypeTraits<double> {
  static constexpr ElementType kind = ElementType::float64;
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};
template <>
struct TypeTraits<std::int64_t> {
  static constexpr ElementType kind = ElementType::int64;
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
};
template <>
struct TypeTraits<std::int32_t> {
  static constexpr ElementType kind = ElementType::int32;
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static hid_t file() { return H5T_STD_I32LE; }
};
template <>
struct TypeTraits<std::uint8_t> {
  static constexpr ElementType kind = ElementType::uint8;
  static hid_t memory() { return H5T_NATIVE_UINT8; }
  static hid_t file() { return H5T_STD_U8LE; }
};

/// "float64", "int16", "uint8", "string", "compound", ... for any HDF5 datatype.
std::string describe_type(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::size_t bits = 8 * H5Tget_size(type);
  switch (cls) {
    case H5T_INTEGER:
      return std::string(H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(bits);
    case H5T_FLOAT:
      return "float" + std::to_string(bits);
    case H5T_STRING:
      return "string";
    case H5T_BITFIELD:
      return "bitfield";
    case H5T_OPAQUE:
      return "opaque";
    case H5T_COMPOUND:
      return "compound";
    case H5T_REFERENCE:
      return "reference";
    case H5T_ENUM:
      return "enum";
    case H5T_VLEN:
      return "variable-length sequence";
    case H5T_ARRAY:
      return "array";
    default:
      return "unknown type";
  }
}

bool matches(hid_t type, ElementType kind) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::size_t size = H5Tget_size(type);
  switch (kind) {
    case ElementType::float64:
      return cls == H5T_FLOAT && size == 8;
    case ElementType::int64:
      return cls == H5T_INTEGER && size == 8 && H5Tget_sign(type) == H5T_SGN_2;
    case ElementType::int32:
      return cls == H5T_INTEGER && size == 4 && H5Tget_sign(type) == H5T_SGN_2;
    case ElementType::uint8:
      return cls == H5T_INTEGER && size == 1 && H5Tget_sign(type) == H5T_SGN_NONE;
  }
  return false;
}

/// Rank and dimensions of a dataspace: rank 0 = scalar, -1 = null (no elements).
std::pair<int, std::vector<Index>> extent(hid_t space) {
  const H5S_class_t cls = H5Sget_simple_extent_type(space);
  if (cls == H5S_SCALAR) return {0, {}};
  if (cls != H5S_SIMPLE) return {-1, {}};
  const int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return {rank, std::vector<Index>(dims.begin(), dims.end())};
}

std::string describe_rank(int rank) {
  if (rank == 0) return "scalar";
  if (rank < 0) return "null dataspace";
  return std::to_string(rank) + "-D";
}

std::string format_dims(const std::vector<Index>& dims) {
  std::string out = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i > 0) out += " x ";
    out += std::to_string(dims[i]);
  }
  return out + "]";
}

/// Variable-length UTF-8 string type (h5py reads it as str).
Handle utf8_string_type() {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), H5T_VARIABLE);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
  return type;
}

Handle dataspace_for(Index n, bool scalar) {
  if (scalar) return Handle(H5Screate(H5S_SCALAR), H5Sclose);
  if (n == 0) return Handle(H5Screate(H5S_NULL), H5Sclose);
  const hsize_t dims[1] = {static_cast<hsize_t>(n)};
  return Handle(H5Screate_simple(1, dims, nullptr), H5Sclose);
}

}  // namespace

const char* to_string(ElementType type) {
  switch (type) {
    case ElementType::float64:
      return "float64";
    case ElementType::int64:
      return "int64";
    case ElementType::int32:
      return "int32";
    case ElementType::uint8:
      return "uint8";
  }
  return "?";
}

Index DatasetInfo::elements() const {
  if (rank < 0) return 0;
  Index n = 1;
  for (Index d : dims) n *= d;
  return n;
}

std::string join(const std::string& base, const std::string& name) {
  if (name.empty()) return base.empty() ? "/" : base;
  if (base.empty() || base == "/") return "/" + name;
  return base.back() == '/' ? base + name : base + "/" + name;
}

// ====================================================================== File

File::File(std::string path, Mode mode) : path_(std::move(path)) {
  silence_hdf5();
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  // SEMI: closing fails while objects are still open, so a leaked handle shows up.
  H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_SEMI);
#if H5_VERSION_GE(1, 10, 7)
  // Keep HDF5's file locks, but do not fail on file systems without lock support.
  H5Pset_file_locking(fapl.get(), true, true);
#endif
  if (mode == Mode::create) {
    id_ = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
    if (id_ < 0) fail("/", with_detail("cannot create HDF5 file"));
    return;
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path_, ec);
  if (ec || !fs::exists(status)) fail("/", "no such file");
  if (fs::is_directory(status)) fail("/", "is a directory, not an HDF5 file");
  const auto size = fs::file_size(path_, ec);
  if (ec) fail("/", "cannot read file: " + ec.message());
  if (size == 0) fail("/", "empty file (0 bytes), not an HDF5 file");
  const htri_t is_hdf5 = H5Fis_hdf5(path_.c_str());
  if (is_hdf5 < 0) fail("/", with_detail("cannot read file"));
  if (is_hdf5 == 0) {
    take_hdf5_error();
    fail("/", "not an HDF5 file (no HDF5 signature in its " + std::to_string(size) + " bytes)");
  }
  id_ = H5Fopen(path_.c_str(), mode == Mode::read ? H5F_ACC_RDONLY : H5F_ACC_RDWR, fapl.get());
  if (id_ < 0) fail("/", with_detail("cannot open HDF5 file (damaged or truncated?)"));
}

File::~File() {
  if (id_ >= 0) {
    H5Fclose(id_);
    H5Eclear2(H5E_DEFAULT);
  }
}

File::File(File&& other) noexcept
    : path_(std::move(other.path_)), id_(std::exchange(other.id_, -1)) {}

File& File::operator=(File&& other) noexcept {
  if (this != &other) {
    if (id_ >= 0) H5Fclose(id_);
    path_ = std::move(other.path_);
    id_ = std::exchange(other.id_, -1);
  }
  return *this;
}

void File::fail(const std::string& object, const std::string& message) const {
  throw InputError(std::vector<Diagnostic>{Diagnostic{path_, 0, 0, object, message}});
}

void File::close() {
  if (id_ < 0) return;
  const hid_t id = std::exchange(id_, -1);
  if (H5Fclose(id) < 0) fail("/", with_detail("cannot finish writing the file"));
}

void File::flush() {
  if (H5Fflush(id_, H5F_SCOPE_GLOBAL) < 0) fail("/", with_detail("cannot flush the file"));
}

// ------------------------------------------------------------------ structure

bool File::exists(const std::string& path) const {
  if (path.empty() || path == "/") return true;
  // H5Lexists fails (rather than returning false) when a parent is missing, so walk
  // the components one by one.
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    pos = path.find('/', pos + 1);
    const std::string prefix = path.substr(0, pos);
    if (prefix.empty() || prefix == "/") continue;
    const htri_t e = H5Lexists(id_, prefix.c_str(), H5P_DEFAULT);
    if (e <= 0) {
      take_hdf5_error();
      return false;
    }
    if (pos != std::string::npos && !is_group(prefix)) return false;
  }
  return true;
}

namespace {
H5I_type_t object_kind(hid_t file, const std::string& path) {
  Handle obj(H5Oopen(file, path.c_str(), H5P_DEFAULT), H5Oclose);
  if (!obj.valid()) {
    take_hdf5_error();
    return H5I_BADID;
  }
  return H5Iget_type(obj.get());
}
}  // namespace

bool File::is_group(const std::string& path) const {
  if (path.empty() || path == "/") return true;
  const htri_t e = H5Lexists(id_, path.c_str(), H5P_DEFAULT);
  if (e <= 0) {
    take_hdf5_error();
    return false;
  }
  return object_kind(id_, path) == H5I_GROUP;
}

bool File::is_dataset(const std::string& path) const {
  return exists(path) && object_kind(id_, path) == H5I_DATASET;
}

void File::require_group(const std::string& path) const {
  if (!exists(path)) fail(path, "missing group");
  if (!is_group(path)) fail(path, "is not a group");
}

void File::create_group(const std::string& path) {
  if (exists(path)) {
    if (!is_group(path)) fail(path, "exists and is not a group");
    return;
  }
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Handle group(H5Gcreate2(id_, path.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!group.valid()) fail(path, with_detail("cannot create group"));
}

std::vector<std::string> File::children(const std::string& group) const {
  require_group(group);
  Handle g(H5Gopen2(id_, group.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail(group, with_detail("cannot open group"));
  H5G_info_t info;
  if (H5Gget_info(g.get(), &info) < 0) fail(group, with_detail("cannot list group"));
  std::vector<std::string> names;
  names.reserve(info.nlinks);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t len =
        H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (len < 0) fail(group, with_detail("cannot list group"));
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(),
                       H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(len));
    names.push_back(std::move(name));
  }
  return names;
}

void File::remove(const std::string& path) {
  if (!exists(path)) fail(path, "cannot remove: no such object");
  if (H5Ldelete(id_, path.c_str(), H5P_DEFAULT) < 0) fail(path, with_detail("cannot remove"));
}

// ------------------------------------------------------------------ datasets

namespace {
template <class T>
void write_dataset(const File& file, hid_t fid, const std::string& path, const T* data, Index rows,
                   Index cols, int rank) {
  const hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
  if (!space.valid()) file.fail(path, with_detail("cannot create dataspace"));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  const Index row_bytes = cols * static_cast<Index>(sizeof(T));
  if (rows * row_bytes > kCompressAboveBytes) {
    // Chunks of whole rows, about kChunkBytes each; shuffle groups the bytes of equal
    // significance, which deflate then compresses far better for numeric arrays.
    const Index chunk_rows = std::clamp<Index>(kChunkBytes / row_bytes, 1, rows);
    const hsize_t chunk[2] = {static_cast<hsize_t>(chunk_rows), static_cast<hsize_t>(cols)};
    if (H5Pset_chunk(dcpl.get(), rank, chunk) < 0 || H5Pset_shuffle(dcpl.get()) < 0 ||
        H5Pset_deflate(dcpl.get(), kDeflateLevel) < 0) {
      file.fail(path, with_detail("cannot set up chunked, compressed storage"));
    }
  }
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Handle dset(H5Dcreate2(fid, path.c_str(), TypeTraits<T>::file(), space.get(), lcpl.get(),
                         dcpl.get(), H5P_DEFAULT),
              H5Dclose);
  if (!dset.valid()) file.fail(path, with_detail("cannot create dataset"));
  if (rows * cols > 0 &&
      H5Dwrite(dset.get(), TypeTraits<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    file.fail(path, with_detail("cannot write dataset"));
  }
}
}  // namespace

template <class T>
void File::write(const std::string& path, std::span<const T> data) {
  write_dataset<T>(*this, id_, path, data.data(), static_cast<Index>(data.size()), 1, 1);
}

template <class T>
void File::write(const std::string& path, std::span<const T> data, Index cols) {
  const auto n = static_cast<Index>(data.size());
  if (cols < 1 || n % cols != 0) {
    fail(path, "cannot write " + std::to_string(n) + " values as rows of " + std::to_string(cols) +
                   " columns");
  }
  write_dataset<T>(*this, id_, path, data.data(), n / cols, cols, 2);
}

DatasetInfo File::info(const std::string& path) const {
  if (!exists(path)) fail(path, "missing dataset");
  if (!is_dataset(path)) fail(path, "is a group, expected a dataset");
  Handle dset(H5Dopen2(id_, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(path, with_detail("cannot open dataset"));
  Handle space(H5Dget_space(dset.get()), H5Sclose);
  Handle type(H5Dget_type(dset.get()), H5Tclose);
  Handle dcpl(H5Dget_create_plist(dset.get()), H5Pclose);
  if (!space.valid() || !type.valid() || !dcpl.valid()) {
    fail(path, with_detail("cannot inspect dataset"));
  }
  DatasetInfo out;
  std::tie(out.rank, out.dims) = extent(space.get());
  out.type = describe_type(type.get());
  out.chunked = H5Pget_layout(dcpl.get()) == H5D_CHUNKED;
  if (out.chunked && out.rank > 0) {
    std::vector<hsize_t> chunk(static_cast<std::size_t>(out.rank));
    H5Pget_chunk(dcpl.get(), out.rank, chunk.data());
    out.chunk_dims.assign(chunk.begin(), chunk.end());
  }
  const int nfilters = H5Pget_nfilters(dcpl.get());
  for (int f = 0; f < nfilters; ++f) {
    unsigned flags = 0;
    std::size_t nelements = 4;
    unsigned values[4] = {0, 0, 0, 0};
    char name[64] = {0};
    unsigned config = 0;
    const H5Z_filter_t id = H5Pget_filter2(dcpl.get(), static_cast<unsigned>(f), &flags, &nelements,
                                           values, sizeof(name), name, &config);
    if (id == H5Z_FILTER_DEFLATE) {
      out.filters.emplace_back("deflate");
      out.deflate_level = nelements > 0 ? static_cast<int>(values[0]) : -1;
    } else if (id == H5Z_FILTER_SHUFFLE) {
      out.filters.emplace_back("shuffle");
    } else {
      out.filters.emplace_back(name[0] != '\0' ? name : "filter " + std::to_string(id));
    }
  }
  return out;
}

template <class T>
Array<T> File::read(const std::string& path, int rank, Index cols) const {
  if (!exists(path)) fail(path, "missing dataset");
  if (!is_dataset(path)) fail(path, "is a group, expected a dataset");
  Handle dset(H5Dopen2(id_, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(path, with_detail("cannot open dataset"));
  Handle space(H5Dget_space(dset.get()), H5Sclose);
  Handle type(H5Dget_type(dset.get()), H5Tclose);
  if (!space.valid() || !type.valid()) fail(path, with_detail("cannot inspect dataset"));
  const auto [found_rank, dims] = extent(space.get());
  const char* want = to_string(TypeTraits<T>::kind);
  const bool rank_ok = rank == 0 ? (found_rank == 1 || found_rank == 2) : found_rank == rank;
  if (!rank_ok || !matches(type.get(), TypeTraits<T>::kind)) {
    const std::string want_shape = rank == 0 ? "1-D or 2-D" : std::to_string(rank) + "-D";
    std::string found = describe_rank(found_rank) + " " + describe_type(type.get());
    if (found_rank > 0) found += " " + format_dims(dims);
    fail(path, "expected " + want_shape + " " + want + ", found " + found);
  }
  Array<T> out;
  out.rank = found_rank;
  out.rows = dims[0];
  out.cols = found_rank == 2 ? dims[1] : 1;
  if (cols >= 0 && found_rank == 2 && out.cols != cols) {
    fail(path, "expected 2-D " + std::string(want) + " with " + std::to_string(cols) +
                   " columns, found " + format_dims(dims));
  }
  // A damaged or hostile header can declare an extent far beyond the data behind it
  // (chunks never written read as the fill value): refuse more than the dataset stores,
  // allowing for deflate's best ratio (1032:1), before allocating anything.
  const double bytes = static_cast<double>(out.rows) * static_cast<double>(out.cols) *
                       static_cast<double>(sizeof(T));
  const double stored = static_cast<double>(H5Dget_storage_size(dset.get()));
  if (bytes > static_cast<double>(kCompressAboveBytes) && bytes > 1100.0 * stored) {
    fail(path, "dataset " + format_dims(dims) + " declares " + std::to_string(bytes / 1048576.0) +
                   " MiB but the file stores " + std::to_string(stored / 1048576.0) +
                   " MiB for it (damaged file?)");
  }
  try {
    out.values.resize(static_cast<std::size_t>(out.rows * out.cols));
  } catch (const std::exception&) {  // bad_alloc / length_error from absurd dimensions
    fail(path, "dataset " + format_dims(dims) + " is too large to read");
  }
  if (!out.values.empty() && H5Dread(dset.get(), TypeTraits<T>::memory(), H5S_ALL, H5S_ALL,
                                     H5P_DEFAULT, out.values.data()) < 0) {
    fail(path, with_detail("cannot read dataset (damaged file?)"));
  }
  return out;
}

#define PPM_H5_INSTANTIATE(T)                                                  \
  template void File::write<T>(const std::string&, std::span<const T>);        \
  template void File::write<T>(const std::string&, std::span<const T>, Index); \
  template Array<T> File::read<T>(const std::string&, int, Index) const;
PPM_H5_INSTANTIATE(double)
PPM_H5_INSTANTIATE(std::int64_t)
PPM_H5_INSTANTIATE(std::int32_t)
PPM_H5_INSTANTIATE(std::uint8_t)
#undef PPM_H5_INSTANTIATE

// ------------------------------------------------------------------ attributes

namespace {

std::string attribute_key(const std::string& name) {
  return "attribute '" + name + "'";
}

/// Opens `object` for attribute access; throws when it is missing.
Handle open_object(const File& file, hid_t fid, const std::string& object) {
  if (!file.exists(object)) file.fail(object, "missing object");
  Handle obj(H5Oopen(fid, object.c_str(), H5P_DEFAULT), H5Oclose);
  if (!obj.valid()) file.fail(object, with_detail("cannot open object"));
  return obj;
}

/// Creates (replacing any existing) attribute `name` and writes `data` of `memtype`.
void put_attribute(const File& file, hid_t fid, const std::string& object, const std::string& name,
                   hid_t file_type, hid_t memtype, Handle space, const void* data, bool has_data) {
  Handle obj = open_object(file, fid, object);
  const htri_t present = H5Aexists(obj.get(), name.c_str());
  if (present > 0 && H5Adelete(obj.get(), name.c_str()) < 0) {
    file.fail(object, with_detail(attribute_key(name) + ": cannot replace"));
  }
  Handle attr(H5Acreate2(obj.get(), name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  if (!attr.valid()) file.fail(object, with_detail(attribute_key(name) + ": cannot create"));
  if (has_data && H5Awrite(attr.get(), memtype, data) < 0) {
    file.fail(object, with_detail(attribute_key(name) + ": cannot write"));
  }
}

/// An open attribute with its type, element count and shape.
struct OpenAttribute {
  Handle attr;
  Handle type;
  Handle space;
  Index count = 0;
  int rank = 0;
};

OpenAttribute get_attribute(const File& file, hid_t fid, const std::string& object,
                            const std::string& name, H5T_class_t want_class, const char* want) {
  Handle obj = open_object(file, fid, object);
  const htri_t present = H5Aexists(obj.get(), name.c_str());
  if (present <= 0) {
    take_hdf5_error();
    file.fail(object, attribute_key(name) + " missing");
  }
  OpenAttribute a;
  a.attr = Handle(H5Aopen(obj.get(), name.c_str(), H5P_DEFAULT), H5Aclose);
  if (!a.attr.valid()) file.fail(object, with_detail(attribute_key(name) + ": cannot open"));
  a.type = Handle(H5Aget_type(a.attr.get()), H5Tclose);
  a.space = Handle(H5Aget_space(a.attr.get()), H5Sclose);
  if (!a.type.valid() || !a.space.valid()) {
    file.fail(object, with_detail(attribute_key(name) + ": cannot inspect"));
  }
  if (H5Tget_class(a.type.get()) != want_class) {
    file.fail(object, attribute_key(name) + ": expected " + want + ", found " +
                          describe_type(a.type.get()));
  }
  const auto [rank, dims] = extent(a.space.get());
  a.rank = rank;
  if (rank > 1) {
    file.fail(object, attribute_key(name) + ": expected a scalar or 1-D attribute, found " +
                          format_dims(dims));
  }
  a.count = rank < 0 ? 0 : (rank == 0 ? 1 : dims[0]);
  return a;
}

void require_count(const File& file, const std::string& object, const std::string& name,
                   Index found, Index want) {
  if (want >= 0 && found != want) {
    file.fail(object, attribute_key(name) + ": expected " + std::to_string(want) +
                          " values, found " + std::to_string(found));
  }
}

template <class T>
std::vector<T> read_numeric_attribute(const File& file, hid_t fid, const std::string& object,
                                      const std::string& name, H5T_class_t cls, const char* want,
                                      hid_t memtype, Index length) {
  OpenAttribute a = get_attribute(file, fid, object, name, cls, want);
  require_count(file, object, name, a.count, length);
  std::vector<T> out(static_cast<std::size_t>(a.count));
  if (!out.empty() && H5Aread(a.attr.get(), memtype, out.data()) < 0) {
    file.fail(object, with_detail(attribute_key(name) + ": cannot read"));
  }
  return out;
}

}  // namespace

bool File::has_attribute(const std::string& object, const std::string& name) const {
  if (!exists(object)) return false;
  Handle obj(H5Oopen(id_, object.c_str(), H5P_DEFAULT), H5Oclose);
  if (!obj.valid()) {
    take_hdf5_error();
    return false;
  }
  const htri_t present = H5Aexists(obj.get(), name.c_str());
  if (present < 0) take_hdf5_error();
  return present > 0;
}

void File::write_attribute(const std::string& object, const std::string& name, double value) {
  put_attribute(*this, id_, object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, dataspace_for(1, true),
                &value, true);
}

void File::write_attribute(const std::string& object, const std::string& name, std::int64_t value) {
  put_attribute(*this, id_, object, name, H5T_STD_I64LE, H5T_NATIVE_INT64, dataspace_for(1, true),
                &value, true);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           const std::string& value) {
  Handle type = utf8_string_type();
  const char* ptr = value.c_str();
  put_attribute(*this, id_, object, name, type.get(), type.get(), dataspace_for(1, true), &ptr,
                true);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           std::span<const double> values) {
  const auto n = static_cast<Index>(values.size());
  put_attribute(*this, id_, object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                dataspace_for(n, false), values.data(), n > 0);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           std::span<const std::int64_t> values) {
  const auto n = static_cast<Index>(values.size());
  put_attribute(*this, id_, object, name, H5T_STD_I64LE, H5T_NATIVE_INT64, dataspace_for(n, false),
                values.data(), n > 0);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           const std::vector<std::string>& values) {
  Handle type = utf8_string_type();
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& v : values) ptrs.push_back(v.c_str());
  const auto n = static_cast<Index>(values.size());
  put_attribute(*this, id_, object, name, type.get(), type.get(), dataspace_for(n, false),
                ptrs.data(), n > 0);
}

double File::read_attribute_f64(const std::string& object, const std::string& name) const {
  const auto v = read_numeric_attribute<double>(*this, id_, object, name, H5T_FLOAT, "float",
                                                H5T_NATIVE_DOUBLE, 1);
  return v[0];
}

std::int64_t File::read_attribute_i64(const std::string& object, const std::string& name) const {
  const auto v = read_numeric_attribute<std::int64_t>(*this, id_, object, name, H5T_INTEGER,
                                                      "integer", H5T_NATIVE_INT64, 1);
  return v[0];
}

std::vector<double> File::read_attribute_f64s(const std::string& object, const std::string& name,
                                              Index length) const {
  return read_numeric_attribute<double>(*this, id_, object, name, H5T_FLOAT, "float",
                                        H5T_NATIVE_DOUBLE, length);
}

std::vector<std::int64_t> File::read_attribute_i64s(const std::string& object,
                                                    const std::string& name, Index length) const {
  return read_numeric_attribute<std::int64_t>(*this, id_, object, name, H5T_INTEGER, "integer",
                                              H5T_NATIVE_INT64, length);
}

std::vector<std::string> File::read_attribute_strings(const std::string& object,
                                                      const std::string& name) const {
  OpenAttribute a = get_attribute(*this, id_, object, name, H5T_STRING, "string");
  std::vector<std::string> out;
  if (a.count == 0) return out;
  out.reserve(static_cast<std::size_t>(a.count));
  const htri_t variable = H5Tis_variable_str(a.type.get());
  if (variable > 0) {
    Handle memtype = utf8_string_type();
    H5Tset_cset(memtype.get(), H5Tget_cset(a.type.get()));
    std::vector<char*> buf(static_cast<std::size_t>(a.count), nullptr);
    if (H5Aread(a.attr.get(), memtype.get(), buf.data()) < 0) {
      fail(object, with_detail(attribute_key(name) + ": cannot read"));
    }
    for (char* s : buf) out.emplace_back(s != nullptr ? s : "");
#if H5_VERSION_GE(1, 12, 0)
    H5Treclaim(memtype.get(), a.space.get(), H5P_DEFAULT, buf.data());
#else
    H5Dvlen_reclaim(memtype.get(), a.space.get(), H5P_DEFAULT, buf.data());
#endif
    return out;
  }
  // Fixed-length strings (e.g. numpy 'S' arrays written by h5py): NUL- or space-padded.
  const std::size_t size = H5Tget_size(a.type.get());
  const H5T_str_t pad = H5Tget_strpad(a.type.get());
  Handle memtype(H5Tcopy(a.type.get()), H5Tclose);
  std::vector<char> buf(size * static_cast<std::size_t>(a.count));
  if (H5Aread(a.attr.get(), memtype.get(), buf.data()) < 0) {
    fail(object, with_detail(attribute_key(name) + ": cannot read"));
  }
  for (Index i = 0; i < a.count; ++i) {
    const char* begin = buf.data() + static_cast<std::size_t>(i) * size;
    std::size_t len = strnlen(begin, size);
    if (pad == H5T_STR_SPACEPAD) {
      while (len > 0 && begin[len - 1] == ' ') --len;
    }
    out.emplace_back(begin, len);
  }
  return out;
}

std::string File::read_attribute_string(const std::string& object, const std::string& name) const {
  auto values = read_attribute_strings(object, name);
  if (values.size() != 1) {
    fail(object,
         attribute_key(name) + ": expected one string, found " + std::to_string(values.size()));
  }
  return std::move(values[0]);
}

}  // namespace ppm::io::h5
