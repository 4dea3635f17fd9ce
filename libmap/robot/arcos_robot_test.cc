// The ARCOS driver against a fake robot on a pseudo-terminal and on loopback TCP (both run in a
// thread of the test), and against MobileSim/AMRISim on 127.0.0.1:8101 when one is listening.
// The driver, the fake and the test share one simulated clock (ManualClock kWhenIdle): time moves
// only while all three wait on it, so the keep-alive periods, the SIP timeout and the handshake
// retries are the same on an idle and on a loaded machine, and the waits cost no real time. The
// bytes themselves go through a real pseudo-terminal or socket.
#include "libmap/robot/arcos_robot.h"

#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <thread>

#include <gtest/gtest.h>

#include "libmap/core/clock.h"
#include "libmap/robot/arcos_fake_robot_test_util.h"
#include "libmap/robot/arcos_url.h"

namespace vmap::arcos {
namespace {

using testing::BindLoopback;
using testing::FakeConfig;
using testing::FakeRobot;
using std::chrono::milliseconds;
using Received = FakeRobot::Received;

constexpr double kDeg = std::numbers::pi / 180.0;

// Short handshake timeouts, on `clock` (the machine's when null).
ArcosOptions FastOptions(TimeSource* clock = nullptr) {
  ArcosOptions o;
  o.sync_reply_timeout_ms = 300;
  o.max_sync_misses = 3;
  o.first_sip_timeout_ms = 1000;
  o.clock = clock;
  return o;
}

FakeConfig OnClock(TimeSource& clock, FakeConfig config = {}) {
  config.clock = &clock;
  return config;
}

int64_t MsSince(const TimeSource& clock, TimeSource::TimePoint t) {
  return std::chrono::duration_cast<milliseconds>(clock.Now() - t).count();
}

// Waits at most timeout_ms of the clock's time for a condition, looking every 5 ms (test side
// only; the driver never sleep-polls). On the simulated clock a condition that needs no time
// (bytes on their way) comes true without time moving: the clock waits for them.
bool WaitFor(TimeSource& clock, const std::function<bool()>& done, int timeout_ms) {
  const auto end = clock.Now() + milliseconds(timeout_ms);
  while (clock.Now() < end) {
    if (done()) return true;
    clock.SleepFor(milliseconds(5));
  }
  return done();
}

bool Is(const Packet& p, Command c) { return p.id == static_cast<uint8_t>(c); }
int Arg(const Packet& p) {
  auto v = DecodeIntArgument(p.data);
  return v.ok() ? *v : -99999;
}
bool IsInt(const Packet& p, Command c, int value) {
  return Is(p, c) && p.data.size() == 3 && Arg(p) == value;
}

// Index of the first packet at or after `from` matching `pred`, or -1.
int Find(const std::vector<Received>& r, size_t from, const std::function<bool(const Packet&)>& pred) {
  for (size_t i = from; i < r.size(); ++i) {
    if (pred(r[i].packet)) return static_cast<int>(i);
  }
  return -1;
}

std::string Describe(const std::vector<Received>& r) {
  std::string s;
  for (const auto& x : r) {
    s += std::to_string(x.packet.id) + "(";
    for (uint8_t b : x.packet.data) s += std::to_string(b) + " ";
    s += ") ";
  }
  return s;
}

// Waits until the fake has received the ENABLE 1 that ends the connect sequence of its latest
// session: the driver has sent it, but the bytes may still be in flight.
void Settle(TimeSource& clock, const FakeRobot& fake) {
  const bool seen = WaitFor(clock, [&] {
    auto r = fake.received();
    for (const auto& x : r) {
      if (x.session == fake.sessions() && IsInt(x.packet, Command::kEnable, 1)) return true;
    }
    return false;
  }, 1000);
  EXPECT_TRUE(seen) << "the fake robot never received ENABLE 1";
}

class ArcosFakeRobotTest : public ::testing::TestWithParam<FakeRobot::Link> {
 protected:
  std::unique_ptr<FakeRobot> MakeFake(FakeConfig config = {}) {
    auto fake = std::make_unique<FakeRobot>(GetParam(), OnClock(clock_, std::move(config)));
    EXPECT_TRUE(fake->ok()) << fake->setup_error();
    return fake;
  }
  ArcosOptions Options() { return FastOptions(&clock_); }
  bool WaitFor(const std::function<bool()>& done, int timeout_ms) {
    return arcos::WaitFor(clock_, done, timeout_ms);
  }
  void Settle(const FakeRobot& fake) { arcos::Settle(clock_, fake); }
  bool is_serial() const { return GetParam() == FakeRobot::Link::kPty; }

