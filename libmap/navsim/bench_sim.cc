// Teach maps for repeat runs and the `navd bench-sim` table.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <map>
#include <mutex>
#include <thread>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/mapping/select_keys.h"
#include "libmap/navsim/navsim.h"
#include "libmap/ops/import.h"
#include "libmap/sim/record.h"
#include "libmap/sim/world.h"

namespace vmap::navsim {
namespace {

namespace fs = std::filesystem;

std::string MapFileName(KeyFamily f) {
  std::string name = KeyFamilyName(f);
  for (char& c : name) {
    if (c == '+') c = '_';
  }
  return name + ".db";
}

struct BenchLaw {
  KeyFamily family;
  CombineLaw law;
};

constexpr BenchLaw kBenchLaws[] = {{KeyFamily::kLines, CombineLaw::kWeighted},
                                   {KeyFamily::kLinesPoints, CombineLaw::kWeighted},
                                   {KeyFamily::kLinesPoints, CombineLaw::kLeastSquares},
                                   {KeyFamily::kMi, CombineLaw::kWeighted}};

// The law column: only lines+points combines two laws.
std::string LawLabel(const BenchLaw& l) { return l.family == KeyFamily::kLinesPoints ? CombineLawName(l.law) : "-"; }

std::string TableText(const nlohmann::json& rows, const nlohmann::json& families) {
  std::ostringstream out;
  char buf[360];
  std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %7s %5s %4s %5s %-7s %8s %8s %-4s %9s %6s %8s  %s\n", "world",
                "family", "law", "start_m", "light", "occl", "seed", "result", "lat_p95", "lat_max", "goal",
                "place_p95", "keysw", "ms_med", "failure");
  out << buf;
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %7.2f %5.2f %4s %5llu %-7s %8.3f %8.3f %-4s %9.3f %6d %8.1f  %s\n",
                  r["world"].get<std::string>().c_str(), r["family"].get<std::string>().c_str(),
                  r["law"].get<std::string>().c_str(), r["start_m"].get<double>(), r["light"].get<double>(),
                  r["occluders"].get<bool>() ? "on" : "off", static_cast<unsigned long long>(r["seed"].get<uint64_t>()),
                  r["success"].get<bool>() ? "ok" : "FAIL", r["lateral_p95_m"].get<double>(),
                  r["lateral_max_m"].get<double>(), r["within_goal"].get<bool>() ? "ok" : "over",
                  r["place_p95_m"].get<double>(), r["key_switches"].get<int>(), r["processing_ms_median"].get<double>(),
                  r["failure"].get<std::string>().c_str());
    out << buf;
  }
  int ok = 0, within = 0;
  for (const auto& r : rows) {
    ok += r["success"].get<bool>();
    within += r["within_goal"].get<bool>();
  }
  out << ok << " of " << rows.size() << " runs succeeded; " << within << " of " << rows.size()
      << " within the lateral goal (p95 5 cm lines families, 10 cm MI)\n";
  if (rows.size() > families.size()) {
    out << "\n";
    std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %5s %5s %6s %11s %10s\n", "world", "family", "law", "runs", "ok",
                  "within", "p95_median", "p95_worst");
    out << buf;
    for (const auto& f : families) {
      std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %5d %5d %6d %11.3f %10.3f\n",
                    f["world"].get<std::string>().c_str(), f["family"].get<std::string>().c_str(),
                    f["law"].get<std::string>().c_str(), f["runs"].get<int>(), f["succeeded"].get<int>(),
                    f["within_goal"].get<int>(), f["lateral_p95_median_m"].get<double>(),
                    f["lateral_p95_max_m"].get<double>());
      out << buf;
    }
  }
  return out.str();
}

