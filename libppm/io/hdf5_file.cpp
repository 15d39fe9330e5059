// RAII wrapper over the HDF5 C API (hdf5_file.hpp). Every hid_t lives in a Handle that
// closes it with the matching H5?close; every failing call becomes ppm::InputError via
// File::fail, with the innermost message of HDF5's error stack appended.
#include "io/hdf5_file.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <system_error>
#include <tuple>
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

// ====================================================================== Screen

/// Raw-byte checks of a file opened for reading, made before libhdf5 decodes the same
/// structures (hdf5_file.hpp; tests/fuzz/README.md, "libhdf5 defects"). libhdf5 1.10.8
/// trusts several fields of a file: attribute names are strdup'ed without a bound,
/// attribute data of nelem x size bytes is copied out of a message that may be shorter
/// (or allocated first: the 13 GB malloc), a global heap collection whose objects do not
/// tile it makes its parser loop forever or read past it, a variable-length string's
/// heap index is used unchecked, and a float type with bit fields outside its size
/// overflows in H5T__bit_find during conversion. The screen accepts exactly the subset
/// of HDF5 1.10's format that ppm's writer (and h5py with its defaults) produce:
/// superblock versions 0-3 with 8-byte offsets and lengths; object header versions 1
/// and 2 with continuation chunks; symbol-table and compact (link message) groups with
/// hard links; datasets of IEEE float32/64 or standard 1/2/4/8-byte integers or strings,
/// contiguous / compact / version-3 chunked, filters deflate, shuffle and fletcher32;
/// attributes of those types and variable-length strings, stored in the object header.
/// Anything else (shared or committed messages, dense link or attribute storage, soft and
/// external links, external data files, compound/enum/array/reference/opaque/time/
/// bitfield/variable-length-sequence types, virtual datasets, layout version 4 chunk
/// indexes) is refused before libhdf5 sees it. Addresses are relative to the superblock.
class Screen {
 public:
  /// Reason for refusing a structure, caught at the File boundary and turned into
  /// an InputError naming the file and object.
  struct Refused {
    std::string what;
  };

  explicit Screen(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw Refused{"cannot open for reading"};
    struct stat st {};
    if (::fstat(fd_, &st) != 0) throw Refused{"cannot stat the file"};
    size_ = static_cast<std::uint64_t>(st.st_size);
    superblock();
  }
  ~Screen() {
    if (fd_ >= 0) ::close(fd_);
  }
  Screen(const Screen&) = delete;
  Screen& operator=(const Screen&) = delete;

  std::uint64_t root() const { return root_; }

  /// Checks the object header at `addr` (once per address) and every message in it.
  void header(std::uint64_t addr) {
    if (headers_ok_.count(addr) != 0) return;
    Object obj;
    parse_header(addr, obj);
    finish_dataset(obj);
    headers_ok_.insert(addr);
  }

 private:
  static constexpr std::uint64_t kUndef = ~std::uint64_t{0};
  /// Largest metadata block read (an object header chunk, a heap collection).
  static constexpr std::uint64_t kMaxBlock = std::uint64_t{64} << 20;

  /// A bounds-checked little-endian cursor over a block.
  class Cursor {
   public:
    Cursor(const std::uint8_t* data, std::size_t size, const char* what)
        : p_(data), n_(size), what_(what) {}
    std::size_t pos() const { return pos_; }
    std::size_t left() const { return n_ - pos_; }
    const std::uint8_t* here() const { return p_ + pos_; }
    void need(std::size_t k) const {
      if (k > left()) throw Refused{std::string(what_) + " is truncated"};
    }
    std::uint64_t u(std::size_t bytes) {
      need(bytes);
      std::uint64_t v = 0;
      for (std::size_t b = 0; b < bytes; ++b) v |= std::uint64_t{p_[pos_ + b]} << (8 * b);
      pos_ += bytes;
      return v;
    }
    void skip(std::size_t k) {
      need(k);
      pos_ += k;
    }
    void seek(std::size_t k) {
      if (k > n_) throw Refused{std::string(what_) + " is truncated"};
      pos_ = k;
    }

   private:
    const std::uint8_t* p_;
    std::size_t n_;
    std::size_t pos_ = 0;
    const char* what_;
  };

  /// Decoded datatype: class, on-disk element size, encoded length.
  struct Type {
    int cls = -1;
    std::uint64_t size = 0;  ///< bytes per element in the file (16 for a vlen string)
    std::size_t encoded = 0;
  };
  /// What a dataset's header says, checked for consistency once it is all read.
  struct Object {
    bool has_type = false, has_space = false, has_layout = false;
    Type type;
    std::uint64_t elements = 0;
    int rank = 0;
    int layout = -1;  ///< 0 compact, 1 contiguous, 2 chunked
    std::uint64_t layout_size = 0, layout_addr = kUndef;
    int chunk_rank = 0;
    std::uint64_t chunk_last = 0;
    std::uint64_t fill_size = 0;  ///< of a defined fill value
  };