  // Constructed by the test's thread, which takes part; outlives every robot and fake.
  ManualClock clock_{ManualClock::Mode::kWhenIdle};
};

TEST_P(ArcosFakeRobotTest, HandshakeOpenEnableAndClose) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  EXPECT_EQ((*robot)->identity().name, "FakeBot");
  EXPECT_EQ((*robot)->identity().klass, "Pioneer");
  EXPECT_EQ((*robot)->identity().subclass, "p3dx");
  EXPECT_DOUBLE_EQ((*robot)->factors().dist_mm_per_unit, 0.485);  // chosen from the subclass
  EXPECT_NE((*robot)->Name().find("FakeBot Pioneer p3dx"), std::string::npos);

  auto r = fake->received();
  ASSERT_GE(r.size(), 8u) << Describe(r);
  // SYNC0, SYNC1, SYNC2 (each after its echo), then OPEN.
  EXPECT_TRUE(Is(r[0].packet, Command::kSync0) && r[0].packet.data.empty());
  EXPECT_TRUE(Is(r[1].packet, Command::kSync1) && r[1].packet.data.empty());
  EXPECT_TRUE(Is(r[2].packet, Command::kSync2) && r[2].packet.data.empty());
  EXPECT_TRUE(IsInt(r[3].packet, Command::kOpen, 1));
  // Zero velocities come right after OPEN, before anything else.
  EXPECT_TRUE(IsInt(r[4].packet, Command::kVel, 0)) << Describe(r);
  EXPECT_TRUE(IsInt(r[5].packet, Command::kRVel, 0)) << Describe(r);
  const int enable = Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kEnable, 1); });
  ASSERT_GT(enable, 5);
  EXPECT_NE(Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kSetA, 300); }), -1);
  EXPECT_NE(Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kSetA, -300); }), -1);
  EXPECT_NE(Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kSetRa, 100); }), -1);
  // A serial link asks for the CONFIGpac and switches to 38400 (AutoBaud 2); TCP never does.
  const int hostbaud = Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kHostBaud, 2); });
  if (is_serial()) {
    EXPECT_NE(Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kConfig, 1); }), -1);
    EXPECT_GT(hostbaud, 3);
    EXPECT_LT(hostbaud, enable);
  } else {
    EXPECT_EQ(hostbaud, -1);
    EXPECT_EQ(Find(r, 0, [](const Packet& p) { return Is(p, Command::kConfig); }), -1);
  }
  // Nothing but zero motion before ENABLE 1.
  for (int i = 0; i < enable; ++i) {
    if (Is(r[i].packet, Command::kVel) || Is(r[i].packet, Command::kRVel)) {
      EXPECT_EQ(Arg(r[i].packet), 0);
    }
  }

  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  EXPECT_DOUBLE_EQ(st->battery_volts, 13.1);  // BATTERYX10 preferred over BATTERY
  EXPECT_EQ(st->sonar_mm[3], 1234);
  EXPECT_EQ(st->sonar_mm[0], kSonarNoEchoMm);
  EXPECT_FALSE(st->left_stall);
  EXPECT_FALSE(st->stop_button);
  EXPECT_TRUE(WaitFor([&] { auto s = (*robot)->Read(); return s.ok() && s->motors_enabled; }, 500));

  // Disconnect: VEL 0, RVEL 0, ENABLE 0, CLOSE, in that order, CLOSE last.
  const size_t before = fake->received().size();
  ASSERT_TRUE((*robot)->Disconnect().ok());
  ASSERT_TRUE(WaitFor([&] { return fake->received().size() >= before + 4; }, 500));
  r = fake->received();
  const size_t n = r.size();
  EXPECT_TRUE(IsInt(r[n - 4].packet, Command::kVel, 0)) << Describe(r);
  EXPECT_TRUE(IsInt(r[n - 3].packet, Command::kRVel, 0));
  EXPECT_TRUE(IsInt(r[n - 2].packet, Command::kEnable, 0));
  EXPECT_TRUE(IsInt(r[n - 1].packet, Command::kClose, 1));
  EXPECT_TRUE((*robot)->Disconnect().ok());  // idempotent
  EXPECT_FALSE((*robot)->SetVelocity(0.1, 0).ok());
}

