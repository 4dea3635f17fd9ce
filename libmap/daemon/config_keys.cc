// The table of navd.yaml's keys (config.h): every setting and every tuning constant, with its
// help, the commands that read it, and how it is parsed and printed. The parser, navd's
// command-line options, the reference and the example file are made from this table alone: a new
// knob is one entry here (and its field).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "libmap/daemon/config.h"

namespace vmap {
namespace {

using C = NavdCommand;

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

// 15 significant digits: a default written with up to 15 reads back as the same double.
std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.15g", v);
  return buf;
}

// "a, b or c".
std::string OneOf(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) {
    s += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  }
  return s;
}

// Accessors of a field of NavdConfig, for the builders below (Getter: NavdConfig& -> T&).
template <typename F>
auto At(F NavdConfig::*field) {
  return [field](NavdConfig& c) -> F& { return c.*field; };
}
template <typename S, typename F>
auto In(S NavdConfig::*outer, F S::*field) {
  return [outer, field](NavdConfig& c) -> F& { return (c.*outer).*field; };
}
template <typename F>
auto Setting(F NavSettings::*field) {
  return [field](NavdConfig& c) -> F& { return c.navigator.settings.*field; };
}
template <typename S, typename F>
auto Tuned(S NavTuning::*section, F S::*field) {
  return [section, field](NavdConfig& c) -> F& { return c.navigator.tuning.*section.*field; };
}

// The getters take a NavdConfig& (they return a reference into it); `get` only reads.
template <typename Getter>
auto Read(Getter field) {
  return
      [field](const NavdConfig& c) -> decltype(auto) { return field(const_cast<NavdConfig&>(c)); };
}

ConfigKey Text(std::string name, std::string help, std::string NavdConfig::*field) {
  ConfigKey k;
  k.name = std::move(name);
  k.help = std::move(help);
  k.set = [field](NavdConfig& c, const std::string& v) {
    c.*field = v;
    return Status::Ok();
  };
  k.get = [field](const NavdConfig& c) { return c.*field; };
  return k;
}

// A number; `file_per_stored` converts the stored value to the file's unit (1000: milliseconds in
// the file, seconds in NavdConfig).
template <typename Getter>
ConfigKey Number(std::string name, std::string help, Getter field, double file_per_stored = 1.0) {
  ConfigKey k;
  k.name = std::move(name);
  k.help = std::move(help);
  k.set = [field, file_per_stored](NavdConfig& c, const std::string& v) -> Status {
    VMAP_ASSIGN_OR_RETURN(double x, ParseNumber(v));
    field(c) = x / file_per_stored;
    return Status::Ok();
  };
  k.get = [read = Read(field), file_per_stored](const NavdConfig& c) {
    return Num(read(c) * file_per_stored);
  };
  return k;
}

template <typename Getter>
ConfigKey Bool(std::string name, std::string help, Getter field, bool is_flag = false) {
  ConfigKey k;
  k.name = std::move(name);
  k.help = std::move(help);
  k.is_flag = is_flag;
  k.set = [field](NavdConfig& c, const std::string& v) -> Status {
    VMAP_ASSIGN_OR_RETURN(bool b, ParseBool(v));
    field(c) = b;
    return Status::Ok();
  };
  k.get = [read = Read(field)](const NavdConfig& c) {
    return std::string(read(c) ? "true" : "false");
  };
  return k;
}

// A count (a whole number >= 0).
template <typename Getter>
ConfigKey Count(std::string name, std::string help, Getter field) {
  ConfigKey k;
  k.name = std::move(name);
  k.help = std::move(help);
  k.set = [field](NavdConfig& c, const std::string& v) -> Status {
    VMAP_ASSIGN_OR_RETURN(double x, ParseNumber(v));
    if (!(x >= 0 && x == std::floor(x) && x < 1e6)) {
      return InvalidArgument("expected a whole number >= 0, got '" + v + "'");
    }
    field(c) = static_cast<int>(x);
    return Status::Ok();
  };
  k.get = [read = Read(field)](const NavdConfig& c) { return std::to_string(read(c)); };
  return k;
}

