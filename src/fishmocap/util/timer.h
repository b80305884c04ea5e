// Wall-clock and thread CPU timing for per-stage reports (summary.json,
// benchmarks).
#pragma once

#include <time.h>

#include <chrono>

namespace fishmocap {

// Measures elapsed wall-clock time since construction or the last Restart().
class Timer {
 public:
  Timer() : start_(Clock::now()) {}
  void Restart() { start_ = Clock::now(); }
  // Seconds since the start.
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// Measures the CPU time of the calling thread since construction or the last
// Restart() (POSIX CLOCK_THREAD_CPUTIME_ID). Unlike wall-clock time it leaves
// out the time the thread waited while other threads held the cores.
class ThreadCpuTimer {
 public:
  ThreadCpuTimer() : start_(Now()) {}
  void Restart() { start_ = Now(); }
  // CPU seconds of this thread since the start.
  double ElapsedSeconds() const { return Now() - start_; }

 private:
  static double Now() {
    timespec now{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
    return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  }
  double start_;
};

}  // namespace fishmocap
