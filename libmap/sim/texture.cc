#include "libmap/sim/texture.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vmap::sim {
namespace {

// Deterministic uniform numbers from a counter (no hidden state).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(HashMix(seed)) {}
  uint64_t Next() { return HashMix(state_++); }
  double Uniform() { return double(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  int Int(int lo, int hi) { return lo + int(Next() % uint64_t(hi - lo + 1)); }  // [lo, hi]

 private:
  uint64_t state_;
};

// A floating-point RGB canvas the generators paint on.
struct Canvas {
  int w, h;
  std::vector<float> rgb;  // 3 per texel
  Canvas(int w_in, int h_in, const std::array<int, 3>& fill)
      : w(w_in), h(h_in), rgb(size_t(w_in * h_in * 3)) {
    for (int i = 0; i < w * h; ++i) {
      for (int c = 0; c < 3; ++c) rgb[size_t(i * 3 + c)] = float(fill[size_t(c)]);
    }
  }
  float* At(int x, int y) { return &rgb[size_t((y * w + x) * 3)]; }
  void Rect(double x0, double y0, double x1, double y1, const std::array<int, 3>& c) {
    const int ix0 = std::clamp(int(std::lround(x0)), 0, w),
              ix1 = std::clamp(int(std::lround(x1)), 0, w);
    const int iy0 = std::clamp(int(std::lround(y0)), 0, h),
              iy1 = std::clamp(int(std::lround(y1)), 0, h);
    for (int y = iy0; y < iy1; ++y) {
      for (int x = ix0; x < ix1; ++x) {
        float* p = At(x, y);
        for (int k = 0; k < 3; ++k) p[k] = float(c[size_t(k)]);
      }
    }
  }
  // Outline of width t texels.
  void Frame(double x0, double y0, double x1, double y1, double t, const std::array<int, 3>& c) {
    Rect(x0, y0, x1, y0 + t, c);
    Rect(x0, y1 - t, x1, y1, c);
    Rect(x0, y0, x0 + t, y1, c);
    Rect(x1 - t, y0, x1, y1, c);
  }
  void AddNoise(Rng& rng, double amplitude) {
    if (amplitude <= 0) return;
    for (int i = 0; i < w * h; ++i) {
      const float n = float(rng.Uniform(-amplitude, amplitude));
      for (int c = 0; c < 3; ++c) rgb[size_t(i * 3 + c)] += n;
    }
  }
  TextureLevel ToLevel() const {
    TextureLevel l;
    l.width = w;
    l.height = h;
    while ((1 << l.width_shift) < w) ++l.width_shift;
    l.texels.resize(size_t(w * h));
    for (int i = 0; i < w * h; ++i) {
      uint32_t t = 0;
      for (int c = 0; c < 3; ++c) {
        const int v = std::clamp(int(std::lround(rgb[size_t(i * 3 + c)])), 0, 255);
        t = (t << 8) | uint32_t(v);
      }
      l.texels[size_t(i)] = t;
    }
    return l;
  }
};

// Tileable value noise in [-1, 1] with lattice spacing `cell` texels (cell divides w and h).
class ValueNoise {
 public:
  ValueNoise(int w, int h, int cell, uint64_t seed)
      : gw_(std::max(1, w / cell)), gh_(std::max(1, h / cell)), cell_(cell) {
    Rng rng(seed);
    values_.resize(size_t(gw_ * gh_));
    for (auto& v : values_) v = float(rng.Uniform(-1.0, 1.0));
  }
  float At(int x, int y) const {
    const float fx = float(x) / float(cell_), fy = float(y) / float(cell_);
    const int x0 = int(fx), y0 = int(fy);
    const float tx = Smooth(fx - float(x0)), ty = Smooth(fy - float(y0));
    auto v = [&](int i, int j) { return values_[size_t((j % gh_) * gw_ + (i % gw_))]; };
    const float a = v(x0, y0) + tx * (v(x0 + 1, y0) - v(x0, y0));
    const float b = v(x0, y0 + 1) + tx * (v(x0 + 1, y0 + 1) - v(x0, y0 + 1));
    return a + ty * (b - a);
  }

 private:
  static float Smooth(float t) { return t * t * (3.0f - 2.0f * t); }
  int gw_, gh_, cell_;
  std::vector<float> values_;
};

std::array<int, 3> Shade(const std::array<int, 3>& c, double d) {
  return {int(c[0] + d), int(c[1] + d), int(c[2] + d)};
}

int PowerOfTwoAtLeast(double v, int lo, int hi) {
  int p = lo;
  while (p < hi && p < v) p *= 2;
  return p;
}

// Repeating materials: the texture covers `period` metres with `n` texels.
Material Repeating(const Canvas& c, double period) {
  Material m{Texture(c.ToLevel()), double(c.w) / period, false};
  return m;
}

Material MakePlain(const MaterialSpec& s, Rng& rng) {
  // Nearly uniform: a faint low-frequency blotch and texel noise (plain painted walls).
  const int n = 256;
  Canvas c(n, n, s.color);
  ValueNoise low(n, n, 64, rng.Next());
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const float d = float(s.variation) * 0.5f * low.At(x, y);
      float* p = c.At(x, y);
      for (int k = 0; k < 3; ++k) p[k] += d;
    }
  }
  c.AddNoise(rng, s.variation * 0.25);
  return Repeating(c, 2.0);
}

