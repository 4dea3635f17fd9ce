// Routes built by hand for the unit tests of the Navigator's components (taught path, place,
// switching, progress, servo): key images with odometry headings and edges with taught lengths,
// no images, no renderer and no simulator.
#pragma once

#include <cmath>
#include <optional>
#include <vector>

#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/nav_route.h"
#include "libmap/navigation/view_measure.h"

namespace vmap::units {

// A 640 x 480 pinhole camera, f = 500 px, no distortion.
inline Camera TestCamera() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

// A route of headings.size() key images: key k's odometry heading headings[k] (nullopt: the key
// image has no odometry), edge k's taught length lengths[k] (< 0: unknown). Positions follow the
// edges on the heading of their first key image (the components read only headings and lengths).
inline NavRoute MakeRoute(const std::vector<std::optional<double>>& headings, const std::vector<double>& lengths,
                          KeyFamily family = KeyFamily::kLines) {
  NavRoute r;
  r.name = "units";
  r.family = r.mapped_family = family;
  r.camera = TestCamera();
  double x = 0, y = 0;
  for (size_t k = 0; k < headings.size(); ++k) {
    NavKey key;
    key.id = KeyId{int64_t(k + 1)};
    key.frame_index = int64_t(10 * k);
    if (headings[k]) key.odometry = Pose2{x, y, *headings[k]};
    if (k < lengths.size() && headings[k] && lengths[k] > 0) {
      x += lengths[k] * std::cos(*headings[k]);
      y += lengths[k] * std::sin(*headings[k]);
    }
    r.keys.push_back(key);
  }
  for (size_t k = 0; k + 1 < headings.size(); ++k) {
    NavEdge e;
    e.length_m = k < lengths.size() ? lengths[k] : -1.0;
    r.edges.push_back(e);
  }
  return r;
}

// A straight route of n key images, edges of `length` m.
inline NavRoute StraightRoute(int n, double length, KeyFamily family = KeyFamily::kLines) {
  return MakeRoute(std::vector<std::optional<double>>(size_t(n), 0.0), std::vector<double>(size_t(n - 1), length), family);
}

// Gives key image k `lines` (placeholder) line segments and `corners` corners: the counts the
// progress rules read.
inline void SetKeyFeatures(NavRoute& r, int k, int lines, int corners = 0) {
  NavKey& key = r.keys[size_t(k)];
  key.lines.segments.assign(size_t(lines), LineSegment2{});
  key.corners.assign(size_t(corners), cv::Point2f(0, 0));
}

// A view measure with only MI with I_N and I_NN set.
inline ViewMeasure MiMeasure(double n, double nn) {
  ViewMeasure m;
  m.mi_n = n;
  m.mi_nn = nn;
  return m;
}

}  // namespace vmap::units
