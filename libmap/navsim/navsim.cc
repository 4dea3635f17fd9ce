#include "libmap/navsim/navsim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include "libmap/core/files.h"
#include "libmap/io/calibration.h"
#include "libmap/navigation/replay.h"
#include "libmap/robot/kinematics.h"
#include "libmap/sim/camera.h"
#include "libmap/sim/record.h"
#include "libmap/sim/renderer.h"
#include "libmap/sim/sim_robot.h"
#include "libmap/sim/texture.h"
#include "libmap/store/map_store.h"

namespace vmap::navsim {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;

// Walkers wait at this distance (m) from the taught path while the robot passes their crossing:
// people let a robot go by rather than walk into it. Without it a walker stalls the robot, which
// measures the collision model rather than navigation.
constexpr double kWaitOffPath = 0.55;
constexpr double kWaitWithin = 1.5;  // m between the robot and the crossing point
constexpr double kStepAwayWithin = 0.9;  // m between the robot's centre and a walker's
constexpr double kCrossingHalfLength = 2.0;
constexpr double kWallMargin = 0.35;  // m kept between a walker's turning point and a wall
constexpr double kClearAhead = 1.5;     // m: no crossing closer than this ahead of the start
constexpr double kSuccessRadius = 0.5;  // m, see SimRunSummary::success

double Uniform(uint64_t seed, uint64_t stream) {
  return double(sim::HashMix(sim::HashMix(seed) ^ (stream * 0x9E3779B97F4A7C15ull)) >> 11) *
         (1.0 / 9007199254740992.0);
}

Vector2d Xy(const Pose2& p) { return {p.x, p.y}; }

// Arc length of the polyline at each pose.
std::vector<double> Cumulative(const std::vector<Pose2>& path) {
  std::vector<double> s(path.size(), 0.0);
  for (size_t i = 1; i < path.size(); ++i) s[i] = s[i - 1] + (Xy(path[i]) - Xy(path[i - 1])).norm();
  return s;
}

// The pose `at` metres along the polyline: position interpolated, heading the teach run's.
Pose2 PoseAlong(const std::vector<Pose2>& path, const std::vector<double>& cum, double at) {
  if (at <= 0 || path.size() == 1) return path.front();
  const auto it = std::lower_bound(cum.begin(), cum.end(), at);
  if (it == cum.end()) return path.back();
  const size_t i = size_t(it - cum.begin());
  if (i == 0) return path.front();
  const double len = cum[i] - cum[i - 1];
  const double u = len > 1e-12 ? (at - cum[i - 1]) / len : 1.0;
  const Pose2& a = path[i - 1];
  const Pose2& b = path[i];
  return {a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), WrapAngle(a.theta + u * WrapAngle(b.theta - a.theta))};
}

// Unit tangent of the polyline at arc length `at`, from the chord over +-0.1 m.
Vector2d TangentAlong(const std::vector<Pose2>& path, const std::vector<double>& cum, double at) {
  const Vector2d d = Xy(PoseAlong(path, cum, at + 0.1)) - Xy(PoseAlong(path, cum, at - 0.1));
  if (d.norm() < 1e-9) {
    const double th = PoseAlong(path, cum, at).theta;
    return {std::cos(th), std::sin(th)};
  }
  return d.normalized();
}

struct Crossing {
  sim::Person person;
  Vector2d point;    // where it crosses the path
  Vector2d tangent;  // of the path there
  double speed = 0.0;
  enum class Mode { kWalk, kWait, kAway } mode = Mode::kWalk;
};

