// Camera calibration files and odometry logs, the inputs of `mapctl import` and `navd`.
//
// Calibration: OpenCV FileStorage YAML ("%YAML:1.0", camera_matrix as !!opencv-matrix) and ROS
// camera_info YAML (camera_matrix: {rows, cols, data}) are both read; both carry image_width,
// image_height, camera_matrix and distortion_coefficients. Errors name the file and the line.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

StatusOr<Camera> LoadCameraYaml(const std::filesystem::path& path);
// Parses calibration text; `origin` names it in error messages.
StatusOr<Camera> ParseCameraYaml(const std::string& text, const std::string& origin);

// Writes the OpenCV FileStorage format (readable by LoadCameraYaml and cv::FileStorage).
Status SaveCameraYaml(const Camera& camera, const std::filesystem::path& path);

// One row of an odometry CSV (`frame,timestamp,x,y,theta`).
struct OdometryRow {
  int line = 0;                     // 1-based line in the file
  std::optional<int64_t> index;     // set when the frame column is an integer
  std::string name;                 // set otherwise: a frame file name
  std::optional<double> timestamp;  // seconds; empty column = unknown
  Pose2 pose;                       // metres, radians
};

// Reads an odometry CSV: a header line naming the columns frame,timestamp,x,y,theta, then one
// row per frame. Blank lines and lines starting with '#' are skipped. Duplicated frames, missing
// or non-finite numbers are errors naming the file and line.
StatusOr<std::vector<OdometryRow>> LoadOdometryCsv(const std::filesystem::path& path);
StatusOr<std::vector<OdometryRow>> ParseOdometryCsv(const std::string& text, const std::string& origin);

}  // namespace vmap