// An enum by name: `parse` and `name_of` are the type's own (ParseCombineLaw, CombineLawName).
template <typename Getter, typename Parse, typename NameOf>
ConfigKey Enum(std::string name, std::string help, Getter field, std::vector<std::string> choices,
               Parse parse, NameOf name_of) {
  ConfigKey k;
  k.name = std::move(name);
  k.help = std::move(help);
  k.choices = std::move(choices);
  k.set = [field, parse, expected = OneOf(k.choices)](NavdConfig& c,
                                                      const std::string& v) -> Status {
    auto e = parse(v);
    if (!e.ok()) return InvalidArgument("expected " + expected + ", got '" + v + "'");
    field(c) = *e;
    return Status::Ok();
  };
  k.get = [read = Read(field), name_of](const NavdConfig& c) {
    return std::string(name_of(read(c)));
  };
  return k;
}

ConfigKey FrontSonars() {
  ConfigKey k;
  k.name = "front-sonars";
  k.help =
      "Sonar discs that look ahead (0 = left ... 7 = right; the side discs see walls), e.g. "
      "2,3,4,5";
  k.set = [](NavdConfig& c, const std::string& v) -> Status {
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
    if (discs.empty()) return InvalidArgument("expected a list of sonar discs, e.g. 2,3,4,5");
    c.safety.front_sonars = discs;
    return Status::Ok();
  };
  k.get = [](const NavdConfig& c) {
    std::string s;
    for (int d : c.safety.front_sonars) {
      if (!s.empty()) s += ',';
      s += std::to_string(d);
    }
    return s;
  };
  return k;
}

ConfigKey Features() {
  ConfigKey k;
  k.name = "features";
  k.help = "Feature family to navigate with: mi, lines or lines+points (empty = the route's own)";
  k.choices = {"mi", "lines", "lines+points"};
  k.set = [](NavdConfig& c, const std::string& v) -> Status {
    if (v.empty()) {
      c.features.reset();
      return Status::Ok();
    }
    auto f = ParseKeyFamily(v);
    if (!f.ok()) return InvalidArgument("expected mi, lines or lines+points, got '" + v + "'");
    c.features = *f;
    return Status::Ok();
  };
  k.get = [](const NavdConfig& c) {
    return c.features ? std::string(KeyFamilyName(*c.features)) : std::string();
  };
  return k;
}

// Builds the table section by section: each key gets the current section and, unless it names
// its own, the section's commands.
class Table {
 public:
  void Section(ConfigKeyKind kind, std::string name, std::vector<NavdCommand> commands) {
    kind_ = kind;
    section_ = std::move(name);
    commands_ = std::move(commands);
  }
  void Add(ConfigKey k, std::vector<NavdCommand> commands = {}) {
    k.kind = kind_;
    k.section = section_;
    k.commands = commands.empty() ? commands_ : std::move(commands);
    keys_.push_back(std::move(k));
  }
  std::vector<ConfigKey> Take() { return std::move(keys_); }

 private:
  ConfigKeyKind kind_ = ConfigKeyKind::kSetting;
  std::string section_;
  std::vector<NavdCommand> commands_;
  std::vector<ConfigKey> keys_;
};

// The commands of most navigation keys, and of the robot's.
std::vector<NavdCommand> Navigation() { return {C::kRun, C::kReplay, C::kBenchSim}; }
std::vector<NavdCommand> Robot() { return {C::kRun, C::kRecord}; }

