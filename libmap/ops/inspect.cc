#include "libmap/ops/inspect.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

namespace vmap {

namespace fs = std::filesystem;

fs::path RunsDirFor(const fs::path& map_path) { return fs::path(map_path.string() + ".runs"); }

StatusOr<std::vector<RunSummary>> ListRuns(const fs::path& map_path) {
  using json = nlohmann::json;
  std::vector<RunSummary> runs;
  const fs::path dir = RunsDirFor(map_path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return runs;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && e.path().extension() == ".jsonl") files.push_back(e.path());
  }
  if (ec) return IoError(dir.string() + ": " + ec.message());
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    std::ifstream in(file);
    if (!in) return IoError(file.string() + ": cannot read");
    RunSummary s;
    s.path = file;
    s.result = "interrupted";
    std::string line;
    std::vector<std::string> lines;
    while (std::getline(in, line)) lines.push_back(line);
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].empty()) continue;
      const json j = json::parse(lines[i], nullptr, false);
      if (j.is_discarded() || !j.is_object() || !j.contains("type")) {
        if (i + 1 == lines.size()) break;  // torn last line of a crashed run
        return Corruption(file.string() + ":" + std::to_string(i + 1) + ": not a run log line");
      }
      try {
        const std::string type = j.value("type", "");
        if (type == "start") {
          s.route = j.value("route", "");
          s.robot = j.value("robot", "");
          s.started_at = j.value("started_at", "");
        } else if (type == "frame") {
          ++s.frames;
        } else if (type == "stop") {
          ++s.stops;
        } else if (type == "end") {
          s.ended_at = j.value("ended_at", "");
          s.result = j.value("result", "");
          s.reason = j.value("reason", "");
          s.distance_m = j.value("distance_m", 0.0);
        }
      } catch (const json::exception& e) {
        return Corruption(file.string() + ":" + std::to_string(i + 1) + ": " + e.what());
      }
    }
    runs.push_back(std::move(s));
  }
  return runs;
}

StatusOr<MapSummary> RunInspect(const std::filesystem::path& map_path) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map_path));
  MapSummary s;
  s.path = map_path;
  s.schema_version = store->schema_version();
  VMAP_ASSIGN_OR_RETURN(s.sequences, store->ListSequences());
  for (const auto& q : s.sequences) {
    VMAP_ASSIGN_OR_RETURN(const auto keys, store->ListKeyImages(q.id));
    KeySummary k;
    k.count = int64_t(keys.size());
    if (!keys.empty()) k.family = keys.front().family;
    std::map<std::string, int64_t> totals;
    for (const auto& key : keys) {
      for (const auto& [kind, n] : key.feature_counts) totals[kind] += n;
    }
    for (const auto& [kind, n] : totals) k.mean_features.emplace_back(kind, double(n) / double(keys.size()));
    bool all_odometry = keys.size() >= 2;
    for (const auto& key : keys) all_odometry = all_odometry && key.odometry.has_value();
    if (all_odometry) {
      // Distance driven between key images: the odometry path length over the frames between them.
      VMAP_ASSIGN_OR_RETURN(const auto frames, store->ListFrames(q.id));
      const std::vector<double> along = CumulativeOdometryDistance(frames);
      double sum = 0.0, lo = 1e300, hi = 0.0;
      for (size_t i = 1; i < keys.size(); ++i) {
        const double d = along[size_t(keys[i].frame_index)] - along[size_t(keys[i - 1].frame_index)];
        sum += d;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      k.spacing_mean_m = sum / double(keys.size() - 1);
      k.spacing_min_m = lo;
      k.spacing_max_m = hi;
    }
    s.keys.push_back(std::move(k));
  }
  VMAP_ASSIGN_OR_RETURN(const auto routes, store->ListRoutes());
  for (const auto& r : routes) {
    RouteSummary rs{r.name, r.family, "", int64_t(r.keys.size()), r.planned};
    for (const auto& q : s.sequences) {
      if (r.sequence && q.id == *r.sequence) rs.sequence = q.name;
    }
    s.routes.push_back(std::move(rs));
  }
  VMAP_ASSIGN_OR_RETURN(const auto edges, store->ListEdges());
  std::map<std::string, int64_t> by_kind;
  for (const auto& e : edges) ++by_kind[e.kind];
  s.edges_by_kind.assign(by_kind.begin(), by_kind.end());
  {
    VMAP_ASSIGN_OR_RETURN(const auto nodes, store->ListKeyNodes());
    std::map<int64_t, std::string> seq_name, node_name;
    for (const auto& q : s.sequences) seq_name[q.id.value] = q.name;
    for (const auto& n : nodes) node_name[n.id.value] = seq_name[n.sequence.value] + ":" + std::to_string(n.key_index);
    VMAP_ASSIGN_OR_RETURN(const auto links, store->ListLinks());
    for (const auto& l : links) {
      if (l.edge.kind == "sequence") continue;
      s.links.push_back({node_name[l.edge.from.value], node_name[l.edge.to.value], l.edge.kind, l.edge.cost, l.evidence});
    }
    VMAP_ASSIGN_OR_RETURN(const auto places, store->ListPlaces());
    for (const auto& p : places) s.places.push_back({p.name, node_name[p.key.value]});
    VMAP_ASSIGN_OR_RETURN(s.graph_revision, store->GraphRevision());
  }
  s.size_on_disk = store->SizeOnDisk();
  // A damaged run record must not hide the map: it is reported beside the summary.
  auto runs = ListRuns(map_path);
  if (runs.ok()) {
    s.runs = std::move(*runs);
  } else {
    s.runs_error = runs.status().message();
  }
  return s;
}

