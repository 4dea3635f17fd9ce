#include "libmap/navigation/corner_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "libmap/navigation/view_geometry.h"

namespace vmap {

CornerTracker::CornerTracker(const NavRoute& route, const NavCamera& camera, const NavTuning& tuning,
                             const NavProfile& profile)
    : route_(route), camera_(camera), tuning_(tuning), profile_(profile) {}

void CornerTracker::Keep(int prev) {
  auto drop = [prev](auto& cache) { std::erase_if(cache, [prev](const auto& e) { return e.first < prev || e.first > prev + 2; }); };
  drop(predicted_);
  drop(edge_corners_);
  drop(edge_essential_);
}

// The rotation about the vertical from key image k to the view that the two images' shift shows:
// phase correlation at a quarter of the resolution, the horizontal shift read as the bearing of
// the pixel it moves the principal point to; nullopt where the correlation's peak is weak.
std::optional<double> CornerTracker::ShiftRotation(int k, const NavFrame& c) const {
  const NavKey& key = route_.keys[size_t(k)];
  if (!key.reference || !c.tracking) return std::nullopt;
  constexpr double kScale = 0.25;
  cv::Mat a, b, window;
  cv::resize(key.reference->image.intensity, a, {}, kScale, kScale, cv::INTER_AREA);
  cv::resize(c.tracking->intensity, b, a.size(), 0, 0, cv::INTER_AREA);
  cv::createHanningWindow(window, a.size(), CV_32F);
  double response = 0;
  const cv::Point2d shift = cv::phaseCorrelate(a, b, window, &response);
  if (!(response > tuning_.place.view_rotation_min_response)) return std::nullopt;
  // A rotation by a moves the principal point's bearing to the side by a.
  return BearingOfShift(shift.x / kScale, route_.camera);
}

// A key image's first track (its corners from their own positions) where the view is turned from
// it by more than NavProfile::turned_first_track_rad (ShiftRotation): the corners are tracked
// again from where that rotation puts them, and each keeps the track whose patch matches better
// (the refinement's lower residual) where the two land more than kApartPx apart; a corner only the
// second finds is added. From no motion KLT's pyramid reaches about 25 px; beyond that it loses
// the corners or keeps some stuck near no motion, which the essential matrix's RANSAC cannot tell
// from a pure translation. The shift is one phase correlation, and on a repetitive pattern it can
// lock onto the pattern's period (the desk's checkerboard: each moved corner landed two squares
// off), so the merged set is kept only where RANSAC finds no fewer inliers in it than in the first
// track alone.
void CornerTracker::AddTurnedFirstTracks(int k, const NavFrame& c, std::vector<TrackedPoint>* tr) const {
  constexpr double kApartPx = 2.0;
  const double min_turn = profile_.turned_first_track_rad;
  if (!(min_turn > 0)) return;
  const std::optional<double> turn = ShiftRotation(k, c);
  if (!turn || !(std::abs(*turn) > min_turn)) return;
  const NavKey& key = route_.keys[size_t(k)];
  const std::vector<cv::Point2f> turned = TurnPixelsAboutVertical(key.corners, *turn, route_.camera);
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
  std::sort(merged.begin(), merged.end(), [](const TrackedPoint& a, const TrackedPoint& b) { return a.index < b.index; });
  *tr = std::move(merged);
}

// The essential matrix's RANSAC over `key`'s corners (into `a`) and where `tr` tracked them into
// the view (into `b`), in tr's order; nullopt below 5 pairs or where it finds no model.
std::optional<EssentialRansacResult> CornerTracker::FitTracked(const NavKey& key, const std::vector<TrackedPoint>& tr,
                                                               std::vector<cv::Point2f>* a,
                                                               std::vector<cv::Point2f>* b) const {
  for (const auto& p : tr) {
    a->push_back(key.corners[size_t(p.index)]);
    b->push_back(p.position);
  }
  if (a->size() < 5) return std::nullopt;
  auto e = EstimateEssentialRansac(*a, *b, route_.camera);
  if (!e.ok()) return std::nullopt;
  return std::move(*e);
}

int CornerTracker::EssentialInliers(const NavKey& key, const std::vector<TrackedPoint>& tr) const {
  std::vector<cv::Point2f> a, b;
  const auto e = FitTracked(key, tr, &a, &b);
  return e ? e->num_inliers : 0;
}

TrackedCorners CornerTracker::Track(const NavFrame& c, int k, bool pose) {
  const NavKey& key = route_.keys[size_t(k)];
  TrackedCorners t;
  t.inlier.assign(key.corners.size(), 0);
  t.where.assign(key.corners.size(), cv::Point2f());
  if (key.corners.empty()) return t;
  auto pit = predicted_.find(k);
  const bool first = pit == predicted_.end();
  if (first) pit = predicted_.emplace(k, key.corners).first;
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
  if (pose && t.count >= tuning_.switching.min_pose_points) {
    t.expansion = PatternExpansion(a, b, e->inlier_mask);
    const std::optional<bool> ahead = Ahead(a, b, e->inlier_mask);
    t.pose_known = ahead.has_value();
    t.ahead = ahead.value_or(false);
  }
  return t;
}

// Whether the camera of the second view (I_a) is ahead of the first's (a key image) along the
// first's optical axis: the essential matrix of the inlier correspondences decomposed with the
// cheirality check (cv::recoverPose) gives the direction of the second camera's centre in the
// first's frame; "ahead" needs it within 60 degrees of the optical axis so that sideways noise of
// a short baseline does not count.
std::optional<bool> CornerTracker::Ahead(const std::vector<cv::Point2f>& key_px, const std::vector<cv::Point2f>& a_px,
                                         const std::vector<uint8_t>& mask) const {
  std::vector<cv::Point2d> k, a;
  const auto nk = NormalizePoints(key_px, route_.camera), na = NormalizePoints(a_px, route_.camera);
  for (size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) continue;
    k.push_back(nk[i]);
    a.push_back(na[i]);
  }
  if (k.size() < 8) return std::nullopt;
  cv::Mat inl;
  const ScopedOpenCvRngSeed seeded;
  const cv::Mat E = cv::findEssentialMat(k, a, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999, 1.5 / route_.camera.fx, inl);
  if (E.rows != 3 || E.cols != 3) return std::nullopt;
  cv::Mat R, t;
  const int good = cv::recoverPose(E, k, a, R, t, 1.0, cv::Point2d(0, 0), inl);
  if (good < tuning_.switching.min_pose_points) return std::nullopt;
  // x_a = R x_key + t: the centre of I_a's camera in the key's frame is -R^T t.
  const cv::Mat centre = -R.t() * t;
  const double n = cv::norm(centre);
  return n > 0 && centre.at<double>(2) / n > 0.5;
}

