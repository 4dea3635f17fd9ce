// Line segments and infinite lines of the image plane: the small value types the line features,
// the trifocal tensor and the line control law share.
//
// Coordinates are whatever the caller uses, pixel or normalized (K^-1 x); the functions never mix
// them. Homogeneous lines l = (a, b, c) mean a x + b y + c = 0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vmap {

// A segment from `start` to `end`. Its direction (start -> end) is meaningful for the line
// features (the image gradient is on a fixed side), not for the geometry.
struct LineSegment2 {
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  Eigen::Vector2d end = Eigen::Vector2d::Zero();

  double Length() const { return (end - start).norm(); }
  Eigen::Vector2d Midpoint() const { return 0.5 * (start + end); }
  // Angle of start -> end in radians, (-pi, pi].
  double Angle() const;
};

// The line through two points, scaled so that (a, b) has unit norm (then l . (x, y, 1) is the
// signed distance). Returns zero when the points coincide.
Eigen::Vector3d LineThrough(const Eigen::Vector2d& p, const Eigen::Vector2d& q);
inline Eigen::Vector3d LineOf(const LineSegment2& s) { return LineThrough(s.start, s.end); }

// Unsigned distance from `p` to the line `l` (any scale); infinity when (a, b) = 0.
double PointLineDistance(const Eigen::Vector3d& l, const Eigen::Vector2d& p);

// Root mean square of the distances of the segment's two endpoints to `l`: the geometric error of
// a segment against a predicted line.
double SegmentLineError(const Eigen::Vector3d& l, const LineSegment2& s);

}  // namespace vmap