std::vector<Crossing> MakeCrossings(const sim::World& world, const std::vector<Pose2>& truth, double start_m,
                                    uint64_t seed, int count) {
  std::vector<Crossing> out;
  if (truth.size() < 2 || count <= 0) return out;
  const std::vector<double> cum = Cumulative(truth);
  const double first = start_m + kClearAhead, last = cum.back() - 0.3;
  if (last - first < 0.5) return out;
  int material = 0;
  for (size_t m = 0; m < world.material_names.size(); ++m) {
    if (world.material_names[m] == "person") material = int(m);
  }
  const double spacing = (last - first) / double(count);
  for (int i = 0; i < count; ++i) {
    const uint64_t base = 16 * uint64_t(i);
    const double at = first + spacing * (double(i) + 0.5 + 0.6 * (Uniform(seed, base + 1) - 0.5));
    const Vector2d c = Xy(PoseAlong(truth, cum, at));
    const Vector2d t = TangentAlong(truth, cum, at);
    const Vector2d n(-t.y(), t.x());
    // Up to kCrossingHalfLength either side, stopping short of walls.
    auto reach = [&](const Vector2d& dir) {
      const double hit = sim::CastRay(world.obstacles, c, dir, 1.0, kCrossingHalfLength + kWallMargin);
      return std::clamp(hit - kWallMargin, kWaitOffPath + 0.05, kCrossingHalfLength);
    };
    const bool from_left = Uniform(seed, base + 2) < 0.5;
    const Vector2d left = c + n * reach(n), right = c - n * reach(-n);
    Crossing x;
    x.point = c;
    x.tangent = t;
    x.person.from = from_left ? left : right;
    x.person.to = from_left ? right : left;
    x.speed = 0.4 + 0.3 * Uniform(seed, base + 3);
    x.person.speed = x.speed;
    // On its way to the path, short of it: the robot's first view is not blocked.
    const double off = (x.person.from - c).norm() - kWaitOffPath;
    x.person.phase = std::max(0.0, off) * Uniform(seed, base + 4);
    x.person.material = material;
    out.push_back(x);
  }
  return out;
}

// The arc length of p's nearest point on the path, over the part of it from `from` to `to` m
// (the whole path by default).
double ArcLengthOf(const std::vector<Pose2>& path, const std::vector<double>& cum, const Vector2d& p,
                   double from = -1e300, double to = 1e300) {
  double best = 1e300, at = 0.0;
  for (size_t i = 1; i < path.size(); ++i) {
    if (cum[i] < from || cum[i - 1] > to) continue;
    const Vector2d a = Xy(path[i - 1]), e = Xy(path[i]) - a;
    const double l2 = e.squaredNorm();
    const double u = l2 > 1e-18 ? std::clamp((p - a).dot(e) / l2, 0.0, 1.0) : 0.0;
    const double d = (a + u * e - p).norm();
    if (d < best) {
      best = d;
      at = cum[i - 1] + u * (cum[i] - cum[i - 1]);
    }
  }
  return at;
}

// Walk position along the back-and-forth cycle, in [0, 2 len).
double CyclePosition(const sim::Person& p, double t) {
  const double len = (p.to - p.from).norm();
  double s = std::fmod(p.phase + p.speed * t, 2 * len);
  if (s < 0) s += 2 * len;
  return s;
}

// Freezes a walker next to the path while the robot passes its crossing, and lets it go on
// afterwards from where it stood; a walker the robot comes close to anyway (a robot off its path)
// steps back along its walk, away from the robot. Called between frames, at simulated time t.
void UpdateWalker(Crossing* x, sim::Person* p, const Pose2& robot, double t) {
  const double len = (p->to - p->from).norm();
  const double s = CyclePosition(*p, t);
  const double along = s < len ? s : 2 * len - s;  // m from `from`
  const Vector2d u = (p->to - p->from) / len;
  const double heading = s < len ? 1.0 : -1.0;     // +1: towards `to`
  const Vector2d n(-x->tangent.y(), x->tangent.x());
  const Vector2d pos = p->from + u * along;
  const double lateral = (pos - x->point).dot(n);
  const Vector2d r = Xy(robot);
  using Mode = Crossing::Mode;
  Mode mode = Mode::kWalk;
  double direction = heading;
  if ((pos - r).norm() < kStepAwayWithin) {
    direction = (pos - r).dot(u) >= 0 ? 1.0 : -1.0;
    const bool at_end = direction > 0 ? along > len - 0.05 : along < 0.05;
    mode = at_end ? Mode::kWait : Mode::kAway;
  } else {
    const bool toward = lateral * heading * u.dot(n) < 0;
    const double ahead = (x->point - r).dot(x->tangent);
    if (toward && std::abs(lateral) > kWaitOffPath && (x->point - r).norm() < kWaitWithin && ahead > -0.4) {
      mode = Mode::kWait;
    }
  }
  if (mode == x->mode && !(mode == Mode::kAway && direction != heading)) return;
  // Continue from the current place: the cycle position of `along` walking in `direction`.
  const double s_now = direction > 0 ? along : 2 * len - along;
  if (mode == Mode::kWait) {
    p->speed = 0.0;
    p->phase = s_now;
  } else {
    p->speed = x->speed;
    p->phase = s_now - x->speed * t;
  }
  x->mode = mode;
}

