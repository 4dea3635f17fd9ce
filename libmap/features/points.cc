#include "libmap/features/points.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include <Eigen/Dense>
#if defined(__x86_64__)
#include <immintrin.h>
#endif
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

}  // namespace

// The reference side of the [DSRC11] refinement for one corner: its patch, the Jacobian of the
// model there, and the normal matrix H0 (see RefineScaleContrast).
struct CornerPatch {
  bool valid = false;  // false: the patch leaves the image or is flat; the corner is never tracked
  double tstd = 0;     // standard deviation of the patch
  Eigen::Matrix<double, 5, 5> h0;
  std::vector<float> tmpl;                // (2 r + 1)^2 intensities, row-major, then 8 zeros
  std::vector<std::array<float, 8>> jac;  // per pixel: (Tx, Ty, Tx dx + Ty dy, T, 1, 0, 0, 0)
};

struct ReferenceCorners::Patches {
  std::vector<CornerPatch> corners;
};

namespace {

CornerPatch MakeCornerPatch(const TrackingImage& ref, const cv::Point2f& ref_pt, int r) {
  CornerPatch p;
  if (ref.intensity.empty() || ref.grad_x.empty() || ref.grad_y.empty()) return p;  // not a reference
  const int count = (2 * r + 1) * (2 * r + 1);
  p.tmpl.assign(size_t(count) + 8, 0.0f);  // the padding lets AVX2 read 8 from any pixel
  p.jac.resize(size_t(count));
  const int rstep = static_cast<int>(ref.intensity.step1());
  double mean = 0, var = 0;
  p.h0.setZero();
  int k = 0;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx, ++k) {
      Bilinear w;
      if (!MakeBilinear(ref.intensity, ref_pt.x + dx, ref_pt.y + dy, &w)) return p;
      const float tv = Apply(ref.intensity.ptr<float>(), rstep, w);
      const float tx = Apply(ref.grad_x.ptr<float>(), rstep, w), ty = Apply(ref.grad_y.ptr<float>(), rstep, w);
      p.tmpl[size_t(k)] = tv;
      p.jac[size_t(k)] = {tx, ty, tx * dx + ty * dy, tv, 1.0f, 0.0f, 0.0f, 0.0f};
      mean += tv;
    }
  }
  mean /= count;
  for (int i = 0; i < count; ++i) {
    var += (p.tmpl[size_t(i)] - mean) * (p.tmpl[size_t(i)] - mean);
    // The outer product is symmetric (float products commute): its upper triangle suffices.
    const std::array<float, 8>& j = p.jac[size_t(i)];
    for (int a = 0; a < 5; ++a) {
      for (int b = a; b < 5; ++b) p.h0(a, b) += static_cast<double>(j[size_t(a)] * j[size_t(b)]);
    }
  }
  for (int a = 0; a < 5; ++a) {
    for (int b = 0; b < a; ++b) p.h0(a, b) = p.h0(b, a);
  }
  p.tstd = std::sqrt(var / count);
  p.valid = p.tstd >= 1.0;  // a flat patch cannot be refined
  return p;
}

constexpr int kMaxPatchSide = 41;

// One Gauss-Newton iteration's samples of the current image: per column and per row the bilinear
// offset and weight of the grid c + s u (arrays padded by 8), the photometric parameters.
struct PatchSamples {
  const CornerPatch& patch;
  const float* image;
  int step, side;
  const std::array<int, kMaxPatchSide + 8>* col_offset;
  const std::array<int, kMaxPatchSide + 8>* row_offset;
  const std::array<float, kMaxPatchSide + 8>* fx;
  const std::array<float, kMaxPatchSide + 8>* fy;
  float alpha, beta;
};

