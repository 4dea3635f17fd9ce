#include "libmap/features/points.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Dense>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace vmap {
namespace {

cv::Mat ToGray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

// Bilinear weights of (x, y), shared by the image and its two gradient maps.
struct Bilinear {
  int offset;  // y0 * step + x0, in floats
  float w00, w01, w10, w11;
};

inline bool MakeBilinear(const cv::Mat& img, double x, double y, Bilinear* b) {
  if (x < 0 || y < 0 || x >= img.cols - 1 || y >= img.rows - 1) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  b->offset = y0 * static_cast<int>(img.step1()) + x0;
  b->w00 = (1 - fx) * (1 - fy);
  b->w01 = fx * (1 - fy);
  b->w10 = (1 - fx) * fy;
  b->w11 = fx * fy;
  return true;
}

inline float Apply(const float* data, int step, const Bilinear& b) {
  const float* p = data + b.offset;
  return b.w00 * p[0] + b.w01 * p[1] + b.w10 * p[step] + b.w11 * p[step + 1];
}

// The [DSRC11] model T(u) ~ a I(c + s u) + b, solved in inverse-compositional form [Baker and
// Matthews 2004] so that the 5x5 normal matrix comes from the key image's patch, once per feature:
// minimize sum_u [I(W(u; p)) - alpha T(W(u; dp)) - beta]^2 with W(u; p) = s u + c, alpha = 1/a,
// beta = -b/a. The Jacobian is (alpha grad T dW/dp, T, 1); alpha only scales the three geometric
// columns, so H(alpha) = S H0 S with S = diag(alpha, alpha, alpha, 1, 1) and H0 fixed. Each
// iteration then costs one bilinear sample per pixel. Returns false when the patch leaves the
// image or the model degenerates.
bool RefineScaleContrast(const TrackingImage& ref, const TrackingImage& cur, const cv::Point2f& ref_pt,
                         const TrackOptions& o, TrackedPoint* t) {
  const int r = o.patch_radius_px;
  const int count = (2 * r + 1) * (2 * r + 1);
  constexpr int kMaxCount = 41 * 41;
  if (count > kMaxCount) return false;
  std::array<float, kMaxCount> tmpl;
  std::array<std::array<float, 5>, kMaxCount> jac;
  const int rstep = static_cast<int>(ref.intensity.step1());
  double mean = 0, var = 0;
  Eigen::Matrix<double, 5, 5> h0 = Eigen::Matrix<double, 5, 5>::Zero();
  int k = 0;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx, ++k) {
      Bilinear w;
      if (!MakeBilinear(ref.intensity, ref_pt.x + dx, ref_pt.y + dy, &w)) return false;
      const float tv = Apply(ref.intensity.ptr<float>(), rstep, w);
      const float tx = Apply(ref.grad_x.ptr<float>(), rstep, w), ty = Apply(ref.grad_y.ptr<float>(), rstep, w);
      tmpl[k] = tv;
      jac[k] = {tx, ty, tx * dx + ty * dy, tv, 1.0f};
      mean += tv;
    }
  }
  mean /= count;
  for (int i = 0; i < count; ++i) {
    var += (tmpl[i] - mean) * (tmpl[i] - mean);
    Eigen::Map<const Eigen::Matrix<float, 5, 1>> j(jac[i].data());
    h0 += (j * j.transpose()).cast<double>();
  }
  const double tstd = std::sqrt(var / count);
  if (tstd < 1.0) return false;  // flat patch
  const int step = static_cast<int>(cur.intensity.step1());
  const float* ci = cur.intensity.ptr<float>();
  double cx = t->position.x, cy = t->position.y, s = 1, alpha = 1, beta = 0, rms = 0;
  for (int it = 0; it < 8; ++it) {
    float g[5] = {0, 0, 0, 0, 0};
    float sse = 0;
    k = 0;
    const float fa = static_cast<float>(alpha), fb = static_cast<float>(beta);
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx, ++k) {
        Bilinear w;
        if (!MakeBilinear(cur.intensity, cx + s * dx, cy + s * dy, &w)) return false;
        const float e = Apply(ci, step, w) - fa * tmpl[k] - fb;
        for (int p = 0; p < 5; ++p) g[p] += jac[k][p] * e;
        sse += e * e;
      }
    }
    rms = std::sqrt(sse / count);
    Eigen::Matrix<double, 5, 1> sv;
    sv << alpha, alpha, alpha, 1, 1;
    const Eigen::Matrix<double, 5, 5> hm = sv.asDiagonal() * h0 * sv.asDiagonal();
    Eigen::Matrix<double, 5, 1> gm;
    for (int p = 0; p < 5; ++p) gm(p) = sv(p) * g[p];
    // The template-side step: e(dp) = e + J dp with J of -alpha T(W(u; dp)) - beta, hence
    // dp = (J^T J)^-1 J^T e for the template parameters; the geometric part is inverted and composed.
    const Eigen::Matrix<double, 5, 1> d = hm.ldlt().solve(gm);
    if (!d.allFinite()) return false;
    const double ds = d(2);
    if (!(1.0 + ds > 0.1)) return false;
    // W(u; p) o W(u; dp)^-1: s' = s / (1 + ds), c' = c - s dc / (1 + ds).
    cx -= s * d(0) / (1 + ds);
    cy -= s * d(1) / (1 + ds);
    s /= (1 + ds);
    alpha += d(3);  // the photometric parameters live on the template side: additive
    beta += d(4);
    if (std::abs(d(0)) < 0.02 && std::abs(d(1)) < 0.02 && std::abs(ds) < 1e-3) break;
  }
  if (!(alpha > 0.2 && alpha < 5)) return false;
  if (std::abs(s - 1) > o.max_scale_change) return false;
  if (rms / (alpha * tstd) > o.max_residual) return false;
  if (std::hypot(cx - t->position.x, cy - t->position.y) > 3.0) return false;  // diverged from LK
  t->position = cv::Point2f(static_cast<float>(cx), static_cast<float>(cy));
  t->scale = static_cast<float>(s);
  t->gain = static_cast<float>(1.0 / alpha);
  t->bias = static_cast<float>(-beta / alpha);
  t->residual = static_cast<float>(rms / (alpha * tstd));
  return true;
}

}  // namespace

