// Point features (thesis 2.1.2, 7.2): FAST corners tracked by pyramidal KLT with the isotropic
// scale + contrast model of [DSRC11], and ORB wide-baseline matching (ratio test + cross-check)
// for initial localization (the thesis used SURF, absent from Debian's OpenCV).
//
// All coordinates are pixels.
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"

namespace vmap {

struct CornerOptions {
  int max_corners = 500;
  int fast_threshold = 12;   // FAST intensity threshold
  int border_px = 12;        // corners closer to the border are dropped (tracking window)
  int grid = 8;              // the strongest corners per cell of a grid x grid partition
};

// FAST-9 with non-maximum suppression; the strongest per grid cell so that corners cover the
// image. `image`: 8-bit gray or BGR.
std::vector<cv::Point2f> DetectCorners(const cv::Mat& image, const CornerOptions& options = {});

struct TrackOptions {
  int window_px = 13;          // pyramidal LK window (the refinement polishes its result)
  int pyramid_levels = 3;
  // [DSRC11] refinement of every LK track against the reference patch, model
  //   T(u) ~ a I(c + s u) + b   (isotropic scale s, contrast a, brightness b, centre c)
  // by Gauss-Newton. Plain LK (false) assumes s = 1, a = 1, b = 0; see points.cc for when that is
  // equivalent.
  bool scale_contrast_model = true;
  int patch_radius_px = 5;
  double max_scale_change = 0.35;    // |s - 1| above this: lost
  double max_residual = 0.5;         // RMS residual / std of the patch above this: lost
  double max_forward_backward_px = 1.0;  // LK back-tracking check (plain model only)
  // The refinement with AVX2 when the CPU has it; the tracks are the same either way (bit for
  // bit); false is for tests of the portable path.
  bool simd = true;
};

struct TrackedPoint {
  int index = -1;            // into the reference points
  cv::Point2f position;      // in the current image
  float scale = 1.0f;        // s of the model (1 with plain LK)
  float gain = 1.0f;         // a
  float bias = 0.0f;         // b
  float residual = 0.0f;     // normalized RMS residual of the patch
};

// An image prepared once for tracking, as reference (key image, kept with the map) or as current
// frame (shared by the trackings against several key images): LK pyramid, float copy, gradients.
struct TrackingImage {
  std::vector<cv::Mat> pyramid;   // cv::buildOpticalFlowPyramid output
  cv::Mat intensity, grad_x, grad_y;  // CV_32F, full resolution
  cv::Size size;
};
TrackingImage PrepareTracking(const cv::Mat& image, const TrackOptions& options = {});
// Only what the current image of TrackCorners needs: the pyramid without derivatives and the
// intensity, no gradients. Cheaper, for frames that are tracked into and may never be a
// reference; such an image cannot be one (the tracks against it are those of PrepareTracking).
TrackingImage PrepareCurrentTracking(const cv::Mat& image, const TrackOptions& options = {});

std::vector<TrackedPoint> TrackCorners(const TrackingImage& reference, const TrackingImage& current,
                                       const std::vector<cv::Point2f>& points, const TrackOptions& options = {},
                                       const std::vector<cv::Point2f>* predicted = nullptr);

// Corners of a reference image (a key image) prepared once for tracking into many frames: the
// patches and normal matrices of the [DSRC11] refinement, which the TrackCorners above makes again
// on every call. A value, cheap to copy: the patches are immutable and shared.
struct ReferenceCorners {
  TrackingImage image;
  std::vector<cv::Point2f> points;
  int patch_radius_px = 0;  // the TrackOptions::patch_radius_px the patches were made with
  struct Patches;           // points.cc
  std::shared_ptr<const Patches> patches;
};
// `reference`: from PrepareTracking (an image without gradients tracks no corner with the model).
ReferenceCorners PrepareReferenceCorners(const TrackingImage& reference, const std::vector<cv::Point2f>& points,
                                         const TrackOptions& options = {});

// The same tracks as TrackCorners(reference.image, current, reference.points, options, predicted),
// faster. (With another patch radius than `reference` was prepared with, the patches are made
// again.)
std::vector<TrackedPoint> TrackCorners(const ReferenceCorners& reference, const TrackingImage& current,
                                       const TrackOptions& options = {},
                                       const std::vector<cv::Point2f>* predicted = nullptr);

// Tracks `points` of `reference` into `current` (same size, 8-bit). `predicted` (optional, same
// length) initializes LK, e.g. with positions in the previous frame. Lost points are omitted.
std::vector<TrackedPoint> TrackCorners(const cv::Mat& reference, const cv::Mat& current,
                                       const std::vector<cv::Point2f>& points, const TrackOptions& options = {},
                                       const std::vector<cv::Point2f>* predicted = nullptr);

// ORB keypoints and descriptors (CV_8U, 32 bytes per row).
struct DescribedPoints {
  std::vector<cv::Point2f> points;
  cv::Mat descriptors;
  int size() const { return static_cast<int>(points.size()); }
};
DescribedPoints DetectOrb(const cv::Mat& image, int max_points = 1000);

struct PointMatch {
  int a = -1, b = -1;
  int distance = 0;
};

// Brute-force Hamming k=2 with Lowe's ratio test and a cross-check. (At <= 2000 points, brute force
// with popcount beats an LSH index: building it costs more than it saves.)
std::vector<PointMatch> MatchDescribedPoints(const DescribedPoints& a, const DescribedPoints& b,
                                             double ratio = 0.8);

}  // namespace vmap