void AddSettings(Table& t) {
  t.Section(ConfigKeyKind::kSetting, "connections", Robot());
  t.Add(Text("robot",
             "Robot URL: arcos:/dev/ttyS0[@9600] (serial), arcos-tcp:HOST:PORT (MobileSim on 8101, "
             "serial-to-TCP bridges), sim or none (dry run: logs the commands)",
             &NavdConfig::robot));
  t.Add(Text("camera",
             "Camera URL: v4l2:/dev/video0[@640x480], cv:SOURCE (any OpenCV VideoCapture source), "
             "video:FILE, dir:FOLDER[@FPS] (a folder of images) or sim",
             &NavdConfig::camera));
  t.Add(Number("camera-fps",
               "Replay rate of dir: and video: cameras, frames/s (0 = the source's own; dir: 15); "
               "--fps on the command line",
               At(&NavdConfig::camera_fps)));
  t.Add(Text(
      "calibration",
      "Camera calibration YAML (OpenCV or ROS, as for mapctl import); must match the map's camera",
      &NavdConfig::calibration));

  t.Section(ConfigKeyKind::kSetting, "map", {C::kRun, C::kReplay});
  t.Add(Text("db", "Map database", &NavdConfig::db));
  t.Add(Text("route",
             "Route to repeat (empty: navd run waits for the operator's `run ROUTE` on its socket)",
             &NavdConfig::route));

  t.Section(ConfigKeyKind::kSetting, "navigation", Navigation());
  t.Add(Features(), {C::kRun, C::kReplay});
  t.Add(Enum("law",
             "Lines + points: how the two families' laws combine, weighted (7.7) or least-squares "
             "(7.10)",
             Setting(&NavSettings::law), {"weighted", "least-squares"}, ParseCombineLaw,
             CombineLawName),
        {C::kRun, C::kReplay});
  t.Add(
      Number("servo-gain", "Gain lambda of the visual servoing laws", Setting(&NavSettings::gain)));
  t.Add(Number("cruise-speed", "Forward speed, m/s", Setting(&NavSettings::cruise_speed)));
  t.Add(Number("turn-speed",
               "Forward speed while the commanded turn is fast (above tuning law.turn-omega), m/s",
               Setting(&NavSettings::turn_speed)));
  t.Add(Number("servo-max-omega", "Fastest turn the servoing commands, rad/s",
               Setting(&NavSettings::max_omega)));
  t.Add(Number("servo-max-omega-rate", "Fastest change of the commanded turn, rad/s^2",
               Setting(&NavSettings::max_omega_rate)));
  t.Add(Number("servo-filter-seconds",
               "Time constant of the low-pass filter on the commanded turn, s (0 = off: the law's "
               "omega as it comes)",
               Setting(&NavSettings::omega_filter_s)));
  t.Add(Number("lost-seconds",
               "Localization is lost after the view shares too little with the key images for this "
               "long; the robot stops, s",
               Setting(&NavSettings::lost_seconds)));
  t.Add(
      Number("relocalize-seconds",
             "After a stop for lost (and before the first frame localizes) relocalization is tried "
             "for this long before the run fails, s",
             Setting(&NavSettings::relocalize_seconds)));
  t.Add(Number("camera-lost-ms",
               "End the run when the camera delivers nothing for this long (the robot stops after "
               "camera-timeout-ms already), ms",
               At(&NavdConfig::camera_lost_s), 1000.0),
        {C::kRun});
  t.Add(
      Bool(
          "serve",
          "After a run stay up, robot stopped, for the operator's next `run ROUTE` (always without "
          "a route)",
          At(&NavdConfig::serve), true),
      {C::kRun});

  t.Section(ConfigKeyKind::kSetting, "operation", {C::kRun, C::kRecord});
  t.Add(
      Text(
          "socket",
          "Operator socket (JSON lines, mode 0600): navd status, pause, resume and stop talk to it",
          &NavdConfig::socket),
      {C::kRun, C::kOperator});
  t.Add(Enum(
      "log-level", "Log level (stderr; journald under systemd): debug, info, warn or error",
      At(&NavdConfig::log_level), {"debug", "info", "warn", "error"},
      [](const std::string& v) { return ParseLogLevel(v); }, LogLevelName));
  t.Add(Number("max-seconds", "Stop a run or a teach recording after this long, s (0 = no limit)",
               At(&NavdConfig::max_seconds)));

  t.Section(ConfigKeyKind::kSetting, "safety", Robot());
  t.Add(Number("camera-timeout-ms", "Stop when the camera delivers no frame for this long, ms",
               In(&NavdConfig::safety, &SafetyOptions::camera_timeout_s), 1000.0));
  t.Add(Number("stop-distance", "Stop when a front sonar reads less than this, m",
               In(&NavdConfig::safety, &SafetyOptions::stop_distance_m)));
  t.Add(Number("slow-distance", "Slow down when a front sonar reads less than this, m",
               In(&NavdConfig::safety, &SafetyOptions::slow_distance_m)));
  t.Add(Number("slow-scale", "Forward speed scale at the stop distance (1 at the slow distance)",
               In(&NavdConfig::safety, &SafetyOptions::slow_min_scale)));
  t.Add(Number("obstacle-clear", "An obstacle stop ends after the way is clear this long, s",
               In(&NavdConfig::safety, &SafetyOptions::obstacle_clear_s)));
  t.Add(FrontSonars());
  t.Add(Bool("stop-on-stall", "Stop when the robot reports a wheel stall",
             In(&NavdConfig::safety, &SafetyOptions::stop_on_stall)));
  t.Add(Number("robot-timeout-ms", "Stop when the robot reports no state for this long, ms",
               In(&NavdConfig::safety, &SafetyOptions::robot_timeout_s), 1000.0));

  t.Section(ConfigKeyKind::kSetting, "limits", Robot());
  t.Add(Number("max-v", "Fastest forward speed ever commanded, m/s",
               In(&NavdConfig::limits, &RobotLimits::max_v)));
  t.Add(Number("max-omega", "Fastest turn ever commanded, rad/s",
               In(&NavdConfig::limits, &RobotLimits::max_omega)));
  t.Add(Number("max-accel", "Forward acceleration, m/s^2",
               In(&NavdConfig::limits, &RobotLimits::max_accel)));
  t.Add(Number("max-decel", "Forward deceleration, m/s^2",
               In(&NavdConfig::limits, &RobotLimits::max_decel)));
  t.Add(Bool("vel2", "ARCOS: drive with VEL2 (wheel speeds) instead of VEL + RVEL",
             At(&NavdConfig::use_vel2)));

  t.Section(ConfigKeyKind::kSetting, "teach", {C::kRecord});
  t.Add(Text("out", "Output folder (frames/, odometry.csv, camera.yaml)", &NavdConfig::out));
  t.Add(Bool("force", "Replace an earlier recording in the output folder", At(&NavdConfig::force),
             true));
  t.Add(
      Number("teach-speed",
             "Fastest forward speed from the keyboard (5 steps), m/s; --speed on the command line",
             At(&NavdConfig::teach_speed)));
  t.Add(Number("teach-turn-rate", "Fastest turn from the keyboard (5 steps), rad/s",
               At(&NavdConfig::teach_turn_rate)));
  t.Add(Text("joystick", "Joystick device, used when present (empty = never)",
             &NavdConfig::joystick));
}