TEST_P(ArcosFakeRobotTest, VelocityCommandsAreEncodedAndClamped) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  const size_t start = fake->received().size();
  ASSERT_TRUE((*robot)->SetVelocity(0.3, 10 * kDeg).ok());
  ASSERT_TRUE((*robot)->SetVelocity(-0.3, -10 * kDeg).ok());
  ASSERT_TRUE((*robot)->SetVelocity(5.0, 5.0).ok());  // over the limits: 0.75 m/s, 100 deg/s
  ASSERT_TRUE(WaitFor([&] { return fake->received().size() >= start + 6; }, 500));
  auto r = fake->received();
  const int a = Find(r, start, [](const Packet& p) { return Is(p, Command::kVel); });
  ASSERT_GE(a, 0);
  EXPECT_EQ(r[a].packet.data, (std::vector<uint8_t>{0x3B, 0x2C, 0x01}));      // VEL 300
  EXPECT_EQ(r[a + 1].packet.data, (std::vector<uint8_t>{0x3B, 0x0A, 0x00}));  // RVEL 10
  EXPECT_TRUE(Is(r[a + 1].packet, Command::kRVel));
  EXPECT_EQ(r[a + 2].packet.data, (std::vector<uint8_t>{0x1B, 0x2C, 0x01}));  // VEL -300
  EXPECT_EQ(r[a + 3].packet.data, (std::vector<uint8_t>{0x1B, 0x0A, 0x00}));  // RVEL -10
  EXPECT_TRUE(IsInt(r[a + 4].packet, Command::kVel, 750));
  EXPECT_TRUE(IsInt(r[a + 5].packet, Command::kRVel, 100));
  EXPECT_FALSE((*robot)->SetVelocity(std::nan(""), 0).ok());
}

TEST_P(ArcosFakeRobotTest, KeepAliveEvery500msAndOdometryAcrossTheWrap) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  const size_t before = fake->received().size();
  ASSERT_TRUE((*robot)->SetVelocity(0.2, 0.0).ok());
  ASSERT_TRUE(WaitFor([&] {  // SetVelocity's VEL 200 and RVEL 0 have arrived
    auto r = fake->received();
    const int vel = Find(r, before, [](const Packet& p) { return IsInt(p, Command::kVel, 200); });
    return vel >= 0 && r.size() >= static_cast<size_t>(vel) + 2;
  }, 100));
  const size_t start = fake->received().size();
  const auto t0 = clock_.Now();
  clock_.SleepFor(milliseconds(1600));  // no calls: the driver alone keeps it alive
  auto r = fake->received();
  ASSERT_GT(r.size(), start + 2);
  auto last = r[start - 1].when;
  int vel200 = 0;
  for (size_t i = start; i < r.size(); ++i) {
    const auto gap = std::chrono::duration_cast<milliseconds>(r[i].when - last).count();
    EXPECT_LT(gap, 500) << "packet gap of " << gap << " ms";
    last = r[i].when;
    if (IsInt(r[i].packet, Command::kVel, 200)) ++vel200;
  }
  EXPECT_LT(MsSince(clock_, last), 500);
  EXPECT_GE(vel200, 4);  // the setpoint itself is refreshed (ARIA's state reflection)
  EXPECT_EQ(clock_.Now() - t0, milliseconds(1600));

  // The fake started at raw x 32600 and drove ~300 mm (~620 units): the counter wrapped.
  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  const double fake_travel_mm = fake->x_mm() - 32600 * 0.485;
  EXPECT_GT(fake_travel_mm, 250.0);
  EXPECT_NEAR(st->odometry.x * 1000.0, fake_travel_mm, 25.0);  // one SIP of lag at most
  EXPECT_NEAR(st->odometry.y, 0.0, 1e-3);
  EXPECT_NEAR(st->v, 0.2, 1e-9);
  EXPECT_NEAR(st->omega, 0.0, 1e-9);
  EXPECT_GT(st->time, 1.5);
  EXPECT_GE((*robot)->stats().sips, 20);
}

