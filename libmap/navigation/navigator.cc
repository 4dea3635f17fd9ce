#include "libmap/navigation/navigator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <string_view>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "libmap/geometry/essential.h"
#include "libmap/geometry/trifocal.h"
#include "libmap/similarity/mutual_information.h"

namespace vmap {

const char* NavStateName(NavState s) {
  switch (s) {
    case NavState::kLocalized: return "localized";
    case NavState::kLost: return "lost";
    case NavState::kEnd: return "end";
    case NavState::kFailed: return "failed";
  }
  return "?";
}

Status LocalizationOptions::Validate() const {
  if (shortlist < 0) return InvalidArgument("shortlist must be >= 0");
  if (shortlist_min_matches < 0) return InvalidArgument("shortlist_min_matches must be >= 0");
  if (!(shortlist_min_mi >= 0) || !std::isfinite(shortlist_min_mi))
    return InvalidArgument("shortlist_min_mi must be >= 0");
  if (min_initial_matches < 1) return InvalidArgument("min_initial_matches must be >= 1");
  if (!(min_initial_mi_ratio > 0 && min_initial_mi_ratio < 1)) return InvalidArgument("min_initial_mi_ratio must be in (0, 1)");
  if (switch_frames < 1) return InvalidArgument("switch_frames must be >= 1");
  if (min_three_view < 0 || min_pose_points < 8) return InvalidArgument("min_three_view must be >= 0, min_pose_points >= 8");
  if (!(mi_epsilon > 0 && mi_epsilon < 1)) return InvalidArgument("mi_epsilon must be in (0, 1)");
  if (!(mi_higher_floor >= 0 && mi_higher_floor < 1)) return InvalidArgument("mi_higher_floor must be in [0, 1)");
  if (lost_max_shared < 0) return InvalidArgument("lost_max_shared must be >= 0");
  if (!(lost_mi_ratio >= 0 && lost_mi_ratio < 1)) return InvalidArgument("lost_mi_ratio must be in [0, 1)");
  if (!(lost_seconds > 0)) return InvalidArgument("lost_seconds must be > 0");
  if (!(relocalize_seconds >= 0)) return InvalidArgument("relocalize_seconds must be >= 0");
  if (relocalize_window < 0) return InvalidArgument("relocalize_window must be >= 0");
  if (view_ahead_window < 0) return InvalidArgument("view_ahead_window must be >= 0");
  if (!(view_ahead_fraction >= 0 && view_ahead_fraction <= 1)) return InvalidArgument("view_ahead_fraction must be in [0, 1]");
  if (!(view_ahead_ratio >= 1)) return InvalidArgument("view_ahead_ratio must be >= 1");
  if (!(min_switch_fraction >= 0 && min_switch_fraction <= 1)) return InvalidArgument("min_switch_fraction must be in [0, 1]");
  if (!(max_switch_wait_m >= 0)) return InvalidArgument("max_switch_wait_m must be >= 0");
  if (min_two_view < 0) return InvalidArgument("min_two_view must be >= 0");
  if (!(scale_sigma >= 0)) return InvalidArgument("scale_sigma must be >= 0");
  if (!(switch_margin >= 0)) return InvalidArgument("switch_margin must be >= 0");
  if (!(odometry_switch_factor >= 0 && odometry_switch_margin_m >= 0)) {
    return InvalidArgument("odometry_switch_factor and odometry_switch_margin_m must be >= 0");
  }
  if (!(expansion_gain >= 0 && expansion_gain <= 1)) return InvalidArgument("expansion_gain must be in [0, 1]");
  if (!(mi_expansion_gain > 0 && mi_expansion_gain <= 1)) return InvalidArgument("mi_expansion_gain must be in (0, 1]");
  if (!(expansion_veto >= 0 && expansion_veto <= 1)) return InvalidArgument("expansion_veto must be in [0, 1]");
  if (!(expansion_trust_m >= 0)) return InvalidArgument("expansion_trust_m must be >= 0");
  if (!(corner_pair_epipolar_px >= 0)) return InvalidArgument("corner_pair_epipolar_px must be >= 0");
  if (corner_place_min_corners < 0) return InvalidArgument("corner_place_min_corners must be >= 0");
  if (place_recover_votes < 0) return InvalidArgument("place_recover_votes must be >= 0");
  if (!(turned_first_track_rad >= 0)) return InvalidArgument("turned_first_track_rad must be >= 0");
  if (!(view_rotation_min_response >= 0 && view_rotation_min_response < 1)) {
    return InvalidArgument("view_rotation_min_response must be in [0, 1)");
  }
  return Status::Ok();
}

Status NavigatorOptions::Validate() const {
  VMAP_RETURN_IF_ERROR(localization.Validate());
  VMAP_RETURN_IF_ERROR(weights.Validate());
  if (!(weighted_turned_first_track_rad >= 0)) {
    return InvalidArgument("weighted_turned_first_track_rad must be >= 0");
  }
  if (!(weighted_nn_line_cap >= 0)) return InvalidArgument("weighted_nn_line_cap must be >= 0");
  if (!(weighted_expansion_veto >= 0 && weighted_expansion_veto <= 1)) {
    return InvalidArgument("weighted_expansion_veto must be in [0, 1]");
  }
  for (const auto& [name, c] : {std::pair{"lead_lines", lead_lines}, std::pair{"lead_lines_points", lead_lines_points},
                                std::pair{"lead_mi", lead_mi}}) {
    if (!(c.fraction >= 0 && c.fraction <= 1)) return InvalidArgument(std::string(name) + ".fraction must be in [0, 1]");
    if (!(c.aim_m >= 0 && c.aim_m <= 1)) return InvalidArgument(std::string(name) + ".aim_m must be in [0, 1] m");
  }
  if (!(lead_mi_halfway >= 0 && lead_mi_halfway <= 1)) return InvalidArgument("lead_mi_halfway must be in [0, 1]");
  return velocity.Validate();
}

namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Joins matches of a key image's lines into two other views: (key line, other via `key_to_other`,
// current via `key_to_a`). Both inputs are sorted by their `a` (MatchLines' order).
struct Joined {
  int key = -1, other = -1, a = -1;
};
std::vector<Joined> Join(const std::vector<LineMatch>& key_to_other, const std::vector<LineMatch>& key_to_a) {
  std::vector<Joined> out;
  size_t i = 0, j = 0;
  while (i < key_to_other.size() && j < key_to_a.size()) {
    if (key_to_other[i].a < key_to_a[j].a) {
      ++i;
    } else if (key_to_other[i].a > key_to_a[j].a) {
      ++j;
    } else {
      out.push_back({key_to_other[i].a, key_to_other[i].b, key_to_a[j].b});
      ++i;
      ++j;
    }
  }
  return out;
}

// Three-view lines verified by the trifocal tensor with RANSAC (6.2.1); below 13 triplets the
// tensor cannot be estimated and the chained triplets count unverified (as in key selection).
std::vector<Joined> Verify(const std::vector<Joined>& j, const DetectedLines& key, const DetectedLines& other,
                           const DetectedLines& a) {
  if (j.size() < 13) return j;
  std::vector<LineTriplet> t;
  t.reserve(j.size());
  for (const auto& m : j) t.push_back({{a.segments[size_t(m.a)], key.segments[size_t(m.key)], other.segments[size_t(m.other)]}});
  auto r = EstimateTrifocalRansac(t);
  if (!r.ok()) return {};
  std::vector<Joined> out;
  for (int k : r->inliers) out.push_back(j[size_t(k)]);
  return out;
}

}  // namespace

struct Navigator::Impl {
  const NavRoute& route;
  NavigatorOptions o;
  std::unique_ptr<LineDetector> detector;
  VelocityShaper shaper;
  // Lens-free normalization.
  double fx, fy, cx, cy;
  bool distorted;

  NavState state = NavState::kLocalized;
  bool started = false;
  int prev = -1;  // route position of I_P; I_N = prev + 1
  int switch_votes = 0;
  int view_ahead_votes = 0;  // consecutive frames sharing little with I_N and I_NN (ViewAhead)
  double last_v = 0;  // the forward speed last commanded
  bool last_switch_by_low_mi = false;  // MI: the last switch was by the "both below epsilon" rule
  std::optional<double> last_t;
  std::optional<double> collapsed_since;
  std::optional<double> lost_since;
  std::string reason;
  // End of route: odometry distance still to drive once I_N is the last key image.
  double end_remaining = -1;
  // Odometry covered since the last switch, and whether the next switch waits for it.
  double since_switch = 0;
  bool switch_gated = false;
  // Odometry driven since the view's expansion last measured the place along the edge.
  double since_anchor = std::numeric_limits<double>::infinity();
  // The same since the lines measured it (not the corners): see
  // NavigatorOptions::least_squares_lead_on_lines_place.
  double since_lines_anchor = std::numeric_limits<double>::infinity();
  // MI and the corners' place (lines + points): a place not yet trusted (see Step): its offset
  // from since_switch, and the measures in a row that agree with it.
  std::optional<double> place_candidate;
  int place_candidate_votes = 0;
  // The measures left out by the place's gate (Step): the last one's offset from since_switch,
  // and how many in a row agree with it (LocalizationOptions::place_recover_votes).
  std::optional<double> place_outlier;
  int place_outlier_votes = 0;
  // MI's zoom is measured on fewer frames than the lines' expansion (straight edges that expand,
  // views that register): its place is trusted for twice the odometry. In the last kBlindFinishM
  // of the route MI's place is the odometry's after a switch (the views of the end wall share
  // little; see Collapsed).
  static constexpr double kBlindFinishM = 1.0;
  bool Anchored() const {
    if (!(o.localization.expansion_gain > 0)) return false;
    const double trust = family_is_mi() ? 2 * o.localization.expansion_trust_m : o.localization.expansion_trust_m;
    if (since_anchor <= trust) return true;
    return family_is_mi() && switch_gated && RemainingRoute() <= kBlindFinishM;
  }
  std::optional<Pose2> last_odometry;
  bool end_segment_armed = false;
  // KLT predictions per key image (route position): where its corners were last seen in I_a.
  std::map<int, std::vector<cv::Point2f>> predicted;
  // Lines+points: corners of I_P and of I_N that are the same scene point, per edge (keyed by
  // I_P's route position): (index into I_P's corners, index into I_N's). See PointsEdgeFraction.
  std::map<int, std::vector<std::pair<int, int>>> edge_corners;
  // Lines+points: the essential matrix of I_P and I_N (keyed by I_P's route position) from I_P's
  // corners tracked into I_N; nullopt when it could not be estimated. See PointsEdgeFraction.
  std::map<int, std::optional<Eigen::Matrix3d>> edge_essential;
  // MI: key images at the control level (route position), see ControlImage.
  std::map<int, cv::Mat> control_images;
  // MI: the zoom from key image k to k + 1 (EdgeZoom), nullopt where it is not measured.
  std::map<int, std::optional<double>> edge_zooms;

  Impl(const NavRoute& r, const NavigatorOptions& options)
      : route(r), o(options), shaper(options.velocity), fx(r.camera.fx), fy(r.camera.fy), cx(r.camera.cx), cy(r.camera.cy),
        distorted(!r.camera.distortion.empty() &&
                  std::any_of(r.camera.distortion.begin(), r.camera.distortion.end(), [](double d) { return d != 0; })) {
    if (r.family != KeyFamily::kMi) detector = std::make_unique<LineDetector>();
    any_key_has_points = std::any_of(r.keys.begin(), r.keys.end(), [](const NavKey& k) { return k.orb.size() > 0; });
  }

  int n_keys() const { return int(route.keys.size()); }
  // The features of key image k the line families match: its lines, and for lines+points its
  // corners.
  int KeyFeatures(int k) const {
    const NavKey& key = route.keys[size_t(k)];
    return key.lines.size() + int(route.family == KeyFamily::kLinesPoints ? key.corners.size() : 0);
  }
  bool family_is_mi() const { return route.family == KeyFamily::kMi; }
  bool weighted_law() const { return route.family == KeyFamily::kLinesPoints && o.law == CombineLaw::kWeighted; }
  // LocalizationOptions::expansion_veto, or the weighted law's (NavigatorOptions::weighted_expansion_veto).
  double expansion_veto() const { return weighted_law() ? o.weighted_expansion_veto : o.localization.expansion_veto; }
  // The lines' law weights: NavigatorOptions::weights, with the weighted law's
  // NavigatorOptions::weighted_nn_line_cap.
  LawWeights LinesWeights() const {
    LawWeights w = o.weights;
    if (weighted_law()) w.nn_line_cap = o.weighted_nn_line_cap;
    return w;
  }
  // LocalizationOptions::turned_first_track_rad, or the weighted law's
  // (NavigatorOptions::weighted_turned_first_track_rad).
  double turned_first_track() const {
    return weighted_law() ? o.weighted_turned_first_track_rad : o.localization.turned_first_track_rad;
  }
  // MI's image rule switches about halfway to I_NN: it holds (I_P, I_N) from the middle of an
  // edge to the middle of the next. Where the place along the edge is known (Anchored), MI
  // switches at I_N's place, as the other families do.
  bool MiHalfway() const { return family_is_mi() && !Anchored(); }

