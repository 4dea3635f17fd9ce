#include "libmap/mapping/trackers.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "libmap/geometry/essential.h"
#include "libmap/geometry/trifocal.h"
#include "libmap/similarity/mutual_information.h"

namespace vmap {

const char* KeyFamilyName(KeyFamily f) {
  switch (f) {
    case KeyFamily::kMi: return "mi";
    case KeyFamily::kLines: return "lines";
    case KeyFamily::kLinesPoints: return "lines+points";
  }
  return "?";
}

StatusOr<KeyFamily> ParseKeyFamily(std::string_view name) {
  if (name == "mi") return KeyFamily::kMi;
  if (name == "lines") return KeyFamily::kLines;
  if (name == "lines+points") return KeyFamily::kLinesPoints;
  return InvalidArgument("unknown feature family '" + std::string(name) + "' (mi, lines or lines+points)");
}

Status SelectionThresholds::Validate() const {
  if (min_lines < 13) return InvalidArgument("--min-lines must be at least 13 (the trifocal tensor needs 13 lines)");
  if (!(min_inlier_ratio >= 0 && min_inlier_ratio <= 1)) return InvalidArgument("--min-inlier-ratio must be in [0, 1]");
  if (min_features < 1) return InvalidArgument("--min-features must be positive");
  if (!(min_mi_ratio > 0 && min_mi_ratio < 1)) return InvalidArgument("--min-mi-ratio must be in (0, 1)");
  if (!(max_shift_fraction > 0 && max_shift_fraction < 0.5)) return InvalidArgument("--max-shift must be in (0, 0.5)");
  if (mi_downscale < 1 || mi_downscale > 8) return InvalidArgument("--mi-downscale must be 1..8");
  if (!(max_spacing_m >= 0)) return InvalidArgument("max_spacing_m must be >= 0");
  if (!(max_rotation_rad >= 0)) return InvalidArgument("max_rotation_rad must be >= 0");
  if (!(max_threshold_fraction > 0 && max_threshold_fraction <= 1)) {
    return InvalidArgument("--max-threshold-fraction must be in (0, 1]");
  }
  return Status::Ok();
}

FramePreparer::FramePreparer(KeyFamily family, const SelectionThresholds& thresholds, bool current_only)
    : family_(family), thresholds_(thresholds), current_only_(current_only) {
  if (family_ != KeyFamily::kMi) detector_ = std::make_unique<LineDetector>();
}

StatusOr<PreparedFrame> FramePreparer::Prepare(int64_t index, const cv::Mat& image) const {
  PreparedFrame p;
  p.index = index;
  if (image.channels() == 1) {
    p.gray = image.depth() == CV_8U ? image : cv::Mat();
    if (image.depth() != CV_8U) image.convertTo(p.gray, CV_8U, 1.0 / 256.0);
  } else {
    cv::cvtColor(image, p.gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  }
  if (family_ == KeyFamily::kMi) {
    if (thresholds_.mi_downscale == 1) {
      p.mi_image = p.gray;
    } else {
      cv::resize(p.gray, p.mi_image, cv::Size(), 1.0 / thresholds_.mi_downscale, 1.0 / thresholds_.mi_downscale,
                 cv::INTER_AREA);
    }
    return p;
  }
  VMAP_ASSIGN_OR_RETURN(p.lines, detector_->Detect(p.gray));
  if (family_ == KeyFamily::kLinesPoints) {
    p.tracking = current_only_ ? PrepareCurrentTracking(p.gray) : PrepareTracking(p.gray);
  }
  return p;
}

namespace {

// Lines of the key image followed through the frames after it (6.2.2): the first frame after the
// key is matched two-view; from then on, the key's lines matched in I_c-1 are chained into I_c and
// the triplets verified by the trifocal tensor with RANSAC.
class LineChain {
 public:
  void Reset(const DetectedLines& key) {
    key_ = key;
    key_lines_ = key.size();
    have_previous_ = false;
    key_to_previous_.clear();
  }
  // Returns (surviving lines, inlier ratio).
  std::pair<int, double> Step(const DetectedLines& current) {
    if (!have_previous_) {
      key_to_previous_ = MatchLines(key_, current);
      previous_ = current;
      have_previous_ = true;
      return {int(key_to_previous_.size()), 1.0};
    }
    const std::vector<LineTripletMatch> triplets = MatchThreeViews(key_, previous_, current, {}, &key_to_previous_);
    std::vector<LineMatch> next;  // the key's lines followed into `current`
    double ratio = 1.0;
    if (triplets.size() < 13) {
      // Too few for the trifocal tensor (a low-texture view): the chained triplets count as they
      // are, unverified, so that a plain wall does not make every frame a key image.
      for (const auto& t : triplets) next.push_back({t.i0, t.i2, 0});
    } else {
      std::vector<LineTriplet> segments;
      segments.reserve(triplets.size());
      for (const auto& t : triplets) {
        segments.push_back({{key_.segments[size_t(t.i0)], previous_.segments[size_t(t.i1)], current.segments[size_t(t.i2)]}});
      }
      auto ransac = EstimateTrifocalRansac(segments);
      if (ransac.ok()) {
        for (int k : ransac->inliers) next.push_back({triplets[size_t(k)].i0, triplets[size_t(k)].i2, 0});
      }
      ratio = double(next.size()) / double(triplets.size());
    }
    const int surviving = int(next.size());
    key_to_previous_ = std::move(next);
    previous_ = current;
    return {surviving, ratio};
  }
  int key_lines() const { return key_lines_; }

 private:
  DetectedLines key_, previous_;
  int key_lines_ = 0;
  bool have_previous_ = false;
  std::vector<LineMatch> key_to_previous_;  // sorted by key index (MatchLines' order)
};

class LinesTracker : public KeyTracker {
 public:
  explicit LinesTracker(const SelectionThresholds& t) : t_(t) {}
  Status Reset(const PreparedFrame& key) override {
    if (!key.lines) return Internal("lines tracker needs prepared lines");
    chain_.Reset(*key.lines);
    return Status::Ok();
  }
  StatusOr<TrackStep> Step(const PreparedFrame& frame) override {
    if (!frame.lines) return Internal("lines tracker needs prepared lines");
    const auto [n, ratio] = chain_.Step(*frame.lines);
    TrackStep s;
    s.lines = n;
    s.threshold = std::max(3, std::min(t_.min_lines, int(t_.max_threshold_fraction * chain_.key_lines())));
    s.similar = n >= s.threshold && ratio >= t_.min_inlier_ratio;
    return s;
  }
  const std::vector<cv::Point2f>& key_corners() const override { return no_corners_; }

 private:
  SelectionThresholds t_;
  LineChain chain_;
  std::vector<cv::Point2f> no_corners_;
};

class LinesPointsTracker : public KeyTracker {
 public:
  LinesPointsTracker(const SelectionThresholds& t, const Camera& camera) : t_(t), camera_(camera) {}
  Status Reset(const PreparedFrame& key) override {
    if (!key.lines || !key.tracking) return Internal("lines+points tracker needs prepared lines and pyramids");
    chain_.Reset(*key.lines);
    corners_ = DetectCorners(key.gray);
    // Patches once per key image; a frame prepared as a current one only lacks the gradients.
    key_corners_ = PrepareReferenceCorners(key.tracking->grad_x.empty() ? PrepareTracking(key.gray) : *key.tracking,
                                           corners_);
    predicted_ = corners_;
    return Status::Ok();
  }
  StatusOr<TrackStep> Step(const PreparedFrame& frame) override {
    if (!frame.lines || !frame.tracking) return Internal("lines+points tracker needs prepared lines and pyramids");
    TrackStep s;
    s.lines = chain_.Step(*frame.lines).first;
    // Corners of the key image tracked into the current frame (7.2.1), started from where they
    // were in the previous frame; 5-point RANSAC rejects the outliers.
    const std::vector<TrackedPoint> tracked = TrackCorners(key_corners_, *frame.tracking, {}, &predicted_);
    std::vector<cv::Point2f> a, b;
    for (const auto& p : tracked) {
      a.push_back(corners_[size_t(p.index)]);
      b.push_back(p.position);
    }
    if (a.size() >= 5) {
      auto e = EstimateEssentialRansac(a, b, camera_);
      if (e.ok()) {
        s.points = e->num_inliers;
        for (size_t k = 0; k < tracked.size(); ++k) {
          if (e->inlier_mask[k]) predicted_[size_t(tracked[k].index)] = tracked[k].position;
        }
      }
    }
    const int available = chain_.key_lines() + int(corners_.size());
    s.threshold = std::max(3, std::min(t_.min_features, int(t_.max_threshold_fraction * available)));
    s.similar = s.shared() >= s.threshold;
    return s;
  }
  const std::vector<cv::Point2f>& key_corners() const override { return corners_; }

 private:
  SelectionThresholds t_;
  Camera camera_;
  LineChain chain_;
  ReferenceCorners key_corners_;
  std::vector<cv::Point2f> corners_, predicted_;
};

class MiTracker : public KeyTracker {
 public:
  explicit MiTracker(const SelectionThresholds& t) : t_(t) {}
  Status Reset(const PreparedFrame& key) override {
    key_ = key.mi_image;
    VMAP_ASSIGN_OR_RETURN(self_mi_, MutualInformation(key_, key_));
    if (self_mi_ <= 0) self_mi_ = 1e-9;  // a flat key image: every frame will look different
    shift_ = Eigen::Vector2d::Zero();
    return Status::Ok();
  }
  StatusOr<TrackStep> Step(const PreparedFrame& frame) override {
    MiRegistrationOptions o;
    o.levels = 2;
    auto r = RegisterMi(frame.mi_image, key_, o, shift_);
    if (!r.ok()) return r.status();
    shift_ = r->shift;
    TrackStep s;
    s.mi_ratio = r->mi / self_mi_;
    s.shift_px = r->shift.norm() * t_.mi_downscale;
    s.similar = s.mi_ratio >= t_.min_mi_ratio && s.shift_px <= t_.max_shift_fraction * frame.gray.cols;
    return s;
  }
  const std::vector<cv::Point2f>& key_corners() const override { return no_corners_; }

 private:
  SelectionThresholds t_;
  cv::Mat key_;
  double self_mi_ = 1.0;
  Eigen::Vector2d shift_ = Eigen::Vector2d::Zero();
  std::vector<cv::Point2f> no_corners_;
};

}  // namespace

std::unique_ptr<KeyTracker> MakeKeyTracker(KeyFamily family, const SelectionThresholds& thresholds,
                                           const Camera& camera) {
  switch (family) {
    case KeyFamily::kMi: return std::make_unique<MiTracker>(thresholds);
    case KeyFamily::kLines: return std::make_unique<LinesTracker>(thresholds);
    case KeyFamily::kLinesPoints: return std::make_unique<LinesPointsTracker>(thresholds, camera);
  }
  return nullptr;
}

}  // namespace vmap
