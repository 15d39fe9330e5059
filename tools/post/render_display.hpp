// An X display for VTK's off-screen rendering. Debian's VTK renders only through X
// (no OSMesa/EGL build, dependency-notes.md), so a machine without a display needs a
// virtual framebuffer: this guard uses $DISPLAY when an X server answers there and
// otherwise starts a private `Xvfb -displayfd <fd> -nolisten tcp` (the server picks a
// free display number and reports it when it accepts connections), points $DISPLAY at
// it for the guard's lifetime, and stops it (SIGTERM, then SIGKILL) on destruction.
#pragma once

#include <sys/types.h>
#include <string>

namespace ppm::post {

class DisplayGuard {
 public:
  /// Ensures a usable X display for a window of at most width x height pixels. Throws
  /// ppm::InputError when none answers and Xvfb cannot be started (names the package).
  /// `force_xvfb` starts a private server even when $DISPLAY works.
  DisplayGuard(int width, int height, bool force_xvfb = false);
  ~DisplayGuard();  ///< stops a server it started and restores $DISPLAY
  DisplayGuard(const DisplayGuard&) = delete;
  DisplayGuard& operator=(const DisplayGuard&) = delete;

  /// The display in use, e.g. ":0" or ":17".
  const std::string& display() const { return display_; }
  /// True when this guard started its own Xvfb.
  bool started_xvfb() const { return started_pid_ > 0; }
  /// Process id of the Xvfb this guard started (0 when none); stays set after it stopped.
  pid_t xvfb_pid() const { return started_pid_; }

 private:
  void start_xvfb(int width, int height);
  void stop_xvfb() noexcept;

  std::string display_;
  std::string saved_display_;
  bool had_display_ = false;
  pid_t pid_ = 0;          ///< running server, 0 once stopped
  pid_t started_pid_ = 0;  ///< server started by this guard
};

/// True when an X server accepts a connection on `display` (XOpenDisplay).
bool display_usable(const std::string& display);

}  // namespace ppm::post
