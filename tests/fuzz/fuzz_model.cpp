// libFuzzer target: the HDF5 readers on arbitrary bytes. The bytes are written to a
// scratch file and read both as model.h5 (io::read_model) and as results.h5
// (io::ResultsReader: model, steps, every step's fields, history, checkpoint).
// Contract checked: only ppm::InputError naming the file, never a crash, a leak, UB or
// another exception. Most random bytes stop at HDF5's superblock check; the
// structure-aware target fuzz_model_edit mutates valid files instead.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = ppm::fuzz::scratch_path("model.h5");
  ppm::fuzz::write_bytes(path, data, size);
  ppm::fuzz::read_as_model_and_results(path);
  return 0;
}