nlohmann::json SummaryToJson(const MapSummary& s) {
  nlohmann::json seqs = nlohmann::json::array();
  for (size_t i = 0; i < s.sequences.size(); ++i) {
    const SequenceInfo& q = s.sequences[i];
    const KeySummary& k = s.keys[i];
    nlohmann::json cam = nullptr;
    if (q.camera) {
      cam = {{"fx", q.camera->fx}, {"fy", q.camera->fy}, {"cx", q.camera->cx}, {"cy", q.camera->cy},
             {"width", q.camera->width}, {"height", q.camera->height},
             {"distortion", q.camera->distortion}, {"name", q.camera->name}};
    }
    seqs.push_back({{"name", q.name},
                    {"frames", q.frame_count},
                    {"camera", cam},
                    {"odometry_frames", q.odometry_frames},
                    {"width", q.width},
                    {"height", q.height},
                    {"source", q.source},
                    {"source_kind", q.source_kind},
                    {"created_at", q.created_at},
                    {"referenced_frames", q.referenced_frames},
                    {"image_bytes", q.image_bytes}});
    nlohmann::json& js = seqs.back();
    js["key_images"] = k.count;
    js["key_family"] = k.family.empty() ? nlohmann::json(nullptr) : nlohmann::json(k.family);
    js["key_features"] = nlohmann::json::object();
    for (const auto& [kind, mean] : k.mean_features) js["key_features"][kind] = mean;
    js["key_spacing_m"] = k.spacing_mean_m ? nlohmann::json{{"mean", *k.spacing_mean_m},
                                                            {"min", *k.spacing_min_m},
                                                            {"max", *k.spacing_max_m}}
                                           : nlohmann::json(nullptr);
  }
  nlohmann::json routes = nlohmann::json::array();
  for (const auto& r : s.routes) {
    nlohmann::json planned = nullptr;
    if (r.planned) {
      planned = {{"from", r.planned->from}, {"to", r.planned->to}, {"via", r.planned->via},
                 {"cost_m", r.planned->cost_m}, {"graph_revision", r.planned->graph_revision}};
    }
    routes.push_back({{"name", r.name}, {"key_images", r.key_images}, {"family", r.family},
                      {"sequence", r.sequence.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.sequence)},
                      {"planned", planned}});
  }
  nlohmann::json junctions = nlohmann::json::array();
  for (const auto& l : s.links) {
    nlohmann::json j{{"from", l.from}, {"to", l.to}, {"kind", l.kind}, {"cost", l.cost}};
    if (l.evidence) {
      j["role"] = l.evidence->role;
      j["method"] = l.evidence->method;
      j["verification"] = l.evidence->verification;
      j["matches"] = l.evidence->matches;
      j["inliers"] = l.evidence->inliers;
      j["consistent_pairs"] = l.evidence->consistent_pairs;
      j["score"] = l.evidence->score;
    }
    junctions.push_back(std::move(j));
  }
  nlohmann::json places = nlohmann::json::array();
  for (const auto& p : s.places) places.push_back({{"name", p.name}, {"node", p.node}});
  nlohmann::json edges = nlohmann::json::object();
  for (const auto& [kind, n] : s.edges_by_kind) edges[kind] = n;
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& r : s.runs) {
    runs.push_back({{"file", r.path.string()},
                    {"route", r.route},
                    {"robot", r.robot},
                    {"start", r.started_at},
                    {"end", r.ended_at.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.ended_at)},
                    {"result", r.result},
                    {"reason", r.reason},
                    {"frames", r.frames},
                    {"stops", r.stops},
                    {"distance_m", r.distance_m}});
  }
  nlohmann::json j = {{"path", s.path.string()},
                      {"schema_version", s.schema_version},
                      {"size_on_disk", s.size_on_disk},
                      {"sequences", seqs},
                      {"routes", routes},
                      {"edges", edges},
                      {"junctions", junctions},
                      {"places", places},
                      {"graph_revision", s.graph_revision},
                      {"runs", runs}};
  if (!s.runs_error.empty()) j["runs_error"] = s.runs_error;
  return j;
}

