// Closed-loop repeat runs in the simulator (`navd run --sim`): a taught route of a map is driven
// by the Navigator against the simulated camera and Pioneer of a world, frame after frame, until
// the route ends or the run fails; the run is scored against the teach run's ground truth.
// Also the bench table over worlds and families (`navd bench-sim`) and the open-loop replay of
// a recorded image folder (`navd replay`).
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/navigation/navigator.h"
#include "libmap/sim/world.h"

namespace vmap::navsim {

struct SimRunOptions {
  std::filesystem::path map_path;
  std::string route;
  std::filesystem::path world_file;
  NavRouteOptions route_options;       // route_options.family: --features (default: mapped family)
  NavigatorOptions navigator;          // --law goes to navigator.settings.law
  std::optional<double> start_at;      // m along the taught path (ground truth) to start from
  std::optional<Pose2> start_pose;     // world frame; exclusive with start_at; neither: the teach start
  // Off the taught path at the start (with start_at or the teach start, not with start_pose):
  // this far to the left of it (m, negative: right) and turned this much from its heading (rad).
  double start_lateral_m = 0.0;
  double start_heading_rad = 0.0;
  uint64_t seed = 0;                   // odometry, image noise, occluder placement
  double light_gain = 1.0;             // global image gain of the repeat run (1 = as taught)
  std::string light;                   // optional LightSpec text (libmap/sim/record.h), overrides gain
  bool occluders = false;              // people walking across the route during the run
  // The simulated odometry's error, as multiples of SimPioneerOptions' defaults (about 1-3 % of
  // the distance driven): odometry_error scales the encoders' scale and differential errors,
  // wheel_slip the per-step slip noise. 1 = the defaults, 0 = exact odometry.
  double odometry_error = 1.0;
  double wheel_slip = 1.0;
  double fps = 15.0;                   // camera rate; the controller runs at every frame
  double max_seconds = 0.0;            // 0: 3 x the taught path length / v_turn, at least 60 s
  // The run fails when the wheels stall this long without a break (the robot pushes against a
  // wall, a box or a person: the wheels spin and the odometry runs on while the robot stands);
  // 0 = never. On the real robot the safety supervisor holds it on a stall until the operator.
  double stall_seconds = 3.0;
  // The teach run's ground truth (frame,timestamp,x,y,theta CSV in the world frame). Empty: the
  // groundtruth.csv next to the teach sequence's source folder, else the teach odometry placed at
  // the world path's start pose.
  std::filesystem::path teach_truth;
  std::optional<std::filesystem::path> report_path;  // RUN.json
  Status Validate() const;
};

struct Stats {
  double median = 0.0, p95 = 0.0, max = 0.0;
};

struct SimRunFrame {
  double t = 0.0;
  Pose2 truth, odometry;
  NavStep step;
  KeyId prev_key{-1}, next_key{-1};
  double lateral_error = 0.0;  // m, LateralError of the true pose to the taught ground-truth path
  // m, the navigator's place along (I_P, I_N) (NavStep::place_m) less the true pose's, measured
  // along the taught ground truth from I_P's frame; nullopt where not localized
  std::optional<double> place_error;
  // a walker in the camera's view (ahead of the robot within 4 m, inside the field of view);
  // SimRunSummary::occluded_frames counts these
  bool occluded = false;
};

// A key image of the route at the true place of its source frame (world frame).
struct SimKeyPlace {
  int index = 0;  // position in the route (0 = its first key image)
  KeyId id{-1};
  Pose2 truth;
};

struct SimRunSummary {
  bool success = false;      // stopped by itself at the end, within 0.5 m of the last key image's true place, no failure
  bool reached_end = false;  // the navigator entered kEnd
  std::string failure;       // why not, when not success
  std::string world, route, features, law;
  double distance_m = 0.0;   // driven, ground truth
  double end_error_m = 0.0;  // distance of the final true pose to the last key image's true place
  Stats lateral_error_m;
  // |place_error| over the localized frames where the navigator holds its place as known
  // (NavStep::place_known), and how many they are: how well it knows where along the edge it is.
  Stats place_error_m;
  int64_t place_known_frames = 0;
  int key_switches = 0;
  int relocalizations = 0;
  int lost_events = 0;       // times the navigator went from localized to lost (not the start)
  std::optional<InitialLocalization> initial;  // the initial localization that started the run (or its last attempt)
  int64_t frames = 0;
  Stats processing_ms;       // Stats::max unused in the JSON
  double rate_hz = 0.0;      // frames processed per second of wall time
  double sim_seconds = 0.0;
  // Occluders: frames in which an added walker stood in the camera's field of view within 4 m,
  // and the smallest distance (m) between the robot's centre and a walker's (infinity: none).
  int64_t occluded_frames = 0;
  double closest_walker_m = std::numeric_limits<double>::infinity();
  // What the run is scored against (world frame), for plots: the teach run's ground truth, one
  // pose per teach frame in frame order, and the true places of the route's key images whose
  // source frame has one, in route order.
  std::vector<Pose2> taught_path;
  std::vector<SimKeyPlace> key_places;
  std::vector<SimRunFrame> log;
};

using SimRunProgressFn = std::function<void(const SimRunFrame& frame)>;

// Runs the loop. Errors (bad options, unreadable map, world or route) are returned; a run that
// fails to navigate is a summary with success = false. With report_path the RUN.json is written
// atomically (temporary name + rename) even when the navigation failed.
StatusOr<SimRunSummary> RunNavSim(const SimRunOptions& options, const SimRunProgressFn& progress = {},
                                  const std::atomic<bool>* cancel = nullptr);

// {"summary": {success, reached_end, failure, world, route, features, law, distance_m,
//   end_error_m, lateral_error_m: {median, p95, max}, place_error_m: {median, p95, max},
//   place_known_frames, key_switches, relocalizations, frames, processing_ms: {median, p95},
//   rate_hz, sim_seconds, occluded_frames, closest_walker_m (null without walkers),
//   initial_localization: {ok, best, prev, next, best_score, whole_route, by_points, candidates, scores, ms},
//   taught_path: [[x, y, theta], ...], key_places: [{index, id, truth: [x, y, theta]}, ...]},
//  "frames": [{t, truth: [x, y, theta], odometry: [x, y, theta], state, prev_key, next_key, v,
//   omega, omega_law, omega_feedforward, omega_lead, omega_lines, omega_points, switch_rule,
//   shared_n, shared_nn, lines, points, mi_n, mi_nn, edge_fraction, edge_fraction_measured,
//   edge_fraction_source, place_m, place_known, lateral_error_m, place_error_m, ms}, ...]}
// taught_path (SimRunSummary::taught_path, world frame) and key_places (index: position in the
// route, id: key image id, truth: its source frame's true pose) come with the frames only:
// with_frames = false is the summary alone, small enough to print.
nlohmann::json ToJson(const SimRunSummary& summary, bool with_frames = true);

// The people that `occluders` adds to a world: `count` walkers crossing the taught path (the
// polyline of `truth`, world frame) at places spread over the part the robot will drive, from
// 1.5 m beyond `start_m` (m along the path) to 0.3 m before its end, jittered from `seed`. Each
// walks back and forth across the path over up to 2 m on either side (less where a wall is
// closer) at 0.4-0.7 m/s, starting near the end of its walk (off the path) at a seed-drawn
// distance. During a run they let the robot pass: a walker not yet within 0.55 m of the path
// waits there while the robot is within 1.5 m of its crossing and has not passed it; one already
// crossing walks on (it is then seen crossing in front of the robot); one the robot comes within
// 0.9 m of steps back along its walk, away from the robot. Deterministic in (world,
// truth, start_m, seed, count); empty when the remaining path is too short.
std::vector<sim::Person> CrossingPeople(const sim::World& world, const std::vector<Pose2>& truth, double start_m,
                                        uint64_t seed, int count = 3);

// Distance (m) from p to the polyline through `path` (a single point when it has one pose);
// +infinity when `path` is empty.
double DistanceToPolyline(const std::vector<Pose2>& path, const Eigen::Vector2d& p);

// The lateral error of a run (m): the distance from p to the polyline through `path` extended at
// both ends by straight rays along its direction over its first and last 0.2 m, so that driving
// on past the end of the taught path (or starting before it) counts as longitudinal, not
// lateral, error. Without extension (a path shorter than 1 mm) the distance to the polyline.
double LateralError(const std::vector<Pose2>& path, const Eigen::Vector2d& p);

// Median, 95th percentile (linear interpolation between order statistics) and maximum; zeros
// when `values` is empty.
Stats ComputeStats(std::vector<double> values);

// A teach run recorded in the simulator and imported into one map per feature family, each with
// its key images selected: what a repeat run (RunNavSim) needs.
struct TeachMapsOptions {
  std::filesystem::path world_file;
  std::string path_name;          // empty: the world's first path
  std::filesystem::path out_dir;  // created; gets rec/ (the recording) and one map per family
  double fps = 15.0;              // teach camera rate
  double speed = 0.3;             // m/s
  double max_seconds = 0.0;       // shortens the teach run; 0 = the whole path
  // The maps hold the first this many frames of the recording (0 = all of it): a recording that
  // goes on past the route's last key image, for replays that must see the route end.
  int64_t map_frames = 0;
  uint64_t seed = 7;
  bool reference_frames = false;  // import the frames by reference (`mapctl import --reference`): small maps
  std::vector<KeyFamily> families = {KeyFamily::kMi, KeyFamily::kLines, KeyFamily::kLinesPoints};
  SelectionThresholds thresholds;  // of `mapctl select-keys`
  Status Validate() const;
};

struct TeachMap {
  KeyFamily family = KeyFamily::kLinesPoints;
  std::filesystem::path map;  // out_dir/<mi|lines|lines_points>.db: sequence and route "teach"
  int64_t key_images = 0;
};

struct TeachMaps {
  std::filesystem::path recording;  // out_dir/rec: frames/, odometry.csv, groundtruth.csv, camera.yaml
  int64_t frames = 0;
  double path_length_m = 0.0;       // driven in the teach run (ground truth)
  std::vector<TeachMap> maps;
  const TeachMap* Find(KeyFamily family) const;
};

// Records (an existing out_dir is replaced), imports and selects. `cancel` is polled between the
// steps and inside them.
StatusOr<TeachMaps> RecordTeachMaps(const TeachMapsOptions& options, const std::atomic<bool>* cancel = nullptr);

// The held-out evaluation (`navd bench-sim --draws N --set tune|held-out`): each run's
// conditions drawn at random from (set, world, draw index), the same draw for every family and
// law of a world so that they are compared on equal terms.
enum class SeedSet { kTune, kHeldOut };
const char* SeedSetName(SeedSet set);  // "tune", "held-out"

struct DrawnCondition {
  int index = 0;               // the draw's number within its set and world
  // The run's seed (image noise, odometry, walkers). Its lowest bit is the set's (0 tune, 1 held
  // out), so the two sets never share a seed.
  uint64_t seed = 0;
  double start_fraction = 0;   // of the taught length, in [0, 0.4): anywhere, mid-turn included
  double start_lateral_m = 0;  // off the path at the start, |.| <= 0.1 m
  double start_heading_rad = 0;  // |.| <= 5 degrees
  double fps = 15;             // 10, 15 or 30
  // LightSpec text: a gain in [0.6, 1.4]; in some draws a ramp to another gain in that range, a
  // flicker, or a lamp of the world that dies.
  std::string light;
  double light_gain = 1;       // the gain at the start
  double odometry_error = 1;   // SimRunOptions::odometry_error: 0.5, 1, 2 or 4
  double wheel_slip = 1;       // SimRunOptions::wheel_slip: 0.5, 1, 2 or 4
};

// The draw `index` of `set` in `world` (`bulbs`: the names of its lamps, for the dead one).
// Deterministic; walkers are always on in the held-out evaluation.
DrawnCondition DrawCondition(SeedSet set, const std::string& world, int index, const std::vector<std::string>& bulbs);

// `navd bench-sim`: repeat runs over worlds, feature families, laws, start places and light.
struct BenchSimCondition {
  double light_gain = 1.0;
  bool occluders = false;
};

struct BenchSimOptions {
  std::filesystem::path work_dir;    // teach recordings and maps go here (created)
  std::filesystem::path worlds_dir;  // holds <world>.yaml (data/worlds)
  std::vector<std::string> worlds = {"room", "corridor", "room_corridor"};  // the first path of each
  double teach_fps = 15.0;
  double teach_speed = 0.3;
  double teach_max_seconds = 0.0;    // 0: the whole path
  double fps = 15.0;                 // camera rate of the repeat runs
  // Start places: 0 = the teach start, else this fraction of the teach length along it.
  std::vector<double> start_fractions = {0.0, 0.3};
  std::vector<BenchSimCondition> conditions = {{0.7, true}, {1.3, true}};
  // Seeds of the repeat runs (odometry and image noise, the walkers): every row runs once per seed.
  // The teach runs keep their own fixed seed (TeachMapsOptions::seed), so all seeds repeat the
  // same maps.
  std::vector<uint64_t> seeds = {1};
  // Reuse a world's teach recording and maps from an earlier bench in work_dir when they were made
  // with the same world file and teach settings (the stamp work_dir/<world>/teach.json says so);
  // otherwise they are made again. Maps made by an older vmap whose key selection differs are
  // not detected: leave this off after such a change.
  bool reuse_teach = false;
  NavigatorOptions navigator;        // navigator.settings.law is overridden per row
  // The held-out evaluation: draws > 0 runs draws first_draw .. first_draw + draws - 1 of
  // seed_set per world and family/law (DrawCondition) instead of the grid of start_fractions x
  // conditions x seeds at fps.
  int draws = 0;
  int first_draw = 0;
  SeedSet seed_set = SeedSet::kHeldOut;
  int jobs = 1;                      // runs at once (threads); each run is independent
  // Plan only: the rows' conditions and commands (after the teach maps are there), no run.
  bool plan_only = false;
  Status Validate() const;
};

// The goal on a run's lateral error p95: 5 cm for the lines families, 10 cm for MI.
double LateralGoalM(KeyFamily family);

// One line of text per finished run (for a progress display).
using BenchSimProgressFn = std::function<void(const std::string& line)>;

// Runs every (world, family/law, start, condition, seed): lines, lines+points weighted,
// lines+points least-squares, mi. Returns {"rows": [{world, family, law, start, start_m, light,
// occluders, seed, success, reached_end, failure, lateral_p95_m, lateral_max_m, lateral_goal_m,
// within_goal, place_p95_m, end_error_m, key_switches, relocalizations, processing_ms_median,
// frames}, ...], "summary": [{world, family, law, runs, succeeded, within_goal, lateral_p95_max_m,
// lateral_p95_median_m}, ...], "teach": [{world, frames, length_m, key_images: {family: n},
// reused}], "text": "the tables as fixed-width text"}. `within_goal`: the run succeeded and its
// lateral p95 is within LateralGoalM. A run that fails to navigate is a row with success false;
// errors (a world that does not load, a teach run that cannot be recorded) are returned.
StatusOr<nlohmann::json> RunBenchSim(const BenchSimOptions& options, const BenchSimProgressFn& progress = {},
                                     const std::atomic<bool>* cancel = nullptr);

}  // namespace vmap::navsim
