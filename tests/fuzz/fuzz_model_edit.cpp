// Structure-aware libFuzzer target for the HDF5 readers: the input is an edit program
// applied to a valid file, so the mutated file gets past HDF5's superblock and object
// header checks and reaches ppm's own dataset, shape, type and index checks.
//
// Input: byte 0 picks the base file (even: tests/files/model_v1.h5, odd: a results.h5
// written at start-up from that model with two steps, a checkpoint and a history);
// then records of 6 bytes {op, offset (uint32 LE, modulo the current size), value}:
//   op % 4 == 0: set the byte at offset to value
//   op % 4 == 1: xor the byte at offset with (value | 1)
//   op % 4 == 2: truncate the file to offset bytes
//   op % 4 == 3: write 8 bytes (little-endian) of a boundary value (kWords[value % n])
// At most 64 records; trailing bytes are ignored. Contract: as fuzz_model. Every byte
// of the file is fair game, the global heap collections ("GCOL", where HDF5 keeps the
// variable-length strings) included: libhdf5 1.10.8 hangs or overflows buffers on some
// damaged structures, and the readers' screen (io/hdf5_file.cpp, class Screen) must
// refuse those before libhdf5 decodes them (tests/fuzz/README.md).
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "fuzz_readers.hpp"
#include "io/hdf5_file.hpp"

#ifndef PPM_FUZZ_DATA_DIR
#error "PPM_FUZZ_DATA_DIR (tests/files) must be defined"
#endif

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes g_model, g_results;

/// Boundary values for lengths, dimensions, offsets and reals.
const std::uint64_t kWords[] = {
    0,
    1,
    2,
    3,
    0xFF,
    0x7FFFFFFFull,
    0x80000000ull,
    0xFFFFFFFFull,
    0x100000000ull,
    0x7FFFFFFFFFFFFFFFull,
    0xFFFFFFFFFFFFFFFFull,
    std::bit_cast<std::uint64_t>(1e308),
    std::bit_cast<std::uint64_t>(-1.0),
    std::bit_cast<std::uint64_t>(std::numeric_limits<double>::quiet_NaN()),
    std::bit_cast<std::uint64_t>(std::numeric_limits<double>::infinity()),
    std::bit_cast<std::uint64_t>(5e-324),
};

/// A results file of the golden model: steps 0 and 2 (displacement, damage, broken),
/// a checkpoint, a two-row history with a reaction per set.
Bytes make_results(const ppm::io::Model& model) {
  const std::string path = ppm::fuzz::scratch_path("base-results.h5");
  const auto n = static_cast<std::size_t>(model.points.size());
  const auto dim = static_cast<std::size_t>(model.points.dim);
  const auto nnz = static_cast<std::size_t>(model.family.num_bonds());
  ppm::io::History h;
  h.dim = model.points.dim;
  h.scalar_names = {"time", "broken_bonds"};
  h.scalars["time"] = {1.0, 2.0};
  h.scalars["broken_bonds"] = {0.0, 3.0};
  for (const auto& [name, idx] : model.sets) h.reactions[name].assign(2 * dim, 1.5);
  ppm::io::CheckpointData cp;
  cp.reals["u"].assign(n * dim, 0.25);
  cp.flags["broken"].assign(nnz, 0);
  cp.scalars["time"] = 2.0;
  cp.note = "periodic";
  {
    ppm::io::ResultsWriter w(path, model, "ppm: 1\n");
    for (ppm::Index k : {0, 2}) {
      ppm::io::StepData s;
      s.step = k;
      s.time = static_cast<double>(k);
      s.fields["displacement"] = {std::vector<double>(n * dim, 1e-6 * static_cast<double>(k)),
                                  static_cast<int>(dim)};
      s.fields["damage"] = {std::vector<double>(n, 0.1), 1};
      s.broken.assign(nnz, 0);
      if (nnz > 0) s.broken[0] = 1;
      w.write_step(s);
    }
    w.checkpoint(h, cp);
    w.close(h);
  }
  return ppm::fuzz::read_bytes(path);
}

Bytes apply(const Bytes& base, const std::uint8_t* data, std::size_t size) {
  Bytes f = base;
  int records = 0;
  for (std::size_t k = 1; k + 6 <= size && records < 64; k += 6, ++records) {
    if (f.empty()) break;
    const std::uint8_t op = data[k] % 4;
    std::uint32_t off32 = 0;
    std::memcpy(&off32, data + k + 1, 4);  // little-endian host (x86-64)
    const std::size_t off = off32 % f.size();
    const std::uint8_t value = data[k + 5];
    switch (op) {
      case 0:
        f[off] = value;
        break;
      case 1:
        f[off] ^= static_cast<std::uint8_t>(value | 1);
        break;
      case 2:
        f.resize(off);
        break;
      default: {
        const std::uint64_t w = kWords[value % (sizeof kWords / sizeof kWords[0])];
        for (std::size_t b = 0; b < 8 && off + b < f.size(); ++b)
          f[off + b] = static_cast<std::uint8_t>(w >> (8 * b));
      }
    }
  }
  return f;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const std::string golden = std::string(PPM_FUZZ_DATA_DIR) + "/model_v1.h5";
  g_model = ppm::fuzz::read_bytes(golden);
  try {
    g_results = make_results(ppm::io::read_model(golden));
  } catch (const std::exception& e) {
    ppm::fuzz::violated(std::string("cannot build the base results file: ") + e.what());
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = ppm::fuzz::scratch_path("edited.h5");
  const bool results = size > 0 && (data[0] & 1);
  const Bytes f = apply(results ? g_results : g_model, data, size);
  ppm::fuzz::write_bytes(path, f.data(), f.size());
  ppm::fuzz::read_as_model_and_results(path);
  return 0;
}
