// The two always-on error channels of libppm (style.md): input problems and numerical
// failures, each a ppm::Error carrying where and why. Only main() catches; the library
// never calls exit() and prints nothing. Internal invariants use PPM_ASSERT (debug only).
#pragma once

#include <cassert>
#include <stdexcept>
#include <string>
#include <vector>

namespace ppm {

/// Exit codes of every tool (design §3).
enum class ExitCode : int { success = 0, numerical_failure = 1, bad_input = 2 };

/// One located problem in an input file. format() gives `file:line:col: key: message`;
/// line/column are 1-based, 0 when unknown (then omitted).
struct Diagnostic {
  std::string file;
  int line = 0;
  int column = 0;
  std::string key;  ///< dotted path of the offending key, e.g. "materials.soil.porosity"
  std::string message;
  std::string format() const;
};

/// Base of all libppm errors.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
  virtual ExitCode exit_code() const { return ExitCode::bad_input; }
};

/// Bad input (scene, model or results file, reference CSV): exit code 2. Holds every
/// problem found, so a user fixes them all in one pass.
class InputError : public Error {
 public:
  explicit InputError(std::vector<Diagnostic> diagnostics);
  InputError(std::string file, std::string message);  ///< single problem, no location
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }
  ExitCode exit_code() const override { return ExitCode::bad_input; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

/// Numerical failure that step cut-back could not cure (divergence, NaN, singular
/// system, degenerate shape tensors): exit code 1.
class NumericalError : public Error {
 public:
  explicit NumericalError(const std::string& what) : Error(what) {}
  ExitCode exit_code() const override { return ExitCode::numerical_failure; }
};

}  // namespace ppm

/// Debug-only check of an internal invariant (never of user input).
#define PPM_ASSERT(cond) assert(cond)
