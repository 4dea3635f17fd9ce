#include "libmap/navigation/replay.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgproc.hpp>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/io/calibration.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t lo = size_t(std::floor(pos)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
}

}  // namespace

StatusOr<std::vector<std::optional<Pose2>>> LoadReplayOdometry(const fs::path& file,
                                                               const std::vector<fs::path>& images) {
  VMAP_ASSIGN_OR_RETURN(auto rows, LoadOdometryCsv(file));
  std::map<std::string, size_t> by_name;
  for (size_t i = 0; i < images.size(); ++i) by_name[images[i].filename().string()] = i;
  std::vector<std::optional<Pose2>> out(images.size());
  for (const auto& row : rows) {
    size_t i = 0;
    if (row.index) {
      if (*row.index < 0 || size_t(*row.index) >= images.size()) {
        return InvalidArgument(file.string() + ":" + std::to_string(row.line) + ": frame " +
                               std::to_string(*row.index) + " is not an image of the folder (" +
                               std::to_string(images.size()) + " images)");
      }
      i = size_t(*row.index);
    } else if (auto it = by_name.find(row.name); it != by_name.end()) {
      i = it->second;
    } else {
      return InvalidArgument(file.string() + ":" + std::to_string(row.line) + ": no image named '" + row.name +
                             "' in the folder");
    }
    out[i] = row.pose;
  }
  return out;
}

Status ReplayOptions::Validate() const {
  if (map_path.empty()) return InvalidArgument("--db: a map is required");
  if (route.empty()) return InvalidArgument("--route: a route name is required");
  if (images_dir.empty()) return InvalidArgument("--images: a folder of images is required");
  if (!(fps > 0 && fps <= 1000)) return InvalidArgument("--fps must be in (0, 1000]");
  VMAP_RETURN_IF_ERROR(route_options.Validate());
  return navigator.Validate();
}

StatusOr<ReplayResult> RunReplay(const ReplayOptions& o, const ReplayProgressFn& progress,
                                 const std::atomic<bool>* cancel) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  std::error_code ec;
  if (!fs::is_directory(o.images_dir, ec)) return NotFound(o.images_dir.string() + ": no such folder");
  VMAP_ASSIGN_OR_RETURN(auto images, ListFilesNatural(o.images_dir, {".png", ".jpg", ".jpeg"}));
  if (images.empty()) return InvalidArgument(o.images_dir.string() + ": no PNG or JPEG images");
  std::vector<std::optional<Pose2>> odometry(images.size());
  if (!o.odometry_file.empty()) {
    VMAP_ASSIGN_OR_RETURN(odometry, LoadReplayOdometry(o.odometry_file, images));
  }

  OpenOptions open;
  open.read_only = true;
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path, open));
  const NavRouteOptions ro = RouteOptionsFor(o.route_options, o.navigator);
  VMAP_ASSIGN_OR_RETURN(std::shared_ptr<const NavRoute> route, LoadNavRoute(*store, o.route, ro));
  store.reset();
  VMAP_ASSIGN_OR_RETURN(auto navigator, Navigator::Create(route, o.navigator));
  const Camera& camera = route->camera;

  ReplayResult result;
  std::vector<double> ms;
  for (size_t i = 0; i < images.size(); ++i) {
    if (cancel && cancel->load()) return Cancelled("replay interrupted after " + std::to_string(i) + " frames");
    const fs::path& file = images[i];
    VMAP_ASSIGN_OR_RETURN(std::string bytes, ReadFileBytes(file));
    auto decoded = DecodeImage(bytes);
    if (!decoded.ok()) return decoded.status().WithContext(file.string());
    cv::Mat image = decoded->pixels;
    if (image.depth() != CV_8U) {
      return InvalidArgument(file.string() + ": 16-bit images are not supported (8-bit grey or colour)");
    }
    if (image.cols != camera.width || image.rows != camera.height) {
      return InvalidArgument(file.string() + ": image is " + std::to_string(image.cols) + "x" +
                             std::to_string(image.rows) + ", the route's camera is " + std::to_string(camera.width) +
                             "x" + std::to_string(camera.height));
    }
    if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
    const double t = double(i) / o.fps;
    auto step = navigator->Step(image, t, odometry[i]);
    if (!step.ok()) return step.status().WithContext(file.string());

    ReplayFrame f;
    f.frame = int64_t(i);
    f.name = file.filename().string();
    f.step = *step;
    if (step->prev >= 0 && size_t(step->prev) < route->keys.size()) {
      f.prev_key = route->keys[size_t(step->prev)].id;
      f.prev_key_frame = route->keys[size_t(step->prev)].frame_index;
    }
    if (step->next >= 0 && size_t(step->next) < route->keys.size()) {
      f.next_key = route->keys[size_t(step->next)].id;
      f.next_key_frame = route->keys[size_t(step->next)].frame_index;
    }
    ReplaySummary& s = result.summary;
    ++s.frames;
    s.localized_frames += step->state == NavState::kLocalized;
    s.lost_frames += step->state == NavState::kLost;
    s.reached_end = s.reached_end || step->state == NavState::kEnd;
    s.failed = s.failed || step->state == NavState::kFailed;
    s.final_state = NavStateName(step->state);
    ms.push_back(step->ms);
    if (progress) progress(f, int64_t(images.size()));
    result.frames.push_back(std::move(f));
  }
  result.summary.key_switches = navigator->key_switches();
  result.summary.relocalizations = navigator->relocalizations();
  result.summary.processing_ms_median = Quantile(ms, 0.5);
  result.summary.processing_ms_p95 = Quantile(ms, 0.95);
  return result;
}

