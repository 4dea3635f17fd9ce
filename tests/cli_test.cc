// Integration tests of the command-line tools: run the built mapctl and navd as a user would and
// check exit codes, output, and the map file on disk.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/store/map_store.h"
#include "tests/support/synthetic.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;  // -1 when killed by a signal
  int signal = 0;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  auto b = ReadFileBytes(p);
  return b.ok() ? *b : std::string();
}

// Runs `argv` with stdout/stderr captured in files under `dir`.
RunResult RunCommand(const fs::path& dir, const std::vector<std::string>& argv) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(o, 1);
    dup2(e, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  RunResult r;
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    map_ = (dir_ / "map.db").string();
  }
  RunResult Mapctl(std::vector<std::string> args) {
    args.insert(args.begin(), MAPCTL_PATH);
    return RunCommand(dir_, args);
  }
  std::string Seq(const std::string& name, int frames, int w = 160, int h = 120) {
    testing::SyntheticOptions so;
    so.frames = frames;
    so.width = w;
    so.height = h;
    testing::WriteSyntheticSequence(dir_ / name, so);
    return (dir_ / name).string();
  }
  std::string Hash() const { return Sha256Hex(*ReadFileBytes(map_)); }

  fs::path dir_;
  std::string map_;
};

TEST_F(CliTest, HelpDescribesEveryOption) {
  auto r = Mapctl({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"import", "inspect", "check", "--quiet", "--version"}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  }
  r = Mapctl({"import", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--name", "--images", "--video", "--camera", "--odometry", "--every", "--max-frames",
                        "--replace", "--reference", "--json"}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  }
  EXPECT_EQ(Mapctl({"inspect", "--help"}).exit_code, 0);
  EXPECT_EQ(Mapctl({"check", "--help"}).exit_code, 0);
  auto v = Mapctl({"--version"});
  EXPECT_NE(v.out.find("schema version"), std::string::npos);
  auto navd = RunCommand(dir_, {NAVD_PATH, "--help"});
  EXPECT_EQ(navd.exit_code, 0);
  EXPECT_NE(navd.out.find("navd"), std::string::npos);
  EXPECT_EQ(RunCommand(dir_, {NAVD_PATH, "--version"}).exit_code, 0);
}

TEST_F(CliTest, UsageErrorsExitTwo) {
  EXPECT_EQ(Mapctl({}).exit_code, 2);
  EXPECT_EQ(Mapctl({"import", map_}).exit_code, 2);  // --name missing
  EXPECT_EQ(Mapctl({"import", map_, "--name", "x", "--images", "a", "--video", "b"}).exit_code, 2);
  EXPECT_EQ(Mapctl({"frobnicate"}).exit_code, 2);
}

