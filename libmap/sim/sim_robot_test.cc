#include "libmap/sim/sim_robot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "libmap/robot/kinematics.h"

namespace vmap::sim {
namespace {

// A corridor 2 m wide (walls y = -1 and y = +1) closed at x = -1 and x = 5.
World Corridor(const std::string& extra = "") {
  const std::string text = R"(name: corridor-test
walls:
  - {name: c, polyline: [[-1, -1], [5, -1], [5, 1], [-1, 1]], closed: true}
paths:
  - {name: p, waypoints: [[0, 0], [4, 0]]}
)" + extra;
  auto w = ParseWorld(text, "corridor-test.yaml", ".");
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

// An empty world: no obstacles at all.
World Open() {
  auto w = ParseWorld("name: open\npaths:\n  - {name: p, waypoints: [[0, 0], [1, 0]]}\n",
                      "open.yaml", ".");
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

SimPioneerOptions Exact() {
  SimPioneerOptions o;
  o.scale_error = 0;
  o.differential_error = 0;
  o.slip_noise = 0;
  o.sonar_noise_mm = 0;
  o.limits.max_accel = o.limits.max_decel = o.limits.max_omega_accel = 1e9;  // instant
  return o;
}

TEST(SimPioneer, IntegratesAKnownArc) {
  const World world = Open();
  const Pose2 start{1.0, -2.0, 0.3};
  SimPioneer robot(world, start, Exact());
  ASSERT_TRUE(robot.SetVelocity(0.3, -0.4).ok());
  robot.Advance(10.0);
  // A circle of radius 0.75 m: from the exact arc formula.
  const double r = 0.3 / 0.4, th = 0.3 - 0.4 * 10.0;
  EXPECT_NEAR(robot.ground_truth().x, 1.0 - r * (std::sin(th) - std::sin(0.3)), 1e-9);
  EXPECT_NEAR(robot.ground_truth().y, -2.0 + r * (std::cos(th) - std::cos(0.3)), 1e-9);
  EXPECT_NEAR(robot.ground_truth().theta, WrapAngle(th), 1e-9);
  EXPECT_NEAR(robot.time(), 10.0, 1e-9);
  // Without noise, odometry is the same arc in the robot's own frame (start at the origin).
  auto st = robot.Read();
  ASSERT_TRUE(st.ok());
  const Pose2 odo_arc = IntegrateUnicycle({0, 0, 0}, 0.3, -0.4, 10.0);
  EXPECT_NEAR(st->odometry.x, odo_arc.x, 1e-6);
  EXPECT_NEAR(st->odometry.y, odo_arc.y, 1e-6);
  EXPECT_NEAR(st->odometry.theta, odo_arc.theta, 1e-6);
  EXPECT_NEAR(st->v, 0.3, 1e-12);
  EXPECT_NEAR(st->omega, -0.4, 1e-12);
  EXPECT_TRUE(st->motors_enabled);
}

TEST(SimPioneer, LimitsAndRamps) {
  const World world = Open();
  SimPioneerOptions o;  // Pioneer defaults: 0.75 m/s, 0.3 m/s^2
  SimPioneer robot(world, {0, 0, 0}, o);
  ASSERT_TRUE(robot.SetVelocity(5.0, 10.0).ok());
  robot.Advance(0.5);
  EXPECT_NEAR(robot.v(), 0.15, 1e-9);  // 0.3 m/s^2 for 0.5 s
  robot.Advance(10.0);
  EXPECT_NEAR(robot.v(), o.limits.max_v, 1e-9);
  EXPECT_NEAR(robot.omega(), o.limits.max_omega, 1e-9);
  ASSERT_TRUE(robot.Stop().ok());
  auto st = robot.Read();
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->v, 0.0);
  EXPECT_FALSE(st->motors_enabled);
  EXPECT_FALSE(robot.SetVelocity(std::nan(""), 0).ok());
  robot.SetStopButton(true);
  ASSERT_TRUE(robot.SetVelocity(0.3, 0).ok());
  robot.Advance(1.0);
  EXPECT_EQ(robot.v(), 0.0);
}

TEST(SimPioneer, OdometryDriftsFromGroundTruth) {
  const World world = Open();
  SimPioneerOptions o;
  o.seed = 11;
  SimPioneer robot(world, {0, 0, 0}, o);
  ASSERT_TRUE(robot.SetVelocity(0.4, 0.0).ok());
  robot.Advance(26.0);  // about 10 m
  const Pose2 t = robot.ground_truth(), d = robot.odometry();
  const double drift = std::hypot(t.x - d.x, t.y - d.y);
  EXPECT_GT(drift, 0.002);  // noticeable ...
  EXPECT_LT(drift, 0.5);    // ... but odometry is still odometry
  // The same seed drifts the same way.
  SimPioneer again(world, {0, 0, 0}, o);
  ASSERT_TRUE(again.SetVelocity(0.4, 0.0).ok());
  again.Advance(26.0);
  EXPECT_EQ(again.odometry(), d);
}

TEST(SimPioneer, SonarSeesWallsAtTheRightRange) {
  const World world = Corridor();
  SimPioneerOptions o = Exact();
  o.beam_half_angle = 0;  // one ray per disc: exact geometry
  SimPioneer robot(world, {2.0, 0.0, 0.0}, o);
  auto st = robot.Read();
  ASSERT_TRUE(st.ok());
  // Disc 0 at (69, 136) mm looking +90 deg: the wall y = 1 is 1000 - 136 mm away; disc 7 mirrors.
  EXPECT_EQ(st->sonar_mm[0], 864);
  EXPECT_EQ(st->sonar_mm[7], 864);
  // Discs 3 and 4 at (166, +-27) mm looking +-10 deg: the end wall x = 5 at (5 - 2.166) / cos 10.
  const int expected =
      int(std::lround((5.0 - 2.166) / std::cos(10 * std::numbers::pi / 180) * 1000));
  EXPECT_EQ(st->sonar_mm[3], expected);
  EXPECT_EQ(st->sonar_mm[4], expected);
  // Disc 1 (50 deg from (114, 119)): hits the side wall at 881 / sin 50 mm.
  EXPECT_EQ(st->sonar_mm[1], int(std::lround(881 / std::sin(50 * std::numbers::pi / 180))));
}

TEST(SimPioneer, SonarReportsNoEchoFarAwayAndSeesPeople) {
  const World world = Corridor();
  SimPioneerOptions o = Exact();
  o.beam_half_angle = 0;
  // The end wall is 5.3 m ahead, beyond the 5 m range; the side walls are hit beyond 5 m too.
  SimPioneer robot(world, {-0.5, 0.0, 0.0}, o);
  auto st = robot.Read();
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->sonar_mm[3], kSonarNoEchoMm);
  EXPECT_EQ(st->sonar_mm[4], kSonarNoEchoMm);
  EXPECT_LT(st->sonar_mm[2], kSonarNoEchoMm);  // 30 deg: the side wall at 1.84 m
  // A person standing 1.5 m ahead (walking very slowly across) is seen by the front discs.
  const World people = Corridor("people:\n  - {from: [3.5, 0.2], to: [3.5, 0.6], speed: 0.01}\n");
  SimPioneer r2(people, {2.0, 0.0, 0.0}, o);
  auto st2 = r2.Read();
  ASSERT_TRUE(st2.ok());
  EXPECT_LT(st2->sonar_mm[3], 1500);
  EXPECT_GT(st2->sonar_mm[3], 1000);
}

TEST(SimPioneer, StallsAgainstAWall) {
  const World world = Corridor();
  SimPioneer robot(world, {3.5, 0.0, 0.0}, SimPioneerOptions{});
  ASSERT_TRUE(robot.SetVelocity(0.3, 0.0).ok());
  robot.Advance(10.0);
  // It stops with its body (radius 0.25 m) touching the end wall at x = 5.
  EXPECT_NEAR(robot.ground_truth().x, 4.75, 0.01);
  auto st = robot.Read();
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(st->left_stall && st->right_stall);
  EXPECT_LT(st->sonar_mm[3], 150);
  // The wheels spin: odometry keeps counting past the wall.
  EXPECT_GT(st->odometry.x, 2.0);
}

}  // namespace
}  // namespace vmap::sim
