// navd.yaml: every key parsed, errors with file:line, command line over file over defaults.
#include "libmap/daemon/config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <type_traits>

namespace vmap {
namespace {

namespace fs = std::filesystem;

// Every setting, and a key of each tuning section.
constexpr const char* kEveryKey = R"(# every setting of navd.yaml
robot: arcos-tcp:127.0.0.1:8101
camera: dir:/data/run1@10
camera-fps: 12.5
calibration: /etc/navd/pike.yaml
db: /var/lib/navd/map.db
route: corridor
features: lines
law: least-squares
servo-gain: 0.8
cruise-speed: 0.2
turn-speed: 0.1
servo-max-omega: 0.5
servo-max-omega-rate: 1.2
servo_filter_seconds: 0.2
lost-seconds: 2
relocalize_seconds: 4
camera-lost-ms: 2500
serve: yes
socket: /tmp/navd-test.sock
log-level: debug
max-seconds: 600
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
teach-speed: 0.25
teach_turn_rate: 0.4
joystick: ""
tuning:
  localization:
    robust-mi-initial: no
  switching:
    switch-frames: 3
  place:
    corner-place: off
  progress:
    view-ahead-window: 5
  law:
    lines-form: centroid
    points_form: robust
    least-squares: jacobian
  lines:
    lead-aim-m: 0.02
  lines_points_weighted:
    lead-fraction: 0.6
  lines-points-least-squares:
    carry-early-switch: false
  mi:
    place-gain: 0.2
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
  const Status s = ApplyConfigText(c, kEveryKey, "navd.yaml");
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(c.robot, "arcos-tcp:127.0.0.1:8101");
  EXPECT_EQ(c.camera, "dir:/data/run1@10");
  EXPECT_DOUBLE_EQ(c.camera_fps, 12.5);
  EXPECT_EQ(c.calibration, "/etc/navd/pike.yaml");
  EXPECT_EQ(c.db, "/var/lib/navd/map.db");
  EXPECT_EQ(c.route, "corridor");
  EXPECT_EQ(c.features, KeyFamily::kLines);
  const NavSettings& n = c.navigator.settings;
  EXPECT_EQ(n.law, CombineLaw::kLeastSquares);
  EXPECT_DOUBLE_EQ(n.gain, 0.8);
  EXPECT_DOUBLE_EQ(n.cruise_speed, 0.2);
  EXPECT_DOUBLE_EQ(n.turn_speed, 0.1);
  EXPECT_DOUBLE_EQ(n.max_omega, 0.5);
  EXPECT_DOUBLE_EQ(n.max_omega_rate, 1.2);
  EXPECT_DOUBLE_EQ(n.omega_filter_s, 0.2);
  EXPECT_DOUBLE_EQ(n.lost_seconds, 2.0);
  EXPECT_DOUBLE_EQ(n.relocalize_seconds, 4.0);
  EXPECT_DOUBLE_EQ(c.camera_lost_s, 2.5);
  EXPECT_TRUE(c.serve);
  EXPECT_EQ(c.socket, "/tmp/navd-test.sock");
  EXPECT_EQ(c.log_level, LogLevel::kDebug);
  EXPECT_DOUBLE_EQ(c.max_seconds, 600);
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
  EXPECT_DOUBLE_EQ(c.teach_speed, 0.25);
  EXPECT_DOUBLE_EQ(c.teach_turn_rate, 0.4);
  EXPECT_EQ(c.joystick, "");
  const NavTuning& t = c.navigator.tuning;
  EXPECT_FALSE(t.localization.robust_mi_initial);
  EXPECT_EQ(t.switching.switch_frames, 3);
  EXPECT_FALSE(t.place.corner_place);
  EXPECT_EQ(t.progress.view_ahead_window, 5);
  EXPECT_EQ(t.law.lines_form, FeatureLawForm::kCentroid);
  EXPECT_EQ(t.law.points_form, FeatureLawForm::kRobust);
  EXPECT_EQ(t.law.least_squares, LeastSquaresWeights::kJacobian);
  EXPECT_DOUBLE_EQ(t.lines.lead.aim_m, 0.02);
  EXPECT_DOUBLE_EQ(t.lines_points_weighted.lead.fraction, 0.6);
  EXPECT_FALSE(t.lines_points_least_squares.carry_early_switch);
  EXPECT_DOUBLE_EQ(t.mi.place_gain, 0.2);
  EXPECT_DOUBLE_EQ(t.lines.place_gain, 0.5);  // the other profiles keep theirs
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().ToString();

