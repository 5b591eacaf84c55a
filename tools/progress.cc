#include "tools/progress.h"

#include <unistd.h>

#include <cstdio>

namespace auvslam {

Progress::Progress(std::string label, bool quiet)
    : label_(std::move(label)),
      quiet_(quiet),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

void Progress::Update(double f, const std::string& what) {
  if (quiet_) return;
  updated_ = true;
  fraction_ = f;
  what_ = what;
  if (!tty_) return;  // the final line only
  const auto now = std::chrono::steady_clock::now();
  // The first call draws, then at most every 0.1 s (and at 100 %).
  if (drawn_ && std::chrono::duration<double>(now - last_draw_).count() < 0.1 &&
      f < 1)
    return;
  last_draw_ = now;
  drawn_ = true;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  // The time left once 1 % is done; before that (or for a step that reports
  // no fraction) the time elapsed.
  const bool eta = f > 0.01 && f < 1;
  const int width = 30, filled = static_cast<int>(f * width + 0.5);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r%s [%s] %3.0f%% %-12s %5.0fs %-7s ", label_.c_str(),
               bar.c_str(), 100 * f, what.c_str(),
               eta ? elapsed * (1 - f) / f : elapsed, eta ? "left" : "elapsed");
  std::fflush(stderr);
}

void Progress::Done() {
  if (quiet_ || !updated_) return;
  if (tty_) {
    if (drawn_) std::fprintf(stderr, "\n");
    return;
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_)
          .count();
  std::fprintf(stderr, "%s: %3.0f%% %s (%.1f s)\n", label_.c_str(),
               100 * fraction_, what_.c_str(), elapsed);
}

}  // namespace auvslam
