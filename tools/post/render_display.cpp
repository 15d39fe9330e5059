#include "post/render_display.hpp"

#include <X11/Xlib.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "core/error.hpp"

namespace ppm::post {

namespace {

/// Absolute path of an executable found on $PATH, or "" when there is none.
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/local/bin:/usr/bin:/bin";
  std::istringstream is(dirs);
  std::string dir;
  while (std::getline(is, dir, ':')) {
    if (dir.empty()) continue;
    const std::string candidate = dir + "/" + name;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

}  // namespace

bool display_usable(const std::string& display) {
  if (display.empty()) return false;
  Display* d = XOpenDisplay(display.c_str());
  if (!d) return false;
  XCloseDisplay(d);
  return true;
}

DisplayGuard::DisplayGuard(int width, int height, bool force_xvfb) {
  if (const char* env = std::getenv("DISPLAY")) {
    had_display_ = true;
    saved_display_ = env;
  }
  // A loaded server can refuse a connection for a moment: try a few times before
  // deciding that $DISPLAY does not work.
  bool usable = false;
  for (int attempt = 0; attempt < 5 && !force_xvfb && had_display_ && !usable; ++attempt) {
    usable = display_usable(saved_display_);
    if (!usable) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (usable) {
    display_ = saved_display_;
    spdlog::debug("rendering on DISPLAY={}", display_);
    return;
  }
  start_xvfb(width, height);
}

DisplayGuard::~DisplayGuard() {
  if (started_pid_ > 0) {
    stop_xvfb();
    if (had_display_)
      setenv("DISPLAY", saved_display_.c_str(), 1);
    else
      unsetenv("DISPLAY");
  }
}

void DisplayGuard::start_xvfb(int width, int height) {
  const std::string xvfb = find_on_path("Xvfb");
  if (xvfb.empty())
    throw InputError("ppm-post",
                     "rendering needs an X server: $DISPLAY is unset or not usable and Xvfb is not "
                     "installed (apt-get install xvfb, or run under xvfb-run -a)");
  // The screen must hold the render window; 24-bit colour for exact PNG colours.
  const std::string screen =
      std::to_string(std::max(width, 1280)) + "x" + std::to_string(std::max(height, 1024)) + "x24";
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0)
    throw InputError("ppm-post",
                     std::string("cannot create a pipe for Xvfb: ") + std::strerror(errno));
  char log_template[] = "/tmp/ppm-post-xvfb-XXXXXX";
  const int log_fd = mkostemp(log_template, O_CLOEXEC);
  const std::string log_path = log_fd >= 0 ? log_template : "";
  // The write end becomes fd 3 of the child, which Xvfb reports the display number on.
  constexpr int kChildFd = 3;
  const std::string fd_arg = std::to_string(kChildFd);
  // -noreset: an X server resets when its last client disconnects and refuses new
  // connections meanwhile; a probe (display_usable) followed by VTK's own connection
  // would otherwise race with that reset.
  std::vector<std::string> args = {xvfb,      "-displayfd", fd_arg, "-nolisten", "tcp",
                                   "-screen", "0",          screen, "-nocursor", "-noreset"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    if (log_fd >= 0) close(log_fd), unlink(log_path.c_str());
    throw InputError("ppm-post", std::string("cannot fork Xvfb: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec. Dies with the parent.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);
    const int devnull = open("/dev/null", O_RDWR);
    if (devnull >= 0) {
      dup2(devnull, 0);
      dup2(devnull, 1);
    }
    if (log_fd >= 0) dup2(log_fd, 2);
    if (fds[1] == kChildFd) {
      fcntl(kChildFd, F_SETFD, 0);
    } else {
      dup2(fds[1], kChildFd);
    }
    setpgid(0, 0);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(fds[1]);
  if (log_fd >= 0) close(log_fd);
  pid_ = pid;
  started_pid_ = pid;
  // Wait (at most 20 s) for the display number; EOF means the server died.
  std::string number;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  bool done = false;
  while (!done) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) break;
    pollfd p{fds[0], POLLIN, 0};
    const int r = poll(&p, 1, static_cast<int>(left));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    char buf[32];
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    for (ssize_t k = 0; k < n; ++k) {
      if (buf[k] == '\n') done = true;
      if (buf[k] >= '0' && buf[k] <= '9') number.push_back(buf[k]);
    }
  }
  close(fds[0]);
  if (!done || number.empty()) {
    const std::string log = log_path.empty() ? "" : slurp(log_path);
    stop_xvfb();
    if (!log_path.empty()) unlink(log_path.c_str());
    throw InputError("ppm-post", "Xvfb did not start (" + xvfb +
                                     "): " + (log.empty() ? std::string("no output") : log));
  }
  if (!log_path.empty()) unlink(log_path.c_str());
  display_ = ":" + number;
  setenv("DISPLAY", display_.c_str(), 1);
  // The server reported readiness; confirm that a client can connect.
  bool ok = false;
  for (int attempt = 0; attempt < 50 && !ok; ++attempt) {
    ok = display_usable(display_);
    if (!ok) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!ok) {
    stop_xvfb();
    throw InputError("ppm-post", "Xvfb started on " + display_ + " but refuses connections");
  }
  spdlog::debug("started Xvfb (pid {}) on DISPLAY={}", pid_, display_);
}

void DisplayGuard::stop_xvfb() noexcept {
  if (pid_ <= 0) return;
  kill(pid_, SIGTERM);
  int status = 0;
  for (int k = 0; k < 200; ++k) {  // up to 2 s, then SIGKILL
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_ || (r < 0 && errno == ECHILD)) {
      pid_ = 0;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid_, SIGKILL);
  waitpid(pid_, &status, 0);
  pid_ = 0;
}

}  // namespace ppm::post
