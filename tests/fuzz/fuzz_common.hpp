// Shared helpers of the libFuzzer targets (tests/fuzz/README.md): a scratch file per
// process for the readers that take a path, and the contract every target checks —
// bad input may only ever surface as the documented exception; anything else aborts,
// which libFuzzer reports as a crash with the input saved.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace ppm::fuzz {

/// A path in $TMPDIR (default /tmp) unique to this process and `name`; the same path for
/// every input, so a long run does not fill the disk.
inline std::string scratch_path(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  return (std::filesystem::path(dir && *dir ? dir : "/tmp") /
          ("ppm-fuzz-" + std::to_string(::getpid()) + "-" + name))
      .string();
}

/// Writes `size` bytes to `path`, replacing it; aborts when the write fails (that is the
/// harness failing, not the code under test).
inline void write_bytes(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
}

inline std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz harness: cannot read %s\n", path.c_str());
    std::abort();
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Aborts with a message: a violated contract (libFuzzer saves the input as a crash).
[[noreturn]] inline void violated(const std::string& what) {
  std::fprintf(stderr, "fuzz contract violated: %s\n", what.c_str());
  std::abort();
}

/// An InputError must carry at least one diagnostic, each naming `file` and saying what
/// is wrong (design §3: "a message that names the file and the problem").
inline void check_input_error(const InputError& e, const std::string& file) {
  if (e.diagnostics().empty()) violated("InputError without diagnostics: " + std::string(e.what()));
  for (const auto& d : e.diagnostics()) {
    if (d.file != file)
      violated("diagnostic names '" + d.file + "', not " + file + ": " + d.format());
    if (d.message.empty()) violated("diagnostic without a message: " + d.format());
  }
}

/// Runs `body`; an InputError is checked and swallowed, any other exception aborts with
/// its message.
template <class Body>
void expect_only_input_errors(const std::string& file, Body&& body) {
  try {
    body();
  } catch (const InputError& e) {
    check_input_error(e, file);
  } catch (const std::exception& e) {
    violated(std::string("unexpected exception (not ppm::InputError): ") + e.what());
  } catch (...) {
    violated("unexpected non-std exception");
  }
}

}  // namespace ppm::fuzz