  // The test file names every setting, so a new setting without a test fails here (the tuning
  // keys are covered one by one below).
  for (const ConfigKey& k : NavdConfigKeys()) {
    if (k.kind != ConfigKeyKind::kSetting) continue;
    std::string underscored = k.name;
    std::replace(underscored.begin(), underscored.end(), '-', '_');
    const std::string text(kEveryKey);
    const bool found = text.find("\n" + k.name + ":") != std::string::npos ||
                       text.find("\n" + underscored + ":") != std::string::npos;
    EXPECT_TRUE(found) << "setting " << k.name << " is not in the every-key test file";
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
  EXPECT_NE(
      s.message().find("navd.yaml:2: features: expected mi, lines or lines+points, got 'sift'"),
      std::string::npos)
      << s.message();
  // The tuning section: enums by name, counts, unknown sections and keys, and its shape.
  s = ApplyConfigText(c, "robot: none\ntuning:\n  law:\n    lines-form: median\n", "navd.yaml");
  EXPECT_EQ(s.message(),
            "navd.yaml:4: tuning.law.lines-form: expected robust or centroid, got 'median'");
  s = ApplyConfigText(c, "tuning:\n  switching:\n    switch-frames: 2.5\n", "navd.yaml");
  EXPECT_EQ(s.message(),
            "navd.yaml:3: tuning.switching.switch-frames: expected a whole number >= 0, got '2.5'");
  s = ApplyConfigText(c, "tuning:\n  switches:\n    switch-frames: 3\n", "navd.yaml");
  EXPECT_NE(
      s.message().find("navd.yaml:2: tuning: unknown section 'switches' (sections: localization, "),
      std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "tuning:\n  switching:\n    switch-frame: 3\n", "navd.yaml");
  EXPECT_NE(s.message().find(
                "navd.yaml:3: tuning.switching: unknown key 'switch-frame' (keys: switch-frames, "),
            std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "tuning: 3\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: tuning: expected a mapping of sections"),
            std::string::npos)
      << s.message();
  s = ApplyConfigText(c, "tuning:\n  law: robust\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:2: tuning.law: expected a mapping of keys"),
            std::string::npos)
      << s.message();
  // A tuning key written as a setting says where it goes.
  s = ApplyConfigText(c, "robot: none\nswitch-frames: 3\n", "navd.yaml");
  EXPECT_EQ(s.message(),
            "navd.yaml:2: switch-frames: a tuning key, not a setting: write tuning: {switching: "
            "{switch-frames: 3}}");
  s = ApplyConfigText(c, "place-gain: 0.4\n", "navd.yaml");
  EXPECT_NE(s.message().find("navd.yaml:1: place-gain: a tuning key, not a setting"),
            std::string::npos);
  EXPECT_NE(s.message().find("lines-points-weighted.place-gain"), std::string::npos) << s.message();
  // Tuning values out of range are named by Validate with their section.
  auto bad_tuning = ResolveNavdConfig({}, {{"tuning.switching.switch-frames", "0"}});
  ASSERT_FALSE(bad_tuning.ok());
  EXPECT_NE(bad_tuning.status().message().find("tuning.switching: switch_frames must be >= 1"),
            std::string::npos)
      << bad_tuning.status().message();
  bad_tuning = ResolveNavdConfig({}, {{"tuning.mi.lead-fraction", "2"}});
  ASSERT_FALSE(bad_tuning.ok());
  EXPECT_NE(bad_tuning.status().message().find("tuning: mi.lead.fraction must be in [0, 1]"),
            std::string::npos)
      << bad_tuning.status().message();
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
                         "v4l2:/dev/video1\ntuning:\n  switching:\n    switch-frames: 3\n"
                         "    min-two-view: 10\n";
  auto tuned = ParseTuningOption("switching.switch_frames=4");
  ASSERT_TRUE(tuned.ok()) << tuned.status().ToString();
  EXPECT_EQ(tuned->first, "tuning.switching.switch-frames");
  EXPECT_EQ(tuned->second, "4");
  auto c =
      ResolveNavdConfig(file, {{"stop-distance", "0.3"}, {"camera_timeout_ms", "500"}, *tuned});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->navigator.tuning.switching.switch_frames, 4);    // the command line wins
  EXPECT_EQ(c->navigator.tuning.switching.min_two_view, 10);    // from the file
  EXPECT_EQ(c->navigator.tuning.switching.min_three_view, 20);  // default
  EXPECT_EQ(c->robot, "arcos:/dev/ttyS1");                      // from the file
  EXPECT_EQ(c->camera, "v4l2:/dev/video1");                     // from the file
  EXPECT_DOUBLE_EQ(c->safety.stop_distance_m, 0.3);             // the command line wins
  EXPECT_DOUBLE_EQ(c->safety.slow_distance_m, 1.0);             // from the file
  EXPECT_DOUBLE_EQ(c->safety.camera_timeout_s, 0.5);            // the command line over the default
  EXPECT_DOUBLE_EQ(c->safety.slow_min_scale, 0.25);             // default

  auto bad = ResolveNavdConfig(file, {{"stop-distance", "x"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "--stop-distance: stop-distance: expected a number, got 'x'");
  bad = ResolveNavdConfig(file, {{"tuning.law.points-form", "median"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(),
            "--tuning: tuning.law.points-form: expected robust or centroid, got 'median'");
  auto invalid = ResolveNavdConfig(file, {{"slow-distance", "0.1"}});
  ASSERT_FALSE(invalid.ok());
  EXPECT_NE(invalid.status().message().find("slow distance must be at least the stop distance"),
            std::string::npos);
  auto missing = ResolveNavdConfig(fs::path(::testing::TempDir()) / "no-such-navd.yaml", {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no-such-navd.yaml"), std::string::npos);
  fs::remove(file);
}

TEST(ConfigTest, TuningOptionsNameTheirKey) {
  EXPECT_TRUE(ParseTuningOption("tuning.lines.nn-line-cap=1").ok());
  auto t = ParseTuningOption("switching.switch-frames");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(
      t.status().message(),
      "expected SECTION.KEY=VALUE (e.g. switching.switch-frames=3), got 'switching.switch-frames'");
  t = ParseTuningOption("switching.nope=1");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("tuning.switching: unknown key 'nope' (keys: switch-frames"),
            std::string::npos)
      << t.status().message();
  t = ParseTuningOption("nowhere.switch-frames=1");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("tuning: unknown section 'nowhere'"), std::string::npos);
}

// The keys of earlier versions: an error with the file and line that names the tuning key each
// became (or says its experiment is gone), in the file and on the command line.
TEST(ConfigTest, OldKeysSayWhereTheyWent) {
  const std::vector<ConfigKey> keys = NavdConfigKeys();
  for (const RetiredConfigKey& r : RetiredNavdConfigKeys()) {
    for (const ConfigKey& k : keys) {
      EXPECT_FALSE(k.kind == ConfigKeyKind::kSetting && k.name == r.name)
          << r.name << " is a setting again";
    }
    NavdConfig c;
    const Status s = ApplyConfigText(c, "robot: none\n" + r.name + ": 1\n", "navd.yaml");
    ASSERT_FALSE(s.ok()) << r.name;
    EXPECT_EQ(s.message().rfind("navd.yaml:2: " + r.name + ": no longer a ", 0), 0u) << s.message();
    for (const std::string& now : r.now) {
      EXPECT_TRUE(ParseTuningOption(now + "=1").ok())
          << r.name << " -> " << now << " is not a tuning key";
      EXPECT_NE(s.message().find(now), std::string::npos) << s.message();
    }
    if (r.now.empty()) {
      EXPECT_NE(s.message().find("removed"), std::string::npos) << s.message();
    }
  }
  NavdConfig c;
  Status s = ApplyConfigText(c, "robot: none\n\nlead-compensation-lines: 0.25\n", "navd.yaml");
  EXPECT_EQ(
      s.message(),
      "navd.yaml:3: lead-compensation-lines: no longer a setting; it is now the tuning key "
      "lines.lead-fraction: write tuning: {lines: {lead-fraction: 0.25}} (on the command line "
      "--tuning lines.lead-fraction=VALUE)");
  s = ApplyConfigText(c, "robust-mi: yes\n", "navd.yaml");
  EXPECT_EQ(s.message(),
            "navd.yaml:1: robust-mi: no longer a key (its experiment was removed); delete it");
  auto bad = ResolveNavdConfig({}, {{"expansion-gain", "0.3"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind(
                "--expansion-gain: expansion-gain: no longer a setting; it is now the "
                "tuning keys lines.place-gain and lines-points-weighted.place-gain and "
                "lines-points-least-squares.place-gain (one per profile)",
                0),
            0u)
      << bad.status().message();
}

// ---- the table against the structs it fills ----

// The leaves (arithmetic and enum members, nested aggregates walked) of an aggregate, by byte
// offset in it: a field of NavTuning or NavSettings without a key is found without a list of them.
struct AnyField {
  template <typename T>
  operator T() const;  // only in unevaluated contexts
};
template <typename T, typename... A>
constexpr size_t FieldCount() {
  if constexpr (requires { T{A{}..., AnyField{}}; }) {
    return FieldCount<T, A..., AnyField>();
  } else {
    return sizeof...(A);
  }
}

struct Leaf {
  size_t offset = 0, size = 0;
  std::string path;  // member indices from the top, "2.4": the 5th member of the 3rd
};

template <typename T>
void AddLeaves(const T& t, const unsigned char* base, const std::string& path,
               std::vector<Leaf>& out) {
  if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
    out.push_back({size_t(reinterpret_cast<const unsigned char*>(&t) - base), sizeof(T), path});
  } else {
    constexpr size_t n = FieldCount<T>();
    static_assert(n >= 1 && n <= 16, "AddLeaves walks aggregates of 1 to 16 members: extend it");
    int i = 0;
    auto each = [&](const auto&... m) {
      ((AddLeaves(m, base, path + (path.empty() ? "" : ".") + std::to_string(i++), out)), ...);
    };
    if constexpr (n == 1) {
      const auto& [a] = t;
      each(a);
    } else if constexpr (n == 2) {
      const auto& [a, b] = t;
      each(a, b);
    } else if constexpr (n == 3) {
      const auto& [a, b, c] = t;
      each(a, b, c);
    } else if constexpr (n == 4) {
      const auto& [a, b, c, d] = t;
      each(a, b, c, d);
    } else if constexpr (n == 5) {
      const auto& [a, b, c, d, e] = t;
      each(a, b, c, d, e);
    } else if constexpr (n == 6) {
      const auto& [a, b, c, d, e, f] = t;
      each(a, b, c, d, e, f);
    } else if constexpr (n == 7) {
      const auto& [a, b, c, d, e, f, g] = t;
      each(a, b, c, d, e, f, g);
    } else if constexpr (n == 8) {
      const auto& [a, b, c, d, e, f, g, h] = t;
      each(a, b, c, d, e, f, g, h);
    } else if constexpr (n == 9) {
      const auto& [a, b, c, d, e, f, g, h, j] = t;
      each(a, b, c, d, e, f, g, h, j);
    } else if constexpr (n == 10) {
      const auto& [a, b, c, d, e, f, g, h, j, k] = t;
      each(a, b, c, d, e, f, g, h, j, k);
    } else if constexpr (n == 11) {
      const auto& [a, b, c, d, e, f, g, h, j, k, l] = t;
      each(a, b, c, d, e, f, g, h, j, k, l);
    } else if constexpr (n == 12) {
      const auto& [a, b, c, d, e, f, g, h, j, k, l, m] = t;
      each(a, b, c, d, e, f, g, h, j, k, l, m);
    } else if constexpr (n == 13) {
      const auto& [a, b, c, d, e, f, g, h, j, k, l, m, o] = t;
      each(a, b, c, d, e, f, g, h, j, k, l, m, o);
    } else if constexpr (n == 14) {
      const auto& [a, b, c, d, e, f, g, h, j, k, l, m, o, p] = t;
      each(a, b, c, d, e, f, g, h, j, k, l, m, o, p);
    } else if constexpr (n == 15) {
      const auto& [a, b, c, d, e, f, g, h, j, k, l, m, o, p, q] = t;
      each(a, b, c, d, e, f, g, h, j, k, l, m, o, p, q);
    } else {
      const auto& [a, b, c, d, e, f, g, h, j, k, l, m, o, p, q, r] = t;
      each(a, b, c, d, e, f, g, h, j, k, l, m, o, p, q, r);
    }
  }
}
template <typename T>
std::vector<Leaf> Leaves(const T& t) {
  std::vector<Leaf> out;
  AddLeaves(t, reinterpret_cast<const unsigned char*>(&t), "", out);
  return out;
}

// The leaves of `a` and `b` whose bytes differ.
template <typename T>
std::vector<size_t> Changed(const T& a, const T& b) {
  const std::vector<Leaf> leaves = Leaves(a);
  std::vector<size_t> changed;
  for (size_t i = 0; i < leaves.size(); ++i) {
    const auto* pa = reinterpret_cast<const unsigned char*>(&a) + leaves[i].offset;
    const auto* pb = reinterpret_cast<const unsigned char*>(&b) + leaves[i].offset;
    if (std::memcmp(pa, pb, leaves[i].size) != 0) changed.push_back(i);
  }
  return changed;
}

// A value of `k` other than its default that `k.set` takes.
std::string NonDefault(const ConfigKey& k) {
  const std::string d = k.Default();
  for (const std::string& c : k.choices) {
    if (c != d) return c;
  }
  if (d == "true") return "false";
  if (d == "false") return "true";
  if (k.name == "front-sonars") return "2,3";
  double x = 0;
  const auto [ptr, ec] = std::from_chars(d.data(), d.data() + d.size(), x);
  if (!d.empty() && ec == std::errc() && ptr == d.data() + d.size()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.15g", x + 1);
    return buf;
  }
  return d + "-other";
}

// Each key, set to a value other than its default, changes its getter, the formatted
// configuration and (tuning and navigation settings) exactly one field of NavTuning or
// NavSettings; every field of both is some key's.
template <typename T>
void ExpectEveryFieldHasOneKey(ConfigKeyKind kind, const std::string& section_prefix,
                               const T& (*part)(const NavdConfig&), const char* type) {
  const NavdConfig defaults;
  const std::vector<Leaf> leaves = Leaves(part(defaults));
  std::vector<std::string> owner(leaves.size());
  for (const ConfigKey& k : NavdConfigKeys()) {
    if (k.kind != kind) continue;
    NavdConfig c;
    const std::string v = NonDefault(k);
    const Status s = k.set(c, v);
    ASSERT_TRUE(s.ok()) << k.Path() << " = " << v << ": " << s.ToString();
    EXPECT_NE(k.get(c), k.Default()) << k.Path();
    EXPECT_NE(FormatNavdConfig(c), FormatNavdConfig(defaults)) << k.Path();
    const std::vector<size_t> changed = Changed(part(defaults), part(c));
    if (kind == ConfigKeyKind::kSetting && changed.empty()) continue;  // a setting outside T
    ASSERT_EQ(changed.size(), 1u) << k.Path() << " sets " << changed.size() << " fields of "
                                  << type;
    std::string& o = owner[changed[0]];
    EXPECT_TRUE(o.empty()) << k.Path() << " and " << o << " set the same field of " << type;
    o = k.Path();
  }
  for (size_t i = 0; i < leaves.size(); ++i) {
    EXPECT_FALSE(owner[i].empty())
        << type << " field " << leaves[i].path << " (byte " << leaves[i].offset << ") has no "
        << section_prefix << "key in NavdConfigKeys()";
  }
}

TEST(ConfigTest, EveryTuningFieldHasOneTuningKey) {
  ExpectEveryFieldHasOneKey<NavTuning>(
      ConfigKeyKind::kTuning, "tuning ",
      +[](const NavdConfig& c) -> const NavTuning& { return c.navigator.tuning; }, "NavTuning");
}

TEST(ConfigTest, EveryNavigationSettingHasOneSetting) {
  ExpectEveryFieldHasOneKey<NavSettings>(
      ConfigKeyKind::kSetting, "",
      +[](const NavdConfig& c) -> const NavSettings& { return c.navigator.settings; },
      "NavSettings");
}

TEST(ConfigTest, EveryKeyReadsBackItsDefault) {
  const NavdConfig defaults;
  for (const ConfigKey& k : NavdConfigKeys()) {
    NavdConfig c;
    ASSERT_TRUE(k.set(c, NonDefault(k)).ok()) << k.Path();
    const Status s = k.set(c, k.Default());
    ASSERT_TRUE(s.ok()) << k.Path() << " = '" << k.Default() << "': " << s.ToString();
    EXPECT_EQ(k.get(c), k.Default()) << k.Path();
    EXPECT_TRUE(Changed(defaults.navigator.tuning, c.navigator.tuning).empty()) << k.Path();
    EXPECT_TRUE(Changed(defaults.navigator.settings, c.navigator.settings).empty()) << k.Path();
    EXPECT_EQ(FormatNavdConfig(c), FormatNavdConfig(defaults)) << k.Path();
  }
}

TEST(ConfigTest, KeysAreUniqueAndInTheirSections) {
  std::set<std::string> paths, sections;
  for (const ConfigSection& s : NavdConfigSections())
    sections.insert(std::to_string(int(s.kind)) + s.name);
  for (const ConfigKey& k : NavdConfigKeys()) {
    EXPECT_TRUE(paths.insert(k.Path()).second) << k.Path() << " twice";
    EXPECT_TRUE(sections.count(std::to_string(int(k.kind)) + k.section))
        << k.Path() << ": no section " << k.section;
    EXPECT_FALSE(k.help.empty()) << k.Path();
    EXPECT_FALSE(k.commands.empty()) << k.Path();
    EXPECT_TRUE(k.set && k.get) << k.Path();
    EXPECT_EQ(k.name.find_first_of("_. "), std::string::npos) << k.Path();
  }
}

// The command line (--KEY VALUE, --tuning SECTION.KEY=VALUE) and navd.yaml set the same value.
TEST(ConfigTest, CommandLineAndFileAgree) {
  const NavdConfig defaults;
  for (const ConfigKey& k : NavdConfigKeys()) {
    const std::string v = NonDefault(k);
    const std::string yaml =
        k.kind == ConfigKeyKind::kSetting
            ? k.name + ": \"" + v + "\"\n"
            : "tuning:\n  " + k.section + ":\n    " + k.name + ": \"" + v + "\"\n";
    NavdConfig from_file;
    Status s = ApplyConfigText(from_file, yaml, "navd.yaml");
    ASSERT_TRUE(s.ok()) << s.ToString();
    NavdConfig from_options;
    if (k.kind == ConfigKeyKind::kSetting) {
      bool on_a_command_line = false;
      for (NavdCommand command : k.commands) {
        for (const ConfigKey& o : CommandLineKeys(command)) on_a_command_line |= o.name == k.name;
      }
      EXPECT_TRUE(on_a_command_line) << k.name;
      s = SetConfigValue(from_options, k.name, k.is_flag ? "true" : v, "--" + k.name);
    } else {
      auto option = ParseTuningOption(k.section + "." + k.name + "=" + v);
      ASSERT_TRUE(option.ok()) << option.status().ToString();
      s = SetConfigValue(from_options, option->first, option->second, "--tuning");
    }
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(FormatNavdConfig(from_options), FormatNavdConfig(from_file)) << k.Path();
    EXPECT_NE(FormatNavdConfig(from_file), FormatNavdConfig(defaults)) << k.Path();
  }
}

// Which command reads what (as navd's commands did before the table).
TEST(ConfigTest, CommandsTakeTheirKeys) {
  auto names = [](NavdCommand command) {
    std::set<std::string> out;
    for (const ConfigKey& k : CommandLineKeys(command)) out.insert(k.name);
    return out;
  };
  const auto run = names(NavdCommand::kRun), replay = names(NavdCommand::kReplay),
             bench = names(NavdCommand::kBenchSim), record = names(NavdCommand::kRecord),
             op = names(NavdCommand::kOperator);
  for (const char* k :
       {"robot", "camera", "db", "route", "features", "law", "servo-gain", "cruise-speed",
        "servo-filter-seconds", "camera-lost-ms", "serve", "socket", "stop-distance", "max-v"})
    EXPECT_TRUE(run.count(k)) << k;
  for (const char* k : {"out", "force", "teach-speed", "teach-turn-rate", "joystick"}) {
    EXPECT_FALSE(run.count(k)) << k;
    EXPECT_TRUE(record.count(k)) << k;
  }
  for (const char* k : {"db", "route", "features", "law", "turn-speed", "lost-seconds"})
    EXPECT_TRUE(replay.count(k)) << k;
  for (const char* k : {"robot", "socket", "stop-distance"}) EXPECT_FALSE(replay.count(k)) << k;
  for (const char* k : {"servo-gain", "cruise-speed", "relocalize-seconds"})
    EXPECT_TRUE(bench.count(k)) << k;
  for (const char* k : {"db", "route", "features", "law", "robot"})
    EXPECT_FALSE(bench.count(k)) << k;
  for (const char* k :
       {"robot", "calibration", "log-level", "stop-distance", "max-v", "vel2", "max-seconds"})
    EXPECT_TRUE(record.count(k)) << k;
  for (const char* k : {"cruise-speed", "law", "db", "socket", "serve"})
    EXPECT_FALSE(record.count(k)) << k;
  EXPECT_EQ(op, std::set<std::string>{"socket"});
  EXPECT_TRUE(TakesTuning(NavdCommand::kRun));
  EXPECT_TRUE(TakesTuning(NavdCommand::kReplay));
  EXPECT_TRUE(TakesTuning(NavdCommand::kBenchSim));
  EXPECT_FALSE(TakesTuning(NavdCommand::kRecord));
  EXPECT_FALSE(TakesTuning(NavdCommand::kOperator));
}

// ---- the generated files ----

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

constexpr const char* kRegenerate =
    "; regenerate it: cmake --build BUILD --target navd-config-docs";

TEST(ConfigTest, TheExampleFileIsGenerated) {
  const fs::path example = fs::path(VMAP_SOURCE_DIR) / "navd" / "navd.example.yaml";
  ASSERT_TRUE(fs::exists(example)) << example;
  const std::string text = Slurp(example);
  EXPECT_EQ(text, NavdConfigExample())
      << example << " is not `navd config --example`" << kRegenerate;
  const NavdConfig defaults;
  auto c = ResolveNavdConfig(example, {});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(FormatNavdConfig(*c), FormatNavdConfig(defaults));
  // Its tuning section, uncommented, is valid and holds the defaults too.
  const std::string generated = NavdConfigExample();
  const size_t at = generated.find("\n# tuning:\n");
  ASSERT_NE(at, std::string::npos);
  std::string uncommented = generated.substr(0, at + 1);
  std::istringstream rest(generated.substr(at + 1));
  int tuning_keys = 0;
  for (std::string line; std::getline(rest, line);) {
    ASSERT_EQ(line.rfind("# ", 0), 0u) << line;
    uncommented += line.substr(2) + "\n";
    tuning_keys += line.find("# ", 2) == std::string::npos && line.back() != ':';
  }
  NavdConfig tuned;
  const Status s = ApplyConfigText(tuned, uncommented, "uncommented");
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(FormatNavdConfig(tuned), FormatNavdConfig(defaults));
  int expected = 0;
  for (const ConfigKey& k : NavdConfigKeys()) expected += k.kind == ConfigKeyKind::kTuning;
  EXPECT_EQ(tuning_keys, expected);
}

TEST(ConfigTest, TheReferenceInTheDocsIsGenerated) {
  const fs::path doc = fs::path(VMAP_SOURCE_DIR) / "docs" / "configuration.md";
  ASSERT_TRUE(fs::exists(doc)) << doc;
  const std::string text = Slurp(doc);
  const std::string begin = "<!-- BEGIN CONFIG KEYS -->\n", end = "<!-- END CONFIG KEYS -->";
  const size_t b = text.find(begin);
  ASSERT_NE(b, std::string::npos) << doc << " has no " << begin;
  const size_t e = text.find(end, b);
  ASSERT_NE(e, std::string::npos) << doc << " has no " << end;
  EXPECT_EQ(text.substr(b + begin.size(), e - b - begin.size()), NavdConfigReference())
      << "the keys in " << doc << " are not `navd config --reference`" << kRegenerate;
  // Every key is in its table.
  const std::string reference = NavdConfigReference();
  for (const ConfigKey& k : NavdConfigKeys()) {
    EXPECT_NE(reference.find("| `" + k.name + "` | "), std::string::npos) << k.Path();
  }
  for (const ConfigSection& s : NavdConfigSections()) {
    EXPECT_NE(reference.find(s.title), std::string::npos) << s.name;
  }
}

}  // namespace
}  // namespace vmap
