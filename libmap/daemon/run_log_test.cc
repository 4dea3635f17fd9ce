#include "libmap/daemon/run_log.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace vmap {
namespace {

namespace fs = std::filesystem;

class RunLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_runlog_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    map_ = dir_ / "map.db";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_, map_;
};

TEST_F(RunLogTest, RunsAreWrittenBesideTheMapAndListed) {
  EXPECT_TRUE(ListRuns(map_)->empty());
  {
    auto w = RunLogWriter::Create({map_, "corridor 1", "arcos-tcp 127.0.0.1:8101", "dir:/x"});
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    EXPECT_EQ((*w)->path().parent_path(), dir_ / "map.db.runs");
    EXPECT_NE((*w)->path().filename().string().find("-corridor_1.jsonl"), std::string::npos);
    for (int i = 0; i < 3; ++i) {
      RunFrameLog f;
      f.time = 0.1 * i;
      f.frame = i;
      f.prev_key = 7;
      f.next_key = 8;
      f.v = 0.3;
      f.odometry = {0.03 * i, 0, 0};
      ASSERT_TRUE((*w)->Frame(f).ok());
    }
    ASSERT_TRUE((*w)->Stop({0.2, StopReason::kObstacle, "obstacle 0.30 m ahead"}).ok());
    ASSERT_TRUE((*w)->End("success", "end_of_route", 0.06).ok());
    EXPECT_FALSE((*w)->End("success", "", 0).ok());
    // The frame lines carry what navd replay / inspect need.
    std::ifstream in((*w)->path());
    std::string first, second;
    std::getline(in, first);
    std::getline(in, second);
    const auto j = nlohmann::json::parse(second);
    EXPECT_EQ(j["type"], "frame");
    EXPECT_EQ(j["prev_key"], 7);
    EXPECT_EQ(j["odometry"].size(), 3u);
    EXPECT_EQ(nlohmann::json::parse(first)["route"], "corridor 1");
  }
  {
    // A run that crashed: no end line, and a torn last line.
    auto w = RunLogWriter::Create({map_, "lab", "none", "sim"});
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->Frame({}).ok());
    std::ofstream((*w)->path(), std::ios::app) << "{\"type\":\"fra";
  }
  auto runs = ListRuns(map_);
  ASSERT_TRUE(runs.ok()) << runs.status().ToString();
  ASSERT_EQ(runs->size(), 2u);
  const RunSummary* corridor = (*runs)[0].route == "corridor 1" ? &(*runs)[0] : &(*runs)[1];
  const RunSummary* lab = corridor == &(*runs)[0] ? &(*runs)[1] : &(*runs)[0];
  EXPECT_EQ(corridor->result, "success");
  EXPECT_EQ(corridor->reason, "end_of_route");
  EXPECT_EQ(corridor->frames, 3);
  EXPECT_EQ(corridor->stops, 1);
  EXPECT_DOUBLE_EQ(corridor->distance_m, 0.06);
  EXPECT_FALSE(corridor->started_at.empty());
  EXPECT_EQ(lab->result, "interrupted");
  EXPECT_EQ(lab->frames, 1);
  EXPECT_TRUE(lab->ended_at.empty());

  // Damage in the middle of a file is reported with its line.
  std::ofstream(RunsDirFor(map_) / "broken.jsonl")
      << "{\"type\":\"start\"}\nnot json\n{\"type\":\"end\"}\n";
  auto broken = ListRuns(map_);
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.status().message().find("broken.jsonl:2"), std::string::npos)
      << broken.status().message();
}

TEST_F(RunLogTest, NamesAndTimesComeFromTheClock) {
  ManualClock clock;
  clock.SetWallNow(std::chrono::system_clock::from_time_t(1797113114));  // 2026-12-12T22:05:14Z
  auto first = RunLogWriter::Create({map_, "corridor", "r", "c"}, &clock);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ((*first)->path().filename(), "20261212T220514Z-corridor.jsonl");
  clock.AdvanceBy(std::chrono::milliseconds(900));  // the same second: a new name, not overwritten
  auto second = RunLogWriter::Create({map_, "corridor", "r", "c"}, &clock);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_EQ((*second)->path().filename(), "20261212T220514Z-corridor-2.jsonl");
  clock.AdvanceBy(std::chrono::seconds(90));
  ASSERT_TRUE((*first)->End("success", "end_of_route", 1.0).ok());

  std::ifstream in((*first)->path());
  std::string start, end;
  std::getline(in, start);
  std::getline(in, end);
  EXPECT_EQ(nlohmann::json::parse(start)["started_at"], "2026-12-12T22:05:14Z");
  EXPECT_EQ(nlohmann::json::parse(end)["ended_at"], "2026-12-12T22:06:44Z");
  auto runs = ListRuns(map_);
  ASSERT_TRUE(runs.ok()) << runs.status().ToString();
  ASSERT_EQ(runs->size(), 2u);
}

}  // namespace
}  // namespace vmap