// The median of `v` (0 when empty).
double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// One summary per (world, family, law) over its rows (consecutive in `rows`).
nlohmann::json FamilySummaries(const nlohmann::json& rows) {
  nlohmann::json out = nlohmann::json::array();
  size_t i = 0;
  while (i < rows.size()) {
    size_t j = i;
    std::vector<double> p95;
    int ok = 0, within = 0;
    while (j < rows.size() && rows[j]["world"] == rows[i]["world"] && rows[j]["family"] == rows[i]["family"] &&
           rows[j]["law"] == rows[i]["law"]) {
      p95.push_back(rows[j]["lateral_p95_m"].get<double>());
      ok += rows[j]["success"].get<bool>();
      within += rows[j]["within_goal"].get<bool>();
      ++j;
    }
    std::sort(p95.begin(), p95.end());
    const size_t n = p95.size();
    const double median = Median(p95);
    out.push_back({{"world", rows[i]["world"]},
                   {"family", rows[i]["family"]},
                   {"law", rows[i]["law"]},
                   {"runs", int(n)},
                   {"succeeded", ok},
                   {"within_goal", within},
                   {"lateral_p95_median_m", median},
                   {"lateral_p95_max_m", p95.back()}});
    i = j;
  }
  return out;
}

// SHA-256 of a file's bytes; empty when it cannot be read (then no stamp matches).
std::string FileHash(const fs::path& file) {
  auto bytes = ReadFileBytes(file);
  return bytes.ok() ? Sha256Hex(*bytes) : std::string();
}

// What a world's teach maps were made from: equal stamps, equal maps.
nlohmann::json TeachSettings(const TeachMapsOptions& o) {
  nlohmann::json families = nlohmann::json::array();
  for (KeyFamily f : o.families) families.push_back(KeyFamilyName(f));
  return {{"world_file_hash", FileHash(o.world_file)}, {"path", o.path_name}, {"fps", o.fps},
          {"speed", o.speed}, {"max_seconds", o.max_seconds}, {"map_frames", o.map_frames},
          {"seed", o.seed}, {"reference_frames", o.reference_frames}, {"families", families}};
}

constexpr const char* kTeachStamp = "teach.json";

// The teach maps an earlier bench left in o.out_dir, when its stamp matches `o` and every file
// is there; nullopt otherwise.
std::optional<TeachMaps> ReusableTeachMaps(const TeachMapsOptions& o) {
  std::ifstream in(o.out_dir / kTeachStamp);
  if (!in) return std::nullopt;
  const nlohmann::json stamp = nlohmann::json::parse(in, nullptr, false);
  if (stamp.is_discarded() || !stamp.is_object() || stamp.value("settings", nlohmann::json()) != TeachSettings(o))
    return std::nullopt;
  TeachMaps out;
  out.recording = o.out_dir / "rec";
  if (!fs::exists(out.recording / "groundtruth.csv")) return std::nullopt;
  try {  // a stamp edited by hand may hold the wrong types: then it is not reused
    const nlohmann::json keys = stamp.value("key_images", nlohmann::json::object());
    for (KeyFamily family : o.families) {
      TeachMap m;
      m.family = family;
      m.map = o.out_dir / MapFileName(family);
      if (!fs::exists(m.map) || !keys.is_object() || !keys.contains(KeyFamilyName(family))) return std::nullopt;
      m.key_images = keys[KeyFamilyName(family)].get<int64_t>();
      out.maps.push_back(m);
    }
    out.frames = stamp.value("frames", int64_t{0});
    out.path_length_m = stamp.value("length_m", 0.0);
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
  if (out.frames <= 0 || !(out.path_length_m > 0)) return std::nullopt;
  return out;
}

Status WriteTeachStamp(const TeachMapsOptions& o, const TeachMaps& maps) {
  nlohmann::json keys = nlohmann::json::object();
  for (const auto& m : maps.maps) keys[KeyFamilyName(m.family)] = m.key_images;
  const nlohmann::json stamp = {{"settings", TeachSettings(o)}, {"frames", maps.frames},
                                {"length_m", maps.path_length_m}, {"key_images", keys}};
  const fs::path file = o.out_dir / kTeachStamp, tmp = o.out_dir / (std::string(kTeachStamp) + ".tmp");
  {
    std::ofstream out(tmp);
    out << stamp.dump(2) << "\n";
    if (!out) return IoError(tmp.string() + ": cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) return IoError(file.string() + ": cannot write: " + ec.message());
  return Status::Ok();
}

}  // namespace

Status TeachMapsOptions::Validate() const {
  if (world_file.empty()) return InvalidArgument("teach maps: a world file is required");
  if (out_dir.empty()) return InvalidArgument("teach maps: an output folder is required");
  if (families.empty()) return InvalidArgument("teach maps: no feature family");
  if (!(max_seconds >= 0)) return InvalidArgument("teach maps: max seconds must be >= 0");
  if (map_frames < 0) return InvalidArgument("teach maps: map frames must be >= 0");
  return Status::Ok();
}

const TeachMap* TeachMaps::Find(KeyFamily family) const {
  for (const auto& m : maps) {
    if (m.family == family) return &m;
  }
  return nullptr;
}

StatusOr<TeachMaps> RecordTeachMaps(const TeachMapsOptions& o, const std::atomic<bool>* cancel) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) return IoError(o.out_dir.string() + ": cannot create: " + ec.message());
  TeachMaps out;
  out.recording = o.out_dir / "rec";
  sim::RecordSimOptions rec;
  rec.world_file = o.world_file;
  rec.path_name = o.path_name;
  rec.out_dir = out.recording;
  rec.fps = o.fps;
  rec.speed = o.speed;
  rec.seed = o.seed;
  rec.max_seconds = o.max_seconds;
  rec.overwrite = true;
  VMAP_ASSIGN_OR_RETURN(auto recorded, sim::RunRecordSim(rec, {}, cancel));
  out.frames = recorded.frames;
  out.path_length_m = recorded.distance;
  for (KeyFamily family : o.families) {
    TeachMap m;
    m.family = family;
    m.map = o.out_dir / MapFileName(family);
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(m.map.string() + suffix, ec);
    ImportOptions io;
    io.map_path = m.map;
    io.name = "teach";
    io.images_dir = out.recording / "frames";
    io.odometry_file = out.recording / "odometry.csv";
    io.camera_file = out.recording / "camera.yaml";
    io.reference = o.reference_frames;
    io.max_frames = o.map_frames;
    VMAP_RETURN_IF_ERROR(RunImport(io, {}, cancel).status());
    SelectKeysOptions so;
    so.map_path = m.map;
    so.sequence = "teach";
    so.family = family;
    so.thresholds = o.thresholds;
    VMAP_ASSIGN_OR_RETURN(auto selected, RunSelectKeys(so, {}, cancel));
    m.key_images = int64_t(selected.key_frames.size());
    out.maps.push_back(m);
  }
  return out;
}

