#include "libmap/sim/world.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "libmap/core/files.h"

namespace vmap::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kDecalOffset = 0.005;  // m: decals sit this far in front of their wall
constexpr double kFrameWidth = 0.06;    // m: door frame strips around an opening

// ---- YAML helpers: every error names origin:line. -------------------------------------------

class Reader {
 public:
  explicit Reader(std::string origin) : origin_(std::move(origin)) {}

  std::string At(const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    if (m.line < 0) return origin_;
    return origin_ + ":" + std::to_string(m.line + 1);
  }
  Status Error(const YAML::Node& n, const std::string& what) const {
    return InvalidArgument(At(n) + ": " + what);
  }

  Status RequireMap(const YAML::Node& n, const std::string& what) const {
    if (!n.IsMap()) return Error(n, what + " must be a map of keys");
    return Status::Ok();
  }
  Status CheckKeys(const YAML::Node& n, const std::set<std::string>& allowed,
                   const std::string& what) const {
    VMAP_RETURN_IF_ERROR(RequireMap(n, what));
    for (const auto& kv : n) {
      const std::string key = kv.first.Scalar();
      if (!allowed.count(key)) return Error(kv.first, "unknown key '" + key + "' in " + what);
    }
    return Status::Ok();
  }

  StatusOr<double> Number(const YAML::Node& map, const std::string& key, std::optional<double> def,
                          const std::string& what) const {
    const YAML::Node n = map[key];
    if (!n) {
      if (def) return *def;
      return Error(map, what + " needs '" + key + "'");
    }
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      return Error(n, what + ": '" + key + "' must be a number");
    }
    if (!std::isfinite(v)) return Error(n, what + ": '" + key + "' must be finite");
    return v;
  }
  StatusOr<double> Positive(const YAML::Node& map, const std::string& key,
                            std::optional<double> def, const std::string& what) const {
    VMAP_ASSIGN_OR_RETURN(double v, Number(map, key, def, what));
    if (v <= 0) return Error(map[key] ? map[key] : map, what + ": '" + key + "' must be positive");
    return v;
  }
  StatusOr<std::vector<double>> Numbers(const YAML::Node& n, size_t count,
                                        const std::string& what) const {
    if (!n.IsSequence() || n.size() != count) {
      return Error(n, what + " must be a list of " + std::to_string(count) + " numbers");
    }
    std::vector<double> out;
    for (const auto& e : n) {
      try {
        out.push_back(e.as<double>());
      } catch (const YAML::Exception&) {
        return Error(e, what + " holds a non-number");
      }
      if (!std::isfinite(out.back())) return Error(e, what + " holds a non-finite number");
    }
    return out;
  }
  StatusOr<Vector2d> Point(const YAML::Node& map, const std::string& key,
                           const std::string& what) const {
    const YAML::Node n = map[key];
    if (!n) return Error(map, what + " needs '" + key + "' [x, y]");
    return PointOf(n, what + " '" + key + "'");
  }
  StatusOr<Vector2d> PointOf(const YAML::Node& n, const std::string& what) const {
    VMAP_ASSIGN_OR_RETURN(auto v, Numbers(n, 2, what));
    return Vector2d(v[0], v[1]);
  }
  StatusOr<std::string> String(const YAML::Node& map, const std::string& key,
                               std::optional<std::string> def, const std::string& what) const {
    const YAML::Node n = map[key];
    if (!n) {
      if (def) return *def;
      return Error(map, what + " needs '" + key + "'");
    }
    if (!n.IsScalar()) return Error(n, what + ": '" + key + "' must be a string");
    return n.Scalar();
  }
  StatusOr<bool> Bool(const YAML::Node& map, const std::string& key, bool def,
                      const std::string& what) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      return Error(n, what + ": '" + key + "' must be true or false");
    }
  }
  StatusOr<std::array<int, 3>> Color(const YAML::Node& map, const std::string& key,
                                     std::array<int, 3> def, const std::string& what) const {
    const YAML::Node n = map[key];
    if (!n) return def;
    VMAP_ASSIGN_OR_RETURN(auto v, Numbers(n, 3, what + " '" + key + "' (R, G, B)"));
    std::array<int, 3> c{};
    for (size_t i = 0; i < 3; ++i) {
      if (v[i] < 0 || v[i] > 255) return Error(n, what + ": '" + key + "' values must be 0..255");
      c[i] = int(v[i]);
    }
    return c;
  }
  StatusOr<YAML::Node> List(const YAML::Node& root, const std::string& key) const {
    const YAML::Node n = root[key];
    if (!n) return YAML::Node(YAML::NodeType::Sequence);
    if (!n.IsSequence()) return Error(n, "'" + key + "' must be a list");
    return n;
  }

 private:
  std::string origin_;
};

// ---- Geometry builders. --------------------------------------------------------------------

