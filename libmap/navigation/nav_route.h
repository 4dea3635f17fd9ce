// A route of the visual memory loaded for navigation (thesis 4, 5.2.3, 6.2.3, 7.2.2): its key
// images in driving order with every feature the chosen family needs per frame, and what can be
// computed once between consecutive key images (their line matches), so that
// the per-frame work is only against the current image.
//
// Features stored by `mapctl select-keys` are used as they are; a family the route was not mapped
// with (e.g. lines on an MI route) is computed here from the stored key images.
// Thread safety: a NavRoute is immutable after loading and may be shared between threads.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/features/lines.h"
#include "libmap/features/points.h"
#include "libmap/mapping/trackers.h"
#include "libmap/similarity/thumbnail.h"
#include "libmap/store/map_store.h"

namespace vmap {

struct NavKey {
  KeyId id;
  int64_t frame_index = 0;          // index in the teach sequence of its source frame
  std::optional<Pose2> odometry;    // teach odometry of that frame
  cv::Mat gray;                     // 8-bit, full size
  cv::Mat mi_image;                 // gray reduced by NavRouteOptions::mi_downscale (MI), then
                                    // NormalizeMiGain with mi_gain_normalize
  cv::Mat mi_score_image;           // the same before NormalizeMiGain (initial localization)
  cv::Mat thumbnail;                // CV_32F, zero mean, unit norm: the global descriptor of the shortlist
  DetectedLines lines;              // lines families
  std::vector<cv::Point2f> corners; // lines+points: FAST corners tracked at navigation time
  std::optional<TrackingImage> tracking;  // lines+points
  std::optional<ReferenceCorners> reference;  // lines+points: `corners` prepared for tracking into frames
  DescribedPoints orb;              // lines+points: wide-baseline points for initial localization
};

// What is precomputed between key images k and k + 1 of the route.
struct NavEdge {
  std::vector<LineMatch> lines_forward;   // lines of k (a) matched in k + 1 (b)
  std::vector<LineMatch> lines_backward;  // lines of k + 1 (a) matched in k (b)
  double length_m = -1.0;                 // odometry path length between them; < 0 unknown
};

struct NavRoute {
  std::string name;
  KeyFamily family = KeyFamily::kLinesPoints;  // the family navigation uses
  KeyFamily mapped_family = KeyFamily::kLinesPoints;  // the family the route was mapped with
  std::string sequence;      // the teach sequence's name ("" when the route has none)
  Camera camera;             // intrinsics of the key images
  int mi_downscale = 2;
  bool mi_gain_normalized = false;  // NavRouteOptions::mi_gain_normalize
  std::vector<NavKey> keys;  // in driving order
  std::vector<NavEdge> edges;  // edges[k]: keys[k] -> keys[k + 1]; size keys - 1
};

struct NavRouteOptions {
  std::optional<KeyFamily> family;  // default: the family the route was mapped with
  int mi_downscale = 2;             // MI on images reduced by this factor
  // MI: the images of the law, the zoom and the switching rules (each key image's and each
  // current one) are scaled so that their BrightLevel is 255 (NormalizeMiGain), which takes out a
  // global light gain before MI's fixed bins (5.7). Initial localization scores the images as
  // they are: on teach frames (the same light) the scaled images localized one frame of 14 two
  // key images off. The alternatives tried (a stretch of both ends, the current image put on each
  // key image's grey scale) and their runs are in docs/navigation-journal.md.
  bool mi_gain_normalize = true;
  int max_corners = 300;            // FAST corners per key image tracked at navigation time
  int max_orb = 1000;               // ORB points per key image for initial localization
  // MI: each key image's ORB points as well (the stored ones, else detected here), for initial
  // localization by points (LocalizationTuning::mi_initial_points; RouteOptionsFor in
  // navigator.h leaves them out where that option is off).
  bool mi_points = true;
  Status Validate() const;
};

// Loads route `route` of an open map: NotFound when there is no such route, FailedPrecondition
// when it has fewer than two key images or its key images lack a camera, Corruption when a
// stored image or feature blob does not decode.
StatusOr<std::shared_ptr<const NavRoute>> LoadNavRoute(MapStore& store, const std::string& route,
                                                       const NavRouteOptions& options = {});

}  // namespace vmap
