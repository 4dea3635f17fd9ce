#include "libmap/ops/inspect.h"

#include <cstdio>
#include <sstream>

namespace vmap {

StatusOr<MapSummary> RunInspect(const std::filesystem::path& map_path) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(map_path));
  MapSummary s;
  s.path = map_path;
  s.schema_version = store->schema_version();
  VMAP_ASSIGN_OR_RETURN(s.sequences, store->ListSequences());
  s.size_on_disk = store->SizeOnDisk();
  return s;
}

nlohmann::json SummaryToJson(const MapSummary& s) {
  nlohmann::json seqs = nlohmann::json::array();
  for (const auto& q : s.sequences) {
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
  }
  return {{"path", s.path.string()},
          {"schema_version", s.schema_version},
          {"size_on_disk", s.size_on_disk},
          {"sequences", seqs}};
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
  for (const auto& q : s.sequences) {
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
