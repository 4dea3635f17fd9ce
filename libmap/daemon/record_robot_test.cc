// navd record with a robot: the fake ARCOS robot on loopback TCP, a dir: camera of generated
// images, keys scripted through a pipe (as a terminal would send them) or injected.
#include "libmap/daemon/record_robot.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "libmap/daemon/map_camera.h"
#include "libmap/daemon/robot_factory.h"
#include "libmap/io/calibration.h"
#include "libmap/ops/import.h"
#include "libmap/robot/arcos_fake_robot_test_util.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;
using arcos::Command;
using arcos::Packet;
using arcos::testing::FakeConfig;
using arcos::testing::FakeRobot;
using Clock = std::chrono::steady_clock;

arcos::ArcosOptions FastArcos() {
  arcos::ArcosOptions o;
  o.sync_reply_timeout_ms = 300;
  o.max_sync_misses = 3;
  o.first_sip_timeout_ms = 1000;
  return o;
}

int Arg(const Packet& p) {
  auto v = arcos::DecodeIntArgument(p.data);
  return v.ok() ? *v : -99999;
}
bool IsInt(const Packet& p, Command c, int value) {
  return p.id == static_cast<uint8_t>(c) && p.data.size() == 3 && Arg(p) == value;
}
bool IsCmd(const Packet& p, Command c) { return p.id == static_cast<uint8_t>(c); }

// Index of the last VEL with a non-zero argument, or -1.
int LastMoving(const std::vector<FakeRobot::Received>& r) {
  int last = -1;
  for (size_t i = 0; i < r.size(); ++i) {
    if (IsCmd(r[i].packet, Command::kVel) && Arg(r[i].packet) != 0) last = static_cast<int>(i);
  }
  return last;
}
// VEL 0, RVEL 0 and ENABLE 0 all arrived after index `from`.
bool StoppedAfter(const std::vector<FakeRobot::Received>& r, int from) {
  bool vel = false, rvel = false, enable = false;
  for (size_t i = static_cast<size_t>(from + 1); i < r.size(); ++i) {
    vel = vel || IsInt(r[i].packet, Command::kVel, 0);
    rvel = rvel || IsInt(r[i].packet, Command::kRVel, 0);
    enable = enable || IsInt(r[i].packet, Command::kEnable, 0);
  }
  return vel && rvel && enable;
}

// Teleop events handed out on chosen Poll calls.
class ScriptedTeleop final : public TeleopInput {
 public:
  explicit ScriptedTeleop(std::vector<std::pair<int, TeleopKey>> script)
      : script_(std::move(script)) {}
  StatusOr<std::vector<TeleopEvent>> Poll(int) override {
    std::vector<TeleopEvent> out;
    for (const auto& [call, key] : script_) {
      if (call == calls_) {
        TeleopEvent e;
        e.key = key;
        out.push_back(e);
      }
    }
    ++calls_;
    return out;
  }
  std::string Describe() const override { return "script"; }

 private:
  std::vector<std::pair<int, TeleopKey>> script_;
  int calls_ = 0;
};

// Delivers the first `frames` frames of a source, then nothing (a camera that died).
class DyingCamera final : public FrameSource {
 public:
  DyingCamera(std::unique_ptr<FrameSource> inner, int frames)
      : inner_(std::move(inner)), left_(frames) {}
  std::string Name() const override { return "dying camera"; }
  cv::Size size() const override { return inner_->size(); }
  StatusOr<Grabbed> Grab(int timeout_ms) override {
    if (left_ > 0) {
      --left_;
      auto g = inner_->Grab(timeout_ms);
      if (g.ok() && g->status == GrabStatus::kFrame) last_frame_ = Clock::now();
      return g;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
    return Grabbed{};
  }
  void Close() override { inner_->Close(); }
  Clock::time_point last_frame_{};

 private:
  std::unique_ptr<FrameSource> inner_;
  int left_;
};

class RecordRobotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_record_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "camera");
    for (int i = 0; i < 8; ++i) {
      cv::Mat image(48, 64, CV_8UC1, cv::Scalar(40));
      cv::rectangle(image, cv::Rect(4 + 5 * i, 10, 12, 20), cv::Scalar(220), cv::FILLED);
      ASSERT_TRUE(
          cv::imwrite((dir_ / "camera" / ("img" + std::to_string(i) + ".png")).string(), image));
    }
    calibration_ = Camera{64, 48, 60, 60, 32, 24, {}, "test camera"};
    ASSERT_TRUE(SaveCameraYaml(calibration_, dir_ / "cam.yaml").ok());
    fake_ = std::make_unique<FakeRobot>(FakeRobot::Link::kTcp, FakeConfig{});
    ASSERT_TRUE(fake_->ok()) << fake_->setup_error();
  }
  void TearDown() override {
    fake_.reset();
    fs::remove_all(dir_);
  }
  LogFn Collect() {
    return [this](LogLevel level, const std::string& m) {
      log_.push_back(std::string(LogLevelName(level)) + " " + m);
    };
  }
  bool Logged(const std::string& text) const {
    for (const auto& l : log_) {
      if (l.find(text) != std::string::npos) return true;
    }
    return false;
  }

  fs::path dir_;
  Camera calibration_;
  std::unique_ptr<FakeRobot> fake_;
  std::vector<std::string> log_;
};

