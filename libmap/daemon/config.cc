#include "libmap/daemon/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>

#include "libmap/core/files.h"

namespace vmap {
namespace {

constexpr const char* kTuning = "tuning";

std::string Normalize(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

std::string Join(const std::vector<std::string>& names, const std::string& sep = ", ") {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : sep) + n;
  return s;
}

std::string Location(const std::string& origin, const YAML::Mark& mark) {
  return origin + ":" + std::to_string(mark.line + 1);
}

// "switching.switch-frames": how a tuning key is named after `tuning.` and after --tuning.
std::string TuningName(const ConfigKey& k) { return k.section + "." + k.name; }

const ConfigKey* FindSetting(const std::vector<ConfigKey>& keys, const std::string& name) {
  for (const ConfigKey& k : keys) {
    if (k.kind == ConfigKeyKind::kSetting && k.name == name) return &k;
  }
  return nullptr;
}

const ConfigKey* FindTuning(const std::vector<ConfigKey>& keys, const std::string& section,
                            const std::string& name) {
  for (const ConfigKey& k : keys) {
    if (k.kind == ConfigKeyKind::kTuning && k.section == section && k.name == name) return &k;
  }
  return nullptr;
}

std::vector<std::string> TuningSections() {
  std::vector<std::string> names;
  for (const ConfigSection& s : NavdConfigSections()) {
    if (s.kind == ConfigKeyKind::kTuning) names.push_back(s.name);
  }
  return names;
}

bool IsTuningSection(const std::string& name) {
  const std::vector<std::string> names = TuningSections();
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::vector<std::string> KeysOfSection(const std::vector<ConfigKey>& keys, ConfigKeyKind kind,
                                       const std::string& section = "") {
  std::vector<std::string> names;
  for (const ConfigKey& k : keys) {
    if (k.kind == kind && (section.empty() || k.section == section)) names.push_back(k.name);
  }
  return names;
}

// `tuning: {lines: {place-gain: 0.3}}` for the tuning keys `paths` ("lines.place-gain").
std::string TuningYaml(const std::vector<std::string>& paths, const std::string& value) {
  std::string s;
  for (const std::string& p : paths) {
    const size_t dot = p.find('.');
    s += (s.empty() ? "" : ", ") + p.substr(0, dot) + ": {" + p.substr(dot + 1) + ": " +
         (value.empty() ? "VALUE" : value) + "}";
  }
  return "tuning: {" + s + "}";
}

// The error for a top-level key that is not a setting: an old key says where it went, a tuning
// key written at the top says how to nest it.
Status UnknownSetting(const std::vector<ConfigKey>& keys, const std::string& origin,
                      const std::string& key, const std::string& value) {
  const std::string name = Normalize(key);
  for (const RetiredConfigKey& r : RetiredNavdConfigKeys()) {
    if (r.name != name) continue;
    if (r.now.empty()) {
      return InvalidArgument(origin + ": " + name +
                             ": no longer a key (its experiment was removed); delete it");
    }
    return InvalidArgument(
        origin + ": " + name + ": no longer a setting; it is now the tuning key" +
        (r.now.size() > 1 ? "s " : " ") + Join(r.now, " and ") +
        (r.now.size() > 1 ? " (one per profile)" : "") + ": write " + TuningYaml(r.now, value) +
        " (on the command line --tuning " + r.now.front() + "=VALUE)");
  }
  std::vector<std::string> tuned;
  for (const ConfigKey& k : keys) {
    if (k.kind == ConfigKeyKind::kTuning && k.name == name) tuned.push_back(TuningName(k));
  }
  if (!tuned.empty()) {
    return InvalidArgument(origin + ": " + name + ": a tuning key, not a setting: write " +
                           TuningYaml({tuned.front()}, value) +
                           (tuned.size() > 1 ? " (sections: " + Join(tuned) + ")" : ""));
  }
  return InvalidArgument(origin + ": unknown key '" + key + "' (keys: " +
                         Join(KeysOfSection(keys, ConfigKeyKind::kSetting)) + ", " + kTuning + ")");
}

// A tuning key by section and name; the error lists what is there.
// `origin` may be empty (the message is then the key's alone).
StatusOr<const ConfigKey*> LookUpTuning(const std::vector<ConfigKey>& keys,
                                        const std::string& origin, const std::string& section,
                                        const std::string& name) {
  const std::string at = origin.empty() ? "" : origin + ": ";
  if (!IsTuningSection(section)) {
    return InvalidArgument(at + kTuning + ": unknown section '" + section +
                           "' (sections: " + Join(TuningSections()) + ")");
  }
  const ConfigKey* k = FindTuning(keys, section, name);
  if (k == nullptr) {
    return InvalidArgument(at + kTuning + "." + section + ": unknown key '" + name + "' (keys: " +
                           Join(KeysOfSection(keys, ConfigKeyKind::kTuning, section)) + ")");
  }
  return k;
}

Status Set(const ConfigKey& k, NavdConfig& config, const std::string& value,
           const std::string& origin) {
  const Status s = k.set(config, value);
  if (!s.ok()) return InvalidArgument(origin + ": " + k.Path() + ": " + s.message());
  return Status::Ok();
}

// A scalar value of `key`, or a list of scalars joined by commas (front-sonars); "" for null.
StatusOr<std::string> ScalarValue(const YAML::Node& node, const std::string& key,
                                  const std::string& origin) {
  if (node.IsScalar()) return node.Scalar();
  if (node.IsNull()) return std::string();
  if (node.IsSequence()) {
    std::string value;
    for (const auto& e : node) {
      if (!e.IsScalar()) {
        return InvalidArgument(Location(origin, e.Mark()) + ": " + key +
                               ": nested lists are not allowed");
      }
      value += (value.empty() ? "" : ",") + e.Scalar();
    }
    return value;
  }
  return InvalidArgument(Location(origin, node.Mark()) + ": " + key +
                         ": expected a value, got a mapping");
}

// The `tuning:` mapping: sections, each a mapping of its keys to scalars.
Status ApplyTuning(NavdConfig& config, const std::vector<ConfigKey>& keys, const YAML::Node& node,
                   const std::string& origin) {
  if (node.IsNull()) return Status::Ok();
  if (!node.IsMap()) {
    return InvalidArgument(Location(origin, node.Mark()) + ": " + kTuning +
                           ": expected a mapping of sections, e.g. tuning: {switching: "
                           "{switch-frames: 2}}");
  }
  for (const auto& section : node) {
    const std::string where = Location(origin, section.first.Mark());
    if (!section.first.IsScalar()) return InvalidArgument(where + ": sections must be names");
    const std::string name = Normalize(section.first.Scalar());
    if (!IsTuningSection(name)) {
      return InvalidArgument(where + ": " + kTuning + ": unknown section '" +
                             section.first.Scalar() + "' (sections: " + Join(TuningSections()) +
                             ")");
    }
    if (section.second.IsNull()) continue;
    if (!section.second.IsMap()) {
      return InvalidArgument(Location(origin, section.second.Mark()) + ": " + kTuning + "." + name +
                             ": expected a mapping of keys to values");
    }
    for (const auto& item : section.second) {
      const std::string at = Location(origin, item.first.Mark());
      if (!item.first.IsScalar()) return InvalidArgument(at + ": keys must be names");
      VMAP_ASSIGN_OR_RETURN(const ConfigKey* k,
                            LookUpTuning(keys, at, name, Normalize(item.first.Scalar())));
      if (!item.second.IsScalar() && !item.second.IsNull()) {
        return InvalidArgument(Location(origin, item.second.Mark()) + ": " + k->Path() +
                               ": expected a value");
      }
      VMAP_RETURN_IF_ERROR(Set(*k, config, item.second.IsNull() ? "" : item.second.Scalar(),
                               Location(origin, item.second.Mark())));
    }
  }
  return Status::Ok();
}

// A value in YAML: quoted where it would not read back as the same scalar.
std::string Quoted(const std::string& v) {
  const bool quote = v.empty() || v.find_first_of(":#@{}[],&*!|>'\"%`") != std::string::npos;
  return quote ? "\"" + v + "\"" : v;
}

// `text` as comment lines of at most 100 columns, each starting with `prefix`.
std::string Comment(const std::string& text, const std::string& prefix) {
  constexpr size_t kWidth = 100;
  std::string out, line;
  size_t i = 0;
  while (i < text.size()) {
    size_t end = text.find(' ', i);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(i, end - i);
    if (!line.empty() && prefix.size() + line.size() + 1 + word.size() > kWidth) {
      out += prefix + line + "\n";
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
    i = end + 1;
  }
  if (!line.empty()) out += prefix + line + "\n";
  return out;
}

std::string Heading(const std::string& title) {
  std::string s = "# --- " + title + " ";
  if (s.size() < 100) s += std::string(100 - s.size(), '-');
  return s + "\n";
}

// navd.yaml text: the settings under headings, then the tuning sections; `comment_tuning` puts
// "# " before every line of the tuning part (the example file).
std::string Format(const NavdConfig& config, bool comment_tuning) {
  const std::vector<ConfigKey> keys = NavdConfigKeys();
  std::string out;
  bool tuning_started = false;
  const std::string t = comment_tuning ? "# " : "";
  for (const ConfigSection& section : NavdConfigSections()) {
    if (section.kind == ConfigKeyKind::kSetting) {
      if (!out.empty()) out += "\n";
      out += Heading(section.title);
      for (const ConfigKey& k : keys) {
        if (k.kind != ConfigKeyKind::kSetting || k.section != section.name) continue;
        out += Comment(k.help, "# ") + k.name + ": " + Quoted(k.get(config)) + "\n";
      }
      continue;
    }
    if (!tuning_started) {
      tuning_started = true;
      out += "\n";
      out += Heading("tuning (navd run, replay, bench-sim)");
      out += Comment(
          "The method's tuned constants, by section (docs/configuration.md lists them; "
          "docs/navigation-journal.md says why each has its value). On the command line: "
          "--tuning SECTION.KEY=VALUE." +
              std::string(comment_tuning ? " Uncomment `tuning:`, a section and a key to change it."
                                         : ""),
          "# ");
      out += t + kTuning + ":\n";
    }
    out += t + "  # " + section.title + "\n";
    out += t + "  " + section.name + ":\n";
    for (const ConfigKey& k : keys) {
      if (k.kind != ConfigKeyKind::kTuning || k.section != section.name) continue;
      out +=
          Comment(k.help, t + "    # ") + t + "    " + k.name + ": " + Quoted(k.get(config)) + "\n";
    }
  }
  return out;
}

// A markdown table cell: no line breaks, '|' escaped.
std::string Cell(const std::string& text) {
  std::string s;
  for (char c : text) s += c == '|' ? std::string("\\|") : std::string(1, c);
  return s;
}

std::string Commands(const ConfigKey& k) {
  std::vector<std::string> names;
  for (NavdCommand c : k.commands) names.push_back(NavdCommandName(c));
  return Join(names);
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

std::string ConfigKey::Path() const {
  return kind == ConfigKeyKind::kSetting ? name : std::string(kTuning) + "." + section + "." + name;
}

std::string ConfigKey::Default() const {
  const NavdConfig defaults;
  return get(defaults);
}

bool ConfigKey::UsedBy(NavdCommand command) const {
  return std::find(commands.begin(), commands.end(), command) != commands.end();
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
  const NavSettings& nav = navigator.settings;
  if (const Status s = nav.Validate(); !s.ok()) return bad("navigation", s.message());
  // The tuning's messages name the fields; the section says where they are.
  const NavTuning& t = navigator.tuning;
  const std::pair<const char*, Status> sections[] = {
      {"localization", t.localization.Validate()},
      {"switching", t.switching.Validate()},
      {"place", t.place.Validate()},
      {"progress", t.progress.Validate()},
      {"law", t.law.Validate()},
  };
  for (const auto& [name, s] : sections) {
    if (!s.ok()) return bad(std::string(kTuning) + "." + name, s.message());
  }
  const std::pair<const char*, const NavProfile*> profiles[] = {
      {"lines", &t.lines},
      {"lines-points-weighted", &t.lines_points_weighted},
      {"lines-points-least-squares", &t.lines_points_least_squares},
      {"mi", &t.mi},
  };
  for (const auto& [name, profile] : profiles) {
    if (const Status s = profile->Validate(name); !s.ok()) return bad(kTuning, s.message());
  }
  if (const Status s = navigator.Validate(); !s.ok()) return bad("navigation", s.message());
  if (!(nav.cruise_speed > 0)) return bad("cruise-speed", "must be positive");
  if (nav.cruise_speed > limits.max_v) return bad("cruise-speed", "must not exceed max-v");
  if (nav.max_omega > limits.max_omega) return bad("servo-max-omega", "must not exceed max-omega");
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

std::vector<ConfigKey> CommandLineKeys(NavdCommand command) {
  std::vector<ConfigKey> keys;
  for (ConfigKey& k : NavdConfigKeys()) {
    if (k.kind == ConfigKeyKind::kSetting && k.UsedBy(command)) keys.push_back(std::move(k));
  }
  return keys;
}

bool TakesTuning(NavdCommand command) {
  for (const ConfigKey& k : NavdConfigKeys()) {
    if (k.kind == ConfigKeyKind::kTuning && k.UsedBy(command)) return true;
  }
  return false;
}

StatusOr<std::pair<std::string, std::string>> ParseTuningOption(const std::string& text) {
  const size_t eq = text.find('=');
  std::string path = Normalize(text.substr(0, eq));
  if (path.rfind(std::string(kTuning) + ".", 0) == 0)
    path = path.substr(std::string(kTuning).size() + 1);
  const size_t dot = path.find('.');
  if (eq == std::string::npos || dot == std::string::npos) {
    return InvalidArgument("expected SECTION.KEY=VALUE (e.g. switching.switch-frames=3), got '" +
                           text + "'");
  }
  const std::vector<ConfigKey> keys = NavdConfigKeys();
  VMAP_ASSIGN_OR_RETURN(const ConfigKey* k,
                        LookUpTuning(keys, "", path.substr(0, dot), path.substr(dot + 1)));
  return std::make_pair(k->Path(), text.substr(eq + 1));
}

Status SetConfigValue(NavdConfig& config, const std::string& key, const std::string& value,
                      const std::string& origin) {
  const std::vector<ConfigKey> keys = NavdConfigKeys();
  const std::string name = Normalize(key);
  const std::string tuning = std::string(kTuning) + ".";
  if (name.rfind(tuning, 0) == 0) {
    const std::string rest = name.substr(tuning.size());
    const size_t dot = rest.find('.');
    VMAP_ASSIGN_OR_RETURN(const ConfigKey* k,
                          LookUpTuning(keys, origin, rest.substr(0, dot),
                                       dot == std::string::npos ? "" : rest.substr(dot + 1)));
    return Set(*k, config, value, origin);
  }
  const ConfigKey* k = FindSetting(keys, name);
  if (k == nullptr) return UnknownSetting(keys, origin, key, value);
  return Set(*k, config, value, origin);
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
    if (Normalize(key) == kTuning) {
      VMAP_RETURN_IF_ERROR(ApplyTuning(config, keys, item.second, origin));
      continue;
    }
    const ConfigKey* k = FindSetting(keys, Normalize(key));
    if (k == nullptr) {
      return UnknownSetting(keys, where, key,
                            item.second.IsScalar() ? item.second.Scalar() : std::string());
    }
    VMAP_ASSIGN_OR_RETURN(std::string value, ScalarValue(item.second, k->name, origin));
    VMAP_RETURN_IF_ERROR(Set(*k, config, value, Location(origin, item.second.Mark())));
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
    const std::string name = Normalize(key);
    const bool tuning = name.rfind(std::string(kTuning) + ".", 0) == 0;
    VMAP_RETURN_IF_ERROR(SetConfigValue(config, key, value, tuning ? "--tuning" : "--" + name));
  }
  if (const Status s = config.Validate(); !s.ok()) {
    return InvalidArgument("configuration" +
                           std::string(file.empty() ? "" : " (" + file.string() + ")") + ": " +
                           s.message());
  }
  return config;
}

std::string FormatNavdConfig(const NavdConfig& config) { return Format(config, false); }

std::string NavdConfigExample() {
  const NavdConfig defaults;
  return "# navd.yaml: the configuration of navd on the robot (install as /etc/navd/navd.yaml, "
         "then\n"
         "# edit it). Generated with its defaults by `navd config --example` from the key table "
         "in\n"
         "# libmap/daemon/config_keys.cc; docs/configuration.md lists every key. Every setting is "
         "also\n"
         "# a command-line option of the same name (--camera-timeout-ms 300) of the commands that "
         "read\n"
         "# it, and the command line wins over this file. Keys may be written with '-' or '_'. "
         "Unknown\n"
         "# keys are errors.\n\n" +
         Format(defaults, true);
}

std::string NavdConfigReference() {
  const std::vector<ConfigKey> keys = NavdConfigKeys();
  std::string out =
      "\n<!-- Generated by `navd config --reference` from the key table in "
      "libmap/daemon/config_keys.cc: edit the table, then build the target navd-config-docs. "
      "-->\n\n"
      "## Settings\n\n"
      "A setting is a top-level key of navd.yaml (`cruise-speed: 0.15`; `cruise_speed` is the same "
      "key) and the option `--KEY VALUE` of the commands listed beside it (`--serve` and `--force` "
      "take no value). The command line wins over the file (`--config navd.yaml`), the file over "
      "the defaults, which are those of `navd/navd.example.yaml`. Distances are in metres, times "
      "in "
      "seconds unless the key ends in `-ms`, angles in radians. Keys of earlier versions are "
      "errors "
      "that say where they went.\n";
  bool tuning_started = false;
  for (const ConfigSection& section : NavdConfigSections()) {
    const bool tuning = section.kind == ConfigKeyKind::kTuning;
    if (tuning && !tuning_started) {
      tuning_started = true;
      out +=
          "\n## Tuning\n\n"
          "The method's tuned constants (NavTuning, libmap/navigation/nav_options.h; why each has "
          "its value: docs/navigation-journal.md). They are read by navd run, replay and "
          "bench-sim, "
          "only from a `tuning:` section of navd.yaml, nested by section, and on the command line "
          "from `--tuning SECTION.KEY=VALUE` (repeatable, e.g. `--tuning "
          "switching.switch-frames=3`):\n\n"
          "```yaml\n"
          "tuning:\n"
          "  switching:\n"
          "    switch-frames: 3\n"
          "  lines-points-weighted:\n"
          "    lead-fraction: 0.75\n"
          "```\n\n"
          "The profiles (lines, lines-points-weighted, lines-points-least-squares, mi) hold the "
          "same "
          "keys, one set per feature family and law; the route's family and the law pick one.\n";
    }
    out += "\n### " + (tuning ? "`tuning." + section.name + "`: " : std::string()) + section.title +
           "\n\n";
    if (!section.about.empty()) out += section.about + "\n\n";
    out += tuning ? "| key | default | meaning |\n|---|---|---|\n"
                  : "| key | default | commands | meaning |\n|---|---|---|---|\n";
    for (const ConfigKey& k : keys) {
      if (k.kind != section.kind || k.section != section.name) continue;
      const std::string d = k.Default();
      out += "| `" + k.name + "` | " + (d.empty() ? "\"\"" : "`" + d + "`") + " | " +
             (tuning ? "" : Commands(k) + " | ") + Cell(k.help) + " |\n";
    }
  }
  return out + "\n";
}

}  // namespace vmap
