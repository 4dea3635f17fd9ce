// The navigation loop of `navd run` with a robot (RunNavigation) against the fake ARCOS robot on
// loopback TCP and a scripted camera replaying teach frames: what reaches the wire when the
// camera or the robot goes silent, the operator's pause / resume / stop, the published status
// and the run record.
#include "libmap/daemon/nav_run.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "libmap/core/files.h"
#include "libmap/daemon/operator_socket.h"
#include "libmap/navigation/teach_fixture_test_util.h"
#include "libmap/ops/inspect.h"
#include "libmap/robot/arcos_fake_robot_test_util.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;
using arcos::Command;
using arcos::testing::FakeConfig;
using arcos::testing::FakeRobot;
using Clock = std::chrono::steady_clock;

// The teach run the navigation tests share (libmap/navigation/navigator_test.cc): the first 14 s
// of the room loop at 7.5 frames/s, mapped with lines + points.
testing::TeachSpec ShortRoom() {
  testing::TeachSpec s;
  s.world = "room";
  s.max_seconds = 14;
  return s;
}

// A camera that delivers `frames` at `fps` (the first `deliver` of them), then nothing: every
// later Grab waits its whole timeout. `on_frame` is called before frame i is delivered.
class ScriptedCamera final : public FrameSource {
 public:
  ScriptedCamera(std::vector<cv::Mat> frames, double fps, size_t deliver,
                 std::function<void(size_t)> on_frame = {})
      : frames_(std::move(frames)),
        period_(1.0 / fps),
        deliver_(std::min(deliver, frames_.size())),
        on_frame_(std::move(on_frame)) {}
  std::string Name() const override { return "scripted"; }
  cv::Size size() const override { return frames_.front().size(); }
  StatusOr<Grabbed> Grab(int timeout_ms) override {
    const auto now = Clock::now();
    if (!started_) {
      started_ = true;
      start_ = now;
    }
    const auto deadline = now + std::chrono::milliseconds(timeout_ms);
    Grabbed g;
    if (next_ >= deliver_) {
      std::this_thread::sleep_until(deadline);
      return g;
    }
    const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(period_ * double(next_)));
    if (due > deadline) {
      std::this_thread::sleep_until(deadline);
      return g;
    }
    std::this_thread::sleep_until(due);
    if (on_frame_) on_frame_(next_);
    g.status = GrabStatus::kFrame;
    g.frame.image = frames_[next_];
    g.frame.index = int64_t(next_);
    g.frame.timestamp = std::chrono::duration<double>(Clock::now() - start_).count();
    ++next_;
    std::lock_guard lock(mutex_);
    last_delivery_ = Clock::now();
    return g;
  }
  void Close() override {}
  Clock::time_point last_delivery() const {
    std::lock_guard lock(mutex_);
    return last_delivery_;
  }

 private:
  const std::vector<cv::Mat> frames_;
  const double period_;
  const size_t deliver_;
  const std::function<void(size_t)> on_frame_;
  bool started_ = false;
  Clock::time_point start_;
  size_t next_ = 0;
  mutable std::mutex mutex_;
  Clock::time_point last_delivery_{};
};

int Arg(const arcos::Packet& p) {
  auto v = arcos::DecodeIntArgument(p.data);
  return v.ok() ? *v : -99999;
}
bool IsCommand(const arcos::Packet& p, Command c) { return p.id == static_cast<uint8_t>(c); }

// Log lines with the time they were logged.
struct LogLines {
  std::mutex mutex;
  std::vector<std::pair<Clock::time_point, std::string>> lines;
  LogFn fn() {
    return [this](LogLevel, const std::string& m) {
      std::lock_guard lock(mutex);
      lines.emplace_back(Clock::now(), m);
    };
  }
  std::optional<Clock::time_point> First(const std::string& needle) {
    std::lock_guard lock(mutex);
    for (const auto& [t, m] : lines) {
      if (m.find(needle) != std::string::npos) return t;
    }
    return std::nullopt;
  }
};

class NavRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    teach_ = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLinesPoints);
    ASSERT_TRUE(fs::exists(teach_.map));
    auto store = MapStore::Open(teach_.map);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    auto route = LoadNavRoute(**store, "teach");
    ASSERT_TRUE(route.ok()) << route.status().ToString();
    route_ = *route;
    auto files = ListFilesNatural(teach_.recording / "frames", {".png"});
    ASSERT_TRUE(files.ok());
    for (const auto& f : *files) frames_.push_back(cv::imread(f.string(), cv::IMREAD_UNCHANGED));
    ASSERT_FALSE(frames_.empty());
    options_.map_path = teach_.map;
    safety_.camera_timeout_s = 0.2;
  }

  std::unique_ptr<Robot> Connect(const FakeRobot& fake) {
    auto robot = OpenRobot(fake.url(), {});
    EXPECT_TRUE(robot.ok()) << robot.status().ToString();
    return robot.ok() ? std::move(*robot) : nullptr;
  }

  testing::TeachMap teach_;
  std::shared_ptr<const NavRoute> route_;
  std::vector<cv::Mat> frames_;
  NavRunOptions options_;
  SafetyOptions safety_;
};

// The first VEL 0 the fake received after `after`, following a VEL that moved the robot.
std::optional<Clock::time_point> FirstZeroVelAfter(const FakeRobot& fake, Clock::time_point after) {
  bool moving = false;
  for (const auto& r : fake.received()) {
    if (!IsCommand(r.packet, Command::kVel)) continue;
    if (Arg(r.packet) != 0) moving = true;
    if (moving && Arg(r.packet) == 0 && r.when >= after) return r.when;
  }
  return std::nullopt;
}

TEST_F(NavRunTest, ASilentCameraStopsTheRobotAndEndsTheRun) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = Connect(fake);
  ASSERT_TRUE(robot);
  ScriptedCamera camera(frames_, 10.0, 12);
  LogLines log;
  OperatorMailbox mailbox;
  DriveGuard guard(safety_, *robot, log.fn(), &mailbox, nullptr);
  options_.camera_lost_s = 0.8;
  auto result = RunNavigation(options_, route_, *robot, camera, guard, log.fn());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->frames, 12);
  EXPECT_EQ(result->result, "failed");
  EXPECT_EQ(result->reason, "camera_timeout");
  EXPECT_NE(result->detail.find("no camera frame for"), std::string::npos) << result->detail;
  // The supervisor stopped the robot after camera-timeout, long before the run gave up.
  ASSERT_FALSE(result->stops.empty());
  EXPECT_EQ(result->stops.front().reason, StopReason::kCameraTimeout);
  const auto stop_logged = log.First("stop: camera_timeout");
  ASSERT_TRUE(stop_logged.has_value());
  const double report_s =
      std::chrono::duration<double>(*stop_logged - camera.last_delivery()).count();
  const auto zero = FirstZeroVelAfter(fake, camera.last_delivery());
  ASSERT_TRUE(zero.has_value()) << "the robot was never stopped";
  const double stop_s = std::chrono::duration<double>(*zero - camera.last_delivery()).count();
  std::printf(
      "silent camera: stop reported %.3f s and VEL 0 on the wire %.3f s after the last frame\n",
      report_s, stop_s);
  EXPECT_LT(report_s, 1.0);
  EXPECT_LT(stop_s, 1.0);
  EXPECT_EQ(mailbox.status().last_stop_reason, "camera_timeout");
  EXPECT_EQ(mailbox.status().state, "stopped");
  // The run record says the same.
  auto runs = ListRuns(teach_.map);
  ASSERT_TRUE(runs.ok()) << runs.status().ToString();
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ((*runs)[0].result, "failed");
  EXPECT_EQ((*runs)[0].reason, "camera_timeout");
  EXPECT_EQ((*runs)[0].frames, 12);
  EXPECT_GE((*runs)[0].stops, 1);
}