TEST_F(RecordRobotTest, KeysThroughAPipeRecordAnImportableTeachRun) {
  int keys[2];
  ASSERT_EQ(::pipe(keys), 0);
  const std::string up_up = "\x1b[A\x1b[A";  // two arrow-up presses: 2/5 of 0.3 m/s
  ASSERT_EQ(::write(keys[1], up_up.data(), up_up.size()), static_cast<ssize_t>(up_up.size()));
  auto teleop = OpenTeleop({keys[0], ""});
  ASSERT_TRUE(teleop.ok()) << teleop.status().ToString();
  EXPECT_EQ((*teleop)->Describe(), "keyboard (pipe)");

  NavdConfig config;
  config.robot = fake_->url();  // arcos-tcp:127.0.0.1:PORT
  config.camera = "dir:" + (dir_ / "camera").string() + "@20";
  config.calibration = (dir_ / "cam.yaml").string();
  config.out = (dir_ / "teach").string();
  RobotFactoryOptions robot_options;
  robot_options.arcos = FastArcos();
  std::atomic<int> signal{0};
  int progress_calls = 0;
  auto result = RunRecordCommand(config, {}, robot_options, teleop->get(), &signal, Collect(),
                                 [&](int64_t, double, double, double) { ++progress_calls; });
  ::close(keys[1]);
  ::close(keys[0]);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->frames, 8);
  EXPECT_EQ(result->end, "camera ended");
  EXPECT_EQ(progress_calls, 8);
  EXPECT_GT(result->seconds, 0.3);  // 7 periods of 50 ms
  EXPECT_TRUE(result->stops.empty());

  // The robot was driven at 0.12 m/s, then stopped and disabled, then the link closed. CLOSE is
  // on the wire when RunRecordCommand returns, but the fake's thread may not have read it yet.
  EXPECT_TRUE(fake_->WaitForClose(1000));
  auto r = fake_->received();
  bool drove = false;
  for (const auto& x : r) drove = drove || IsInt(x.packet, Command::kVel, 120);
  EXPECT_TRUE(drove);
  const int last_moving = LastMoving(r);
  ASSERT_GE(last_moving, 0);
  EXPECT_TRUE(StoppedAfter(r, last_moving));
  EXPECT_TRUE(IsInt(r.back().packet, Command::kClose, 1));
  EXPECT_GT(fake_->x_mm(), 5.0);

  // The folder is in the import format and imports.
  const fs::path teach = dir_ / "teach";
  EXPECT_TRUE(fs::exists(teach / "frames" / "000000.png"));
  EXPECT_TRUE(fs::exists(teach / "frames" / "000007.png"));
  auto rows = LoadOdometryCsv(teach / "odometry.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 8u);
  EXPECT_GT(rows->back().pose.x, rows->front().pose.x);  // it moved forward
  EXPECT_GT(*rows->back().timestamp, *rows->front().timestamp);
  ImportOptions import;
  import.map_path = dir_ / "map.db";
  import.name = "teach";
  import.images_dir = teach / "frames";
  import.odometry_file = teach / "odometry.csv";
  import.camera_file = teach / "camera.yaml";
  auto imported = RunImport(import);
  ASSERT_TRUE(imported.ok()) << imported.status().ToString();
  EXPECT_EQ(imported->frames, 8);
  EXPECT_EQ(imported->odometry_frames, 8);
  EXPECT_EQ(imported->width, 64);

  // The calibration given to navd must be the map's: the same one passes, another is refused.
  auto store = MapStore::Open(dir_ / "map.db");
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  RouteRecord route;
  route.name = "teach";
  route.family = "lines";
  route.sequence = imported->sequence;
  ASSERT_TRUE((*store)->PutRoute(route).ok());
  auto same = LoadCalibrationForRoute(dir_ / "cam.yaml", **store, "teach");
  EXPECT_TRUE(same.ok()) << same.status().ToString();
  Camera other = calibration_;
  other.fx = 75;
  ASSERT_TRUE(SaveCameraYaml(other, dir_ / "other.yaml").ok());
  auto refused = LoadCalibrationForRoute(dir_ / "other.yaml", **store, "teach");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find(
                "other.yaml does not match the camera of route 'teach' in map"),
            std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("fx 75 vs 60"), std::string::npos)
      << refused.status().message();
  auto no_route = LoadCalibrationForRoute(dir_ / "cam.yaml", **store, "nope");
  ASSERT_FALSE(no_route.ok());
  EXPECT_EQ(no_route.status().code(), StatusCode::kNotFound);

  // A second recording into the same folder needs --force.
  config.force = false;
  auto again = RunRecordCommand(config, {}, robot_options, nullptr, &signal, Collect());
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(again.status().message().find("--force"), std::string::npos);
}

