// `mapctl match`: the diagnostic a user runs to see why two (or three) views do or do not match.
// Loads the images, runs one feature family of the measurement layer (mutual information, lines,
// points, or lines + points) exactly as navigation does, and reports the counts at each stage.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "libmap/core/status.h"

namespace vmap {

enum class MatchFeatures { kMi, kLines, kPoints, kLinesPoints };
const char* MatchFeaturesName(MatchFeatures f);  // "mi", "lines", "points", "lines+points"
StatusOr<MatchFeatures> ParseMatchFeatures(std::string_view name);

enum class PointsMode {
  kMatch,  // ORB, ratio test + cross-check (wide baseline, initial localization)
  kTrack,  // FAST corners of A tracked into B by KLT with the scale/contrast model (navigation)
};

struct MatchOptions {
  std::vector<std::filesystem::path> images;   // 2 or 3 PNG/JPEG files: A, B[, C]
  MatchFeatures features = MatchFeatures::kLinesPoints;
  PointsMode points_mode = PointsMode::kMatch;
  std::optional<std::filesystem::path> camera_file;  // calibration YAML; without it a pinhole
                                                     // with f = image width, centred, is assumed
  std::optional<std::filesystem::path> draw_file;    // PNG with the matches drawn side by side
  Status Validate() const;
};

struct LineReport {
  std::vector<int> detected;        // per image
  int matched = 0;                  // A-B pairwise matches (descriptor + geometric consistency)
  std::optional<int> three_view;    // A-B-C chained triplets (three images only)
  int inliers = 0;                  // trifocal RANSAC inliers (three images); = matched with two,
                                    // lines having no two-view geometric test
};

struct PointReport {
  std::vector<int> detected;  // A, B
  int matched = 0;            // A-B matched (or tracked) points
  int inliers = 0;            // surviving the 5-point essential RANSAC
};

struct MiReport {
  double value = 0.0;                                // MI at the registration optimum (nats)
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();   // B(x + shift) ~ A(x), pixels
};

struct MatchReport {
  MatchFeatures features = MatchFeatures::kLinesPoints;
  std::optional<LineReport> lines;
  std::optional<PointReport> points;
  std::optional<MiReport> mi;
  bool camera_assumed = false;  // no --camera: the intrinsics were guessed
};

// Errors name the file and the problem: NotFound / Corruption for unreadable images,
// InvalidArgument for mismatched sizes or options.
StatusOr<MatchReport> RunMatch(const MatchOptions& options);

// {"features": "...", "lines": {"detected": [..], "matched": n, "three_view": n, "inliers": n},
//  "points": {"detected": [nA, nB], "matched": n, "inliers": n}, "mi": {"value": x, "shift": [dx, dy]}}
// with only the fields that apply.
nlohmann::json ToJson(const MatchReport& report);
std::string ToText(const MatchReport& report);

}  // namespace vmap