// g = J^T e and sse = e^T e with e = I(W(u; p)) - alpha T(u) - beta, pixel after pixel.
void ResidualSums(const PatchSamples& in, float g[5], float* sse) {
  const int step = in.step;
  int k = 0;
  for (int row = 0; row < in.side; ++row) {
    const float wy = (*in.fy)[size_t(row)], wy1 = 1 - wy;
    const float* line = in.image + (*in.row_offset)[size_t(row)];
    for (int col = 0; col < in.side; ++col, ++k) {
      const float wx = (*in.fx)[size_t(col)];
      const float* q = line + (*in.col_offset)[size_t(col)];
      // The weights and the sum in the order of Apply().
      const float v =
          (1 - wx) * wy1 * q[0] + wx * wy1 * q[1] + (1 - wx) * wy * q[step] + wx * wy * q[step + 1];
      const float e = v - in.alpha * in.patch.tmpl[size_t(k)] - in.beta;
      const std::array<float, 8>& j = in.patch.jac[size_t(k)];
      for (int p = 0; p < 5; ++p) g[p] += j[size_t(p)] * e;
      *sse += e * e;
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
#define VMAP_POINTS_AVX2 1
// ResidualSums with the same float operations: the residuals of 8 columns at once (each lane the
// scalar expression), then the sums pixel after pixel with the five components of J^T e in the
// lanes of one register (avx2 only, no FMA: nothing is contracted).
__attribute__((target("avx2"))) void ResidualSumsAvx2(const PatchSamples& in, float g[5],
                                                      float* sse) {
  const __m256 one = _mm256_set1_ps(1.0f), alpha = _mm256_set1_ps(in.alpha),
               beta = _mm256_set1_ps(in.beta);
  alignas(32) float e[kMaxPatchSide + 8];
  __m256 acc = _mm256_setzero_ps();
  float sum_sq = *sse;
  int k = 0;
  for (int row = 0; row < in.side; ++row) {
    const __m256 wy = _mm256_set1_ps((*in.fy)[size_t(row)]);
    const __m256 wy1 = _mm256_sub_ps(one, wy);
    const float* line = in.image + (*in.row_offset)[size_t(row)];
    for (int col = 0; col < in.side; col += 8) {
      const __m256 wx = _mm256_loadu_ps(&(*in.fx)[size_t(col)]);
      const __m256 wx1 = _mm256_sub_ps(one, wx);
      const __m256i x =
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&(*in.col_offset)[size_t(col)]));
      const __m256 q00 = _mm256_i32gather_ps(line, x, 4), q01 = _mm256_i32gather_ps(line + 1, x, 4);
      const __m256 q10 = _mm256_i32gather_ps(line + in.step, x, 4);
      const __m256 q11 = _mm256_i32gather_ps(line + in.step + 1, x, 4);
      __m256 v = _mm256_mul_ps(_mm256_mul_ps(wx1, wy1), q00);
      v = _mm256_add_ps(v, _mm256_mul_ps(_mm256_mul_ps(wx, wy1), q01));
      v = _mm256_add_ps(v, _mm256_mul_ps(_mm256_mul_ps(wx1, wy), q10));
      v = _mm256_add_ps(v, _mm256_mul_ps(_mm256_mul_ps(wx, wy), q11));
      const __m256 t = _mm256_loadu_ps(&in.patch.tmpl[size_t(k + col)]);
      _mm256_store_ps(&e[col], _mm256_sub_ps(_mm256_sub_ps(v, _mm256_mul_ps(alpha, t)), beta));
    }
    for (int col = 0; col < in.side; ++col, ++k) {
      acc = _mm256_add_ps(acc, _mm256_mul_ps(_mm256_loadu_ps(in.patch.jac[size_t(k)].data()),
                                             _mm256_set1_ps(e[col])));
      sum_sq += e[col] * e[col];
    }
  }
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, acc);
  for (int p = 0; p < 5; ++p) g[p] += lanes[p];
  *sse = sum_sq;
}
#endif