void AddTuningSections(Table& t) {
  using L = LocalizationTuning;
  t.Section(ConfigKeyKind::kTuning, "localization", Navigation());
  t.Add(Count("shortlist",
              "The key images whose shortlist descriptor correlates best with the view are scored "
              "fully, this many (0 = every key image, the thesis)",
              Tuned(&NavTuning::localization, &L::shortlist)));
  t.Add(
      Count("shortlist-min-matches",
            "Lines families: where the shortlist's best shares fewer features than this, every key "
            "image is scored (0 = never)",
            Tuned(&NavTuning::localization, &L::shortlist_min_matches)));
  t.Add(Count("min-initial-matches",
              "The best key image must share at least this many features (lines: matched lines, "
              "lines + points: and verified ORB points)",
              Tuned(&NavTuning::localization, &L::min_initial_matches)));
  t.Add(Number("min-initial-mi-ratio", "MI: the best key image must reach this normalized MI",
               Tuned(&NavTuning::localization, &L::min_initial_mi_ratio)));
  t.Add(Number(
      "scale-sigma",
      "Lines families: a key image's score is weighted by exp(-ln(s)^2 / (2 sigma^2)), s the "
      "scale of the pattern it shares with the view (0 = the plain count)",
      Tuned(&NavTuning::localization, &L::scale_sigma)));
  t.Add(Bool("mi-initial-points",
             "MI: key images are scored by their verified ORB points, by MI only where the points' "
             "best shares fewer than min-initial-matches",
             Tuned(&NavTuning::localization, &L::mi_initial_points)));
  t.Add(
      Bool("robust-mi-initial",
           "MI: key images are scored by occlusion-robust MI (tiles far below the median, or flat, "
           "left out) instead of the whole image's",
           Tuned(&NavTuning::localization, &L::robust_mi_initial)));
  t.Add(Count(
      "relocalize-window",
      "Relocalization after lost scores only the key images within this many of the I_P where "
      "the route was lost (0 = the whole route)",
      Tuned(&NavTuning::localization, &L::relocalize_window)));

  using S = SwitchTuning;
  t.Section(ConfigKeyKind::kTuning, "switching", Navigation());
  t.Add(Count("switch-frames", "A switch criterion must hold on this many consecutive frames",
              Tuned(&NavTuning::switching, &S::switch_frames)));
  t.Add(Number("mi-epsilon", "MI: epsilon of the normalized-MI switch rule (5.2.3.1)",
               Tuned(&NavTuning::switching, &S::mi_epsilon)));
  t.Add(Number("mi-higher-floor",
               "MI: \"MI with I_NN above MI with I_N\" counts only where MI with I_NN reaches this",
               Tuned(&NavTuning::switching, &S::mi_higher_floor)));
  t.Add(Count("min-three-view",
              "The three-view criterion counts only where its left side has this many lines",
              Tuned(&NavTuning::switching, &S::min_three_view)));
  t.Add(Count("min-two-view",
              "The two-view criterion counts only where its left side has this many features",
              Tuned(&NavTuning::switching, &S::min_two_view)));
  t.Add(
      Number("switch-margin",
             "Both criteria hold where their left side exceeds the right by this fraction (0 = the "
             "thesis's >)",
             Tuned(&NavTuning::switching, &S::switch_margin)));
  t.Add(Count(
      "min-pose-points",
      "Lines + points: \"the camera is ahead of I_N's place\" (the essential matrix of at least "
      "this many of I_N's corners tracked into the view) replaces the three-view rule",
      Tuned(&NavTuning::switching, &S::min_pose_points)));
  t.Add(Number("min-switch-fraction",
               "After a switch the next waits until the odometry has covered this fraction of the "
               "distance to the next switch's expected place (0 = off)",
               Tuned(&NavTuning::switching, &S::min_switch_fraction)));
  t.Add(Number("max-switch-wait-m", "... but never more than this, m",
               Tuned(&NavTuning::switching, &S::max_switch_wait_m)));
  t.Add(Number(
      "odometry-switch-factor",
      "Lines families: no image rule by the time the odometry since the last switch exceeds "
      "this times the edge's taught length plus odometry-switch-margin-m: switch on odometry "
      "(0 = off)",
      Tuned(&NavTuning::switching, &S::odometry_switch_factor)));
  t.Add(Number("odometry-switch-margin-m", "The margin of odometry-switch-factor, m",
               Tuned(&NavTuning::switching, &S::odometry_switch_margin_m)));
  t.Add(Bool("odometry-bound",
             "An image rule may not put I_P further along the route than the odometry since the last "
             "localization allows (its place give or take half its edge, plus the odometry times 1 + "
             "odometry-bound-rate, plus odometry-bound-margin-m)",
             Tuned(&NavTuning::switching, &S::odometry_bound)));
  t.Add(Number("odometry-bound-rate", "The odometry's error allowed by odometry-bound, per metre driven",
               Tuned(&NavTuning::switching, &S::odometry_bound_rate)));
  t.Add(Number("odometry-bound-margin-m", "The margin of odometry-bound, m",
               Tuned(&NavTuning::switching, &S::odometry_bound_margin_m)));

  using P = PlaceTuning;
  t.Section(ConfigKeyKind::kTuning, "place", Navigation());
  t.Add(Bool(
      "mi-place-both-keys",
      "MI: the place from the view's zoom towards both I_P and I_N (false: the zoom towards I_N "
      "against the edge's own zoom)",
      Tuned(&NavTuning::place, &P::mi_place_both_keys)));
  t.Add(
      Bool("corner-place",
           "Lines + points: where the lines do not measure the place, the corners' expansion does",
           Tuned(&NavTuning::place, &P::corner_place)));
  t.Add(
      Number("corner-pair-epipolar-px",
             "A pair of corners of I_P and I_N met in the view counts for the corners' place only "
             "within this many pixels (Sampson) of the edge's two-view geometry, px (0 = off)",
             Tuned(&NavTuning::place, &P::corner_pair_epipolar_px)));
  t.Add(
      Count("place-recover-votes",
            "Lines + points, where the place is known: this many corner measures in a row that the "
            "gate leaves out and that agree with each other re-set it (0 = never)",
            Tuned(&NavTuning::place, &P::place_recover_votes)));
  t.Add(Number("view-rotation-min-response",
               "The turned first tracks (turned-first-track-rad) trust the two images' shift only "
               "where the phase correlation's peak response is above this",
               Tuned(&NavTuning::place, &P::view_rotation_min_response)));

  using G = ProgressTuning;
  t.Section(ConfigKeyKind::kTuning, "progress", Navigation());
  t.Add(
      Count("lost-max-shared",
            "Lost: the features shared with I_N and I_NN both under this (lines families; or half "
            "the richer key image's features where that is lower) for lost-seconds",
            Tuned(&NavTuning::progress, &G::lost_max_shared)));
  t.Add(Number("lost-mi-ratio", "MI: lost where the normalized MI with I_N and I_NN is under this",
               Tuned(&NavTuning::progress, &G::lost_mi_ratio)));
  t.Add(Count(
      "view-ahead-window",
      "Runs without odometry: where the view shares little with I_N and I_NN, the key images "
      "up to this many past I_NN are scored and the navigator moves on to the one the view has "
      "run ahead to (0 = off)",
      Tuned(&NavTuning::progress, &G::view_ahead_window)));
  t.Add(Number(
      "view-ahead-fraction",
      "... where the view shares under this fraction of I_N's features with I_N and I_NN for "
      "switch-frames frames",
      Tuned(&NavTuning::progress, &G::view_ahead_fraction)));
  t.Add(Number("view-ahead-ratio", "... and a key image scores this many times I_N and I_NN",
               Tuned(&NavTuning::progress, &G::view_ahead_ratio)));

  using W = LawTuning;
  t.Section(ConfigKeyKind::kTuning, "law", Navigation());
  t.Add(Number("h1", "Weight of the error to I_N (h1 for lines, g1 for points)",
               Tuned(&NavTuning::law, &W::h1)));
  t.Add(Number("h2", "Weight of the error to I_NN", Tuned(&NavTuning::law, &W::h2)));
  t.Add(Number("epsilon", "Guard on J_a (6.13)", Tuned(&NavTuning::law, &W::epsilon)));
  t.Add(
      Enum("lines-form",
           "The lines' law (6.13): robust (per line, outliers rejected) or centroid (the thesis's)",
           Tuned(&NavTuning::law, &W::lines_form), {"robust", "centroid"}, ParseFeatureLawForm,
           FeatureLawFormName));
  t.Add(Enum("points-form",
             "The points' law (7.6): centroid (the thesis's) or robust (per corner, as the lines' "
             "robust form)",
             Tuned(&NavTuning::law, &W::points_form), {"robust", "centroid"}, ParseFeatureLawForm,
             FeatureLawFormName));
  t.Add(Enum(
      "least-squares",
      "How the least squares (7.10) weighs the two families: precision (each by its features' "
      "count, Jacobian and residual scale) or jacobian (by the squared Jacobians, the thesis's)",
      Tuned(&NavTuning::law, &W::least_squares), {"precision", "jacobian"},
      ParseLeastSquaresWeights, LeastSquaresWeightsName));
  t.Add(Number("robust-scale-floor", "Floor of the robust forms' residual scale, normalized units",
               Tuned(&NavTuning::law, &W::robust_scale_floor)));
  t.Add(Count(
      "min-three-view",
      "The lines' law uses the three-view set (6.2.3.2) where at least this many lines survive "
      "it, else the lines matched in I_N and in I_NN separately",
      Tuned(&NavTuning::law, &W::min_three_view)));
  t.Add(Bool("curvature-feedforward",
             "The taught path's curvature (the key images' odometry) times v is added to the law's "
             "omega",
             Tuned(&NavTuning::law, &W::curvature_feedforward)));
  t.Add(Number("turn-omega",
               "Above this |omega| the robot is turning: forward speed turn-speed, rad/s",
               Tuned(&NavTuning::law, &W::turn_omega)));
}

