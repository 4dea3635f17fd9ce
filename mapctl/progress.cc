#include "mapctl/progress.h"

#include <unistd.h>

#include <cstdio>

namespace vmap::cli {

Progress::Progress(std::string label, std::string unit, Mode mode)
    : label_(std::move(label)), unit_(std::move(unit)), mode_(mode) {
  if (mode_ == Mode::kAuto) mode_ = ::isatty(STDERR_FILENO) ? Mode::kBar : Mode::kPlain;
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

void Progress::Update(int64_t done, int64_t total) {
  done_ = done;
  total_ = total;
  if (mode_ == Mode::kNone) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? double(done) / elapsed : 0.0;
  if (mode_ == Mode::kBar) {
    if (done != total && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    char line[200];
    if (total > 0) {
      const int width = 30;
      const int fill = int(double(width) * double(done) / double(total));
      std::string bar(size_t(fill), '#');
      bar.resize(size_t(width), '.');
      const double eta = rate > 0 ? double(total - done) / rate : 0.0;
      std::snprintf(line, sizeof line, "\r%s [%s] %lld/%lld %s  %.1f/s  ETA %d:%02d ", label_.c_str(),
                    bar.c_str(), static_cast<long long>(done), static_cast<long long>(total), unit_.c_str(),
                    rate, int(eta) / 60, int(eta) % 60);
    } else {
      std::snprintf(line, sizeof line, "\r%s %lld %s  %.1f/s ", label_.c_str(), static_cast<long long>(done),
                    unit_.c_str(), rate);
    }
    std::fputs(line, stderr);
    std::fflush(stderr);
    drawn_ = true;
    return;
  }
  // Plain lines: the first, then at most one a second on each new 10 % step (every 5 s when the
  // total is unknown), and the last.
  bool print = false;
  if (total > 0) {
    const int step = int(10 * done / total);
    const bool first = last_step_ < 0;
    if (first || done == total ||
        (step != last_step_ && now - last_draw_ >= std::chrono::seconds(1))) {
      last_step_ = step;
      print = true;
    }
  } else if (now - last_draw_ >= std::chrono::seconds(5) || done == 1) {
    print = true;
  }
  if (!print) return;
  last_draw_ = now;
  if (total > 0) {
    std::fprintf(stderr, "%s: %lld/%lld %s (%d%%, %.1f/s)\n", label_.c_str(), static_cast<long long>(done),
                 static_cast<long long>(total), unit_.c_str(), int(100 * done / total), rate);
  } else {
    std::fprintf(stderr, "%s: %lld %s (%.1f/s)\n", label_.c_str(), static_cast<long long>(done), unit_.c_str(), rate);
  }
  std::fflush(stderr);
}

void Progress::Finish() {
  if (mode_ == Mode::kBar && drawn_) std::fputs("\n", stderr);
}

}  // namespace vmap::cli
