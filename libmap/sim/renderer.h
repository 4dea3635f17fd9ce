// CPU renderer of the simulator: perspective-correct textured convex polygons with a depth
// buffer, smooth lighting from the world's ceiling lights, then image effects (lens distortion,
// motion blur, global gain/offset, sensor noise). Deterministic: the same world, pose, time and
// effects (seed, frame) give the same bytes.
// Thread safety: a Renderer owns its buffers; use one per thread. It keeps a reference to the
// World, which must outlive it.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "libmap/sim/camera.h"
#include "libmap/sim/world.h"

namespace vmap::sim {

struct FrameEffects {
  bool color = false;        // BGR 8-bit when true, else 8-bit grey
  double gain = 1.0;         // multiplies the world's light gain for this frame
  double offset = 0.0;       // grey levels added (after the world's offset)
  double noise_sigma = 2.0;  // grey levels, Gaussian-like sensor noise; 0 = none
  double omega = 0.0;        // rad/s: the camera's rotation speed during the exposure
  double exposure = 0.0;     // s; motion blur of omega * exposure * fx pixels; 0 = none
  uint64_t seed = 0;         // noise = f(seed, frame, pixel)
  int64_t frame = 0;
};

class Renderer {
 public:
  Renderer(const World& world, SimCamera camera);

  const SimCamera& camera() const { return camera_; }

  // The image seen from a robot at `world_from_base` at time t (s; moves people, kills bulbs).
  cv::Mat Render(const Pose2& world_from_base, double t, const FrameEffects& effects);

  // 1 / Z (1/m, Z along the optical axis) of the last render before distortion, row-major;
  // 0 where nothing was drawn.
  const std::vector<float>& inverse_depth() const { return inv_depth_; }

 private:
  void DrawSurface(const Surface& s, const Eigen::Isometry3d& cam_from_world, double t);
  void ApplyEffects(const FrameEffects& e, cv::Mat* out);

  const World& world_;
  SimCamera camera_;
  cv::Mat colour_;                // CV_8UC3 BGR, the undistorted render
  std::vector<float> inv_depth_;  // width * height
  std::vector<Surface> frame_surfaces_;
  std::vector<int> order_;
  std::vector<double> order_key_;
  cv::Mat distort_map_x_, distort_map_y_;  // for cameras with distortion
};

}  // namespace vmap::sim