// The nine keys of one NavProfile.
void AddProfile(Table& t, const std::string& name, NavProfile NavTuning::*profile) {
  t.Section(ConfigKeyKind::kTuning, name, Navigation());
  auto field = [profile](auto NavProfile::*f) {
    return [ profile, f ](NavdConfig & c) -> auto& { return (c.navigator.tuning.*profile).*f; };
  };
  t.Add(Number(
      "lead-fraction",
      "Where the place along the edge is known, this fraction of the law's look-ahead (it "
      "steers for I_N and I_NN, ahead of the robot) is taken out (0 = off)",
      [profile](NavdConfig& c) -> double& { return (c.navigator.tuning.*profile).lead.fraction; }));
  t.Add(Number(
      "lead-aim-m", "... and the law aims this far ahead of the place instead, m",
      [profile](NavdConfig& c) -> double& { return (c.navigator.tuning.*profile).lead.aim_m; }));
  t.Add(
      Number("lead-halfway",
             "MI where the place is not known, in turns: this fraction of the look-ahead taken out "
             "at half the edge plus the odometry since the switch (0 = off)",
             field(&NavProfile::lead_halfway)));
  t.Add(
      Number("expansion-veto",
             "Where the place is known, a switch waits while the place is more than (1 - this) of "
             "the edge (and 3 cm) short of I_N (0 = no veto)",
             field(&NavProfile::expansion_veto)));
  t.Add(
      Bool("carry-early-switch",
           "Where the place is known, an image switch before I_N's place keeps the robot that far "
           "behind the new I_P (false: the difference is dropped)",
           field(&NavProfile::carry_early_switch)));
  t.Add(Number(
      "turned-first-track-rad",
      "Lines + points: where the two images' shift shows the view turned from a key image by "
      "more than this, its corners' first track is also made from where that rotation puts "
      "them, rad (0 = off)",
      field(&NavProfile::turned_first_track_rad)));
  t.Add(Number(
      "nn-line-cap",
      "The lines' robust law: an I_NN line weighs at most this many times an I_N line (0 = no "
      "bound)",
      field(&NavProfile::nn_line_cap)));
  t.Add(Number(
      "place-gain",
      "Pull of the odometry's place along the edge towards the view's measure of it, per "
      "frame (lines: the expansion of near-vertical lines and corners; MI: the zoom; 0 = off)",
      field(&NavProfile::place_gain)));
  t.Add(Number("place-trust-m", "For this much odometry after a measure the place is trusted, m",
               field(&NavProfile::place_trust_m)));
}

}  // namespace