TEST_P(ArcosFakeRobotTest, AlreadyOpenRobotIsClosedAndResynced) {
  FakeConfig config;
  config.start_open = true;
  auto fake = MakeFake(config);
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  auto r = fake->received();
  const int close = Find(r, 0, [](const Packet& p) { return Is(p, Command::kClose); });
  const int sync2 = Find(r, 0, [](const Packet& p) { return Is(p, Command::kSync2) && p.data.empty(); });
  ASSERT_GE(close, 0) << Describe(r);
  EXPECT_GT(sync2, close);  // SYNC2 (empty) only after the CLOSE (int form)
  EXPECT_TRUE(IsInt(r[close].packet, Command::kClose, 1));
  EXPECT_TRUE((*robot)->Read().ok());
}

TEST_P(ArcosFakeRobotTest, GarbageAndBadChecksumsAreSkipped) {
  FakeConfig config;
  config.inject_garbage = true;
  auto fake = MakeFake(config);
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  ASSERT_TRUE((*robot)->SetVelocity(0.1, 0.0).ok());
  ASSERT_TRUE(WaitFor([&] { return (*robot)->stats().sips >= 10; }, 2000));
  const auto stats = (*robot)->stats();
  EXPECT_GE(stats.bad_checksums, 5);
  EXPECT_GE(stats.skipped_bytes, 30);
  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  EXPECT_EQ(st->sonar_mm[3], 1234);
  EXPECT_DOUBLE_EQ(st->battery_volts, 13.1);
  EXPECT_NEAR(st->v, 0.1, 1e-9);
}

TEST_P(ArcosFakeRobotTest, SilentRobotIsReportedWithinOneSecond) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  ASSERT_TRUE((*robot)->SetVelocity(0.2, 0.0).ok());
  clock_.SleepFor(milliseconds(200));
  fake->GoSilent();
  const auto last_sip = fake->last_sip_sent();
  Status error;
  ASSERT_TRUE(WaitFor(
      [&] {
        auto s = (*robot)->Read();
        if (!s.ok()) error = s.status();
        return !s.ok();
      },
      1500));
  const int64_t detect_ms = MsSince(clock_, last_sip);
  EXPECT_GE(detect_ms, 700);  // sip_timeout_ms after the last SIP, not before
  EXPECT_LT(detect_ms, 1000);
  EXPECT_EQ(error.code(), StatusCode::kIoError);
  EXPECT_NE(error.message().find("no SIP"), std::string::npos) << error.ToString();
  EXPECT_FALSE((*robot)->SetVelocity(0.2, 0.0).ok());
  // The driver tried to stop the robot when it noticed: VEL 0, RVEL 0, ENABLE 0.
  ASSERT_TRUE(WaitFor([&] {
    auto r = fake->received();
    return !r.empty() && IsInt(r.back().packet, Command::kEnable, 0);
  }, 500));
  auto r = fake->received();
  EXPECT_TRUE(IsInt(r[r.size() - 3].packet, Command::kVel, 0));
  EXPECT_TRUE(IsInt(r[r.size() - 2].packet, Command::kRVel, 0));
  EXPECT_TRUE((*robot)->Stop().ok());  // the link itself still works
}

TEST_P(ArcosFakeRobotTest, DroppedConnectionIsReported) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  ASSERT_TRUE((*robot)->SetVelocity(0.2, 0.0).ok());
  const auto t0 = clock_.Now();
  fake->DropConnection();
  Status error;
  ASSERT_TRUE(WaitFor(
      [&] {
        auto s = (*robot)->Read();
        if (!s.ok()) error = s.status();
        return !s.ok();
      },
      1500));
  EXPECT_LT(MsSince(clock_, t0), 1000);
  EXPECT_EQ(error.code(), StatusCode::kIoError);
  EXPECT_NE(error.message().find("closed"), std::string::npos) << error.ToString();
  EXPECT_FALSE((*robot)->SetVelocity(0.2, 0.0).ok());
  (void)(*robot)->Stop();  // must not hang or crash on a dead link
  (void)(*robot)->Disconnect();
}