TEST_F(RecordRobotTest, LostCameraStopsTheRobotAndKeepsTheFrames) {
  RobotFactoryOptions robot_options;
  robot_options.arcos = FastArcos();
  auto robot = OpenRobot(fake_->url(), robot_options);
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  auto inner = OpenDirSource((dir_ / "camera").string(), 20);
  ASSERT_TRUE(inner.ok());
  DyingCamera camera(std::move(*inner), 3);
  ScriptedTeleop teleop({{0, TeleopKey::kUp}, {0, TeleopKey::kUp}, {0, TeleopKey::kUp}});
  RecordRobotOptions o;
  o.out_dir = dir_ / "teach";
  o.calibration = calibration_;
  o.calibration_origin = "cam.yaml";
  auto result = RunRecordRobot(o, **robot, camera, &teleop, nullptr, Collect());
  const auto returned = Clock::now();
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("camera_timeout"), std::string::npos)
      << result.status().message();
  EXPECT_NE(result.status().message().find("3 frames kept"), std::string::npos)
      << result.status().message();
  EXPECT_TRUE(Logged("warn stop: camera_timeout: no camera frame for"));
  // The robot was stopped well within a second of the last frame.
  EXPECT_LT(returned - camera.last_frame_, std::chrono::milliseconds(1000));
  ASSERT_TRUE(fake_->received().size() > 0);
  // Wait for the stop packets to arrive (they are on the wire already).
  const auto until = Clock::now() + std::chrono::milliseconds(500);
  while (Clock::now() < until && !StoppedAfter(fake_->received(), LastMoving(fake_->received()))) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  auto r = fake_->received();
  const int last_moving = LastMoving(r);
  ASSERT_GE(last_moving, 0) << "the robot never moved";
  EXPECT_TRUE(IsInt(r[last_moving].packet, Command::kVel, 180));
  EXPECT_TRUE(StoppedAfter(r, last_moving));
  auto rows = LoadOdometryCsv(dir_ / "teach" / "odometry.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  EXPECT_EQ(rows->size(), 3u);
  EXPECT_TRUE(fs::exists(dir_ / "teach" / "camera.yaml"));
}