struct Wall {
  std::string name;
  Vector2d a, b;
  double height = 2.6;
  int material = 0;
  double skirting = 0.0;  // m, 0 = none
  int skirting_material = 0;
  YAML::Node node;
  double Length() const { return (b - a).norm(); }
  Vector2d Dir() const { return (b - a).normalized(); }
  Vector2d Left() const { return {-Dir().y(), Dir().x()}; }
};

struct Opening {
  double s0, s1, height;  // along the wall from a, m; door height
};

// A vertical rectangle on a wall, seen from side `sign` (+1 left of a->b, -1 right), spanning
// [s0, s1] along the wall and [z0, z1] in height, pushed `offset` m out of the wall.
Surface WallRect(const Wall& w, double s0, double s1, double z0, double z1, int sign, double offset,
                 int material, const Material& m) {
  const Vector2d d = w.Dir();
  const Vector2d n2 = w.Left() * double(sign);
  auto at = [&](double s, double z) {
    const Vector2d p = w.a + d * s + n2 * offset;
    return Vector3d(p.x(), p.y(), z);
  };
  Surface f;
  f.corners = {at(s0, z0), at(s1, z0), at(s1, z1), at(s0, z1)};
  f.normal = Vector3d(n2.x(), n2.y(), 0.0);
  // Seen from the front, "right" is -d on the left side and +d on the right side.
  const double s_left_edge = sign > 0 ? s1 : s0;
  f.origin = at(s_left_edge, z1);
  f.axis_u = Vector3d(-d.x(), -d.y(), 0.0) * double(sign);
  f.axis_v = Vector3d(0, 0, -1);
  f.material = material;
  if (m.stretched) {
    f.u_scale = m.texture.level(0).width / std::max(1e-6, s1 - s0);
    f.v_scale = m.texture.level(0).height / std::max(1e-6, z1 - z0);
  } else {
    f.u_scale = f.v_scale = m.texels_per_metre;
  }
  return f;
}

// A horizontal rectangle at height z, normal up (+1) or down (-1).
Surface FloorRect(const Vector2d& lo, const Vector2d& hi, double z, int up, int material,
                  const Material& m) {
  Surface f;
  f.corners = {{lo.x(), lo.y(), z}, {hi.x(), lo.y(), z}, {hi.x(), hi.y(), z}, {lo.x(), hi.y(), z}};
  f.normal = Vector3d(0, 0, double(up));
  f.origin = Vector3d(lo.x(), hi.y(), z);
  f.axis_u = Vector3d(1, 0, 0);
  f.axis_v = Vector3d(0, -1, 0);
  f.material = material;
  if (m.stretched) {
    f.u_scale = m.texture.level(0).width / std::max(1e-6, hi.x() - lo.x());
    f.v_scale = m.texture.level(0).height / std::max(1e-6, hi.y() - lo.y());
  } else {
    f.u_scale = f.v_scale = m.texels_per_metre;
  }
  return f;
}

// The faces (4 sides and top) of a box centred at c (footprint) with size (sx, sy, sz) and yaw.
void AppendBox(const Vector2d& c, const Vector3d& size, double yaw, int material, const Material& m,
               int bulb, std::vector<Surface>* out, std::vector<Obstacle>* obstacles) {
  const Vector2d ex(std::cos(yaw), std::sin(yaw)), ey(-std::sin(yaw), std::cos(yaw));
  const Vector2d hx = ex * (size.x() / 2), hy = ey * (size.y() / 2);
  const Vector2d p[4] = {c - hx - hy, c + hx - hy, c + hx + hy, c - hx + hy};  // counter-clockwise
  for (int i = 0; i < 4; ++i) {
    Wall w;
    w.a = p[(i + 1) % 4];
    w.b = p[i];  // reversed so that "left" of a->b points out of the box
    const double len = w.Length();
    out->push_back(WallRect(w, 0, len, 0, size.z(), +1, 0.0, material, m));
    out->back().bulb = bulb;
    if (obstacles) obstacles->push_back({p[i], p[(i + 1) % 4], 0.0, size.z()});
  }
  Surface top;
  top.corners = {{p[0].x(), p[0].y(), size.z()},
                 {p[1].x(), p[1].y(), size.z()},
                 {p[2].x(), p[2].y(), size.z()},
                 {p[3].x(), p[3].y(), size.z()}};
  top.normal = Vector3d::UnitZ();
  top.origin = Vector3d(p[3].x(), p[3].y(), size.z());
  top.axis_u = Vector3d(ex.x(), ex.y(), 0);
  top.axis_v = Vector3d(-ey.x(), -ey.y(), 0);
  top.material = material;
  top.bulb = bulb;
  top.u_scale = m.stretched ? m.texture.level(0).width / size.x() : m.texels_per_metre;
  top.v_scale = m.stretched ? m.texture.level(0).height / size.y() : m.texels_per_metre;
  out->push_back(top);
}