double LateralGoalM(KeyFamily family) { return family == KeyFamily::kMi ? 0.10 : 0.05; }

Status BenchSimOptions::Validate() const {
  if (work_dir.empty()) return InvalidArgument("bench-sim: a work folder is required");
  if (worlds.empty()) return InvalidArgument("bench-sim: no world");
  if (!(fps > 0 && fps <= 100)) return InvalidArgument("bench-sim: fps must be in (0, 100]");
  for (double f : start_fractions) {
    if (!(f >= 0 && f < 1)) return InvalidArgument("bench-sim: start fractions must be in [0, 1)");
  }
  for (const auto& c : conditions) {
    if (!(c.light_gain > 0)) return InvalidArgument("bench-sim: light gains must be positive");
  }
  if (start_fractions.empty() || conditions.empty() || seeds.empty())
    return InvalidArgument("bench-sim: nothing to run");
  if (draws < 0 || first_draw < 0) return InvalidArgument("bench-sim: --draws and --first-draw must be >= 0");
  if (jobs < 1 || jobs > 64) return InvalidArgument("bench-sim: --jobs must be in [1, 64]");
  return navigator.Validate();
}

// One run of the bench: its options and the row's fields that describe its conditions.
struct PlannedRun {
  SimRunOptions options;
  nlohmann::json row;
  KeyFamily family;
  std::string label;  // for the progress line
};

