// The held-out evaluation's random conditions (DrawCondition).
#include <cmath>
#include <cstdio>
#include <string>

#include "libmap/navsim/navsim.h"
#include "libmap/sim/texture.h"

namespace vmap::navsim {
namespace {

// A uniform number in [0, 1) from a draw's key and a stream number (one per drawn quantity, so
// that adding a quantity later does not change the others).
double U01(uint64_t key, uint64_t stream) {
  return double(sim::HashMix(key ^ sim::HashMix(stream + 0x5DEECE66Dull)) >> 11) * 0x1.0p-53;
}
double Between(uint64_t key, uint64_t stream, double lo, double hi) { return lo + (hi - lo) * U01(key, stream); }

// FNV-1a of the world's name: the draws of two worlds differ.
uint64_t NameHash(const std::string& name) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001B3ull;
  return h;
}

// One of four levels of the odometry's error: half, as simulated, twice and four times.
double Level(uint64_t key, uint64_t stream) {
  constexpr double kLevels[] = {0.5, 1.0, 2.0, 4.0};
  return kLevels[std::min<int>(3, int(4 * U01(key, stream)))];
}

}  // namespace

const char* SeedSetName(SeedSet set) { return set == SeedSet::kTune ? "tune" : "held-out"; }

DrawnCondition DrawCondition(SeedSet set, const std::string& world, int index, const std::vector<std::string>& bulbs) {
  const uint64_t set_bit = set == SeedSet::kTune ? 0 : 1;
  const uint64_t key = sim::HashMix(NameHash(world) ^ sim::HashMix((uint64_t(index) << 1) | set_bit));
  DrawnCondition d;
  d.index = index;
  // Seeds below 2^31, lowest bit the set's: a tune seed is even, a held-out seed odd.
  d.seed = ((sim::HashMix(key ^ 0x5EEDull) >> 34) << 1) | set_bit;
  d.start_fraction = Between(key, 1, 0.0, 0.4);
  d.start_lateral_m = Between(key, 2, -0.1, 0.1);
  d.start_heading_rad = Between(key, 3, -5.0, 5.0) * M_PI / 180.0;
  constexpr double kRates[] = {10.0, 15.0, 30.0};
  d.fps = kRates[std::min<int>(2, int(3 * U01(key, 4)))];
  d.odometry_error = Level(key, 5);
  d.wheel_slip = Level(key, 6);

  // The light: a gain in [0.6, 1.4]; a ramp (3 draws in 10) to another gain in that range over
  // 10-60 s; a flicker (3 in 10) of 1-4 % per frame; a lamp that dies (1 in 4, where the world
  // has lamps) at 0-40 s.
  d.light_gain = Between(key, 7, 0.6, 1.4);
  char buf[64];
  std::snprintf(buf, sizeof buf, "gain=%.3f", d.light_gain);
  d.light = buf;
  if (U01(key, 8) < 0.3) {
    const double end = Between(key, 9, 0.6, 1.4);
    std::snprintf(buf, sizeof buf, ",ramp=%.3f@%.0f", end / d.light_gain, Between(key, 10, 10.0, 60.0));
    d.light += buf;
  }
  if (U01(key, 11) < 0.3) {
    std::snprintf(buf, sizeof buf, ",flicker=%.3f", Between(key, 12, 0.01, 0.04));
    d.light += buf;
  }
  if (!bulbs.empty() && U01(key, 13) < 0.25) {
    const size_t b = std::min(bulbs.size() - 1, size_t(double(bulbs.size()) * U01(key, 14)));
    std::snprintf(buf, sizeof buf, "@%.0f", Between(key, 15, 0.0, 40.0));
    d.light += ",dead=" + bulbs[b] + buf;
  }
  return d;
}

}  // namespace vmap::navsim