TEST_F(NavRunTest, ASilentRobotEndsTheRunWithinASecond) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = Connect(fake);
  ASSERT_TRUE(robot);
  Clock::time_point silent_at{};
  ScriptedCamera camera(frames_, 10.0, frames_.size(), [&](size_t i) {
    if (i == 10) {
      silent_at = Clock::now();
      fake.GoSilent();
    }
  });
  LogLines log;
  DriveGuard guard(safety_, *robot, log.fn(), nullptr, nullptr);
  auto result = RunNavigation(options_, route_, *robot, camera, guard, log.fn());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ASSERT_NE(silent_at, Clock::time_point{}) << "the run ended before the robot went silent";
  EXPECT_EQ(result->result, "failed");
  EXPECT_EQ(result->reason, "robot_fault");
  EXPECT_FALSE(result->detail.empty());
  const auto stop_logged = log.First("stop: robot_fault");
  ASSERT_TRUE(stop_logged.has_value());
  const double report_s = std::chrono::duration<double>(*stop_logged - silent_at).count();
  std::printf("silent robot: the fault was reported %.3f s after the robot went silent\n",
              report_s);
  EXPECT_LT(report_s, 1.0);
  EXPECT_LT(result->frames, int64_t(frames_.size()));
  // The driver's own last words were zero velocities.
  const auto zero = FirstZeroVelAfter(fake, silent_at);
  ASSERT_TRUE(zero.has_value());
  EXPECT_LT(std::chrono::duration<double>(*zero - silent_at).count(), 1.0);
}

TEST_F(NavRunTest, TheOperatorPausesResumesAndStops) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = Connect(fake);
  ASSERT_TRUE(robot);
  OperatorMailbox mailbox;
  using C = OperatorRequest::Command;
  ScriptedCamera camera(frames_, 10.0, frames_.size(), [&](size_t i) {
    if (i == 4) mailbox.Handle({C::kPause, ""});
    if (i == 8) mailbox.Handle({C::kResume, ""});
    if (i == 14) mailbox.Handle({C::kStop, ""});
  });
  LogLines log;
  DriveGuard guard(safety_, *robot, log.fn(), &mailbox, nullptr);
  std::vector<NavRunFrame> seen;
  std::vector<NavdStatus> statuses;
  auto result =
      RunNavigation(options_, route_, *robot, camera, guard, log.fn(), [&](const NavRunFrame& f) {
        seen.push_back(f);
        statuses.push_back(mailbox.status());
      });
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->result, "stopped");
  EXPECT_EQ(result->reason, "operator_stop");
  ASSERT_GE(seen.size(), 14u);
  // Frames 0-3 drive, 4-7 are held still, from 8 on it drives again.
  for (size_t i = 0; i < 14; ++i) {
    const bool paused = i >= 4 && i < 8;
    EXPECT_EQ(seen[i].drive.holding, paused) << "frame " << i;
    if (paused) {
      EXPECT_EQ(seen[i].drive.v, 0.0) << "frame " << i;
      EXPECT_EQ(statuses[i].state, "paused") << "frame " << i;
    } else if (seen[i].step.state == NavState::kLocalized) {
      EXPECT_GT(seen[i].drive.v, 0.0) << "frame " << i;
      EXPECT_EQ(statuses[i].state, "running") << "frame " << i;
    }
    EXPECT_EQ(statuses[i].route, "teach");
    EXPECT_EQ(statuses[i].prev_key, seen[i].prev_key) << "frame " << i;
    EXPECT_EQ(statuses[i].next_key, seen[i].next_key) << "frame " << i;
  }
  EXPECT_EQ(seen[0].step.state, NavState::kLocalized) << seen[0].step.reason;
  EXPECT_EQ(mailbox.status().last_stop_reason, "operator_stop");
  // The record has a stop line for the pause and the stop, and one frame line per frame.
  std::ifstream in(result->log_path);
  int pause_lines = 0, stop_lines = 0, frame_lines = 0, held_lines = 0;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j["type"] == "stop") {
      pause_lines += j["reason"] == "operator_pause";
      stop_lines += j["reason"] == "operator_stop";
    }
    if (j["type"] == "frame") {
      ++frame_lines;
      held_lines += j["held"].get<bool>();
    }
  }
  EXPECT_EQ(pause_lines, 1);
  EXPECT_EQ(stop_lines, 1);
  EXPECT_EQ(frame_lines, int(result->frames));
  EXPECT_EQ(held_lines, 5);  // frames 4-7 paused, and frame 14, on which the stop came
}

