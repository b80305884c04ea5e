// Wall-clock timing for per-stage reports (summary.json, benchmarks).
#pragma once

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

}  // namespace fishmocap