  static std::string num(std::uint64_t v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%llu", static_cast<unsigned long long>(v));
    return buf;
  }

  std::vector<std::uint8_t> read(std::uint64_t addr, std::uint64_t len, const char* what) const {
    if (addr == kUndef || addr >= limit_ || len > limit_ - addr) {
      throw Refused{std::string(what) + " at address " + num(addr) + " (" + num(len) +
                    " bytes) lies beyond the end of the file (" + num(limit_) + " bytes)"};
    }
    if (len > kMaxBlock)
      throw Refused{std::string(what) + " of " + num(len) + " bytes is too large"};
    std::vector<std::uint8_t> out(static_cast<std::size_t>(len));
    std::size_t got = 0;
    while (got < out.size()) {
      const ssize_t r =
          ::pread(fd_, out.data() + got, out.size() - got, static_cast<off_t>(base_ + addr + got));
      if (r <= 0) throw Refused{std::string("cannot read ") + what};
      got += static_cast<std::size_t>(r);
    }
    return out;
  }

  void check_addr(std::uint64_t addr, const char* what) const {
    if (addr != kUndef && addr >= limit_) {
      throw Refused{std::string(what) + " address " + num(addr) +
                    " lies beyond the end of the file"};
    }
  }

  void superblock() {
    static const std::uint8_t sig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
    std::uint64_t at = 0;
    for (;;) {
      if (at + 8 > size_) throw Refused{"no HDF5 superblock found"};
      std::uint8_t buf[8];
      if (::pread(fd_, buf, 8, static_cast<off_t>(at)) != 8) throw Refused{"cannot read the file"};
      if (std::memcmp(buf, sig, 8) == 0) break;
      at = at == 0 ? 512 : 2 * at;
    }
    base_ = at;
    limit_ = size_ - base_;
    const std::vector<std::uint8_t> sb = read(0, std::min<std::uint64_t>(limit_, 96), "superblock");
    Cursor c(sb.data(), sb.size(), "superblock");
    c.skip(8);
    const auto version = c.u(1);
    std::uint64_t base_field = 0, eof = 0, root = 0, extension = kUndef;
    if (version <= 1) {
      c.skip(4);
      const auto offsets = c.u(1), lengths = c.u(1);
      if (offsets != 8 || lengths != 8) {
        throw Refused{"superblock with " + num(offsets) + "-byte addresses and " + num(lengths) +
                      "-byte lengths (ppm reads 8-byte ones only)"};
      }
      c.skip(1);
      leaf_k_ = c.u(2);
      internal_k_ = c.u(2);
      if (leaf_k_ == 0 || internal_k_ == 0 || leaf_k_ > 1024 || internal_k_ > 1024) {
        throw Refused{"superblock group B-tree ranks " + num(leaf_k_) + " / " + num(internal_k_)};
      }
      c.skip(4 + (version == 1 ? 4 : 0));
      base_field = c.u(8);
      c.u(8);  // free-space info (unused since 1.6)
      eof = c.u(8);
      const auto driver = c.u(8);
      if (driver != kUndef) throw Refused{"superblock names a driver information block"};
      c.u(8);  // root link name offset
      root = c.u(8);
    } else if (version <= 3) {
      const auto offsets = c.u(1), lengths = c.u(1);
      if (offsets != 8 || lengths != 8) {
        throw Refused{"superblock with " + num(offsets) + "-byte addresses and " + num(lengths) +
                      "-byte lengths (ppm reads 8-byte ones only)"};
      }
      c.u(1);  // flags
      base_field = c.u(8);
      extension = c.u(8);
      eof = c.u(8);
      root = c.u(8);
    } else {
      throw Refused{"superblock version " + num(version) + " (HDF5 1.10 writes 0 to 3)"};
    }
    if (base_field != base_) {
      throw Refused{"superblock base address " + num(base_field) + " is not where it is (" +
                    num(base_) + ")"};
    }
    if (eof > limit_) {
      throw Refused{"truncated file: the superblock says " + num(eof) + " bytes, the file has " +
                    num(limit_)};
    }
    limit_ = eof;
    check_addr(root, "root group");
    if (root == kUndef) throw Refused{"no root group"};
    root_ = root;
    if (extension != kUndef) header(extension);
  }

  // ---------------------------------------------------------------- object headers

