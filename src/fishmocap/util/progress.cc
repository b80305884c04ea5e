#include "fishmocap/util/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "fishmocap/util/check.h"

namespace fishmocap {

Progress::Progress(std::string label, int64_t total, bool quiet)
    : label_(std::move(label)), total_(total), quiet_(quiet), terminal_(isatty(STDERR_FILENO)) {
  FISHMOCAP_CHECK_GT(total, 0);
}

Progress::~Progress() { Finish(); }

void Progress::Advance(int64_t count) {
  done_ = std::min(total_, done_ + count);
  const double now = timer_.ElapsedSeconds();
  const double interval = terminal_ ? 0.1 : 5.0;
  if (now - last_draw_seconds_ >= interval) {
    last_draw_seconds_ = now;
    Draw(/*final_draw=*/false);
  }
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  Draw(/*final_draw=*/true);
}

void Progress::Draw(bool final_draw) {
  if (quiet_) return;
  const double seconds = timer_.ElapsedSeconds();
  const double rate = seconds > 0 ? done_ / seconds : 0.0;
  const double remaining = rate > 0 ? (total_ - done_) / rate : 0.0;
  const double fraction = static_cast<double>(done_) / total_;
  if (terminal_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r%s [%.*s%*s] %lld/%lld  %.1f %s/s  %.0f s left ", label_.c_str(), filled,
                 "##############################", kWidth - filled, "",
                 static_cast<long long>(done_), static_cast<long long>(total_), rate,
                 label_.c_str(), remaining);
    if (final_draw) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "%s: %lld/%lld (%.0f %%), %.1f/s, %.0f s left\n", label_.c_str(),
                 static_cast<long long>(done_), static_cast<long long>(total_), 100.0 * fraction,
                 rate, remaining);
  }
  std::fflush(stderr);
}

}  // namespace fishmocap