StatusOr<MaterialKind> ParseKind(const Reader& r, const YAML::Node& n) {
  static const std::map<std::string, MaterialKind> kKinds = {
      {"plain", MaterialKind::kPlain},     {"tiles", MaterialKind::kTiles},
      {"stripes", MaterialKind::kStripes}, {"noise", MaterialKind::kNoise},
      {"text", MaterialKind::kText},       {"poster", MaterialKind::kPoster},
      {"door", MaterialKind::kDoor},       {"image", MaterialKind::kImage}};
  if (!n || !n.IsScalar())
    return r.Error(
        n, "material needs 'type' (plain, tiles, stripes, noise, text, poster, door, image)");
  auto it = kKinds.find(n.Scalar());
  if (it == kKinds.end()) {
    return r.Error(n, "unknown material type '" + n.Scalar() +
                          "' (plain, tiles, stripes, noise, text, poster, door, image)");
  }
  return it->second;
}

class Builder {
 public:
  Builder(const std::string& origin, std::filesystem::path base_dir)
      : r_(origin), base_dir_(std::move(base_dir)) {
    world_.origin = origin;
  }

  StatusOr<World> Build(const YAML::Node& root) {
    VMAP_RETURN_IF_ERROR(
        r_.CheckKeys(root,
                     {"name", "seed", "wall_height", "ambient", "light", "materials", "areas",
                      "walls", "doors", "decals", "boxes", "lights", "people", "paths"},
                     "the world"));
    VMAP_ASSIGN_OR_RETURN(world_.name, r_.String(root, "name", std::string("world"), "the world"));
    VMAP_ASSIGN_OR_RETURN(double seed, r_.Number(root, "seed", 0.0, "the world"));
    world_.seed = uint64_t(std::llround(std::abs(seed)));
    VMAP_ASSIGN_OR_RETURN(wall_height_, r_.Positive(root, "wall_height", 2.6, "the world"));
    VMAP_ASSIGN_OR_RETURN(world_.ambient, r_.Number(root, "ambient", 0.55, "the world"));
    if (const YAML::Node l = root["light"]) {
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(l, {"gain", "offset"}, "'light'"));
      VMAP_ASSIGN_OR_RETURN(world_.light_gain, r_.Positive(l, "gain", 1.0, "'light'"));
      VMAP_ASSIGN_OR_RETURN(world_.light_offset, r_.Number(l, "offset", 0.0, "'light'"));
    }
    VMAP_RETURN_IF_ERROR(Materials(root));
    VMAP_RETURN_IF_ERROR(Areas(root));
    VMAP_RETURN_IF_ERROR(Walls(root));
    VMAP_RETURN_IF_ERROR(Doors(root));
    VMAP_RETURN_IF_ERROR(Decals(root));
    VMAP_RETURN_IF_ERROR(EmitWalls());
    VMAP_RETURN_IF_ERROR(Boxes(root));
    VMAP_RETURN_IF_ERROR(Lights(root));
    VMAP_RETURN_IF_ERROR(People(root));
    VMAP_RETURN_IF_ERROR(Paths(root));
    return std::move(world_);
  }

 private:
  Status Materials(const YAML::Node& root) {
    // Built-in materials a world may use without defining them (and may override).
    std::vector<MaterialSpec> specs;
    auto builtin = [&](const std::string& name, MaterialKind kind, std::array<int, 3> c,
                       std::array<int, 3> c2, double size, double line) {
      MaterialSpec s;
      s.name = name;
      s.kind = kind;
      s.color = c;
      s.color2 = c2;
      s.size = size;
      s.line_width = line;
      return s;
    };
    std::map<std::string, MaterialSpec> by_name;
    by_name["wall"] = builtin("wall", MaterialKind::kPlain, {205, 200, 188}, {0, 0, 0}, 1, 0);
    by_name["skirting"] = builtin("skirting", MaterialKind::kPlain, {70, 55, 45}, {0, 0, 0}, 1, 0);
    by_name["door_frame"] =
        builtin("door_frame", MaterialKind::kPlain, {95, 90, 85}, {0, 0, 0}, 1, 0);
    by_name["light_panel"] =
        builtin("light_panel", MaterialKind::kTiles, {250, 250, 245}, {170, 170, 170}, 0.15, 0.01);
    by_name["person"] =
        builtin("person", MaterialKind::kStripes, {60, 70, 110}, {150, 40, 40}, 0.25, 0.08);
    by_name["person"].vertical = false;
    by_name["door"] = builtin("door", MaterialKind::kDoor, {130, 90, 60}, {80, 75, 70}, 1, 0);
    std::vector<std::string> order = {"wall",        "skirting", "door_frame",
                                      "light_panel", "person",   "door"};

    VMAP_ASSIGN_OR_RETURN(YAML::Node mats, [&]() -> StatusOr<YAML::Node> {
      const YAML::Node n = root["materials"];
      if (!n) return YAML::Node(YAML::NodeType::Map);
      if (!n.IsMap()) return r_.Error(n, "'materials' must be a map from names to materials");
      return n;
    }());
    for (const auto& kv : mats) {
      const std::string name = kv.first.Scalar();
      const YAML::Node n = kv.second;
      const std::string what = "material '" + name + "'";
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(n,
                                        {"type", "color", "color2", "size", "line_width",
                                         "variation", "vertical", "seed", "file"},
                                        what));
      MaterialSpec s;
      s.name = name;
      VMAP_ASSIGN_OR_RETURN(s.kind, ParseKind(r_, n["type"] ? n["type"] : n));
      VMAP_ASSIGN_OR_RETURN(s.color, r_.Color(n, "color", s.color, what));
      VMAP_ASSIGN_OR_RETURN(s.color2, r_.Color(n, "color2", s.color2, what));
      VMAP_ASSIGN_OR_RETURN(s.size, r_.Positive(n, "size", s.size, what));
      VMAP_ASSIGN_OR_RETURN(s.line_width, r_.Positive(n, "line_width", s.line_width, what));
      VMAP_ASSIGN_OR_RETURN(s.variation, r_.Number(n, "variation", s.variation, what));
      VMAP_ASSIGN_OR_RETURN(s.vertical, r_.Bool(n, "vertical", s.vertical, what));
      VMAP_ASSIGN_OR_RETURN(double seed, r_.Number(n, "seed", 0.0, what));
      s.seed = int(seed);
      if (s.kind == MaterialKind::kImage) {
        VMAP_ASSIGN_OR_RETURN(std::string file, r_.String(n, "file", std::nullopt, what));
        s.file = base_dir_ / file;
      }
      if (!by_name.count(name)) order.push_back(name);
      by_name[name] = s;
      lines_[name] = n;
    }
    for (const auto& name : order) {
      auto m = MakeMaterial(by_name[name], world_.seed);
      if (!m.ok()) {
        const auto it = lines_.find(name);
        if (it != lines_.end())
          return r_.Error(it->second, "material '" + name + "': " + m.status().message());
        return m.status();
      }
      material_index_[name] = int(world_.materials.size());
      world_.material_names.push_back(name);
      world_.materials.push_back(std::move(m).value());
    }
    return Status::Ok();
  }

  StatusOr<int> MaterialRef(const YAML::Node& map, const std::string& key,
                            std::optional<std::string> def, const std::string& what) {
    VMAP_ASSIGN_OR_RETURN(std::string name, r_.String(map, key, def, what));
    auto it = material_index_.find(name);
    if (it == material_index_.end()) {
      return r_.Error(map[key] ? map[key] : map, what + ": no material named '" + name + "'");
    }
    return it->second;
  }
  const Material& Mat(int i) const { return world_.materials[size_t(i)]; }

  Status Areas(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "areas"));
    for (const auto& n : list) {
      const std::string what = "area";
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(n, {"min", "max", "floor", "ceiling", "height"}, what));
      VMAP_ASSIGN_OR_RETURN(Vector2d lo, r_.Point(n, "min", what));
      VMAP_ASSIGN_OR_RETURN(Vector2d hi, r_.Point(n, "max", what));
      if (hi.x() <= lo.x() || hi.y() <= lo.y())
        return r_.Error(n, "area: 'max' must be above 'min' in x and y");
      VMAP_ASSIGN_OR_RETURN(double h, r_.Positive(n, "height", wall_height_, what));
      VMAP_ASSIGN_OR_RETURN(int floor, MaterialRef(n, "floor", "wall", what));
      VMAP_ASSIGN_OR_RETURN(int ceiling, MaterialRef(n, "ceiling", "wall", what));
      world_.surfaces.push_back(FloorRect(lo, hi, 0.0, +1, floor, Mat(floor)));
      world_.surfaces.push_back(FloorRect(lo, hi, h, -1, ceiling, Mat(ceiling)));
    }
    return Status::Ok();
  }

  Status AddWall(const YAML::Node& n, const std::string& name, const Vector2d& a,
                 const Vector2d& b) {
    const std::string what = "wall '" + name + "'";
    if ((b - a).norm() < 1e-3) return r_.Error(n, what + " has zero length");
    if (wall_index_.count(name)) return r_.Error(n, "two walls are named '" + name + "'");
    Wall w;
    w.name = name;
    w.a = a;
    w.b = b;
    w.node = n;
    VMAP_ASSIGN_OR_RETURN(w.height, r_.Positive(n, "height", wall_height_, what));
    VMAP_ASSIGN_OR_RETURN(w.material, MaterialRef(n, "material", "wall", what));
    VMAP_ASSIGN_OR_RETURN(w.skirting, r_.Number(n, "skirting", 0.1, what));
    VMAP_ASSIGN_OR_RETURN(w.skirting_material,
                          MaterialRef(n, "skirting_material", "skirting", what));
    wall_index_[name] = walls_.size();
    walls_.push_back(w);
    openings_.emplace_back();
    return Status::Ok();
  }

  Status Walls(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "walls"));
    int unnamed = 0;
    for (const auto& n : list) {
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(n,
                                        {"name", "from", "to", "polyline", "closed", "height",
                                         "material", "skirting", "skirting_material"},
                                        "wall"));
      VMAP_ASSIGN_OR_RETURN(std::string name,
                            r_.String(n, "name", "wall" + std::to_string(unnamed++), "wall"));
      if (n["polyline"]) {
        if (n["from"] || n["to"])
          return r_.Error(n, "wall '" + name + "': give either 'polyline' or 'from'/'to'");
        const YAML::Node pl = n["polyline"];
        if (!pl.IsSequence() || pl.size() < 2)
          return r_.Error(pl, "wall '" + name + "': 'polyline' needs >= 2 points");
        std::vector<Vector2d> pts;
        for (const auto& p : pl) {
          VMAP_ASSIGN_OR_RETURN(Vector2d v, r_.PointOf(p, "wall '" + name + "' polyline point"));
          pts.push_back(v);
        }
        VMAP_ASSIGN_OR_RETURN(bool closed, r_.Bool(n, "closed", false, "wall '" + name + "'"));
        if (closed) pts.push_back(pts.front());
        for (size_t i = 0; i + 1 < pts.size(); ++i) {
          VMAP_RETURN_IF_ERROR(AddWall(n, name + "." + std::to_string(i), pts[i], pts[i + 1]));
        }
      } else {
        VMAP_ASSIGN_OR_RETURN(Vector2d a, r_.Point(n, "from", "wall '" + name + "'"));
        VMAP_ASSIGN_OR_RETURN(Vector2d b, r_.Point(n, "to", "wall '" + name + "'"));
        VMAP_RETURN_IF_ERROR(AddWall(n, name, a, b));
      }
    }
    return Status::Ok();
  }

  StatusOr<size_t> WallRef(const YAML::Node& n, const std::string& what) {
    VMAP_ASSIGN_OR_RETURN(std::string name, r_.String(n, "wall", std::nullopt, what));
    auto it = wall_index_.find(name);
    if (it == wall_index_.end())
      return r_.Error(n["wall"], what + ": no wall named '" + name + "'");
    return it->second;
  }

  Status Doors(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "doors"));
    for (const auto& n : list) {
      const std::string what = "door";
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(
          n, {"wall", "at", "width", "height", "material", "frame_material", "open"}, what));
      VMAP_ASSIGN_OR_RETURN(size_t wi, WallRef(n, what));
      const Wall& w = walls_[wi];
      VMAP_ASSIGN_OR_RETURN(double at, r_.Number(n, "at", std::nullopt, what));
      VMAP_ASSIGN_OR_RETURN(double width, r_.Positive(n, "width", 0.9, what));
      VMAP_ASSIGN_OR_RETURN(double height,
                            r_.Positive(n, "height", std::min(2.05, w.height), what));
      VMAP_ASSIGN_OR_RETURN(bool open, r_.Bool(n, "open", false, what));
      VMAP_ASSIGN_OR_RETURN(int frame, MaterialRef(n, "frame_material", "door_frame", what));
      const double s0 = at - width / 2, s1 = at + width / 2;
      if (s0 < kFrameWidth || s1 > w.Length() - kFrameWidth || height > w.height) {
        return r_.Error(n, what + " does not fit in wall '" + w.name + "' (length " +
                               std::to_string(w.Length()) + " m)");
      }
      for (const Opening& o : openings_[wi]) {
        if (s0 < o.s1 + kFrameWidth && o.s0 < s1 + kFrameWidth)
          return r_.Error(n, what + " overlaps another door");
      }
      for (int sign : {+1, -1}) {
        const double off = kDecalOffset;
        world_.surfaces.push_back(
            WallRect(w, s0 - kFrameWidth, s0, 0, height, sign, off, frame, Mat(frame)));
        world_.surfaces.push_back(
            WallRect(w, s1, s1 + kFrameWidth, 0, height, sign, off, frame, Mat(frame)));
        world_.surfaces.push_back(WallRect(w, s0 - kFrameWidth, s1 + kFrameWidth, height,
                                           std::min(w.height, height + kFrameWidth), sign, off,
                                           frame, Mat(frame)));
      }
      if (!open) {
        VMAP_ASSIGN_OR_RETURN(int leaf, MaterialRef(n, "material", "door", what));
        for (int sign : {+1, -1}) {
          world_.surfaces.push_back(WallRect(w, s0, s1, 0, height, sign, 0.002, leaf, Mat(leaf)));
        }
        const Vector2d d = w.Dir();
        world_.obstacles.push_back({w.a + d * s0, w.a + d * s1, 0.0, height});
      }
      openings_[wi].push_back({s0, s1, height});
    }
    return Status::Ok();
  }

  Status Decals(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "decals"));
    for (const auto& n : list) {
      const std::string what = "decal";
      VMAP_RETURN_IF_ERROR(
          r_.CheckKeys(n, {"wall", "at", "bottom", "width", "height", "material", "side"}, what));
      VMAP_ASSIGN_OR_RETURN(size_t wi, WallRef(n, what));
      const Wall& w = walls_[wi];
      VMAP_ASSIGN_OR_RETURN(double at, r_.Number(n, "at", std::nullopt, what));
      VMAP_ASSIGN_OR_RETURN(double bottom, r_.Number(n, "bottom", 1.0, what));
      VMAP_ASSIGN_OR_RETURN(double width, r_.Positive(n, "width", 0.6, what));
      VMAP_ASSIGN_OR_RETURN(double height, r_.Positive(n, "height", 0.8, what));
      VMAP_ASSIGN_OR_RETURN(int mat, MaterialRef(n, "material", std::nullopt, what));
      VMAP_ASSIGN_OR_RETURN(std::string side, r_.String(n, "side", std::string("left"), what));
      if (side != "left" && side != "right" && side != "both") {
        return r_.Error(n["side"], what + ": 'side' must be left, right or both");
      }
      if (at - width / 2 < 0 || at + width / 2 > w.Length() || bottom < 0 ||
          bottom + height > w.height) {
        return r_.Error(n, what + " does not fit on wall '" + w.name + "'");
      }
      for (int sign : {+1, -1}) {
        if ((sign > 0 && side == "right") || (sign < 0 && side == "left")) continue;
        world_.surfaces.push_back(WallRect(w, at - width / 2, at + width / 2, bottom,
                                           bottom + height, sign, kDecalOffset, mat, Mat(mat)));
      }
    }
    return Status::Ok();
  }

  // Walls cut around their door openings, with skirting boards on both sides.
  Status EmitWalls() {
    for (size_t i = 0; i < walls_.size(); ++i) {
      const Wall& w = walls_[i];
      auto ops = openings_[i];
      std::sort(ops.begin(), ops.end(),
                [](const Opening& x, const Opening& y) { return x.s0 < y.s0; });
      const Vector2d d = w.Dir();
      double s = 0.0;
      auto solid = [&](double from, double to) {
        if (to - from < 1e-6) return;
        world_.surfaces.push_back(
            WallRect(w, from, to, 0, w.height, +1, 0.0, w.material, Mat(w.material)));
        world_.obstacles.push_back({w.a + d * from, w.a + d * to, 0.0, w.height});
        if (w.skirting > 0) {
          for (int sign : {+1, -1}) {
            world_.surfaces.push_back(WallRect(w, from, to, 0, w.skirting, sign, kDecalOffset,
                                               w.skirting_material, Mat(w.skirting_material)));
          }
        }
      };
      for (const Opening& o : ops) {
        solid(s, o.s0);
        if (o.height < w.height - 1e-6) {
          world_.surfaces.push_back(
              WallRect(w, o.s0, o.s1, o.height, w.height, +1, 0.0, w.material, Mat(w.material)));
          world_.obstacles.push_back({w.a + d * o.s0, w.a + d * o.s1, o.height, w.height});
        }
        s = o.s1;
      }
      solid(s, w.Length());
    }
    return Status::Ok();
  }

  Status Boxes(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "boxes"));
    for (const auto& n : list) {
      const std::string what = "box";
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(n, {"center", "size", "yaw", "material"}, what));
      VMAP_ASSIGN_OR_RETURN(Vector2d c, r_.Point(n, "center", what));
      if (!n["size"]) return r_.Error(n, "box needs 'size' [x, y, z]");
      VMAP_ASSIGN_OR_RETURN(auto sz, r_.Numbers(n["size"], 3, "box 'size'"));
      if (sz[0] <= 0 || sz[1] <= 0 || sz[2] <= 0)
        return r_.Error(n["size"], "box 'size' must be positive");
      VMAP_ASSIGN_OR_RETURN(double yaw, r_.Number(n, "yaw", 0.0, what));
      VMAP_ASSIGN_OR_RETURN(int mat, MaterialRef(n, "material", "wall", what));
      AppendBox(c, Vector3d(sz[0], sz[1], sz[2]), yaw, mat, Mat(mat), -1, &world_.surfaces,
                &world_.obstacles);
    }
    return Status::Ok();
  }

  Status Lights(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "lights"));
    const int panel = material_index_.at("light_panel");
    for (const auto& n : list) {
      const std::string what = "light";
      VMAP_RETURN_IF_ERROR(
          r_.CheckKeys(n, {"name", "at", "size", "height", "intensity", "range", "dead"}, what));
      Bulb b;
      VMAP_ASSIGN_OR_RETURN(
          b.name, r_.String(n, "name", "light" + std::to_string(world_.bulbs.size()), what));
      if (world_.FindBulb(b.name) >= 0) return r_.Error(n, "two lights are named '" + b.name + "'");
      VMAP_ASSIGN_OR_RETURN(Vector2d at, r_.Point(n, "at", what));
      std::vector<double> size = {1.2, 0.3};
      if (n["size"]) {
        VMAP_ASSIGN_OR_RETURN(size, r_.Numbers(n["size"], 2, "light 'size'"));
        if (size[0] <= 0 || size[1] <= 0)
          return r_.Error(n["size"], "light 'size' must be positive");
      }
      VMAP_ASSIGN_OR_RETURN(double h, r_.Positive(n, "height", wall_height_, what));
      VMAP_ASSIGN_OR_RETURN(b.intensity, r_.Number(n, "intensity", 0.35, what));
      VMAP_ASSIGN_OR_RETURN(b.range, r_.Positive(n, "range", 1.5, what));
      VMAP_ASSIGN_OR_RETURN(bool dead, r_.Bool(n, "dead", false, what));
      if (dead) b.dead_from = 0.0;
      b.position = Vector3d(at.x(), at.y(), h - 0.05);
      const int bulb = int(world_.bulbs.size());
      world_.bulbs.push_back(b);
      // The panel: a flat box hanging 3 cm below the ceiling.
      std::vector<Surface> faces;
      Vector2d c = at;
      AppendBox(c, Vector3d(size[0], size[1], 0.03), 0.0, panel, Mat(panel), bulb, &faces, nullptr);
      for (Surface& f : faces) {
        const bool cap = f.normal.z() > 0.5;
        for (auto& p : f.corners) p.z() += h - 0.03 - (cap ? 0.03 : 0.0);
        f.origin.z() += h - 0.03 - (cap ? 0.03 : 0.0);
        if (cap) f.normal = -f.normal;  // the box's top becomes the glowing underside
      }
      world_.surfaces.insert(world_.surfaces.end(), faces.begin(), faces.end());
    }
    return Status::Ok();
  }

  Status People(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "people"));
    for (const auto& n : list) {
      const std::string what = "person";
      VMAP_RETURN_IF_ERROR(
          r_.CheckKeys(n, {"from", "to", "speed", "size", "phase", "material"}, what));
      Person p;
      VMAP_ASSIGN_OR_RETURN(p.from, r_.Point(n, "from", what));
      VMAP_ASSIGN_OR_RETURN(p.to, r_.Point(n, "to", what));
      if ((p.to - p.from).norm() < 1e-3) return r_.Error(n, "person: 'from' and 'to' must differ");
      VMAP_ASSIGN_OR_RETURN(p.speed, r_.Number(n, "speed", 0.6, what));
      if (n["size"]) {
        VMAP_ASSIGN_OR_RETURN(auto sz, r_.Numbers(n["size"], 3, "person 'size'"));
        if (sz[0] <= 0 || sz[1] <= 0 || sz[2] <= 0)
          return r_.Error(n["size"], "person 'size' must be positive");
        p.size = Vector3d(sz[0], sz[1], sz[2]);
      }
      VMAP_ASSIGN_OR_RETURN(p.phase, r_.Number(n, "phase", 0.0, what));
      VMAP_ASSIGN_OR_RETURN(p.material, MaterialRef(n, "material", "person", what));
      world_.people.push_back(p);
    }
    return Status::Ok();
  }

  Status Paths(const YAML::Node& root) {
    VMAP_ASSIGN_OR_RETURN(YAML::Node list, r_.List(root, "paths"));
    for (const auto& n : list) {
      VMAP_RETURN_IF_ERROR(r_.CheckKeys(n, {"name", "waypoints"}, "path"));
      TeachPath p;
      VMAP_ASSIGN_OR_RETURN(p.name, r_.String(n, "name", std::nullopt, "path"));
      if (world_.FindPath(p.name) && !p.name.empty())
        return r_.Error(n, "two paths are named '" + p.name + "'");
      const YAML::Node w = n["waypoints"];
      if (!w || !w.IsSequence() || w.size() < 2) {
        return r_.Error(w ? w : n,
                        "path '" + p.name + "' needs 'waypoints', a list of >= 2 points");
      }
      for (const auto& e : w) {
        VMAP_ASSIGN_OR_RETURN(Vector2d v, r_.PointOf(e, "path '" + p.name + "' waypoint"));
        if (!p.waypoints.empty() && (v - p.waypoints.back()).norm() < 1e-3) {
          return r_.Error(e, "path '" + p.name + "' repeats a waypoint");
        }
        p.waypoints.push_back(v);
      }
      world_.paths.push_back(p);
    }
    if (world_.paths.empty()) return InvalidArgument(world_.origin + ": the world has no 'paths'");
    return Status::Ok();
  }

  Reader r_;
  std::filesystem::path base_dir_;
  World world_;
  double wall_height_ = 2.6;
  std::map<std::string, int> material_index_;
  std::map<std::string, YAML::Node> lines_;
  std::vector<Wall> walls_;
  std::map<std::string, size_t> wall_index_;
  std::vector<std::vector<Opening>> openings_;
};

}  // namespace