nlohmann::json OptionalJson(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); }

nlohmann::json NavStepJson(const NavStep& s) {
  return {{"state", NavStateName(s.state)},
          {"v", s.v},
          {"omega", s.omega},
          {"omega_law", s.omega_law},
          {"omega_feedforward", s.omega_feedforward},
          {"omega_lead", s.omega_lead},
          {"omega_lines", OptionalJson(s.omega_lines)},
          {"omega_points", OptionalJson(s.omega_points)},
          {"switch_rule", s.switch_rule},
          {"shared_n", s.shared_n},
          {"shared_nn", s.shared_nn},
          {"lines", s.lines},
          {"points", s.points},
          {"mi_n", s.mi_n},
          {"mi_nn", s.mi_nn},
          {"edge_fraction", OptionalJson(s.edge_fraction)},
          {"edge_fraction_measured", OptionalJson(s.edge_fraction_measured)},
          {"edge_fraction_source", s.edge_fraction_source},
          {"place_m", s.place_m},
          {"place_known", s.place_known},
          {"ms", s.ms}};
}

nlohmann::json ToJson(const ReplayResult& r) {
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& f : r.frames) {
    nlohmann::json j = NavStepJson(f.step);
    j["frame"] = f.frame;
    j["name"] = f.name;
    j["prev_key"] = f.prev_key.value;
    j["next_key"] = f.next_key.value;
    j["prev_key_frame"] = f.prev_key_frame;
    j["next_key_frame"] = f.next_key_frame;
    frames.push_back(std::move(j));
  }
  const ReplaySummary& s = r.summary;
  nlohmann::json summary = {{"frames", s.frames},
                            {"localized_frames", s.localized_frames},
                            {"lost_frames", s.lost_frames},
                            {"key_switches", s.key_switches},
                            {"relocalizations", s.relocalizations},
                            {"reached_end", s.reached_end},
                            {"failed", s.failed},
                            {"final_state", s.final_state},
                            {"processing_ms", {{"median", s.processing_ms_median}, {"p95", s.processing_ms_p95}}}};
  return {{"frames", std::move(frames)}, {"summary", std::move(summary)}};
}

}  // namespace vmap
