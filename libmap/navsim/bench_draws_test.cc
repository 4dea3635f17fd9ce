// The held-out evaluation's draws: deterministic, within their ranges, and the two seed sets
// disjoint.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "libmap/navsim/navsim.h"
#include "libmap/sim/record.h"

namespace vmap::navsim {
namespace {

TEST(DrawCondition, IsDeterministicAndDiffersByWorldAndIndex) {
  const std::vector<std::string> bulbs = {"lamp1", "lamp2"};
  const DrawnCondition a = DrawCondition(SeedSet::kHeldOut, "room", 3, bulbs);
  const DrawnCondition b = DrawCondition(SeedSet::kHeldOut, "room", 3, bulbs);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.light, b.light);
  EXPECT_EQ(a.start_fraction, b.start_fraction);
  EXPECT_NE(a.seed, DrawCondition(SeedSet::kHeldOut, "room", 4, bulbs).seed);
  EXPECT_NE(a.seed, DrawCondition(SeedSet::kHeldOut, "corridor", 3, bulbs).seed);
  EXPECT_NE(a.start_fraction, DrawCondition(SeedSet::kTune, "room", 3, bulbs).start_fraction);
}

TEST(DrawCondition, TheTwoSetsShareNoSeed) {
  std::set<uint64_t> tune, held_out;
  for (const char* world : {"room", "corridor", "room_corridor"}) {
    for (int k = 0; k < 500; ++k) {
      tune.insert(DrawCondition(SeedSet::kTune, world, k, {}).seed);
      held_out.insert(DrawCondition(SeedSet::kHeldOut, world, k, {}).seed);
    }
  }
  for (uint64_t s : tune) {
    EXPECT_EQ(s % 2, 0u);
    EXPECT_EQ(held_out.count(s), 0u) << s;
  }
  for (uint64_t s : held_out) EXPECT_EQ(s % 2, 1u);
}

TEST(DrawCondition, StaysWithinItsRangesAndCoversThem) {
  const std::vector<std::string> bulbs = {"lamp1", "lamp2", "lamp3"};
  std::set<double> rates, levels;
  int ramps = 0, flickers = 0, dead = 0, early = 0, late = 0;
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    const DrawnCondition d = DrawCondition(SeedSet::kTune, "room", k, bulbs);
    EXPECT_GE(d.start_fraction, 0.0);
    EXPECT_LT(d.start_fraction, 0.4);
    early += d.start_fraction < 0.1;
    late += d.start_fraction > 0.3;
    EXPECT_LE(std::abs(d.start_lateral_m), 0.1);
    EXPECT_LE(std::abs(d.start_heading_rad), 5.0 * M_PI / 180.0 + 1e-12);
    rates.insert(d.fps);
    levels.insert(d.odometry_error);
    levels.insert(d.wheel_slip);
    EXPECT_GE(d.light_gain, 0.6);
    EXPECT_LE(d.light_gain, 1.4);
    // The spec parses, and every gain it reaches is within 0.6-1.4.
    auto spec = sim::ParseLightSpec(d.light);
    ASSERT_TRUE(spec.ok()) << d.light << ": " << spec.status().ToString();
    for (double t : {0.0, 10.0, 30.0, 100.0}) {
      EXPECT_GE(sim::LightGainAt(*spec, t), 0.6 - 1e-3) << d.light;
      EXPECT_LE(sim::LightGainAt(*spec, t), 1.4 + 1e-3) << d.light;
    }
    ramps += spec->ramp_time > 0;
    flickers += spec->flicker > 0;
    dead += !spec->dead.empty();
  }
  EXPECT_EQ(rates, (std::set<double>{10.0, 15.0, 30.0}));
  EXPECT_EQ(levels, (std::set<double>{0.5, 1.0, 2.0, 4.0}));
  EXPECT_GT(early, n / 10);
  EXPECT_GT(late, n / 10);
  EXPECT_GT(ramps, n / 5);
  EXPECT_GT(flickers, n / 5);
  EXPECT_GT(dead, n / 8);
  EXPECT_EQ(DrawCondition(SeedSet::kTune, "room", 1, {}).light.find("dead"), std::string::npos);
}

}  // namespace
}  // namespace vmap::navsim
