// Runs the built mapctl binary: exit codes, JSON on stdout, the drawn PNG.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

struct MapctlRun {
  int code = -1;
  std::string out;
};

MapctlRun Mapctl(const std::string& args) {
  MapctlRun r;
  const std::string cmd = std::string(MAPCTL_PATH) + " " + args + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string Office(int n) {
  char name[32];
  std::snprintf(name, sizeof(name), "rgb%05d.png", n);
  return (std::filesystem::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb" / name).string();
}

TEST(MapctlMatchTest, JsonOutputAndDrawing) {
  if (!std::filesystem::exists(Office(60))) GTEST_SKIP() << "no " << Office(60);
  const auto draw = std::filesystem::temp_directory_path() / ("vmap_match_" + std::to_string(getpid()) + ".png");
  const MapctlRun r = Mapctl("match " + Office(60) + " " + Office(62) + " " + Office(64) +
                       " --features lines+points --json --draw " + draw.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["features"], "lines+points");
  EXPECT_EQ(j["lines"]["detected"].size(), 3u);
  EXPECT_TRUE(j["lines"].contains("three_view"));
  EXPECT_TRUE(j["points"].contains("inliers"));
  EXPECT_FALSE(j.contains("mi"));
  ASSERT_TRUE(std::filesystem::exists(draw));
  EXPECT_GT(std::filesystem::file_size(draw), 10000u);
  std::filesystem::remove(draw);
}

TEST(MapctlMatchTest, ExitCodes) {
  EXPECT_EQ(Mapctl("match /nonexistent/a.png /nonexistent/b.png --features mi").code, 1);
  EXPECT_EQ(Mapctl("match a.png --features mi").code, 2);
  EXPECT_EQ(Mapctl("match a.png b.png --features surf").code, 2);
  EXPECT_EQ(Mapctl("match a.png b.png").code, 2);
}

}  // namespace