// The essential matrix of the edge (I_P = p, I_N): I_P's corners tracked into I_N's image,
// 5-point RANSAC; nullopt when fewer than 16 tracks or inliers (kept per edge).
const std::optional<Eigen::Matrix3d>& CornerTracker::EdgeEssential(int p) {
  auto it = edge_essential_.find(p);
  if (it != edge_essential_.end()) return it->second;
  const NavKey& kp = route_.keys[size_t(p)];
  const NavKey& kn = route_.keys[size_t(p + 1)];
  std::optional<Eigen::Matrix3d> e;
  if (kp.reference && kn.reference) {
    constexpr int kMinTracks = 16;
    std::vector<cv::Point2f> a, b;
    for (const TrackedPoint& t : TrackCorners(*kp.reference, kn.reference->image)) {
      a.push_back(kp.corners[size_t(t.index)]);
      b.push_back(t.position);
    }
    if (a.size() >= size_t(kMinTracks)) {
      auto est = EstimateEssentialRansac(a, b, route_.camera);
      if (est.ok() && est->num_inliers >= kMinTracks) e = est->essential;
    }
  }
  return edge_essential_.emplace(p, e).first->second;
}

// Whether corner x of I_P and corner y of I_N (pixels) can be one scene point: within
// PlaceTuning::corner_pair_epipolar_px (Sampson) of the edge's two-view geometry. True where that
// geometry is unknown or the check is off.
bool CornerTracker::EpipolarPair(int p, const cv::Point2f& x, const cv::Point2f& y) {
  const double tol_px = tuning_.place.corner_pair_epipolar_px;
  if (tol_px <= 0) return true;
  const std::optional<Eigen::Matrix3d>& e = EdgeEssential(p);
  if (!e) return true;
  const Eigen::Vector2d u = camera_.Normalize({x.x, x.y}), w = camera_.Normalize({y.x, y.y});
  const Camera& k = camera_.camera();
  return SampsonDistance(*e, {u.x(), u.y()}, {w.x(), w.y()}) * 0.5 * (k.fx + k.fy) <= tol_px;
}

// The place along the edge by the corners' expansion, where the lines do not tell it (the room's
// views hold 0-4 near-vertical lines). Two scene points at depth Z lie D / Z apart in bearing;
// d is a pair's difference of azimuth, or of elevation, which a rotation about the vertical leaves
// alone (AddPairFraction). The corners of I_P and I_N are detected apart: a corner of each tracked
// into I_a to within kSamePx of each other (the nearest either way) is one scene point. KLT loses
// corners over a key-image edge, so the pairs are found through I_a, on the frames of the edge
// until kEnoughCorners are known, and kept for the edge; a pair must also fit the edge's two-view
// geometry (EpipolarPair). The median over the point pairs (AgreedFraction).
std::optional<double> CornerTracker::EdgeFraction(const NavFrame& c, int p, const TrackedCorners& tn) {
  constexpr double kSamePx = 1.5;
  constexpr size_t kEnoughCorners = 24;
  if (tn.count < 3) return std::nullopt;
  const NavKey& kp = route_.keys[size_t(p)];
  const NavKey& kn = route_.keys[size_t(p + 1)];
  std::vector<std::pair<int, int>>& same = edge_corners_[p];
  if (same.size() < kEnoughCorners) {
    const TrackedCorners tp = Track(c, p, false);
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
    const Eigen::Vector2d x = camera_.Normalize({px.x, px.y});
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
  std::vector<double> f;
  for (size_t i = 0; i < v.size(); ++i) {
    for (size_t k = i + 1; k < v.size(); ++k) {
      AddPairFraction(v[i].p.az - v[k].p.az, v[i].n.az - v[k].n.az, v[i].a.az - v[k].a.az, f);
      AddPairFraction(v[i].p.el - v[k].p.el, v[i].n.el - v[k].n.el, v[i].a.el - v[k].a.el, f);
    }
  }
  return AgreedFraction(f);
}

}  // namespace vmap
