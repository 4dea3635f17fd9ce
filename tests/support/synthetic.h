// Synthetic teach sequences for tests: a camera sliding along a procedurally textured wall,
// written as image files with a matching camera.yaml and odometry.csv. Deterministic for a seed.
#pragma once

#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace vmap::testing {

struct SyntheticOptions {
  int frames = 10;
  int width = 160;
  int height = 120;
  std::string extension = ".png";  // ".png" or ".jpg"
  std::string prefix = "img";      // files are prefix + index (no zero padding) + extension
  unsigned seed = 1;
};

// Frame `i` of the sequence (8-bit BGR).
cv::Mat SyntheticFrame(const SyntheticOptions& o, int i);

// Writes frames into dir/frames, dir/camera.yaml (OpenCV format) and dir/odometry.csv
// (one row per frame, by file name, x = 0.05 * i metres).
void WriteSyntheticSequence(const std::filesystem::path& dir, const SyntheticOptions& o);

}  // namespace vmap::testing