  // The current image prepared once for every comparison.
  struct Current {
    cv::Mat gray;
    DetectedLines lines;
    std::optional<TrackingImage> tracking;
    // MI: the reduced image (mi_image: through NormalizeMiGain where the route's are) and its
    // self-MI; mi_score the reduced image as it is, for initial localization (see
    // NavRouteOptions::mi_gain_normalize), and its self-MI.
    cv::Mat mi_image, mi_score;
    double mi_self = 0;
    mutable double mi_score_self = -1;  // < 0: not computed yet (Score computes it)
  };

  StatusOr<Current> Prepare(const cv::Mat& image) {
    if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
      return InvalidArgument("navigation needs an 8-bit gray or BGR image");
    }
    if (image.cols != route.camera.width || image.rows != route.camera.height) {
      return InvalidArgument("image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + ", the route's camera " +
                             std::to_string(route.camera.width) + "x" + std::to_string(route.camera.height));
    }
    Current c;
    if (image.channels() == 3) {
      cv::cvtColor(image, c.gray, cv::COLOR_BGR2GRAY);
    } else {
      c.gray = image;
    }
    if (route.family == KeyFamily::kMi) {
      if (route.mi_downscale == 1) {
        c.mi_score = c.gray;
      } else {
        cv::resize(c.gray, c.mi_score, cv::Size(), 1.0 / route.mi_downscale, 1.0 / route.mi_downscale, cv::INTER_AREA);
      }
      c.mi_image = c.mi_score;
      if (route.mi_gain_normalized) {
        VMAP_ASSIGN_OR_RETURN(c.mi_image, NormalizeMiGain(c.mi_score));
      }
      VMAP_ASSIGN_OR_RETURN(c.mi_self, MutualInformation(c.mi_image, c.mi_image));
      if (!route.mi_gain_normalized) c.mi_score_self = c.mi_self;
      return c;
    }
    VMAP_ASSIGN_OR_RETURN(c.lines, detector->Detect(c.gray));
    if (route.family == KeyFamily::kLinesPoints) c.tracking = PrepareCurrentTracking(c.gray);
    return c;
  }

  Eigen::Vector2d Normalize(const Eigen::Vector2d& px) const {
    if (!distorted) return {(px.x() - cx) / fx, (px.y() - cy) / fy};
    const auto n = NormalizePoints({cv::Point2f(float(px.x()), float(px.y()))}, route.camera);
    return {n[0].x, n[0].y};
  }
  double NormalizeX(const cv::Point2f& px) const { return Normalize({px.x, px.y}).x(); }
  PolarLine Polar(const LineSegment2& s) const { return PolarLine::FromPoints(Normalize(s.start), Normalize(s.end)); }

  // ---- Initial localization (4.1-4.3, 5.2.3.1, 6.2.3.1, 7.2.2.1) ----

  MiRegistrationOptions RegistrationOptions(bool coarse) const {
    MiRegistrationOptions r;
    r.levels = coarse ? 2 : 3;
    r.max_iterations_per_level = coarse ? 4 : 10;
    r.tolerance_px = 0.05;
    return r;
  }

  // f(I_a, I_k): matched features (lines, lines+points) or normalized MI (MI; verified ORB points
  // while score_by_points).
  double Score(const Current& c, int k) {
    const NavKey& key = route.keys[size_t(k)];
    if (route.family == KeyFamily::kMi && !score_by_points) {
      if (c.mi_score_self < 0) {
        auto self = MutualInformation(c.mi_score, c.mi_score);
        c.mi_score_self = self.ok() ? *self : 0.0;
      }
      // A route built without LoadNavRoute may carry only mi_image.
      const cv::Mat& scored = key.mi_score_image.empty() ? key.mi_image : key.mi_score_image;
      auto r = RegisterMi(c.mi_score, scored, RegistrationOptions(false));
      if (!r.ok() || c.mi_score_self <= 0) return 0;
      if (o.localization.robust_mi_initial) {
        auto robust = OcclusionRobustMi(c.mi_score, scored, r->shift);
        return robust.ok() ? robust->ratio : 0.0;
      }
      return r->mi / c.mi_score_self;
    }
    const std::vector<LineMatch> lines = MatchLines(c.lines, key.lines);
    double s = double(lines.size());
    // The scale of the shared pattern, current over key image (Expansion): the verified ORB
    // points when there are enough (they are better placed), else the lines' midpoints.
    double expansion = 0;
    if (route.family == KeyFamily::kLinesPoints || score_by_points) {
      if (!current_orb_) current_orb_ = DetectOrb(c.gray);
      const auto m = MatchDescribedPoints(*current_orb_, key.orb);
      if (m.size() >= 5) {
        std::vector<cv::Point2f> a, b;
        for (const auto& p : m) {
          a.push_back(current_orb_->points[size_t(p.a)]);
          b.push_back(key.orb.points[size_t(p.b)]);
        }
        auto e = EstimateEssentialRansac(a, b, route.camera);
        if (e.ok()) {
          s += e->num_inliers;
          if (o.localization.scale_sigma > 0 && e->num_inliers >= 12) expansion = Expansion(b, a, e->inlier_mask);
        } else {
          // No motion at all (the view is the key image's own, as when teach frames are replayed):
          // every epipolar geometry fits, the estimate fails, and the points that did not move
          // count (an MI route, scored by points alone, put teach frame 0 at key images 1-2).
          constexpr double kStillPx = 1.0;
          for (size_t i = 0; i < a.size(); ++i) s += cv::norm(a[i] - b[i]) <= kStillPx;
        }
      }
    }
    // vmap rule: features matched at another scale were seen from another distance. Scale-
    // invariant matching scores a key image 1.4 m nearer a notice board as well as the right one
    // (or better: people in view hid the rest), and the robot started 1.4 m "ahead" (simulator
    // room, lines+points). The score is weighted by exp(-ln(s)^2 / (2 sigma^2)).
    if (o.localization.scale_sigma > 0 && expansion <= 0) {
      std::vector<cv::Point2f> a, b;
      for (const auto& x : lines) {
        const Eigen::Vector2d pa = c.lines.segments[size_t(x.a)].Midpoint(), pb = key.lines.segments[size_t(x.b)].Midpoint();
        a.emplace_back(float(pa.x()), float(pa.y()));
        b.emplace_back(float(pb.x()), float(pb.y()));
      }
      expansion = Expansion(b, a, std::vector<uint8_t>(a.size(), 1));
    }
    if (o.localization.scale_sigma > 0 && expansion > 0) {
      const double l = std::log(expansion) / o.localization.scale_sigma;
      s *= std::exp(-0.5 * l * l);
    }
    return s;
  }
  std::optional<DescribedPoints> current_orb_;
  // MI: Score counts verified ORB points instead of MI (LocalizationOptions::mi_initial_points).
  bool score_by_points = false;
  // Some key image has ORB points (NavRouteOptions::mi_points); set once in the constructor.
  bool any_key_has_points = false;

  // MI with mi_initial_points: localize by the key images' ORB points, and by MI where the
  // points' best shares fewer than min_initial_matches.
  InitialLocalization Localize(const Current& c, std::optional<int> near = std::nullopt) {
    const auto t0 = Clock::now();
    if (family_is_mi() && o.localization.mi_initial_points && any_key_has_points) {
      score_by_points = true;
      InitialLocalization r = LocalizeBy(c, near);
      score_by_points = false;
      r.by_points = true;
      if (r.ok) return r;
    }
    InitialLocalization r = LocalizeBy(c, near);
    r.ms = MsSince(t0);  // with the points' try
    return r;
  }

  // `near`: relocalization after a stop for lost: the robot stood still since it lost the route
  // at I_P = near, so only the key images within relocalize_window of it are candidates (the
  // whole-route search put MI runs 10 key images back, or at the route's last edge, while a
  // walker stood in view). nullopt: the whole route (initial localization).
  InitialLocalization LocalizeBy(const Current& c, std::optional<int> near) {
    const auto t0 = Clock::now();
    current_orb_.reset();
    InitialLocalization r;
    const int n = n_keys();
    std::vector<int> candidates(static_cast<size_t>(n));
    std::iota(candidates.begin(), candidates.end(), 0);
    const int shortlist = o.localization.shortlist;
    int lo = 0, hi = n - 1;  // the climb stays within [lo, hi]
    bool shortlisted = false;
    if (near && o.localization.relocalize_window > 0) {
      lo = std::max(0, *near - o.localization.relocalize_window);
      hi = std::min(n - 1, *near + 1 + o.localization.relocalize_window);
      candidates.assign(size_t(hi - lo + 1), 0);
      std::iota(candidates.begin(), candidates.end(), lo);
    } else if (shortlist > 0 && shortlist < n) {
      const cv::Mat d = ShortlistDescriptor(c.gray);
      std::vector<double> corr(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k) corr[size_t(k)] = d.dot(route.keys[size_t(k)].thumbnail);
      std::partial_sort(candidates.begin(), candidates.begin() + shortlist, candidates.end(),
                        [&](int a, int b) { return corr[size_t(a)] > corr[size_t(b)]; });
      candidates.resize(size_t(shortlist));
      shortlisted = true;
    }
    std::map<int, double> scores;
    auto score = [&](int k) {
      auto it = scores.find(k);
      if (it != scores.end()) return it->second;
      const double s = Score(c, k);
      scores[k] = s;
      return s;
    };
    int best = -1;
    double best_score = -1;
    // The best of `keys`, then the climb: the shortlist's best is a start, not the answer. The
    // global descriptor is a whole-image correlation, and a person in view or a light change can
    // leave the right key image out of the shortlist while its neighbour is in it. Climb along
    // the route while a neighbour scores higher (room, a walker in view: the shortlist's best
    // was 1.5 m ahead of the robot and its neighbours, scored only afterwards, beat it).
    auto search = [&](const std::vector<int>& keys) {
      for (int k : keys) {
        const double s = score(k);
        if (s > best_score) {
          best_score = s;
          best = k;
        }
      }
      for (;;) {
        int up = best;
        for (int k : {best - 1, best + 1}) {
          if (k >= lo && k <= hi && score(k) > score(up)) up = k;
        }
        if (up == best) break;
        best = up;
        best_score = score(up);
      }
    };
    search(candidates);
    // A shortlist that holds no key image near the robot: its best shares few features or has a
    // low MI, and every key image is scored (LocalizationOptions::shortlist_min_matches,
    // shortlist_min_mi).
    const bool by_mi = family_is_mi() && !score_by_points;
    const bool weak = by_mi ? best_score < o.localization.shortlist_min_mi : best_score < o.localization.shortlist_min_matches;
    if (shortlisted && weak) {
      std::vector<int> all(static_cast<size_t>(n));
      std::iota(all.begin(), all.end(), 0);
      search(all);
      r.whole_route = true;
    }
    // The better neighbour j of i; (I_P, I_N) = (I_j, I_i) if i > j, else (I_i, I_j).
    int j;
    if (best == 0) {
      j = 1;
    } else if (best == n - 1) {
      j = n - 2;
    } else {
      j = score(best - 1) > score(best + 1) ? best - 1 : best + 1;
    }
    r.best = best;
    r.best_score = best_score;
    r.prev = std::min(best, j);
    r.next = r.prev + 1;
    r.candidates = int(scores.size());
    r.scores.assign(scores.begin(), scores.end());
    std::stable_sort(r.scores.begin(), r.scores.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    r.ok = by_mi ? best_score >= o.localization.min_initial_mi_ratio : best_score >= o.localization.min_initial_matches;
    r.ms = MsSince(t0);
    return r;
  }

  void EnterSegment(int p, bool by_switch) {
    // A switch that came late (more odometry in the edge left than its taught length) credits the
    // excess to the next edge: the gate on the next switch then does not add to the delay.
    double carried = 0;
    if (by_switch && switch_gated && p > 0) {
      const double left = SwitchSpan(p - 1);
      if (left > 0) carried = std::max(0.0, since_switch - left);
      // MI, where the place is known: an image rule that switched before I_N's place keeps the
      // robot that far behind the new I_P (with the early part dropped, MI's early switches in
      // the turns, where nothing is measured, added up: 22 teach frames ahead in room's second
      // turn). Lines, and lines + points least squares, too (NavigatorOptions::carry_early_switch).
      const bool keep_early = family_is_mi() || (o.carry_early_switch && !weighted_law());
      if (left > 0 && keep_early && Anchored()) carried = std::max(-left, since_switch - left);
    }
    // The candidate's offset holds across switches only where the place is known (since_switch
    // then moves on by the edge's length, as the place does).
    if (!Anchored() || !by_switch) place_candidate.reset();
    if (!Anchored() || !by_switch) place_outlier.reset();
    prev = p;
    if (!by_switch) last_switch_by_low_mi = false;
    if (!by_switch) since_anchor = since_lines_anchor = std::numeric_limits<double>::infinity();
    since_switch = carried;
    switch_gated = by_switch;
    switch_votes = 0;
    // The view-ahead votes hold across an image switch (the view that shared little with the old
    // pair has run further ahead still; reset there too, the CI room's lines at every 4th frame
    // fell 3 key images behind instead of 2), not across a relocalization or a move.
    if (!by_switch) view_ahead_votes = 0;
    collapsed_since.reset();
    end_segment_armed = false;
    end_remaining = -1;
    if (prev + 1 == n_keys() - 1) {
      const double len = route.edges[size_t(prev)].length_m;
      if (len >= 0) {
        end_remaining = by_switch ? len : 0.5 * len;
        end_segment_armed = true;
      }
    }
    // Drop KLT predictions and control images of key images that are no longer compared.
    DropUncompared(predicted);
    DropUncompared(edge_corners);
    DropUncompared(edge_essential);
    DropUncompared(control_images);
  }

  // The odometry switch rule's length test: the odometry since the last switch exceeds
  // odometry_switch_factor times the edge (I_P, I_N)'s taught length plus the margin (factor 0:
  // the rule is off), or, where the place along the edge is trusted (Anchored), the length itself.
  bool OdometryPastEdge() const {
    const double len = route.edges[size_t(prev)].length_m;
    if (!(len > 0)) return false;
    if (Anchored()) return since_switch > len;
    // MI's switches race ahead where the view matches little: the fallback pushed on from them
    // (room MI 0-2 of 5 runs succeeded with it at 1 and 1.5 switch spans).
    if (family_is_mi()) return false;
    return o.localization.odometry_switch_factor > 0 &&
           since_switch > o.localization.odometry_switch_factor * len + o.localization.odometry_switch_margin_m;
  }

  // The odometry the robot is expected to cover from a switch onto edge p to the next switch: the
  // edge's taught length where the rules switch at I_N's place (lines, lines+points). MI's rule
  // switches about halfway to I_NN, so from the middle of edge p to the middle of edge p + 1.
  double SwitchSpan(int p) const {
    const double len = route.edges[size_t(p)].length_m;
    if (!MiHalfway() || len <= 0 || size_t(p + 1) >= route.edges.size()) return len;
    const double next = route.edges[size_t(p + 1)].length_m;
    return next > 0 ? 0.5 * (len + next) : len;
  }

  // The heading change of the key images' odometry over edge q (from key image q to q + 1);
  // nullopt where either has no odometry.
  std::optional<double> EdgeTurn(int q) const {
    const NavKey& a = route.keys[size_t(q)];
    const NavKey& b = route.keys[size_t(q + 1)];
    if (!a.odometry || !b.odometry) return std::nullopt;
    return std::remainder(b.odometry->theta - a.odometry->theta, 2 * M_PI);
  }

  // The taught path's curvature from key image p on: the heading change of the key images'
  // odometry over the path length, from p to p + 1, or on to the first key image more than
  // kMinCurvatureSpan m from p (facing plain walls select-keys makes every teach frame a key
  // image, 2 cm apart at 15 frames/s: edges that short carry no usable heading change, and the
  // turn into room_corridor's corridor got no feed-forward at all). nullopt without odometry.
  std::optional<double> PathCurvature(int p) const {
    constexpr double kMinCurvatureSpan = 0.02;
    const NavKey& a = route.keys[size_t(p)];
    if (!a.odometry) return std::nullopt;
    double len = 0;
    for (int q = p; q + 1 < n_keys(); ++q) {
      const NavKey& b = route.keys[size_t(q + 1)];
      const double e = route.edges[size_t(q)].length_m;
      if (!b.odometry || !(e >= 0)) return std::nullopt;
      len += e;
      if (len > kMinCurvatureSpan) return std::remainder(b.odometry->theta - a.odometry->theta, 2 * M_PI) / len;
    }
    return std::nullopt;
  }

  // The taught path's curvature under the robot, as the feed-forward takes it: the edge (I_P,
  // I_N)'s (PathCurvature), or where MI's rule holds the pair (MiHalfway) the mean of that edge's
  // and the next's. MI's rule keeps (I_P, I_N) from about the middle of that edge to the middle of
  // the next (it switches halfway to I_NN): the path under the robot is the second half of the
  // one and the first half of the other. With the first edge's alone the turn came late by half
  // an edge and the law, rotation-only, steered towards key images behind the robot
  // (room_corridor MI, 3 of 7 seeds 40-95 cm wide; with the mean and MI's switch gate,
  // min_switch_fraction: 7 of 7 reach the end, 6 within 10 cm; with the mean alone 5). On the
  // last edge (no I_NN) the first edge's alone. nullopt without odometry.
  std::optional<double> CurvatureUnderRobot() const {
    const auto k = PathCurvature(prev);
    if (!k || !MiHalfway()) return k;
    const auto k2 = PathCurvature(prev + 1);
    return k2 ? 0.5 * (*k + *k2) : *k;
  }

  // The taught heading at the robot's place (since_switch along the edge (I_P, I_N)), the key
  // images' odometry heading interpolated along the edge; nullopt without it or an edge.
  std::optional<double> HeadingHere() const {
    if (prev < 0 || prev + 1 >= n_keys()) return std::nullopt;
    const NavKey& kp = route.keys[size_t(prev)];
    const double len = route.edges[size_t(prev)].length_m;
    const auto dn = EdgeTurn(prev);
    if (!dn || !(len > 0)) return std::nullopt;
    return kp.odometry->theta + std::clamp(since_switch / len, 0.0, 1.0) * *dn;
  }

  // The taught heading `place` m along the taught path from I_P, on past I_N over the next edges
  // (the key images' odometry heading interpolated along each; an edge of no length turns all at
  // once); nullopt without odometry.
  std::optional<double> HeadingAt(double place) const {
    if (prev < 0 || prev + 1 >= n_keys()) return std::nullopt;
    double pos = std::max(0.0, place);
    for (int q = prev; q + 1 < n_keys(); ++q) {
      const auto dn = EdgeTurn(q);
      const double len = route.edges[size_t(q)].length_m;
      if (!dn || len < 0) return std::nullopt;
      if (pos <= len || q + 2 >= n_keys()) {
        return route.keys[size_t(q)].odometry->theta + (len > 0 ? std::clamp(pos / len, 0.0, 1.0) : 1.0) * *dn;
      }
      pos -= len;
    }
    return std::nullopt;
  }

  // What the law gives on the taught path at the robot's place (since_switch along the edge
  // (I_P, I_N)), or at `place` m past I_P (HeadingAt): see LeadCompensation. nullopt without the
  // key images' odometry.
  std::optional<double> LawLead(std::optional<double> place = std::nullopt) const {
    const auto at = place ? HeadingAt(*place) : HeadingHere();
    if (!at) return std::nullopt;
    const double here = *at;
    const NavKey& kn = route.keys[size_t(prev + 1)];
    double lead = o.weights.lambda * std::remainder(kn.odometry->theta - here, 2 * M_PI);
    if (prev + 2 < n_keys()) {
      const NavKey& knn = route.keys[size_t(prev + 2)];
      if (!knn.odometry) return std::nullopt;
      const auto [wn, wnn] = SideWeights(true, true, o.weights.h1, o.weights.h2);
      lead = wn * lead + wnn * o.weights.lambda * std::remainder(knn.odometry->theta - here, 2 * M_PI);
    }
    return lead;
  }

  // The taught heading change from the robot's place (since_switch along (I_P, I_N)) to d m
  // further along the taught path, the key images' odometry heading interpolated along each edge
  // (an edge of no length turns all at once). nullopt without odometry.
  std::optional<double> HeadingChangeAhead(double d) const {
    double acc = 0, remaining = d, pos = since_switch;
    for (int q = prev; q + 1 < n_keys() && remaining > 0; ++q, pos = 0) {
      const auto dth = EdgeTurn(q);
      if (!dth) return std::nullopt;
      const double len = route.edges[size_t(q)].length_m;
      if (!(len > 0)) {
        acc += *dth;
        continue;
      }
      const double at = std::clamp(pos, 0.0, len);
      const double take = std::min(remaining, len - at);
      acc += *dth * take / len;
      remaining -= take;
    }
    return acc;
  }

  // The taught path still ahead of the robot's place: the edges from I_P on less since_switch;
  // infinite where an edge ahead has no taught length (a map without odometry: taken as 0, every
  // place was within kBlindFinishM of the end, and an MI replay sharing nothing with its key
  // images, normalized MI 0.01 for 7 s, was never lost).
  double RemainingRoute() const {
    double left = 0;
    for (int q = prev; q + 1 < n_keys(); ++q) {
      const double len = route.edges[size_t(q)].length_m;
      if (len < 0) return std::numeric_limits<double>::infinity();
      left += len;
    }
    return left - since_switch;
  }

  // Whether the switch just made (by the odometry rule, or not) moves on once more: see Step.
  // Right after a switch since_switch is only what that switch came late, 0 when the edge it left
  // was entered by an initial localization (EnterSegment carries nothing then).
  bool CatchUp(bool by_odometry, double travelled) const {
    if (MiHalfway() || prev + 2 >= n_keys()) return false;
    const double len = route.edges[size_t(prev)].length_m;
    if (!(len > 0) || since_switch <= len) return false;
    return by_odometry || len < o.localization.switch_frames * travelled;
  }

  // Removes the entries of key images other than I_P, I_N, I_NN from a per-key cache.
  template <typename T>
  void DropUncompared(std::map<int, T>& cache) const {
    std::erase_if(cache, [this](const auto& e) { return e.first < prev || e.first > prev + 2; });
  }

  // ---- Per-frame measurement against I_P, I_N, I_NN ----

  struct Tracked {
    std::vector<uint8_t> inlier;     // per corner of the key image
    std::vector<cv::Point2f> where;  // its position in I_a (valid where inlier)
    int count = 0;
    bool pose_known = false;         // enough inliers to estimate the relative pose
    bool ahead = false;              // the camera of I_a is ahead of the key image's (see Ahead)
    double expansion = 0;            // median distance ratio of inlier pairs, I_a over the key image
  };

  // The rotation about the vertical from key image k to the view that the two images' shift
  // shows (LocalizationOptions::view_key_rotation); nullopt where the correlation's peak is weak.
  std::optional<double> ShiftRotation(int k, const Current& c) const {
    const NavKey& key = route.keys[size_t(k)];
    if (!key.reference || !c.tracking) return std::nullopt;
    constexpr double kScale = 0.25;
    cv::Mat a, b, window;
    cv::resize(key.reference->image.intensity, a, {}, kScale, kScale, cv::INTER_AREA);
    cv::resize(c.tracking->intensity, b, a.size(), 0, 0, cv::INTER_AREA);
    cv::createHanningWindow(window, a.size(), CV_32F);
    double response = 0;
    const cv::Point2d shift = cv::phaseCorrelate(a, b, window, &response);
    if (!(response > o.localization.view_rotation_min_response)) return std::nullopt;
    // A rotation by a moves the principal point's bearing to the side by a.
    return BearingOfShift(shift.x / kScale, route.camera);
  }

  // Where key image k's corners are first looked for in the view: their own positions, or where
  // the rotation about the vertical from k to the view moves them (a corner the rotation takes
  // behind the camera stays where it is). The rotation is the view's own
  // (LocalizationOptions::view_key_rotation), else with predict_key_rotation the taught heading
  // at the robot's place less k's.
  std::vector<cv::Point2f> FirstPrediction(int k, const Current& c) const {
    const NavKey& key = route.keys[size_t(k)];
    std::optional<double> turn;
    if (o.localization.view_key_rotation) turn = ShiftRotation(k, c);
    if (!turn && o.localization.predict_key_rotation && key.odometry) {
      if (const auto here = HeadingHere()) turn = std::remainder(*here - key.odometry->theta, 2 * M_PI);
    }
    if (!turn) return key.corners;
    // The view is turned by the rotation (counter-clockwise) from the key image: a bearing to the
    // right of the key image's optical axis is that much more to the right of the view's.
    return TurnPixelsAboutVertical(key.corners, *turn, route.camera);
  }

  // A key image's first track (its corners from where FirstPrediction puts them) where the view
  // is turned from it by more than turned_first_track() (the rotation the two images' shift
  // shows, ShiftRotation): the corners are tracked again from where that rotation puts them, and
  // each keeps the track whose patch matches better (the refinement's lower residual) where the
  // two land more than kApartPx apart; a corner only the second finds is added. From no motion
  // KLT's pyramid reaches about 25 px; beyond that it loses the corners or keeps some stuck near
  // no motion, which the essential matrix's RANSAC cannot tell from a pure translation.
  // The shift is one phase correlation, and on a repetitive pattern it can lock onto the
  // pattern's period: on the desk's checkerboard it read 109 px (0.26 rad) where the poses give
  // 0.03, and each of the 55 corners the second track moved landed about 95 px off, two squares,
  // on a corner that matched better. So the merged set is kept only where the essential matrix's
  // RANSAC finds no fewer inliers in it than in the first track alone (there 135 against 188).
  void AddTurnedFirstTracks(int k, const Current& c, std::vector<TrackedPoint>* tr) const {
    constexpr double kApartPx = 2.0;
    const double min_turn = turned_first_track();
    // With view_key_rotation the first track already starts where the shift puts the corners.
    if (!(min_turn > 0) || o.localization.view_key_rotation) return;
    const std::optional<double> turn = ShiftRotation(k, c);
    if (!turn || !(std::abs(*turn) > min_turn)) return;
    const NavKey& key = route.keys[size_t(k)];
    const std::vector<cv::Point2f> turned = TurnPixelsAboutVertical(key.corners, *turn, route.camera);
    std::vector<TrackedPoint> merged = *tr;
    std::vector<int> at(key.corners.size(), -1);
    for (size_t i = 0; i < merged.size(); ++i) at[size_t(merged[i].index)] = int(i);
    bool changed = false;
    for (const TrackedPoint& q : TrackCorners(*key.reference, *c.tracking, {}, &turned)) {
      int& i = at[size_t(q.index)];
      if (i < 0) {
        merged.push_back(q);
        i = int(merged.size()) - 1;
        changed = true;
        continue;
      }
      TrackedPoint& t = merged[size_t(i)];
      if (q.residual < t.residual && cv::norm(q.position - t.position) > kApartPx) {
        t = q;
        changed = true;
      }
    }
    if (!changed || EssentialInliers(key, merged) < EssentialInliers(key, *tr)) return;
    std::sort(merged.begin(), merged.end(),
              [](const TrackedPoint& a, const TrackedPoint& b) { return a.index < b.index; });
    *tr = std::move(merged);
  }

  // The essential matrix's RANSAC over `key`'s corners (into `a`) and where `tr` tracked them
  // into the view (into `b`), in tr's order; nullopt below 5 pairs or where it finds no model.
  std::optional<EssentialRansacResult> FitTracked(const NavKey& key, const std::vector<TrackedPoint>& tr,
                                                  std::vector<cv::Point2f>* a, std::vector<cv::Point2f>* b) const {
    for (const auto& p : tr) {
      a->push_back(key.corners[size_t(p.index)]);
      b->push_back(p.position);
    }
    if (a->size() < 5) return std::nullopt;
    auto e = EstimateEssentialRansac(*a, *b, route.camera);
    if (!e.ok()) return std::nullopt;
    return std::move(*e);
  }

  // How many of `key`'s corners tracked to `tr` the essential matrix's RANSAC keeps (0 where it
  // finds no model).
  int EssentialInliers(const NavKey& key, const std::vector<TrackedPoint>& tr) const {
    std::vector<cv::Point2f> a, b;
    const auto e = FitTracked(key, tr, &a, &b);
    return e ? e->num_inliers : 0;
  }

  // `pose`: also estimate the relative pose (pose_known, ahead). Only I_N's is used (the switching
  // rule), and it is the costliest part of a tracking after the KLT itself.
  Tracked Track(const Current& c, int k, bool pose) {
    const NavKey& key = route.keys[size_t(k)];
    Tracked t;
    t.inlier.assign(key.corners.size(), 0);
    t.where.assign(key.corners.size(), cv::Point2f());
    if (key.corners.empty()) return t;
    auto pit = predicted.find(k);
    const bool first = pit == predicted.end();
    if (first) pit = predicted.emplace(k, FirstPrediction(k, c)).first;
    std::vector<TrackedPoint> tr = TrackCorners(*key.reference, *c.tracking, {}, &pit->second);
    if (first) AddTurnedFirstTracks(k, c, &tr);
    std::vector<cv::Point2f> a, b;
    const auto e = FitTracked(key, tr, &a, &b);
    if (!e) return t;
    for (size_t i = 0; i < tr.size(); ++i) {
      if (!e->inlier_mask[i]) continue;
      const size_t idx = size_t(tr[i].index);
      t.inlier[idx] = 1;
      t.where[idx] = tr[i].position;
      pit->second[idx] = tr[i].position;
      ++t.count;
    }
    if (pose && t.count >= o.localization.min_pose_points) {
      t.expansion = Expansion(a, b, e->inlier_mask);
      const std::optional<bool> ahead = Ahead(a, b, e->inlier_mask);
      t.pose_known = ahead.has_value();
      t.ahead = ahead.value_or(false);
    }
    return t;
  }

  // How much larger the inliers' pattern is in I_a than in the key image: the median, over pairs
  // of inliers, of their distance in I_a over their distance in the key image. Driving forward
  // the view expands: above 1 the camera is closer to the scene than the key image's. A rotation
  // hardly changes it, a sideways step neither.
  static double Expansion(const std::vector<cv::Point2f>& key_px, const std::vector<cv::Point2f>& a_px,
                          const std::vector<uint8_t>& mask) {
    std::vector<size_t> in;
    for (size_t i = 0; i < mask.size(); ++i) {
      if (mask[i]) in.push_back(i);
    }
    const size_t n = in.size();
    if (n < 4) return 0;
    std::vector<double> ratio;
    ratio.reserve(2 * n);
    // Each inlier with the ones a third and a half of the list away: 2n pairs, spread over the image.
    for (size_t step : {n / 3, n / 2}) {
      for (size_t i = 0; i < n; ++i) {
        const size_t a = in[i], b = in[(i + step) % n];
        const double dk = cv::norm(key_px[a] - key_px[b]);
        if (dk < 20) continue;  // px: too short for a stable ratio
        ratio.push_back(cv::norm(a_px[a] - a_px[b]) / dk);
      }
    }
    if (ratio.size() < 8) return 0;
    std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
    return ratio[ratio.size() / 2];
  }

  // Whether the camera of the second view (I_a) is ahead of the first's (a key image) along the
  // first's optical axis: the essential matrix of the inlier correspondences decomposed with the
  // cheirality check (cv::recoverPose) gives the direction of the second camera's centre in the
  // first's frame; "ahead" needs it within 60 degrees of the optical axis so that sideways noise
  // of a short baseline does not count.
  std::optional<bool> Ahead(const std::vector<cv::Point2f>& key_px, const std::vector<cv::Point2f>& a_px,
                            const std::vector<uint8_t>& mask) const {
    std::vector<cv::Point2d> k, a;
    const auto nk = NormalizePoints(key_px, route.camera), na = NormalizePoints(a_px, route.camera);
    for (size_t i = 0; i < mask.size(); ++i) {
      if (!mask[i]) continue;
      k.push_back(nk[i]);
      a.push_back(na[i]);
    }
    if (k.size() < 8) return std::nullopt;
    cv::Mat inl;
    const ScopedOpenCvRngSeed seeded;
    const cv::Mat E = cv::findEssentialMat(k, a, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999, 1.5 / route.camera.fx, inl);
    if (E.rows != 3 || E.cols != 3) return std::nullopt;
    cv::Mat R, t;
    const int good = cv::recoverPose(E, k, a, R, t, 1.0, cv::Point2d(0, 0), inl);
    if (good < o.localization.min_pose_points) return std::nullopt;
    // x_a = R x_key + t: the centre of I_a's camera in the key's frame is -R^T t.
    const cv::Mat c = -R.t() * t;
    const double n = cv::norm(c);
    return n > 0 && c.at<double>(2) / n > 0.5;
  }

  // The place along the edge from one pair of features (lines or scene points) seen in I_P, I_N
  // and I_a, d_* their bearing differences (see EdgeFraction): appended to `f` where the pair is
  // in the same order in all three views, kPairMinDistance apart in each and expanding by
  // kPairMinExpansion at least between I_P and I_N (far ones say little).
  static constexpr double kPairMinDistance = 0.02;   // rad (normalized image units: about 10 px)
  static constexpr double kPairMinExpansion = 0.02;  // |d_N / d_P - 1|
  static void AddPairFraction(double dp, double dn, double da, std::vector<double>& f) {
    if (!(dn * dp > 0 && dn * da > 0)) return;
    if (std::abs(dn) < kPairMinDistance || std::abs(dp) < kPairMinDistance || std::abs(da) < kPairMinDistance) return;
    if (std::abs(dn / dp - 1) < kPairMinExpansion) return;
    const double ip = 1 / std::abs(dp), in = 1 / std::abs(dn), ia = 1 / std::abs(da);
    f.push_back((ip - ia) / (ip - in));
  }

  // The median of the pairs' places; nullopt below 8 pairs or when they disagree (median absolute
  // deviation over 0.2: an edge of a turn, a few features mismatched).
  static std::optional<double> AgreedFraction(std::vector<double>& f) {
    constexpr size_t kMinPairs = 8;
    constexpr double kMaxDeviation = 0.2;
    if (f.size() < kMinPairs) return std::nullopt;
    std::nth_element(f.begin(), f.begin() + f.size() / 2, f.end());
    const double median = f[f.size() / 2];
    for (double& x : f) x = std::abs(x - median);
    std::nth_element(f.begin(), f.begin() + f.size() / 2, f.end());
    if (f[f.size() / 2] > kMaxDeviation) return std::nullopt;
    return median;
  }

  // The robot's place along the edge (I_P, I_N) by the view's expansion: 0 at I_P's place, 1 at
  // I_N's, above 1 past it. Two near-vertical lines at depth Z lie D / Z apart in the image, so
  // 1/d falls linearly as the camera drives towards them, and (1/d_P - 1/d_a) / (1/d_P - 1/d_N)
  // is the fraction of the edge driven whatever D and Z are. d is measured between the lines'
  // bearings, which a rotation of the robot shifts alike (image abscissae put I_a 1-1.3 edges
  // ahead in a turn of the room where it was 0-1 behind); a sideways step changes the distances
  // of lines at different depths on a side wall (0.14 m off the corridor's path: 0.1 m along
  // it). The median over the pairs of lines seen in I_P, I_a and I_N (AddPairFraction,
  // AgreedFraction).
  std::optional<double> EdgeFraction(const std::vector<Joined>& three, const NavKey& kn, const NavKey& kp,
                                     const Current& c) const {
    constexpr double kMaxTilt = 0.17;  // |sin| of a line's angle to the image's vertical
    struct Vertical {
      double n, p, a;  // bearing (rad) of the line at the principal row in I_N, I_P, I_a
    };
    auto bearing = [&](const LineSegment2& seg) -> std::optional<double> {
      const PolarLine l = Polar(seg);
      const double cs = std::cos(l.theta);
      if (std::abs(std::sin(l.theta)) > kMaxTilt || std::abs(cs) < 1e-6) return std::nullopt;
      return std::atan(l.rho / cs);
    };
    std::vector<Vertical> v;
    for (const auto& j : three) {
      const auto xn = bearing(kn.lines.segments[size_t(j.key)]);
      const auto xp = bearing(kp.lines.segments[size_t(j.other)]);
      const auto xa = bearing(c.lines.segments[size_t(j.a)]);
      if (xn && xp && xa) v.push_back({*xn, *xp, *xa});
    }
    std::vector<double> f;
    for (size_t i = 0; i < v.size(); ++i) {
      for (size_t k = i + 1; k < v.size(); ++k) {
        AddPairFraction(v[i].p - v[k].p, v[i].n - v[k].n, v[i].a - v[k].a, f);
      }
    }
    return AgreedFraction(f);
  }

  // The essential matrix of the edge (I_P, I_N) at route position p: I_P's corners tracked into
  // I_N's image, 5-point RANSAC; nullopt when fewer than 16 tracks or inliers (kept per edge).
  const std::optional<Eigen::Matrix3d>& EdgeEssential(int p) {
    auto it = edge_essential.find(p);
    if (it != edge_essential.end()) return it->second;
    const NavKey& kp = route.keys[size_t(p)];
    const NavKey& kn = route.keys[size_t(p + 1)];
    std::optional<Eigen::Matrix3d> e;
    if (kp.reference && kn.reference) {
      constexpr int kMinTracks = 16;
      std::vector<cv::Point2f> a, b;
      for (const TrackedPoint& t : TrackCorners(*kp.reference, kn.reference->image)) {
        a.push_back(kp.corners[size_t(t.index)]);
        b.push_back(t.position);
      }
      if (a.size() >= size_t(kMinTracks)) {
        auto est = EstimateEssentialRansac(a, b, route.camera);
        if (est.ok() && est->num_inliers >= kMinTracks) e = est->essential;
      }
    }
    return edge_essential.emplace(p, e).first->second;
  }

  // Whether corner x of I_P and corner y of I_N (pixels) can be one scene point: within
  // corner_pair_epipolar_px (Sampson) of the edge's two-view geometry. True where that geometry
  // is unknown or the check is off.
  bool EpipolarPair(int p, const cv::Point2f& x, const cv::Point2f& y) {
    const double tol_px = o.localization.corner_pair_epipolar_px;
    if (tol_px <= 0) return true;
    const std::optional<Eigen::Matrix3d>& e = EdgeEssential(p);
    if (!e) return true;
    const Eigen::Vector2d u = Normalize({x.x, x.y}), w = Normalize({y.x, y.y});
    return SampsonDistance(*e, {u.x(), u.y()}, {w.x(), w.y()}) * 0.5 * (fx + fy) <= tol_px;
  }

  // The place along the edge (I_P, I_N) by the expansion of the corners, where the lines do not
  // tell it (EdgeFraction needs 8 pairs of near-vertical lines; the 20 s room teach run's views
  // hold 0-4, and lines + points measured no place on 330 of 330 frames of a CI run). As for the
  // lines: two scene points at depth Z lie D / Z apart in bearing, so (1/d_P - 1/d_a) /
  // (1/d_P - 1/d_N) is the fraction of the edge driven; d is a pair's difference of azimuth, or
  // of elevation, which a rotation about the vertical leaves alone. The corners of I_P and I_N
  // are detected apart: a corner of each tracked into I_a to within kSamePx of each other (the
  // nearest either way) is one scene point. KLT loses corners over a key-image edge, so the
  // pairs are found through I_a, on the frames of the edge until kEnoughCorners are known, and
  // kept for the edge; a pair must also fit the edge's two-view geometry (EpipolarPair,
  // LocalizationOptions::corner_pair_epipolar_px). The median over the point pairs, with the
  // lines' rules (AddPairFraction, AgreedFraction).
  std::optional<double> PointsEdgeFraction(const Current& c, int p, const Tracked& tn) {
    constexpr double kSamePx = 1.5;
    constexpr size_t kEnoughCorners = 24;
    if (tn.count < 3) return std::nullopt;
    const NavKey& kp = route.keys[size_t(p)];
    const NavKey& kn = route.keys[size_t(p + 1)];
    std::vector<std::pair<int, int>>& same = edge_corners[p];
    if (same.size() < kEnoughCorners) {
      const Tracked tp = Track(c, p, false);
      std::vector<int> ip, in;
      for (size_t i = 0; i < tp.inlier.size(); ++i) {
        if (tp.inlier[i]) ip.push_back(int(i));
      }
      for (size_t j = 0; j < tn.inlier.size(); ++j) {
        if (tn.inlier[j]) in.push_back(int(j));
      }
      auto nearest = [](const cv::Point2f& x, const std::vector<int>& idx, const std::vector<cv::Point2f>& where) {
        int best = -1;
        double d = std::numeric_limits<double>::infinity();
        for (int k : idx) {
          const double e = cv::norm(where[size_t(k)] - x);
          if (e < d) d = e, best = k;
        }
        return std::pair{best, d};
      };
      for (int i : ip) {
        const auto [j, d] = nearest(tp.where[size_t(i)], in, tn.where);
        if (j < 0 || d > kSamePx || nearest(tn.where[size_t(j)], ip, tp.where).first != i) continue;
        const bool known = std::any_of(same.begin(), same.end(), [&](const auto& s) { return s.first == i || s.second == j; });
        if (!known && EpipolarPair(p, kp.corners[size_t(i)], kn.corners[size_t(j)])) same.emplace_back(i, j);
      }
    }
    struct Bearing {
      double az, el;
    };
    auto bearing = [&](const cv::Point2f& px) {
      const Eigen::Vector2d x = Normalize({px.x, px.y});
      return Bearing{std::atan(x.x()), std::atan(x.y() / std::sqrt(1 + x.x() * x.x()))};
    };
    struct Three {
      Bearing p, n, a;
    };
    std::vector<Three> v;
    for (const auto& [i, j] : same) {
      if (!tn.inlier[size_t(j)]) continue;
      v.push_back({bearing(kp.corners[size_t(i)]), bearing(kn.corners[size_t(j)]), bearing(tn.where[size_t(j)])});
    }
    if (v.size() < size_t(o.localization.corner_place_min_corners)) return std::nullopt;
    std::vector<double> f;
    for (size_t i = 0; i < v.size(); ++i) {
      for (size_t k = i + 1; k < v.size(); ++k) {
        AddPairFraction(v[i].p.az - v[k].p.az, v[i].n.az - v[k].n.az, v[i].a.az - v[k].a.az, f);
        AddPairFraction(v[i].p.el - v[k].p.el, v[i].n.el - v[k].n.el, v[i].a.el - v[k].a.el, f);
      }
    }
    return AgreedFraction(f);
  }

  struct Measure {
    std::optional<double> edge_fraction;  // EdgeFraction (lines families)
    bool place_by_lines = false;  // edge_fraction is the lines' (EdgeFraction), not the corners'
    // Switching quantities (6.2.3.1, 7.2.2.1).
    int three_next = 0;   // n(I_a, I_N, I_NN)
    int three_prev = 0;   // n(I_P, I_a, I_N)
    int two_nn = 0;       // n(I_a, I_NN)
    int two_n = 0;        // n(I_a, I_N)
    int two_p = 0;        // n(I_P, I_a)
    double mi_n = 0, mi_nn = 0;  // normalized MI with I_N, I_NN
    bool pose_known = false; // lines+points: the relative pose of I_a and I_N was estimated
    bool passed_n = false;   // and puts I_a's camera centre ahead of I_N's
    std::optional<LawTerm> law;
    int law_lines = 0, law_points = 0;
    std::optional<double> omega_lines, omega_points;  // each family's term (NavStep)
  };

  Measure MeasureLines(const Current& c) {
    Measure m;
    const int p = prev, nx = prev + 1, nn = prev + 2;
    const bool has_nn = nn < n_keys();
    const NavKey& kp = route.keys[size_t(p)];
    const NavKey& kn = route.keys[size_t(nx)];
    const std::vector<LineMatch> n_a = MatchLines(kn.lines, c.lines);
    const std::vector<LineMatch> p_a = MatchLines(kp.lines, c.lines);
    m.two_n = int(n_a.size());
    m.two_p = int(p_a.size());
    // n(I_P, I_a, I_N): lines of I_N matched in I_P (precomputed) and in I_a.
    const std::vector<Joined> three_p = Verify(Join(route.edges[size_t(p)].lines_backward, n_a), kn.lines, kp.lines, c.lines);
    m.three_prev = int(three_p.size());
    m.edge_fraction = EdgeFraction(three_p, kn, kp, c);
    m.place_by_lines = m.edge_fraction.has_value();
    std::vector<std::pair<PolarLine, PolarLine>> to_n, to_nn;
    if (has_nn) {
      const NavKey& knn = route.keys[size_t(nn)];
      const std::vector<LineMatch> nn_a = MatchLines(knn.lines, c.lines);
      m.two_nn = int(nn_a.size());
      const std::vector<Joined> three = Verify(Join(route.edges[size_t(nx)].lines_forward, n_a), kn.lines, knn.lines, c.lines);
      m.three_next = int(three.size());
      if (three.size() >= size_t(std::max(3, o.law_min_three_view))) {
        // (6.13) on the lines seen in I_a, I_N and I_NN.
        for (const auto& j : three) {
          const PolarLine a = Polar(c.lines.segments[size_t(j.a)]);
          to_n.emplace_back(a, Polar(kn.lines.segments[size_t(j.key)]));
          to_nn.emplace_back(a, Polar(knn.lines.segments[size_t(j.other)]));
        }
      } else {
        for (const auto& x : nn_a) to_nn.emplace_back(Polar(c.lines.segments[size_t(x.b)]), Polar(knn.lines.segments[size_t(x.a)]));
      }
    }
    if (to_n.empty()) {
      for (const auto& x : n_a) to_n.emplace_back(Polar(c.lines.segments[size_t(x.b)]), Polar(kn.lines.segments[size_t(x.a)]));
    }
    std::optional<LawTerm> lines_law = LinesLaw(to_n, to_nn, LinesWeights());
    m.law_lines = lines_law ? lines_law->count : 0;
    if (lines_law) m.omega_lines = lines_law->omega;
    if (route.family == KeyFamily::kLines) {
      m.law = lines_law;
      return m;
    }
    // Points (7.2.2): corners of I_P, I_N, I_NN tracked into I_a. They enter the two-view
    // switching criterion and the law; the three-view criterion counts lines only (a vmap
    // deviation from 7.2.2.1): its point part needs corners tracked between key images, which KLT
    // loses over the key spacing (the scale changes by more than the tracker's model allows), and
    // the few survivors made the two sides of the criterion equal up to noise.
    const Tracked tn = Track(c, nx, true);
    m.two_n += tn.count;
    m.pose_known = tn.pose_known;
    // The pose's sign is unreliable when the tracked corners lie mostly on one far plane (the wall
    // ahead; room: "ahead" of I_N 0.5 m and 1 m before its place): the view must also have
    // expanded past I_N's.
    m.passed_n = tn.ahead && tn.expansion > 1.0;
    if (o.localization.corner_place && !m.edge_fraction) m.edge_fraction = PointsEdgeFraction(c, p, tn);
    std::vector<PointFeaturePair> pn, pnn;
    for (size_t i = 0; i < tn.inlier.size(); ++i) {
      if (tn.inlier[i]) pn.push_back({NormalizeX(kn.corners[i]), NormalizeX(tn.where[i])});
    }
    if (has_nn) {
      const NavKey& knn = route.keys[size_t(nn)];
      const Tracked tnn = Track(c, nn, false);
      m.two_nn += tnn.count;
      for (size_t i = 0; i < tnn.inlier.size(); ++i) {
        if (tnn.inlier[i]) pnn.push_back({NormalizeX(knn.corners[i]), NormalizeX(tnn.where[i])});
      }
    }
    // n(I_P, I_a) enters only the two-view rule, and only once n(I_a, I_NN) > n(I_a, I_N) (and
    // the pose has not already decided): I_P's corners are tracked then only. Between such frames
    // its KLT predictions are older, which the pyramid absorbs.
    if (m.two_nn > m.two_n && !(m.pose_known && m.passed_n)) {
      m.two_p += Track(c, p, false).count;
    }
    std::optional<LawTerm> points_law = PointsLaw(pn, pnn, o.weights);
    m.law_points = points_law ? points_law->count : 0;
    if (points_law) m.omega_points = points_law->omega;
    m.law = o.law == CombineLaw::kWeighted ? WeightedLaw(lines_law, points_law)
                                           : LeastSquaresLaw(lines_law, points_law, o.weights);
    return m;
  }

  Camera MiCamera(int downscale) const {
    Camera k = route.camera;
    const double s = 1.0 / downscale;
    k.width = int(std::lround(k.width * s));
    k.height = int(std::lround(k.height * s));
    k.fx *= s;
    k.fy *= s;
    k.cx = (k.cx + 0.5) * s - 0.5;
    k.cy = (k.cy + 0.5) * s - 0.5;
    k.distortion.clear();
    return k;
  }

  // The zoom of the view from key image k to k + 1 at the control level (RegisterMiZoom after a
  // registration of the shift between them), made once per edge; nullopt where the zoom has no
  // peak inside the searched range. Called for k = I_P only (ControlImage keeps I_P to I_NN).
  std::optional<double> EdgeZoom(int k) {
    auto it = edge_zooms.find(k);
    if (it != edge_zooms.end()) return it->second;
    std::optional<double> z;
    const NavKey& a = route.keys[size_t(k)];
    const NavKey& b = route.keys[size_t(k + 1)];
    auto r = RegisterMi(a.mi_image, b.mi_image, RegistrationOptions(false));
    if (r.ok()) z = ControlZoom(ControlImage(k), ControlImage(k + 1), 0.5 * r->shift);
    return edge_zooms.emplace(k, z).first->second;
  }

  // RegisterMiZoom of two control-level images about the principal point; nullopt without a peak
  // whose curvature (MiZoom::curvature) exceeds min_curvature.
  std::optional<double> ControlZoom(const cv::Mat& moving, const cv::Mat& reference, const Eigen::Vector2d& shift,
                                    double min_curvature = 0) const {
    const Camera cam = MiCamera(2 * route.mi_downscale);
    MiZoomOptions zo;
    auto z = RegisterMiZoom(moving, reference, Eigen::Vector2d(cam.cx, cam.cy), shift, zo);
    if (!z.ok() || z->at_bound || !(z->curvature > min_curvature)) return std::nullopt;
    return z->zoom;
  }

  // MI's place along the edge (I_P, I_N) from the view's zoom (see RegisterMiZoom): facing a
  // plane at depth Z_N from I_N, the zoom from I_a to I_N is 1 + (L - x) / Z_N and from I_P to
  // I_N 1 + L / Z_N, so x / L = 1 - (z_aN - 1) / (z_PN - 1), whatever Z_N. MeasureMi measures
  // z_aN only where the edge is usable (MiEdgeZoomUsable) and MI with I_N is kMinZoomMi or more.
  static constexpr double kMinZoomMi = 0.5;  // below it the zoom is noise (a walker, low light)
  // And the view's zoom needs a peak sharper than kMinViewZoomCurvature (MiZoom::curvature, MI per
  // (log z)^2): a flat peak is one a walker or a plain wall has drawn. Over 16 full-size MI runs of
  // room and room_corridor from 30 % (seeds 1, 2, 4, 7, both lights) the zoom's places within
  // 5 cm of the true place peaked at a median 85 (room) and 100 (room_corridor), those 10 cm or
  // more off at 31 and 42; at 30 the gate keeps 92 % of the good and 53-63 % of the bad. Over the
  // 96 full-size MI runs of seeds 1-8 (three worlds, both starts and lights) the place was 3.3 cm
  // off on average against 4.1 (frames more than 15 cm off: 4438 -> 1349), the sum of the lateral
  // p95 480.8 -> 452.2 cm, runs over 10 cm 7 -> 6 (the widest 18.2 -> 15.7), and room_corridor's
  // runs that had set the place 0.2 m ahead (seeds 4 and 7, 17.3-18.2 cm wide) ran 8.9-10.7 cm
  // wide. At 40 the room's place went unknown through its dim stretch, and its run from 30 %
  // under light 1.3, seed 2, stopped 0.75 m short.
  static constexpr double kMinViewZoomCurvature = 30;
  static double MiEdgeFraction(double z_an, double z_pn) { return 1 - (z_an - 1) / (z_pn - 1); }
  // The same place from the view's zoom towards I_P (z_aP = Z_a / Z_P) and towards I_N (z_aN =
  // Z_a / Z_N), without the edge's zoom (LocalizationOptions::mi_place_both_keys): the depths
  // along the edge are Z_P, Z_a = Z_P - x, Z_N = Z_P - L, so x / L = (Z_P - Z_a) / (Z_P - Z_N) =
  // (1 / z_aP - 1) / (1 / z_aP - 1 / z_aN). nullopt where the two zooms hardly differ.
  static std::optional<double> MiEdgeFractionBothKeys(double z_ap, double z_an) {
    const double span = 1 / z_ap - 1 / z_an;
    if (!(std::abs(span) > 1e-6)) return std::nullopt;
    return (1 / z_ap - 1) / span;
  }
  // Near I_N the view's zoom towards it is about 1, and the fraction's noise is the zoom's over
  // the edge's zoom - 1 (0.03-0.1): past I_N the measure runs far ahead. In the CI room (MI from
  // 30 %, seed 4, localized by points) the robot stood at I_N's place and the zoom said 1.3-2.1
  // edges; three agreeing set the place 0.16 m ahead, the turns came early and the run was 17.7 cm
  // wide (4.9 with the cap). Capped at 1.1 edges instead, the place lagged where edges are short
  // (teach frames: 0.28 m along an edge of 0.24 m, then 0.06 m to the route's end, not reached).
  static constexpr double kMiPastNextM = 0.1;
  // The zoom of the edge (I_P, I_N) where it can tell the place: an edge that hardly expands
  // tells nothing, and in a turn the rotation's image motion is no zoom and biases the view's (the
  // shift registered before the zoom takes out most of it). Straight edges (turning by
  // kMiStraightTurn rad at most, by the key images' odometry where they have it) need a zoom of
  // kMiStraightZoom; edges turning up to kMiMaxTurn need kMiTurnZoom. Without the turning edges
  // the room's part-way runs, started in its 5.9 m curve, had no place for 5.6 m and the MI rule's
  // switches fell one or two key images behind (full size 14-18 cm wide); with them at 2 %, a far
  // corridor view expanding 3.8 % over a turning edge put the place 13-24 cm behind for the whole
  // room_corridor CI run (seed 22, 6.9 -> 17 cm).
  static constexpr double kMiStraightTurn = 0.05, kMiMaxTurn = 0.2;
  static constexpr double kMiStraightZoom = 0.02, kMiTurnZoom = 0.05;
  std::optional<double> MiEdgeZoomUsable() {
    double min_zoom = kMiStraightZoom;
    if (const auto edge_turn = EdgeTurn(prev)) {
      const double turn = std::abs(*edge_turn);
      if (turn > kMiMaxTurn) return std::nullopt;
      if (turn > kMiStraightTurn) min_zoom = kMiTurnZoom;
    }
    const auto z_pn = EdgeZoom(prev);
    if (!z_pn || *z_pn - 1 < min_zoom) return std::nullopt;
    return z_pn;
  }

  // The view against I_N and I_NN with the route's family.
  Measure MeasureView(const Current& c) { return family_is_mi() ? MeasureMi(c) : MeasureLines(c); }

  Measure MeasureMi(const Current& c) {
    Measure m;
    const int nx = prev + 1, nn = prev + 2;
    const Camera cam_control = MiCamera(2 * route.mi_downscale);
    // The current image at the control level, for the rotation and the zoom.
    cv::Mat ca;
    cv::pyrDown(c.mi_image, ca);
    // The edge's zoom where the place along it can be measured, and the view's zoom towards I_N.
    std::optional<double> z_pn, z_an;
    if (o.localization.expansion_gain > 0) z_pn = MiEdgeZoomUsable();
    auto term = [&](int k, double* normalized) -> std::optional<MiTerm> {
      const NavKey& key = route.keys[size_t(k)];
      auto r = RegisterMi(c.mi_image, key.mi_image, RegistrationOptions(true));
      if (r.ok() && c.mi_self > 0) *normalized = r->mi / c.mi_self;
      cv::Mat mask;  // at the control level: the tiles not occluded
      if (r.ok() && o.localization.robust_mi) {
        auto robust = OcclusionRobustMi(c.mi_image, key.mi_image, r->shift);
        if (robust.ok() && robust->rejected > 0) {
          cv::resize(robust->mask, mask, ControlImage(k).size(), 0, 0, cv::INTER_NEAREST);
        }
      }
      // (5.23) iterated: Newton steps -L/H on the rotation, the current image re-warped by the
      // rotation found so far, on a level reduced twice more than the MI images (its basin is wide
      // enough for the heading errors of a run: at 1/4 of the width, 0.1 rad is 13 px). A single
      // step from far away falls short by a factor of 3-5 (the MI is not quadratic there); the
      // converged rotation p* is passed to the law as the quadratic model with its maximum at p*
      // (L = p*, H = -1), so that the law's output is lambda (h1 p*_N + h2 p*_NN).
      if (k == nx && r.ok() && z_pn && *normalized >= kMinZoomMi) {
        z_an = ControlZoom(ca, ControlImage(k), 0.5 * r->shift, kMinViewZoomCurvature);
      }
      auto p = IteratedMiRotation(ca, ControlImage(k), cam_control, mask);
      if (!p) return std::nullopt;
      return MiTerm{*p, -1.0};
    };
    std::optional<MiTerm> tn = term(nx, &m.mi_n);
    std::optional<MiTerm> tnn;
    if (nn < n_keys()) tnn = term(nn, &m.mi_nn);
    m.law = MiLaw(tn, tnn, o.weights);
    if (z_an) m.edge_fraction = MiEdgeFraction(*z_an, *z_pn);
    if (z_an && o.localization.mi_place_both_keys) {
      // The view's zoom towards I_P, registered as towards I_N (ControlImage keeps I_P).
      auto rp = RegisterMi(c.mi_image, route.keys[size_t(prev)].mi_image, RegistrationOptions(true));
      std::optional<double> z_ap;
      if (rp.ok()) z_ap = ControlZoom(ca, ControlImage(prev), 0.5 * rp->shift, kMinViewZoomCurvature);
      if (z_ap) {
        if (auto both = MiEdgeFractionBothKeys(*z_ap, *z_an)) m.edge_fraction = both;
      }
    }
    // A place far past I_N is capped (kMiPastNextM).
    const double len = route.edges[size_t(prev)].length_m;
    if (m.edge_fraction && len > 0) m.edge_fraction = std::min(*m.edge_fraction, 1 + kMiPastNextM / len);
    return m;
  }

  // Key image k at the control level (its MI image reduced once more), made once per key while
  // it is compared (dropped with the KLT predictions).
  const cv::Mat& ControlImage(int k) {
    auto it = control_images.find(k);
    if (it == control_images.end()) {
      cv::Mat ck;
      cv::pyrDown(route.keys[size_t(k)].mi_image, ck);
      it = control_images.emplace(k, ck).first;
    }
    return it->second;
  }

  // The rotation p (the parameter of MiRotationDerivatives) maximizing MI(I_a warped by p, I_k).
  std::optional<double> IteratedMiRotation(const cv::Mat& current, const cv::Mat& key, const Camera& cam,
                                           const cv::Mat& mask) const {
    double p = 0;
    // Each iterate warps the caller's image by the whole rotation found so far, into a buffer of
    // its own (sharing `current`'s, the warp overwrote the caller's image and the next iterate
    // warped the warped image again: the rotations piled up).
    cv::Mat warped;
    const cv::Mat* image = &current;
    const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    bool any = false;
    for (int it = 0; it < 6; ++it) {
      if (it > 0) {
        // Image motion of a parameter p: x' ~ x - p (1 + x^2) (L_x of (5.19)), i.e. the rotation
        // R_y(-p) of the camera frame; dst(M x) = src(x).
        const double a = -p;
        const cv::Matx33d R(std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a));
        const cv::Matx33d M = K * R * K.inv();
        cv::warpPerspective(current, warped, cv::Mat(M), current.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
        image = &warped;
      }
      auto d = MiRotationDerivatives(*image, key, cam, MiOptions{}, mask);
      if (!d.ok()) break;
      any = true;
      const double g = d->gradient(0), h = d->hessian(0, 0);
      double step = h < -1e-12 ? -g / h : g / std::max(o.weights.epsilon, std::abs(h));
      step = std::clamp(step, -0.1, 0.1);
      // Every warp blurs the image a little (interpolation), which lowers MI by more than a
      // small step raises it: the values of successive iterates are not comparable, so the
      // steps are not line-searched; they are bounded instead (0.1 rad each, 0.3 in all).
      step = std::clamp(p + step, -0.3, 0.3) - p;
      p += step;
      if (std::abs(step) < 2e-4) break;
    }
    if (!any) return std::nullopt;
    return p;
  }

  // The criterion that holds on this frame, or "" (see NavStep::switch_rule).
  const char* SwitchCriterion(const Measure& m) const {
    if (prev + 2 >= n_keys()) return "";
    if (route.family == KeyFamily::kMi) {
      const double eps = o.localization.mi_epsilon;
      // (5.2.3.1). The second rule ("both below epsilon") moves on past a key image that no longer
      // registers; fired again right after, it would race along the route while the view matches
      // nothing: then the robot is lost (Collapsed) rather than further along.
      // "MI with I_NN above MI with I_N" compares two numbers that mean something only when I_NN
      // registers at all: with both under epsilon (a walker filling the view) it is noise, and
      // it raced along the route (room: 3 switches in 20 frames, then lost).
      if (m.mi_nn > m.mi_n && m.mi_nn >= std::max(eps, o.localization.mi_higher_floor)) return "mi-higher";
      return m.mi_nn < eps && m.mi_n < eps && !last_switch_by_low_mi ? "mi-low" : "";
    }
    // (6.2.3.1), (7.2.2.1). The three-view criterion needs support: with key images far apart few
    // lines survive either three-view match and the comparison of two small counts is noise.
    const double margin = 1.0 + o.localization.switch_margin;
    const bool three = m.three_next > margin * m.three_prev && m.three_next >= o.localization.min_three_view;
    const bool two = m.two_nn > margin * m.two_n && m.two_nn > margin * m.two_p && m.two_nn >= o.localization.min_two_view;
    if (route.family == KeyFamily::kLinesPoints && m.pose_known) {
      // vmap deviation (lines+points): when the relative pose of I_a and I_N is known (the
      // essential matrix of I_N's corners tracked into I_a), it replaces the three-view rule:
      // lines+points key images lie far apart (points keep n_L + n_P high over a metre), too far
      // for lines to match between them, and the three-view counts on both sides are then a few
      // lines that differ by noise. The two-view rule of 7.2.2.1 stays.
      return m.passed_n ? "ahead" : two ? "two-view" : "";
    }
    return three ? "three-view" : two ? "two-view" : "";
  }

  // LocalizationOptions::view_ahead_window: the first key image of the segment the view has run
  // ahead into, or nullopt (checked at most once per switch_frames frames while the view shares
  // little with I_N and I_NN). `with_odometry`: the run has had odometry (a frame whose odometry
  // read failed does not turn the rule on). A move resets the lost timer (EnterSegment), but each
  // moves two key images or more, so it cannot hold off a loss for long.
  std::optional<int> ViewAhead(const Current& c, const Measure& m, bool with_odometry) {
    const auto& lo = o.localization;
    // Little: for MI, normalized MI (by the view's own) under view_ahead_fraction with both.
    const bool little = family_is_mi() ? std::max(m.mi_n, m.mi_nn) < lo.view_ahead_fraction
                                       : std::max(m.two_n, m.two_nn) < lo.view_ahead_fraction * KeyFeatures(prev + 1);
    if (lo.view_ahead_window <= 0 || with_odometry || prev + 2 >= n_keys() || !little) {
      view_ahead_votes = 0;
      return std::nullopt;
    }
    if (++view_ahead_votes < std::max(1, lo.switch_frames)) return std::nullopt;
    view_ahead_votes = 0;
    current_orb_.reset();
    std::map<int, double> scores;
    auto score = [&](int k) {
      auto it = scores.find(k);
      return it != scores.end() ? it->second : scores.emplace(k, Score(c, k)).first->second;
    };
    // One key image on is the image rules' to make: only a best past I_NN counts, and the new I_P
    // is past I_N. (Tried on frames with odometry too: in the simulator's room, lines + points, a
    // walker in view, the rule moved on one key image where the two-view rule would have waited,
    // the place was lost with it and the run went 14.5 cm wide against 3.5.)
    const int last = std::min(n_keys() - 1, prev + 2 + lo.view_ahead_window);
    int best = prev + 2;
    for (int k = prev + 3; k <= last; ++k) {
      if (score(k) > score(best)) best = k;
    }
    // And it must score view_ahead_ratio times I_N and I_NN: the scores count descriptor matches,
    // which a repeated pattern shares with other key images too (with odometry, the simulator's
    // room, lines, the view at I_N: a key image 0.5 m on scored 35 against I_N's 31, and the
    // place was 0.53 m ahead after the move; in the office sequence the views that had run ahead
    // scored 3-18 times I_N and I_NN).
    const double bar = lo.view_ahead_ratio * std::max(score(prev + 1), score(prev + 2));
    const double floor = family_is_mi() ? lo.min_initial_mi_ratio : double(lo.min_two_view);
    if (best < prev + 3 || score(best) < floor || score(best) < bar) return std::nullopt;
    const int j = best + 1 < n_keys() && score(best + 1) > score(best - 1) ? best + 1 : best - 1;
    return std::min(best, j);
  }

  bool Collapsed(const Measure& m) const {
    // The last metre faces the route's end wall, whose views share little (a plain wall, the
    // edge of a notice board): where the place is known the robot finishes it by odometry.
    // (Full-size corridor, MI: normalized MI with the last key images, a wall and its skirting,
    // fell to 0.005 0.8 m from the end, and the robot was lost there.)
    if (Anchored() && RemainingRoute() <= kBlindFinishM) return false;
    if (route.family == KeyFamily::kMi) {
      return m.mi_n < o.localization.lost_mi_ratio && (prev + 2 >= n_keys() || m.mi_nn < o.localization.lost_mi_ratio);
    }
    int richest = KeyFeatures(prev + 1);
    if (prev + 2 < n_keys()) richest = std::max(richest, KeyFeatures(prev + 2));
    return std::max(m.two_n, m.two_nn) < std::min(o.localization.lost_max_shared, richest / 2);
  }
};