TEST_P(ArcosFakeRobotTest, DeadRobotFailsTheHandshakeClearly) {
  FakeConfig config;
  config.answer_sync = false;
  auto fake = MakeFake(config);
  const auto t0 = clock_.Now();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  // Each of the three SYNC0 waits its full sync_reply_timeout_ms.
  EXPECT_GE(MsSince(clock_, t0), 900);
  EXPECT_LT(MsSince(clock_, t0), 2000);
  ASSERT_FALSE(robot.ok());
  EXPECT_EQ(robot.status().code(), StatusCode::kIoError);
  EXPECT_NE(robot.status().message().find("no ARCOS handshake"), std::string::npos);
  EXPECT_NE(robot.status().message().find(is_serial() ? "serial" : "tcp 127.0.0.1"),
            std::string::npos)
      << robot.status().ToString();
  // Three SYNC0 attempts; on serial, after the second one, CLOSE at the 4 other standard rates
  // (a pty carries them whatever the rate).
  auto r = fake->received();
  std::vector<int> ids;
  for (const auto& x : r) ids.push_back(x.packet.id);
  if (is_serial()) {
    EXPECT_EQ(ids, (std::vector<int>{0, 0, 2, 2, 2, 2, 0})) << Describe(r);
    EXPECT_TRUE(IsInt(r[2].packet, Command::kClose, 1));
  } else {
    EXPECT_EQ(ids, (std::vector<int>{0, 0, 0})) << Describe(r);
  }
  for (const auto& x : r) {
    if (Is(x.packet, Command::kSync0)) {
      EXPECT_TRUE(x.packet.data.empty());
    }
  }
}

TEST_P(ArcosFakeRobotTest, UnknownSubclassIsRefused) {
  FakeConfig config;
  config.subclass = "p3at";
  auto fake = MakeFake(config);
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_FALSE(robot.ok());
  EXPECT_EQ(robot.status().code(), StatusCode::kNotSupported);
  auto r = fake->received();
  EXPECT_EQ(Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kOpen, 1); }), -1);
  EXPECT_EQ(Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kEnable, 1); }), -1);
}

TEST_P(ArcosFakeRobotTest, WheelStallForcesZeroVelocities) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  ASSERT_TRUE((*robot)->SetVelocity(0.3, 0.0).ok());
  clock_.SleepFor(milliseconds(100));  // before the first refresh (250 ms)
  const size_t start = fake->received().size();
  fake->SetStallBits(0x0001);  // left wheel stall
  ASSERT_TRUE(WaitFor([&] {
    auto r = fake->received();
    return Find(r, start, [](const Packet& p) { return IsInt(p, Command::kVel, 0); }) >= 0;
  }, 500));
  clock_.SleepFor(milliseconds(600));  // at least two refreshes
  auto r = fake->received();
  for (size_t i = start; i < r.size(); ++i) {
    if (Is(r[i].packet, Command::kVel)) {
      EXPECT_EQ(Arg(r[i].packet), 0) << "stale setpoint resent";
    }
  }
  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(st->left_stall);
  EXPECT_FALSE(st->right_stall);
  EXPECT_GE((*robot)->stats().stall_zeroings, 1);
  // The caller may command again (e.g. to back off).
  ASSERT_TRUE((*robot)->SetVelocity(-0.1, 0.0).ok());
}

TEST_P(ArcosFakeRobotTest, CommStallSendsZeroBeforeTheOldSetpoint) {
  // Force every refresh to look like a stall (refresh 300 ms > comm_stall 100 ms): the stale
  // setpoint must never be re-sent after the gap, zero velocities go out instead.
  ArcosOptions options = Options();
  options.refresh_ms = 300;
  options.comm_stall_ms = 100;
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), options);
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  clock_.SleepFor(milliseconds(150));  // past comm_stall since the connect packets
  const size_t start = fake->received().size();
  ASSERT_TRUE((*robot)->SetVelocity(0.2, 0.0).ok());
  clock_.SleepFor(milliseconds(700));
  auto r = fake->received();
  const int first = Find(r, start, [](const Packet& p) { return Is(p, Command::kVel); });
  ASSERT_GE(first, 0);
  EXPECT_TRUE(IsInt(r[first].packet, Command::kVel, 0)) << Describe(r);  // zero first
  const int v200 = Find(r, start, [](const Packet& p) { return IsInt(p, Command::kVel, 200); });
  ASSERT_GT(v200, first);
  const int after = Find(r, v200 + 1, [](const Packet& p) { return Is(p, Command::kVel); });
  ASSERT_GT(after, v200);
  EXPECT_EQ(Arg(r[after].packet), 0) << "the old setpoint was resumed after a gap";
  EXPECT_GE((*robot)->stats().stall_zeroings, 2);
}

