#include "libmap/sim/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace vmap::sim {
namespace {

constexpr double kNear = 0.05;  // m: polygons are clipped at this depth
constexpr int kBlock = 16;      // pixels between exact perspective divisions (and light samples)
constexpr float kEmissiveLight = 1.6f;  // light level of a working light panel (saturates)
constexpr uint8_t kBackground = 25;     // grey level where nothing is drawn

// value(px, py) = a0 + ax px + ay py
struct PixelPlane {
  double a0 = 0, ax = 0, ay = 0;
};

inline int FastFloor(float v) {
  const int i = int(v);
  return i - (v < float(i));
}

}  // namespace

Renderer::Renderer(const World& world, SimCamera camera)
    : world_(world), camera_(std::move(camera)) {
  const Camera& k = camera_.intrinsics;
  colour_.create(k.height, k.width, CV_8UC3);
  inv_depth_.assign(size_t(k.width) * size_t(k.height), 0.0f);
  if (!k.distortion.empty()) {
    // For each distorted output pixel, the ideal pinhole pixel it sees: undistort the pixel grid
    // (iteratively, to a hundredth of a pixel).
    const cv::Mat km = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    const cv::Mat d(1, int(k.distortion.size()), CV_64F, const_cast<double*>(k.distortion.data()));
    std::vector<cv::Point2f> grid, ideal;
    grid.reserve(size_t(k.width) * size_t(k.height));
    for (int y = 0; y < k.height; ++y) {
      for (int x = 0; x < k.width; ++x) grid.emplace_back(float(x), float(y));
    }
    cv::undistortPoints(
        grid, ideal, km, d, cv::noArray(), km,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-4));
    distort_map_x_.create(k.height, k.width, CV_32FC1);
    distort_map_y_.create(k.height, k.width, CV_32FC1);
    for (int y = 0; y < k.height; ++y) {
      for (int x = 0; x < k.width; ++x) {
        const cv::Point2f& p = ideal[size_t(y) * size_t(k.width) + size_t(x)];
        distort_map_x_.at<float>(y, x) = p.x;
        distort_map_y_.at<float>(y, x) = p.y;
      }
    }
  }
}

cv::Mat Renderer::Render(const Pose2& world_from_base, double t, const FrameEffects& effects) {
  const Eigen::Isometry3d cam_from_world = CamFromWorld(world_from_base, camera_.mount);
  colour_.setTo(cv::Scalar::all(kBackground));
  std::fill(inv_depth_.begin(), inv_depth_.end(), 0.0f);

  frame_surfaces_.clear();
  world_.AppendPeopleSurfaces(t, &frame_surfaces_);
  const size_t n_static = world_.surfaces.size();
  const size_t n = n_static + frame_surfaces_.size();
  auto surface = [&](size_t i) -> const Surface& {
    return i < n_static ? world_.surfaces[i] : frame_surfaces_[i - n_static];
  };
  // Near to far, so that the depth test rejects most hidden pixels before texturing them.
  const Eigen::Vector3d centre = cam_from_world.inverse().translation();
  order_.resize(n);
  order_key_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Surface& s = surface(i);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : s.corners) c += p;
    c /= double(s.corners.size());
    order_[i] = int(i);
    // Decals first among equals: they sit in front of their wall.
    order_key_[i] = (c - centre).squaredNorm();
  }
  std::sort(order_.begin(), order_.end(), [&](int a, int b) {
    return order_key_[size_t(a)] < order_key_[size_t(b)] ||
           (order_key_[size_t(a)] == order_key_[size_t(b)] && a < b);
  });
  for (int i : order_) DrawSurface(surface(size_t(i)), cam_from_world, t);

  cv::Mat out;
  ApplyEffects(effects, &out);
  return out;
}

