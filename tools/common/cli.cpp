#include "common/cli.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "core/error.hpp"

namespace ppm::cli {

namespace {
/// Leaves the process after a failure without running atexit handlers: libhdf5 1.10's
/// termination handler crashes (SIGSEGV in H5F__close_cb) on a file whose close failed,
/// e.g. on a full disk. Every file of ours is closed by now (stack unwinding), and the
/// log is flushed first.
[[noreturn]] void exit_after_failure(ExitCode code) {
  spdlog::default_logger()->flush();
  std::fflush(nullptr);
  std::_Exit(static_cast<int>(code));
}
}  // namespace

int guarded_main(const char* tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    for (const auto& d : e.diagnostics()) spdlog::error("{}", d.format());
    spdlog::error("{}: bad input ({} problem{}), nothing written", tool, e.diagnostics().size(),
                  e.diagnostics().size() == 1 ? "" : "s");
    exit_after_failure(ExitCode::bad_input);
  } catch (const NumericalError& e) {
    spdlog::error("{}: numerical failure: {}", tool, e.what());
    exit_after_failure(ExitCode::numerical_failure);
  } catch (const Error& e) {
    spdlog::error("{}: {}", tool, e.what());
    exit_after_failure(e.exit_code());
  } catch (const std::exception& e) {
    spdlog::error("{}: internal error: {}", tool, e.what());
    exit_after_failure(ExitCode::numerical_failure);
  }
}

int parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : static_cast<int>(ExitCode::bad_input);
  }
}

void setup_logging(const char* tool, int verbose, int quiet) {
  auto logger = spdlog::stderr_color_mt(tool);
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^[%l]%$ %v");
  if (quiet > 0)
    spdlog::set_level(spdlog::level::warn);
  else if (verbose > 1)
    spdlog::set_level(spdlog::level::trace);
  else if (verbose > 0)
    spdlog::set_level(spdlog::level::debug);
  else
    spdlog::set_level(spdlog::level::info);
}

namespace {
double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

Progress::Progress(double period_seconds) : tty_(isatty(STDERR_FILENO)), period_(period_seconds) {}
Progress::~Progress() {
  finish();
}

void Progress::update(double fraction, const std::string& text) {
  const double t = now_seconds();
  if (tty_) {
    if (t - last_ < 0.1) return;
    last_ = t;
    std::fprintf(stderr, "\r\033[K[%5.1f%%] %s", 100.0 * fraction, text.c_str());
    std::fflush(stderr);
    dirty_ = true;
  } else if (t - last_ >= period_) {
    last_ = t;
    spdlog::info("[{:5.1f}%] {}", 100.0 * fraction, text);
  }
}

void Progress::finish() {
  if (tty_ && dirty_) {
    std::fprintf(stderr, "\n");
    dirty_ = false;
  }
}

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw Error("cannot write " + path);
    }
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace ppm::cli