struct TeachTruth {
  std::vector<Pose2> path;             // in frame order
  std::map<int64_t, Pose2> by_frame;   // frame index -> pose
  std::string origin;                  // where it came from, for the report
};

StatusOr<TeachTruth> TruthFromCsv(const fs::path& file, const std::vector<FrameRecord>& frames) {
  VMAP_ASSIGN_OR_RETURN(auto rows, LoadOdometryCsv(file));
  std::map<std::string, int64_t> by_name;
  for (const auto& f : frames) {
    if (!f.source_name.empty()) by_name[f.source_name] = f.index;
  }
  TeachTruth t;
  t.origin = file.string();
  for (const auto& row : rows) {
    int64_t index = -1;
    if (row.index) {
      index = *row.index;
    } else if (auto it = by_name.find(row.name); it != by_name.end()) {
      index = it->second;
    } else {
      return InvalidArgument(file.string() + ":" + std::to_string(row.line) + ": frame '" + row.name +
                             "' is not a frame of the teach sequence");
    }
    t.by_frame[index] = row.pose;
  }
  for (const auto& [index, pose] : t.by_frame) t.path.push_back(pose);
  if (t.path.empty()) return InvalidArgument(file.string() + ": no ground-truth rows");
  return t;
}

// The teach run's ground truth as SimRunOptions::teach_truth describes.
StatusOr<TeachTruth> LoadTeachTruth(const SimRunOptions& o, MapStore& store, const NavRoute& route,
                                    const sim::World& world) {
  std::vector<FrameRecord> frames;
  std::optional<SequenceInfo> sequence;
  if (!route.sequence.empty()) {
    VMAP_ASSIGN_OR_RETURN(sequence, store.FindSequence(route.sequence));
    if (sequence) {
      VMAP_ASSIGN_OR_RETURN(frames, store.ListFrames(sequence->id));
    }
  }
  if (!o.teach_truth.empty()) return TruthFromCsv(o.teach_truth, frames);
  if (sequence && !sequence->source.empty()) {
    // `mapctl import --images DIR/frames` of a `navd record --sim DIR` recording: DIR/groundtruth.csv.
    std::vector<fs::path> candidates;
    fs::path source(sequence->source);
    while (!source.empty() && !source.has_filename()) source = source.parent_path();  // trailing '/'
    candidates.push_back(source.parent_path() / "groundtruth.csv");
    if (source.is_relative()) candidates.push_back(o.map_path.parent_path() / source.parent_path() / "groundtruth.csv");
    std::error_code ec;
    for (const auto& c : candidates) {
      if (fs::is_regular_file(c, ec)) return TruthFromCsv(c, frames);
    }
  }
  // No ground truth: the teach odometry, placed at the start of the world's first path.
  const sim::TeachPath* path = world.FindPath("");
  if (!path || path->waypoints.size() < 2) {
    return FailedPrecondition(o.world_file.string() + ": no teach ground truth and no path to place the odometry on");
  }
  const Vector2d p0 = path->waypoints[0], p1 = path->waypoints[1];
  const Pose2 start{p0.x(), p0.y(), std::atan2(p1.y() - p0.y(), p1.x() - p0.x())};
  TeachTruth t;
  t.origin = "teach odometry at the start of path '" + path->name + "'";
  const double c = std::cos(start.theta), s = std::sin(start.theta);
  for (const auto& f : frames) {
    if (!f.odometry) continue;
    const Pose2& q = *f.odometry;
    const Pose2 w{start.x + c * q.x - s * q.y, start.y + s * q.x + c * q.y, WrapAngle(start.theta + q.theta)};
    t.by_frame[f.index] = w;
    t.path.push_back(w);
  }
  if (t.path.empty()) {
    return FailedPrecondition("route '" + route.name + "': the teach sequence has neither ground truth nor odometry");
  }
  return t;
}

