#include "libmap/navigation/localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

#include "libmap/geometry/essential.h"
#include "libmap/navigation/view_geometry.h"
#include "libmap/similarity/mutual_information.h"
#include "libmap/similarity/thumbnail.h"

namespace vmap {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

Localizer::Localizer(const NavRoute& route, const NavTuning& tuning) : route_(route), tuning_(tuning) {
  any_key_has_points_ = std::any_of(route.keys.begin(), route.keys.end(), [](const NavKey& k) { return k.orb.size() > 0; });
}

double Localizer::Score(const NavFrame& c, int k) {
  const LocalizationTuning& lo = tuning_.localization;
  const NavKey& key = route_.keys[size_t(k)];
  if (route_.family == KeyFamily::kMi && !score_by_points_) {
    if (c.mi_score_self < 0) {
      auto self = MutualInformation(c.mi_score, c.mi_score);
      c.mi_score_self = self.ok() ? *self : 0.0;
    }
    // A route built without LoadNavRoute may carry only mi_image.
    const cv::Mat& scored = key.mi_score_image.empty() ? key.mi_image : key.mi_score_image;
    auto r = RegisterMi(c.mi_score, scored, NavRegistrationOptions(false));
    if (!r.ok() || c.mi_score_self <= 0) return 0;
    if (lo.robust_mi_initial) {
      auto robust = OcclusionRobustMi(c.mi_score, scored, r->shift);
      return robust.ok() ? robust->ratio : 0.0;
    }
    return r->mi / c.mi_score_self;
  }
  const std::vector<LineMatch> lines = MatchLines(c.lines, key.lines);
  double s = double(lines.size());
  // The scale of the shared pattern, current over key image: the verified ORB points when there
  // are enough (they are better placed), else the lines' midpoints.
  double expansion = 0;
  if (route_.family == KeyFamily::kLinesPoints || score_by_points_) {
    if (!current_orb_) current_orb_ = DetectOrb(c.gray);
    const auto m = MatchDescribedPoints(*current_orb_, key.orb);
    if (m.size() >= 5) {
      std::vector<cv::Point2f> a, b;
      for (const auto& p : m) {
        a.push_back(current_orb_->points[size_t(p.a)]);
        b.push_back(key.orb.points[size_t(p.b)]);
      }
      auto e = EstimateEssentialRansac(a, b, route_.camera);
      if (e.ok()) {
        s += e->num_inliers;
        if (lo.scale_sigma > 0 && e->num_inliers >= 12) expansion = PatternExpansion(b, a, e->inlier_mask);
      } else {
        // No motion at all (the view is the key image's own, as when teach frames are replayed):
        // every epipolar geometry fits, the estimate fails, and the points that did not move
        // count (an MI route, scored by points alone, put teach frame 0 at key images 1-2).
        constexpr double kStillPx = 1.0;
        for (size_t i = 0; i < a.size(); ++i) s += cv::norm(a[i] - b[i]) <= kStillPx;
      }
    }
  }
  // Features matched at another scale were seen from another distance: scale-invariant matching
  // scores a key image 1.4 m nearer a notice board as well as the right one, or better where
  // people in view hide the rest. The score is weighted by exp(-ln(s)^2 / (2 sigma^2)).
  if (lo.scale_sigma > 0 && expansion <= 0) {
    std::vector<cv::Point2f> a, b;
    for (const auto& x : lines) {
      const Eigen::Vector2d pa = c.lines.segments[size_t(x.a)].Midpoint(), pb = key.lines.segments[size_t(x.b)].Midpoint();
      a.emplace_back(float(pa.x()), float(pa.y()));
      b.emplace_back(float(pb.x()), float(pb.y()));
    }
    expansion = PatternExpansion(b, a, std::vector<uint8_t>(a.size(), 1));
  }
  if (lo.scale_sigma > 0 && expansion > 0) {
    const double l = std::log(expansion) / lo.scale_sigma;
    s *= std::exp(-0.5 * l * l);
  }
  return s;
}

InitialLocalization Localizer::Localize(const NavFrame& c, std::optional<int> near) {
  const auto t0 = Clock::now();
  // MI with mi_initial_points: by the key images' ORB points, and by MI where the points' best
  // shares fewer than min_initial_matches.
  if (family_is_mi() && tuning_.localization.mi_initial_points && any_key_has_points_) {
    score_by_points_ = true;
    InitialLocalization r = LocalizeBy(c, near);
    score_by_points_ = false;
    r.by_points = true;
    if (r.ok) return r;
  }
  InitialLocalization r = LocalizeBy(c, near);
  r.ms = MsSince(t0);  // with the points' try
  return r;
}

InitialLocalization Localizer::LocalizeBy(const NavFrame& c, std::optional<int> near) {
  const LocalizationTuning& lo = tuning_.localization;
  const auto t0 = Clock::now();
  current_orb_.reset();
  InitialLocalization r;
  const int n = int(route_.keys.size());
  std::vector<int> candidates(static_cast<size_t>(n));
  std::iota(candidates.begin(), candidates.end(), 0);
  const int shortlist = lo.shortlist;
  int lo_key = 0, hi_key = n - 1;  // the climb stays within [lo_key, hi_key]
  bool shortlisted = false;
  if (near && lo.relocalize_window > 0) {
    // The whole-route search put MI runs 10 key images back, or at the route's last edge, while a
    // walker stood in view.
    lo_key = std::max(0, *near - lo.relocalize_window);
    hi_key = std::min(n - 1, *near + 1 + lo.relocalize_window);
    candidates.assign(size_t(hi_key - lo_key + 1), 0);
    std::iota(candidates.begin(), candidates.end(), lo_key);
  } else if (shortlist > 0 && shortlist < n) {
    const cv::Mat d = ShortlistDescriptor(c.gray);
    std::vector<double> corr(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) corr[size_t(k)] = d.dot(route_.keys[size_t(k)].thumbnail);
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
  // leave the right key image out of the shortlist while its neighbour is in it.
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
        if (k >= lo_key && k <= hi_key && score(k) > score(up)) up = k;
      }
      if (up == best) break;
      best = up;
      best_score = score(up);
    }
  };
  search(candidates);
  // A shortlist that holds no key image near the robot (lines families: its best shares few
  // features): every key image is scored.
  const bool by_mi = family_is_mi() && !score_by_points_;
  const bool weak = !by_mi && best_score < lo.shortlist_min_matches;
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
  r.ok = by_mi ? best_score >= lo.min_initial_mi_ratio : best_score >= lo.min_initial_matches;
  r.ms = MsSince(t0);
  return r;
}