Material MakeTiles(const MaterialSpec& s, Rng& rng) {
  const int k = std::clamp(int(std::lround(2.0 / s.size)), 1, 8);  // tiles per texture side
  const double period = k * s.size;
  const int n = 512;
  const double tile = double(n) / k;
  const double grout = std::max(1.0, s.line_width / s.size * tile);
  Canvas c(n, n, s.color2);
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < k; ++i) {
      const double d = rng.Uniform(-s.variation, s.variation);
      c.Rect(i * tile + grout * 0.5, j * tile + grout * 0.5, (i + 1) * tile - grout * 0.5,
             (j + 1) * tile - grout * 0.5, Shade(s.color, d));
    }
  }
  c.AddNoise(rng, 3.0);
  return Repeating(c, period);
}

Material MakeStripes(const MaterialSpec& s, Rng& rng) {
  const int k = std::clamp(int(std::lround(2.0 / s.size)), 1, 32);
  const double period = k * s.size;
  const int n = 512;
  const double stripe = double(n) / k;
  const double width = std::max(1.0, s.line_width / s.size * stripe);
  Canvas c(n, n, s.color);
  for (int i = 0; i < k; ++i) {
    if (s.vertical) {
      c.Rect(i * stripe, 0, i * stripe + width, n, s.color2);
    } else {
      c.Rect(0, i * stripe, n, i * stripe + width, s.color2);
    }
  }
  c.AddNoise(rng, s.variation * 0.25);
  return Repeating(c, period);
}

Material MakeNoise(const MaterialSpec& s, Rng& rng) {
  const int n = 512;
  const double period = 2.0;
  const int cell = std::clamp(PowerOfTwoAtLeast(s.size / period * n, 2, 128), 2, 128);
  ValueNoise a(n, n, cell, rng.Next()), b(n, n, std::max(1, cell / 4), rng.Next());
  Canvas c(n, n, s.color);
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const float d = float(s.variation) * (0.7f * a.At(x, y) + 0.3f * b.At(x, y));
      float* p = c.At(x, y);
      for (int q = 0; q < 3; ++q) p[q] += d;
    }
  }
  c.AddNoise(rng, 2.0);
  return Repeating(c, period);
}

// Rows of "words" (dark dashes of random length) inside margins, as on a printed notice.
void PaintText(Canvas& c, Rng& rng, double x0, double y0, double x1, double y1, double line_h,
               const std::array<int, 3>& ink) {
  for (double y = y0; y + line_h <= y1; y += line_h * 1.8) {
    double x = x0;
    const double end = x1 - rng.Uniform(0.0, 0.3) * (x1 - x0);
    while (x < end) {
      const double len = line_h * rng.Uniform(1.0, 5.0);
      c.Rect(x, y, std::min(x + len, end), y + line_h, ink);
      x += len + line_h * 0.8;
    }
  }
}

Material MakeText(const MaterialSpec& s, Rng& rng) {
  const int n = 256;
  Canvas c(n, n, s.color);
  PaintText(c, rng, n * 0.08, n * 0.1, n * 0.92, n * 0.92, n * 0.035, s.color2);
  c.Rect(n * 0.08, n * 0.03, n * 0.6, n * 0.08, s.color2);  // a heading
  c.AddNoise(rng, 2.0);
  return {Texture(c.ToLevel()), 0.0, true};
}

Material MakePoster(const MaterialSpec& s, Rng& rng) {
  const int n = 512;
  const std::array<int, 3> bg = s.color;
  Canvas c(n, n, bg);
  auto random_colour = [&]() {
    return std::array<int, 3>{rng.Int(20, 235), rng.Int(20, 235), rng.Int(20, 235)};
  };
  // A picture: overlapping coloured blocks and discs with a gradient, then a title and text.
  const double px0 = n * 0.08, py0 = n * 0.18, px1 = n * 0.92, py1 = n * 0.62;
  c.Rect(px0, py0, px1, py1, random_colour());
  for (int i = 0; i < 7; ++i) {
    const double w = rng.Uniform(0.1, 0.4) * (px1 - px0), h = rng.Uniform(0.1, 0.5) * (py1 - py0);
    const double x = rng.Uniform(px0, px1 - w), y = rng.Uniform(py0, py1 - h);
    c.Rect(x, y, x + w, y + h, random_colour());
  }
  for (int i = 0; i < 4; ++i) {
    const double r = rng.Uniform(0.04, 0.12) * n;
    const double cx = rng.Uniform(px0 + r, px1 - r), cy = rng.Uniform(py0 + r, py1 - r);
    const auto col = random_colour();
    for (int y = int(cy - r); y <= int(cy + r); ++y) {
      for (int x = int(cx - r); x <= int(cx + r); ++x) {
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > r * r || x < 0 || y < 0 || x >= n || y >= n)
          continue;
        float* p = c.At(x, y);
        for (int k = 0; k < 3; ++k) p[k] = float(col[size_t(k)]);
      }
    }
  }
  c.Rect(n * 0.08, n * 0.05, n * rng.Uniform(0.5, 0.92), n * 0.13, s.color2);  // title bar
  PaintText(c, rng, n * 0.08, n * 0.68, n * 0.92, n * 0.95, n * 0.022, s.color2);
  c.Frame(0, 0, n, n, n * 0.012, {40, 40, 40});
  c.AddNoise(rng, 2.0);
  return {Texture(c.ToLevel()), 0.0, true};
}

