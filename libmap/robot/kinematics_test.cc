#include "libmap/robot/kinematics.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace vmap {
namespace {

TEST(Kinematics, QuarterCircleEndsAtTheRadius) {
  // v = 0.5 m/s, omega = pi/4 rad/s for 2 s: a quarter circle of radius 2/pi m to the left.
  const double r = 0.5 / (std::numbers::pi / 4);
  const Pose2 p = IntegrateUnicycle({0, 0, 0}, 0.5, std::numbers::pi / 4, 2.0);
  EXPECT_NEAR(p.x, r, 1e-12);
  EXPECT_NEAR(p.y, r, 1e-12);
  EXPECT_NEAR(p.theta, std::numbers::pi / 2, 1e-12);
}

TEST(Kinematics, SmallStepsMatchOneArc) {
  Pose2 stepped{1.0, -2.0, 0.3};
  for (int i = 0; i < 1000; ++i) stepped = IntegrateUnicycle(stepped, 0.3, -0.4, 0.01);
  const Pose2 arc = IntegrateUnicycle({1.0, -2.0, 0.3}, 0.3, -0.4, 10.0);
  EXPECT_NEAR(stepped.x, arc.x, 1e-9);
  EXPECT_NEAR(stepped.y, arc.y, 1e-9);
  EXPECT_NEAR(stepped.theta, arc.theta, 1e-9);
}

TEST(Kinematics, StraightLineAndWheelRoundTrip) {
  const Pose2 p = IntegrateUnicycle({0, 0, std::numbers::pi / 2}, 0.2, 0.0, 5.0);
  EXPECT_NEAR(p.x, 0.0, 1e-12);
  EXPECT_NEAR(p.y, 1.0, 1e-12);
  const WheelSpeeds w = WheelsFromUnicycle(0.3, 0.5, 0.33);
  EXPECT_NEAR(w.left, 0.3 - 0.0825, 1e-12);
  double v = 0, omega = 0;
  UnicycleFromWheels(w, 0.33, &v, &omega);
  EXPECT_NEAR(v, 0.3, 1e-12);
  EXPECT_NEAR(omega, 0.5, 1e-12);
}

TEST(Kinematics, WrapAngle) {
  EXPECT_NEAR(WrapAngle(3 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(WrapAngle(-std::numbers::pi / 2 - 4 * std::numbers::pi), -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(0.1), 0.1, 1e-15);
}

}  // namespace
}  // namespace vmap