TEST_F(CliTest, ImportInspectCheckJson) {
  const std::string seq = Seq("run", 8);
  auto r = Mapctl({"import", map_, "--name", "hall", "--images", seq + "/frames", "--camera", seq + "/camera.yaml",
                   "--odometry", seq + "/odometry.csv", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 8);
  EXPECT_EQ(j["odometry_frames"], 8);
  r = Mapctl({"inspect", map_, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["schema_version"], LatestSchemaVersion());
  ASSERT_EQ(j["sequences"].size(), 1u);
  EXPECT_EQ(j["sequences"][0]["name"], "hall");
  EXPECT_EQ(j["sequences"][0]["frames"], 8);
  EXPECT_EQ(j["sequences"][0]["odometry_frames"], 8);
  for (const char* k : {"fx", "fy", "cx", "cy", "width", "height"}) EXPECT_TRUE(j["sequences"][0]["camera"].contains(k));
  r = Mapctl({"inspect", map_});
  EXPECT_NE(r.out.find("sequence 'hall'"), std::string::npos);
  EXPECT_NE(r.out.find("8 of 8 frames"), std::string::npos);
  r = Mapctl({"check", map_});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("ok"), std::string::npos);
  // Plain progress lines when stderr is not a terminal; none with --quiet.
  r = Mapctl({"import", map_, "--name", "again", "--images", seq + "/frames"});
  EXPECT_NE(r.err.find("import: 8/8 frames (100%"), std::string::npos) << r.err;
  r = Mapctl({"-q", "import", map_, "--name", "quiet", "--images", seq + "/frames"});
  EXPECT_EQ(r.err, "");
}

TEST_F(CliTest, ErrorsNameTheFile) {
  const std::string seq = Seq("run", 4);
  auto r = Mapctl({"import", map_, "--name", "x", "--images", seq + "/nope"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(seq + "/nope"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(map_));
  r = Mapctl({"inspect", map_});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no such map"), std::string::npos);
  r = Mapctl({"import", map_, "--name", "x", "--images", seq + "/frames", "--json", "--odometry", seq + "/camera.yaml"});
  EXPECT_EQ(r.exit_code, 1);
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["ok"], false);
  EXPECT_NE(j["error"].get<std::string>().find("camera.yaml:1"), std::string::npos);
}

TEST_F(CliTest, DamagedDatabasesGiveCleanErrors) {
  const std::string seq = Seq("run", 30, 320, 240);
  ASSERT_EQ(Mapctl({"import", map_, "--name", "hall", "--images", seq + "/frames"}).exit_code, 0);
  const std::string good = *ReadFileBytes(map_);
  struct Damage {
    const char* what;
    std::string bytes;
  };
  std::vector<Damage> damages;
  damages.push_back({"truncated to half", good.substr(0, good.size() / 2)});
  damages.push_back({"truncated to 50 bytes", good.substr(0, 50)});
  std::string header = good;
  for (int i = 16; i < 100; ++i) header[size_t(i)] = char(0xff);
  damages.push_back({"header overwritten", header});
  std::string flipped = good;
  for (size_t i = 4096; i < flipped.size(); i += 509) flipped[i] = char(~flipped[i]);
  damages.push_back({"bytes flipped throughout", flipped});
  std::string blob = good;  // a byte in the middle of the image data
  blob[blob.size() * 3 / 4] = char(blob[blob.size() * 3 / 4] ^ 1);
  damages.push_back({"one image byte flipped", blob});
  for (const auto& d : damages) {
    { std::ofstream(map_, std::ios::binary | std::ios::trunc) << d.bytes; }
    auto check = Mapctl({"check", map_});
    EXPECT_EQ(check.signal, 0) << d.what << ": crashed";
    EXPECT_TRUE(check.exit_code == 1 || check.exit_code == 3) << d.what << ": exit " << check.exit_code << "\n" << check.out;
    EXPECT_TRUE(check.err.find(map_) != std::string::npos || check.out.find("problem") != std::string::npos)
        << d.what << ": " << check.err << check.out;
    auto inspect = Mapctl({"inspect", map_});
    EXPECT_EQ(inspect.signal, 0) << d.what << ": crashed";
    fs::remove(map_ + "-wal");
    fs::remove(map_ + "-shm");
  }
}

TEST_F(CliTest, NewerSchemaRefused) {
  const std::string seq = Seq("run", 2);
  ASSERT_EQ(Mapctl({"import", map_, "--name", "hall", "--images", seq + "/frames"}).exit_code, 0);
  std::string bytes = *ReadFileBytes(map_);
  bytes[60] = 0; bytes[61] = 0; bytes[62] = 0; bytes[63] = 99;  // user_version, big-endian at offset 60
  { std::ofstream(map_, std::ios::binary | std::ios::trunc) << bytes; }
  const std::string before = Hash();
  auto r = Mapctl({"import", map_, "--name", "more", "--images", seq + "/frames"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("schema version 99"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("supports schema versions up to " + std::to_string(LatestSchemaVersion())), std::string::npos)
      << r.err;
  EXPECT_EQ(Hash(), before);
}

// Starts `mapctl import` on a long sequence at low priority, waits for its first progress line
// and sends `sig`. Returns the child's wait status.
int InterruptImport(const std::vector<std::string>& argv, int sig) {
  int pipe_fds[2];
  EXPECT_EQ(pipe(pipe_fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    setpriority(PRIO_PROCESS, 0, 19);  // the parent must win the race to interrupt it
    dup2(pipe_fds[1], 2);
    close(pipe_fds[0]);
    const int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  close(pipe_fds[1]);
  std::string seen;
  char buf[256];
  while (seen.find("import: ") == std::string::npos) {
    const ssize_t n = read(pipe_fds[0], buf, sizeof buf);
    if (n <= 0) break;
    seen.append(buf, size_t(n));
  }
  kill(pid, sig);
  // Keep reading until the child is gone: closing the pipe now would kill it with SIGPIPE.
  while (read(pipe_fds[0], buf, sizeof buf) > 0) {
  }
  close(pipe_fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

TEST_F(CliTest, KilledImportLeavesMapUnchanged) {
  const std::string small = Seq("small", 3);
  ASSERT_EQ(Mapctl({"import", map_, "--name", "kept", "--images", small + "/frames"}).exit_code, 0);
  const std::string before = Hash();
  const std::string big = Seq("big", 400, 320, 240);
  const int status = InterruptImport({MAPCTL_PATH, "import", map_, "--name", "big", "--images", big + "/frames"}, SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the import finished before it could be killed";
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
  // The file opens, holds exactly what it held, and the main file is byte-identical.
  auto r = Mapctl({"inspect", map_, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["sequences"].size(), 1u);
  EXPECT_EQ(j["sequences"][0]["name"], "kept");
  EXPECT_EQ(Mapctl({"check", map_}).exit_code, 0);
  EXPECT_EQ(Hash(), before);
}

TEST_F(CliTest, CtrlCRollsBackAndSaysSo) {
  const std::string small = Seq("small", 3);
  ASSERT_EQ(Mapctl({"import", map_, "--name", "kept", "--images", small + "/frames"}).exit_code, 0);
  const std::string before = Hash();
  const std::string big = Seq("big", 400, 320, 240);
  const int status = InterruptImport({MAPCTL_PATH, "import", map_, "--name", "big", "--images", big + "/frames"}, SIGINT);
  ASSERT_TRUE(WIFEXITED(status)) << "mapctl died from the signal instead of rolling back";
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_EQ(Hash(), before);
  auto r = Mapctl({"inspect", map_, "--json"});
  EXPECT_EQ(nlohmann::json::parse(r.out)["sequences"].size(), 1u);
}

}  // namespace
}  // namespace vmap

namespace vmap {
namespace {

// navd's navigation commands through the binaries: a short teach run recorded in the simulator,
// imported and mapped with mapctl, then repeated in the simulator (`navd run --sim`) and replayed
// open loop over its own frames (`navd replay`).
TEST_F(CliTest, NavdRunSimAndReplay) {
  const std::string world = std::string(VMAP_SOURCE_DIR) + "/data/worlds/room.yaml";
  const fs::path teach = dir_ / "teach";
  auto r = RunCommand(dir_, {NAVD_PATH, "record", "--sim", world, "--out", teach.string(), "--fps", "7.5",
                             "--max-seconds", "6", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const int64_t frames = nlohmann::json::parse(r.out)["frames"].get<int64_t>();
  ASSERT_GT(frames, 30);
  r = Mapctl({"-q", "import", map_, "--name", "teach", "--images", (teach / "frames").string(), "--odometry",
              (teach / "odometry.csv").string(), "--camera", (teach / "camera.yaml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = Mapctl({"-q", "select-keys", map_, "--sequence", "teach", "--features", "lines+points", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const int64_t keys = int64_t(nlohmann::json::parse(r.out)["key_frames"].size());
  ASSERT_GE(keys, 2);

  // The repeat run in the simulator: JSON summary, the report with every frame, progress lines.
  const fs::path report = dir_ / "run.json";
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", world, "--db", map_, "--route", "teach", "--fps", "7.5",
                        "--cruise-speed", "0.3", "--report", report.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  auto j = nlohmann::json::parse(r.out);
  const auto& s = j["summary"];
  EXPECT_EQ(s["success"], true) << r.out;
  EXPECT_EQ(s["reached_end"], true);
  EXPECT_EQ(s["route"], "teach");
  EXPECT_EQ(s["world"], "room");
  EXPECT_EQ(s["features"], "lines+points");
  EXPECT_EQ(s["key_switches"].get<int64_t>(), keys - 2);
  for (const char* k : {"median", "p95", "max"}) EXPECT_TRUE(s["lateral_error_m"].contains(k)) << k;
  EXPECT_LT(s["lateral_error_m"]["max"].get<double>(), 0.5);
  EXPECT_FALSE(j.contains("frames"));  // the frames go to the report
  EXPECT_NE(r.err.find("run: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("lateral error"), std::string::npos) << r.err;
  const auto rep = nlohmann::json::parse(Slurp(report));
  EXPECT_EQ(int64_t(rep["frames"].size()), s["frames"].get<int64_t>());
  // A route that is not in the map fails with its name; a run without a map is a usage error.
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", world, "--db", map_, "--route", "nowhere", "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", world});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--db MAP.db"), std::string::npos) << r.err;

  // Open-loop replay of the teach frames with their odometry: the JSON shape.
  r = RunCommand(dir_, {NAVD_PATH, "replay", "--db", map_, "--route", "teach", "--images", (teach / "frames").string(),
                        "--odometry", (teach / "odometry.csv").string(), "--fps", "7.5", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  ASSERT_EQ(int64_t(j["frames"].size()), frames);
  for (const char* k : {"frame", "name", "state", "prev_key", "next_key", "prev_key_frame", "next_key_frame", "omega", "v"})
    EXPECT_TRUE(j["frames"][0].contains(k)) << k;
  EXPECT_EQ(j["frames"][0]["state"], "localized");
  EXPECT_EQ(j["frames"][0]["prev_key_frame"], 0);
  for (const char* k : {"frames", "localized_frames", "lost_frames", "key_switches", "relocalizations", "reached_end",
                        "failed", "final_state", "processing_ms"})
    EXPECT_TRUE(j["summary"].contains(k)) << k;
  EXPECT_EQ(j["summary"]["frames"], frames);
  EXPECT_EQ(j["summary"]["final_state"], "end");
  EXPECT_EQ(j["summary"]["reached_end"], true);
  EXPECT_EQ(j["summary"]["key_switches"].get<int64_t>(), keys - 2);
  // The teach frames end at the last key image: the view is then that image, which ends the
  // route (the end-of-route rule), on the last segment.
  EXPECT_EQ(j["frames"].back()["next_key_frame"].get<int64_t>(), frames - 1);
  // The text timeline, on the first frames only.
  const fs::path few = dir_ / "few";
  fs::create_directories(few);
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    fs::copy_file(teach / "frames" / name, few / name);
  }
  r = RunCommand(dir_, {NAVD_PATH, "replay", "--db", map_, "--route", "teach", "--images", few.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("I_P (frame)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("000003.png"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("4 frames: 4 localized"), std::string::npos) << r.out;
  r = RunCommand(dir_, {NAVD_PATH, "replay", "--db", map_, "--route", "teach", "--images", (dir_ / "none").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find((dir_ / "none").string()), std::string::npos) << r.err;
}

TEST_F(CliTest, NavdNavigationCommandsDescribeTheirOptions) {
  auto r = RunCommand(dir_, {NAVD_PATH, "--help"});
  for (const char* s : {"run", "replay", "bench-sim", "record", "status"}) EXPECT_NE(r.out.find(s), std::string::npos) << s;
  r = RunCommand(dir_, {NAVD_PATH, "run", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--sim", "--robot", "--camera", "--calibration", "--db", "--route", "--features", "--law",
                        "--start-at", "--start-pose", "--seed", "--light", "--occluders", "--fps", "--report", "--json",
                        "--config", "--socket", "--serve", "--camera-timeout-ms", "--cruise-speed"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  EXPECT_EQ(r.out.find("--teach-speed"), std::string::npos);  // a recording's key, not a run's
  r = RunCommand(dir_, {NAVD_PATH, "replay", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--db", "--route", "--images", "--odometry", "--fps", "--json"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  r = RunCommand(dir_, {NAVD_PATH, "bench-sim", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--work", "--max-seconds", "--json", "--seeds", "--occluders", "--reuse-teach", "--config",
                        "--servo-gain", "--tuning"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  // The bench sets the map, route, family and law per row.
  for (const char* s : {"--db ", "--route ", "--features ", "--law "}) EXPECT_EQ(r.out.find(s), std::string::npos) << s;
  r = RunCommand(dir_, {NAVD_PATH, "bench-sim", "--seeds", "1,x"});
  EXPECT_NE(r.exit_code, 0);
  r = RunCommand(dir_, {NAVD_PATH, "bench-sim", "--occluders", "sometimes"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--occluders"), std::string::npos) << r.err;
  r = RunCommand(dir_, {NAVD_PATH, "record", "--help"});
  EXPECT_EQ(r.out.find("--cruise-speed"), std::string::npos);  // a run's key, not a recording's
  EXPECT_EQ(r.out.find("--tuning"), std::string::npos);
  // The tuning keys go through --tuning SECTION.KEY=VALUE only; the old per-knob options are gone.
  r = RunCommand(dir_, {NAVD_PATH, "run", "--help"});
  for (const char* s : {"--tuning", "--servo-max-omega-rate", "--servo-filter-seconds"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  for (const char* s : {"--expansion-gain", "--lead-compensation", "--points-law", "--view-ahead-window"})
    EXPECT_EQ(r.out.find(s), std::string::npos) << s;
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", "w.yaml", "--tuning", "switching.nope=1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("tuning.switching: unknown key 'nope'"), std::string::npos) << r.err;
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", "w.yaml", "--expansion-gain", "0.3"});
  EXPECT_EQ(r.exit_code, 2);
  // navd config prints the reference, the example file, and a file's resolved configuration.
  r = RunCommand(dir_, {NAVD_PATH, "config", "--reference"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("## Tuning"), std::string::npos);
  r = RunCommand(dir_, {NAVD_PATH, "config", "--example"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, Slurp(fs::path(VMAP_SOURCE_DIR) / "navd" / "navd.example.yaml"));
  r = RunCommand(dir_, {NAVD_PATH, "config", "--tuning", "switching.switch-frames=3"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("    switch-frames: 3\n"), std::string::npos) << r.out;
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", "w.yaml", "--robot", "none"});
  EXPECT_EQ(r.exit_code, 2);
  r = RunCommand(dir_, {NAVD_PATH, "run", "--sim", "w.yaml", "--start-at", "1", "--start-pose", "0,0,0"});
  EXPECT_EQ(r.exit_code, 2);
}

// `navd bench-sim --occluders off` runs every row without walkers (a 3 s teach of the room: one
// run per family and law, start and light; about 20 s).
TEST_F(CliTest, NavdBenchSimWithoutOccluders) {
  const auto r = RunCommand(dir_, {NAVD_PATH, "bench-sim", "--work", (dir_ / "work").string(), "--max-seconds", "3",
                                   "--world", "room", "--occluders", "off", "--json", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["rows"].size(), 16u);  // 4 families and laws x 2 starts x 2 lights
  for (const auto& row : j["rows"]) EXPECT_FALSE(row["occluders"].get<bool>()) << row.dump();
}

}  // namespace
}  // namespace vmap

namespace vmap {
namespace {

// Starts `argv`, waits `delay_ms` and sends SIGKILL. Returns the child's wait status.
int KillAfter(const std::vector<std::string>& argv, int delay_ms) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(devnull, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  usleep(useconds_t(delay_ms) * 1000);
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

// The graph commands through mapctl, on two short teach runs of the simulated T junction that share
// the west corridor (west_south and west_east from its west end): link --auto, place, plan, route,
// unlink, export --graph, check and inspect, and their errors.
TEST_F(CliTest, GraphCommandsOnTwoRunsOfTheJunctionWorld) {
  const std::string world = std::string(VMAP_SOURCE_DIR) + "/data/worlds/junction.yaml";
  int seed = 1;
  for (const std::string run : {"west_south", "west_east"}) {
    const fs::path teach = dir_ / run;
    auto r = RunCommand(dir_, {NAVD_PATH, "record", "--sim", world, "--path", run, "--out", teach.string(), "--fps",
                               "7.5", "--max-seconds", "14", "--seed", std::to_string(seed++)});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = Mapctl({"-q", "import", map_, "--name", run, "--images", (teach / "frames").string(), "--odometry",
                (teach / "odometry.csv").string(), "--camera", (teach / "camera.yaml").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = Mapctl({"-q", "select-keys", map_, "--sequence", run, "--features", "lines+points"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  auto edges = [&]() {
    auto r = Mapctl({"inspect", map_, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out)["edges"];
  };
  const auto before = edges();
  EXPECT_FALSE(before.contains("junction"));

  // A dry run lists junctions and writes nothing.
  auto r = Mapctl({"-q", "link", map_, "--auto", "--dry-run", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto dry = nlohmann::json::parse(r.out);
  ASSERT_GE(dry["junctions"].size(), 2u) << r.out;
  EXPECT_EQ(edges(), before);

  // Killed at a few moments, link --auto leaves the map as it was or, when it had committed, as a
  // finished run leaves it.
  int killed = 0;
  for (int delay_ms : {150, 400, 800}) {
    const int status = KillAfter({MAPCTL_PATH, "-q", "link", map_, "--auto"}, delay_ms);
    if (WIFSIGNALED(status)) ++killed;
    const auto now = edges();
    EXPECT_TRUE(now == before || now["junction"] == dry["junctions"].size()) << now.dump();
    EXPECT_EQ(Mapctl({"-q", "check", map_}).exit_code, 0);
  }
  EXPECT_GE(killed, 1) << "link --auto finished before any kill";

  r = Mapctl({"-q", "link", map_, "--auto", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto linked = nlohmann::json::parse(r.out);
  EXPECT_EQ(linked["junctions"], dry["junctions"]);  // the same set as the dry run said
  for (const auto& j : linked["junctions"]) {
    EXPECT_GT(j["inliers"].get<int>(), 0);
    EXPECT_GE(j["consistent_pairs"].get<int>(), 3);
    EXPECT_TRUE(j["role"] == "merge" || j["role"] == "diverge");
  }
  EXPECT_EQ(edges()["junction"], linked["junctions"].size());
  EXPECT_EQ(Mapctl({"-q", "check", map_}).exit_code, 0);

  // Places and planning across the junction.
  ASSERT_EQ(Mapctl({"place", map_, "east_end", "west_east:-1"}).exit_code, 0);
  EXPECT_EQ(Mapctl({"place", map_, "bad:name", "west_east:0"}).exit_code, 1);
  r = Mapctl({"plan", map_, "--from", "west_south:0", "--to", "east_end", "--save", "to_east", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto plan = nlohmann::json::parse(r.out);
  EXPECT_GE(plan["junctions"].size(), 1u);
  EXPECT_GT(plan["cost_m"].get<double>(), 1.0);
  EXPECT_EQ(plan["keys"].front()["name"], "west_south:0");
  EXPECT_EQ(plan["keys"].back()["places"], nlohmann::json::array({"east_end"}));
  EXPECT_EQ(plan["saved"], "to_east");
  // No path the other way; unknown nodes; a taken route name: exit 1, nothing written.
  const auto graph_before = edges();
  r = Mapctl({"plan", map_, "--from", "east_end", "--to", "west_south:0", "--save", "back"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no path from west_east:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("reachable from"), std::string::npos) << r.err;
  EXPECT_EQ(Mapctl({"plan", map_, "--from", "nowhere", "--to", "east_end"}).exit_code, 1);
  EXPECT_EQ(Mapctl({"plan", map_, "--from", "west_south:0", "--to", "east_end", "--save", "to_east"}).exit_code, 1);
  r = Mapctl({"route", "list", map_, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto routes = nlohmann::json::parse(r.out)["routes"];
  ASSERT_EQ(routes.size(), 3u);
  EXPECT_EQ(routes[2]["name"], "to_east");
  EXPECT_TRUE(routes[2]["sequence"].is_null());
  EXPECT_EQ(routes[2]["planned"]["to"], "east_end");
  EXPECT_TRUE(routes[2]["joined"].get<bool>());
  r = Mapctl({"route", "show", map_, "to_east", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["keys"].size(), plan["keys"].size());
  EXPECT_EQ(Mapctl({"route", "rename", map_, "to_east", "west_south"}).exit_code, 1);  // taken
  EXPECT_EQ(Mapctl({"route", "rename", map_, "to_east", "east"}).exit_code, 0);
  EXPECT_EQ(Mapctl({"-q", "check", map_}).exit_code, 0);
  r = Mapctl({"inspect", map_, "--json"});
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["places"][0]["name"], "east_end");
  EXPECT_FALSE(summary["routes"][2]["planned"].is_null());
  EXPECT_EQ(summary["junctions"].size(), linked["junctions"].size());
  EXPECT_EQ(edges(), graph_before);

  // The picture.
  r = Mapctl({"export", map_, "--graph", (dir_ / "graph.svg").string(), "--route", "east", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string svg = Slurp(dir_ / "graph.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("east_end"), std::string::npos);
  EXPECT_EQ(Mapctl({"export", map_, "--graph", (dir_ / "graph.png").string()}).exit_code, 1);
  EXPECT_EQ(Mapctl({"export", map_, "--graph", (dir_ / "g.svg").string(), "--route", "nope"}).exit_code, 1);
  EXPECT_FALSE(fs::exists(dir_ / "g.svg"));

  // Manual edits: a self link and an unknown node are refused; unlink keeps --auto from re-adding.
  EXPECT_EQ(Mapctl({"link", map_, "west_south:1", "west_south:1"}).exit_code, 1);
  EXPECT_EQ(Mapctl({"link", map_, "west_south:1", "nowhere:0"}).exit_code, 1);
  EXPECT_EQ(Mapctl({"link", map_, "west_south:1"}).exit_code, 1);
  const std::string from = linked["junctions"][0]["from"], to = linked["junctions"][0]["to"];
  ASSERT_EQ(Mapctl({"unlink", map_, from, to}).exit_code, 0);
  EXPECT_EQ(Mapctl({"unlink", map_, from, to}).exit_code, 1);  // nothing left to remove
  r = Mapctl({"-q", "link", map_, "--auto", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto relinked = nlohmann::json::parse(r.out);
  EXPECT_EQ(relinked["skipped_rejected"], 1);
  EXPECT_EQ(relinked["junctions"].size() + 1, linked["junctions"].size());
  ASSERT_EQ(Mapctl({"link", map_, from, to, "--cost", "0.2"}).exit_code, 0);  // by hand it may
  r = Mapctl({"inspect", map_, "--json"});
  EXPECT_EQ(nlohmann::json::parse(r.out)["edges"]["manual"], 1);
  EXPECT_EQ(Mapctl({"link", map_, from, to}).exit_code, 1);  // exists already

  // Help for every graph command.
  for (const char* c : {"link", "unlink", "plan", "place"}) {
    r = Mapctl({c, "--help"});
    EXPECT_EQ(r.exit_code, 0) << c;
    EXPECT_NE(r.out.find("--json"), std::string::npos) << c;
  }
  r = Mapctl({"route", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"list", "show", "delete", "rename"}) EXPECT_NE(r.out.find(s), std::string::npos) << s;
  r = Mapctl({"export", "--help"});
  EXPECT_NE(r.out.find("--graph"), std::string::npos);
}

}  // namespace
}  // namespace vmap
