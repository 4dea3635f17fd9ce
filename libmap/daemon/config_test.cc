// navd.yaml: every key parsed, errors with file:line, command line over file over defaults.
#include "libmap/daemon/config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace vmap {
namespace {

namespace fs = std::filesystem;

constexpr const char* kEveryKey = R"(# every key of navd.yaml
robot: arcos-tcp:127.0.0.1:8101
camera: dir:/data/run1@10
camera-fps: 12.5
calibration: /etc/navd/pike.yaml
db: /var/lib/navd/map.db
route: corridor
features: lines
law: least-squares
lines-law: centroid
points-law: robust
robust-mi: yes
robust-mi-initial: no
mi-initial-points: no
expansion-gain: 0.3
mi-expansion-gain: 0.2
mi-place-both-keys: no
corner-place: no
corner-pair-epipolar-px: 2.5
predict-key-rotation: yes
view-key-rotation: yes
turned-first-track: 0.1
weighted-turned-first-track: 0
nn-line-cap: 2
weighted-nn-line-cap: 0
corner-place-min-corners: 6
place-recover-votes: 4
least-squares-lead-lines-only: yes
least-squares-weights: jacobian
carry-early-switch: no
feedforward-past-filter: yes
weighted-expansion-veto: 0.8
lead-compensation: 0
lead-aim: 0.1
lead-compensation-lines: 0.25
lead-aim-lines: 0.02
lead-compensation-mi: 0.25
lead-aim-mi: 0.03
lead-compensation-mi-halfway: 0.2
cruise-speed: 0.2
turn-speed: 0.1
servo-gain: 0.8
servo-max-omega: 0.5
lost-seconds: 2
view-ahead-window: 5
relocalize_seconds: 4
camera-lost-ms: 2500
serve: yes
socket: /tmp/navd-test.sock
log-level: debug
camera-timeout-ms: 350
stop-distance: 0.4
slow-distance: 1.2
slow-scale: 0.5
obstacle-clear: 2
front-sonars: [2, 3, 4, 5]
stop-on-stall: false
robot-timeout-ms: 800
max-v: 0.5
max-omega: 1.0
max-accel: 0.2
max-decel: 0.4
vel2: yes
out: /data/teach2
force: true
max-seconds: 600
teach-speed: 0.25
teach_turn_rate: 0.4
joystick: ""
)";

TEST(ConfigTest, DefaultsAreValid) {
  auto c = ResolveNavdConfig({}, {});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->robot, "none");
  EXPECT_EQ(c->socket, kDefaultSocketPath);
  EXPECT_DOUBLE_EQ(c->safety.camera_timeout_s, 0.2);
  EXPECT_EQ(c->log_level, LogLevel::kInfo);
}

