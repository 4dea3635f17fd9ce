// The navd binary's robot-side commands end to end: `navd record --robot arcos-tcp:...` against
// the fake ARCOS robot on loopback TCP with a dir: camera and keys through a pipe on stdin, and
// `navd status` / `navd stop` against an operator socket served by the test.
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
#include <sstream>
#include <thread>

#include "libmap/daemon/operator_socket.h"
#include "libmap/io/calibration.h"
#include "libmap/ops/import.h"
#include "libmap/robot/arcos_fake_robot_test_util.h"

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

// Runs navd with `args`; `feed` gets the write end of its stdin and the pid (and must not close
// the pipe: Run does). Kills it after 20 s.
NavdRun RunNavd(const std::vector<std::string>& args, const fs::path& dir,
                const std::function<void(int stdin_fd, pid_t pid)>& feed = {}) {
  int in[2];
  EXPECT_EQ(::pipe(in), 0);
  const fs::path out = dir / "navd.out", err = dir / "navd.err";
  // Everything the child needs is prepared before fork: the fake robot's thread may hold the
  // allocator's lock at that moment.
  std::string exe = NAVD_PATH;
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
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (Clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "navd did not finish within 20 s";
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

}  // namespace
}  // namespace vmap
