// What the HDF5 fuzz targets do with a file: read it as model.h5 and as results.h5,
// touching every reader entry point (tests/fuzz/README.md).
#pragma once

#include <string>

#include "fuzz_common.hpp"
#include "io/model_file.hpp"
#include "io/results_file.hpp"

namespace ppm::fuzz {

/// Reads `path` with io::read_model and with io::ResultsReader (model, every step, the
/// history, the checkpoint); only ppm::InputError naming `path` may come out.
inline void read_as_model_and_results(const std::string& path) {
  expect_only_input_errors(path, [&] { (void)io::read_model(path); });
  expect_only_input_errors(path, [&] {
    io::ResultsReader r(path);
    for (auto s : r.steps()) (void)r.read_step(s);
    (void)r.history();
    if (r.has_checkpoint()) (void)r.checkpoint();
  });
}

}  // namespace ppm::fuzz
