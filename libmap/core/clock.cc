#include "libmap/core/clock.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>

namespace vmap {
namespace {

// Real time. A ManualClock waiter looks at the clock again at least this often, so that a
// missed wake-up costs latency, never a hang.
constexpr int kBackstopMs = 100;
// Real time given to bytes in flight between threads before a kWhenIdle jump.
constexpr int kGraceMs = 1;

void Signal(int fd) {
  const uint64_t one = 1;
  (void)!::write(fd, &one, sizeof one);
}

}  // namespace

SteadyClock& SteadyClock::Instance() {
  static SteadyClock clock;
  return clock;
}

void SteadyClock::SleepUntil(TimePoint deadline) { std::this_thread::sleep_until(deadline); }

int SteadyClock::PollUntil(std::span<pollfd> fds, TimePoint deadline) {
  int timeout_ms = -1;
  if (deadline != kNever) {
    // Rounded up: the wait never ends before the deadline.
    const int64_t left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Now()).count();
    timeout_ms = static_cast<int>(std::clamp<int64_t>(left, 0, INT_MAX));
  }
  return ::poll(fds.data(), fds.size(), timeout_ms);
}

ManualClock::ManualClock(Mode mode)
    : mode_(mode),
      now_(TimePoint{} + std::chrono::hours(24)),
      wall_offset_(std::chrono::seconds(1767225600) -  // 2026-01-01T00:00:00Z
                   std::chrono::duration_cast<std::chrono::system_clock::duration>(
                       now_.time_since_epoch())) {
  taking_part_.insert(std::this_thread::get_id());
}

ManualClock::~ManualClock() = default;

TimeSource::TimePoint ManualClock::Now() const {
  std::lock_guard lock(mutex_);
  return now_;
}

TimeSource::WallTime ManualClock::WallNow() const {
  std::lock_guard lock(mutex_);
  return WallTime(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(now_.time_since_epoch()) +
      wall_offset_);
}

void ManualClock::SetWallNow(WallTime wall) {
  std::lock_guard lock(mutex_);
  wall_offset_ =
      wall.time_since_epoch() -
      std::chrono::duration_cast<std::chrono::system_clock::duration>(now_.time_since_epoch());
}

void ManualClock::SleepUntil(TimePoint deadline) { (void)PollUntil({}, deadline); }

int ManualClock::PollUntil(std::span<pollfd> fds, TimePoint deadline) {
  const int wake = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake < 0) return -1;
  std::vector<pollfd> all(fds.begin(), fds.end());
  all.push_back({wake, POLLIN, 0});
  Waiter self{std::this_thread::get_id(), deadline, all, wake};
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (now_ >= deadline) break;
      waiters_.push_back(&self);
      ++generation_;
    }
    MaybeJump();
    const int r = ::poll(all.data(), all.size(), kBackstopMs);
    const int poll_errno = errno;
    {
      std::lock_guard lock(mutex_);
      std::erase(waiters_, &self);
      ++generation_;
    }
    uint64_t drained = 0;
    (void)!::read(wake, &drained, sizeof drained);
    if (r < 0) {
      ::close(wake);
      errno = poll_errno;
      return -1;
    }
    int ready = 0;
    for (size_t i = 0; i < fds.size(); ++i) {
      fds[i].revents = all[i].revents;
      if (all[i].revents != 0) ++ready;
    }
    if (ready > 0) {
      ::close(wake);
      return ready;
    }
    // Woken by an advance or by the backstop: look at the deadline again.
  }
  ::close(wake);
  // The deadline has come: report what is ready at this instant, as ::poll does at its timeout.
  return fds.empty() ? 0 : ::poll(fds.data(), fds.size(), 0);
}

std::thread ManualClock::StartThread(std::function<void()> body) {
  {
    std::lock_guard lock(mutex_);
    ++starting_;
  }
  return std::thread([this, body = std::move(body)] {
    {
      std::lock_guard lock(mutex_);
      taking_part_.insert(std::this_thread::get_id());
      --starting_;
      ++generation_;
    }
    body();
    {
      std::lock_guard lock(mutex_);
      taking_part_.erase(std::this_thread::get_id());
      ++generation_;
    }
    MaybeJump();  // the others may all be waiting
  });
}

void ManualClock::AdvanceBy(Duration d) {
  std::lock_guard lock(mutex_);
  if (d <= Duration::zero()) return;
  now_ += d;
  WakeDueLocked();
}

void ManualClock::AdvanceTo(TimePoint t) {
  std::lock_guard lock(mutex_);
  if (t <= now_) return;
  now_ = t;
  WakeDueLocked();
}

int ManualClock::waiters() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(waiters_.size());
}

void ManualClock::WakeDueLocked() {
  for (const Waiter* w : waiters_) {
    if (w->deadline <= now_) Signal(w->wake_fd);
  }
}

bool ManualClock::IdleLocked() const {
  if (starting_ > 0) return false;
  size_t waiting = 0;
  for (const Waiter* w : waiters_) {
    if (w->deadline <= now_) return false;  // due: about to run
    if (taking_part_.count(w->thread) != 0) ++waiting;
  }
  return waiting == taking_part_.size();
}

void ManualClock::MaybeJump() {
  if (mode_ != Mode::kWhenIdle) return;
  std::vector<pollfd> watched;
  uint64_t generation = 0;
  {
    std::lock_guard lock(mutex_);
    if (!IdleLocked()) return;
    generation = generation_;
    for (const Waiter* w : waiters_) {
      for (const pollfd& p : w->fds) {
        if (p.fd != w->wake_fd && p.fd >= 0) watched.push_back({p.fd, p.events, 0});
      }
    }
  }
  // A waiter's descriptor that is ready (or becomes so within the grace: bytes a pseudo-terminal
  // is still handing over) wakes that waiter, which looks again when it next waits.
  if (!watched.empty() && ::poll(watched.data(), watched.size(), kGraceMs) != 0) return;
  std::lock_guard lock(mutex_);
  if (generation_ != generation || !IdleLocked()) return;
  TimePoint next = kNever;
  for (const Waiter* w : waiters_) next = std::min(next, w->deadline);
  if (next == kNever) return;  // nothing is due ever: only I/O can move things on
  now_ = next;
  WakeDueLocked();
}

}  // namespace vmap