std::vector<cv::Point2f> DetectCorners(const cv::Mat& image, const CornerOptions& options) {
  std::vector<cv::Point2f> out;
  if (image.empty() || options.max_corners <= 0) return out;
  const cv::Mat gray = ToGray(image);
  std::vector<cv::KeyPoint> kps;
  cv::FAST(gray, kps, options.fast_threshold, true);
  const int grid = std::max(1, options.grid);
  const int per_cell = std::max(1, (options.max_corners + grid * grid - 1) / (grid * grid));
  std::vector<std::vector<cv::KeyPoint>> cells(grid * grid);
  for (const auto& kp : kps) {
    if (kp.pt.x < options.border_px || kp.pt.y < options.border_px || kp.pt.x >= gray.cols - options.border_px ||
        kp.pt.y >= gray.rows - options.border_px) {
      continue;
    }
    const int cx = std::min(grid - 1, static_cast<int>(kp.pt.x * grid / gray.cols));
    const int cy = std::min(grid - 1, static_cast<int>(kp.pt.y * grid / gray.rows));
    cells[cy * grid + cx].push_back(kp);
  }
  std::vector<cv::KeyPoint> chosen, rest;
  for (auto& c : cells) {
    std::sort(c.begin(), c.end(), [](const auto& p, const auto& q) { return p.response > q.response; });
    for (size_t i = 0; i < c.size(); ++i) (static_cast<int>(i) < per_cell ? chosen : rest).push_back(c[i]);
  }
  // Cells without texture leave room: fill with the strongest remaining corners.
  std::sort(chosen.begin(), chosen.end(), [](const auto& p, const auto& q) { return p.response > q.response; });
  std::sort(rest.begin(), rest.end(), [](const auto& p, const auto& q) { return p.response > q.response; });
  for (const auto& kp : chosen) {
    if (static_cast<int>(out.size()) >= options.max_corners) break;
    out.push_back(kp.pt);
  }
  for (const auto& kp : rest) {
    if (static_cast<int>(out.size()) >= options.max_corners) break;
    out.push_back(kp.pt);
  }
  return out;
}

TrackingImage PrepareTracking(const cv::Mat& image, const TrackOptions& options) {
  TrackingImage t;
  if (image.empty()) return t;
  const cv::Mat gray = ToGray(image);
  t.size = gray.size();
  cv::buildOpticalFlowPyramid(gray, t.pyramid, cv::Size(options.window_px, options.window_px),
                              options.pyramid_levels - 1);
  gray.convertTo(t.intensity, CV_32F);
  cv::Scharr(t.intensity, t.grad_x, CV_32F, 1, 0, 1.0 / 32);
  cv::Scharr(t.intensity, t.grad_y, CV_32F, 0, 1, 1.0 / 32);
  return t;
}