// The navd run command that repeats a planned run (the bench's tuning options not included).
std::string RunCommand(const SimRunOptions& so, const BenchLaw& law) {
  std::ostringstream c;
  c << "navd run --sim " << so.world_file.string() << " --db " << so.map_path.string() << " --route " << so.route;
  if (law.family == KeyFamily::kLinesPoints) c << " --law " << CombineLawName(law.law);
  char buf[96];
  if (so.start_at) {
    std::snprintf(buf, sizeof buf, " --start-at %.3f", *so.start_at);
    c << buf;
  }
  if (so.start_lateral_m != 0 || so.start_heading_rad != 0) {
    std::snprintf(buf, sizeof buf, " --start-offset %.3f,%.2f", so.start_lateral_m, so.start_heading_rad * 180.0 / M_PI);
    c << buf;
  }
  c << " --seed " << so.seed;
  if (!so.light.empty()) {
    c << " --light " << so.light;
  } else {
    std::snprintf(buf, sizeof buf, " --light %.2f", so.light_gain);
    c << buf;
  }
  c << " --occluders " << (so.occluders ? "on" : "off");
  std::snprintf(buf, sizeof buf, " --fps %g", so.fps);
  c << buf;
  if (so.odometry_error != 1.0 || so.wheel_slip != 1.0) {
    std::snprintf(buf, sizeof buf, " --odometry-error %g --wheel-slip %g", so.odometry_error, so.wheel_slip);
    c << buf;
  }
  return c.str();
}

// Why a row misses the held-out target: the failure, the lost events, or the lateral p95 over
// the goal; empty when it meets it.
std::string MissCause(const nlohmann::json& row) {
  if (!row["success"].get<bool>()) return row["failure"].get<std::string>();
  char buf[160];
  if (row["lost_events"].get<int>() > 0) {
    std::snprintf(buf, sizeof buf, "%d lost event(s), %d relocalization(s)", row["lost_events"].get<int>(),
                  row["relocalizations"].get<int>());
    return buf;
  }
  if (!row["within_goal"].get<bool>()) {
    std::snprintf(buf, sizeof buf, "lateral p95 %.1f cm over the %.0f cm goal", 100 * row["lateral_p95_m"].get<double>(),
                  100 * row["lateral_goal_m"].get<double>());
    return buf;
  }
  return {};
}

// The held-out evaluation's summary per (world, family, law), and its failures.
nlohmann::json DrawSummaries(const nlohmann::json& rows) {
  nlohmann::json out = nlohmann::json::array();
  size_t i = 0;
  while (i < rows.size()) {
    size_t j = i;
    std::vector<double> p95, place;
    std::map<double, std::vector<double>> by_fps;
    int ok = 0, within = 0, no_lost = 0, meets = 0;
    nlohmann::json misses = nlohmann::json::array();
    while (j < rows.size() && rows[j]["world"] == rows[i]["world"] && rows[j]["family"] == rows[i]["family"] &&
           rows[j]["law"] == rows[i]["law"]) {
      const auto& r = rows[j];
      p95.push_back(r["lateral_p95_m"].get<double>());
      place.push_back(r["place_p95_m"].get<double>());
      by_fps[r["fps"].get<double>()].push_back(r["lateral_p95_m"].get<double>());
      ok += r["success"].get<bool>();
      within += r["within_goal"].get<bool>();
      no_lost += r["lost_events"].get<int>() == 0;
      meets += r["meets_target"].get<bool>();
      if (!r["meets_target"].get<bool>())
        misses.push_back({{"draw", r["draw"]}, {"cause", r["cause"]}, {"command", r["command"]}});
      ++j;
    }
    nlohmann::json fps = nlohmann::json::object();
    for (const auto& [rate, v] : by_fps) {
      char key[16];
      std::snprintf(key, sizeof key, "%g", rate);
      fps[key] = {{"runs", int(v.size())}, {"lateral_p95_median_m", Median(v)},
                  {"lateral_p95_max_m", *std::max_element(v.begin(), v.end())}};
    }
    out.push_back({{"world", rows[i]["world"]},
                   {"family", rows[i]["family"]},
                   {"law", rows[i]["law"]},
                   {"runs", int(p95.size())},
                   {"succeeded", ok},
                   {"without_lost", no_lost},
                   {"within_goal", within},
                   {"meets_target", meets},
                   {"lateral_p95_median_m", Median(p95)},
                   {"lateral_p95_max_m", *std::max_element(p95.begin(), p95.end())},
                   {"place_p95_median_m", Median(place)},
                   {"place_p95_max_m", *std::max_element(place.begin(), place.end())},
                   {"by_fps", fps},
                   {"misses", misses}});
    i = j;
  }
  return out;
}