void Renderer::DrawSurface(const Surface& s, const Eigen::Isometry3d& cam_from_world, double t) {
  const Camera& k = camera_.intrinsics;
  const int width = k.width, height = k.height;

  // Corners in the camera frame, clipped against the near plane (Sutherland-Hodgman).
  std::array<Eigen::Vector3d, 12> in, clipped;
  size_t n_in = 0, n = 0;
  for (const auto& c : s.corners) {
    if (n_in < in.size() - 1) in[n_in++] = cam_from_world * c;
  }
  for (size_t i = 0; i < n_in; ++i) {
    const Eigen::Vector3d& a = in[i];
    const Eigen::Vector3d& b = in[(i + 1) % n_in];
    const bool a_in = a.z() >= kNear, b_in = b.z() >= kNear;
    if (a_in) clipped[n++] = a;
    if (a_in != b_in) clipped[n++] = a + (b - a) * ((kNear - a.z()) / (b.z() - a.z()));
  }
  if (n < 3) return;

  std::array<double, 12> sx, sy;
  double min_x = 1e30, max_x = -1e30, min_y = 1e30, max_y = -1e30;
  for (size_t i = 0; i < n; ++i) {
    sx[i] = k.fx * clipped[i].x() / clipped[i].z() + k.cx;
    sy[i] = k.fy * clipped[i].y() / clipped[i].z() + k.cy;
    min_x = std::min(min_x, sx[i]);
    max_x = std::max(max_x, sx[i]);
    min_y = std::min(min_y, sy[i]);
    max_y = std::max(max_y, sy[i]);
  }
  if (max_x < 0 || min_x > width || max_y < 0 || min_y > height) return;

  // The surface's plane n . X = d in the camera frame gives 1/Z, u/Z and v/Z as affine functions
  // of the pixel: exact perspective-correct interpolation.
  const Eigen::Matrix3d& r = cam_from_world.linear();
  const Eigen::Vector3d nc = r * s.normal;
  const double d = nc.dot(clipped[0]);
  if (std::abs(d) < 1e-9) return;               // seen edge-on
  auto plane = [&](const Eigen::Vector3d& q) {  // q . (xn, yn, 1)
    PixelPlane p;
    p.ax = q.x() / k.fx;
    p.ay = q.y() / k.fy;
    p.a0 = q.z() - q.x() * k.cx / k.fx - q.y() * k.cy / k.fy;
    return p;
  };
  const Eigen::Vector3d au = s.axis_u * s.u_scale, av = s.axis_v * s.v_scale;
  const Eigen::Vector3d auc = r * au, avc = r * av;
  const Eigen::Vector3d tr = cam_from_world.translation();
  const double u0 = -auc.dot(tr) - au.dot(s.origin), v0 = -avc.dot(tr) - av.dot(s.origin);
  const PixelPlane iz = plane(nc / d), uz = plane(auc + nc * (u0 / d)),
                   vz = plane(avc + nc * (v0 / d));

  const Material& mat = world_.materials[size_t(s.material)];
  const int levels = mat.texture.levels();
  const bool emissive = s.bulb >= 0 && !world_.bulbs[size_t(s.bulb)].DeadAt(t);
  const Eigen::Vector3d eu = s.axis_u / s.u_scale, ev = s.axis_v / s.v_scale;
  auto light_at = [&](double u, double v) -> float {
    if (emissive) return kEmissiveLight;
    return float(world_.LightAt(s.origin + eu * u + ev * v, s.normal, t));
  };

  const int y_begin = std::max(0, int(std::ceil(min_y)));
  const int y_end = std::min(height, int(std::ceil(max_y)));
  for (int y = y_begin; y < y_end; ++y) {
    const double fy = double(y);
    double xl = 1e30, xr = -1e30;
    for (size_t i = 0; i < n; ++i) {
      const size_t j = (i + 1) % n;
      const double y0 = sy[i], y1 = sy[j];
      if ((y0 <= fy && fy < y1) || (y1 <= fy && fy < y0)) {
        const double x = sx[i] + (fy - y0) * (sx[j] - sx[i]) / (y1 - y0);
        xl = std::min(xl, x);
        xr = std::max(xr, x);
      }
    }
    if (xl > xr) continue;
    const int x_begin = std::max(0, int(std::ceil(xl)));
    const int x_end = std::min(width, int(std::ceil(xr)));
    if (x_begin >= x_end) continue;

    const double iz_row = iz.a0 + iz.ay * fy, uz_row = uz.a0 + uz.ay * fy,
                 vz_row = vz.a0 + vz.ay * fy;
    float* depth = &inv_depth_[size_t(y) * size_t(width)];
    uint8_t* pixels = colour_.ptr<uint8_t>(y);

    auto at_x = [&](double x, double* u, double* v) {
      const double w = iz_row + iz.ax * x;
      // Clamped so that the float-to-int conversions below stay defined even at the horizon.
      const double inv = 1.0 / std::max(w, 1e-12);
      *u = std::clamp((uz_row + uz.ax * x) * inv, -1e7, 1e7);
      *v = std::clamp((vz_row + vz.ax * x) * inv, -1e7, 1e7);
    };
    double ua, va;
    at_x(x_begin, &ua, &va);
    float la = light_at(ua, va);
    for (int x0 = x_begin; x0 < x_end; x0 += kBlock) {
      const int x1 = std::min(x0 + kBlock, x_end);
      const int count = x1 - x0;
      double ub, vb;
      at_x(x1, &ub, &vb);
      const float lb = light_at(ub, vb);
      const double du = (ub - ua) / count, dv = (vb - va) / count;
      // Texel footprint of one pixel, along x and along y, picks the mip level.
      double footprint = std::max(std::abs(du), std::abs(dv));
      const double w_down = iz_row + iz.ay + iz.ax * x0;
      if (w_down > 1e-12) {
        const double u_down = (uz_row + uz.ay + uz.ax * x0) / w_down,
                     v_down = (vz_row + vz.ay + vz.ax * x0) / w_down;
        footprint = std::max({footprint, std::abs(u_down - ua), std::abs(v_down - va)});
      } else {
        footprint = 1e9;
      }
      int level = 0;
      if (footprint > 1.0) level = std::min(levels - 1, std::ilogb(footprint * 1.41421356));
      const TextureLevel& lv = mat.texture.level(level);
      const float scale = 1.0f / float(1 << level);
      float u = float(ua) * scale, v = float(va) * scale;
      const float step_u = float(du) * scale, step_v = float(dv) * scale;
      const int mask_u = lv.width - 1, mask_v = lv.height - 1, shift = lv.width_shift;
      const uint32_t* texels = lv.texels.data();
      float light = la * 256.0f;
      const float step_light = (lb - la) * 256.0f / float(count);
      float w = float(iz_row + iz.ax * x0);
      const float step_w = float(iz.ax);
      for (int x = x0; x < x1; ++x) {
        if (w > depth[x]) {
          depth[x] = w;
          const uint32_t tex = texels[((FastFloor(v) & mask_v) << shift) | (FastFloor(u) & mask_u)];
          const int l = int(light);
          uint8_t* p = pixels + 3 * x;
          p[0] = uint8_t(std::min(255, int((tex & 0xFF) * l) >> 8));
          p[1] = uint8_t(std::min(255, int(((tex >> 8) & 0xFF) * l) >> 8));
          p[2] = uint8_t(std::min(255, int((tex >> 16) * l) >> 8));
        }
        w += step_w;
        u += step_u;
        v += step_v;
        light += step_light;
      }
      ua = ub;
      va = vb;
      la = lb;
    }
  }
}