nlohmann::json PoseJson(const Pose2& p) { return nlohmann::json::array({p.x, p.y, p.theta}); }

// The navigator's place along (I_P, I_N) (NavStep::place_m, metres of teach odometry from I_P)
// less the true one: the arc length along the taught truth from I_P's source frame to the true
// pose's nearest point, looked for from 1 m before I_P to 1 m past I_N (a loop's other pass is
// not taken). nullopt where not localized or a key image's frame has no truth.
std::optional<double> PlaceError(const TeachTruth& truth, const std::vector<double>& cum,
                                 const std::vector<std::optional<double>>& key_at, const NavRoute& route,
                                 const NavStep& step, const Vector2d& p) {
  if (step.state != NavState::kLocalized || step.prev < 0 || step.next < 0 || size_t(step.next) >= route.keys.size()) {
    return std::nullopt;
  }
  const auto& a = key_at[size_t(step.prev)];
  const auto& b = key_at[size_t(step.next)];
  if (!a || !b) return std::nullopt;
  constexpr double kWindowM = 1.0;
  const double at = ArcLengthOf(truth.path, cum, p, *a - kWindowM, *b + kWindowM);
  return step.place_m - (at - *a);
}

nlohmann::json StatsJson(const Stats& s, bool with_max) {
  nlohmann::json j = {{"median", s.median}, {"p95", s.p95}};
  if (with_max) j["max"] = s.max;
  return j;
}

// The initial localization that started the run (or its last attempt): positions along the
// route (0 = its first key image).
nlohmann::json InitialJson(const std::optional<InitialLocalization>& l) {
  if (!l) return nullptr;
  nlohmann::json scores = nlohmann::json::array();
  for (const auto& [k, v] : l->scores) scores.push_back({{"position", k}, {"score", v}});
  return {{"ok", l->ok}, {"best", l->best}, {"prev", l->prev}, {"next", l->next}, {"best_score", l->best_score},
          {"whole_route", l->whole_route}, {"by_points", l->by_points}, {"candidates", l->candidates}, {"scores", std::move(scores)}, {"ms", l->ms}};
}

}  // namespace

Status SimRunOptions::Validate() const {
  if (map_path.empty()) return InvalidArgument("--db: a map is required");
  if (route.empty()) return InvalidArgument("--route: a route name is required");
  if (world_file.empty()) return InvalidArgument("--sim: a world file is required");
  if (start_at && start_pose) return InvalidArgument("--start-at and --start-pose are exclusive");
  if (start_at && !(*start_at >= 0 && std::isfinite(*start_at))) return InvalidArgument("--start-at must be >= 0 m");
  if (start_pose && !(std::isfinite(start_pose->x) && std::isfinite(start_pose->y) && std::isfinite(start_pose->theta)))
    return InvalidArgument("--start-pose must be finite");
  if (!(std::abs(start_lateral_m) <= 1.0 && std::abs(start_heading_rad) <= 0.8))
    return InvalidArgument("--start-offset: at most 1 m and 45 degrees off the path");
  if (start_pose && (start_lateral_m != 0 || start_heading_rad != 0))
    return InvalidArgument("--start-offset and --start-pose are exclusive");
  if (!(light_gain > 0 && light_gain < 10)) return InvalidArgument("--light: the gain must be in (0, 10)");
  if (!(fps > 0 && fps <= 100)) return InvalidArgument("fps must be in (0, 100]");
  if (!(max_seconds >= 0)) return InvalidArgument("max seconds must be >= 0");
  if (!(odometry_error >= 0 && odometry_error <= 100)) return InvalidArgument("odometry error must be in [0, 100]");
  if (!(wheel_slip >= 0 && wheel_slip <= 100)) return InvalidArgument("wheel slip must be in [0, 100]");
  if (!(stall_seconds >= 0 && std::isfinite(stall_seconds))) return InvalidArgument("stall seconds must be >= 0");
  VMAP_RETURN_IF_ERROR(route_options.Validate());
  return navigator.Validate();
}

