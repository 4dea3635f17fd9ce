#include "libmap/io/calibration.h"

#include <filesystem>

#include <gtest/gtest.h>

namespace vmap {
namespace {

const char* kOpenCvYaml = R"(%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 525., 0., 319.5, 0., 526., 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.1, 0.01, 0., 0., 0. ]
)";

const char* kRosYaml = R"(image_width: 752
image_height: 480
camera_name: pike
camera_matrix:
  rows: 3
  cols: 3
  data: [420.5, 0, 355.2, 0, 420.6, 250.3, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.2966, 0.0808, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
)";

TEST(Calibration, OpenCvFormat) {
  auto cam = ParseCameraYaml(kOpenCvYaml, "cam.yaml");
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  EXPECT_EQ(cam->width, 640);
  EXPECT_EQ(cam->height, 480);
  EXPECT_DOUBLE_EQ(cam->fx, 525.0);
  EXPECT_DOUBLE_EQ(cam->fy, 526.0);
  EXPECT_DOUBLE_EQ(cam->cx, 319.5);
  EXPECT_DOUBLE_EQ(cam->cy, 239.5);
  ASSERT_EQ(cam->distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(cam->distortion[0], -0.1);
}

TEST(Calibration, RosFormat) {
  auto cam = ParseCameraYaml(kRosYaml, "ros.yaml");
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  EXPECT_EQ(cam->width, 752);
  EXPECT_DOUBLE_EQ(cam->fx, 420.5);
  EXPECT_DOUBLE_EQ(cam->cy, 250.3);
  EXPECT_EQ(cam->name, "pike");
  EXPECT_EQ(cam->distortion.size(), 5u);
}

TEST(Calibration, SaveThenLoadRoundTrips) {
  Camera c;
  c.width = 320;
  c.height = 240;
  c.fx = 300.25;
  c.fy = 301.5;
  c.cx = 160.0;
  c.cy = 120.5;
  c.distortion = {0.1, -0.02, 0.001, 0.0005, 0.003};
  const auto path = std::filesystem::path(::testing::TempDir()) / "vmap_cam_roundtrip.yaml";
  ASSERT_TRUE(SaveCameraYaml(c, path).ok());
  auto back = LoadCameraYaml(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(*back, c);
}

TEST(Calibration, ErrorsNameFileAndLine) {
  auto bad = ParseCameraYaml("image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 2]\n",
                             "bad.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("bad.yaml:4"), std::string::npos) << bad.status().message();
  auto syntax = ParseCameraYaml("image_width: 640\nimage_height: [480\n", "syntax.yaml");
  ASSERT_FALSE(syntax.ok());
  EXPECT_NE(syntax.status().message().find("syntax.yaml:"), std::string::npos);
  auto missing = ParseCameraYaml("image_width: 640\n", "m.yaml");
  EXPECT_NE(missing.status().message().find("image_height"), std::string::npos);
  auto skew = ParseCameraYaml(
      "image_width: 2\nimage_height: 2\ncamera_matrix: {rows: 3, cols: 3, data: [1, 0.5, 1, 0, 1, 1, 0, 0, 1]}\n", "s.yaml");
  EXPECT_NE(skew.status().message().find("skew"), std::string::npos);
  auto fish = ParseCameraYaml(std::string(kRosYaml) + "\n", "f.yaml");
  EXPECT_TRUE(fish.ok());
  std::string eq = kRosYaml;
  eq.replace(eq.find("plumb_bob"), 9, "equidistant");
  EXPECT_NE(ParseCameraYaml(eq, "e.yaml").status().message().find("equidistant"), std::string::npos);
  EXPECT_EQ(LoadCameraYaml("/nonexistent/cam.yaml").status().code(), StatusCode::kNotFound);
}

TEST(Odometry, ParsesNamesIndicesAndBlankTimestamps) {
  auto rows = ParseOdometryCsv("frame,timestamp,x,y,theta\r\n0,0.0,0,0,0\n# comment\n\nimg_0002.png,,1.5,-2,0.25\n", "o.csv");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[0].index, 0);
  EXPECT_EQ((*rows)[1].name, "img_0002.png");
  EXPECT_FALSE((*rows)[1].timestamp.has_value());
  EXPECT_DOUBLE_EQ((*rows)[1].pose.x, 1.5);
  EXPECT_DOUBLE_EQ((*rows)[1].pose.theta, 0.25);
  EXPECT_EQ((*rows)[1].line, 5);
}

TEST(Odometry, MalformedRowsNameTheLine) {
  const struct {
    const char* text;
    const char* expect;
  } cases[] = {
      {"frame,time,x,y,theta\n", "o.csv:1"},
      {"frame,timestamp,x,y,theta\n0,0,1,2\n", "o.csv:2: expected 5 columns"},
      {"frame,timestamp,x,y,theta\n0,0,1,2,3\n1,0,abc,2,3\n", "o.csv:3: x 'abc'"},
      {"frame,timestamp,x,y,theta\n0,0,1,2,nan\n", "o.csv:2: theta"},
      {"frame,timestamp,x,y,theta\n0,0,1,2,3\n0,1,1,2,3\n", "o.csv:3: frame 0 appears twice"},
      {"frame,timestamp,x,y,theta\n0,zz,1,2,3\n", "o.csv:2: timestamp"},
      {"", "empty odometry file"},
  };
  for (const auto& c : cases) {
    auto r = ParseOdometryCsv(c.text, "o.csv");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(c.expect), std::string::npos) << r.status().message();
  }
}

}  // namespace
}  // namespace vmap