namespace {
std::string HumanBytes(int64_t b) {
  char buf[32];
  if (b < 1024) std::snprintf(buf, sizeof buf, "%lld B", static_cast<long long>(b));
  else if (b < 1024 * 1024) std::snprintf(buf, sizeof buf, "%.1f KiB", double(b) / 1024);
  else if (b < 1024LL * 1024 * 1024) std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / (1024.0 * 1024));
  else std::snprintf(buf, sizeof buf, "%.2f GiB", double(b) / (1024.0 * 1024 * 1024));
  return buf;
}
}  // namespace

std::string SummaryToText(const MapSummary& s) {
  std::ostringstream out;
  out << "map " << s.path.string() << "\n";
  out << "  schema version " << s.schema_version << ", " << HumanBytes(s.size_on_disk) << " on disk, "
      << s.sequences.size() << (s.sequences.size() == 1 ? " sequence" : " sequences") << "\n";
  for (size_t i = 0; i < s.sequences.size(); ++i) {
    const SequenceInfo& q = s.sequences[i];
    const KeySummary& k = s.keys[i];
    out << "\nsequence '" << q.name << "'\n";
    out << "  frames     " << q.frame_count << " (" << q.width << "x" << q.height << ", "
        << HumanBytes(q.image_bytes);
    if (q.referenced_frames > 0) out << ", " << q.referenced_frames << " referenced by path";
    out << ")\n";
    out << "  source     " << q.source_kind << " " << q.source << "\n";
    out << "  created    " << q.created_at << "\n";
    if (q.camera) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "fx %.2f fy %.2f cx %.2f cy %.2f, %zu distortion coefficients",
                    q.camera->fx, q.camera->fy, q.camera->cx, q.camera->cy, q.camera->distortion.size());
      out << "  camera     " << buf << "\n";
    } else {
      out << "  camera     unknown\n";
    }
    const double pct = q.frame_count > 0 ? 100.0 * double(q.odometry_frames) / double(q.frame_count) : 0.0;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%lld of %lld frames (%.0f%%)", static_cast<long long>(q.odometry_frames),
                  static_cast<long long>(q.frame_count), pct);
    out << "  odometry   " << buf << "\n";
    if (k.count == 0) {
      out << "  key images none (run mapctl select-keys)\n";
    } else {
      out << "  key images " << k.count << " (" << k.family;
      for (const auto& [kind, mean] : k.mean_features) {
        std::snprintf(buf, sizeof buf, ", %.0f %s", mean, kind.c_str());
        out << buf;
      }
      out << " per key image)\n";
      if (k.spacing_mean_m) {
        std::snprintf(buf, sizeof buf, "%.2f m apart (min %.2f, max %.2f)", *k.spacing_mean_m, *k.spacing_min_m,
                      *k.spacing_max_m);
        out << "  spacing    " << buf << "\n";
      }
    }
  }
  if (!s.routes.empty()) {
    out << "\nroutes\n";
    for (const auto& r : s.routes) {
      out << "  '" << r.name << "': " << r.key_images << " key images, " << r.family;
      if (!r.sequence.empty()) out << ", follows sequence '" << r.sequence << "'";
      if (r.planned) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.2f m", r.planned->cost_m);
        out << ", planned from " << r.planned->from << " to " << r.planned->to << " (" << buf << ")";
      }
      out << "\n";
    }
  }
  if (!s.edges_by_kind.empty()) {
    out << "\ngraph edges";
    for (const auto& [kind, n] : s.edges_by_kind) out << "  " << kind << " " << n;
    out << "\n";
  }
  if (!s.links.empty()) {
    out << "\njunctions and manual links\n";
    for (const auto& l : s.links) {
      char buf[200];
      if (l.evidence) {
        std::snprintf(buf, sizeof buf, "  %s -> %s  %s (%s, %s %lld/%lld, %lld pairs), %.2f m\n", l.from.c_str(),
                      l.to.c_str(), l.kind.c_str(), l.evidence->role.c_str(), l.evidence->verification.c_str(),
                      static_cast<long long>(l.evidence->inliers), static_cast<long long>(l.evidence->matches),
                      static_cast<long long>(l.evidence->consistent_pairs), l.cost);
      } else {
        std::snprintf(buf, sizeof buf, "  %s -> %s  %s, %.2f m\n", l.from.c_str(), l.to.c_str(), l.kind.c_str(), l.cost);
      }
      out << buf;
    }
  }
  if (!s.places.empty()) {
    out << "\nplaces\n";
    for (const auto& p : s.places) out << "  " << p.name << "  " << p.node << "\n";
  }
  if (!s.runs.empty() || !s.runs_error.empty()) {
    out << "\nnavigation runs (" << RunsDirFor(s.path).string() << ")\n";
    for (const auto& r : s.runs) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%lld frames, %.2f m", static_cast<long long>(r.frames), r.distance_m);
      out << "  " << (r.started_at.empty() ? "?" : r.started_at) << "  '" << r.route << "': " << r.result;
      if (!r.reason.empty()) out << " (" << r.reason << ")";
      out << ", " << buf;
      if (r.stops > 0) out << ", " << r.stops << (r.stops == 1 ? " stop" : " stops");
      out << "  " << r.path.filename().string() << "\n";
    }
    if (!s.runs_error.empty()) out << "  cannot list the runs: " << s.runs_error << "\n";
  }
  return out.str();
}

StatusOr<CheckReport> RunCheck(const std::filesystem::path& map_path, const ProgressFn& progress) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map_path));
  CheckReport r;
  r.path = map_path;
  r.schema_version = store->schema_version();
  auto counting = [&](int64_t done, int64_t total) {
    r.frames_checked = done;
    if (progress) progress(done, total);
  };
  VMAP_ASSIGN_OR_RETURN(r.problems, store->Check(counting));
  return r;
}

}  // namespace vmap
