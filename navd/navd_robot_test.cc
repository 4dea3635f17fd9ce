// The navd binary's robot-side commands end to end: `navd record --robot arcos-tcp:...` against
// the fake ARCOS robot on loopback TCP with a dir: camera and keys through a pipe on stdin,
// `navd status` / `navd stop` against an operator socket served by the test, and `navd run
// --robot` repeating a simulator teach run's route with the fake robot and the teach frames as
// the camera, then `mapctl inspect` listing the run.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "libmap/core/files.h"
#include "libmap/daemon/operator_socket.h"
#include "libmap/io/calibration.h"
#include "libmap/navigation/teach_fixture_test_util.h"
#include "libmap/ops/import.h"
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

struct NavdRun {
  int exit_code = -1;
  std::string out, err;
};

// Runs navd (or `exe`) with `args`; `feed` gets the write end of its stdin and the pid (and must
// not close the pipe: Run does). Kills it after `timeout_s`.
NavdRun RunNavd(const std::vector<std::string>& args, const fs::path& dir,
                const std::function<void(int stdin_fd, pid_t pid)>& feed = {}, int timeout_s = 20,
                std::string exe = NAVD_PATH) {
  int in[2];
  EXPECT_EQ(::pipe(in), 0);
  const fs::path out = dir / "navd.out", err = dir / "navd.err";
  // Everything the child needs is prepared before fork: the fake robot's thread may hold the
  // allocator's lock at that moment.
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  argv.push_back(exe.data());
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_path = out.string(), err_path = err.string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(in[0], 0);
    ::close(in[0]);
    ::close(in[1]);
    const int o = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(in[0]);
  if (feed) feed(in[1], pid);
  NavdRun run;
  int status = 0;
  const auto deadline = Clock::now() + std::chrono::seconds(timeout_s);
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (Clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << exe << " did not finish within " << timeout_s << " s";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::close(in[1]);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream o(out), e(err);
  std::stringstream so, se;
  so << o.rdbuf();
  se << e.rdbuf();
  run.out = so.str();
  run.err = se.str();
  return run;
}

int Arg(const arcos::Packet& p) {
  auto v = arcos::DecodeIntArgument(p.data);
  return v.ok() ? *v : -99999;
}
bool IsInt(const arcos::Packet& p, Command c, int value) {
  return p.id == static_cast<uint8_t>(c) && p.data.size() == 3 && Arg(p) == value;
}

class NavdRobotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("navd_robot_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "camera");
    for (int i = 0; i < 8; ++i) {
      cv::Mat image(48, 64, CV_8UC1, cv::Scalar(30));
      cv::circle(image, cv::Point(8 + 6 * i, 24), 6, cv::Scalar(200), cv::FILLED);
      ASSERT_TRUE(cv::imwrite((dir_ / "camera" / (std::to_string(i) + ".png")).string(), image));
    }
    ASSERT_TRUE(SaveCameraYaml(Camera{64, 48, 60, 60, 32, 24, {}, ""}, dir_ / "cam.yaml").ok());
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// The robot got VEL 0, RVEL 0, ENABLE 0 after its last non-zero VEL, and the link was closed.
void ExpectStoppedAtTheEnd(const FakeRobot& fake) {
  EXPECT_TRUE(fake.WaitForClose(1000));  // navd has exited; the fake may not have read CLOSE yet
  const auto r = fake.received();
  int last_moving = -1;
  for (size_t i = 0; i < r.size(); ++i) {
    if (r[i].packet.id == static_cast<uint8_t>(Command::kVel) && Arg(r[i].packet) != 0)
      last_moving = int(i);
  }
  ASSERT_GE(last_moving, 0) << "the robot never moved";
  bool vel = false, rvel = false, enable = false;
  for (size_t i = size_t(last_moving) + 1; i < r.size(); ++i) {
    vel = vel || IsInt(r[i].packet, Command::kVel, 0);
    rvel = rvel || IsInt(r[i].packet, Command::kRVel, 0);
    enable = enable || IsInt(r[i].packet, Command::kEnable, 0);
  }
  EXPECT_TRUE(vel && rvel && enable);
  EXPECT_TRUE(IsInt(r.back().packet, Command::kClose, 1));
}

TEST_F(NavdRobotTest, RecordWithTheFakeRobotAndKeysOnStdinImports) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  const NavdRun run = RunNavd(
      {"record", "--robot", fake.url(), "--camera", "dir:" + (dir_ / "camera").string() + "@20",
       "--calibration", (dir_ / "cam.yaml").string(), "--out", (dir_ / "teach").string(), "--json"},
      dir_, [](int fd, pid_t) {
        const std::string keys = "\x1b[A\x1b[A";
        ASSERT_EQ(::write(fd, keys.data(), keys.size()), ssize_t(keys.size()));
      });
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["frames"], 8);
  EXPECT_EQ(j["end"], "camera ended");
  EXPECT_NE(run.err.find("[info] recording to"), std::string::npos) << run.err;
  bool drove = false;
  for (const auto& x : fake.received()) drove = drove || IsInt(x.packet, Command::kVel, 120);
  EXPECT_TRUE(drove);
  ExpectStoppedAtTheEnd(fake);

  ImportOptions import;
  import.map_path = dir_ / "map.db";
  import.name = "teach";
  import.images_dir = dir_ / "teach" / "frames";
  import.odometry_file = dir_ / "teach" / "odometry.csv";
  import.camera_file = dir_ / "teach" / "camera.yaml";
  auto imported = RunImport(import);
  ASSERT_TRUE(imported.ok()) << imported.status().ToString();
  EXPECT_EQ(imported->frames, 8);
  EXPECT_EQ(imported->odometry_frames, 8);
}