  void parse_header(std::uint64_t addr, Object& obj) {
    const std::vector<std::uint8_t> pre =
        read(addr, std::min<std::uint64_t>(limit_ - std::min(addr, limit_), 64), "object header");
    std::vector<std::pair<std::uint64_t, std::uint64_t>> chunks;  // continuation blocks
    int version = 0;
    bool corder = false;
    if (pre.size() >= 4 && std::memcmp(pre.data(), "OHDR", 4) == 0) {
      version = 2;
      Cursor c(pre.data(), pre.size(), "object header");
      c.skip(4);
      if (c.u(1) != 2) throw Refused{"object header version is not 2 after OHDR"};
      const auto flags = c.u(1);
      if ((flags & 0xC0) != 0) throw Refused{"object header with reserved flags set"};
      corder = (flags & 0x04) != 0;
      if ((flags & 0x20) != 0) c.skip(16);
      if ((flags & 0x10) != 0) c.skip(4);
      const std::size_t width = std::size_t{1} << (flags & 3);
      const std::uint64_t size0 = c.u(width);
      const std::uint64_t start = addr + c.pos();
      if (size0 > kMaxBlock) throw Refused{"object header chunk too large"};
      const auto chunk = read(start, size0 + 4, "object header");
      messages(chunk.data(), static_cast<std::size_t>(size0), 2, corder, obj, chunks);
    } else {
      if (pre.empty() || pre[0] != 1) {
        throw Refused{"no object header at address " + num(addr) + " (version " +
                      (pre.empty() ? std::string("?") : num(pre[0])) + ")"};
      }
      version = 1;
      Cursor c(pre.data(), pre.size(), "object header");
      c.skip(2);
      c.u(2);  // number of messages
      c.u(4);  // reference count
      const std::uint64_t size0 = c.u(4);
      const auto chunk = read(addr + 16, size0, "object header");
      messages(chunk.data(), chunk.size(), 1, false, obj, chunks);
    }
    std::set<std::uint64_t> seen{addr};
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      const auto [caddr, clen] = chunks[k];
      if (!seen.insert(caddr).second || chunks.size() > 1024) {
        throw Refused{"object header continuation chunks form a loop"};
      }
      const auto block = read(caddr, clen, "object header continuation");
      if (version == 1) {
        messages(block.data(), block.size(), 1, false, obj, chunks);
      } else {
        if (block.size() < 8 || std::memcmp(block.data(), "OCHK", 4) != 0) {
          throw Refused{"object header continuation without its OCHK signature"};
        }
        messages(block.data() + 4, block.size() - 8, 2, corder, obj, chunks);
      }
    }
  }

  void messages(const std::uint8_t* data, std::size_t size, int version, bool corder, Object& obj,
                std::vector<std::pair<std::uint64_t, std::uint64_t>>& chunks) {
    Cursor c(data, size, "object header chunk");
    const std::size_t head = version == 1 ? 8 : (corder ? 6 : 4);
    while (c.left() >= head) {
      std::uint64_t type = 0, len = 0, flags = 0;
      if (version == 1) {
        type = c.u(2);
        len = c.u(2);
        flags = c.u(1);
        c.skip(3);
        if (len % 8 != 0) throw Refused{"object header message not aligned to 8 bytes"};
      } else {
        type = c.u(1);
        len = c.u(2);
        flags = c.u(1);
        if (corder) c.skip(2);
      }
      c.need(static_cast<std::size_t>(len));
      message(type, flags, c.here(), static_cast<std::size_t>(len), obj, chunks);
      c.skip(static_cast<std::size_t>(len));
    }
    if (version == 1 && c.left() != 0) throw Refused{"object header chunk ends inside a message"};
  }

  void message(std::uint64_t type, std::uint64_t flags, const std::uint8_t* d, std::size_t n,
               Object& obj, std::vector<std::pair<std::uint64_t, std::uint64_t>>& chunks) {
    if ((flags & 0x02) != 0) throw Refused{"shared object header message (type " + num(type) + ")"};
    Cursor c(d, n, "object header message");
    switch (type) {
      case 0x00:  // NIL
      case 0x0E:  // old modification time
      case 0x12:  // modification time
      case 0x13:  // B-tree 'K' values
      case 0x16:  // reference count
      case 0x17:  // file space info (superblock extension)
        return;
      case 0x01: {
        const auto [elements, rank, len] = dataspace(c);
        obj.has_space = true;
        obj.elements = elements;
        obj.rank = rank;
        return;
      }
      case 0x02: {  // link info
        if (c.u(1) != 0) throw Refused{"link info message version"};
        const auto f = c.u(1);
        if ((f & ~std::uint64_t{3}) != 0) throw Refused{"link info message flags"};
        if ((f & 1) != 0) c.skip(8);
        if (c.u(8) != kUndef)
          throw Refused{"dense link storage (fractal heap) is not used by ppm files"};
        check_addr(c.u(8), "link name index");
        if ((f & 2) != 0) check_addr(c.u(8), "link creation order index");
        return;
      }
      case 0x03: {
        obj.type = datatype(c, 0);
        obj.has_type = true;
        if (obj.type.cls != 0 && obj.type.cls != 1 && obj.type.cls != 3) {
          throw Refused{"dataset of a variable-length type (ppm datasets are numbers)"};
        }
        return;
      }
      case 0x04: {  // old fill value
        const auto size = c.u(4);
        c.need(static_cast<std::size_t>(size));
        obj.fill_size = size;
        return;
      }
      case 0x05: {  // fill value
        const auto v = c.u(1);
        if (v == 1 || v == 2) {
          c.skip(2);
          const auto defined = c.u(1);
          if (v == 1 || defined != 0) {
            const auto size = c.u(4);
            c.need(static_cast<std::size_t>(size));
            obj.fill_size = size;
          }
        } else if (v == 3) {
          const auto f = c.u(1);
          if ((f & 0x20) != 0) {
            const auto size = c.u(4);
            c.need(static_cast<std::size_t>(size));
            obj.fill_size = size;
          }
        } else {
          throw Refused{"fill value message version " + num(v)};
        }
        return;
      }
      case 0x06: {  // link (compact groups)
        if (c.u(1) != 1) throw Refused{"link message version"};
        const auto f = c.u(1);
        if ((f & ~std::uint64_t{0x1F}) != 0) throw Refused{"link message flags"};
        const auto kind = (f & 0x08) != 0 ? c.u(1) : 0;
        if ((f & 0x04) != 0) c.skip(8);
        if ((f & 0x10) != 0 && c.u(1) > 1) throw Refused{"link name character set"};
        const auto len = c.u(std::size_t{1} << (f & 3));
        if (len == 0) throw Refused{"link with an empty name"};
        c.skip(static_cast<std::size_t>(len));
        if (kind != 0) throw Refused{"soft or external link (ppm files use only hard links)"};
        check_addr(c.u(8), "link target");
        return;
      }
      case 0x08:
        layout(c, obj);
        return;
      case 0x0A: {  // group info
        if (c.u(1) != 0) throw Refused{"group info message version"};
        const auto f = c.u(1);
        if ((f & 1) != 0) c.skip(4);
        if ((f & 2) != 0) c.skip(4);
        return;
      }
      case 0x0B:
        pipeline(c);
        return;
      case 0x0C:
        attribute(c);
        return;
      case 0x0D:  // comment: a NUL-terminated string libhdf5 strdup's
        if (std::memchr(d, 0, n) == nullptr) throw Refused{"object comment without its NUL"};
        return;
      case 0x10: {  // continuation
        const auto addr = c.u(8), len = c.u(8);
        if (len == 0 || len > kMaxBlock)
          throw Refused{"object header continuation of " + num(len) + " bytes"};
        if (addr == kUndef || addr >= limit_ || len > limit_ - addr) {
          throw Refused{"object header continuation beyond the end of the file"};
        }
        chunks.emplace_back(addr, len);
        return;
      }
      case 0x11: {  // symbol table
        const auto btree = c.u(8), heap = c.u(8);
        if (btree == kUndef || heap == kUndef)
          throw Refused{"symbol table without its B-tree or heap"};
        symbol_table(btree, heap);
        return;
      }
      case 0x15: {  // attribute info
        if (c.u(1) != 0) throw Refused{"attribute info message version"};
        const auto f = c.u(1);
        if ((f & ~std::uint64_t{3}) != 0) throw Refused{"attribute info message flags"};
        if ((f & 1) != 0) c.skip(2);
        if (c.u(8) != kUndef) {
          throw Refused{"dense attribute storage (fractal heap) is not used by ppm files"};
        }
        c.u(8);
        if ((f & 2) != 0) c.u(8);
        return;
      }
      case 0x07:
        throw Refused{"dataset stored in external files"};
      default:
        throw Refused{"object header message of type " + num(type) + " is not used by ppm files"};
    }
  }

  /// An old-style group (symbol table message): its local heap of link names must end in a
  /// NUL, since libhdf5 strdup's and strcmp's names at offsets into it without a bound;
  /// its version-1 B-tree nodes and symbol nodes must hold no more entries than their
  /// rank allows, with name offsets inside the heap and addresses inside the file.
  void symbol_table(std::uint64_t btree, std::uint64_t heap) {
    if (!tables_ok_.insert(btree).second) return;
    const auto h = read(heap, 32, "group name heap");
    if (std::memcmp(h.data(), "HEAP", 4) != 0 || h[4] != 0) {
      throw Refused{"no group name heap (HEAP, version 0) at " + num(heap)};
    }
    Cursor c(h.data(), h.size(), "group name heap");
    c.skip(8);
    const auto size = c.u(8);
    c.u(8);  // free list
    const auto data = read(c.u(8), size, "group name heap data");
    if (data.empty() || data.back() != 0) {
      throw Refused{"group name heap at " + num(heap) + " does not end in a NUL"};
    }
    std::size_t nodes = 0;
    btree_node(btree, size, -1, nodes);
  }

  void btree_node(std::uint64_t addr, std::uint64_t heap_size, int level, std::size_t& nodes) {
    if (++nodes > 100000) throw Refused{"group B-tree of more than 100000 nodes"};
    const std::uint64_t two_k = 2 * internal_k_;
    const auto node = read(addr, 24 + (2 * two_k + 1) * 8, "group B-tree node");
    Cursor c(node.data(), node.size(), "group B-tree node");
    if (std::memcmp(node.data(), "TREE", 4) != 0)
      throw Refused{"no group B-tree node at " + num(addr)};
    c.skip(4);
    if (c.u(1) != 0) throw Refused{"group B-tree node of another type at " + num(addr)};
    const auto this_level = static_cast<int>(c.u(1));
    const auto entries = c.u(2);
    if ((level >= 0 && this_level != level) || this_level > 32) {
      throw Refused{"group B-tree node at " + num(addr) + " on the wrong level"};
    }
    if (entries > two_k) {
      throw Refused{"group B-tree node at " + num(addr) + " with " + num(entries) + " entries"};
    }
    check_addr(c.u(8), "group B-tree sibling");
    check_addr(c.u(8), "group B-tree sibling");
    for (std::uint64_t k = 0; k <= entries; ++k) {
      if (c.u(8) >= heap_size) throw Refused{"group B-tree key outside the name heap"};
      if (k == entries) break;
      const auto child = c.u(8);
      if (child == kUndef || child >= limit_) throw Refused{"group B-tree child beyond the file"};
      if (this_level > 0) {
        btree_node(child, heap_size, this_level - 1, nodes);
      } else {
        symbol_node(child, heap_size);
      }
    }
  }

  void symbol_node(std::uint64_t addr, std::uint64_t heap_size) const {
    const std::uint64_t two_k = 2 * leaf_k_;
    const auto node = read(addr, 8 + two_k * 40, "group symbol node");
    Cursor c(node.data(), node.size(), "group symbol node");
    if (std::memcmp(node.data(), "SNOD", 4) != 0 || node[4] != 1) {
      throw Refused{"no group symbol node (SNOD, version 1) at " + num(addr)};
    }
    c.skip(6);
    const auto symbols = c.u(2);
    if (symbols > two_k) {
      throw Refused{"group symbol node at " + num(addr) + " with " + num(symbols) + " entries"};
    }
    for (std::uint64_t k = 0; k < symbols; ++k) {
      if (c.u(8) >= heap_size) throw Refused{"group member name outside the name heap"};
      const auto header = c.u(8);
      if (header == kUndef || header >= limit_) throw Refused{"group member beyond the file"};
      const auto cache = c.u(4);
      c.skip(4);
      if (cache > 2) throw Refused{"group member cache type " + num(cache)};
      const auto a = c.u(8), b = c.u(8);
      if (cache == 1) {
        check_addr(a, "group member B-tree");
        check_addr(b, "group member name heap");
      }
    }
  }

  /// Elements, rank (-1 null) and encoded length of a dataspace message.
  std::tuple<std::uint64_t, int, std::size_t> dataspace(Cursor& c) const {
    const std::size_t start = c.pos();
    const auto version = c.u(1);
    const auto rank = c.u(1);
    const auto flags = c.u(1);
    if (rank > 32) throw Refused{"dataspace of rank " + num(rank)};
    if ((flags & ~std::uint64_t{1}) != 0) throw Refused{"dataspace flags"};
    int kind = 1;  // 0 scalar, 1 simple, 2 null
    if (version == 1) {
      c.skip(5);
      kind = rank == 0 ? 0 : 1;
    } else if (version == 2) {
      kind = static_cast<int>(c.u(1));
      if (kind > 2 || ((kind != 1) != (rank == 0))) throw Refused{"dataspace type"};
    } else {
      throw Refused{"dataspace version " + num(version)};
    }
    std::uint64_t elements = kind == 2 ? 0 : 1;
    std::vector<std::uint64_t> dims(rank);
    for (auto& d : dims) {
      d = c.u(8);
      if (d != 0 && elements > (std::uint64_t{1} << 60) / d) throw Refused{"dataspace too large"};
      elements *= d;
    }
    if ((flags & 1) != 0) {
      for (const auto d : dims) {
        const auto m = c.u(8);
        if (m != kUndef && m < d) throw Refused{"dataspace maximum below its size"};
      }
    }
    return {elements, kind == 2 ? -1 : static_cast<int>(rank), c.pos() - start};
  }

  /// A datatype message (also nested: the base of a vlen string), of the kinds above.
  Type datatype(Cursor& c, int depth) const {
    const std::size_t start = c.pos();
    const auto b0 = c.u(1);
    const int cls = static_cast<int>(b0 & 0x0F);
    const auto version = b0 >> 4;
    const auto bits = c.u(3);
    const auto size = c.u(4);
    if (version < 1 || version > 4) throw Refused{"datatype version " + num(version)};
    Type t;
    t.cls = cls;
    t.size = size;
    switch (cls) {
      case 0: {  // integer
        const auto offset = c.u(2), precision = c.u(2);
        if ((size != 1 && size != 2 && size != 4 && size != 8) || offset != 0 ||
            precision != 8 * size || (bits & ~std::uint64_t{0x0F}) != 0 || (bits & 0x06) != 0) {
          throw Refused{"integer datatype that is not a standard 1, 2, 4 or 8-byte integer"};
        }
        break;
      }
      case 1: {  // float: only IEEE 754 binary32 / binary64, either byte order
        const auto offset = c.u(2), precision = c.u(2);
        const auto epos = c.u(1), esize = c.u(1), mpos = c.u(1), msize = c.u(1);
        const auto bias = c.u(4);
        const bool f64 = size == 8 && precision == 64 && epos == 52 && esize == 11 && mpos == 0 &&
                         msize == 52 && bias == 1023 && (bits >> 8) == 63;
        const bool f32 = size == 4 && precision == 32 && epos == 23 && esize == 8 && mpos == 0 &&
                         msize == 23 && bias == 127 && (bits >> 8) == 31;
        if (!(f64 || f32) || offset != 0 || (bits & 0xFE) != 0x20) {
          throw Refused{"floating-point datatype that is not IEEE binary32 or binary64"};
        }
        break;
      }
      case 3:  // fixed-length string
        if (size == 0 || size > (std::uint64_t{1} << 24) || (bits & 0x0F) > 2 ||
            ((bits >> 4) & 0x0F) > 1 || (bits >> 8) != 0) {
          throw Refused{"string datatype"};
        }
        break;
      case 9: {  // variable-length: strings only
        if (depth > 0 || (bits & 0x0F) != 1 || ((bits >> 4) & 0x0F) > 2 ||
            ((bits >> 8) & 0x0F) > 1 || (bits >> 12) != 0) {
          throw Refused{"variable-length datatype that is not a string"};
        }
        const Type base = datatype(c, depth + 1);
        if (base.cls != 0 || base.size != 1) throw Refused{"variable-length string of non-bytes"};
        t.size = 16;  // length (4), heap collection address (8), object index (4)
        break;
      }
      default:
        throw Refused{"datatype class " + num(cls) +
                      " (ppm files hold only integers, IEEE floats and strings)"};
    }
    t.encoded = c.pos() - start;
    return t;
  }

  void layout(Cursor& c, Object& obj) const {
    const auto version = c.u(1);
    if (version != 3 && version != 4) throw Refused{"data layout version " + num(version)};
    const auto cls = c.u(1);
    obj.has_layout = true;
    obj.layout = static_cast<int>(cls);
    switch (cls) {
      case 0: {  // compact
        obj.layout_size = c.u(2);
        c.need(static_cast<std::size_t>(obj.layout_size));
        return;
      }
      case 1:  // contiguous
        obj.layout_addr = c.u(8);
        obj.layout_size = c.u(8);
        return;
      case 2: {
        if (version != 3) throw Refused{"chunk index of layout version 4 is not used by ppm files"};
        const auto ndims = c.u(1);
        if (ndims < 2 || ndims > 33) throw Refused{"chunked layout of rank " + num(ndims)};
        obj.layout_addr = c.u(8);
        check_addr(obj.layout_addr, "chunk B-tree");
        obj.chunk_rank = static_cast<int>(ndims) - 1;
        std::uint64_t bytes = 1;
        for (std::uint64_t k = 0; k < ndims; ++k) {
          const auto d = c.u(4);
          if (d == 0) throw Refused{"chunk dimension 0"};
          bytes *= d;
          if (bytes > (std::uint64_t{1} << 32)) throw Refused{"chunks of more than 4 GiB"};
          obj.chunk_last = d;
        }
        return;
      }
      default:
        throw Refused{"data layout class " + num(cls) + " (virtual datasets are not used by ppm)"};
    }
  }

  void pipeline(Cursor& c) const {
    const auto version = c.u(1);
    const auto nfilters = c.u(1);
    if (version != 1 && version != 2) throw Refused{"filter pipeline version " + num(version)};
    if (nfilters > 32) throw Refused{"filter pipeline of " + num(nfilters) + " filters"};
    if (version == 1) c.skip(6);
    for (std::uint64_t k = 0; k < nfilters; ++k) {
      const auto id = c.u(2);
      const std::uint64_t name_len = (version == 1 || id >= 256) ? c.u(2) : 0;
      c.u(2);  // flags
      const auto nvalues = c.u(2);
      if (id < 1 || id > 3) {
        throw Refused{"filter " + num(id) + " (ppm files use deflate, shuffle and fletcher32)"};
      }
      if (name_len > 0) {
        c.need(static_cast<std::size_t>(name_len));
        if (std::memchr(c.here(), 0, static_cast<std::size_t>(name_len)) == nullptr) {
          throw Refused{"filter name without its NUL"};
        }
        c.skip(static_cast<std::size_t>(version == 1 ? (name_len + 7) / 8 * 8 : name_len));
      }
      c.skip(static_cast<std::size_t>(4 * nvalues));
      if (version == 1 && nvalues % 2 == 1) c.skip(4);
    }
  }

  void attribute(Cursor& c) {
    const auto version = c.u(1);
    if (version < 1 || version > 3) throw Refused{"attribute message version " + num(version)};
    const auto flags = c.u(1);
    if (version > 1 && flags != 0) throw Refused{"attribute with a shared datatype or dataspace"};
    const auto name_len = c.u(2), type_len = c.u(2), space_len = c.u(2);
    if (version == 3 && c.u(1) > 1) throw Refused{"attribute name character set"};
    const auto pad = [&](std::uint64_t len) { return version == 1 ? (len + 7) / 8 * 8 : len; };
    // The name: libhdf5 strdup's it, so its NUL must be inside the message.
    if (name_len < 2) throw Refused{"attribute with an empty name"};
    c.need(static_cast<std::size_t>(pad(name_len)));
    const char* name = reinterpret_cast<const char*>(c.here());
    if (name[name_len - 1] != '\0' || std::memchr(name, 0, name_len - 1) != nullptr) {
      throw Refused{"attribute name not NUL-terminated at its length"};
    }
    const std::string aname(name, name_len - 1);
    c.skip(static_cast<std::size_t>(pad(name_len)));
    try {
      c.need(static_cast<std::size_t>(pad(type_len)));
      Cursor tc(c.here(), static_cast<std::size_t>(type_len), "attribute datatype");
      const Type t = datatype(tc, 0);
      c.skip(static_cast<std::size_t>(pad(type_len)));
      c.need(static_cast<std::size_t>(pad(space_len)));
      Cursor sc(c.here(), static_cast<std::size_t>(space_len), "attribute dataspace");
      const auto [elements, rank, slen] = dataspace(sc);
      c.skip(static_cast<std::size_t>(pad(space_len)));
      // The data: nelem x size bytes that libhdf5 allocates and copies from the message.
      if (elements > c.left() / std::max<std::uint64_t>(t.size, 1)) {
        throw Refused{"data of " + num(elements) + " x " + num(t.size) + " bytes in a message of " +
                      num(c.left())};
      }
      if (t.cls != 9) return;
      for (std::uint64_t k = 0; k < elements; ++k) {
        const auto len = c.u(4), addr = c.u(8), index = c.u(4);
        if (addr != 0) heap_object(addr, index, len);
      }
    } catch (const Refused& r) {
      throw Refused{"attribute '" + aname + "': " + r.what};
    }
  }

  /// A variable-length string element: object `index` of the global heap collection at
  /// `addr` must exist and hold exactly `len` bytes (libhdf5 copies the object's size into
  /// a buffer of the element's length).
  void heap_object(std::uint64_t addr, std::uint64_t index, std::uint64_t len) {
    auto it = heaps_.find(addr);
    if (it == heaps_.end()) it = heaps_.emplace(addr, collection(addr)).first;
    const auto obj = it->second.find(index);
    if (index == 0 || obj == it->second.end()) {
      throw Refused{"string refers to object " + num(index) + " missing from global heap " +
                    num(addr)};
    }
    if (obj->second != len) {
      throw Refused{"string of " + num(len) + " bytes refers to a heap object of " +
                    num(obj->second)};
    }
  }

  /// Parses a global heap collection ("GCOL") as libhdf5 1.10.8's H5HG__cache_heap_deserialize
  /// does, and requires its objects to tile it exactly: index -> object size.
  std::map<std::uint64_t, std::uint64_t> collection(std::uint64_t addr) const {
    const auto head = read(addr, 16, "global heap");
    Cursor h(head.data(), head.size(), "global heap");
    if (std::memcmp(head.data(), "GCOL", 4) != 0) throw Refused{"no global heap at " + num(addr)};
    h.skip(4);
    if (h.u(1) != 1) throw Refused{"global heap " + num(addr) + ": version is not 1"};
    h.skip(3);
    const auto size = h.u(8);
    if (size < 16) throw Refused{"global heap " + num(addr) + " of " + num(size) + " bytes"};
    const auto heap = read(addr, size, "global heap");
    std::map<std::uint64_t, std::uint64_t> objects;
    Cursor c(heap.data(), heap.size(), "global heap");
    c.skip(16);
    while (c.left() > 0) {
      if (c.left() < 16) break;  // too small for an object header: free space
      const auto index = c.u(2);
      c.skip(6);  // reference count, reserved
      const auto osize = c.u(8);
      if (index == 0) {  // free space: its size counts its own header
        if (osize < 16 || osize - 16 > c.left()) {
          throw Refused{"global heap " + num(addr) + ": free space of " + num(osize) +
                        " bytes does not tile the collection"};
        }
        c.skip(static_cast<std::size_t>(osize - 16));
        continue;
      }
      const std::uint64_t padded = (osize + 7) / 8 * 8;
      if (osize > c.left() || padded > c.left()) {
        throw Refused{"global heap " + num(addr) + ": object " + num(index) + " of " + num(osize) +
                      " bytes overruns the collection"};
      }
      if (!objects.emplace(index, osize).second) {
        throw Refused{"global heap " + num(addr) + ": object " + num(index) + " twice"};
      }
      c.skip(static_cast<std::size_t>(padded));
    }
    return objects;
  }

  void finish_dataset(const Object& o) const {
    if (!o.has_layout && !o.has_type && !o.has_space) return;
    if (!(o.has_layout && o.has_type && o.has_space)) {
      throw Refused{"dataset header without its datatype, dataspace or layout"};
    }
    const std::uint64_t bytes = o.elements * o.type.size;  // < 2^60 x 2^24 checked below
    if (o.elements > (std::uint64_t{1} << 60) / std::max<std::uint64_t>(o.type.size, 1)) {
      throw Refused{"dataset too large"};
    }
    if (o.fill_size != 0 && o.fill_size != o.type.size) {
      throw Refused{"fill value of " + num(o.fill_size) + " bytes for elements of " +
                    num(o.type.size)};
    }
    if (o.layout == 0 && o.layout_size != bytes) {
      throw Refused{"compact dataset of " + num(o.layout_size) + " bytes for " + num(bytes)};
    }
    if (o.layout == 1 && o.layout_addr != kUndef) {
      if (o.layout_size != bytes) {
        throw Refused{"contiguous dataset of " + num(o.layout_size) + " bytes for " + num(bytes)};
      }
      if (o.layout_addr >= limit_ || bytes > limit_ - o.layout_addr) {
        throw Refused{"dataset data beyond the end of the file"};
      }
    }
    if (o.layout == 2 && (o.chunk_rank != o.rank || o.chunk_last != o.type.size)) {
      throw Refused{"chunked layout does not match the dataspace and datatype"};
    }
  }

  int fd_ = -1;
  std::uint64_t size_ = 0;   ///< bytes in the file
  std::uint64_t base_ = 0;   ///< where the superblock is (user block before it)
  std::uint64_t limit_ = 0;  ///< end of the file, relative to base_ (the superblock's EOF)
  std::uint64_t root_ = kUndef;
  std::uint64_t leaf_k_ = 4, internal_k_ = 16;  ///< group B-tree ranks (superblock v0/1)
  std::set<std::uint64_t> headers_ok_;
  std::set<std::uint64_t> tables_ok_;
  std::map<std::uint64_t, std::map<std::uint64_t, std::uint64_t>> heaps_;
};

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
  if (mode == Mode::read) {
    // The superblock and the root group's header, before libhdf5 decodes them.
    try {
      screen_ = std::make_unique<Screen>(path_);
      screen_->header(screen_->root());
    } catch (const Screen::Refused& r) {
      fail("/", "cannot open HDF5 file (damaged or truncated?): " + r.what);
    }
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
    : path_(std::move(other.path_)),
      id_(std::exchange(other.id_, -1)),
      screen_(std::move(other.screen_)) {}

File& File::operator=(File&& other) noexcept {
  if (this != &other) {
    if (id_ >= 0) H5Fclose(id_);
    path_ = std::move(other.path_);
    id_ = std::exchange(other.id_, -1);
    screen_ = std::move(other.screen_);
  }
  return *this;
}

void File::screen_object(const std::string& path) const {
  if (!screen_) return;
  if (path.empty() || path == "/") return;  // screened when the file was opened
    // The link's target address, without libhdf5 opening the object it names.
#if H5_VERSION_GE(1, 12, 0)
  H5L_info1_t link;
  const herr_t got = H5Lget_info1(id_, path.c_str(), &link, H5P_DEFAULT);
#else
  H5L_info_t link;
  const herr_t got = H5Lget_info(id_, path.c_str(), &link, H5P_DEFAULT);
#endif
  if (got < 0) fail(path, with_detail("cannot read the link"));
  if (link.type != H5L_TYPE_HARD) {
    fail(path, "is a soft or external link (ppm files use only hard links)");
  }
  try {
    screen_->header(link.u.address);
  } catch (const Screen::Refused& r) {
    fail(path, "damaged or unsupported HDF5 object: " + r.what);
  }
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
    // Every object on the way is screened before libhdf5 opens it (a damaged one
    // throws); the last one too, since the caller is about to open it.
    screen_object(prefix);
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
  screen_object(path);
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