void Renderer::ApplyEffects(const FrameEffects& e, cv::Mat* out) {
  cv::Mat img = colour_;
  if (!distort_map_x_.empty()) {
    cv::Mat distorted;
    cv::remap(img, distorted, distort_map_x_, distort_map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
              cv::Scalar::all(kBackground));
    img = distorted;
  }
  const double blur_px = std::abs(e.omega) * e.exposure * camera_.intrinsics.fx;
  if (blur_px >= 1.5) {
    cv::Mat blurred;
    cv::blur(img, blurred, cv::Size(int(std::lround(blur_px)), 1), cv::Point(-1, -1),
             cv::BORDER_REPLICATE);
    img = blurred;
  }
  cv::Mat base;
  if (e.color) {
    base = img.clone();
  } else {
    cv::cvtColor(img, base, cv::COLOR_BGR2GRAY);
  }
  // Light gain/offset through a table, then noise from a counter-based hash (order-free).
  std::array<float, 256> lut;
  const double gain = world_.light_gain * e.gain, offset = world_.light_offset + e.offset;
  for (int i = 0; i < 256; ++i) lut[size_t(i)] = float(i * gain + offset);
  const size_t count = base.total() * size_t(base.channels());
  uint8_t* p = base.ptr<uint8_t>(0);
  const float sigma = float(e.noise_sigma) / 147.8f;  // the sum of 4 bytes has sd 147.8
  const uint64_t key = HashMix(e.seed ^ HashMix(uint64_t(e.frame) + 0x51ED));
  for (size_t i = 0; i < count; i += 2) {
    const uint64_t h = sigma > 0 ? HashMix(key + i) : 0;
    for (size_t j = 0; j < 2 && i + j < count; ++j) {
      const uint64_t b = h >> (32 * j);
      const float noise = float(int(b & 0xFF) + int((b >> 8) & 0xFF) + int((b >> 16) & 0xFF) +
                                int((b >> 24) & 0xFF) - 510);
      const float v = lut[p[i + j]] + sigma * noise;
      p[i + j] = uint8_t(std::clamp(int(v + 0.5f), 0, 255));
    }
  }
  *out = base;
}

}  // namespace vmap::sim
