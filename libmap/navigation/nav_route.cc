#include "libmap/navigation/nav_route.h"

#include <map>

#include <opencv2/imgproc.hpp>

#include "libmap/core/image_io.h"
#include "libmap/core/matrix_blob.h"
#include "libmap/mapping/key_features.h"
#include "libmap/similarity/mutual_information.h"

namespace vmap {

Status NavRouteOptions::Validate() const {
  if (mi_downscale < 1 || mi_downscale > 8) return InvalidArgument("mi_downscale must be in 1..8");
  if (max_corners < 0) return InvalidArgument("max_corners must be >= 0");
  if (max_orb < 0) return InvalidArgument("max_orb must be >= 0");
  return Status::Ok();
}

namespace {

// Every k-th corner so that `max` remain, keeping their spread over the image (DetectCorners
// returns them grid cell by grid cell).
std::vector<cv::Point2f> Subsample(const std::vector<cv::Point2f>& pts, int max) {
  if (max <= 0 || int(pts.size()) <= max) return pts;
  std::vector<cv::Point2f> out;
  const double step = double(pts.size()) / max;
  for (int i = 0; i < max; ++i) out.push_back(pts[size_t(i * step)]);
  return out;
}

}  // namespace

StatusOr<std::shared_ptr<const NavRoute>> LoadNavRoute(MapStore& store, const std::string& route_name,
                                                       const NavRouteOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  VMAP_ASSIGN_OR_RETURN(std::optional<RouteRecord> rec, store.FindRoute(route_name));
  if (!rec) {
    VMAP_ASSIGN_OR_RETURN(auto routes, store.ListRoutes());
    std::string names;
    for (const auto& r : routes) names += (names.empty() ? "" : ", ") + r.name;
    return NotFound(store.path().string() + ": no route named '" + route_name + "'" +
                    (names.empty() ? " (the map has no routes: run mapctl select-keys)" : " (routes: " + names + ")"));
  }
  if (rec->keys.size() < 2) {
    return FailedPrecondition(store.path().string() + ": route '" + route_name + "' has fewer than two key images");
  }
  auto route = std::make_shared<NavRoute>();
  route->name = rec->name;
  VMAP_ASSIGN_OR_RETURN(route->mapped_family, ParseKeyFamily(rec->family));
  route->family = options.family.value_or(route->mapped_family);
  route->mi_downscale = options.mi_downscale;
  route->mi_gain_normalized = options.mi_gain_normalize;

  // Key image records of every sequence, by id (a route may later cross sequences).
  VMAP_ASSIGN_OR_RETURN(auto sequences, store.ListSequences());
  std::map<int64_t, std::pair<KeyImageRecord, const SequenceInfo*>> records;
  for (const auto& s : sequences) {
    VMAP_ASSIGN_OR_RETURN(auto keys, store.ListKeyImages(s.id));
    for (auto& k : keys) records.emplace(k.id.value, std::make_pair(std::move(k), &s));
  }
  // Odometry path length of every frame of the sequences the route uses.
  std::map<int64_t, std::vector<double>> along;  // sequence id -> per frame
  const SequenceInfo* first_seq = nullptr;
  for (KeyId id : rec->keys) {
    auto it = records.find(id.value);
    if (it == records.end()) return Corruption(store.path().string() + ": route '" + route_name + "' lists missing key image " + std::to_string(id.value));
    const SequenceInfo* s = it->second.second;
    if (!first_seq) first_seq = s;
    if (!along.count(s->id.value)) {
      VMAP_ASSIGN_OR_RETURN(auto frames, store.ListFrames(s->id));
      bool complete = false;
      std::vector<double> d = CumulativeOdometryDistance(frames, &complete);
      along[s->id.value] = complete ? d : std::vector<double>();
    }
  }
  if (!first_seq->camera) {
    return FailedPrecondition(store.path().string() + ": sequence '" + first_seq->name + "' has no camera calibration; navigation needs the intrinsics");
  }
  route->camera = *first_seq->camera;
  route->sequence = first_seq->name;

  const bool lines = route->family != KeyFamily::kMi;
  const bool points = route->family == KeyFamily::kLinesPoints;
  std::unique_ptr<LineDetector> detector;
  for (KeyId id : rec->keys) {
    const auto& [kr, seq] = records.at(id.value);
    NavKey k;
    k.id = id;
    k.frame_index = kr.frame_index;
    k.odometry = kr.odometry;
    VMAP_ASSIGN_OR_RETURN(std::string bytes, store.ReadKeyImage(id));
    auto decoded = DecodeImage(bytes);
    if (!decoded.ok()) return Corruption(store.path().string() + ": key image " + std::to_string(id.value) + ": " + decoded.status().message());
    cv::Mat img = decoded->pixels;
    if (img.depth() != CV_8U) img.convertTo(img, CV_8U, 1.0 / 256.0);
    if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
    if (img.cols != route->camera.width || img.rows != route->camera.height) {
      return Corruption(store.path().string() + ": key image " + std::to_string(id.value) + " is " + std::to_string(img.cols) + "x" +
                        std::to_string(img.rows) + ", the camera " + std::to_string(route->camera.width) + "x" + std::to_string(route->camera.height));
    }
    k.gray = img;
    k.thumbnail = ShortlistDescriptor(img);
    if (route->family == KeyFamily::kMi) {
      if (options.mi_downscale == 1) {
        k.mi_image = img;
      } else {
        cv::resize(img, k.mi_image, cv::Size(), 1.0 / options.mi_downscale, 1.0 / options.mi_downscale, cv::INTER_AREA);
      }
      k.mi_score_image = k.mi_image;
      if (options.mi_gain_normalize) {
        VMAP_ASSIGN_OR_RETURN(k.mi_image, NormalizeMiGain(k.mi_image));
      }
    }
    VMAP_ASSIGN_OR_RETURN(auto features, store.GetFeatures(id));
    std::map<std::string, const FeatureSet*> by_kind;
    for (const auto& f : features) by_kind[f.kind] = &f;
    if (lines) {
      if (by_kind.count("lines")) {
        VMAP_ASSIGN_OR_RETURN(k.lines, LinesFromFeatures(*by_kind["lines"], img.cols, img.rows, id));
      } else {
        if (!detector) detector = std::make_unique<LineDetector>();
        VMAP_ASSIGN_OR_RETURN(k.lines, detector->Detect(img));
      }
    }
    if (points) {
      if (by_kind.count("fast")) {
        VMAP_ASSIGN_OR_RETURN(auto c, PointsFromFeatures(*by_kind["fast"], id));
        k.corners = Subsample(c, options.max_corners);
      } else {
        k.corners = Subsample(DetectCorners(img), options.max_corners);
      }
      k.tracking = PrepareTracking(img);
      k.reference = PrepareReferenceCorners(*k.tracking, k.corners);
    }
    if (points || (route->family == KeyFamily::kMi && options.mi_points)) {
      if (by_kind.count("orb") && by_kind["orb"]->descriptors) {
        auto orb = OrbFromFeatures(*by_kind["orb"], id);
        if (!orb.ok()) return orb.status().WithContext(store.path().string());
        k.orb = std::move(*orb);
      } else {
        k.orb = DetectOrb(img, options.max_orb);
      }
    }
    route->keys.push_back(std::move(k));
  }
  // Edges between consecutive key images.
  for (size_t i = 0; i + 1 < route->keys.size(); ++i) {
    const NavKey& a = route->keys[i];
    const NavKey& b = route->keys[i + 1];
    NavEdge e;
    if (lines) {
      e.lines_forward = MatchLines(a.lines, b.lines);
      e.lines_backward = MatchLines(b.lines, a.lines);
    }
    const auto& sa = *records.at(a.id.value).second;
    const auto& sb = *records.at(b.id.value).second;
    const auto& d = along[sa.id.value];
    if (sa.id == sb.id && !d.empty() && b.frame_index < int64_t(d.size())) {
      e.length_m = d[size_t(b.frame_index)] - d[size_t(a.frame_index)];
    }
    route->edges.push_back(std::move(e));
  }
  return std::shared_ptr<const NavRoute>(std::move(route));
}

}  // namespace vmap
