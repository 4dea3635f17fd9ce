// The simulated indoor world: textured planar polygons for the renderer, vertical obstacle
// footprints for sonar and collisions, ceiling lights, walking people and named teach paths.
// Loaded from a world YAML file (format in libmap/sim/README.md); errors name the file and line.
//
// Frames: the world frame has x, y on the floor and z up, metres; yaw counter-clockwise from x.
// A World is immutable after loading except for the light switches (Bulb::dead_from) that the
// recorder may set before rendering; it is safe to read from several threads.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/sim/texture.h"

namespace vmap::sim {

// A textured convex planar polygon, world frame. Texture coordinates of a point X are
// u = (X - origin) . axis_u * u_scale and v = (X - origin) . axis_v * v_scale, in texels of the
// material's level 0; u runs right and v down as seen from the front side (normal).
struct Surface {
  std::vector<Eigen::Vector3d> corners;  // convex, consecutive, coplanar
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d axis_v = Eigen::Vector3d::UnitY();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double u_scale = 1.0;  // texels per metre
  double v_scale = 1.0;
  int material = 0;  // index into World::materials
  int bulb = -1;     // >= 0: the glowing panel of this ceiling light (emissive while it works)
};

// A vertical obstacle: its footprint segment on the floor and its height range (m).
struct Obstacle {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  double z_min = 0.0;
  double z_max = 0.0;
};

// A ceiling light: lights the scene (no shadows) and glows while it works.
struct Bulb {
  std::string name;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m
  double intensity = 0.35;  // added light level at distance 0 (1 = a texture shown as is)
  double range = 1.5;       // m: the distance at which its contribution halves
  // The bulb is dead from this time (s) on: 0 = always dead, infinity = always works.
  double dead_from = std::numeric_limits<double>::infinity();
  bool DeadAt(double t) const { return t >= dead_from; }
};

// A person: a box walking back and forth along a segment at constant speed.
struct Person {
  Eigen::Vector2d from = Eigen::Vector2d::Zero();
  Eigen::Vector2d to = Eigen::Vector2d::Zero();
  double speed = 0.5;                    // m/s
  Eigen::Vector3d size{0.45, 0.3, 1.7};  // m: width (across the walk), depth, height
  double phase = 0.0;                    // m along the walk at t = 0
  int material = 0;
  // Centre of the footprint at time t (s).
  Eigen::Vector2d PositionAt(double t) const;
};

struct TeachPath {
  std::string name;
  std::vector<Eigen::Vector2d> waypoints;  // m; the robot starts at the first facing the second
  double Length() const;
};

class World {
 public:
  std::string name;
  std::string origin;  // the file it was loaded from, for messages
  uint64_t seed = 0;
  double ambient = 0.55;    // light level with every bulb dead
  double light_gain = 1.0;  // global image gain and offset (grey levels) of the world
  double light_offset = 0.0;
  std::vector<std::string> material_names;
  std::vector<Material> materials;
  std::vector<Surface> surfaces;    // static geometry
  std::vector<Obstacle> obstacles;  // static footprints
  std::vector<Bulb> bulbs;
  std::vector<Person> people;
  std::vector<TeachPath> paths;

  // nullptr when absent; the empty name gives the first path.
  const TeachPath* FindPath(const std::string& path_name) const;
  int FindBulb(const std::string& bulb_name) const;

  // Appends the faces of the people at time t (s).
  void AppendPeopleSurfaces(double t, std::vector<Surface>* out) const;
  // Appends the static obstacles and the people's footprints at time t.
  void AppendObstacles(double t, std::vector<Obstacle>* out) const;

  // Light level at a point with unit normal n at time t: ambient plus working bulbs, with
  // two-sided half-Lambert shading and 1 / (1 + (d / range)^2) fall-off.
  double LightAt(const Eigen::Vector3d& x, const Eigen::Vector3d& n, double t) const;
};

// Distance (m) from `origin` along unit `dir` in the floor plane to the first obstacle of
// `obstacles` whose height range contains z, or `max_range` when none is closer.
// `cos_incidence` (may be null) receives |cos| of the angle between the ray and the hit wall's
// normal (1 = head-on), or 0 when nothing was hit.
double CastRay(const std::vector<Obstacle>& obstacles, const Eigen::Vector2d& origin,
               const Eigen::Vector2d& dir, double z, double max_range,
               double* cos_incidence = nullptr);

// Smallest distance (m) from p to an obstacle whose range overlaps [z_lo, z_hi].
double Clearance(const std::vector<Obstacle>& obstacles, const Eigen::Vector2d& p, double z_lo,
                 double z_hi);

// Loads a world file; image textures are resolved relative to the file's folder.
StatusOr<World> LoadWorld(const std::filesystem::path& path);
// Parses world YAML text; `origin` names it in messages, `base_dir` resolves image files.
StatusOr<World> ParseWorld(const std::string& text, const std::string& origin,
                           const std::filesystem::path& base_dir);

}  // namespace vmap::sim