TEST_F(NavdRobotTest, CtrlCStopsTheRobotAndKeepsTheRecording) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  const NavdRun run = RunNavd(
      {"record", "--robot", fake.url(), "--camera", "dir:" + (dir_ / "camera").string() + "@5",
       "--out", (dir_ / "teach").string(), "--json"},
      dir_, [](int fd, pid_t pid) {
        ASSERT_EQ(::write(fd, "w", 1), 1);
        std::this_thread::sleep_for(std::chrono::milliseconds(1200));
        ::kill(pid, SIGINT);
      });
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["end"], "signal");
  EXPECT_GE(j["frames"].get<int>(), 1);
  EXPECT_LT(j["frames"].get<int>(), 8);
  EXPECT_NE(run.err.find("stop: signal: received SIGINT"), std::string::npos) << run.err;
  ExpectStoppedAtTheEnd(fake);
  EXPECT_TRUE(fs::exists(dir_ / "teach" / "odometry.csv"));
}

TEST_F(NavdRobotTest, UsageErrorsNeverTouchTheRobot) {
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok());
  NavdRun run = RunNavd({"record", "--robot", fake.url(), "--camera",
                         "dir:" + (dir_ / "missing").string(), "--out", (dir_ / "teach").string()},
                        dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("missing: no such folder"), std::string::npos) << run.err;
  run = RunNavd({"record", "--out", (dir_ / "teach").string()}, dir_);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("give --sim WORLD.yaml"), std::string::npos) << run.err;
  run = RunNavd({"record", "--robot", fake.url(), "--camera", "dir:x", "--out", "o",
                 "--stop-distance", "near"},
                dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("--stop-distance: stop-distance: expected a number, got 'near'"),
            std::string::npos)
      << run.err;
  std::ofstream(dir_ / "navd.yaml") << "robot: none\n\ncamera-timeout-ms: soon\n";
  run = RunNavd({"record", "--config", (dir_ / "navd.yaml").string(), "--out", "o"}, dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("navd.yaml:3: camera-timeout-ms: expected a number"), std::string::npos)
      << run.err;
  EXPECT_EQ(fake.sessions(), 0);
}

