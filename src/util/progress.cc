#include "ptzmr/util/progress.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

namespace ptzmr {
namespace {
std::atomic<bool> g_quiet{false};
}

void Progress::SetQuiet(bool quiet) { g_quiet = quiet; }

Progress::Progress(std::string label, std::size_t total, bool quiet)
    : label_(std::move(label)), total_(total), quiet_(quiet || g_quiet), tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {
  Draw(true);
}

Progress::~Progress() { Finish(); }

void Progress::Advance(std::size_t steps) {
  done_ += steps;
  Draw(false);
}

void Progress::Draw(bool force) {
  if (quiet_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  // On a terminal redraw often; in a log write a line every 5 s so logs stay short.
  if (!force && since < (tty_ ? 0.1 : 5.0) && done_ != total_) return;
  last_draw_ = now;
  const double fraction = total_ ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r%-24s [%-*s] %zu/%zu %5.1fs", label_.c_str(), kWidth,
                 std::string(static_cast<std::size_t>(filled), '#').c_str(), done_, total_, elapsed);
  } else if (!force || done_ == 0) {
    std::fprintf(stderr, "%s: %zu/%zu (%.0f%%) %.1fs\n", label_.c_str(), done_, total_, 100.0 * fraction,
                 elapsed);
  }
  std::fflush(stderr);
}

void Progress::Finish() {
  if (finished_) return;
  if (!quiet_) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (tty_) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "%s: done, %zu/%zu in %.1fs\n", label_.c_str(), done_, total_, elapsed);
  }
  finished_ = true;
}

}  // namespace ptzmr