double DistanceToPolyline(const std::vector<Pose2>& path, const Vector2d& p) {
  if (path.empty()) return std::numeric_limits<double>::infinity();
  double best = (Xy(path[0]) - p).norm();
  for (size_t i = 1; i < path.size(); ++i) {
    const Vector2d a = Xy(path[i - 1]), e = Xy(path[i]) - a;
    const double l2 = e.squaredNorm();
    const double u = l2 > 1e-18 ? std::clamp((p - a).dot(e) / l2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + u * e - p).norm());
  }
  return best;
}

double LateralError(const std::vector<Pose2>& path, const Vector2d& p) {
  double best = DistanceToPolyline(path, p);
  if (path.size() < 2) return best;
  const std::vector<double> cum = Cumulative(path);
  const double length = cum.back();
  if (length < 1e-3) return best;
  const double span = std::min(0.2, length);
  // A ray from `from` along `dir` (unit): perpendicular distance where p projects onto it.
  auto ray = [&](const Vector2d& from, const Vector2d& dir) {
    const double u = (p - from).dot(dir);
    if (u > 0) best = std::min(best, (from + u * dir - p).norm());
  };
  const Vector2d end = Xy(path.back()), before_end = Xy(PoseAlong(path, cum, length - span));
  const Vector2d start = Xy(path.front()), after_start = Xy(PoseAlong(path, cum, span));
  if ((end - before_end).norm() > 1e-6) ray(end, (end - before_end).normalized());
  if ((after_start - start).norm() > 1e-6) ray(start, (start - after_start).normalized());
  return best;
}

Stats ComputeStats(std::vector<double> values) {
  Stats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  auto quantile = [&](double q) {
    const double pos = q * double(values.size() - 1);
    const size_t lo = size_t(std::floor(pos)), hi = std::min(values.size() - 1, lo + 1);
    return values[lo] + (pos - double(lo)) * (values[hi] - values[lo]);
  };
  s.median = quantile(0.5);
  s.p95 = quantile(0.95);
  s.max = values.back();
  return s;
}

std::vector<sim::Person> CrossingPeople(const sim::World& world, const std::vector<Pose2>& truth, double start_m,
                                        uint64_t seed, int count) {
  std::vector<sim::Person> people;
  for (const auto& x : MakeCrossings(world, truth, start_m, seed, count)) people.push_back(x.person);
  return people;
}

