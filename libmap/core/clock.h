// Time for code whose behaviour depends on it (the ARCOS driver's keep-alive and timeouts, frame
// pacing, run-log names): every reading of the time and every timed wait goes through a
// TimeSource (the interface; "Clock" is taken by file-local steady_clock aliases), so that tests
// can replace the machine's clock with one they control.
//   SteadyClock  the machine: std::chrono::steady_clock, system_clock for wall time, ::poll and
//                sleeps. What production code uses (SteadyClock::Instance() when none is given).
//   ManualClock  for tests: time moves only when the test advances it (kWhenTold) or, in
//                kWhenIdle mode, when every thread taking part waits on the clock (a simulated
//                clock: time jumps to the earliest deadline, however loaded the machine is).
// Units: TimePoint/Duration are std::chrono::steady_clock's. Thread safety: every method of both
// clocks may be called from any thread. Ownership: users hold a clock by pointer or reference;
// it must outlive them and every thread started through it.
#pragma once

#include <poll.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <set>
#include <span>
#include <thread>
#include <vector>

namespace vmap {

class TimeSource {
 public:
  using TimePoint = std::chrono::steady_clock::time_point;
  using Duration = std::chrono::steady_clock::duration;
  using WallTime = std::chrono::system_clock::time_point;
  static constexpr TimePoint kNever = TimePoint::max();  // a deadline that never comes

  virtual ~TimeSource() = default;

  // Monotonic time, for intervals and deadlines.
  virtual TimePoint Now() const = 0;
  // Calendar time (UTC), only for timestamps people read (file names, "started_at").
  virtual WallTime WallNow() const = 0;
  // Returns at `deadline` (at once when it has passed).
  virtual void SleepUntil(TimePoint deadline) = 0;
  void SleepFor(Duration d) { SleepUntil(Now() + d); }
  // ::poll(fds) until one is ready or `deadline` passes (kNever: no deadline). Returns as ::poll:
  // the number of entries with revents set, 0 at the deadline, -1 with errno set (EINTR
  // included: the caller retries).
  virtual int PollUntil(std::span<pollfd> fds, TimePoint deadline) = 0;
  // Starts a thread that waits on this clock (a ManualClock must know every such thread).
  virtual std::thread StartThread(std::function<void()> body) = 0;
};

class SteadyClock final : public TimeSource {
 public:
  // The process-wide machine clock (stateless).
  static SteadyClock& Instance();

  TimePoint Now() const override { return std::chrono::steady_clock::now(); }
  WallTime WallNow() const override { return std::chrono::system_clock::now(); }
  void SleepUntil(TimePoint deadline) override;
  int PollUntil(std::span<pollfd> fds, TimePoint deadline) override;
  std::thread StartThread(std::function<void()> body) override {
    return std::thread(std::move(body));
  }
};

// `clock` when given, else the machine clock: the default of every "TimeSource* clock = nullptr"
// option.
inline TimeSource& ClockOrSteady(TimeSource* clock) {
  return clock ? *clock : SteadyClock::Instance();
}

class ManualClock final : public TimeSource {
 public:
  enum class Mode {
    // Time moves only by AdvanceBy/AdvanceTo. Waiters return when an advance passes their
    // deadline (or, in PollUntil, when a descriptor is ready).
    kWhenTold,
    // Also: when every taking-part thread waits on the clock (in SleepUntil or PollUntil) and
    // none of their descriptors is readable, time jumps to the earliest of their deadlines.
    // Taking part: the thread that constructs the clock (the test) and every thread started by
    // StartThread, until it ends. A thread that waits on anything else (a mutex, join(), a real
    // sleep) or spins on a passed deadline holds time still. Bytes in flight between threads (a
    // pseudo-terminal delivers through a kernel worker) get 1 ms of real time to land before a
    // jump; bytes a sender holds back are not seen (TCP sockets between participants need
    // TCP_NODELAY).
    kWhenIdle,
  };

  // Starts a day after the steady clock's epoch (as on a machine up for a while) and at
  // 2026-01-01T00:00:00Z on the wall.
  explicit ManualClock(Mode mode = Mode::kWhenTold);
  ~ManualClock() override;
  ManualClock(const ManualClock&) = delete;
  ManualClock& operator=(const ManualClock&) = delete;

  TimePoint Now() const override;
  WallTime WallNow() const override;
  void SleepUntil(TimePoint deadline) override;
  int PollUntil(std::span<pollfd> fds, TimePoint deadline) override;
  std::thread StartThread(std::function<void()> body) override;

  void AdvanceBy(Duration d);
  void AdvanceTo(TimePoint t);  // never backwards: an earlier t changes nothing
  // The wall time that corresponds to Now(); later readings move with Now().
  void SetWallNow(WallTime wall);
  // Threads waiting in SleepUntil/PollUntil right now (for tests that step by hand).
  int waiters() const;

 private:
  struct Waiter {
    std::thread::id thread;
    TimePoint deadline;
    std::span<const pollfd> fds;  // the caller's and the wake-up descriptor
    int wake_fd;
  };

  void WakeDueLocked();     // wakes the waiters whose deadline has come; requires mutex_
  bool IdleLocked() const;  // requires mutex_
  void MaybeJump();         // kWhenIdle: the jump described above; caller must not hold mutex_

  const Mode mode_;
  mutable std::mutex mutex_;
  // Guarded by mutex_:
  TimePoint now_;
  std::chrono::system_clock::duration wall_offset_;  // WallNow() - Now(), as durations
  std::vector<Waiter*> waiters_;
  std::set<std::thread::id> taking_part_;
  int starting_ = 0;         // threads started but not yet running their body
  uint64_t generation_ = 0;  // changes whenever a thread starts or stops waiting
};

}  // namespace vmap