TEST_P(ArcosFakeRobotTest, StopDisablesAndSetVelocityReEnables) {
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), Options());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  ASSERT_TRUE((*robot)->SetVelocity(0.2, 0.1).ok());  // 0.1 rad/s = RVEL 6
  ASSERT_TRUE(WaitFor([&] {
    auto r = fake->received();
    return Find(r, 0, [](const Packet& p) { return IsInt(p, Command::kRVel, 6); }) >= 0;
  }, 500));
  const size_t start = fake->received().size();
  ASSERT_TRUE((*robot)->Stop().ok());
  ASSERT_TRUE((*robot)->Stop().ok());  // repeatable
  clock_.SleepFor(milliseconds(600));
  auto r = fake->received();
  // Stop's three packets go out together: VEL 0, RVEL 0, ENABLE 0.
  const int disable = Find(r, start, [](const Packet& p) { return IsInt(p, Command::kEnable, 0); });
  ASSERT_GE(disable, static_cast<int>(start) + 2) << Describe(r);
  EXPECT_TRUE(IsInt(r[disable - 2].packet, Command::kVel, 0));
  EXPECT_TRUE(IsInt(r[disable - 1].packet, Command::kRVel, 0));
  // While stopped the keep-alive is PULSE, never a motion setpoint.
  const size_t stopped = static_cast<size_t>(disable) + 4;  // after the second Stop()
  const int pulse = Find(r, stopped, [](const Packet& p) { return Is(p, Command::kPulse); });
  EXPECT_GE(pulse, 0) << Describe(r);
  for (size_t i = stopped; i < r.size(); ++i) {
    EXPECT_FALSE(Is(r[i].packet, Command::kVel) && Arg(r[i].packet) != 0);
  }
  const size_t resume = r.size();
  ASSERT_TRUE((*robot)->SetVelocity(0.1, 0.0).ok());
  ASSERT_TRUE(WaitFor([&] { return fake->received().size() >= resume + 3; }, 500));
  r = fake->received();
  const int enable = Find(r, resume, [](const Packet& p) { return IsInt(p, Command::kEnable, 1); });
  const int vel = Find(r, resume, [](const Packet& p) { return IsInt(p, Command::kVel, 100); });
  ASSERT_GE(enable, 0) << Describe(r);
  EXPECT_GT(vel, enable);
}

TEST_P(ArcosFakeRobotTest, Vel2Mode) {
  ArcosOptions options = Options();
  options.use_vel2 = true;
  auto fake = MakeFake();
  auto robot = ArcosRobot::Connect(fake->factory(), options);
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(*fake);
  const size_t start = fake->received().size();
  ASSERT_TRUE((*robot)->SetVelocity(0.2, 0.0).ok());
  ASSERT_TRUE(WaitFor([&] { return fake->received().size() > start; }, 500));
  auto r = fake->received();
  const int v2 = Find(r, start, [](const Packet& p) { return Is(p, Command::kVel2); });
  ASSERT_GE(v2, 0);
  EXPECT_EQ(r[v2].packet.data, (std::vector<uint8_t>{0x3B, 0x0A, 0x0A}));  // 10 units each wheel
  EXPECT_EQ(Find(r, start, [](const Packet& p) { return Is(p, Command::kVel); }), -1);
  ASSERT_TRUE(WaitFor([&] { auto s = (*robot)->Read(); return s.ok() && std::abs(s->v - 0.2) < 1e-9; },
                      500));
}

INSTANTIATE_TEST_SUITE_P(Links, ArcosFakeRobotTest,
                         ::testing::Values(FakeRobot::Link::kPty, FakeRobot::Link::kTcp),
                         [](const auto& param_info) {
                           return param_info.param == FakeRobot::Link::kPty ? std::string("Pty")
                                                                            : std::string("Tcp");
                         });

