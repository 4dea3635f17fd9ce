#include "tests/support/synthetic.h"

#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "libmap/core/types.h"
#include "libmap/io/calibration.h"

namespace vmap::testing {

namespace fs = std::filesystem;

cv::Mat SyntheticFrame(const SyntheticOptions& o, int i) {
  // A wide wall texture with rectangles and lines; the frame is a window sliding right by 4 px.
  cv::Mat wall(o.height, o.width + 4 * o.frames + 8, CV_8UC3, cv::Scalar(90, 100, 110));
  cv::RNG rng(o.seed);
  for (int k = 0; k < 40; ++k) {
    const cv::Point a(rng.uniform(0, wall.cols), rng.uniform(0, wall.rows));
    const cv::Point b(a.x + rng.uniform(5, 40), a.y + rng.uniform(5, 40));
    cv::rectangle(wall, a, b, cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)),
                  cv::FILLED);
  }
  for (int x = 0; x < wall.cols; x += 23) cv::line(wall, {x, 0}, {x, wall.rows}, cv::Scalar(20, 20, 20), 1);
  cv::Mat noise(wall.size(), CV_8UC3);
  cv::randu(noise, 0, 24);
  wall += noise;
  return wall(cv::Rect(4 * i, 0, o.width, o.height)).clone();
}

void WriteSyntheticSequence(const fs::path& dir, const SyntheticOptions& o) {
  fs::create_directories(dir / "frames");
  std::ofstream odo(dir / "odometry.csv");
  odo << "frame,timestamp,x,y,theta\n";
  for (int i = 0; i < o.frames; ++i) {
    const std::string name = o.prefix + std::to_string(i) + o.extension;
    cv::imwrite((dir / "frames" / name).string(), SyntheticFrame(o, i));
    odo << name << "," << 0.1 * i << "," << 0.05 * i << ",0,0\n";
  }
  Camera cam;
  cam.width = o.width;
  cam.height = o.height;
  cam.fx = cam.fy = 0.8 * o.width;
  cam.cx = o.width / 2.0;
  cam.cy = o.height / 2.0;
  (void)SaveCameraYaml(cam, dir / "camera.yaml");
}

}  // namespace vmap::testing