std::optional<int> Localizer::ScanAhead(const NavFrame& c, int prev) {
  const ProgressTuning& pt = tuning_.progress;
  const int n = int(route_.keys.size());
  current_orb_.reset();
  std::map<int, double> scores;
  auto score = [&](int k) {
    auto it = scores.find(k);
    return it != scores.end() ? it->second : scores.emplace(k, Score(c, k)).first->second;
  };
  // One key image on is the image rules' to make: only a best past I_NN counts, and the new I_P
  // is past I_N.
  const int last = std::min(n - 1, prev + 2 + pt.view_ahead_window);
  int best = prev + 2;
  for (int k = prev + 3; k <= last; ++k) {
    if (score(k) > score(best)) best = k;
  }
  // The scores count descriptor matches, which a repeated pattern shares with other key images
  // too: the best must score view_ahead_ratio times I_N and I_NN.
  const double bar = pt.view_ahead_ratio * std::max(score(prev + 1), score(prev + 2));
  const double floor = family_is_mi() ? tuning_.localization.min_initial_mi_ratio : double(tuning_.switching.min_two_view);
  if (best < prev + 3 || score(best) < floor || score(best) < bar) return std::nullopt;
  const int j = best + 1 < n && score(best + 1) > score(best - 1) ? best + 1 : best - 1;
  return std::min(best, j);
}

}  // namespace vmap
