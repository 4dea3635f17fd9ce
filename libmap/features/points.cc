#include "libmap/features/points.h"

#include <algorithm>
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

// Bilinear sample of a CV_32F image; false outside.
bool Sample(const cv::Mat& img, double x, double y, double* v) {
  if (x < 0 || y < 0 || x >= img.cols - 1 || y >= img.rows - 1) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = img.ptr<float>(y0) + x0;
  const float* r1 = img.ptr<float>(y0 + 1) + x0;
  *v = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  return true;
}

// Gauss-Newton on p = (cx, cy, s, a, b) for T(u) ~ a I(c + s u) + b [DSRC11]. Returns false when
// the patch leaves the image or the model degenerates.
bool RefineScaleContrast(const cv::Mat& ref, const cv::Mat& cur, const cv::Mat& gx, const cv::Mat& gy,
                         const cv::Point2f& ref_pt, const TrackOptions& o, TrackedPoint* t) {
  const int r = o.patch_radius_px;
  const int count = (2 * r + 1) * (2 * r + 1);
  std::vector<double> tmpl(count);
  double mean = 0, var = 0;
  int k = 0;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx, ++k) {
      if (!Sample(ref, ref_pt.x + dx, ref_pt.y + dy, &tmpl[k])) return false;
      mean += tmpl[k];
    }
  }
  mean /= count;
  for (double v : tmpl) var += (v - mean) * (v - mean);
  const double tstd = std::sqrt(var / count);
  if (tstd < 1.0) return false;  // flat patch
  double cx = t->position.x, cy = t->position.y, s = 1, a = 1, b = 0, rms = 0;
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix<double, 5, 5> h = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
    double sse = 0;
    k = 0;
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx, ++k) {
        const double x = cx + s * dx, y = cy + s * dy;
        double iv, ix, iy;
        if (!Sample(cur, x, y, &iv) || !Sample(gx, x, y, &ix) || !Sample(gy, x, y, &iy)) return false;
        const double res = a * iv + b - tmpl[k];
        Eigen::Matrix<double, 5, 1> j;
        j << a * ix, a * iy, a * (ix * dx + iy * dy), iv, 1.0;
        h += j * j.transpose();
        g += j * res;
        sse += res * res;
      }
    }
    rms = std::sqrt(sse / count);
    const Eigen::Matrix<double, 5, 1> d = h.ldlt().solve(-g);
    if (!d.allFinite()) return false;
    cx += d(0);
    cy += d(1);
    s += d(2);
    a += d(3);
    b += d(4);
    if (std::abs(d(0)) < 0.01 && std::abs(d(1)) < 0.01 && std::abs(d(2)) < 1e-4) break;
  }
  if (std::abs(s - 1) > o.max_scale_change || !(a > 0.2 && a < 5)) return false;
  if (rms / tstd > o.max_residual) return false;
  if (std::hypot(cx - t->position.x, cy - t->position.y) > 3.0) return false;  // diverged from LK
  t->position = cv::Point2f(static_cast<float>(cx), static_cast<float>(cy));
  t->scale = static_cast<float>(s);
  t->gain = static_cast<float>(a);
  t->bias = static_cast<float>(b);
  t->residual = static_cast<float>(rms / tstd);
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

// Why the photometric/scale model: in teach-and-repeat the reference is a key image taken up to a
// few metres earlier, so a corner's patch is magnified as the robot approaches (scale 1.1-1.3
// between key images) and the auto-exposure changes gain and offset. Plain LK matches the patch
// under pure translation and brightness constancy; it stays equivalent only for frame-to-frame
// tracking (s ~ 1, a ~ 1). Every track therefore goes through LK (coarse, large displacements)
// and then the 5-parameter refinement against the key image's patch.
std::vector<TrackedPoint> TrackCorners(const cv::Mat& reference, const cv::Mat& current,
                                       const std::vector<cv::Point2f>& points, const TrackOptions& options,
                                       const std::vector<cv::Point2f>* predicted) {
  std::vector<TrackedPoint> out;
  if (points.empty() || reference.empty() || current.empty() || reference.size() != current.size()) return out;
  const cv::Mat ref = ToGray(reference), cur = ToGray(current);
  std::vector<cv::Point2f> next;
  int flags = 0;
  if (predicted != nullptr && predicted->size() == points.size()) {
    next = *predicted;
    flags = cv::OPTFLOW_USE_INITIAL_FLOW;
  }
  std::vector<uint8_t> status;
  std::vector<float> err;
  const cv::Size win(options.window_px, options.window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  cv::calcOpticalFlowPyrLK(ref, cur, points, next, status, err, win, options.pyramid_levels - 1, term, flags);
  if (!options.scale_contrast_model) {
    std::vector<cv::Point2f> back;
    std::vector<uint8_t> back_status;
    cv::calcOpticalFlowPyrLK(cur, ref, next, back, back_status, err, win, options.pyramid_levels - 1, term);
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
  cv::Mat reff, curf, gx, gy;
  ref.convertTo(reff, CV_32F);
  cur.convertTo(curf, CV_32F);
  cv::Scharr(curf, gx, CV_32F, 1, 0, 1.0 / 32);
  cv::Scharr(curf, gy, CV_32F, 0, 1, 1.0 / 32);
  for (size_t i = 0; i < points.size(); ++i) {
    if (!status[i]) continue;
    TrackedPoint t;
    t.index = static_cast<int>(i);
    t.position = next[i];
    if (RefineScaleContrast(reff, curf, gx, gy, points[i], options, &t)) out.push_back(t);
  }
  return out;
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