Eigen::Vector2d Person::PositionAt(double t) const {
  const double len = (to - from).norm();
  double s = std::fmod(phase + speed * t, 2 * len);
  if (s < 0) s += 2 * len;
  if (s > len) s = 2 * len - s;
  return from + (to - from) * (s / len);
}

double TeachPath::Length() const {
  double l = 0;
  for (size_t i = 1; i < waypoints.size(); ++i) l += (waypoints[i] - waypoints[i - 1]).norm();
  return l;
}

const TeachPath* World::FindPath(const std::string& path_name) const {
  if (path_name.empty()) return paths.empty() ? nullptr : &paths.front();
  for (const auto& p : paths) {
    if (p.name == path_name) return &p;
  }
  return nullptr;
}

int World::FindBulb(const std::string& bulb_name) const {
  for (size_t i = 0; i < bulbs.size(); ++i) {
    if (bulbs[i].name == bulb_name) return int(i);
  }
  return -1;
}

void World::AppendPeopleSurfaces(double t, std::vector<Surface>* out) const {
  for (const Person& p : people) {
    const Eigen::Vector2d d = (p.to - p.from).normalized();
    // Width across the walking direction: the box's x axis is across, y along.
    AppendBox(p.PositionAt(t), p.size, std::atan2(d.y(), d.x()) + std::numbers::pi / 2, p.material,
              materials[size_t(p.material)], -1, out, nullptr);
  }
}