StatusOr<SimRunSummary> RunNavSim(const SimRunOptions& o, const SimRunProgressFn& progress,
                                  const std::atomic<bool>* cancel) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  OpenOptions open;
  open.read_only = true;
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path, open));
  const NavRouteOptions ro = RouteOptionsFor(o.route_options, o.navigator);
  VMAP_ASSIGN_OR_RETURN(std::shared_ptr<const NavRoute> route, LoadNavRoute(*store, o.route, ro));
  VMAP_ASSIGN_OR_RETURN(sim::World world, sim::LoadWorld(o.world_file));
  sim::LightSpec light;
  light.gain = o.light_gain;
  if (!o.light.empty()) {
    VMAP_ASSIGN_OR_RETURN(light, sim::ParseLightSpec(o.light));
  }
  for (const auto& [name, when] : light.dead) {
    const int b = world.FindBulb(name);
    if (b < 0) return NotFound("--light: " + o.world_file.string() + " has no light named '" + name + "'");
    world.bulbs[size_t(b)].dead_from = when;
  }
  VMAP_ASSIGN_OR_RETURN(TeachTruth truth, LoadTeachTruth(o, *store, *route, world));
  store.reset();
  const std::vector<double> cum = Cumulative(truth.path);
  const double taught_length = cum.back();

  Pose2 start = truth.path.front();
  if (o.start_pose) {
    start = *o.start_pose;
  } else if (o.start_at) {
    if (*o.start_at > taught_length) {
      return InvalidArgument("--start-at " + std::to_string(*o.start_at) + " m: the taught path is only " +
                             std::to_string(taught_length) + " m long");
    }
    start = PoseAlong(truth.path, cum, *o.start_at);
  }
  if (!o.start_pose) {
    start.x -= std::sin(start.theta) * o.start_lateral_m;
    start.y += std::cos(start.theta) * o.start_lateral_m;
    start.theta = WrapAngle(start.theta + o.start_heading_rad);
  }
  Pose2 goal = truth.path.back();
  if (auto it = truth.by_frame.find(route->keys.back().frame_index); it != truth.by_frame.end()) goal = it->second;

  std::vector<Crossing> crossings;
  size_t first_walker = world.people.size();
  if (o.occluders) {
    const double start_m = o.start_at ? *o.start_at : o.start_pose ? ArcLengthOf(truth.path, cum, Xy(start)) : 0.0;
    crossings = MakeCrossings(world, truth.path, start_m, o.seed, 3);
    for (const auto& x : crossings) world.people.push_back(x.person);
  }

  sim::SimPioneerOptions robot_options;
  robot_options.seed = o.seed;
  robot_options.scale_error *= o.odometry_error;
  robot_options.differential_error *= o.odometry_error;
  robot_options.slip_noise *= o.wheel_slip;
  const double frame_period = 1.0 / o.fps;
  robot_options.step = frame_period / std::ceil(frame_period / 0.01 - 1e-9);
  sim::SimPioneer robot(world, start, robot_options);
  sim::SimCamera camera = sim::DefaultSimCamera();
  camera.intrinsics = route->camera;
  sim::Renderer renderer(world, camera);
  VMAP_ASSIGN_OR_RETURN(auto navigator, Navigator::Create(route, o.navigator));

  SimRunSummary summary;
  summary.world = world.name;
  summary.route = route->name;
  summary.features = KeyFamilyName(route->family);
  summary.law = CombineLawName(o.navigator.settings.law);
  summary.taught_path = truth.path;
  for (size_t i = 0; i < route->keys.size(); ++i) {
    const auto it = truth.by_frame.find(route->keys[i].frame_index);
    if (it != truth.by_frame.end()) summary.key_places.push_back({int(i), route->keys[i].id, it->second});
  }
  const double max_seconds =
      o.max_seconds > 0 ? o.max_seconds
                        : std::max(60.0, 3.0 * taught_length / o.navigator.settings.turn_speed);
  const uint64_t noise_seed = sim::HashMix(o.seed ^ 0x4E415653494Dull);  // not the teach run's noise
  const double half_fov = std::atan2(0.5 * route->camera.width, route->camera.fx);
  std::vector<double> lateral, ms, place;
  // The arc length along the taught truth of each key image's source frame (PlaceError; the
  // path holds by_frame's poses in its order).
  std::vector<std::optional<double>> key_at;
  {
    std::map<int64_t, double> frame_at;
    size_t i = 0;
    for (const auto& kv : truth.by_frame) frame_at[kv.first] = cum[i++];
    for (const auto& k : route->keys) {
      const auto it = frame_at.find(k.frame_index);
      key_at.push_back(it == frame_at.end() ? std::nullopt : std::optional<double>(it->second));
    }
  }
  double step_seconds = 0.0;
  bool cancelled = false;
  Pose2 previous = start;
  NavState state = NavState::kLocalized;
  bool localized_once = false;
  std::string final_reason;
  std::optional<double> stalled_since;
  std::string stalled;  // the failure when the wheels stalled too long
  for (int64_t k = 0;; ++k) {
    if (cancel && cancel->load()) {
      cancelled = true;
      break;
    }
    const double t = robot.time();
    if (t > max_seconds + 1e-9) break;
    if (!robot.stalled()) {
      stalled_since.reset();
    } else if (!stalled_since) {
      stalled_since = t;
    } else if (o.stall_seconds > 0 && t - *stalled_since >= o.stall_seconds - 1e-9) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "the wheels stalled for %.1f s at (%.2f, %.2f): the robot is against an obstacle",
                    t - *stalled_since, robot.ground_truth().x, robot.ground_truth().y);
      stalled = buf;
      break;
    }
    sim::FrameEffects fx;
    fx.gain = sim::LightGainAt(light, t);
    fx.offset = light.offset;
    if (light.flicker > 0) {
      const double u = Uniform(noise_seed, uint64_t(k) + 1000003);
      fx.gain *= 1.0 + light.flicker * (2.0 * u - 1.0) * 1.7320508;  // uniform with sd = flicker
    }
    fx.noise_sigma = 2.0;
    fx.omega = robot.omega();
    fx.exposure = 0.01;
    fx.seed = noise_seed;
    fx.frame = k;
    const cv::Mat image = renderer.Render(robot.ground_truth(), t, fx);
    const auto wall0 = std::chrono::steady_clock::now();
    VMAP_ASSIGN_OR_RETURN(NavStep step, navigator->Step(image, t, robot.odometry()));
    step_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

    SimRunFrame f;
    f.t = t;
    f.truth = robot.ground_truth();
    f.odometry = robot.odometry();
    f.step = step;
    if (step.prev >= 0 && size_t(step.prev) < route->keys.size()) f.prev_key = route->keys[size_t(step.prev)].id;
    if (step.next >= 0 && size_t(step.next) < route->keys.size()) f.next_key = route->keys[size_t(step.next)].id;
    f.lateral_error = LateralError(truth.path, Xy(f.truth));
    f.place_error = PlaceError(truth, cum, key_at, *route, step, Xy(f.truth));
    if (f.place_error && step.place_known) place.push_back(std::abs(*f.place_error));
    summary.distance_m += (Xy(f.truth) - Xy(previous)).norm();
    previous = f.truth;
    lateral.push_back(f.lateral_error);
    ms.push_back(step.ms);
    ++summary.frames;
    // A lost event: lost after having been localized (the frames before the first localization
    // are the start, not a loss).
    if (step.state == NavState::kLost && state == NavState::kLocalized && localized_once) ++summary.lost_events;
    localized_once = localized_once || step.state == NavState::kLocalized;
    state = step.state;
    bool occluded = false;
    for (size_t i = 0; i < crossings.size(); ++i) {
      const Vector2d d = world.people[first_walker + i].PositionAt(t) - Xy(f.truth);
      summary.closest_walker_m = std::min(summary.closest_walker_m, d.norm());
      const double c = std::cos(f.truth.theta), sn = std::sin(f.truth.theta);
      const double ahead = c * d.x() + sn * d.y(), left = -sn * d.x() + c * d.y();
      occluded = occluded || (ahead > 0.3 && d.norm() < 4.0 && std::abs(std::atan2(left, ahead)) < half_fov);
    }
    summary.occluded_frames += occluded;
    f.occluded = occluded;
    if (progress) progress(f);
    summary.log.push_back(std::move(f));
    if (state == NavState::kEnd || state == NavState::kFailed) {
      final_reason = step.reason;
      break;
    }
    VMAP_RETURN_IF_ERROR(robot.SetVelocity(step.v, step.omega));
    for (size_t i = 0; i < crossings.size(); ++i) {
      UpdateWalker(&crossings[i], &world.people[first_walker + i], robot.ground_truth(), t);
    }
    robot.Advance(frame_period);
  }
  VMAP_RETURN_IF_ERROR(robot.Stop());
  // The robot decelerates (ramps) when it is told to stop; the final pose is where it stands.
  const Pose2& final_pose = summary.log.empty() ? start : summary.log.back().truth;

  summary.reached_end = state == NavState::kEnd;
  summary.end_error_m = (Xy(final_pose) - Xy(goal)).norm();
  summary.lateral_error_m = ComputeStats(lateral);
  summary.place_error_m = ComputeStats(place);
  summary.place_known_frames = int64_t(place.size());
  summary.processing_ms = ComputeStats(ms);
  summary.key_switches = navigator->key_switches();
  summary.relocalizations = navigator->relocalizations();
  summary.initial = navigator->first_localization();
  summary.sim_seconds = robot.time();
  summary.rate_hz = step_seconds > 0 ? double(summary.frames) / step_seconds : 0.0;
  if (cancelled) {
    summary.failure = "cancelled";
  } else if (!stalled.empty()) {
    summary.failure = stalled;
  } else if (state == NavState::kFailed) {
    summary.failure = "navigation failed" + (final_reason.empty() ? "" : ": " + final_reason);
  } else if (!summary.reached_end) {
    summary.failure = "did not reach the end within " + std::to_string(int(std::lround(max_seconds))) + " s";
  } else if (summary.end_error_m > kSuccessRadius) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "stopped %.2f m from the last key image's place (more than %.1f m)",
                  summary.end_error_m, kSuccessRadius);
    summary.failure = buf;
  }
  summary.success = summary.failure.empty();
  if (o.report_path) {
    VMAP_RETURN_IF_ERROR(WriteFileAtomic(*o.report_path, ToJson(summary).dump(1) + "\n"));
  }
  if (cancelled) return Cancelled("run interrupted after " + std::to_string(summary.frames) + " frames");
  return summary;
}

