// Textures of the simulator: procedural materials (plain, tiles, stripes, noise, text-like blocks,
// posters, doors) generated deterministically from a seed, or image files, as power-of-two BGR
// images with a mip-map chain. Texels are packed 0x00RRGGBB. Owned by the World; immutable after
// construction, so safe to read from several threads.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "libmap/core/status.h"

namespace vmap::sim {

// One mip level: width and height are powers of two.
struct TextureLevel {
  int width = 0;
  int height = 0;
  int width_shift = 0;           // log2(width)
  std::vector<uint32_t> texels;  // row-major, 0x00RRGGBB
};

class Texture {
 public:
  // Builds the mip chain (2x2 box filter) from a base level of power-of-two size.
  explicit Texture(TextureLevel base);

  int levels() const { return int(levels_.size()); }
  const TextureLevel& level(int i) const { return levels_[size_t(i)]; }

 private:
  std::vector<TextureLevel> levels_;
};

// The recipe of a material, as written in a world file (see README.md).
enum class MaterialKind { kPlain, kTiles, kStripes, kNoise, kText, kPoster, kDoor, kImage };

struct MaterialSpec {
  std::string name;
  MaterialKind kind = MaterialKind::kPlain;
  std::array<int, 3> color{200, 200, 200};  // R G B, 0..255: the main colour
  std::array<int, 3> color2{90, 90, 90};    // R G B: grout, second stripe, text, door frame
  double size = 0.4;                        // m: tile size, stripe period, noise feature size
  double line_width = 0.01;                 // m: grout or stripe line width
  double variation = 8.0;      // grey levels of random variation (per tile, or texel noise)
  bool vertical = true;        // stripes run vertically (else horizontally)
  int seed = 0;                // added to the world seed
  std::filesystem::path file;  // kImage: resolved path of the image
  // Repeating materials cover `period` metres per texture copy; decals (text, poster, door,
  // image) are stretched over their quad.
  bool Stretched() const {
    return kind == MaterialKind::kText || kind == MaterialKind::kPoster ||
           kind == MaterialKind::kDoor || kind == MaterialKind::kImage;
  }
};

// A generated material: the texture and, for repeating materials, texels per metre.
struct Material {
  Texture texture;
  double texels_per_metre = 0.0;  // 0 for stretched materials
  bool stretched = false;
};

// Generates the material; deterministic for (spec, world_seed). Image files are read with
// OpenCV and resized to a power of two; errors name the file.
StatusOr<Material> MakeMaterial(const MaterialSpec& spec, uint64_t world_seed);

// A small deterministic hash (SplitMix64 finaliser), the root of all simulator randomness that
// must not depend on call order.
inline uint64_t HashMix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace vmap::sim