std::vector<TrackedPoint> TrackCorners(const TrackingImage& ref, const TrackingImage& cur,
                                       const std::vector<cv::Point2f>& points, const TrackOptions& options,
                                       const std::vector<cv::Point2f>* predicted) {
  std::vector<TrackedPoint> out;
  if (points.empty() || ref.pyramid.empty() || cur.pyramid.empty() || ref.size != cur.size) return out;
  std::vector<cv::Point2f> next;
  int flags = 0;
  if (predicted != nullptr && predicted->size() == points.size()) {
    next = *predicted;
    flags = cv::OPTFLOW_USE_INITIAL_FLOW;
  }
  std::vector<uint8_t> status;
  std::vector<float> err;
  const cv::Size win(options.window_px, options.window_px);
  // With the refinement LK only has to land within its convergence basin: fewer, coarser steps.
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                              options.scale_contrast_model ? 10 : 30, options.scale_contrast_model ? 0.05 : 0.01);
  cv::calcOpticalFlowPyrLK(ref.pyramid, cur.pyramid, points, next, status, err, win, options.pyramid_levels - 1, term,
                           flags);
  if (!options.scale_contrast_model) {
    std::vector<cv::Point2f> back;
    std::vector<uint8_t> back_status;
    cv::calcOpticalFlowPyrLK(cur.pyramid, ref.pyramid, next, back, back_status, err, win, options.pyramid_levels - 1,
                             term);
    for (size_t i = 0; i < points.size(); ++i) {
      if (!status[i] || !back_status[i]) continue;
      if (cv::norm(back[i] - points[i]) > options.max_forward_backward_px) continue;
      TrackedPoint t;
      t.index = static_cast<int>(i);
      t.position = next[i];
      out.push_back(t);
    }
    return out;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    if (!status[i]) continue;
    TrackedPoint t;
    t.index = static_cast<int>(i);
    t.position = next[i];
    if (RefineScaleContrast(ref, cur, points[i], options, &t)) {
      out.push_back(t);
    }
  }
  return out;
}

// Why the photometric/scale model: in teach-and-repeat the reference is a key image taken up to a
// few metres earlier, so a corner's patch is magnified as the robot approaches (scale 1.1-1.3
// between key images) and the auto-exposure changes gain and offset. Plain LK matches the patch
// under pure translation and brightness constancy; it stays equivalent only for frame-to-frame
// tracking (s ~ 1, a ~ 1). Every track therefore goes through LK (coarse, large displacements)
// and then the 5-parameter refinement against the key image's patch.
std::vector<TrackedPoint> TrackCorners(const cv::Mat& reference, const cv::Mat& current,
                                       const std::vector<cv::Point2f>& points, const TrackOptions& options,
                                       const std::vector<cv::Point2f>* predicted) {
  if (points.empty() || reference.empty() || current.empty() || reference.size() != current.size()) return {};
  return TrackCorners(PrepareTracking(reference, options), PrepareTracking(current, options), points, options,
                      predicted);
}

DescribedPoints DetectOrb(const cv::Mat& image, int max_points) {
  DescribedPoints out;
  if (image.empty()) return out;
  auto orb = cv::ORB::create(max_points);
  std::vector<cv::KeyPoint> kps;
  orb->detectAndCompute(ToGray(image), cv::noArray(), kps, out.descriptors);
  for (const auto& k : kps) out.points.push_back(k.pt);
  return out;
}

std::vector<PointMatch> MatchDescribedPoints(const DescribedPoints& a, const DescribedPoints& b, double ratio) {
  std::vector<PointMatch> out;
  if (a.size() == 0 || b.size() < 2) return out;
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> ab;
  std::vector<cv::DMatch> ba;
  matcher.knnMatch(a.descriptors, b.descriptors, ab, 2);
  matcher.match(b.descriptors, a.descriptors, ba);
  for (const auto& m : ab) {
    if (m.size() < 2 || m[0].distance >= ratio * m[1].distance) continue;
    if (ba[m[0].trainIdx].trainIdx != m[0].queryIdx) continue;
    out.push_back({m[0].queryIdx, m[0].trainIdx, static_cast<int>(m[0].distance)});
  }
  return out;
}

}  // namespace vmap