void World::AppendObstacles(double t, std::vector<Obstacle>* out) const {
  out->insert(out->end(), obstacles.begin(), obstacles.end());
  std::vector<Surface> unused;
  for (const Person& p : people) {
    const Eigen::Vector2d d = (p.to - p.from).normalized();
    AppendBox(p.PositionAt(t), p.size, std::atan2(d.y(), d.x()) + std::numbers::pi / 2, p.material,
              materials[size_t(p.material)], -1, &unused, out);
  }
}

double World::LightAt(const Eigen::Vector3d& x, const Eigen::Vector3d& n, double t) const {
  double l = ambient;
  for (const Bulb& b : bulbs) {
    if (b.DeadAt(t)) continue;
    const Eigen::Vector3d to = b.position - x;
    const double d2 = to.squaredNorm();
    const double c = std::abs(n.dot(to)) / std::sqrt(d2 + 1e-12);
    l += b.intensity * (0.5 + 0.5 * c) / (1.0 + d2 / (b.range * b.range));
  }
  return l;
}

double CastRay(const std::vector<Obstacle>& obstacles, const Eigen::Vector2d& o,
               const Eigen::Vector2d& dir, double z, double max_range, double* cos_incidence) {
  double best = max_range;
  double best_cos = 0.0;
  for (const Obstacle& ob : obstacles) {
    if (z < ob.z_min || z > ob.z_max) continue;
    const Eigen::Vector2d e = ob.b - ob.a;
    const double den = dir.x() * e.y() - dir.y() * e.x();  // cross(dir, e)
    if (std::abs(den) < 1e-12) continue;
    const Eigen::Vector2d w = ob.a - o;
    const double t = (w.x() * e.y() - w.y() * e.x()) / den;
    const double s = (w.x() * dir.y() - w.y() * dir.x()) / den;
    if (t < 0 || t >= best || s < 0 || s > 1) continue;
    best = t;
    best_cos = std::abs(den) / e.norm();  // |sin(dir, e)| = |cos(dir, normal)|
  }
  if (cos_incidence) *cos_incidence = best < max_range ? best_cos : 0.0;
  return best;
}

