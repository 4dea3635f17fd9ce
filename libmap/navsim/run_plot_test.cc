// navd plot: the picture of a RUN.json, drawn from small synthetic runs built in the test (a
// straight taught path, a few frames with one key switch and one lost frame), and the taught
// path and key places that RunNavSim's RUN.json now carries for it.
#include "libmap/navsim/run_plot.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "libmap/core/files.h"
#include "libmap/navsim/navsim.h"

namespace vmap::navsim {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path TestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::path(::testing::TempDir()) /
      ("vmap_run_plot_" + std::string(info->test_suite_name()) + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<fs::path> FilesIn(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename());
  return out;
}

constexpr int kTaughtPoses = 31;
constexpr int kFrames = 10;
constexpr int kSwitchFrame = 4;  // I_P 10 -> 11
constexpr int kLostFrame = 6;

// The taught path: 3 m along x, one pose per 10 cm, key images 10..13 at every metre. The run:
// ten frames 30 cm apart drifting to the left, I_P 10 until frame 4, then 11; lost on frame 6
// (prev_key -1, then back to 11: a relocalization, not a switch).
json SyntheticRun(const std::string& features = "lines") {
  json taught = json::array();
  for (int i = 0; i < kTaughtPoses; ++i) taught.push_back({0.1 * i, 0.0, 0.0});
  json keys = json::array();
  for (int i = 0; i < 4; ++i)
    keys.push_back({{"index", i}, {"id", 10 + i}, {"truth", {1.0 * i, 0.0, 0.0}}});
  json frames = json::array();
  for (int i = 0; i < kFrames; ++i) {
    const bool lost = i == kLostFrame;
    frames.push_back({{"t", 0.5 * i},
                      {"truth", {0.3 * i, 0.01 * i, 0.02}},
                      {"odometry", {0.3 * i, 0.0, 0.0}},
                      {"state", lost ? "lost" : "localized"},
                      {"prev_key", lost               ? -1
                                   : i < kSwitchFrame ? 10
                                                      : 11},
                      {"next_key", lost               ? -1
                                   : i < kSwitchFrame ? 11
                                                      : 12},
                      {"switch_rule", i == kSwitchFrame ? "three-view" : ""},
                      {"lateral_error_m", 0.01 * i},
                      {"place_error_m", nullptr}});
  }
  json summary = {{"success", false},
                  {"reached_end", false},
                  {"failure", "navigation failed: lost <for good> & gone"},
                  {"world", "room"},
                  {"route", "teach"},
                  {"features", features},
                  {"law", "weighted"},
                  {"distance_m", 2.7},
                  {"end_error_m", 0.3},
                  {"lateral_error_m", {{"median", 0.045}, {"p95", 0.085}, {"max", 0.09}}},
                  {"key_switches", 1},
                  {"relocalizations", 1},
                  {"frames", kFrames},
                  {"taught_path", taught},
                  {"key_places", keys}};
  return {{"summary", summary}, {"frames", frames}};
}

// The elements of the SVG with this class attribute.
std::vector<std::string> Elements(const std::string& svg, const std::string& cls) {
  std::vector<std::string> out;
  const std::regex element("<[a-z]+ class=\"" + cls + "\"[^>]*>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), element);
       it != std::sregex_iterator(); ++it) {
    out.push_back(it->str());
  }
  return out;
}

// The number of points of a <polyline points="x,y x,y ...">.
int PointCount(const std::string& polyline) {
  std::smatch m;
  if (!std::regex_search(polyline, m, std::regex("points=\"([^\"]*)\""))) return -1;
  std::istringstream in(m[1].str());
  int n = 0;
  for (std::string xy; in >> xy; ++n) {
    if (xy.find(',') == std::string::npos) return -1;
  }
  return n;
}

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

TEST(RunPlotSvg, DrawsThePathsTheSwitchTheLostFrameAndTheGoal) {
  const auto svg = RunPlotSvg(SyntheticRun());
  ASSERT_TRUE(svg.ok()) << svg.status().ToString();
  const std::string& s = *svg;
  // XML-ish: one svg element of the plot's size, every text closed, no bare markup from the data.
  EXPECT_EQ(s.rfind("<?xml", 0), 0u);
  EXPECT_EQ(Count(s, "<svg "), 1u);
  EXPECT_NE(s.find("width=\"1200\" height=\"900\""), std::string::npos);
  EXPECT_EQ(s.substr(s.size() - 7), "</svg>\n");
  EXPECT_EQ(Count(s, "<text"), Count(s, "</text>"));
  EXPECT_EQ(Count(s, "<"), Count(s, ">"));
  EXPECT_NE(s.find("lost &lt;for good&gt; &amp; gone"), std::string::npos);

  const auto taught = Elements(s, "taught");
  ASSERT_EQ(taught.size(), 1u);
  EXPECT_EQ(taught[0].rfind("<polyline", 0), 0u);
  EXPECT_EQ(PointCount(taught[0]), kTaughtPoses);
  const auto driven = Elements(s, "driven");
  ASSERT_EQ(driven.size(), 1u);
  EXPECT_EQ(PointCount(driven[0]), kFrames);
  // The lost stretch: from the last localized frame through the lost one.
  const auto lost_path = Elements(s, "driven-lost");
  ASSERT_EQ(lost_path.size(), 1u);
  EXPECT_EQ(PointCount(lost_path[0]), 2);
  EXPECT_EQ(Elements(s, "key").size(), 4u);
  EXPECT_EQ(Elements(s, "switch").size(), 1u);       // on the plan
  EXPECT_EQ(Elements(s, "switch-tick").size(), 1u);  // on the error panel
  EXPECT_EQ(Elements(s, "lost").size(), 1u);         // the shaded period
  EXPECT_EQ(Elements(s, "start").size(), 1u);
  EXPECT_EQ(Elements(s, "end").size(), 2u);  // a failed run's end: a cross
  const auto lateral = Elements(s, "lateral");
  ASSERT_EQ(lateral.size(), 1u);
  EXPECT_EQ(PointCount(lateral[0]), kFrames);
  const auto goal = Elements(s, "goal");
  ASSERT_EQ(goal.size(), 1u);
  EXPECT_EQ(PointCount(goal[0]), 2);
  EXPECT_NE(s.find("goal 5 cm (lines)"), std::string::npos);
  EXPECT_NE(s.find("lateral error p95 8.5 cm"), std::string::npos);
  EXPECT_NE(s.find("FAILED"), std::string::npos);
  EXPECT_NE(s.find("room / route teach: lines<"), std::string::npos);  // the law only for lines+points
}

// The goal line is the family's: 5 cm for the line families, 10 cm for MI, drawn where the
// lateral error would be 5 or 10 cm.
TEST(RunPlotSvg, GoalLineFollowsTheFamily) {
  const auto mi = RunPlotSvg(SyntheticRun("mi"));
  const auto lines_points = RunPlotSvg(SyntheticRun("lines+points"));
  ASSERT_TRUE(mi.ok() && lines_points.ok());
  EXPECT_NE(mi->find("goal 10 cm (mi)"), std::string::npos);
  EXPECT_NE(lines_points->find("goal 5 cm (lines+points)"), std::string::npos);
}

// A RUN.json of an older navd has no taught path or key places: drawn without them.
TEST(RunPlotSvg, OlderRunWithoutTaughtPath) {
  json run = SyntheticRun();
  run["summary"].erase("taught_path");
  run["summary"].erase("key_places");
  const auto svg = RunPlotSvg(run);
  ASSERT_TRUE(svg.ok()) << svg.status().ToString();
  EXPECT_TRUE(Elements(*svg, "taught").empty());
  EXPECT_TRUE(Elements(*svg, "key").empty());
  EXPECT_EQ(PointCount(Elements(*svg, "driven").at(0)), kFrames);
  EXPECT_NE(svg->find("taught path: not in file"), std::string::npos);
}

TEST(WriteRunPlot, PngLoadsAtThePlotSize) {
  const fs::path dir = TestDir();
  for (const char* name : {"run.png", "RUN.PNG"}) {
    const fs::path out = dir / name;
    const Status s = WriteRunPlot(SyntheticRun(), out);
    ASSERT_TRUE(s.ok()) << s.ToString();
    const cv::Mat image = cv::imread(out.string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty()) << out;
    EXPECT_EQ(image.cols, kRunPlotWidth);
    EXPECT_EQ(image.rows, kRunPlotHeight);
    EXPECT_EQ(image.channels(), 3);
    // Something is drawn: well over the title's worth of pixels are not white.
    cv::Mat grey;
    cv::extractChannel(image, grey, 0);
    EXPECT_GT(image.total() - size_t(cv::countNonZero(grey == 255)), 20000u);
  }
  EXPECT_EQ(FilesIn(dir).size(), 2u);  // no temporary left behind
}

TEST(WriteRunPlot, SvgFileIsTheDocument) {
  const fs::path dir = TestDir();
  ASSERT_TRUE(WriteRunPlot(SyntheticRun(), dir / "run.svg").ok());
  const auto bytes = ReadFileBytes(dir / "run.svg");
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(*bytes, *RunPlotSvg(SyntheticRun()));
}

// Each bad input is an error that says what is wrong, and nothing is written: an earlier plot at
// the same name stays as it was.
TEST(WriteRunPlot, BadInputsWriteNothing) {
  const fs::path dir = TestDir();
  const fs::path kept = dir / "kept.png";
  ASSERT_TRUE(WriteFileAtomic(kept, "earlier").ok());

  struct Case {
    std::string name;
    json run;
    std::string message;  // part of the error message
  };
  std::vector<Case> cases;
  cases.push_back({"array", json::array({1, 2}), "expected an object"});
  json no_summary = SyntheticRun();
  no_summary.erase("summary");
  cases.push_back({"no summary", no_summary, "\"summary\""});
  json no_frames = SyntheticRun();
  no_frames.erase("frames");
  cases.push_back({"no frames", no_frames, "\"frames\""});
  json frames_object = SyntheticRun();
  frames_object["frames"] = json::object();
  cases.push_back({"frames not an array", frames_object, "\"frames\""});
  json bad_truth = SyntheticRun();
  bad_truth["frames"][2]["truth"] = {1.0, "two"};
  cases.push_back({"bad truth", bad_truth, "frames[2].truth: expected [x, y, theta]"});
  json bad_t = SyntheticRun();
  bad_t["frames"][3]["t"] = "soon";
  cases.push_back({"t a string", bad_t, "frames[3].t: expected a number, not string"});
  json no_state = SyntheticRun();
  no_state["frames"][1].erase("state");
  cases.push_back({"no state", no_state, "frames[1].state: missing"});
  json bad_key = SyntheticRun();
  bad_key["frames"][0]["prev_key"] = 1.5;
  cases.push_back({"prev_key not an integer", bad_key, "frames[0].prev_key: expected an integer"});
  json bad_family = SyntheticRun();
  bad_family["summary"]["features"] = "sift";
  cases.push_back({"unknown family", bad_family, "unknown feature family 'sift'"});
  json bad_success = SyntheticRun();
  bad_success["summary"]["success"] = "no";
  cases.push_back({"success a string", bad_success, "summary.success: expected true or false"});
  json bad_taught = SyntheticRun();
  bad_taught["summary"]["taught_path"][5] = {1, 2};
  cases.push_back({"short taught pose", bad_taught, "summary.taught_path[5]"});
  json bad_place = SyntheticRun();
  bad_place["summary"]["key_places"][1].erase("id");
  cases.push_back({"key place without id", bad_place, "summary.key_places[1].id: missing"});

  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto svg = RunPlotSvg(c.run);
    ASSERT_FALSE(svg.ok());
    EXPECT_EQ(svg.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(svg.status().message().find("not a RUN.json"), std::string::npos)
        << svg.status().message();
    EXPECT_NE(svg.status().message().find(c.message), std::string::npos) << svg.status().message();
    for (const char* name : {"out.png", "out.svg", "kept.png"}) {
      const Status s = WriteRunPlot(c.run, dir / name);
      EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
    }
  }

  // A good run, but a picture type the plot does not write, or a folder that does not exist.
  const Status jpg = WriteRunPlot(SyntheticRun(), dir / "out.jpg");
  EXPECT_EQ(jpg.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(jpg.message().find("out.jpg"), std::string::npos) << jpg.message();
  EXPECT_NE(jpg.message().find(".svg or .png"), std::string::npos) << jpg.message();
  EXPECT_EQ(WriteRunPlot(SyntheticRun(), dir / "out").code(), StatusCode::kInvalidArgument);
  const Status missing_dir = WriteRunPlot(SyntheticRun(), dir / "no" / "such" / "out.png");
  EXPECT_EQ(missing_dir.code(), StatusCode::kIoError);
  EXPECT_NE(missing_dir.message().find("out.png"), std::string::npos) << missing_dir.message();
  // A folder where the picture should go.
  fs::create_directories(dir / "taken.svg");
  EXPECT_EQ(WriteRunPlot(SyntheticRun(), dir / "taken.svg").code(), StatusCode::kIoError);

  std::vector<fs::path> files = FilesIn(dir);
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<fs::path>{"kept.png", "taken.svg"}));
  EXPECT_EQ(*ReadFileBytes(kept), "earlier");
  EXPECT_TRUE(fs::is_empty(dir / "taken.svg"));
}