nlohmann::json ToJson(const SimRunSummary& s, bool with_frames) {
  nlohmann::json j;
  j["summary"] = {{"success", s.success},
                  {"reached_end", s.reached_end},
                  {"failure", s.failure},
                  {"world", s.world},
                  {"route", s.route},
                  {"features", s.features},
                  {"law", s.law},
                  {"distance_m", s.distance_m},
                  {"end_error_m", s.end_error_m},
                  {"lateral_error_m", StatsJson(s.lateral_error_m, true)},
                  {"place_error_m", StatsJson(s.place_error_m, true)},
                  {"place_known_frames", s.place_known_frames},
                  {"key_switches", s.key_switches},
                  {"relocalizations", s.relocalizations},
                  {"lost_events", s.lost_events},
                  {"initial_localization", InitialJson(s.initial)},
                  {"frames", s.frames},
                  {"processing_ms", StatsJson(s.processing_ms, false)},
                  {"rate_hz", s.rate_hz},
                  {"sim_seconds", s.sim_seconds},
                  {"occluded_frames", s.occluded_frames},
                  {"closest_walker_m", std::isfinite(s.closest_walker_m) ? nlohmann::json(s.closest_walker_m)
                                                                          : nlohmann::json(nullptr)}};
  if (with_frames) {
    nlohmann::json taught = nlohmann::json::array();
    for (const Pose2& p : s.taught_path) taught.push_back(PoseJson(p));
    j["summary"]["taught_path"] = std::move(taught);
    nlohmann::json keys = nlohmann::json::array();
    for (const SimKeyPlace& k : s.key_places) {
      keys.push_back({{"index", k.index}, {"id", k.id.value}, {"truth", PoseJson(k.truth)}});
    }
    j["summary"]["key_places"] = std::move(keys);
    nlohmann::json frames = nlohmann::json::array();
    for (const auto& f : s.log) {
      nlohmann::json fj = NavStepJson(f.step);
      fj["t"] = f.t;
      fj["truth"] = PoseJson(f.truth);
      fj["odometry"] = PoseJson(f.odometry);
      fj["prev_key"] = f.prev_key.value;
      fj["next_key"] = f.next_key.value;
      fj["lateral_error_m"] = f.lateral_error;
      fj["place_error_m"] = OptionalJson(f.place_error);
      fj["occluded"] = f.occluded;
      frames.push_back(std::move(fj));
    }
    j["frames"] = std::move(frames);
  }
  return j;
}

}  // namespace vmap::navsim
