// Test helper: real frames from ../shared/data/real (never copied into the repository).
#pragma once

#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>

namespace vmap::testing {

inline std::filesystem::path SharedData() { return std::filesystem::path(VMAP_SHARED_DATA_DIR) / "real"; }

inline std::filesystem::path OfficeFrame(int n) {
  char name[32];
  std::snprintf(name, sizeof(name), "rgb%05d.png", n);
  return SharedData() / "office_realsense" / "rgb" / name;
}

inline std::filesystem::path DeskFrame(int n) {
  char name[32];
  std::snprintf(name, sizeof(name), "img_%04d.jpg", n);
  return SharedData() / "desk_checkerboard" / "images" / name;
}

inline cv::Mat LoadGray(const std::filesystem::path& p) { return cv::imread(p.string(), cv::IMREAD_GRAYSCALE); }

}  // namespace vmap::testing

#define VMAP_REQUIRE_FILE(path)                                                   \
  do {                                                                            \
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "missing " << (path);     \
  } while (false)