TEST(ArcosTcp, ReconnectAfterDropSendsZeroFirstAndKeepsOdometry) {
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  FakeRobot fake(FakeRobot::Link::kTcp, OnClock(clock));
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = ArcosRobot::Connect(fake.factory(), FastOptions(&clock));
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(clock, fake);
  ASSERT_TRUE((*robot)->SetVelocity(0.3, 0.0).ok());
  clock.SleepFor(milliseconds(400));
  const double x_before = (*robot)->Read()->odometry.x;
  EXPECT_GT(x_before, 0.05);
  fake.DropConnection();
  ASSERT_TRUE(WaitFor(clock, [&] { return !(*robot)->Read().ok(); }, 1000));
  Status s = (*robot)->Reconnect();
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(fake.sessions(), 2);
  Settle(clock, fake);
  std::vector<Received> second;
  for (const auto& x : fake.received()) {
    if (x.session == 2) second.push_back(x);
  }
  const int open = Find(second, 0, [](const Packet& p) { return IsInt(p, Command::kOpen, 1); });
  ASSERT_GE(open, 0) << Describe(second);
  ASSERT_GT(second.size(), static_cast<size_t>(open + 2));
  EXPECT_TRUE(IsInt(second[open + 1].packet, Command::kVel, 0)) << Describe(second);
  EXPECT_TRUE(IsInt(second[open + 2].packet, Command::kRVel, 0));
  for (const auto& x : second) {
    EXPECT_FALSE(Is(x.packet, Command::kVel) && Arg(x.packet) != 0) << "old setpoint resumed";
  }
  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  EXPECT_NEAR(st->odometry.x, x_before, 0.05);  // continues from the last pose
  EXPECT_TRUE((*robot)->SetVelocity(0.1, 0.0).ok());
}

TEST(ArcosTcp, P3dxShSubclassUsesUnitDistConv) {
  FakeConfig config;
  config.subclass = "p3dx-sh";
  config.start_x_raw = 32700;
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  FakeRobot fake(FakeRobot::Link::kTcp, OnClock(clock, config));
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = ArcosRobot::Connect(fake.factory(), FastOptions(&clock));
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(clock, fake);
  EXPECT_DOUBLE_EQ((*robot)->factors().dist_mm_per_unit, 1.0);
  const double x0 = fake.x_mm();
  ASSERT_TRUE((*robot)->SetVelocity(0.4, 0.0).ok());
  clock.SleepFor(milliseconds(500));
  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  const double travel_mm = fake.x_mm() - x0;
  EXPECT_GT(travel_mm, 150.0);  // crossed the 15-bit wrap at 32767 units = mm
  EXPECT_NEAR(st->odometry.x * 1000.0, travel_mm, 25.0);
}

TEST(ArcosTcp, SimulatorThatHangsUpOnCloseIsReopened) {
  FakeConfig config;
  config.start_open = true;
  config.close_socket_on_close = true;  // as AMRISim does
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  FakeRobot fake(FakeRobot::Link::kTcp, OnClock(clock, config));
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = ArcosRobot::Connect(fake.factory(), FastOptions(&clock));
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(clock, fake);
  EXPECT_EQ(fake.sessions(), 2);
  EXPECT_TRUE((*robot)->Read().ok());
}

TEST(ArcosUrl, ParsesSerialAndTcpForms) {
  auto a = ParseArcosUrl("arcos:/dev/ttyS0");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->kind, ArcosUrl::Kind::kSerial);
  EXPECT_EQ(a->path, "/dev/ttyS0");
  EXPECT_EQ(a->baud, 9600);
  auto b = ParseArcosUrl("arcos:/dev/ttyUSB0@38400");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->path, "/dev/ttyUSB0");
  EXPECT_EQ(b->baud, 38400);
  auto c = ParseArcosUrl("arcos-tcp:127.0.0.1:8101");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->kind, ArcosUrl::Kind::kTcp);
  EXPECT_EQ(c->host, "127.0.0.1");
  EXPECT_EQ(c->port, 8101);
  auto d = ParseArcosUrl("arcos-tcp:[::1]:8102");
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->host, "::1");
  EXPECT_TRUE(IsArcosUrl("arcos:/dev/ttyS0"));
  EXPECT_FALSE(IsArcosUrl("sim"));
  for (const char* bad : {"arcos:", "arcos:/dev/ttyS0@4800", "arcos:/dev/ttyS0@fast",
                          "arcos-tcp:host", "arcos-tcp::8101", "arcos-tcp:h:0", "arcos-tcp:h:70000",
                          "arcos-tcp:h:81x", "serial:/dev/ttyS0", "sim"}) {
    auto r = ParseArcosUrl(bad);
    EXPECT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
  }
}

TEST(ArcosUrl, OpensTheFakeRobotOverTcp) {
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  FakeRobot fake(FakeRobot::Link::kTcp, OnClock(clock));
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = OpenArcosRobot(fake.url(), FastOptions(&clock));
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  Settle(clock, fake);
  EXPECT_NE((*robot)->Name().find("tcp 127.0.0.1"), std::string::npos);
  EXPECT_TRUE((*robot)->Read().ok());
  EXPECT_TRUE((*robot)->Stop().ok());
}