std::string DrawTableText(const nlohmann::json& rows, const nlohmann::json& summary, SeedSet set) {
  std::ostringstream out;
  char buf[400];
  std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %4s %7s %6s %5s %4s %4s %-26s %4s %-7s %4s %8s %9s  %s\n", "world",
                "family", "law", "draw", "start_m", "off_m", "fps", "odo", "slip", "light", "lost", "result", "goal",
                "lat_p95", "place_p95", "cause");
  out << buf;
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %4d %7.2f %6.3f %5g %4g %4g %-26s %4d %-7s %4s %8.3f %9.3f  %s\n",
                  r["world"].get<std::string>().c_str(), r["family"].get<std::string>().c_str(),
                  r["law"].get<std::string>().c_str(), r["draw"].get<int>(), r["start_m"].get<double>(),
                  r["start_lateral_m"].get<double>(), r["fps"].get<double>(), r["odometry_error"].get<double>(),
                  r["wheel_slip"].get<double>(), r["light_spec"].get<std::string>().c_str(), r["lost_events"].get<int>(),
                  r["success"].get<bool>() ? "ok" : "FAIL", r["within_goal"].get<bool>() ? "ok" : "over",
                  r["lateral_p95_m"].get<double>(), r["place_p95_m"].get<double>(), r["cause"].get<std::string>().c_str());
    out << buf;
  }
  int meets = 0;
  for (const auto& r : rows) meets += r["meets_target"].get<bool>();
  out << "\n" << SeedSetName(set) << " set: " << meets << " of " << rows.size()
      << " runs meet the target (success, no lost event, lateral p95 within 5 cm lines families, 10 cm MI)\n\n";
  std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %5s %5s %7s %6s %5s %11s %10s %10s  %s\n", "world", "family", "law",
                "runs", "ok", "no_lost", "within", "meets", "p95_median", "p95_worst", "place_p95", "p95 median by fps");
  out << buf;
  for (const auto& f : summary) {
    std::string by_fps;
    for (const auto& [rate, v] : f["by_fps"].items()) {
      char part[64];
      std::snprintf(part, sizeof part, "%s%s: %.3f (%d)", by_fps.empty() ? "" : ", ", rate.c_str(),
                    v["lateral_p95_median_m"].get<double>(), v["runs"].get<int>());
      by_fps += part;
    }
    std::snprintf(buf, sizeof buf, "%-14s %-12s %-13s %5d %5d %7d %6d %5d %11.3f %10.3f %10.3f  %s\n",
                  f["world"].get<std::string>().c_str(), f["family"].get<std::string>().c_str(),
                  f["law"].get<std::string>().c_str(), f["runs"].get<int>(), f["succeeded"].get<int>(),
                  f["without_lost"].get<int>(), f["within_goal"].get<int>(), f["meets_target"].get<int>(),
                  f["lateral_p95_median_m"].get<double>(), f["lateral_p95_max_m"].get<double>(),
                  f["place_p95_median_m"].get<double>(), by_fps.c_str());
    out << buf;
  }
  return out.str();
}

