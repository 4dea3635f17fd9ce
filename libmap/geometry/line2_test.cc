#include "libmap/geometry/line2.h"

#include <cmath>

#include <gtest/gtest.h>

namespace vmap {
namespace {

TEST(Line2Test, LineThroughIsUnitNormalAndContainsPoints) {
  const Eigen::Vector2d p(10, 20), q(40, 60);
  const Eigen::Vector3d l = LineThrough(p, q);
  EXPECT_NEAR(l.head<2>().norm(), 1.0, 1e-12);
  EXPECT_NEAR(l.dot(p.homogeneous()), 0.0, 1e-9);
  EXPECT_NEAR(l.dot(q.homogeneous()), 0.0, 1e-9);
  EXPECT_NEAR(PointLineDistance(l, Eigen::Vector2d(10 + 4, 20 - 3)), 5.0, 1e-9);
}

TEST(Line2Test, DegenerateSegmentGivesZeroLineAndInfiniteDistance) {
  const Eigen::Vector3d l = LineThrough({1, 1}, {1, 1});
  EXPECT_EQ(l, Eigen::Vector3d::Zero());
  EXPECT_TRUE(std::isinf(PointLineDistance(l, {0, 0})));
}

TEST(Line2Test, SegmentErrorIsRmsOfEndpointDistances) {
  const Eigen::Vector3d horizontal = LineThrough({0, 0}, {1, 0});
  const LineSegment2 s{{0, 3}, {10, 4}};
  EXPECT_NEAR(SegmentLineError(horizontal, s), std::sqrt((9.0 + 16.0) / 2.0), 1e-12);
  EXPECT_NEAR(s.Angle(), std::atan2(1.0, 10.0), 1e-12);
  EXPECT_NEAR(s.Length(), std::sqrt(101.0), 1e-12);
}

}  // namespace
}  // namespace vmap
