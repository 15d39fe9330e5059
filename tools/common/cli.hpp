// Shared command-line plumbing of ppm-pre, ppm-solve and ppm-post: exit codes (design
// §3), logging with levels (spdlog), and a progress line on a terminal.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace ppm::cli {

/// Runs a tool body and maps exceptions to the exit codes of design §3:
/// InputError -> 2 (every diagnostic printed), NumericalError -> 1, anything else -> 1
/// ("internal error"). The body returns the exit code on success paths.
int guarded_main(const char* tool, const std::function<int()>& body);

/// Parses the command line. Returns -1 to continue; otherwise the exit code: 0 after
/// --help/--version, 2 for a command-line error (design §3), message printed.
int parse(CLI::App& app, int argc, char** argv);

/// Sets the log level from -v/-q counts: default info, -v debug, -q warnings only.
void setup_logging(const char* tool, int verbose, int quiet);

/// One rewritable progress line on stderr when it is a terminal; a plain log line
/// every `period` seconds otherwise.
class Progress {
 public:
  explicit Progress(double period_seconds = 10.0);
  ~Progress();
  void update(double fraction, const std::string& text);
  void finish();

 private:
  bool tty_;
  double period_;
  double last_ = -1e300;
  bool dirty_ = false;
};

/// Writes text to `path` atomically (temporary name, then rename).
void write_text_atomic(const std::string& path, const std::string& text);

}  // namespace ppm::cli