Navigator::Navigator(std::shared_ptr<const NavRoute> route, const NavigatorOptions& options)
    : route_(std::move(route)), options_(options), impl_(std::make_unique<Impl>(*route_, options_)) {}

Navigator::~Navigator() = default;

StatusOr<std::unique_ptr<Navigator>> Navigator::Create(std::shared_ptr<const NavRoute> route, const NavigatorOptions& options) {
  if (!route) return InvalidArgument("no route");
  if (route->keys.size() < 2) return FailedPrecondition("route '" + route->name + "' has fewer than two key images");
  VMAP_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<Navigator>(new Navigator(std::move(route), options));
}

StatusOr<InitialLocalization> Navigator::Localize(const cv::Mat& image) {
  VMAP_ASSIGN_OR_RETURN(auto c, impl_->Prepare(image));
  return impl_->Localize(c);
}

Status Navigator::StartAt(int prev) {
  if (prev < 0 || prev + 1 >= int(route_->keys.size())) {
    return InvalidArgument("start key " + std::to_string(prev) + " is not in 0.." + std::to_string(route_->keys.size() - 2));
  }
  impl_->started = true;
  impl_->state = NavState::kLocalized;
  impl_->EnterSegment(prev, false);
  return Status::Ok();
}

StatusOr<NavStep> Navigator::Step(const cv::Mat& image, double t, const std::optional<Pose2>& odometry) {
  Impl& s = *impl_;
  NavStep out;
  if (s.state == NavState::kEnd || s.state == NavState::kFailed) {
    out.state = s.state;
    out.prev = s.prev;
    out.next = s.prev + 1;
    out.reason = s.reason;
    return out;
  }
  const auto t0 = Clock::now();
  VMAP_ASSIGN_OR_RETURN(auto c, s.Prepare(image));
  const double dt = s.last_t ? t - *s.last_t : 0.0;
  s.last_t = t;
  // Odometry travelled since the previous frame (end-of-route rule).
  double travelled = 0;
  if (odometry && s.last_odometry) travelled = std::hypot(odometry->x - s.last_odometry->x, odometry->y - s.last_odometry->y);
  if (odometry) s.last_odometry = odometry;

  auto finish = [&](NavState st, const std::string& why) {
    s.state = st;
    s.reason = why;
    out.state = st;
    out.reason = why;
    out.v = out.omega = 0;
    s.shaper.Reset();
  };

  // Not localized yet (first frame) or lost: initial localization.
  if (!s.started || s.state == NavState::kLost) {
    InitialLocalization loc = s.started ? s.Localize(c, s.prev) : s.Localize(c);
    if (!s.started) first_ = loc;
    if (loc.ok) {
      if (s.started) ++relocalizations_;
      out.relocalized = true;
      s.started = true;
      s.state = NavState::kLocalized;
      s.lost_since.reset();
      s.EnterSegment(loc.prev, false);
    } else if (!s.started) {
      // The robot has not moved yet: it waits, stopped, and tries again on every frame for
      // relocalize_seconds (a person in front of the camera, a light coming on) before it fails.
      if (!s.lost_since) s.lost_since = t;
      const std::string why = "initial localization failed: best key image " + std::to_string(loc.best) + " scored " +
                              std::to_string(loc.best_score);
      if (t - *s.lost_since >= s.o.localization.relocalize_seconds) {
        finish(NavState::kFailed, why);
      } else {
        out.state = NavState::kLost;
        out.reason = why + ", retrying";
        out.prev = loc.prev;
        out.next = loc.next;
      }
      out.ms = MsSince(t0);
      return out;
    } else {
      out.state = NavState::kLost;
      out.prev = s.prev;
      out.next = s.prev + 1;
      if (t - *s.lost_since > s.o.localization.relocalize_seconds) {
        finish(NavState::kFailed, "lost, and relocalization failed for " + std::to_string(s.o.localization.relocalize_seconds) + " s");
      }
      out.ms = MsSince(t0);
      return out;
    }
  }

  Impl::Measure m = s.MeasureView(c);
  // The view ran ahead of (I_N, I_NN) (LocalizationOptions::view_ahead_window): the navigator
  // moves on to where it is, and measures again there.
  const auto view_ahead = s.ViewAhead(c, m, s.last_odometry.has_value());
  if (view_ahead) {
    switches_ += *view_ahead - s.prev;
    out.switched = true;
    s.EnterSegment(*view_ahead, false);
    m = s.MeasureView(c);
  }
  // Successive localization: switch after `switch_frames` consecutive frames meet a criterion.
  out.switch_rule = view_ahead ? "" : s.SwitchCriterion(m);
  out.edge_fraction_measured = m.edge_fraction;
  if (m.edge_fraction) out.edge_fraction_source = s.family_is_mi() ? "zoom" : m.place_by_lines ? "lines" : "corners";
  s.since_switch += travelled;
  // The place along the edge by the view's expansion (see LocalizationOptions::expansion_gain).
  s.since_anchor += travelled;
  s.since_lines_anchor += travelled;
  const double edge_len = s.route.edges[size_t(s.prev)].length_m;
  const auto& lo = s.o.localization;
  // MI's zoom is noisier than the lines' expansion, and biased in places (a walker, one wall's
  // texture drawing the MI peak; the full-size corridor's measures ran 0.2-0.5 m ahead of the
  // true place, and the end wall's too). Where the place is known, a measure more than
  // kPlaceGate of the edge (plus 2 cm) from it is left out, and the odometry carries the place until
  // its trust runs out (with a gate of a quarter of the edge plus 3 cm and re-anchoring on three
  // measures that agree, biased measures crept the place ahead and full-size runs stopped
  // 0.5-1.6 m short or drove into the corridor's wall). Where the place is not known it is set
  // only by kPlaceVotes measures in a row that agree with each other (their offset from the
  // odometry since the switch within the same tolerance; one measure 0.3 m short right after an
  // initial localization had put the corridor's run end 0.34 m past the route's).
  constexpr int kPlaceVotes = 3;
  constexpr double kPlaceGate = 0.15, kPlaceGateM = 0.02;
  // MI where the place is not trusted but the odometry has carried it since a switch (the image
  // rule's, or past the trust): measures more than kPlaceJump of the edge plus kPlaceJumpM from it
  // do not vote. MI's image rule switches about halfway to I_NN (MiHalfway), so the odometry's
  // place after a switch is off by up to about half an edge, while the zoom's measures in a row
  // can agree on a place far from it: full size, the room from 30 %, light 1.3, seed 2,
  // three measures 0.94-0.99 of an edge set the place 0.26 m ahead of the robot, into
  // the curve's sharpest part; the feed-forward turned early and the run was 18.9 cm wide (12.5
  // with the gate; over the 48 full-size MI runs six rows changed, by -6.4 to +2.2 cm, sum -19).
  constexpr double kPlaceJump = 0.5, kPlaceJumpM = 0.05;
  // The corners' place (PointsEdgeFraction, lines + points) is taken as MI's is: a corner place
  // is a few millimetres off at the median, but a lone one 0.75 of an edge ahead pulled the place
  // on and the full-size corridor's end turn came 0.16 m early. Where the place is known, measures
  // outside the gate are left out even when kPlaceVotes of them agree: corner measures are biased
  // alike on consecutive frames (the same pairs): in the full-size room's first curve three
  // 2.6-4.8 cm behind the true place set the place 9.5 cm back (from 4.7 cm ahead), measures
  // within the gate 7.5-9.6 cm behind kept it there through the curve, the switches came 5-9 cm
  // late and the robot ran 8.1 cm wide (weighted, from the start, light 1.3; 4.4 cm without that
  // re-set, and the full-size table's 24 lines + points runs within 5 cm). Only
  // place_recover_votes (6) in a row that agree re-set it (LocalizationOptions). The votes where the
  // place is not known keep one 0.4 of an edge behind, right after an initial localization, from
  // holding the room's first turn for the whole trust, as the gate alone did.
  const bool corner_place = m.edge_fraction && !s.family_is_mi() && !m.place_by_lines;
  bool recover_place = false;
  if (m.edge_fraction && (s.family_is_mi() || corner_place) && edge_len > 0) {
    const double offset = *m.edge_fraction * edge_len - s.since_switch;
    const double tolerance = kPlaceGate * edge_len + kPlaceGateM;
    if (s.switch_gated && s.Anchored()) {
      if (std::abs(offset) > tolerance && corner_place && lo.place_recover_votes > 0) {
        // Left out. The corners' measures left out in a row that agree with each other re-set
        // the place (LocalizationOptions::place_recover_votes; MI's measures do not).
        if (s.place_outlier && std::abs(offset - *s.place_outlier) <= tolerance) {
          ++s.place_outlier_votes;
        } else {
          s.place_outlier_votes = 1;
        }
        s.place_outlier = offset;
        if (s.place_outlier_votes >= lo.place_recover_votes) {
          s.place_outlier.reset();
          recover_place = true;
        } else {
          m.edge_fraction.reset();
        }
      } else if (std::abs(offset) > tolerance) {
        m.edge_fraction.reset();
      } else {
        s.place_outlier.reset();
      }
      s.place_candidate.reset();
    } else if (s.family_is_mi() && s.switch_gated && std::abs(offset) > kPlaceJump * edge_len + kPlaceJumpM) {
      // MI, the place carried by the odometry since a switch but not trusted: a measure more
      // than half an edge (plus kPlaceJumpM) from it does not vote.
      m.edge_fraction.reset();
      s.place_candidate.reset();
    } else {
      // Counts the measure towards the candidate place: once kPlaceVotes in a row agree the
      // place is set from the measure (below: it was not known).
      if (s.place_candidate && std::abs(offset - *s.place_candidate) <= tolerance) {
        ++s.place_candidate_votes;
      } else {
        s.place_candidate = offset;
        s.place_candidate_votes = 1;
      }
      if (s.place_candidate_votes < kPlaceVotes) {
        m.edge_fraction.reset();
      } else {
        s.place_candidate.reset();
      }
    }
  }
  if (m.edge_fraction && odometry && edge_len > 0 && lo.expansion_gain > 0) {
    const double place = *m.edge_fraction * edge_len;
    if (!s.switch_gated || !s.Anchored() || recover_place) {
      // After an initial localization, or long without a measure, or the measures left out
      // agreeing: the place is known now.
      s.since_switch = place;
      s.switch_gated = true;
    } else {
      s.since_switch += (s.family_is_mi() ? lo.mi_expansion_gain : lo.expansion_gain) * (place - s.since_switch);
    }
    s.since_anchor = 0;
    if (m.place_by_lines) s.since_lines_anchor = 0;
  }
  // The veto in metres: on edges of a few centimetres (facing a wall near the route's end, in
  // turns) the image rules must keep up with the key images.
  constexpr double kMinVetoM = 0.03;
  const double veto = s.expansion_veto();
  if (s.Anchored() && veto > 0 && edge_len > 0 && s.prev + 2 < s.n_keys() &&
      edge_len - s.since_switch > std::max((1 - veto) * edge_len, kMinVetoM)) {
    out.switch_rule = "";
  }
  // (Anchored implies switch_gated: a place measured after an initial localization gates.)
  if (!*out.switch_rule && s.switch_gated && odometry && s.prev + 2 < s.n_keys() &&
      s.OdometryPastEdge()) {
    out.switch_rule = "odometry";
  }
  bool gated = false;
  // MI's "both below epsilon" rule right after an initial localization is the view hidden, not a
  // key image passed: the localization has just found I_P and I_N. It waits for the same
  // odometry gate as a switch does (room MI seed 34: a walker in view at the start, the rule
  // moved on an edge within 6 frames, and I_P was 0.25 m ahead of the robot).
  const bool low_after_localization = !s.switch_gated && std::string_view(out.switch_rule) == "mi-low";
  if ((s.switch_gated || low_after_localization) && s.o.localization.min_switch_fraction > 0 && odometry) {
    const double len = s.SwitchSpan(s.prev);
    gated = len > 0 && s.since_switch < std::min(s.o.localization.min_switch_fraction * len, s.o.localization.max_switch_wait_m);
  }
  // A criterion that holds while the gate is closed does not vote: it must hold again on
  // switch_frames frames after the gate opens (keeping the votes, room lines+points switched as
  // soon as the gate opened on the same wrong "ahead": lateral p95 6 -> 35 cm).
  const bool by_odometry = std::string_view(out.switch_rule) == "odometry";
  if (*out.switch_rule && !gated) {
    if (++s.switch_votes >= s.o.localization.switch_frames) {
      ++switches_;
      // The rule of this frame, not "MI with I_NN not above MI with I_N": with both below
      // epsilon I_NN's MI is often the higher, and the low rule then fired on every other frame
      // (room, a walker in view: 4 switches in 6 frames, 12 cm driven).
      s.last_switch_by_low_mi = s.family_is_mi() && std::string_view(out.switch_rule) == "mi-low";
      out.switched = true;
      s.EnterSegment(s.prev + 1, true);
      // Catching up: the robot is now since_switch past the new I_P (the odometry since the switch
      // before, plus what that one came late); while that exceeds the new edge's taught length it
      // is past I_N as well, and it switches on. After an odometry switch always (one edge per
      // switch, at most every other frame, fell behind key images a frame apart facing a blank
      // wall: the robot drove on 0.7 m past the route's end); after an image switch where the
      // edge is shorter than the robot goes in switch_frames frames, which no image rule can keep
      // up with (room_corridor, the first turn facing plain walls, key images 2 cm apart: the
      // switches fell 0.2 m behind, the path's curvature came late and the robot was lost there).
      while (s.CatchUp(by_odometry, travelled)) {
        ++switches_;
        s.EnterSegment(s.prev + 1, true);
      }
      // The measurement of this frame stays valid for the law: it was made against the new I_P
      // and I_N as well; the next frame measures against the new I_NN.
    }
  } else {
    s.switch_votes = 0;
  }
  if (view_ahead) out.switch_rule = "view-ahead";
  out.prev = s.prev;
  out.next = s.prev + 1;
  out.place_m = s.since_switch;
  out.place_known = s.Anchored();
  out.lines = m.law_lines;
  out.omega_lines = m.omega_lines;
  out.omega_points = m.omega_points;
  out.points = m.law_points;
  out.shared_n = m.two_n;
  out.shared_nn = m.two_nn;
  out.mi_n = m.mi_n;
  out.mi_nn = m.mi_nn;
  out.edge_fraction = m.edge_fraction;

  // Lost: the similarity to I_N and I_NN collapsed for lost_seconds.
  if (s.Collapsed(m)) {
    if (!s.collapsed_since) s.collapsed_since = t;
    if (t - *s.collapsed_since >= s.o.localization.lost_seconds) {
      s.state = NavState::kLost;
      s.lost_since = t;
      s.collapsed_since.reset();
      s.shaper.Reset();
      out.state = NavState::kLost;
      out.v = out.omega = 0;
      out.reason = "similarity to I_N and I_NN collapsed";
      out.ms = MsSince(t0);
      return out;
    }
  } else {
    s.collapsed_since.reset();
  }

  // End of route: I_N is the last key image (no I_NN).
  if (s.prev + 2 >= s.n_keys()) {
    // The image says the robot is at the last key image's place when the current view is
    // nearly that image: MI normalized by I_a's own above 0.9, or most of its features matched.
    // (The switch onto the last edge may come late, after I_P's place: MI's rule switches about
    // halfway to I_NN, so the odometry length alone can overshoot.)
    const int features = s.KeyFeatures(s.prev + 1);
    // On the frame that switched onto the last edge, the measurement against the new I_N (the
    // last key image) is the one made against I_NN; a view-ahead move measured again against
    // the new pair.
    const bool measured_before = out.switched && !view_ahead;
    const double mi_last = measured_before ? m.mi_nn : m.mi_n;
    const int shared_last = measured_before ? m.two_nn : m.two_n;
    const bool at_last = s.family_is_mi() ? mi_last >= 0.9 : features > 0 && shared_last >= 0.7 * features;
    // In a run without odometry (a replayed recording) the view alone says when the end is
    // reached. (Ending on the switch onto the last edge, a replay of the desk sequence's odd
    // frames, lines + points, ended at frame 177 of 368: its last edge is 200 teach frames long.)
    // With odometry but no taught length of the last edge the run ends on that switch, as before;
    // a frame without odometry in a run with it waits for the view or the next frame.
    bool end = at_last;
    if (s.last_odometry && !s.end_segment_armed) {
      end = true;
    } else if (s.last_odometry && odometry) {
      if (!out.switched) s.end_remaining -= travelled;
      end = s.end_remaining <= 0 || at_last;
      if (s.family_is_mi() && s.Anchored()) {
        // MI normalized by I_a's own is above 1 on most frames in low light (room, light 0.7: the
        // run ended 0.8 m short on the switch onto the last edge): where the place along the
        // edge is known, it says when the robot is at the last key image's place.
        end = s.since_switch >= s.route.edges[size_t(s.prev)].length_m;
      }
    }
    if (end) {
      finish(NavState::kEnd, "end of route");
      out.ms = MsSince(t0);
      return out;
    }
  }

  double omega = m.law ? m.law->omega : 0.0;
  // MI (NavigatorOptions::lead_mi) only where the view registers with I_N (normalized MI of
  // kMinZoomMi or more): where MI is low its law gives little of its look-ahead, and taking the
  // look-ahead out anyway turned the robot out of the turns: two room_corridor CI cases 26 and 32
  // cm wide, the full-size room from the start 0.9-1.8 m wide and failed (seeds 1-2); with the
  // gate 1.3 and 3.4 cm, and 3.2 and 5.5 cm (under light 0.7).
  const LeadCompensation& lc = s.route.family == KeyFamily::kLinesPoints ? s.o.lead_lines_points
                               : s.family_is_mi()                         ? s.o.lead_mi
                                                                          : s.o.lead_lines;
  const std::optional<double> path_curvature = s.CurvatureUnderRobot();
  const bool lines_place_only =
      s.route.family == KeyFamily::kLinesPoints && s.o.law == CombineLaw::kLeastSquares && s.o.least_squares_lead_on_lines_place;
  if (lc.fraction > 0 && m.law && odometry && s.Anchored() && (!s.family_is_mi() || m.mi_n >= Impl::kMinZoomMi) &&
      (!lines_place_only || s.since_lines_anchor <= s.o.localization.expansion_trust_m)) {
    const auto lead = s.LawLead();
    const auto ahead = s.HeadingChangeAhead(lc.aim_m);
    if (lead && ahead) out.omega_lead = lc.fraction * (*lead - s.o.weights.lambda * *ahead);
    omega -= out.omega_lead;
  } else if (s.o.lead_mi_halfway > 0 && m.law && odometry && s.MiHalfway() && m.mi_n >= Impl::kMinZoomMi) {
    // MI where its place is not known (NavigatorOptions::lead_mi_halfway): its rule holds (I_P,
    // I_N) from about the middle of the edge, so the robot is taken to be half the edge plus the
    // odometry since the switch (or the initial localization) past I_P. Only in turns (the
    // curvature the feed-forward takes, CurvatureUnderRobot, kHalfwayLeadCurvature or more): on
    // the straights the look-ahead is the teach run's wiggle.
    constexpr double kHalfwayLeadCurvature = 0.1;  // 1/m
    const double len = s.route.edges[size_t(s.prev)].length_m;
    if (len > 0 && std::abs(path_curvature.value_or(0.0)) >= kHalfwayLeadCurvature) {
      if (const auto lead = s.LawLead(0.5 * len + s.since_switch)) out.omega_lead = s.o.lead_mi_halfway * *lead;
      omega -= out.omega_lead;
    }
  }
  out.omega_law = omega;
  // vmap extension: the taught path's curvature between I_P and I_N (the heading change of the
  // key images' odometry over the edge's length) times the forward speed, so that the law corrects
  // around the turn the path makes instead of lagging behind it (a proportional law on a turning
  // reference lags by omega / lambda). In the simulator's room, lines: lateral p95 9 -> 4 cm.
  // Over edges of 2 cm or less it spans on to the next key images (PathCurvature): the full-size
  // room_corridor MI runs then pass the turn into the corridor (they drove into its wall there,
  // 13-15 m along, with no feed-forward over the one-frame edges of that turn; now 19-20 m).
  // For MI where its rule holds (I_P, I_N) the mean of that edge's and the next's
  // (CurvatureUnderRobot).
  const double feedforward = s.o.curvature_feedforward && path_curvature ? s.last_v * *path_curvature : 0.0;
  out.omega_feedforward = feedforward;
  const auto [v, w] = s.o.velocity.feedforward_past_filter ? s.shaper.Shape(omega, dt, feedforward)
                                                           : s.shaper.Shape(omega + feedforward, dt);
  s.last_v = v;
  out.v = v;
  out.omega = w;
  out.state = NavState::kLocalized;
  out.ms = MsSince(t0);
  return out;
}

}  // namespace vmap