Material MakeDoor(const MaterialSpec& s, Rng& rng) {
  const int w = 256, h = 512;
  Canvas c(w, h, s.color);
  ValueNoise grain(w, h, 8, rng.Next());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float d = float(s.variation) * grain.At(x / 4, y);  // grain stretched vertically
      float* p = c.At(x, y);
      for (int k = 0; k < 3; ++k) p[k] += d;
    }
  }
  const auto dark = Shade(s.color, -45);
  c.Frame(w * 0.15, h * 0.08, w * 0.85, h * 0.45, 3, dark);  // two panels
  c.Frame(w * 0.15, h * 0.52, w * 0.85, h * 0.92, 3, dark);
  c.Rect(w * 0.78, h * 0.47, w * 0.92, h * 0.495, {190, 190, 185});  // handle
  c.Rect(w * 0.86, h * 0.46, w * 0.9, h * 0.52, {150, 150, 145});
  c.Frame(0, 0, w, h, w * 0.06, s.color2);  // door frame
  c.AddNoise(rng, 2.0);
  return {Texture(c.ToLevel()), 0.0, true};
}

StatusOr<Material> MakeImage(const MaterialSpec& s) {
  cv::Mat img;
  try {
    img = cv::imread(s.file.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return InvalidArgument(s.file.string() + ": cannot read image: " + e.what());
  }
  if (img.empty())
    return NotFound(s.file.string() + ": cannot read image (missing or not an image)");
  const int w = PowerOfTwoAtLeast(img.cols, 4, 1024), h = PowerOfTwoAtLeast(img.rows, 4, 1024);
  cv::Mat resized;
  cv::resize(img, resized, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  Canvas c(w, h, {0, 0, 0});
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec3b bgr = resized.at<cv::Vec3b>(y, x);
      float* p = c.At(x, y);
      p[0] = bgr[2];
      p[1] = bgr[1];
      p[2] = bgr[0];
    }
  }
  return Material{Texture(c.ToLevel()), 0.0, true};
}

}  // namespace

Texture::Texture(TextureLevel base) {
  levels_.push_back(std::move(base));
  while (levels_.back().width > 1 && levels_.back().height > 1) {
    const TextureLevel& a = levels_.back();
    TextureLevel b;
    b.width = a.width / 2;
    b.height = a.height / 2;
    b.width_shift = a.width_shift - 1;
    b.texels.resize(size_t(b.width * b.height));
    for (int y = 0; y < b.height; ++y) {
      for (int x = 0; x < b.width; ++x) {
        const uint32_t t[4] = {a.texels[size_t(2 * y * a.width + 2 * x)],
                               a.texels[size_t(2 * y * a.width + 2 * x + 1)],
                               a.texels[size_t((2 * y + 1) * a.width + 2 * x)],
                               a.texels[size_t((2 * y + 1) * a.width + 2 * x + 1)]};
        uint32_t out = 0;
        for (int sh = 16; sh >= 0; sh -= 8) {
          uint32_t sum = 0;
          for (uint32_t v : t) sum += (v >> sh) & 0xFF;
          out |= ((sum + 2) / 4) << sh;
        }
        b.texels[size_t(y * b.width + x)] = out;
      }
    }
    levels_.push_back(std::move(b));
  }
}

StatusOr<Material> MakeMaterial(const MaterialSpec& spec, uint64_t world_seed) {
  uint64_t name_hash = 1469598103934665603ull;  // FNV-1a: std::hash is not stable across libraries
  for (unsigned char ch : spec.name) name_hash = (name_hash ^ ch) * 1099511628211ull;
  Rng rng(world_seed * 1000003ull + uint64_t(spec.seed) * 7919ull + name_hash);
  switch (spec.kind) {
    case MaterialKind::kPlain:
      return MakePlain(spec, rng);
    case MaterialKind::kTiles:
      return MakeTiles(spec, rng);
    case MaterialKind::kStripes:
      return MakeStripes(spec, rng);
    case MaterialKind::kNoise:
      return MakeNoise(spec, rng);
    case MaterialKind::kText:
      return MakeText(spec, rng);
    case MaterialKind::kPoster:
      return MakePoster(spec, rng);
    case MaterialKind::kDoor:
      return MakeDoor(spec, rng);
    case MaterialKind::kImage:
      return MakeImage(spec);
  }
  return Internal("unknown material kind");
}

}  // namespace vmap::sim