const char* NavdCommandName(NavdCommand command) {
  switch (command) {
    case C::kRun:
      return "run";
    case C::kReplay:
      return "replay";
    case C::kBenchSim:
      return "bench-sim";
    case C::kRecord:
      return "record";
    case C::kOperator:
      return "status/pause/resume/stop";
  }
  return "run";
}

std::vector<ConfigSection> NavdConfigSections() {
  const auto S = ConfigKeyKind::kSetting;
  const auto T = ConfigKeyKind::kTuning;
  return {
      {S, "connections", "Connections", ""},
      {S, "map", "The map and the route", ""},
      {S, "navigation", "Navigation",
       "The feature family and law, the servoing's speeds and limits, when the robot is lost "
       "(NavSettings)."},
      {S, "operation", "Operation", ""},
      {S, "safety", "Safety", "The safety supervisor (SafetyOptions) between navd and the robot."},
      {S, "limits", "Limits", "Every velocity command is clamped to these (m/s, rad/s, m/s^2)."},
      {S, "teach", "Teach recording (navd record --robot)", ""},
      {T, "localization", "Initial localization and relocalization",
       "4.1-4.3, 5.2.3.1, 6.2.3.1, 7.2.2.1 (LocalizationTuning)."},
      {T, "switching", "Successive localization",
       "When I_P <- I_N, I_N <- I_NN: the thesis's criteria (5.2.3.1, 6.2.3.1, 7.2.2.1) and vmap's "
       "rules on the odometry (SwitchTuning)."},
      {T, "place", "The place along the edge",
       "The place between I_P and I_N measured by the view (PlaceTuning)."},
      {T, "progress", "Lost, and views that ran ahead",
       "When the robot is lost, and the rule for views that ran ahead of the key images in runs "
       "without odometry (ProgressTuning)."},
      {T, "law", "The control laws",
       "The laws' constants (ch. 5-7) other than the gain, servo-gain (LawTuning)."},
      {T, "lines", "Lines profile", "The NavProfile of the lines family."},
      {T, "lines-points-weighted", "Lines + points profile, weighted law",
       "The NavProfile of lines + points with the weighted law (7.7)."},
      {T, "lines-points-least-squares", "Lines + points profile, least squares",
       "The NavProfile of lines + points with the least squares (7.10)."},
      {T, "mi", "MI profile", "The NavProfile of the MI family."},
  };
}