TEST(ConfigTest, EveryKeyIsParsed) {
  NavdConfig c;
  ASSERT_TRUE(ApplyConfigText(c, kEveryKey, "navd.yaml").ok())
      << ApplyConfigText(c, kEveryKey, "navd.yaml").ToString();
  EXPECT_EQ(c.robot, "arcos-tcp:127.0.0.1:8101");
  EXPECT_EQ(c.camera, "dir:/data/run1@10");
  EXPECT_DOUBLE_EQ(c.camera_fps, 12.5);
  EXPECT_EQ(c.calibration, "/etc/navd/pike.yaml");
  EXPECT_EQ(c.db, "/var/lib/navd/map.db");
  EXPECT_EQ(c.route, "corridor");
  EXPECT_EQ(c.features, KeyFamily::kLines);
  EXPECT_EQ(c.navigator.law, CombineLaw::kLeastSquares);
  EXPECT_EQ(c.navigator.weights.lines_form, FeatureLawForm::kCentroid);
  EXPECT_TRUE(c.navigator.localization.robust_mi);
  EXPECT_FALSE(c.navigator.localization.robust_mi_initial);
  EXPECT_DOUBLE_EQ(c.navigator.localization.expansion_gain, 0.3);
  EXPECT_DOUBLE_EQ(c.navigator.localization.mi_expansion_gain, 0.2);
  EXPECT_FALSE(c.navigator.localization.mi_place_both_keys);
  EXPECT_FALSE(c.navigator.localization.corner_place);
  EXPECT_DOUBLE_EQ(c.navigator.localization.corner_pair_epipolar_px, 2.5);
  EXPECT_TRUE(c.navigator.localization.predict_key_rotation);
  EXPECT_TRUE(c.navigator.localization.view_key_rotation);
  EXPECT_DOUBLE_EQ(c.navigator.localization.turned_first_track_rad, 0.1);
  EXPECT_DOUBLE_EQ(c.navigator.weighted_turned_first_track_rad, 0.0);
  EXPECT_DOUBLE_EQ(c.navigator.weights.nn_line_cap, 2.0);
  EXPECT_DOUBLE_EQ(c.navigator.weighted_nn_line_cap, 0.0);
  EXPECT_EQ(c.navigator.localization.corner_place_min_corners, 6);
  EXPECT_EQ(c.navigator.localization.place_recover_votes, 4);
  EXPECT_EQ(c.navigator.weights.points_form, FeatureLawForm::kRobust);
  EXPECT_TRUE(c.navigator.least_squares_lead_on_lines_place);
  EXPECT_EQ(c.navigator.weights.least_squares, LeastSquaresWeights::kJacobian);
  EXPECT_FALSE(c.navigator.carry_early_switch);
  EXPECT_TRUE(c.navigator.velocity.feedforward_past_filter);
  EXPECT_FALSE(c.navigator.localization.mi_initial_points);
  EXPECT_DOUBLE_EQ(c.navigator.weighted_expansion_veto, 0.8);
  EXPECT_DOUBLE_EQ(c.navigator.lead_lines_points.fraction, 0.0);
  EXPECT_DOUBLE_EQ(c.navigator.lead_lines_points.aim_m, 0.1);
  EXPECT_DOUBLE_EQ(c.navigator.lead_lines.fraction, 0.25);
  EXPECT_DOUBLE_EQ(c.navigator.lead_lines.aim_m, 0.02);
  EXPECT_DOUBLE_EQ(c.navigator.lead_mi.fraction, 0.25);
  EXPECT_DOUBLE_EQ(c.navigator.lead_mi.aim_m, 0.03);
  EXPECT_DOUBLE_EQ(c.navigator.lead_mi_halfway, 0.2);
  EXPECT_DOUBLE_EQ(c.navigator.velocity.v_cruise, 0.2);
  EXPECT_DOUBLE_EQ(c.navigator.velocity.v_turn, 0.1);
  EXPECT_DOUBLE_EQ(c.navigator.weights.lambda, 0.8);
  EXPECT_DOUBLE_EQ(c.navigator.velocity.max_omega, 0.5);
  EXPECT_DOUBLE_EQ(c.navigator.localization.lost_seconds, 2.0);
  EXPECT_EQ(c.navigator.localization.view_ahead_window, 5);
  EXPECT_DOUBLE_EQ(c.navigator.localization.relocalize_seconds, 4.0);
  EXPECT_DOUBLE_EQ(c.camera_lost_s, 2.5);
  EXPECT_TRUE(c.serve);
  EXPECT_EQ(c.socket, "/tmp/navd-test.sock");
  EXPECT_EQ(c.log_level, LogLevel::kDebug);
  EXPECT_DOUBLE_EQ(c.safety.camera_timeout_s, 0.35);
  EXPECT_DOUBLE_EQ(c.safety.stop_distance_m, 0.4);
  EXPECT_DOUBLE_EQ(c.safety.slow_distance_m, 1.2);
  EXPECT_DOUBLE_EQ(c.safety.slow_min_scale, 0.5);
  EXPECT_DOUBLE_EQ(c.safety.obstacle_clear_s, 2.0);
  EXPECT_EQ(c.safety.front_sonars, (std::vector<int>{2, 3, 4, 5}));
  EXPECT_FALSE(c.safety.stop_on_stall);
  EXPECT_DOUBLE_EQ(c.safety.robot_timeout_s, 0.8);
  EXPECT_DOUBLE_EQ(c.limits.max_v, 0.5);
  EXPECT_DOUBLE_EQ(c.limits.max_omega, 1.0);
  EXPECT_DOUBLE_EQ(c.limits.max_accel, 0.2);
  EXPECT_DOUBLE_EQ(c.limits.max_decel, 0.4);
  EXPECT_TRUE(c.use_vel2);
  EXPECT_EQ(c.out, "/data/teach2");
  EXPECT_TRUE(c.force);
  EXPECT_DOUBLE_EQ(c.max_seconds, 600);
  EXPECT_DOUBLE_EQ(c.teach_speed, 0.25);
  EXPECT_DOUBLE_EQ(c.teach_turn_rate, 0.4);
  EXPECT_EQ(c.joystick, "");
  EXPECT_TRUE(c.Validate().ok());

  // The test file names every key of the table, so a new key without a test fails here.
  for (const ConfigKey& k : NavdConfigKeys()) {
    const std::string dashed = k.name + ":";
    std::string underscored = k.name;
    std::replace(underscored.begin(), underscored.end(), '-', '_');
    const bool found = std::string(kEveryKey).find("\n" + dashed) != std::string::npos ||
                       std::string(kEveryKey).find("\n" + underscored + ":") != std::string::npos;
    EXPECT_TRUE(found) << "key " << k.name << " is not in the every-key test file";
  }
}

