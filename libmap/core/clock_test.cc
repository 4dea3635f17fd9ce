// The clocks: the machine's (only lower bounds on real time, which load cannot break), and the
// manual one, told or simulated, whose results are exact.
#include "libmap/core/clock.h"

#include <gtest/gtest.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <atomic>
#include <future>
#include <string>
#include <vector>

namespace vmap {
namespace {

using std::chrono::milliseconds;

// Real time, bounded: waits until `done` (the clock's waiters are other threads).
template <typename F>
bool EventuallyReal(F done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::yield();
  }
  return done();
}

class EventFd {
 public:
  EventFd() : fd_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {}
  ~EventFd() { ::close(fd_); }
  EventFd(const EventFd&) = delete;
  EventFd& operator=(const EventFd&) = delete;
  int fd() const { return fd_; }
  void Signal() const {
    const uint64_t one = 1;
    ASSERT_EQ(::write(fd_, &one, sizeof one), static_cast<ssize_t>(sizeof one));
  }

 private:
  int fd_;
};

TEST(SteadyClockTest, WaitsAtLeastUntilTheDeadline) {
  TimeSource& clock = SteadyClock::Instance();
  const auto t0 = clock.Now();
  clock.SleepFor(milliseconds(20));
  EXPECT_GE(clock.Now() - t0, milliseconds(20));
  EventFd e;
  pollfd p{e.fd(), POLLIN, 0};
  const auto t1 = clock.Now();
  EXPECT_EQ(clock.PollUntil({&p, 1}, t1 + milliseconds(20)), 0);
  EXPECT_GE(clock.Now() - t1, milliseconds(20));
  e.Signal();
  EXPECT_EQ(clock.PollUntil({&p, 1}, TimeSource::kNever), 1);
  EXPECT_TRUE(p.revents & POLLIN);
  EXPECT_EQ(clock.PollUntil({&p, 1}, t1), 1);  // a passed deadline still reports what is ready
  const auto wall = std::chrono::system_clock::now();
  EXPECT_LE(std::chrono::abs(clock.WallNow() - wall), std::chrono::seconds(5));
}

TEST(ManualClockTest, MovesOnlyWhenTold) {
  ManualClock clock;
  const auto t0 = clock.Now();
  const auto w0 = clock.WallNow();
  EXPECT_EQ(std::chrono::system_clock::to_time_t(w0), 1767225600);  // 2026-01-01T00:00:00Z
  EXPECT_EQ(clock.Now(), t0);
  clock.AdvanceBy(milliseconds(250));
  EXPECT_EQ(clock.Now() - t0, milliseconds(250));
  EXPECT_EQ(clock.WallNow() - w0, milliseconds(250));
  clock.AdvanceTo(t0);  // never backwards
  EXPECT_EQ(clock.Now() - t0, milliseconds(250));
  clock.SetWallNow(std::chrono::system_clock::from_time_t(1800000000));
  clock.AdvanceBy(std::chrono::seconds(2));
  EXPECT_EQ(std::chrono::system_clock::to_time_t(clock.WallNow()), 1800000002);
  clock.SleepUntil(t0);  // passed: returns at once
}

TEST(ManualClockTest, SleeperWakesWhenAnAdvanceReachesItsDeadline) {
  ManualClock clock;
  const auto t0 = clock.Now();
  std::atomic<bool> woke{false};
  TimeSource::TimePoint woke_at{};
  std::thread sleeper([&] {
    clock.SleepUntil(t0 + milliseconds(100));
    woke_at = clock.Now();
    woke = true;
  });
  ASSERT_TRUE(EventuallyReal([&] { return clock.waiters() == 1; }));
  clock.AdvanceBy(milliseconds(99));
  // Not due: still asleep (however long we look), and back in the clock.
  ASSERT_TRUE(EventuallyReal([&] { return clock.waiters() == 1; }));
  EXPECT_FALSE(woke);
  clock.AdvanceBy(milliseconds(1));
  sleeper.join();
  EXPECT_TRUE(woke);
  EXPECT_EQ(woke_at, t0 + milliseconds(100));
  EXPECT_EQ(clock.waiters(), 0);
}

TEST(ManualClockTest, PollReturnsForADescriptorOrTheDeadline) {
  ManualClock clock;
  const auto t0 = clock.Now();
  EventFd ready, never;
  std::promise<int> polled;
  std::thread poller([&] {
    pollfd p[2] = {{never.fd(), POLLIN, 0}, {ready.fd(), POLLIN, 0}};
    const int r = clock.PollUntil(p, t0 + milliseconds(500));
    polled.set_value(r == 1 && p[1].revents == POLLIN && p[0].revents == 0 ? 1 : -1);
  });
  ASSERT_TRUE(EventuallyReal([&] { return clock.waiters() == 1; }));
  ready.Signal();
  EXPECT_EQ(polled.get_future().get(), 1);  // without any time passing
  poller.join();
  EXPECT_EQ(clock.Now(), t0);

  std::thread timeout([&] {
    pollfd p{never.fd(), POLLIN, 0};
    EXPECT_EQ(clock.PollUntil({&p, 1}, t0 + milliseconds(500)), 0);
    EXPECT_EQ(clock.Now(), t0 + milliseconds(500));
  });
  ASSERT_TRUE(EventuallyReal([&] { return clock.waiters() == 1; }));
  clock.AdvanceTo(t0 + milliseconds(500));
  timeout.join();
}

TEST(ManualClockTest, WhenIdleTimeJumpsToTheEarliestDeadline) {
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  const auto t0 = clock.Now();
  std::mutex m;
  std::vector<std::string> events;
  auto note = [&](const std::string& who) {
    std::lock_guard lock(m);
    events.push_back(
        who + "@" +
        std::to_string(std::chrono::duration_cast<milliseconds>(clock.Now() - t0).count()));
  };
  std::thread a = clock.StartThread([&] {
    for (int i = 0; i < 3; ++i) {
      clock.SleepFor(milliseconds(30));
      note("a");
    }
  });
  std::thread b = clock.StartThread([&] {
    clock.SleepFor(milliseconds(45));
    note("b");
  });
  clock.SleepFor(milliseconds(100));  // the test thread takes part: time runs while it sleeps
  note("test");
  a.join();
  b.join();
  EXPECT_EQ(events, (std::vector<std::string>{"a@30", "b@45", "a@60", "a@90", "test@100"}));
}

TEST(ManualClockTest, WhenIdleAThreadThatIsNotWaitingOnTheClockHoldsTimeStill) {
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  const auto t0 = clock.Now();
  std::promise<void> go;
  std::atomic<bool> worker_done{false};
  std::thread worker = clock.StartThread([&] {
    go.get_future().wait();  // busy with something that is not the clock
    worker_done = true;
  });
  std::thread releaser([&] {  // not started by the clock: does not take part
    std::this_thread::sleep_for(milliseconds(30));
    go.set_value();
  });
  clock.SleepFor(milliseconds(10));
  EXPECT_TRUE(worker_done);  // the sleep could only end once the worker had finished
  EXPECT_EQ(clock.Now() - t0, milliseconds(10));
  worker.join();
  releaser.join();
}

TEST(ManualClockTest, WhenIdleBytesBetweenThreadsArriveBeforeTimeMoves) {
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  const auto t0 = clock.Now();
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  std::thread writer = clock.StartThread([&] {
    clock.SleepFor(milliseconds(20));
    ASSERT_EQ(::write(pipe_fds[1], "x", 1), 1);
  });
  pollfd p{pipe_fds[0], POLLIN, 0};
  EXPECT_EQ(clock.PollUntil({&p, 1}, t0 + milliseconds(1000)), 1);
  EXPECT_EQ(clock.Now() - t0, milliseconds(20));  // read at once: no jump to the deadline
  writer.join();
  ::close(pipe_fds[0]);
  ::close(pipe_fds[1]);
}

}  // namespace
}  // namespace vmap
