#include "libmap/daemon/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "libmap/core/files.h"

namespace vmap {
namespace {

std::string Normalize(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

StatusOr<double> ParseNumber(const std::string& text) {
  double v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v)) {
    return InvalidArgument("expected a number, got '" + text + "'");
  }
  return v;
}

StatusOr<bool> ParseBool(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "true" || t == "yes" || t == "on" || t == "1") return true;
  if (t == "false" || t == "no" || t == "off" || t == "0") return false;
  return InvalidArgument("expected true or false, got '" + text + "'");
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

ConfigKey Text(std::string name, std::string help, std::string NavdConfig::*field) {
  return {std::move(name), std::move(help), false,
          [field](NavdConfig& c, const std::string& v) {
            c.*field = v;
            return Status::Ok();
          },
          [field](const NavdConfig& c) { return c.*field; }};
}

// A number stored in the config after `scale` (e.g. milliseconds in the file, seconds inside).
template <typename Getter>
ConfigKey Number(std::string name, std::string help, Getter field, double scale = 1.0) {
  return {std::move(name), std::move(help), false,
          [field, scale](NavdConfig& c, const std::string& v) -> Status {
            VMAP_ASSIGN_OR_RETURN(double x, ParseNumber(v));
            field(c) = x * scale;
            return Status::Ok();
          },
          [field, scale](const NavdConfig& c) {
            return Num(field(const_cast<NavdConfig&>(c)) / scale);
          }};
}

template <typename Getter>
ConfigKey Bool(std::string name, std::string help, Getter field, bool is_flag = false) {
  return {std::move(name), std::move(help), is_flag,
          [field](NavdConfig& c, const std::string& v) -> Status {
            VMAP_ASSIGN_OR_RETURN(bool b, ParseBool(v));
            field(c) = b;
            return Status::Ok();
          },
          [field](const NavdConfig& c) {
            return field(const_cast<NavdConfig&>(c)) ? "true" : "false";
          }};
}

// A count (a whole number >= 0).
template <typename Getter>
ConfigKey Count(std::string name, std::string help, Getter field) {
  return {std::move(name), std::move(help), false,
          [field](NavdConfig& c, const std::string& v) -> Status {
            VMAP_ASSIGN_OR_RETURN(double x, ParseNumber(v));
            if (!(x >= 0 && x == std::floor(x) && x < 1e6)) return InvalidArgument("expected a whole number >= 0, got '" + v + "'");
            field(c) = int(x);
            return Status::Ok();
          },
          [field](const NavdConfig& c) { return std::to_string(field(const_cast<NavdConfig&>(c))); }};
}

// A law's form, robust or centroid (FeatureLawForm).
template <typename Getter>
ConfigKey LawForm(std::string name, std::string help, Getter field) {
  return {std::move(name), std::move(help), false,
          [field](NavdConfig& c, const std::string& v) -> Status {
            auto form = ParseFeatureLawForm(v);
            if (!form.ok()) return InvalidArgument("expected robust or centroid, got '" + v + "'");
            field(c) = *form;
            return Status::Ok();
          },
          [field](const NavdConfig& c) { return std::string(FeatureLawFormName(field(const_cast<NavdConfig&>(c)))); }};
}

std::vector<ConfigKey> MakeKeys() {
  std::vector<ConfigKey> k;
  k.push_back(Text("robot",
                   "Robot URL: arcos:/dev/ttyS0[@9600], arcos-tcp:HOST:PORT, sim or none (dry run)",
                   &NavdConfig::robot));
  k.push_back(
      Text("camera",
           "Camera URL: v4l2:/dev/video0[@640x480], cv:SOURCE, video:FILE, dir:FOLDER[@FPS], sim",
           &NavdConfig::camera));
  k.push_back(Number("camera-fps",
                     "Replay rate of dir:/video: cameras, frames/s (0 = the source's own)",
                     [](NavdConfig& c) -> double& { return c.camera_fps; }));
  k.push_back(Text("calibration",
                   "Camera calibration YAML (OpenCV or ROS); must match the map's camera",
                   &NavdConfig::calibration));
  k.push_back(Text("db", "Map database", &NavdConfig::db));
  k.push_back(Text("route",
                   "Route to repeat (navd run; empty = wait for the operator's `run ROUTE`)",
                   &NavdConfig::route));
  k.push_back({"features",
               "navd run: feature family mi, lines or lines+points (empty = the route's own)",
               false,
               [](NavdConfig& c, const std::string& v) -> Status {
                 if (v.empty()) {
                   c.features.reset();
                   return Status::Ok();
                 }
                 auto f = ParseKeyFamily(v);
                 if (!f.ok())
                   return InvalidArgument("expected mi, lines or lines+points, got '" + v + "'");
                 c.features = *f;
                 return Status::Ok();
               },
               [](const NavdConfig& c) {
                 return c.features ? std::string(KeyFamilyName(*c.features)) : std::string();
               }});
  k.push_back({"law", "navd run, lines+points: control law weighted (7.7) or least-squares (7.10)",
               false,
               [](NavdConfig& c, const std::string& v) -> Status {
                 auto law = ParseCombineLaw(v);
                 if (!law.ok())
                   return InvalidArgument("expected weighted or least-squares, got '" + v + "'");
                 c.navigator.law = *law;
                 return Status::Ok();
               },
               [](const NavdConfig& c) { return std::string(CombineLawName(c.navigator.law)); }});
  k.push_back({"least-squares-weights",
               "navd run, lines+points least squares: how (7.10) weighs the two families, precision (each by its "
               "features' count, Jacobian and residual scale; default) or jacobian (by the squared Jacobians, the "
               "thesis's)",
               false,
               [](NavdConfig& c, const std::string& v) -> Status {
                 auto weights = ParseLeastSquaresWeights(v);
                 if (!weights.ok()) return InvalidArgument("expected precision or jacobian, got '" + v + "'");
                 c.navigator.weights.least_squares = *weights;
                 return Status::Ok();
               },
               [](const NavdConfig& c) {
                 return std::string(LeastSquaresWeightsName(c.navigator.weights.least_squares));
               }});
  k.push_back(LawForm("lines-law",
                       "navd run: lines law (6.13) robust (per line, outliers rejected; default) or centroid (the "
                       "thesis's)",
                       [](NavdConfig& c) -> FeatureLawForm& { return c.navigator.weights.lines_form; }));
  k.push_back(LawForm("points-law",
                       "navd run, lines+points: points law (7.6) centroid (the thesis's; default) or robust (per "
                       "corner, outliers rejected, as the lines' robust form)",
                       [](NavdConfig& c) -> FeatureLawForm& { return c.navigator.weights.points_form; }));
  k.push_back(Bool("robust-mi",
                   "navd run, MI: the law leaves out the image tiles occlusion-robust MI rejects (off by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.robust_mi; }));
  k.push_back(Bool("robust-mi-initial",
                   "navd run, MI: initial localization scores key images by occlusion-robust MI (tiles; on by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.robust_mi_initial; }));
  k.push_back(Bool("mi-initial-points",
                   "navd run, MI: initial localization scores key images by their verified ORB points, by MI where "
                   "those share too few (on by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.mi_initial_points; }));
  k.push_back(Number("expansion-gain",
                     "navd run: pull of the place along the edge measured by the view's expansion (lines families: "
                     "vertical lines; MI: the zoom) (0 = off: the thesis's switching rules and the odometry rule alone)",
                     [](NavdConfig& c) -> double& { return c.navigator.localization.expansion_gain; }));
  k.push_back(Number("mi-expansion-gain",
                     "navd run, MI: pull of the place along the edge towards the zoom's measure, per frame, where "
                     "expansion-gain is on (0.3; the other families take expansion-gain's)",
                     [](NavdConfig& c) -> double& { return c.navigator.localization.mi_expansion_gain; }));
  k.push_back(Bool("mi-place-both-keys",
                   "navd run, MI: the zoom's place along the edge from the view's zoom towards both I_P and I_N, "
                   "not towards I_N against the edge's zoom (on by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.mi_place_both_keys; }));
  k.push_back(Bool("corner-place",
                   "navd run, lines+points: where the lines do not measure the place along the edge, the corners' "
                   "expansion does (on by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.corner_place; }));
  k.push_back(Number("corner-pair-epipolar-px",
                     "navd run, lines+points: a pair of corners of I_P and I_N met in the view counts for the "
                     "corners' place only within this many pixels of the two key images' epipolar geometry (4; "
                     "0 = off)",
                     [](NavdConfig& c) -> double& { return c.navigator.localization.corner_pair_epipolar_px; }));
  k.push_back(Bool("predict-key-rotation",
                   "navd run, lines+points: a key image's corners are first looked for in the view where the taught "
                   "rotation between them puts them (off by default: the law, look-ahead and veto are measured "
                   "without it)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.predict_key_rotation; }));
  k.push_back(Count("corner-place-min-corners",
                    "navd run, lines+points: the corners' place needs corner pairs of at least this many scene "
                    "points (0 = off, the default)",
                    [](NavdConfig& c) -> int& { return c.navigator.localization.corner_place_min_corners; }));
  k.push_back(Count("place-recover-votes",
                    "navd run, lines+points: where the place along the edge is known, this many corner measures in a "
                    "row that its gate leaves out and that agree with each other re-set it (6; 0 = never)",
                    [](NavdConfig& c) -> int& { return c.navigator.localization.place_recover_votes; }));
  k.push_back(Bool("view-key-rotation",
                   "navd run, lines+points: a key image's corners are first looked for in the view where the "
                   "rotation the two images' shift shows puts them (phase correlation; off by default; before "
                   "predict-key-rotation)",
                   [](NavdConfig& c) -> bool& { return c.navigator.localization.view_key_rotation; }));
  k.push_back(Number("turned-first-track",
                     "navd run, lines+points least squares (the weighted law has weighted-turned-first-track): "
                     "where the two images' shift shows the view turned from a key image by more than this, rad, its "
                     "corners are first tracked from no motion and from where that rotation puts them, each keeping "
                     "the better match (0 = off, the default)",
                     [](NavdConfig& c) -> double& { return c.navigator.localization.turned_first_track_rad; }));
  k.push_back(Number("weighted-turned-first-track",
                     "navd run, lines+points weighted: as turned-first-track, for the weighted law (0.08 rad; 0 = off)",
                     [](NavdConfig& c) -> double& { return c.navigator.weighted_turned_first_track_rad; }));
  k.push_back(Number("nn-line-cap",
                     "navd run, lines and lines+points least squares (the weighted law has weighted-nn-line-cap): "
                     "in the lines' robust law an I_NN line weighs at most this many times an I_N line (0 = no "
                     "bound, the default)",
                     [](NavdConfig& c) -> double& { return c.navigator.weights.nn_line_cap; }));
  k.push_back(Number("weighted-nn-line-cap",
                     "navd run, lines+points weighted: as nn-line-cap, for the weighted law's lines term (2; 0 = no "
                     "bound)",
                     [](NavdConfig& c) -> double& { return c.navigator.weighted_nn_line_cap; }));
  k.push_back(Bool("least-squares-lead-lines-only",
                   "navd run, lines+points least squares: the look-ahead is taken out only where the lines measured "
                   "the place along the edge, not where the corners did (off by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.least_squares_lead_on_lines_place; }));
  k.push_back(Bool("feedforward-past-filter",
                   "navd run: the taught path's curvature fed forward is added after the omega low-pass filter, not "
                   "before it (off by default)",
                   [](NavdConfig& c) -> bool& { return c.navigator.velocity.feedforward_past_filter; }));
  k.push_back(Bool("carry-early-switch",
                   "navd run, lines and lines+points least squares: where the place along the edge is known, an image "
                   "switch before I_N's place keeps the robot that far behind the new I_P, as MI's do (on by default; "
                   "the weighted law drops it)",
                   [](NavdConfig& c) -> bool& { return c.navigator.carry_early_switch; }));
  k.push_back(Number("weighted-expansion-veto",
                     "navd run, lines+points weighted: where the place along the edge is known, an image switch "
                     "waits while the place is more than 1 - this of the edge (and 3 cm) short of I_N (0.85; the "
                     "other laws and families 0.75; 0 = no veto)",
                     [](NavdConfig& c) -> double& { return c.navigator.weighted_expansion_veto; }));
  k.push_back(Number("lead-compensation",
                     "navd run, lines+points: fraction of the law's look-ahead taken out where the place along the "
                     "edge is known (0 = off)",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_lines_points.fraction; }));
  k.push_back(Number("lead-aim",
                     "navd run, lines+points: where the look-ahead is taken out, the law aims this far ahead of the "
                     "robot's place on the taught path, m",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_lines_points.aim_m; }));
  k.push_back(Number("lead-compensation-lines", "navd run, lines: as lead-compensation",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_lines.fraction; }));
  k.push_back(Number("lead-aim-lines", "navd run, lines: as lead-aim, m",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_lines.aim_m; }));
  k.push_back(Number("lead-compensation-mi",
                     "navd run, MI: as lead-compensation, where the view registers with I_N (normalized MI 0.5 or more)",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_mi.fraction; }));
  k.push_back(Number("lead-aim-mi", "navd run, MI: as lead-aim, m",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_mi.aim_m; }));
  k.push_back(Number("lead-compensation-mi-halfway",
                     "navd run, MI: fraction of the law's look-ahead taken out in turns where the place along the edge "
                     "is not known, at half the edge plus the odometry since the switch, where the view registers with "
                     "I_N (normalized MI 0.5 or more) (0 = off)",
                     [](NavdConfig& c) -> double& { return c.navigator.lead_mi_halfway; }));
  k.push_back(Number("cruise-speed", "navd run: forward speed, m/s",
                     [](NavdConfig& c) -> double& { return c.navigator.velocity.v_cruise; }));
  k.push_back(Number("turn-speed", "navd run: forward speed while turning, m/s",
                     [](NavdConfig& c) -> double& { return c.navigator.velocity.v_turn; }));
  k.push_back(Number("servo-gain", "navd run: gain lambda of the visual servoing law",
                     [](NavdConfig& c) -> double& { return c.navigator.weights.lambda; }));
  k.push_back(Number("servo-max-omega", "navd run: fastest turn the servoing commands, rad/s",
                     [](NavdConfig& c) -> double& { return c.navigator.velocity.max_omega; }));
  k.push_back(
      Number("lost-seconds",
             "navd run: localization is lost after this long with too few shared features, s",
             [](NavdConfig& c) -> double& { return c.navigator.localization.lost_seconds; }));
  k.push_back(Number(
      "relocalize-seconds", "navd run: after a loss, try to relocalize this long before failing, s",
      [](NavdConfig& c) -> double& { return c.navigator.localization.relocalize_seconds; }));
  k.push_back(Count("view-ahead-window",
                    "navd run, runs without odometry: where the view shares little with I_N and I_NN, the key "
                    "images up to this many past I_NN are scored and the navigator moves on to the one the view has "
                    "run ahead to (3; 0 = off)",
                    [](NavdConfig& c) -> int& { return c.navigator.localization.view_ahead_window; }));
  k.push_back(Number(
      "camera-lost-ms", "navd run: end the run when the camera delivers nothing for this long, ms",
      [](NavdConfig& c) -> double& { return c.camera_lost_s; }, 1e-3));
  k.push_back(Bool(
      "serve", "navd run: after a run stay up, robot stopped, for the operator's `run ROUTE`",
      [](NavdConfig& c) -> bool& { return c.serve; }, true));
  k.push_back(Text("socket", "Operator socket path (mode 0600)", &NavdConfig::socket));
  k.push_back({"log-level", "Log level: debug, info, warn or error", false,
               [](NavdConfig& c, const std::string& v) -> Status {
                 VMAP_ASSIGN_OR_RETURN(c.log_level, ParseLogLevel(v));
                 return Status::Ok();
               },
               [](const NavdConfig& c) { return std::string(LogLevelName(c.log_level)); }});
  k.push_back(Number(
      "camera-timeout-ms", "Stop when the camera delivers no frame for this long, ms",
      [](NavdConfig& c) -> double& { return c.safety.camera_timeout_s; }, 1e-3));
  k.push_back(Number("stop-distance", "Stop when a front sonar reads less than this, m",
                     [](NavdConfig& c) -> double& { return c.safety.stop_distance_m; }));
  k.push_back(Number("slow-distance", "Slow down when a front sonar reads less than this, m",
                     [](NavdConfig& c) -> double& { return c.safety.slow_distance_m; }));
  k.push_back(Number("slow-scale",
                     "Forward speed scale at the stop distance (1 at the slow distance)",
                     [](NavdConfig& c) -> double& { return c.safety.slow_min_scale; }));
  k.push_back(Number("obstacle-clear", "An obstacle stop ends after the way is clear this long, s",
                     [](NavdConfig& c) -> double& { return c.safety.obstacle_clear_s; }));
  k.push_back({"front-sonars",
               "Sonar discs that look ahead (0 = left ... 7 = right), e.g. 1,2,3,4,5,6", false,
               [](NavdConfig& c, const std::string& v) -> Status {
                 std::vector<int> discs;
                 std::stringstream ss(v);
                 std::string item;
                 while (std::getline(ss, item, ',')) {
                   item.erase(0, item.find_first_not_of(" \t"));
                   item.erase(item.find_last_not_of(" \t") + 1);
                   VMAP_ASSIGN_OR_RETURN(double d, ParseNumber(item));
                   if (d != std::floor(d) || d < 0 || d >= kFrontSonars) {
                     return InvalidArgument("sonar discs are 0..7, got '" + item + "'");
                   }
                   discs.push_back(static_cast<int>(d));
                 }
                 if (discs.empty())
                   return InvalidArgument("expected a list of sonar discs, e.g. 2,3,4,5");
                 c.safety.front_sonars = discs;
                 return Status::Ok();
               },
               [](const NavdConfig& c) {
                 std::string s;
                 for (int d : c.safety.front_sonars)
                   s += (s.empty() ? "" : ",") + std::to_string(d);
                 return s;
               }});
  k.push_back(Bool("stop-on-stall", "Stop when the robot reports a wheel stall",
                   [](NavdConfig& c) -> bool& { return c.safety.stop_on_stall; }));
  k.push_back(Number(
      "robot-timeout-ms", "Stop when the robot reports no state for this long, ms",
      [](NavdConfig& c) -> double& { return c.safety.robot_timeout_s; }, 1e-3));
  k.push_back(Number("max-v", "Fastest forward speed ever commanded, m/s",
                     [](NavdConfig& c) -> double& { return c.limits.max_v; }));
  k.push_back(Number("max-omega", "Fastest turn ever commanded, rad/s",
                     [](NavdConfig& c) -> double& { return c.limits.max_omega; }));
  k.push_back(Number("max-accel", "Forward acceleration, m/s^2",
                     [](NavdConfig& c) -> double& { return c.limits.max_accel; }));
  k.push_back(Number("max-decel", "Forward deceleration, m/s^2",
                     [](NavdConfig& c) -> double& { return c.limits.max_decel; }));
  k.push_back(Bool("vel2", "ARCOS: drive with VEL2 (wheel speeds) instead of VEL + RVEL",
                   [](NavdConfig& c) -> bool& { return c.use_vel2; }));
  k.push_back(Text("out", "Teach recording: output folder (frames/, odometry.csv, camera.yaml)",
                   &NavdConfig::out));
  k.push_back(Bool(
      "force", "Teach recording: replace an earlier recording in the output folder",
      [](NavdConfig& c) -> bool& { return c.force; }, true));
  k.push_back(Number("max-seconds",
                     "Stop a teach recording or a run after this long, s (0 = no limit)",
                     [](NavdConfig& c) -> double& { return c.max_seconds; }));
  k.push_back(Number("teach-speed", "Teach recording: fastest forward speed from the keyboard, m/s",
                     [](NavdConfig& c) -> double& { return c.teach_speed; }));
  k.push_back(Number("teach-turn-rate", "Teach recording: fastest turn from the keyboard, rad/s",
                     [](NavdConfig& c) -> double& { return c.teach_turn_rate; }));
  k.push_back(Text("joystick", "Teach recording: joystick device, used when present (empty = none)",
                   &NavdConfig::joystick));
  return k;
}

std::string Location(const std::string& origin, const YAML::Mark& mark) {
  return origin + ":" + std::to_string(mark.line + 1);
}

}  // namespace

const char* LogLevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarn:
      return "warn";
    case LogLevel::kError:
      return "error";
  }
  return "info";
}

StatusOr<LogLevel> ParseLogLevel(std::string_view text) {
  std::string t(text);
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "debug") return LogLevel::kDebug;
  if (t == "info") return LogLevel::kInfo;
  if (t == "warn" || t == "warning") return LogLevel::kWarn;
  if (t == "error") return LogLevel::kError;
  return InvalidArgument("expected debug, info, warn or error, got '" + std::string(text) + "'");
}

Status NavdConfig::Validate() const {
  auto bad = [](const std::string& key, const std::string& why) {
    return InvalidArgument(key + ": " + why);
  };
  if (camera_fps < 0) return bad("camera-fps", "must not be negative");
  if (socket.empty()) return bad("socket", "must not be empty");
  if (const Status s = safety.Validate(); !s.ok()) return s;
  if (!(limits.max_v > 0 && limits.max_v <= 2)) return bad("max-v", "must be in (0, 2] m/s");
  if (!(limits.max_omega > 0 && limits.max_omega <= 6))
    return bad("max-omega", "must be in (0, 6] rad/s");
  if (!(limits.max_accel > 0) || !(limits.max_decel > 0))
    return bad("max-accel", "accelerations must be positive");
  if (max_seconds < 0) return bad("max-seconds", "must not be negative");
  if (const Status s = navigator.Validate(); !s.ok()) return bad("navigation", s.message());
  if (!(navigator.velocity.v_cruise > 0)) return bad("cruise-speed", "must be positive");
  if (navigator.velocity.v_cruise > limits.max_v)
    return bad("cruise-speed", "must not exceed max-v");
  if (navigator.velocity.max_omega > limits.max_omega)
    return bad("servo-max-omega", "must not exceed max-omega");
  if (!(camera_lost_s >= safety.camera_timeout_s && camera_lost_s <= 600)) {
    return bad("camera-lost-ms", "must be at least camera-timeout-ms and at most 600000");
  }
  if (!(teach_speed > 0 && teach_speed <= limits.max_v))
    return bad("teach-speed", "must be in (0, max-v]");
  if (!(teach_turn_rate > 0 && teach_turn_rate <= limits.max_omega)) {
    return bad("teach-turn-rate", "must be in (0, max-omega]");
  }
  return Status::Ok();
}

std::vector<ConfigKey> NavdConfigKeys() { return MakeKeys(); }

Status SetConfigValue(NavdConfig& config, const std::string& key, const std::string& value,
                      const std::string& origin) {
  const std::string name = Normalize(key);
  for (const ConfigKey& k : NavdConfigKeys()) {
    if (k.name != name) continue;
    const Status s = k.set(config, value);
    if (!s.ok()) return InvalidArgument(origin + ": " + name + ": " + s.message());
    return Status::Ok();
  }
  return InvalidArgument(origin + ": unknown key '" + key + "'");
}

Status ApplyConfigText(NavdConfig& config, const std::string& text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    return InvalidArgument(Location(origin, e.mark) + ": not valid YAML: " + e.msg);
  }
  if (root.IsNull()) return Status::Ok();
  if (!root.IsMap())
    return InvalidArgument(Location(origin, root.Mark()) +
                           ": expected a mapping of keys to values");
  const std::vector<ConfigKey> keys = NavdConfigKeys();
  for (const auto& item : root) {
    const std::string where = Location(origin, item.first.Mark());
    if (!item.first.IsScalar()) return InvalidArgument(where + ": keys must be names");
    const std::string key = item.first.Scalar();
    std::string value;
    if (item.second.IsScalar()) {
      value = item.second.Scalar();
    } else if (item.second.IsSequence()) {
      for (const auto& e : item.second) {
        if (!e.IsScalar())
          return InvalidArgument(Location(origin, e.Mark()) + ": " + key +
                                 ": nested lists are not allowed");
        value += (value.empty() ? "" : ",") + e.Scalar();
      }
    } else if (item.second.IsNull()) {
      value = "";
    } else {
      return InvalidArgument(Location(origin, item.second.Mark()) + ": " + key +
                             ": expected a value, got a mapping");
    }
    bool known = false;
    for (const ConfigKey& k : keys) known = known || k.name == Normalize(key);
    if (!known) {
      std::string names;
      for (const ConfigKey& k : keys) names += (names.empty() ? "" : ", ") + k.name;
      return InvalidArgument(where + ": unknown key '" + key + "' (keys: " + names + ")");
    }
    VMAP_RETURN_IF_ERROR(SetConfigValue(config, key, value, Location(origin, item.second.Mark())));
  }
  return Status::Ok();
}

Status ApplyConfigFile(NavdConfig& config, const std::filesystem::path& path) {
  VMAP_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  return ApplyConfigText(config, text, path.string());
}

StatusOr<NavdConfig> ResolveNavdConfig(
    const std::filesystem::path& file,
    const std::vector<std::pair<std::string, std::string>>& command_line) {
  NavdConfig config;
  if (!file.empty()) VMAP_RETURN_IF_ERROR(ApplyConfigFile(config, file));
  for (const auto& [key, value] : command_line) {
    VMAP_RETURN_IF_ERROR(SetConfigValue(config, key, value, "--" + Normalize(key)));
  }
  if (const Status s = config.Validate(); !s.ok()) {
    return InvalidArgument("configuration" +
                           std::string(file.empty() ? "" : " (" + file.string() + ")") + ": " +
                           s.message());
  }
  return config;
}

std::string FormatNavdConfig(const NavdConfig& config) {
  std::string out;
  for (const ConfigKey& k : NavdConfigKeys()) {
    const std::string v = k.get(config);
    const bool quote = v.empty() || v.find_first_of(":#@{}[],&*!|>'\"%`") != std::string::npos;
    out += "# " + k.help + "\n" + k.name + ": " + (quote ? "\"" + v + "\"" : v) + "\n";
  }
  return out;
}

}  // namespace vmap
