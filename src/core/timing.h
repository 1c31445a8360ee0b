#pragma once
// Wall-clock timers per stage and the process's peak resident memory.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace hairref {

class Stopwatch {
 public:
  Stopwatch() : t0_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

struct StageTime {
  std::string stage;
  double seconds = 0;
  int calls = 0;
};

// Peak resident set size of this process in bytes (getrusage).
uint64_t peakRssBytes();

}  // namespace hairref