TEST(ConfigTest, FormattedConfigReadsBackTheSame) {
  NavdConfig c;
  ASSERT_TRUE(ApplyConfigText(c, kEveryKey, "navd.yaml").ok());
  NavdConfig back;
  const Status s = ApplyConfigText(back, FormatNavdConfig(c), "formatted");
  ASSERT_TRUE(s.ok()) << s.ToString() << "\n" << FormatNavdConfig(c);
  EXPECT_EQ(FormatNavdConfig(back), FormatNavdConfig(c));
  EXPECT_EQ(back.camera, c.camera);
  EXPECT_EQ(back.safety.front_sonars, c.safety.front_sonars);
}

TEST(ConfigTest, ErrorsNameFileAndLine) {
  NavdConfig c;
  Status s = ApplyConfigText(c, "robot: none\n\nstop-distance: near\n", "navd.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "navd.yaml:3: stop-distance: expected a number, got 'near'");
  s = ApplyConfigText(c, "robot: none\nspeeed: 3\n", "navd.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("navd.yaml:2: unknown key 'speeed'"), std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "log-level: loud\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: log-level: expected debug, info, warn or error"),
            std::string::npos);
  s = ApplyConfigText(c, "a: [1, 2\n", "navd.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("navd.yaml:"), std::string::npos);
  EXPECT_NE(s.message().find("not valid YAML"), std::string::npos) << s.message();
  s = ApplyConfigText(c, "- robot\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: expected a mapping"), std::string::npos) << s.message();
  s = ApplyConfigText(c, "robot:\n  kind: arcos\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:2: robot: expected a value"), std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "front-sonars: 3, 9\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: front-sonars: sonar discs are 0..7, got '9'"),
            std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "vel2: maybe\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: vel2: expected true or false"), std::string::npos);
  s = ApplyConfigText(c, "route: r\nfeatures: sift\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:2: features: expected mi, lines or lines+points, got 'sift'"),
            std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "lines-law: median\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: lines-law: expected robust or centroid, got 'median'"), std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "corner-place-min-corners: 2.5\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: corner-place-min-corners: expected a whole number >= 0, got '2.5'"),
            std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "law: fast\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: law: expected weighted or least-squares"),
            std::string::npos)
      << s.message();
  // Navigation values out of range are named by Validate.
  auto bad = ResolveNavdConfig({}, {{"cruise-speed", "0.9"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("cruise-speed"), std::string::npos)
      << bad.status().message();
  bad = ResolveNavdConfig({}, {{"camera-lost-ms", "50"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("camera-lost-ms"), std::string::npos)
      << bad.status().message();
  EXPECT_TRUE(ApplyConfigText(c, "", "empty.yaml").ok());
  EXPECT_TRUE(ApplyConfigText(c, "# only a comment\n", "empty.yaml").ok());
}

TEST(ConfigTest, CommandLineOverridesFileOverDefaults) {
  const fs::path file = fs::path(::testing::TempDir()) / "vmap_navd_override.yaml";
  std::ofstream(file) << "robot: arcos:/dev/ttyS1\nstop-distance: 0.5\nslow-distance: 1.0\ncamera: "
                         "v4l2:/dev/video1\n";
  auto c = ResolveNavdConfig(file, {{"stop-distance", "0.3"}, {"camera_timeout_ms", "500"}});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->robot, "arcos:/dev/ttyS1");            // from the file
  EXPECT_EQ(c->camera, "v4l2:/dev/video1");           // from the file
  EXPECT_DOUBLE_EQ(c->safety.stop_distance_m, 0.3);   // the command line wins
  EXPECT_DOUBLE_EQ(c->safety.slow_distance_m, 1.0);   // from the file
  EXPECT_DOUBLE_EQ(c->safety.camera_timeout_s, 0.5);  // the command line over the default
  EXPECT_DOUBLE_EQ(c->safety.slow_min_scale, 0.25);   // default

  auto bad = ResolveNavdConfig(file, {{"stop-distance", "x"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "--stop-distance: stop-distance: expected a number, got 'x'");
  auto invalid = ResolveNavdConfig(file, {{"slow-distance", "0.1"}});
  ASSERT_FALSE(invalid.ok());
  EXPECT_NE(invalid.status().message().find("slow distance must be at least the stop distance"),
            std::string::npos);
  auto missing = ResolveNavdConfig(fs::path(::testing::TempDir()) / "no-such-navd.yaml", {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no-such-navd.yaml"), std::string::npos);
  fs::remove(file);
}

TEST(ConfigTest, TheExampleFileIsValidAndNamesEveryKey) {
  const fs::path example = fs::path(VMAP_SOURCE_DIR) / "navd" / "navd.example.yaml";
  auto c = ResolveNavdConfig(example, {});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->robot, "arcos:/dev/ttyS0");
  EXPECT_DOUBLE_EQ(c->safety.camera_timeout_s, 0.2);
  std::ifstream in(example);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const ConfigKey& k : NavdConfigKeys()) {
    EXPECT_NE(text.find("\n" + k.name + ":"), std::string::npos)
        << k.name << " is missing from " << example;
  }
}

}  // namespace
}  // namespace vmap
