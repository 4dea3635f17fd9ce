// The similarity of the current frame to the most recent key image, for each feature family of
// the thesis, as key-image selection uses it (5.2.2, 6.2.2, 7.2.1). A tracker is reset on a key
// image, then stepped with the frames that follow it, in order; each step says how much of the key
// image is still seen. Inputs are prepared once per frame (PreparedFrame) so that the expensive
// detection can run on another thread than the tracking.
//
// Thread safety: a tracker is used by one thread; PreparedFrame is a value.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/features/lines.h"
#include "libmap/features/points.h"

namespace vmap {

enum class KeyFamily { kMi, kLines, kLinesPoints };
const char* KeyFamilyName(KeyFamily f);  // "mi", "lines", "lines+points" (key_images.family)
StatusOr<KeyFamily> ParseKeyFamily(std::string_view name);

// Thresholds of the selection rules. Defaults are the thesis's values where it gives them
// (20 lines, inlier ratio 0.5); the others were tuned on the simulator's worlds (see
// select_keys_test.cc) to give the key-image density of the thesis's Table 7.1.
struct SelectionThresholds {
  // Lines (6.2.2): a new key image when fewer lines survive three-view matching, or when the
  // trifocal RANSAC inlier ratio falls below min_inlier_ratio.
  int min_lines = 20;
  double min_inlier_ratio = 0.5;
  // Lines + points (7.2.1): n_L(I_k, I_c-1, I_c) + n_P(I_k, I_c) < epsilon.
  int min_features = 80;
  // Mutual information (5.2.2): MI(I_c, I_k) / MI(I_k, I_k) below min_mi_ratio, or a registration
  // shift larger than max_shift_fraction of the image width.
  double min_mi_ratio = 0.55;
  double max_shift_fraction = 0.15;
  int mi_downscale = 2;  // MI is computed on images reduced by this factor (1 = full size)
  // Low-texture views (plain corridor walls) may hold fewer features than min_lines or
  // min_features even in consecutive frames; the absolute rules would then make every frame a key
  // image. A vmap extension: the threshold is at most this fraction of the features the key image
  // itself has (never below 3). Below 13 three-view lines the trifocal check cannot run and the
  // chained lines count unverified.
  double max_threshold_fraction = 0.5;
  // A vmap rule for every family: consecutive key images at most this far apart along the
  // odometry (m; 0 = no cap; no effect without odometry). Lines + points keep n_L + n_P above
  // epsilon for over a metre on a straight (the corners stay in view), but navigation compares
  // the current image with I_N ahead: beyond about half a metre KLT loses I_N's corners (their
  // scale changes more than the tracker's model allows) and lines no longer match between the key
  // images. 0.5 m is the sparse end of the thesis's Table 7.1.
  double max_spacing_m = 0.5;
  // A vmap rule for every family, the same for turns: consecutive key images at most this much
  // odometry heading apart (rad; 0 = no cap; no effect without odometry). Navigation compares the
  // current image with I_N ahead; in a sharp turn two key images 0.27 rad (15 deg) apart left the
  // robot, halfway, facing a view it matched to I_N by one line and floor tiles (simulator room,
  // second corner: the lines law turned the wrong way and the robot ran 9 cm wide).
  // 0.12 rad: lines lateral p95 in the room over seeds 1, 22, 31-34 went from 2.4-15.7 cm to
  // 1.7-4.6 cm, with 33 key images instead of 29 over its first 6 m.
  double max_rotation_rad = 0.12;

  Status Validate() const;
};

// What each family needs of a frame, computed once.
struct PreparedFrame {
  int64_t index = -1;        // frame index in the sequence
  cv::Mat gray;              // 8-bit, full size
  cv::Mat mi_image;          // gray reduced by mi_downscale (MI family)
  std::optional<DetectedLines> lines;           // lines families
  std::optional<TrackingImage> tracking;        // lines+points: KLT pyramid and gradients
};

// Detection state for one thread (owns the line detector).
class FramePreparer {
 public:
  // `current_only` (lines+points): PreparedFrame::tracking holds only what a current frame needs
  // (PrepareCurrentTracking); the lines+points tracker completes it for the frames that become
  // key images, with the same result. Saves the gradients of every other frame.
  FramePreparer(KeyFamily family, const SelectionThresholds& thresholds, bool current_only = false);
  StatusOr<PreparedFrame> Prepare(int64_t index, const cv::Mat& image) const;

 private:
  KeyFamily family_;
  SelectionThresholds thresholds_;
  bool current_only_ = false;
  std::unique_ptr<LineDetector> detector_;
};

struct TrackStep {
  bool similar = false;  // the key image is still represented: no new key image needed
  int threshold = 0;     // the count `shared()` was held to (lines, lines+points); 0 for MI
  int lines = 0;         // lines surviving three-view matching + trifocal RANSAC (or two-view right after the key)
  int points = 0;        // corners tracked and surviving 5-point RANSAC
  double mi_ratio = 0.0; // MI(I_c, I_k) / MI(I_k, I_k)
  double shift_px = 0.0; // |registration shift| at full resolution
  int shared() const { return lines + points; }
};

class KeyTracker {
 public:
  virtual ~KeyTracker() = default;
  // The new key image. Its corners (lines+points) are detected here, and its tracking image is
  // completed when it was prepared as a current frame only.
  virtual Status Reset(const PreparedFrame& key) = 0;
  // The next frame after the key image (frames must come in order).
  virtual StatusOr<TrackStep> Step(const PreparedFrame& frame) = 0;
  // Corners of the current key image (lines+points; empty otherwise), pixels.
  virtual const std::vector<cv::Point2f>& key_corners() const = 0;
};

// `camera` gives the intrinsics for the 5-point RANSAC (lines+points).
std::unique_ptr<KeyTracker> MakeKeyTracker(KeyFamily family, const SelectionThresholds& thresholds,
                                           const Camera& camera);

}  // namespace vmap
