// Child processes of a study run: ppm-pre, ppm-solve, ppm-post, each with its own log,
// wall time and peak resident memory (wait4's rusage of that child).
#pragma once

#include <string>
#include <vector>

namespace ppm::study {

struct ChildResult {
  int exit_code = -1;  ///< the child's exit status; 124 when it was killed on timeout
  double wall_seconds = 0.0;
  double max_rss_mib = 0.0;  ///< ru_maxrss of the child [MiB]
  double user_seconds = 0.0, system_seconds = 0.0;
};

/// Runs `argv` (argv[0] an executable path) with stdout and stderr appended to `log`,
/// killing it (SIGTERM, then SIGKILL) after `timeout_seconds` when that is > 0.
/// Throws std::runtime_error when the process cannot be started.
ChildResult run_child(const std::vector<std::string>& argv, const std::string& log,
                      double timeout_seconds);

}  // namespace ppm::study