TEST_F(NavdRobotTest, StatusAndStopTalkToTheOperatorSocket) {
  const fs::path socket = fs::path("/tmp") / ("navd_cli_" + std::to_string(::getpid()) + ".sock");
  OperatorMailbox mailbox;
  NavdStatus st;
  st.state = "paused";
  st.route = "corridor";
  st.prev_key = 4;
  st.next_key = 5;
  st.battery_volts = 12.6;
  st.last_stop_reason = "operator_pause";
  mailbox.Publish(st);
  auto server =
      OperatorServer::Start({socket}, [&](const OperatorRequest& r) { return mailbox.Handle(r); });
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  NavdRun run = RunNavd({"status", "--socket", socket.string()}, dir_);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("state: paused"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("I_P: 4  I_N: 5"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("last stop: operator_pause"), std::string::npos) << run.out;
  run = RunNavd({"status", "--socket", socket.string(), "--json"}, dir_);
  EXPECT_EQ(nlohmann::json::parse(run.out)["status"]["route"], "corridor");
  run = RunNavd({"stop", "--socket", socket.string()}, dir_);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  auto command = mailbox.commands().TryPop();
  ASSERT_TRUE(command.has_value());
  EXPECT_EQ(command->command, OperatorRequest::Command::kStop);
  (*server)->Stop();
  run = RunNavd({"pause", "--socket", socket.string()}, dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("is navd running?"), std::string::npos) << run.err;
}

// The teach run the navigation tests share (libmap/navigation/navigator_test.cc): the first 14 s
// of the room loop at 7.5 frames/s, 0.3 m/s, mapped with lines + points (route "teach").
testing::TeachSpec ShortRoom() {
  testing::TeachSpec s;
  s.world = "room";
  s.max_seconds = 14;
  return s;
}

TEST_F(NavdRobotTest, RunDrivesTheRouteToItsEndWithTheFakeRobot) {
  const testing::TeachMap teach = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLinesPoints);
  ASSERT_TRUE(fs::exists(teach.map));
  int64_t key_images = 0;
  {
    auto store = MapStore::Open(teach.map);
    ASSERT_TRUE(store.ok());
    auto route = (*store)->FindRoute("teach");
    ASSERT_TRUE(route.ok() && route->has_value());
    key_images = int64_t((*route)->keys.size());
  }
  ASSERT_GE(key_images, 3);
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok()) << fake.setup_error();
  const fs::path socket = fs::path("/tmp") / ("navd_run_" + std::to_string(::getpid()) + ".sock");
  // The camera replays every other teach frame (0.04 m apart: the teach ran at 0.3 m/s and 15
  // frames/s) at 10 frames/s while the robot drives at 0.5 m/s, then holds the last view for a
  // second, as a robot standing at the end would see it: the odometry keeps ahead of the images,
  // so the end-of-route rule (the last edge's length by odometry) is met before the frames run
  // out (the teach run was cut, so its last edge is short).
  const fs::path camera_dir = dir_ / "run_frames";
  fs::create_directories(camera_dir);
  auto teach_frames = ListFilesNatural(teach.recording / "frames", {".png"});
  ASSERT_TRUE(teach_frames.ok());
  const size_t n = teach_frames->size();
  for (size_t i = 0; i < n + 20; i += 2) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.png", i);
    fs::create_symlink((*teach_frames)[std::min(i, n - 1)], camera_dir / name);
  }
  std::optional<NavdStatus> running;
  const NavdRun run = RunNavd(
      {"run", "--robot", fake.url(), "--camera", "dir:" + camera_dir.string() + "@10",
       "--calibration", (teach.recording / "camera.yaml").string(), "--db", teach.map.string(),
       "--route", "teach", "--socket", socket.string(), "--cruise-speed", "0.5", "--turn-speed",
       "0.5", "--json"},
      dir_,
      [&](int, pid_t) {
        // `navd status` while it drives: state, route and I_P / I_N.
        const auto deadline = Clock::now() + std::chrono::seconds(30);
        while (Clock::now() < deadline) {
          auto reply = OperatorCall(socket, {OperatorRequest::Command::kStatus, ""}, 500);
          if (reply.ok()) {
            auto st = NavdStatus::FromJson(reply->value("status", nlohmann::json::object()));
            if (st.ok() && st->state == "running" && st->prev_key && st->v > 0) {
              running = *st;
              return;
            }
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
      },
      90);
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  const auto j = nlohmann::json::parse(run.out);
  ASSERT_EQ(j["runs"].size(), 1u) << run.out;
  const auto& r = j["runs"][0];
  EXPECT_EQ(r["result"], "success") << run.out;
  EXPECT_EQ(r["reason"], "end_of_route");
  EXPECT_EQ(r["route"], "teach");
  EXPECT_EQ(r["key_switches"].get<int64_t>(), key_images - 2) << run.out;
  const int64_t frames = r["frames"].get<int64_t>();
  EXPECT_GT(frames, 20);
  EXPECT_GT(r["distance_m"].get<double>(), 1.0);

  ASSERT_TRUE(running.has_value()) << "navd status never showed the run";
  EXPECT_EQ(running->route, "teach");
  EXPECT_TRUE(running->next_key.has_value());
  EXPECT_GT(running->battery_volts, 0.0);

  // Velocity packets at >= 2 Hz while it drove, then VEL 0, RVEL 0, ENABLE 0 and CLOSE (the
  // fake reads on its own thread: give it a moment for the last bytes navd wrote).
  EXPECT_TRUE(fake.WaitForClose(1000));
  std::vector<Clock::time_point> vel;
  Clock::time_point first_moving{}, last_moving{};
  for (const auto& x : fake.received()) {
    if (x.packet.id != static_cast<uint8_t>(Command::kVel)) continue;
    vel.push_back(x.when);
    if (Arg(x.packet) != 0) {
      if (first_moving == Clock::time_point{}) first_moving = x.when;
      last_moving = x.when;
    }
  }
  ASSERT_NE(first_moving, Clock::time_point{});
  int64_t during = 0;
  double longest_gap = 0.0;
  std::optional<Clock::time_point> previous;
  for (const auto& t : vel) {
    if (t < first_moving || t > last_moving) continue;
    ++during;
    if (previous)
      longest_gap = std::max(longest_gap, std::chrono::duration<double>(t - *previous).count());
    previous = t;
  }
  const double seconds = std::chrono::duration<double>(last_moving - first_moving).count();
  ASSERT_GT(seconds, 1.0);
  const double rate = double(during - 1) / seconds;
  std::printf(
      "navd run: %lld VEL packets in %.1f s of driving (%.1f Hz, longest gap %.3f s), "
      "%.1f commands/s from the loop\n",
      (long long)during, seconds, rate, longest_gap, r["command_rate_hz"].get<double>());
  EXPECT_GE(rate, 2.0);
  EXPECT_LT(longest_gap, 0.5);
  ExpectStoppedAtTheEnd(fake);

  // The run record beside the map: one frame line per frame, I_P moving through the key images.
  auto runs = ListRuns(teach.map);
  ASSERT_TRUE(runs.ok()) << runs.status().ToString();
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ((*runs)[0].result, "success");
  EXPECT_EQ((*runs)[0].reason, "end_of_route");
  EXPECT_EQ((*runs)[0].frames, frames);
  std::ifstream record((*runs)[0].path);
  std::set<int64_t> prev_keys;
  int64_t last_prev = -1;
  for (std::string line; std::getline(record, line);) {
    const auto x = nlohmann::json::parse(line);
    if (x["type"] == "frame" && !x["prev_key"].is_null()) {
      const int64_t p = x["prev_key"].get<int64_t>();
      EXPECT_GE(p, last_prev) << "I_P went back";
      last_prev = p;
      prev_keys.insert(p);
    }
  }
  // Every key image but the last is I_P on some frame, except those the navigator passes within
  // one frame when it catches up by odometry (after an odometry switch, or an image switch onto
  // an edge shorter than two frames of travel). The camera here replays the teach frames at a
  // fixed rate whatever the fake robot's odometry says, so the two disagree and whole stretches
  // can be passed that way (9 of 13 key images were I_P in one clean-clone run): at least half.
  EXPECT_LE(int64_t(prev_keys.size()), key_images - 1);
  EXPECT_GE(2 * int64_t(prev_keys.size()), key_images - 1);

  // mapctl inspect shows it.
  const NavdRun inspect =
      RunNavd({"inspect", teach.map.string(), "--json"}, dir_, {}, 20, MAPCTL_PATH);
  ASSERT_EQ(inspect.exit_code, 0) << inspect.err;
  const auto ij = nlohmann::json::parse(inspect.out);
  ASSERT_EQ(ij["runs"].size(), 1u);
  EXPECT_EQ(ij["runs"][0]["route"], "teach");
  EXPECT_EQ(ij["runs"][0]["result"], "success");
  EXPECT_EQ(ij["runs"][0]["frames"], frames);
  EXPECT_TRUE(fs::exists(ij["runs"][0]["file"].get<std::string>()));
  EXPECT_FALSE(ij["runs"][0]["end"].is_null());
  const NavdRun text = RunNavd({"inspect", teach.map.string()}, dir_, {}, 20, MAPCTL_PATH);
  EXPECT_NE(text.out.find("'teach': success (end_of_route)"), std::string::npos) << text.out;
}

TEST_F(NavdRobotTest, RunRefusesAWrongMapRouteOrCalibrationBeforeTouchingTheRobot) {
  const testing::TeachMap teach = testing::MakeTeachMap(ShortRoom(), KeyFamily::kLinesPoints);
  ASSERT_TRUE(fs::exists(teach.map));
  FakeRobot fake(FakeRobot::Link::kTcp, FakeConfig{});
  ASSERT_TRUE(fake.ok());
  const std::string camera = "dir:" + (teach.recording / "frames").string();
  const std::string socket = "/tmp/navd_refuse_" + std::to_string(::getpid()) + ".sock";
  NavdRun run = RunNavd({"run", "--db", teach.map.string(), "--route", "teach"}, dir_);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("give --sim WORLD.yaml"), std::string::npos) << run.err;
  run = RunNavd({"run", "--robot", fake.url(), "--camera", camera, "--db", teach.map.string(),
                 "--route", "teach", "--start-at", "2"},
                dir_);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--start-at needs --sim"), std::string::npos) << run.err;
  run = RunNavd({"run", "--robot", fake.url(), "--camera", camera, "--db",
                 (dir_ / "missing.db").string(), "--route", "teach", "--socket", socket},
                dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("missing.db"), std::string::npos) << run.err;
  run = RunNavd({"run", "--robot", fake.url(), "--camera", camera, "--db", teach.map.string(),
                 "--route", "nowhere", "--socket", socket},
                dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("nowhere"), std::string::npos) << run.err;
  // cam.yaml (SetUp) is a 64 x 48 camera: not the map's.
  run = RunNavd(
      {"run", "--robot", fake.url(), "--camera", camera, "--db", teach.map.string(), "--route",
       "teach", "--calibration", (dir_ / "cam.yaml").string(), "--socket", socket},
      dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("does not match the camera of route 'teach'"), std::string::npos)
      << run.err;
  // Without a calibration the frames must still be the map camera's size.
  run = RunNavd({"run", "--robot", fake.url(), "--camera", "dir:" + (dir_ / "camera").string(),
                 "--db", teach.map.string(), "--route", "teach", "--socket", socket},
                dir_);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("route 'teach'"), std::string::npos) << run.err;
  EXPECT_EQ(fake.sessions(), 0);
}

}  // namespace
}  // namespace vmap