double Clearance(const std::vector<Obstacle>& obstacles, const Eigen::Vector2d& p, double z_lo,
                 double z_hi) {
  double best = std::numeric_limits<double>::infinity();
  for (const Obstacle& ob : obstacles) {
    if (ob.z_max < z_lo || ob.z_min > z_hi) continue;
    const Eigen::Vector2d e = ob.b - ob.a;
    const double s = std::clamp((p - ob.a).dot(e) / std::max(1e-12, e.squaredNorm()), 0.0, 1.0);
    best = std::min(best, (ob.a + e * s - p).norm());
  }
  return best;
}

StatusOr<World> ParseWorld(const std::string& text, const std::string& origin,
                           const std::filesystem::path& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    std::string where = origin;
    if (e.mark.line >= 0) where += ":" + std::to_string(e.mark.line + 1);
    return InvalidArgument(where + ": not valid YAML: " + e.msg);
  }
  if (!root || !root.IsMap()) return InvalidArgument(origin + ": a world file must be a YAML map");
  try {
    Builder b(origin, base_dir);
    return b.Build(root);
  } catch (const YAML::Exception& e) {
    std::string where = origin;
    if (e.mark.line >= 0) where += ":" + std::to_string(e.mark.line + 1);
    return InvalidArgument(where + ": " + e.msg);
  }
}

StatusOr<World> LoadWorld(const std::filesystem::path& path) {
  VMAP_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  return ParseWorld(text, path.string(), path.parent_path());
}

}  // namespace vmap::sim
