#include "libmap/sim/world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace vmap::sim {
namespace {

const std::string kWorlds = std::string(VMAP_SOURCE_DIR) + "/data/worlds/";

// A 4 x 2 m box room with one path; line numbers of this text matter in the tests below.
const char* kSmallWorld = R"(name: small
walls:
  - {name: box, polyline: [[0, 0], [4, 0], [4, 2], [0, 2]], closed: true}
paths:
  - {name: p, waypoints: [[1, 1], [3, 1]]}
)";

StatusOr<World> Parse(const std::string& text) { return ParseWorld(text, "test.yaml", "."); }

TEST(SimWorld, ShippedWorldsLoadWithTheirPaths) {
  struct Expect {
    const char* file;
    size_t min_paths;
    double min_length, max_length;  // of the first path, m
  };
  for (const Expect& e :
       {Expect{"room.yaml", 1, 9, 12}, Expect{"corridor.yaml", 1, 27, 33},
        Expect{"room_corridor.yaml", 1, 22, 28}, Expect{"junction.yaml", 3, 10, 40}}) {
    SCOPED_TRACE(e.file);
    auto w = LoadWorld(kWorlds + e.file);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    EXPECT_GE(w->paths.size(), e.min_paths);
    EXPECT_GE(w->paths[0].Length(), e.min_length);
    EXPECT_LE(w->paths[0].Length(), e.max_length);
    EXPECT_GT(w->surfaces.size(), 20u);
    EXPECT_FALSE(w->bulbs.empty());
    // Every waypoint is inside the walls: at least the robot's radius from any obstacle.
    for (const auto& p : w->paths) {
      for (const auto& q : p.waypoints) {
        EXPECT_GT(Clearance(w->obstacles, q, 0.0, 0.4), 0.3) << p.name << " at " << q.transpose();
      }
    }
  }
}

TEST(SimWorld, JunctionPathsShareAStretch) {
  auto w = LoadWorld(kWorlds + "junction.yaml");
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  // Each path shares at least one waypoint-to-waypoint stretch midpoint with another path.
  int sharing = 0;
  for (size_t i = 0; i < w->paths.size(); ++i) {
    bool shares = false;
    for (size_t j = 0; j < w->paths.size() && !shares; ++j) {
      if (i == j) continue;
      for (const auto& a : w->paths[i].waypoints) {
        for (const auto& b : w->paths[j].waypoints) shares |= (a - b).norm() < 1e-6;
      }
    }
    sharing += shares;
  }
  EXPECT_GE(sharing, 3);
}

TEST(SimWorld, SmallWorldGeometry) {
  auto w = Parse(kSmallWorld);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_EQ(w->name, "small");
  ASSERT_EQ(w->paths.size(), 1u);
  EXPECT_DOUBLE_EQ(w->paths[0].Length(), 2.0);
  // From the centre looking +x the wall is 2 m away, head-on.
  double cos_inc = 0;
  EXPECT_NEAR(CastRay(w->obstacles, {2, 1}, {1, 0}, 0.2, 10, &cos_inc), 2.0, 1e-9);
  EXPECT_NEAR(cos_inc, 1.0, 1e-9);
  EXPECT_NEAR(Clearance(w->obstacles, {2, 1}, 0, 0.4), 1.0, 1e-9);
}

TEST(SimWorld, OpenDoorLetsRaysThroughAndClosedDoorDoesNot) {
  const std::string base = std::string(kSmallWorld) + "doors:\n";
  auto open = Parse(base + "  - {wall: box.1, at: 1.0, width: 0.9, open: true}\n");
  ASSERT_TRUE(open.ok()) << open.status().ToString();
  EXPECT_GE(CastRay(open->obstacles, {2, 1}, {1, 0}, 0.2, 10), 10.0);
  auto closed = Parse(base + "  - {wall: box.1, at: 1.0, width: 0.9}\n");
  ASSERT_TRUE(closed.ok()) << closed.status().ToString();
  EXPECT_NEAR(CastRay(closed->obstacles, {2, 1}, {1, 0}, 0.2, 10), 2.0, 1e-9);
}

TEST(SimWorld, PeopleWalkBackAndForth) {
  auto w =
      Parse(std::string(kSmallWorld) + "people:\n  - {from: [1, 0.5], to: [3, 0.5], speed: 1.0}\n");
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  ASSERT_EQ(w->people.size(), 1u);
  EXPECT_NEAR(w->people[0].PositionAt(0.5).x(), 1.5, 1e-9);
  EXPECT_NEAR(w->people[0].PositionAt(3.0).x(), 2.0, 1e-9);  // at the end at 2 s, back 1 m
  std::vector<Obstacle> obstacles;
  w->AppendObstacles(0.0, &obstacles);
  EXPECT_EQ(obstacles.size(), w->obstacles.size() + 4);
  // A ray along y from below the person hits its box (depth 0.3 along the walk... width 0.45).
  EXPECT_LT(CastRay(obstacles, {1, 0.1}, {0, 1}, 1.0, 10), 0.5);
}

// Errors name the file and the line of the problem.
void ExpectError(const std::string& text, const std::string& where, const std::string& what) {
  auto w = Parse(text);
  ASSERT_FALSE(w.ok()) << "accepted:\n" << text;
  EXPECT_EQ(w.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(w.status().message().find(where), std::string::npos) << w.status().message();
  EXPECT_NE(w.status().message().find(what), std::string::npos) << w.status().message();
}

TEST(SimWorld, MalformedFilesNameFileAndLine) {
  ExpectError("name: x\nwalls:\n  - {from: [0, 0], to: [1, 0]\n", "test.yaml:", "not valid YAML");
  ExpectError(std::string(kSmallWorld) + "boxes:\n  - {center: [1, 1], size: [1, 1]}\n",
              "test.yaml:7", "3 numbers");
  ExpectError(std::string(kSmallWorld) + "lights:\n  - {at: [1, 1], colour: 3}\n", "test.yaml:7",
              "unknown key 'colour'");
  ExpectError("name: x\nwalls:\n  - {from: [0, 0], to: [1, zero]}\npaths: []\n", "test.yaml:3",
              "non-number");
  ExpectError("name: x\nwalls:\n  - {from: [0, 0], to: [4, 0], material: brick}\n", "test.yaml:3",
              "no material named 'brick'");
  ExpectError("materials:\n  m: {type: marble}\n", "test.yaml:2", "unknown material type 'marble'");
  ExpectError(std::string(kSmallWorld) + "doors:\n  - {wall: box.1, at: 1.9, width: 0.9}\n",
              "test.yaml:7", "does not fit");
  ExpectError(std::string(kSmallWorld) + "decals:\n  - {wall: nowhere, at: 1, material: wall}\n",
              "test.yaml:7", "no wall named 'nowhere'");
  ExpectError("name: x\nwalls:\n  - {from: [0, 0], to: [4, 0]}\n", "test.yaml", "no 'paths'");
}

TEST(SimWorld, MissingFileAndMissingImageAreErrors) {
  auto w = LoadWorld(kWorlds + "no_such_world.yaml");
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().code(), StatusCode::kNotFound);
  EXPECT_NE(w.status().message().find("no_such_world.yaml"), std::string::npos);
  auto img = Parse("materials:\n  photo: {type: image, file: missing.png}\n" +
                   std::string(kSmallWorld).substr(12));
  ASSERT_FALSE(img.ok());
  EXPECT_NE(img.status().message().find("test.yaml:2"), std::string::npos)
      << img.status().message();
  EXPECT_NE(img.status().message().find("missing.png"), std::string::npos)
      << img.status().message();
}

}  // namespace
}  // namespace vmap::sim