TEST(ReadRunJson, ErrorsNameTheFile) {
  const fs::path dir = TestDir();
  const auto missing = ReadRunJson(dir / "missing.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("missing.json"), std::string::npos)
      << missing.status().message();

  ASSERT_TRUE(WriteFileAtomic(dir / "garbage.json", "{\"summary\": [").ok());
  const auto garbage = ReadRunJson(dir / "garbage.json");
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(garbage.status().message().find("garbage.json: not JSON"), std::string::npos)
      << garbage.status().message();

  ASSERT_TRUE(WriteFileAtomic(dir / "other.json", "{\"rows\": []}").ok());
  const auto other = ReadRunJson(dir / "other.json");
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(other.status().message().find("other.json: not a RUN.json"), std::string::npos)
      << other.status().message();

  ASSERT_TRUE(WriteFileAtomic(dir / "run.json", SyntheticRun().dump(1)).ok());
  const auto run = ReadRunJson(dir / "run.json");
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  EXPECT_EQ((*run)["frames"].size(), size_t(kFrames));
}

// RunNavSim's summary carries the taught path and the key places; the report (ToJson with the
// frames) writes them and the plot draws them. The printed summary (without frames) stays small.
TEST(RunJson, TaughtPathAndKeyPlacesAreWrittenAndDrawn) {
  SimRunSummary s;
  s.world = "room";
  s.route = "teach";
  s.features = "lines";
  s.law = "weighted";
  s.success = true;
  for (int i = 0; i < 21; ++i) s.taught_path.push_back({0.1 * i, 0.5, 0.0});
  s.key_places = {{0, KeyId{7}, {0.0, 0.5, 0.0}}, {2, KeyId{9}, {2.0, 0.5, 0.0}}};
  for (int i = 0; i < 5; ++i) {
    SimRunFrame f;
    f.t = 0.2 * i;
    f.truth = {0.4 * i, 0.52, 0.0};
    f.prev_key = KeyId{i < 3 ? 7 : 9};
    f.next_key = KeyId{9};
    s.log.push_back(f);
  }
  const json j = ToJson(s);
  ASSERT_EQ(j["summary"]["taught_path"].size(), 21u);
  EXPECT_EQ(j["summary"]["taught_path"][20], json::array({2.0, 0.5, 0.0}));
  ASSERT_EQ(j["summary"]["key_places"].size(), 2u);
  EXPECT_EQ(j["summary"]["key_places"][1],
            (json{{"index", 2}, {"id", 9}, {"truth", {2.0, 0.5, 0.0}}}));
  EXPECT_FALSE(ToJson(s, false)["summary"].contains("taught_path"));
  EXPECT_FALSE(ToJson(s, false)["summary"].contains("key_places"));

  const auto svg = RunPlotSvg(j);
  ASSERT_TRUE(svg.ok()) << svg.status().ToString();
  EXPECT_EQ(PointCount(Elements(*svg, "taught").at(0)), 21);
  EXPECT_EQ(Elements(*svg, "key").size(), 2u);
  EXPECT_EQ(PointCount(Elements(*svg, "driven").at(0)), 5);
  EXPECT_EQ(Elements(*svg, "switch").size(), 1u);
  EXPECT_NE(svg->find("SUCCESS"), std::string::npos);
  EXPECT_EQ(Elements(*svg, "end").size(), 1u);  // a disc
}

}  // namespace
}  // namespace vmap::navsim