// Runs the planned runs, `jobs` at a time; the rows keep the plan's order. The first error stops
// the runs not yet started and is returned.
StatusOr<nlohmann::json> RunPlanned(std::vector<PlannedRun>& plan, int jobs, const BenchSimProgressFn& progress,
                                    const std::atomic<bool>* cancel) {
  std::vector<std::optional<SimRunSummary>> results(plan.size());
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mu;
  Status first_error = Status::Ok();
  std::atomic<int> done{0};
  auto worker = [&] {
    for (;;) {
      if (stop.load() || (cancel && cancel->load())) return;
      const size_t i = next.fetch_add(1);
      if (i >= plan.size()) return;
      auto r = RunNavSim(plan[i].options, {}, cancel);
      std::lock_guard<std::mutex> lock(mu);
      if (!r.ok()) {
        if (first_error.ok()) first_error = r.status();
        stop.store(true);
        return;
      }
      results[i] = std::move(*r);
      results[i]->log.clear();  // the frames are not kept: a bench holds hundreds of runs
      ++done;
      if (progress) {
        const SimRunSummary& s = *results[i];
        char buf[360];
        std::snprintf(buf, sizeof buf, "[%d/%zu] %s: %s, lateral p95 %.3f m%s", done.load(), plan.size(),
                      plan[i].label.c_str(), s.success ? "ok" : s.failure.c_str(), s.lateral_error_m.p95,
                      s.lost_events > 0 ? ", lost" : "");
        progress(buf);
      }
    }
  };
  const int n = std::max(1, std::min<int>(jobs, int(plan.size())));
  std::vector<std::thread> threads;
  for (int t = 1; t < n; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  if (!first_error.ok()) return first_error;
  if (cancel && cancel->load()) return Cancelled("bench interrupted");
  nlohmann::json rows = nlohmann::json::array();
  for (size_t i = 0; i < plan.size(); ++i) {
    const SimRunSummary& r = *results[i];
    nlohmann::json row = std::move(plan[i].row);
    const double goal = LateralGoalM(plan[i].family);
    row["success"] = r.success;
    row["reached_end"] = r.reached_end;
    row["failure"] = r.failure;
    row["lateral_p95_m"] = r.lateral_error_m.p95;
    row["lateral_max_m"] = r.lateral_error_m.max;
    row["lateral_goal_m"] = goal;
    row["within_goal"] = r.success && r.lateral_error_m.p95 <= goal;
    row["place_p95_m"] = r.place_error_m.p95;
    row["end_error_m"] = r.end_error_m;
    row["key_switches"] = r.key_switches;
    row["relocalizations"] = r.relocalizations;
    row["lost_events"] = r.lost_events;
    row["meets_target"] = r.success && r.lateral_error_m.p95 <= goal && r.lost_events == 0;
    row["processing_ms_median"] = r.processing_ms.median;
    row["frames"] = r.frames;
    row["cause"] = MissCause(row);
    rows.push_back(std::move(row));
  }
  return rows;
}

StatusOr<nlohmann::json> RunBenchSim(const BenchSimOptions& o, const BenchSimProgressFn& progress,
                                     const std::atomic<bool>* cancel) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  nlohmann::json teach = nlohmann::json::array();
  std::vector<PlannedRun> plan;
  for (const std::string& world : o.worlds) {
    const fs::path world_file = o.worlds_dir / (world + ".yaml");
    TeachMapsOptions to;
    to.world_file = world_file;
    to.out_dir = o.work_dir / world;
    to.fps = o.teach_fps;
    to.speed = o.teach_speed;
    to.max_seconds = o.teach_max_seconds;
    to.reference_frames = true;  // the recording stays in the work folder: three maps need not copy it
    std::optional<TeachMaps> reused;
    if (o.reuse_teach) reused = ReusableTeachMaps(to);
    TeachMaps maps;
    if (reused) {
      maps = std::move(*reused);
    } else {
      // No stamp while the maps are being made: a bench stopped half-way leaves nothing to reuse.
      std::error_code ec;
      fs::remove(to.out_dir / kTeachStamp, ec);
      VMAP_ASSIGN_OR_RETURN(maps, RecordTeachMaps(to, cancel));
      VMAP_RETURN_IF_ERROR(WriteTeachStamp(to, maps));
    }
    nlohmann::json keys = nlohmann::json::object();
    for (const auto& m : maps.maps) keys[KeyFamilyName(m.family)] = m.key_images;
    teach.push_back({{"world", world},
                     {"frames", maps.frames},
                     {"length_m", maps.path_length_m},
                     {"key_images", keys},
                     {"reused", reused.has_value()}});
    if (progress) {
      const std::string note = reused ? " (reused from " + to.out_dir.string() + ")" : std::string();
      char buf[240];
      std::snprintf(buf, sizeof buf, "%s: teach run of %lld frames, %.1f m%s", world.c_str(),
                    static_cast<long long>(maps.frames), maps.path_length_m, note.c_str());
      progress(buf);
    }
    std::vector<std::string> bulbs;
    if (o.draws > 0) {
      VMAP_ASSIGN_OR_RETURN(const sim::World w, sim::LoadWorld(world_file));
      for (const auto& b : w.bulbs) bulbs.push_back(b.name);
    }
    for (const BenchLaw& law : kBenchLaws) {
      const TeachMap* map = maps.Find(law.family);
      auto base = [&] {
        PlannedRun p;
        p.family = law.family;
        p.options.map_path = map->map;
        p.options.route = "teach";
        p.options.world_file = world_file;
        p.options.navigator = o.navigator;
        p.options.navigator.settings.law = law.law;
        p.row = {{"world", world}, {"family", KeyFamilyName(law.family)}, {"law", LawLabel(law)}};
        return p;
      };
      if (o.draws > 0) {
        for (int k = o.first_draw; k < o.first_draw + o.draws; ++k) {
          const DrawnCondition d = DrawCondition(o.seed_set, world, k, bulbs);
          PlannedRun p = base();
          SimRunOptions& so = p.options;
          if (d.start_fraction > 0) so.start_at = d.start_fraction * maps.path_length_m;
          so.start_lateral_m = d.start_lateral_m;
          so.start_heading_rad = d.start_heading_rad;
          so.seed = d.seed;
          so.light = d.light;
          so.light_gain = d.light_gain;
          so.occluders = true;
          so.fps = d.fps;
          so.odometry_error = d.odometry_error;
          so.wheel_slip = d.wheel_slip;
          p.row["set"] = SeedSetName(o.seed_set);
          p.row["draw"] = k;
          p.row["start"] = d.start_fraction > 0 ? "part-way" : "start";
          p.row["start_m"] = so.start_at.value_or(0.0);
          p.row["start_lateral_m"] = d.start_lateral_m;
          p.row["start_heading_deg"] = d.start_heading_rad * 180.0 / M_PI;
          p.row["light"] = d.light_gain;
          p.row["light_spec"] = d.light;
          p.row["occluders"] = true;
          p.row["seed"] = d.seed;
          p.row["fps"] = d.fps;
          p.row["odometry_error"] = d.odometry_error;
          p.row["wheel_slip"] = d.wheel_slip;
          p.row["command"] = RunCommand(so, law);
          char buf[200];
          std::snprintf(buf, sizeof buf, "%s %s %s draw %d", world.c_str(), KeyFamilyName(law.family),
                        LawLabel(law).c_str(), k);
          p.label = buf;
          plan.push_back(std::move(p));
        }
        continue;
      }
      for (double fraction : o.start_fractions) {
        for (const auto& condition : o.conditions) {
          for (uint64_t seed : o.seeds) {
            PlannedRun p = base();
            SimRunOptions& so = p.options;
            if (fraction > 0) so.start_at = fraction * maps.path_length_m;
            so.seed = seed;
            so.light_gain = condition.light_gain;
            so.occluders = condition.occluders;
            so.fps = o.fps;
            p.row["start"] = fraction > 0 ? "part-way" : "start";
            p.row["start_m"] = so.start_at.value_or(0.0);
            p.row["light"] = condition.light_gain;
            p.row["occluders"] = condition.occluders;
            p.row["seed"] = seed;
            p.row["fps"] = o.fps;
            p.row["command"] = RunCommand(so, law);
            char buf[240];
            std::snprintf(buf, sizeof buf, "%s %s %s start %.1f m light %.1f occluders %s seed %llu", world.c_str(),
                          KeyFamilyName(law.family), LawLabel(law).c_str(), so.start_at.value_or(0.0),
                          condition.light_gain, condition.occluders ? "on" : "off",
                          static_cast<unsigned long long>(seed));
            p.label = buf;
            plan.push_back(std::move(p));
          }
        }
      }
    }
  }
  nlohmann::json out;
  if (o.plan_only) {
    nlohmann::json rows = nlohmann::json::array();
    std::string text;
    for (auto& p : plan) {
      text += p.label + ": " + p.row["command"].get<std::string>() + "\n";
      rows.push_back(std::move(p.row));
    }
    out["text"] = text;
    out["rows"] = std::move(rows);
    out["teach"] = std::move(teach);
    return out;
  }
  VMAP_ASSIGN_OR_RETURN(nlohmann::json rows, RunPlanned(plan, o.jobs, progress, cancel));
  if (o.draws > 0) {
    nlohmann::json summary = DrawSummaries(rows);
    out["set"] = SeedSetName(o.seed_set);
    out["text"] = DrawTableText(rows, summary, o.seed_set);
    out["summary"] = std::move(summary);
  } else {
    nlohmann::json summary = FamilySummaries(rows);
    out["text"] = TableText(rows, summary);
    out["summary"] = std::move(summary);
  }
  out["rows"] = std::move(rows);
  out["teach"] = std::move(teach);
  return out;
}

}  // namespace vmap::navsim
