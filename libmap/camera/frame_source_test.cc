// Frame sources: URL parsing, dir: replay order and rate, errors a user sees, calibration checks.
// The replay rate is checked on a simulated clock (ManualClock kWhenIdle: the source's sleeps move
// it), so the times are exact on any machine.
#include "libmap/camera/frame_source.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace vmap {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

class FrameSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_camera_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // An image whose every pixel is `value`, so a frame tells which file it came from.
  void WriteImage(const std::string& name, int value, cv::Size size = {32, 24}) {
    ASSERT_TRUE(cv::imwrite((dir_ / name).string(), cv::Mat(size, CV_8UC1, cv::Scalar(value))));
  }

  fs::path dir_;
};

TEST(CameraUrlTest, ParsesEveryKind) {
  auto v = ParseCameraUrl("v4l2:/dev/video0@640x480");
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->kind, CameraUrl::Kind::kV4l2);
  EXPECT_EQ(v->target, "/dev/video0");
  EXPECT_EQ(v->width, 640);
  EXPECT_EQ(v->height, 480);
  v = ParseCameraUrl("v4l2:1");
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->target, "1");
  EXPECT_EQ(v->width, 0);
  v = ParseCameraUrl("dir:/data/run 1@7.5");
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->kind, CameraUrl::Kind::kDir);
  EXPECT_EQ(v->target, "/data/run 1");
  EXPECT_DOUBLE_EQ(v->fps, 7.5);
  v = ParseCameraUrl("dir:frames");
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->fps, 0.0);
  v = ParseCameraUrl("video:/tmp/a.avi");
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->kind, CameraUrl::Kind::kVideo);
  EXPECT_EQ(v->target, "/tmp/a.avi");
  v = ParseCameraUrl("cv:v4l2src ! videoconvert ! appsink");
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->kind, CameraUrl::Kind::kOpenCv);
  EXPECT_EQ(v->target, "v4l2src ! videoconvert ! appsink");
  v = ParseCameraUrl("sim");
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->kind, CameraUrl::Kind::kSim);
}

TEST(CameraUrlTest, BadUrlsSayWhatIsExpected) {
  for (const char* bad :
       {"", "/dev/video0", "usb:/dev/video0", "v4l2:", "v4l2:/dev/video0@640",
        "v4l2:/dev/video0@0x480", "v4l2:@640x480", "dir:", "dir:x@0", "dir:x@fast", "video:"}) {
    auto url = ParseCameraUrl(bad);
    ASSERT_FALSE(url.ok()) << bad;
    EXPECT_EQ(url.status().code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(url.status().message().find("bad camera URL \"" + std::string(bad) + "\""),
              std::string::npos)
        << url.status().message();
    EXPECT_NE(url.status().message().find("dir:FOLDER[@FPS]"), std::string::npos);
  }
}

TEST_F(FrameSourceTest, DirReplaysInNaturalOrderThenEnds) {
  WriteImage("img10.png", 10);
  WriteImage("img2.png", 2);
  WriteImage("img1.png", 1);
  std::ofstream(dir_ / "notes.txt") << "not an image";  // not an image extension: skipped
  auto source = OpenCamera("dir:" + dir_.string(), {});
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_EQ((*source)->size(), cv::Size(32, 24));
  std::vector<int> values;
  std::vector<std::string> names;
  for (int i = 0; i < 3; ++i) {
    auto g = (*source)->Grab(1000);
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    ASSERT_EQ(g->status, GrabStatus::kFrame);
    EXPECT_EQ(g->frame.index, i);
    values.push_back(g->frame.image.at<uint8_t>(0, 0));
    names.push_back(g->frame.name);
  }
  EXPECT_EQ(values, (std::vector<int>{1, 2, 10}));
  EXPECT_EQ(names, (std::vector<std::string>{"img1.png", "img2.png", "img10.png"}));
  auto g = (*source)->Grab(1000);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->status, GrabStatus::kEndOfStream);
}

