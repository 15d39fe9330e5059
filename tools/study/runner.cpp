// run_child: fork/exec with wait4 (per-child rusage), see runner.hpp.
#include "study/runner.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace ppm::study {

ChildResult run_child(const std::vector<std::string>& argv, const std::string& log,
                      double timeout_seconds) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + log + ": " + std::strerror(errno));
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    ::close(fd);
    ::execv(args[0], args.data());
    const std::string msg =
        std::string("ppm-study: cannot run ") + args[0] + ": " + std::strerror(errno) + "\n";
    [[maybe_unused]] auto n = ::write(STDERR_FILENO, msg.data(), msg.size());
    ::_exit(127);
  }
  ::close(fd);
  ChildResult r;
  int status = 0;
  rusage ru{};
  bool killed = false;
  while (true) {
    const pid_t w = ::wait4(pid, &status, timeout_seconds > 0 ? WNOHANG : 0, &ru);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) throw std::runtime_error("wait4 failed");
    if (timeout_seconds > 0) {
      const double t =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (t > timeout_seconds && !killed) {
        ::kill(pid, SIGTERM);  // ppm-solve checkpoints on SIGTERM and exits
        killed = true;
      } else if (killed && t > timeout_seconds + 30) {
        ::kill(pid, SIGKILL);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.max_rss_mib = static_cast<double>(ru.ru_maxrss) / 1024.0;  // Linux: KiB
  r.user_seconds = ru.ru_utime.tv_sec + 1e-6 * ru.ru_utime.tv_usec;
  r.system_seconds = ru.ru_stime.tv_sec + 1e-6 * ru.ru_stime.tv_usec;
  if (killed)
    r.exit_code = 124;
  else if (WIFEXITED(status))
    r.exit_code = WEXITSTATUS(status);
  else
    r.exit_code = 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return r;
}

}  // namespace ppm::study
