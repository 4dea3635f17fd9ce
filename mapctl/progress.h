// Progress reporting for long mapctl commands: a redrawn bar on a terminal (count, rate, ETA),
// plain lines (first, each 10 % at most once a second, last) when stderr is a file or a pipe, nothing with --quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace vmap::cli {

class Progress {
 public:
  enum class Mode { kAuto, kBar, kPlain, kNone };
  Progress(std::string label, std::string unit, Mode mode = Mode::kAuto);
  // total < 0: unknown.
  void Update(int64_t done, int64_t total);
  // Ends the bar line (a terminal) and prints the final count.
  void Finish();

 private:
  std::string label_, unit_;
  Mode mode_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  int64_t done_ = 0, total_ = -1;
  int last_step_ = -1;
  bool drawn_ = false;
};

}  // namespace vmap::cli