TEST_F(FrameSourceTest, DirReplaysAtTheGivenRate) {
  for (int i = 0; i < 5; ++i) WriteImage(std::to_string(i) + ".png", i);
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  CameraOptions options;
  options.clock = &clock;
  auto source = OpenCamera("dir:" + dir_.string() + "@20", options);  // 50 ms per frame
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  std::vector<double> stamps;
  const auto t0 = clock.Now();
  for (int i = 0; i < 5; ++i) {
    auto g = (*source)->Grab(1000);
    ASSERT_TRUE(g.ok());
    ASSERT_EQ(g->status, GrabStatus::kFrame);
    stamps.push_back(g->frame.timestamp);
  }
  EXPECT_EQ(clock.Now() - t0, milliseconds(200));  // 4 periods after the first frame
  for (size_t i = 0; i < stamps.size(); ++i) EXPECT_NEAR(stamps[i], 0.05 * i, 1e-9) << i;

  // A consumer that comes late gets the next frame at once, and the one after a full period
  // later: no burst to catch up.
  WriteImage("5.png", 5);
  WriteImage("6.png", 6);
  source = OpenCamera("dir:" + dir_.string() + "@20", options);
  ASSERT_TRUE(source.ok());
  const auto t1 = clock.Now();
  ASSERT_EQ((*source)->Grab(0)->status, GrabStatus::kFrame);
  clock.SleepFor(milliseconds(130));  // the consumer is busy for 2.6 periods
  auto late = (*source)->Grab(1000);
  ASSERT_TRUE(late.ok());
  EXPECT_EQ(clock.Now() - t1, milliseconds(130));
  EXPECT_NEAR(late->frame.timestamp, 0.13, 1e-9);
  auto next = (*source)->Grab(1000);
  ASSERT_TRUE(next.ok());
  EXPECT_NEAR(next->frame.timestamp, 0.18, 1e-9);
}

TEST_F(FrameSourceTest, DirGrabTimesOutBeforeTheNextFrameIsDue) {
  WriteImage("a.png", 1);
  WriteImage("b.png", 2);
  ManualClock clock(ManualClock::Mode::kWhenIdle);
  CameraOptions options;
  options.clock = &clock;
  auto source = OpenCamera("dir:" + dir_.string() + "@2", options);  // 500 ms per frame
  ASSERT_TRUE(source.ok());
  const auto t0 = clock.Now();
  auto g = (*source)->Grab(0);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->status, GrabStatus::kFrame);  // the first frame is due at once
  EXPECT_EQ(clock.Now(), t0);
  g = (*source)->Grab(50);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->status, GrabStatus::kTimeout);
  EXPECT_EQ(clock.Now() - t0, milliseconds(50));  // the whole timeout, no more
  g = (*source)->Grab(1000);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->status, GrabStatus::kFrame);
  EXPECT_EQ(g->frame.image.at<uint8_t>(0, 0), 2);
  EXPECT_EQ(clock.Now() - t0, milliseconds(500));  // due one period after the first
  EXPECT_NEAR(g->frame.timestamp, 0.5, 1e-9);
}

TEST_F(FrameSourceTest, DirLoopsWhenAsked) {
  WriteImage("a.png", 1);
  WriteImage("b.png", 2);
  CameraOptions options;
  options.loop = true;
  options.fps = -1;  // as fast as grabbed
  auto source = OpenCamera("dir:" + dir_.string(), options);
  ASSERT_TRUE(source.ok());
  std::vector<int> values;
  for (int i = 0; i < 5; ++i) {
    auto g = (*source)->Grab(100);
    ASSERT_TRUE(g.ok());
    ASSERT_EQ(g->status, GrabStatus::kFrame);
    values.push_back(g->frame.image.at<uint8_t>(0, 0));
  }
  EXPECT_EQ(values, (std::vector<int>{1, 2, 1, 2, 1}));
  (*source)->Close();
  auto g = (*source)->Grab(100);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->status, GrabStatus::kEndOfStream);
}

TEST_F(FrameSourceTest, MissingAndEmptyFoldersAreClearErrors) {
  auto missing = OpenCamera("dir:" + (dir_ / "nope").string(), {});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nope: no such folder"), std::string::npos)
      << missing.status().message();
  auto empty = OpenCamera("dir:" + dir_.string(), {});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kNotFound);
  EXPECT_NE(empty.status().message().find("no images"), std::string::npos)
      << empty.status().message();
  auto video = OpenCamera("video:" + (dir_ / "none.avi").string(), {});
  ASSERT_FALSE(video.ok());
  EXPECT_EQ(video.status().code(), StatusCode::kNotFound);
  auto device = OpenCamera("v4l2:/dev/vmap-no-such-video", {});
  ASSERT_FALSE(device.ok());
  EXPECT_EQ(device.status().code(), StatusCode::kNotFound);
  EXPECT_NE(device.status().message().find("/dev/vmap-no-such-video"), std::string::npos);
}

