#include "libmap/geometry/line2.h"

#include <cmath>
#include <limits>

namespace vmap {

double LineSegment2::Angle() const {
  const Eigen::Vector2d d = end - start;
  return std::atan2(d.y(), d.x());
}

Eigen::Vector3d LineThrough(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  Eigen::Vector3d l = p.homogeneous().cross(q.homogeneous());
  const double n = l.head<2>().norm();
  if (n == 0.0) return Eigen::Vector3d::Zero();
  return l / n;
}

double PointLineDistance(const Eigen::Vector3d& l, const Eigen::Vector2d& p) {
  const double n = l.head<2>().norm();
  if (n == 0.0) return std::numeric_limits<double>::infinity();
  return std::abs(l.dot(p.homogeneous())) / n;
}

double SegmentLineError(const Eigen::Vector3d& l, const LineSegment2& s) {
  const double d0 = PointLineDistance(l, s.start);
  const double d1 = PointLineDistance(l, s.end);
  return std::sqrt(0.5 * (d0 * d0 + d1 * d1));
}

}  // namespace vmap