// The transport tests below use real sockets and real time: their timeouts only bound how long a
// failure may take to appear (it appears at once on loopback), so they are generous.
TEST(ArcosTransport, ClearErrorsForBadLinks) {
  auto not_tty = OpenSerial("/dev/null", 9600);
  EXPECT_EQ(not_tty.status().code(), StatusCode::kInvalidArgument);
  auto missing = OpenSerial("/dev/vmap-no-such-port", 9600);
  EXPECT_EQ(missing.status().code(), StatusCode::kIoError);
  EXPECT_NE(missing.status().message().find("/dev/vmap-no-such-port"), std::string::npos);
  EXPECT_EQ(OpenSerial("/dev/null", 1234).status().code(), StatusCode::kInvalidArgument);
  // A loopback port nobody listens on: bind an ephemeral port, close it, connect to it.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int port = BindLoopback(fd);
  ASSERT_GT(port, 0);
  ::close(fd);
  auto refused = ConnectTcp("127.0.0.1", port, 500);
  EXPECT_EQ(refused.status().code(), StatusCode::kIoError);
  EXPECT_NE(refused.status().message().find("cannot connect"), std::string::npos);
}

// A robot (or simulator) that closes with bytes unread, or whose host drops the link, sends a
// reset instead of an end of stream: read gives ECONNRESET, then writes give EPIPE. Both must read
// as the robot closing the link, the same as an orderly close. SO_LINGER {on, 0} makes the reset
// certain here; in the fake robot's drop it is a race.
TEST(ArcosTransport, PeerResetReadsAsTheRobotClosingTheLink) {
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(listener, 0);
  const int port = BindLoopback(listener);
  ASSERT_GT(port, 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  auto link = ConnectTcp("127.0.0.1", port, 1000);
  ASSERT_TRUE(link.ok()) << link.status().ToString();
  const int peer = ::accept(listener, nullptr, nullptr);
  ASSERT_GE(peer, 0);
  ::close(listener);
  const uint8_t unread[] = {0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00};
  ASSERT_TRUE((*link)->Write(unread, 500).ok());  // left unread by the peer
  const linger reset{1, 0};
  ASSERT_EQ(::setsockopt(peer, SOL_SOCKET, SO_LINGER, &reset, sizeof reset), 0);
  ::close(peer);
  uint8_t buffer[64];
  StatusOr<size_t> read = size_t{0};
  for (int i = 0; i < 50 && read.ok(); ++i) read = (*link)->Read(buffer, 100);
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), StatusCode::kIoError);
  EXPECT_NE(read.status().message().find("closed by the robot"), std::string::npos)
      << read.status().ToString();
  Status write = Status::Ok();
  for (int i = 0; i < 50 && write.ok(); ++i) write = (*link)->Write(unread, 100);
  ASSERT_FALSE(write.ok());
  EXPECT_EQ(write.code(), StatusCode::kIoError);
  EXPECT_NE(write.message().find("closed by the robot"), std::string::npos) << write.ToString();
}

TEST(ArcosOptions, Validate) {
  ArcosOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.refresh_ms = 500;  // the robot needs a packet at least every 500 ms
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.switch_to_baud = 12345;
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_FALSE(ArcosRobot::Connect(nullptr).ok());
}

// Runs against a real MobileSim/AMRISim when one listens on 127.0.0.1:8101; skipped otherwise.
// Real time: the simulator runs on the machine's clock.
TEST(ArcosSimulator, MobileSimOn8101WhenPresent) {
  auto probe = ConnectTcp("127.0.0.1", 8101, 200);
  if (!probe.ok()) GTEST_SKIP() << "no MobileSim/AMRISim on 127.0.0.1:8101";
  probe->reset();
  auto robot = ArcosRobot::Connect([] { return ConnectTcp("127.0.0.1", 8101, 1000); });
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  auto st = (*robot)->Read();
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  EXPECT_GT(st->battery_volts, 0.0);
  ASSERT_TRUE((*robot)->SetVelocity(0.0, 0.0).ok());
  EXPECT_TRUE((*robot)->Disconnect().ok());
}

}  // namespace
}  // namespace vmap::arcos