std::vector<ConfigKey> NavdConfigKeys() {
  Table t;
  AddSettings(t);
  AddTuningSections(t);
  AddProfile(t, "lines", &NavTuning::lines);
  AddProfile(t, "lines-points-weighted", &NavTuning::lines_points_weighted);
  AddProfile(t, "lines-points-least-squares", &NavTuning::lines_points_least_squares);
  AddProfile(t, "mi", &NavTuning::mi);
  return t.Take();
}

std::vector<RetiredConfigKey> RetiredNavdConfigKeys() {
  const std::string lines = "lines.", lpw = "lines-points-weighted.",
                    lpls = "lines-points-least-squares.", mi = "mi.";
  return {
      {"least-squares-weights", {"law.least-squares"}},
      {"lines-law", {"law.lines-form"}},
      {"points-law", {"law.points-form"}},
      {"robust-mi", {}},
      {"robust-mi-initial", {"localization.robust-mi-initial"}},
      {"mi-initial-points", {"localization.mi-initial-points"}},
      {"expansion-gain", {lines + "place-gain", lpw + "place-gain", lpls + "place-gain"}},
      {"mi-expansion-gain", {mi + "place-gain"}},
      {"mi-place-both-keys", {"place.mi-place-both-keys"}},
      {"corner-place", {"place.corner-place"}},
      {"corner-pair-epipolar-px", {"place.corner-pair-epipolar-px"}},
      {"predict-key-rotation", {}},
      {"view-key-rotation", {}},
      {"turned-first-track", {lpls + "turned-first-track-rad"}},
      {"weighted-turned-first-track", {lpw + "turned-first-track-rad"}},
      {"nn-line-cap", {lines + "nn-line-cap", lpls + "nn-line-cap"}},
      {"weighted-nn-line-cap", {lpw + "nn-line-cap"}},
      {"corner-place-min-corners", {}},
      {"place-recover-votes", {"place.place-recover-votes"}},
      {"least-squares-lead-lines-only", {}},
      {"carry-early-switch", {lines + "carry-early-switch", lpls + "carry-early-switch"}},
      {"feedforward-past-filter", {}},
      {"weighted-expansion-veto", {lpw + "expansion-veto"}},
      {"lead-compensation", {lpw + "lead-fraction", lpls + "lead-fraction"}},
      {"lead-aim", {lpw + "lead-aim-m", lpls + "lead-aim-m"}},
      {"lead-compensation-lines", {lines + "lead-fraction"}},
      {"lead-aim-lines", {lines + "lead-aim-m"}},
      {"lead-compensation-mi", {mi + "lead-fraction"}},
      {"lead-aim-mi", {mi + "lead-aim-m"}},
      {"lead-compensation-mi-halfway", {mi + "lead-halfway"}},
      {"view-ahead-window", {"progress.view-ahead-window"}},
      {"shortlist-min-mi", {}},
  };
}

}  // namespace vmap