TEST_F(RecordRobotTest, SignalAndQuitKeyEndTheRecordingWithTheRobotStopped) {
  RobotFactoryOptions robot_options;
  robot_options.arcos = FastArcos();
  auto robot = OpenRobot(fake_->url(), robot_options);
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  {
    auto camera = OpenDirSource((dir_ / "camera").string(), 50, /*loop=*/true);
    ASSERT_TRUE(camera.ok());
    ScriptedTeleop teleop({{0, TeleopKey::kUp}});
    std::atomic<int> signal{0};
    std::thread sender([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      signal.store(SIGINT);
    });
    RecordRobotOptions o;
    o.out_dir = dir_ / "a";
    auto result = RunRecordRobot(o, **robot, **camera, &teleop, &signal, Collect());
    sender.join();
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_EQ(result->end, "signal");
    EXPECT_GE(result->frames, 5);
    ASSERT_FALSE(result->stops.empty());
    EXPECT_EQ(result->stops.back().ToString(), "stop: signal: received SIGINT");
    EXPECT_FALSE(fs::exists(dir_ / "a" / "camera.yaml"));  // no calibration given
    EXPECT_TRUE(fs::exists(dir_ / "a" / "odometry.csv"));
  }
  {
    auto camera = OpenDirSource((dir_ / "camera").string(), 50, /*loop=*/true);
    ASSERT_TRUE(camera.ok());
    ScriptedTeleop teleop({{0, TeleopKey::kUp}, {6, TeleopKey::kQuit}});
    RecordRobotOptions o;
    o.out_dir = dir_ / "b";
    auto result = RunRecordRobot(o, **robot, **camera, &teleop, nullptr, Collect());
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_EQ(result->end, "operator");
  }
  const auto until = Clock::now() + std::chrono::milliseconds(500);
  while (Clock::now() < until && !StoppedAfter(fake_->received(), LastMoving(fake_->received()))) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  auto r = fake_->received();
  ASSERT_GE(LastMoving(r), 0);
  EXPECT_TRUE(StoppedAfter(r, LastMoving(r)));
}

TEST_F(RecordRobotTest, CalibrationOfAnotherSizeIsRefusedBeforeAnythingMoves) {
  RobotFactoryOptions robot_options;
  robot_options.arcos = FastArcos();
  auto robot = OpenRobot(fake_->url(), robot_options);
  ASSERT_TRUE(robot.ok());
  auto camera = OpenDirSource((dir_ / "camera").string(), 20);
  ASSERT_TRUE(camera.ok());
  ScriptedTeleop teleop({{0, TeleopKey::kUp}});
  RecordRobotOptions o;
  o.out_dir = dir_ / "teach";
  o.calibration = Camera{640, 480, 520, 520, 320, 240, {}, ""};
  o.calibration_origin = "pike.yaml";
  auto result = RunRecordRobot(o, **robot, **camera, &teleop, nullptr, Collect());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("calibration pike.yaml is for 640x480 images but dir:"),
            std::string::npos)
      << result.status().message();
  EXPECT_EQ(LastMoving(fake_->received()), -1);
  EXPECT_FALSE(fs::exists(dir_ / "teach"));
}

TEST(RobotFactoryTest, UrlsAndDryRun) {
  auto bad = OpenRobot("serial:/dev/ttyS0", {});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("arcos-tcp:HOST:PORT, sim or none"), std::string::npos);
  auto sim = OpenRobot("sim", {});
  ASSERT_FALSE(sim.ok());
  EXPECT_EQ(sim.status().code(), StatusCode::kNotSupported);
  std::vector<std::string> lines;
  RobotFactoryOptions o;
  o.log = [&](LogLevel, const std::string& m) { lines.push_back(m); };
  auto none = OpenRobot("none", o);
  ASSERT_TRUE(none.ok());
  ASSERT_TRUE((*none)->SetVelocity(0.2, 0.1).ok());
  ASSERT_TRUE((*none)->SetVelocity(0.2, 0.1).ok());  // unchanged: not logged again
  ASSERT_TRUE((*none)->SetVelocity(5.0, 0.0).ok());  // clamped to 0.75
  ASSERT_TRUE((*none)->Stop().ok());
  EXPECT_EQ(lines, (std::vector<std::string>{"dry run: v 0.200 m/s, omega 0.100 rad/s",
                                             "dry run: v 0.750 m/s, omega 0.000 rad/s",
                                             "dry run: stop (motors disabled)"}));
  auto st = (*none)->Read();
  ASSERT_TRUE(st.ok());
  EXPECT_FALSE(st->motors_enabled);
  EXPECT_EQ(st->sonar_mm[3], kSonarNoEchoMm);
  bool hooked = false;
  o.sim_factory = [&](std::string_view) -> StatusOr<std::unique_ptr<Robot>> {
    hooked = true;
    return std::unique_ptr<Robot>(std::make_unique<DryRunRobot>(RobotLimits{}, LogFn{}));
  };
  EXPECT_TRUE(OpenRobot("sim", o).ok());
  EXPECT_TRUE(hooked);
}

}  // namespace
}  // namespace vmap