// The [DSRC11] model T(u) ~ a I(c + s u) + b, solved in inverse-compositional form [Baker and
// Matthews 2004] so that the 5x5 normal matrix comes from the key image's patch, once per feature:
// minimize sum_u [I(W(u; p)) - alpha T(W(u; dp)) - beta]^2 with W(u; p) = s u + c, alpha = 1/a,
// beta = -b/a. The Jacobian is (alpha grad T dW/dp, T, 1); alpha only scales the three geometric
// columns, so H(alpha) = S H0 S with S = diag(alpha, alpha, alpha, 1, 1) and H0 fixed. Each
// iteration then costs one bilinear sample per pixel. Returns false when the patch leaves the
// image or the model degenerates.
bool RefineScaleContrast(const CornerPatch& patch, const TrackingImage& cur, const TrackOptions& o,
                         TrackedPoint* t) {
  if (!patch.valid) return false;
  const int r = o.patch_radius_px;
  const int side = 2 * r + 1, count = side * side;
  if (side > kMaxPatchSide) return false;
  const int step = static_cast<int>(cur.intensity.step1());
  const float* ci = cur.intensity.ptr<float>();
  const double max_x = cur.intensity.cols - 1, max_y = cur.intensity.rows - 1;
  // The sample grid c + s u is separable: bilinear offsets and weights per column and per row.
  std::array<int, kMaxPatchSide + 8> col_offset, row_offset;
  std::array<float, kMaxPatchSide + 8> fx, fy;
  double cx = t->position.x, cy = t->position.y, s = 1, alpha = 1, beta = 0, rms = 0;
  for (int it = 0; it < 8; ++it) {
    for (int i = 0; i < side; ++i) {
      const double x = cx + s * (i - r), y = cy + s * (i - r);
      if (x < 0 || y < 0 || x >= max_x || y >= max_y) return false;
      const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
      col_offset[size_t(i)] = x0;
      fx[size_t(i)] = static_cast<float>(x - x0);
      row_offset[size_t(i)] = y0 * step;
      fy[size_t(i)] = static_cast<float>(y - y0);
    }
    for (int i = side; i < side + 8; ++i) {  // padding for 8-wide reads: a valid column
      col_offset[size_t(i)] = col_offset[size_t(side - 1)];
      fx[size_t(i)] = fx[size_t(side - 1)];
    }
    float g[5] = {0, 0, 0, 0, 0};
    float sse = 0;
    const PatchSamples samples{patch, ci, step, side, &col_offset, &row_offset, &fx, &fy,
                               static_cast<float>(alpha), static_cast<float>(beta)};
#ifdef VMAP_POINTS_AVX2
    if (o.simd && __builtin_cpu_supports("avx2")) {
      ResidualSumsAvx2(samples, g, &sse);
    } else {
      ResidualSums(samples, g, &sse);
    }
#else
    ResidualSums(samples, g, &sse);
#endif
    rms = std::sqrt(sse / count);
    Eigen::Matrix<double, 5, 1> sv;
    sv << alpha, alpha, alpha, 1, 1;
    const Eigen::Matrix<double, 5, 5> hm = sv.asDiagonal() * patch.h0 * sv.asDiagonal();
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
  const double tstd = patch.tstd;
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

namespace {

// `patches` (optional, one per point) are the reference patches made beforehand; without them each
// corner's patch is made here once LK has tracked it.
std::vector<TrackedPoint> Track(const TrackingImage& ref, const TrackingImage& cur, const std::vector<cv::Point2f>& points,
                                const TrackOptions& options, const std::vector<cv::Point2f>* predicted,
                                const std::vector<CornerPatch>* patches) {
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
    const bool refined = patches != nullptr
                             ? RefineScaleContrast((*patches)[i], cur, options, &t)
                             : RefineScaleContrast(MakeCornerPatch(ref, points[i], options.patch_radius_px), cur,
                                                   options, &t);
    if (refined) out.push_back(t);
  }
  return out;
}

}  // namespace

TrackingImage PrepareCurrentTracking(const cv::Mat& image, const TrackOptions& options) {
  TrackingImage t;
  if (image.empty()) return t;
  const cv::Mat gray = ToGray(image);
  t.size = gray.size();
  // LK reads the derivatives of the reference pyramid only; the refinement samples the current
  // image's intensity only.
  cv::buildOpticalFlowPyramid(gray, t.pyramid, cv::Size(options.window_px, options.window_px),
                              options.pyramid_levels - 1, /*withDerivatives=*/false);
  gray.convertTo(t.intensity, CV_32F);
  return t;
}

std::vector<TrackedPoint> TrackCorners(const TrackingImage& ref, const TrackingImage& cur,
                                       const std::vector<cv::Point2f>& points, const TrackOptions& options,
                                       const std::vector<cv::Point2f>* predicted) {
  return Track(ref, cur, points, options, predicted, nullptr);
}

ReferenceCorners PrepareReferenceCorners(const TrackingImage& reference, const std::vector<cv::Point2f>& points,
                                         const TrackOptions& options) {
  ReferenceCorners r;
  r.image = reference;
  r.points = points;
  r.patch_radius_px = options.patch_radius_px;
  auto patches = std::make_shared<ReferenceCorners::Patches>();
  patches->corners.reserve(points.size());
  for (const auto& p : points) patches->corners.push_back(MakeCornerPatch(reference, p, options.patch_radius_px));
  r.patches = std::move(patches);
  return r;
}

std::vector<TrackedPoint> TrackCorners(const ReferenceCorners& reference, const TrackingImage& current,
                                       const TrackOptions& options, const std::vector<cv::Point2f>* predicted) {
  const bool prepared = reference.patches != nullptr && reference.patch_radius_px == options.patch_radius_px &&
                        reference.patches->corners.size() == reference.points.size();
  return Track(reference.image, current, reference.points, options, predicted,
               prepared ? &reference.patches->corners : nullptr);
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
