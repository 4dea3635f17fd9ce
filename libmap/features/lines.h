// Line segment features (thesis 2.1.2, 6.2.1): EDLines detection (cv::ximgproc::EdgeDrawing),
// LBD binary descriptors (those of cv::line_descriptor, the Zhang-Koch implementation, computed
// by a faster equivalent in lines.cc), pairwise matching
// by descriptor plus the geometric consistency of [ZK13], and three-view chaining.
//
// All coordinates are pixels of the image the lines were detected in.
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/geometry/line2.h"

namespace vmap {

// Detected lines of one image: value type, cheap to move. Row k of `descriptors` (CV_8U, 32
// bytes = 256 bits LBD) describes segments[k]. Segments are oriented so that the brighter side
// is on the left of start -> end (image y axis down), which is what makes LBD comparable.
struct DetectedLines {
  std::vector<LineSegment2> segments;
  cv::Mat descriptors;
  int image_width = 0;
  int image_height = 0;
  int size() const { return static_cast<int>(segments.size()); }
};

struct LineDetectorOptions {
  int min_length_px = 25;         // shorter segments are dropped (they match poorly)
  int max_lines = 250;            // the longest are kept
  int gradient_threshold = 20;    // EdgeDrawing GradientThresholdValue
  // LBD with AVX2 when the CPU has it. The descriptors are the same either way (bit for bit, and
  // those of OpenCV's BinaryDescriptor); false is for tests of the portable path.
  bool simd = true;
  Status Validate() const;
};

// Owns the OpenCV detector and descriptor objects. Not thread-safe: one per thread.
class LineDetector {
 public:
  explicit LineDetector(const LineDetectorOptions& options = {});
  ~LineDetector();
  LineDetector(const LineDetector&) = delete;
  LineDetector& operator=(const LineDetector&) = delete;

  // `image`: 8-bit gray or BGR. InvalidArgument for an empty or non-8-bit image or bad options.
  StatusOr<DetectedLines> Detect(const cv::Mat& image);

 private:
  struct Impl;
  LineDetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

struct LineMatch {
  int a = -1;         // index into the first DetectedLines
  int b = -1;         // index into the second
  int distance = 0;   // LBD Hamming distance, bits
};

struct LineMatchOptions {
  int max_distance = 80;              // Hamming bits (of 256)
  double ratio = 0.9;                 // best / second best distance (1 disables)
  bool cross_check = true;            // best match in both directions
  double max_angle_change_deg = 25;   // per match, relative to the dominant rotation
  double min_length_ratio = 0.4;      // shorter / longer length
  // Pairwise consistency [ZK13]: for two matches (i, j) the angle between lines i and j and the
  // projection ratio of j's midpoint on i must agree between the images.
  bool geometric_check = true;
  double pair_angle_sigma_deg = 8.0;
  double pair_ratio_sigma = 0.3;
  double min_support = 0.25;          // mean consistency with the accepted matches
};

// Pairwise matching of `a` against `b`; sorted by `a`. Never fails: no lines, no matches.
std::vector<LineMatch> MatchLines(const DetectedLines& a, const DetectedLines& b,
                                  const LineMatchOptions& options = {});

struct LineTripletMatch {
  int i0 = -1, i1 = -1, i2 = -1;  // indices into the three DetectedLines
};

// Three-view chaining (6.2.1): lines of view 0 matched to view 1, then only those matched lines
// of view 0 matched to view 2; triplets where both exist. `m01` may pass precomputed 0-1 matches
// (e.g. between two key images); when null they are computed.
std::vector<LineTripletMatch> MatchThreeViews(const DetectedLines& v0, const DetectedLines& v1,
                                              const DetectedLines& v2, const LineMatchOptions& options = {},
                                              const std::vector<LineMatch>* m01 = nullptr);

}  // namespace vmap
