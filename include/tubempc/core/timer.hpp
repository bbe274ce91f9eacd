// A monotonic stopwatch for per-phase timings (no allocation, no I/O).
#pragma once
#include <chrono>

namespace tubempc {

class Stopwatch {
 public:
  Stopwatch() : t0_(std::chrono::steady_clock::now()) {}
  void restart() { t0_ = std::chrono::steady_clock::now(); }
  /// Microseconds since construction or the last restart().
  double us() const {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0_)
        .count();
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace tubempc
