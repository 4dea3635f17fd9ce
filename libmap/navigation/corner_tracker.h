// Lines + points: the key images' FAST corners tracked into the current view by KLT (7.2.2),
// verified by the essential matrix's RANSAC, with the relative pose of the view and I_N (is the
// camera ahead of I_N's place?) and the place along the edge by the corners' expansion.
// Keeps per key image where its corners were last seen (the next frame's KLT predictions), and
// per edge the corners of I_P and I_N that are one scene point and the edge's two-view geometry.
#pragma once

#include <map>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "libmap/geometry/essential.h"
#include "libmap/navigation/nav_frame.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/nav_route.h"

namespace vmap {

struct TrackedCorners {
  std::vector<uint8_t> inlier;     // per corner of the key image
  std::vector<cv::Point2f> where;  // its position in I_a (valid where inlier)
  int count = 0;
  bool pose_known = false;         // enough inliers to estimate the relative pose
  bool ahead = false;              // the camera of I_a is ahead of the key image's
  double expansion = 0;            // PatternExpansion of the inliers, I_a over the key image
};

class CornerTracker {
 public:
  CornerTracker(const NavRoute& route, const NavCamera& camera, const NavTuning& tuning, const NavProfile& profile);

  // Key image k's corners tracked into the view, RANSAC inliers only. `pose`: also estimate the
  // relative pose (pose_known, ahead); only I_N's is used, and it is the costliest part after
  // the KLT itself.
  TrackedCorners Track(const NavFrame& frame, int k, bool pose);
  // The place along the edge (I_P = p, I_N = p + 1) by the corners' expansion, given I_N's
  // tracked corners `tn`; nullopt where too few pairs agree.
  std::optional<double> EdgeFraction(const NavFrame& frame, int p, const TrackedCorners& tn);
  // Drops the caches of key images other than prev .. prev + 2.
  void Keep(int prev);

 private:
  std::optional<double> ShiftRotation(int k, const NavFrame& c) const;
  void AddTurnedFirstTracks(int k, const NavFrame& c, std::vector<TrackedPoint>* tr) const;
  std::optional<EssentialRansacResult> FitTracked(const NavKey& key, const std::vector<TrackedPoint>& tr,
                                                  std::vector<cv::Point2f>* a, std::vector<cv::Point2f>* b) const;
  int EssentialInliers(const NavKey& key, const std::vector<TrackedPoint>& tr) const;
  std::optional<bool> Ahead(const std::vector<cv::Point2f>& key_px, const std::vector<cv::Point2f>& a_px,
                            const std::vector<uint8_t>& mask) const;
  const std::optional<Eigen::Matrix3d>& EdgeEssential(int p);
  bool EpipolarPair(int p, const cv::Point2f& x, const cv::Point2f& y);

  const NavRoute& route_;
  const NavCamera& camera_;
  const NavTuning& tuning_;
  const NavProfile& profile_;
  // Where each key image's corners were last seen in I_a (route position).
  std::map<int, std::vector<cv::Point2f>> predicted_;
  // Per edge (I_P's route position): corners of I_P and of I_N that are one scene point.
  std::map<int, std::vector<std::pair<int, int>>> edge_corners_;
  // Per edge: the essential matrix of I_P's corners tracked into I_N; nullopt where it failed.
  std::map<int, std::optional<Eigen::Matrix3d>> edge_essential_;
};

}  // namespace vmap