TEST_F(FrameSourceTest, DirRefusesImagesOfAnotherSize) {
  WriteImage("0.png", 1);
  WriteImage("1.png", 2, {16, 16});
  auto source = OpenCamera("dir:" + dir_.string() + "@1000", {});
  ASSERT_TRUE(source.ok());
  ASSERT_TRUE((*source)->Grab(100).ok());
  auto g = (*source)->Grab(100);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("1.png: image is 16x16"), std::string::npos)
      << g.status().message();
}

TEST_F(FrameSourceTest, SimNeedsItsFactory) {
  auto none = OpenCamera("sim", {});
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), StatusCode::kNotSupported);
  WriteImage("0.png", 7);
  CameraOptions options;
  std::string seen;
  options.sim_factory = [&](const CameraUrl& url, const CameraOptions&) {
    seen = url.target;
    return OpenDirSource(dir_.string(), -1);
  };
  auto sim = OpenCamera("sim:room", options);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  EXPECT_EQ(seen, "room");
  auto g = (*sim)->Grab(100);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->frame.image.at<uint8_t>(0, 0), 7);
}

TEST_F(FrameSourceTest, VideoFileReplaysAndEnds) {
  const fs::path file = dir_ / "clip.avi";
  {
    cv::VideoWriter writer(file.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                           cv::Size(64, 48), true);
    if (!writer.isOpened()) GTEST_SKIP() << "this OpenCV cannot write MJPG AVI files";
    for (int i = 0; i < 4; ++i)
      writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(i * 60, i * 60, i * 60)));
  }
  CameraOptions options;
  options.fps = -1;
  auto source = OpenCamera("video:" + file.string(), options);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_EQ((*source)->size(), cv::Size(64, 48));
  int frames = 0;
  for (int i = 0; i < 10; ++i) {
    auto g = (*source)->Grab(2000);
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    if (g->status == GrabStatus::kEndOfStream) break;
    ASSERT_EQ(g->status, GrabStatus::kFrame);
    EXPECT_NEAR(g->frame.image.at<cv::Vec3b>(10, 10)[0], frames * 60, 12);
    ++frames;
  }
  EXPECT_EQ(frames, 4);
}

TEST(CameraMatchTest, RefusesAnotherCameraWithTheDifference) {
  Camera map_camera{640, 480, 520, 520, 320, 240, {0.1, -0.2, 0, 0}, "pike"};
  Camera same = map_camera;
  same.distortion = {0.1, -0.2, 0, 0, 0};  // a missing k3 is zero
  same.fx += 0.2;
  same.name = "other name";
  EXPECT_TRUE(CheckCameraMatches(same, "cam.yaml", map_camera, "map m.db").ok());

  Camera other = map_camera;
  other.fx = 600;
  other.distortion[0] = 0.3;
  const Status s = CheckCameraMatches(other, "cam.yaml", map_camera, "map m.db");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("calibration cam.yaml does not match the camera of map m.db"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("fx 600 vs 520"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("distortion[0] 0.3 vs 0.1"), std::string::npos) << s.message();

  Camera smaller = map_camera;
  smaller.width = 320;
  smaller.height = 240;
  const Status t = CheckCameraMatches(smaller, "cam.yaml", map_camera, "map m.db");
  EXPECT_NE(t.message().find("image size 320x240 vs 640x480"), std::string::npos) << t.message();

  const Status u =
      CheckFrameSize(map_camera, "cam.yaml", cv::Size(320, 240), "camera v4l2:/dev/video0");
  ASSERT_FALSE(u.ok());
  EXPECT_NE(u.message().find("640x480 images but camera v4l2:/dev/video0 delivers 320x240"),
            std::string::npos);
}

}  // namespace
}  // namespace vmap