TEST_F(NavRunTest, ACameraOfAnotherSizeIsRefusedBeforeAnythingMoves) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  auto robot = Connect(fake);
  ASSERT_TRUE(robot);
  std::vector<cv::Mat> small = {cv::Mat(48, 64, CV_8UC1, cv::Scalar(90))};
  ScriptedCamera camera(small, 10.0, 1);
  DriveGuard guard(safety_, *robot, {}, nullptr, nullptr);
  auto result = RunNavigation(options_, route_, *robot, camera, guard, {});
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("route 'teach'"), std::string::npos)
      << result.status().message();
  for (const auto& r : fake.received()) {
    if (IsCommand(r.packet, Command::kVel)) {
      EXPECT_EQ(Arg(r.packet), 0);
    }
  }
  EXPECT_FALSE(fs::exists(RunsDirFor(teach_.map)));
}

// RunNavCommand in serve mode: a run, then the operator's `run ROUTE` over the socket (an
// unknown route is logged and skipped), the status between runs, and SIGTERM ending the daemon
// with the robot stopped and disconnected.
TEST_F(NavRunTest, ServeModeRunsWhatTheOperatorAsksForUntilASignal) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  const fs::path dir = teach_.map.parent_path() / "few";
  fs::create_directories(dir);
  for (int i = 0; i < 5; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    fs::copy_file(teach_.recording / "frames" / name, dir / name,
                  fs::copy_options::overwrite_existing);
  }
  NavdConfig config;
  config.robot = fake.url();
  config.camera = "dir:" + dir.string() + "@10";
  config.db = teach_.map.string();
  config.route = "teach";
  config.serve = true;
  config.socket = "/tmp/navd_serve_" + std::to_string(::getpid()) + ".sock";
  LogLines log;
  std::atomic<int> signal{0};
  StatusOr<NavCommandResult> result = Internal("not run");
  std::thread daemon([&] { result = RunNavCommand(config, {}, {}, &signal, log.fn()); });
  auto status = [&]() -> std::optional<NavdStatus> {
    auto reply = OperatorCall(config.socket, {OperatorRequest::Command::kStatus, ""}, 500);
    if (!reply.ok()) return std::nullopt;
    auto st = NavdStatus::FromJson(reply->value("status", nlohmann::json::object()));
    return st.ok() ? std::optional<NavdStatus>(*st) : std::nullopt;
  };
  auto wait_for = [&](const std::function<bool()>& done) {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < deadline && !done())
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return done();
  };
  // The first run ends when the five frames are used up; navd stays up, robot stopped.
  EXPECT_TRUE(wait_for([&] { return log.First("run of route 'teach'").has_value(); }));
  EXPECT_TRUE(wait_for([&] {
    auto st = status();
    return st && st->state == "stopped" && st->v == 0.0;
  }));
  EXPECT_TRUE(OperatorCall(config.socket, {OperatorRequest::Command::kRun, "nowhere"}).ok());
  EXPECT_TRUE(wait_for([&] { return log.First("run nowhere:").has_value(); }));
  EXPECT_TRUE(OperatorCall(config.socket, {OperatorRequest::Command::kRun, "teach"}).ok());
  EXPECT_TRUE(wait_for([&] {
    std::lock_guard lock(log.mutex);
    int runs = 0;
    for (const auto& [t, m] : log.lines)
      runs += m.find("run of route 'teach'") != std::string::npos;
    return runs == 2;
  }));
  signal = SIGTERM;
  daemon.join();
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(result->signalled);
  ASSERT_EQ(result->runs.size(), 2u);
  for (const auto& run : result->runs) {
    EXPECT_EQ(run.route, "teach");
    EXPECT_EQ(run.frames, 5);
    EXPECT_EQ(run.result, "failed");
    EXPECT_NE(run.detail.find("ended after 5 frames"), std::string::npos) << run.detail;
  }
  EXPECT_FALSE(fs::exists(config.socket));
  auto runs = ListRuns(teach_.map);
  ASSERT_TRUE(runs.ok());
  EXPECT_EQ(runs->size(), 2u);
  // Disconnected: the last packet is CLOSE.
  EXPECT_TRUE(fake.WaitForClose(1000));
}

}  // namespace
}  // namespace vmap
