#include "libmap/similarity/mutual_information.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Dense>
#if defined(__x86_64__)
#include <immintrin.h>
#endif
#include <opencv2/imgproc.hpp>

namespace vmap {
namespace {

constexpr int kMaxParams = 2;
constexpr int kMaxPairs = kMaxParams * (kMaxParams + 1) / 2;

// Cubic B-spline (the window phi of 5.5-5.6, 5.12) and its first two derivatives.
inline void BSpline3(double t, double* b, double* d1, double* d2) {
  const double a = std::abs(t);
  if (a < 1.0) {
    *b = 2.0 / 3.0 - t * t + 0.5 * a * a * a;
    *d1 = -2.0 * t + 1.5 * t * a;
    *d2 = -2.0 + 3.0 * a;
  } else if (a < 2.0) {
    const double u = 2.0 - a;
    *b = u * u * u / 6.0;
    *d1 = (t > 0 ? -0.5 : 0.5) * u * u;
    *d2 = u;
  } else {
    *b = *d1 = *d2 = 0.0;
  }
}

cv::Mat ToFloatGray(const cv::Mat& image) {
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  cv::Mat f;
  gray.convertTo(f, CV_32F);
  return f;
}

Status CheckPair(const cv::Mat& moving, const cv::Mat& reference, const cv::Mat& mask) {
  if (moving.empty() || reference.empty()) return InvalidArgument("mutual information: empty image");
  if (moving.size() != reference.size()) {
    return InvalidArgument("mutual information: image sizes differ (" + std::to_string(moving.cols) + "x" +
                           std::to_string(moving.rows) + " vs " + std::to_string(reference.cols) + "x" +
                           std::to_string(reference.rows) + ")");
  }
  for (const cv::Mat* m : {&moving, &reference}) {
    if (m->depth() != CV_8U && !(m->depth() == CV_32F && m->channels() == 1)) {
      return InvalidArgument("mutual information: expected 8-bit or single-channel float images");
    }
  }
  if (!mask.empty() && (mask.size() != moving.size() || mask.type() != CV_8U)) {
    return InvalidArgument("mutual information: the mask must be CV_8U of the image size");
  }
  return Status::Ok();
}

// Joint histogram (5.5)-(5.6) and its derivatives (5.15)-(5.16), unnormalized, for n parameters
// (0, 1 or 2): bin (i, j) at i * nb + j, nb = N_c + 2.
struct JointHistogram {
  std::vector<double> p;
  std::vector<std::array<double, kMaxParams>> dp;
  std::vector<std::array<double, kMaxPairs>> d2p;
  int64_t count = 0;  // pixels that counted
};

// The window weights of one pixel: phi(i - v) for the 4 moving bins bi - 1 .. bi + 2 (and its
// first two derivatives in v), phi(j - w) for the reference's; the moving derivatives dv/dq_k and
// d2v/dq_k dq_l scaled to bins.
struct PixelWindows {
  int bi, bj;
  double wi[4], dwi[4], d2wi[4], wj[4];
  double dvk[kMaxParams], d2vk[kMaxPairs];
};

inline void Windows(float moving, float reference, const float* const* dv, const float* const* d2v, int x, int n,
                    int pairs, double scale, PixelWindows* w) {
  const double vi = std::clamp(static_cast<double>(moving), 0.0, 255.0) * scale;
  const double vj = std::clamp(static_cast<double>(reference), 0.0, 255.0) * scale;
  w->bi = static_cast<int>(std::floor(vi));
  w->bj = static_cast<int>(std::floor(vj));
  double tmp1, tmp2;
  for (int a = 0; a < 4; ++a) {
    BSpline3((w->bi - 1 + a) - vi, &w->wi[a], &w->dwi[a], &w->d2wi[a]);
    w->dwi[a] = -w->dwi[a];  // d phi(i - v) / dv
    BSpline3((w->bj - 1 + a) - vj, &w->wj[a], &tmp1, &tmp2);
  }
  for (int k = 0; k < n; ++k) w->dvk[k] = dv[k][x] * scale;
  for (int k = 0; k < pairs; ++k) w->d2vk[k] = d2v[k][x] * scale;
}

// Row pointers of the inputs, the same for both histograms.
struct HistogramRows {
  const float *mv, *rv;
  const uint8_t* mk;
  const float* dv[kMaxParams] = {nullptr, nullptr};
  const float* d2v[kMaxPairs] = {nullptr, nullptr, nullptr};
};
inline HistogramRows Rows(const cv::Mat& moving, const cv::Mat* d_moving, const cv::Mat* d2_moving, int n, int pairs,
                          const cv::Mat& reference, const cv::Mat& mask, int y) {
  HistogramRows r{moving.ptr<float>(y), reference.ptr<float>(y), mask.empty() ? nullptr : mask.ptr<uint8_t>(y)};
  for (int k = 0; k < n; ++k) r.dv[k] = d_moving[k].ptr<float>(y);
  for (int k = 0; k < pairs; ++k) r.d2v[k] = d2_moving[k].ptr<float>(y);
  return r;
}

void Histogram(const cv::Mat& moving, const cv::Mat* d_moving, const cv::Mat* d2_moving, int n,
               const cv::Mat& reference, int bins, const cv::Mat& mask, JointHistogram* out) {
  const int nb = bins + 2;  // padding bins at -1 and N_c
  const int pairs = n * (n + 1) / 2;
  const double scale = (bins - 1) / 255.0;  // (5.7)
  std::vector<double>& p = out->p;
  auto& dp = out->dp;
  auto& d2p = out->d2p;
  for (int y = 0; y < moving.rows; ++y) {
    const HistogramRows r = Rows(moving, d_moving, d2_moving, n, pairs, reference, mask, y);
    for (int x = 0; x < moving.cols; ++x) {
      if (r.mk != nullptr && r.mk[x] == 0) continue;
      ++out->count;
      PixelWindows w;
      Windows(r.mv[x], r.rv[x], r.dv, r.d2v, x, n, pairs, scale, &w);
      for (int a = 0; a < 4; ++a) {
        const int i = w.bi - 1 + a + 1;  // +1: padding offset
        if (i < 0 || i >= nb || (w.wi[a] == 0.0 && w.dwi[a] == 0.0 && w.d2wi[a] == 0.0)) continue;
        // (5.15)-(5.16) per pixel: d phi = phi' dv, d2 phi = phi'' dv dv^T + phi' d2v.
        double g[kMaxParams], h[kMaxPairs];
        for (int k = 0; k < n; ++k) g[k] = w.dwi[a] * w.dvk[k];
        for (int k = 0, kl = 0; k < n; ++k) {
          for (int l = k; l < n; ++l, ++kl) h[kl] = w.d2wi[a] * w.dvk[k] * w.dvk[l] + w.dwi[a] * w.d2vk[kl];
        }
        for (int b = 0; b < 4; ++b) {
          const int j = w.bj - 1 + b + 1;
          if (j < 0 || j >= nb || w.wj[b] == 0.0) continue;
          const int idx = i * nb + j;
          p[idx] += w.wi[a] * w.wj[b];
          for (int k = 0; k < n; ++k) dp[idx][k] += g[k] * w.wj[b];
          for (int k = 0; k < pairs; ++k) d2p[idx][k] += h[k] * w.wj[b];
        }
      }
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
#define VMAP_MI_AVX2 1
// BSpline3 of the 4 lanes of t, each lane the scalar expressions in the same order (both pieces
// evaluated, then selected).
struct BSplineLanes {
  __m256d b, d1, d2;
};
__attribute__((target("avx2"))) inline BSplineLanes BSpline3Avx2(__m256d t) {
  const __m256d a = _mm256_andnot_pd(_mm256_set1_pd(-0.0), t);  // |t|
  const __m256d one = _mm256_set1_pd(1.0), two = _mm256_set1_pd(2.0);
  // |t| < 1
  const __m256d b1 = _mm256_add_pd(_mm256_sub_pd(_mm256_set1_pd(2.0 / 3.0), _mm256_mul_pd(t, t)),
                                   _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(0.5), a), a), a));
  const __m256d d11 = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(-2.0), t),
                                    _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(1.5), t), a));
  const __m256d d21 = _mm256_add_pd(_mm256_set1_pd(-2.0), _mm256_mul_pd(_mm256_set1_pd(3.0), a));
  // 1 <= |t| < 2
  const __m256d u = _mm256_sub_pd(two, a);
  const __m256d b2 = _mm256_div_pd(_mm256_mul_pd(_mm256_mul_pd(u, u), u), _mm256_set1_pd(6.0));
  const __m256d sign = _mm256_blendv_pd(_mm256_set1_pd(0.5), _mm256_set1_pd(-0.5),
                                        _mm256_cmp_pd(t, _mm256_setzero_pd(), _CMP_GT_OQ));
  const __m256d d12 = _mm256_mul_pd(_mm256_mul_pd(sign, u), u);
  const __m256d in1 = _mm256_cmp_pd(a, one, _CMP_LT_OQ), in2 = _mm256_cmp_pd(a, two, _CMP_LT_OQ);
  BSplineLanes r;
  r.b = _mm256_and_pd(_mm256_blendv_pd(b2, b1, in1), in2);
  r.d1 = _mm256_and_pd(_mm256_blendv_pd(d12, d11, in1), in2);
  r.d2 = _mm256_and_pd(_mm256_blendv_pd(u, d21, in1), in2);
  return r;
}

// Lane a of v in all four lanes.
template <int A>
__attribute__((target("avx2"))) inline __m256d Lane(__m256d v) {
  return _mm256_permute4x64_pd(v, A * 0x55);
}

// v += w * x, separately rounded (no FMA: the scalar loop's p += w * x).
__attribute__((target("avx2"))) inline void AddProduct(double* v, __m256d w, __m256d x) {
  _mm256_storeu_pd(v, _mm256_add_pd(_mm256_loadu_pd(v), _mm256_mul_pd(w, x)));
}

// Histogram with the same double operations (avx2 only, no FMA: nothing is contracted): the
// windows of a pixel's 4 moving bins and of its 4 reference bins each in the lanes of one
// register, then per moving bin the 4 reference bins in one register. Each bin still receives
// one product per pixel, pixel after pixel, so the sums are those of the portable loop bit for
// bit. The portable loop skips the terms whose weight is 0 and the bins past the padding; here
// they are added (exact zeros, which change no sum) into one more row and column that are not
// read back: a bin index reaches nb when v rounds to just above N_c - 1 (its weight there is ~0).
__attribute__((target("avx2"))) void HistogramAvx2(const cv::Mat& moving, const cv::Mat* d_moving,
                                                   const cv::Mat* d2_moving, int n, const cv::Mat& reference,
                                                   int bins, const cv::Mat& mask, JointHistogram* out) {
  const int nb = bins + 2;
  const int stride = nb + 1;
  const size_t plane = size_t(stride) * size_t(stride);
  const int pairs = n * (n + 1) / 2;
  const double scale = (bins - 1) / 255.0;
  // Planes: p, then dp_k, then d2p_kl, each (nb + 1) x (nb + 1).
  std::vector<double> acc(plane * size_t(1 + n + pairs), 0.0);
  double* const pp = acc.data();
  const double* const dpp = pp + plane;
  const double* const d2pp = dpp + plane * size_t(n);
  const __m256d offsets = _mm256_setr_pd(0.0, 1.0, 2.0, 3.0);
  for (int y = 0; y < moving.rows; ++y) {
    const HistogramRows r = Rows(moving, d_moving, d2_moving, n, pairs, reference, mask, y);
    for (int x = 0; x < moving.cols; ++x) {
      if (r.mk != nullptr && r.mk[x] == 0) continue;
      ++out->count;
      const double vi = std::clamp(static_cast<double>(r.mv[x]), 0.0, 255.0) * scale;
      const double vj = std::clamp(static_cast<double>(r.rv[x]), 0.0, 255.0) * scale;
      const int bi = static_cast<int>(std::floor(vi)), bj = static_cast<int>(std::floor(vj));
      // (bi - 1 + a) - v: the integer is exact in double, as in the scalar loop.
      const BSplineLanes wi = BSpline3Avx2(_mm256_sub_pd(_mm256_add_pd(_mm256_set1_pd(double(bi - 1)), offsets),
                                                         _mm256_set1_pd(vi)));
      const __m256d wj = BSpline3Avx2(_mm256_sub_pd(_mm256_add_pd(_mm256_set1_pd(double(bj - 1)), offsets),
                                                    _mm256_set1_pd(vj)))
                             .b;
      const size_t at = size_t(bi) * size_t(stride) + size_t(bj);  // bin (bi - 1, bj - 1) + padding
      double* const row[4] = {pp + at, pp + at + size_t(stride), pp + at + 2 * size_t(stride),
                              pp + at + 3 * size_t(stride)};
      AddProduct(row[0], Lane<0>(wi.b), wj);
      AddProduct(row[1], Lane<1>(wi.b), wj);
      AddProduct(row[2], Lane<2>(wi.b), wj);
      AddProduct(row[3], Lane<3>(wi.b), wj);
      if (n == 0) continue;
      const __m256d dwi = _mm256_xor_pd(wi.d1, _mm256_set1_pd(-0.0));  // d phi(i - v) / dv
      double dvk[kMaxParams], d2vk[kMaxPairs];
      for (int k = 0; k < n; ++k) dvk[k] = r.dv[k][x] * scale;
      for (int k = 0; k < pairs; ++k) d2vk[k] = r.d2v[k][x] * scale;
      // (5.15)-(5.16) per pixel, the 4 moving bins in the lanes: d phi = phi' dv,
      // d2 phi = phi'' dv dv^T + phi' d2v.
      for (int k = 0; k < n; ++k) {
        const __m256d g = _mm256_mul_pd(dwi, _mm256_set1_pd(dvk[k]));
        const size_t o = plane * size_t(1 + k);  // dp_k
        AddProduct(row[0] + o, Lane<0>(g), wj);
        AddProduct(row[1] + o, Lane<1>(g), wj);
        AddProduct(row[2] + o, Lane<2>(g), wj);
        AddProduct(row[3] + o, Lane<3>(g), wj);
      }
      for (int k = 0, kl = 0; k < n; ++k) {
        for (int l = k; l < n; ++l, ++kl) {
          const __m256d h = _mm256_add_pd(
              _mm256_mul_pd(_mm256_mul_pd(wi.d2, _mm256_set1_pd(dvk[k])), _mm256_set1_pd(dvk[l])),
              _mm256_mul_pd(dwi, _mm256_set1_pd(d2vk[kl])));
          const size_t o = plane * size_t(1 + n + kl);  // d2p_kl
          AddProduct(row[0] + o, Lane<0>(h), wj);
          AddProduct(row[1] + o, Lane<1>(h), wj);
          AddProduct(row[2] + o, Lane<2>(h), wj);
          AddProduct(row[3] + o, Lane<3>(h), wj);
        }
      }
    }
  }
  for (int i = 0; i < nb; ++i) {
    for (int j = 0; j < nb; ++j) {
      const size_t at = size_t(i) * size_t(stride) + size_t(j);
      const int idx = i * nb + j;
      out->p[size_t(idx)] = pp[at];
      for (int k = 0; k < n; ++k) out->dp[size_t(idx)][size_t(k)] = dpp[plane * size_t(k) + at];
      for (int k = 0; k < pairs; ++k) out->d2p[size_t(idx)][size_t(k)] = d2pp[plane * size_t(k) + at];
    }
  }
}
#endif

// MI, its gradient and Hessian from the joint histogram for n parameters (0, 1 or 2).
StatusOr<MiDerivatives> Accumulate(const cv::Mat& moving, const cv::Mat* d_moving, const cv::Mat* d2_moving, int n,
                                   const cv::Mat& reference, int bins, const cv::Mat& mask, bool simd) {
  const int nb = bins + 2;  // padding bins at -1 and N_c
  const int pairs = n * (n + 1) / 2;
  JointHistogram hist;
  hist.p.assign(size_t(nb * nb), 0.0);
  hist.dp.assign(size_t(nb * nb), {0.0, 0.0});
  hist.d2p.assign(size_t(nb * nb), {0.0, 0.0, 0.0});
#ifdef VMAP_MI_AVX2
  if (simd && __builtin_cpu_supports("avx2")) {
    HistogramAvx2(moving, d_moving, d2_moving, n, reference, bins, mask, &hist);
  } else {
    Histogram(moving, d_moving, d2_moving, n, reference, bins, mask, &hist);
  }
#else
  (void)simd;
  Histogram(moving, d_moving, d2_moving, n, reference, bins, mask, &hist);
#endif
  std::vector<double>& p = hist.p;
  auto& dp = hist.dp;
  auto& d2p = hist.d2p;
  const int64_t count = hist.count;
  if (count == 0) return InvalidArgument("mutual information: no pixel in the mask");
  const double inv = 1.0 / static_cast<double>(count);
  std::vector<double> pi(nb, 0.0), pj(nb, 0.0);
  std::vector<std::array<double, kMaxParams>> dpi(nb, {0.0, 0.0});
  for (int i = 0; i < nb; ++i) {
    for (int j = 0; j < nb; ++j) {
      const int idx = i * nb + j;
      p[idx] *= inv;
      for (int k = 0; k < n; ++k) dp[idx][k] *= inv;
      for (int k = 0; k < pairs; ++k) d2p[idx][k] *= inv;
      pi[i] += p[idx];
      pj[j] += p[idx];
      for (int k = 0; k < n; ++k) dpi[i][k] += dp[idx][k];
    }
  }
  MiDerivatives out;
  out.gradient = Eigen::VectorXd::Zero(n);
  out.hessian = Eigen::MatrixXd::Zero(n, n);
  constexpr double kTiny = 1e-12;
  for (int i = 0; i < nb; ++i) {
    for (int j = 0; j < nb; ++j) {
      const int idx = i * nb + j;
      if (p[idx] <= kTiny) continue;
      const double log_cond = std::log(p[idx] / pi[i]);
      out.value += p[idx] * std::log(p[idx] / (pi[i] * pj[j]));  // (5.4)
      for (int k = 0; k < n; ++k) out.gradient(k) += dp[idx][k] * log_cond;  // (5.10)
      for (int k = 0, kl = 0; k < n; ++k) {
        for (int l = k; l < n; ++l, ++kl) {
          out.hessian(k, l) += dp[idx][k] * dp[idx][l] / p[idx] + d2p[idx][kl] * log_cond;
        }
      }
    }
    if (pi[i] <= kTiny) continue;
    for (int k = 0; k < n; ++k) {
      for (int l = k; l < n; ++l) out.hessian(k, l) -= dpi[i][k] * dpi[i][l] / pi[i];
    }
  }
  for (int k = 0; k < n; ++k) {
    for (int l = 0; l < k; ++l) out.hessian(k, l) = out.hessian(l, k);
  }
  return out;
}

struct ImageDerivatives {
  cv::Mat ix, iy, ixx, ixy, iyy;
};

ImageDerivatives CentralDifferences(const cv::Mat& f) {
  ImageDerivatives d;
  const cv::Mat kx = (cv::Mat_<float>(1, 3) << -0.5f, 0.f, 0.5f);
  const cv::Mat kxx = (cv::Mat_<float>(1, 3) << 1.f, -2.f, 1.f);
  const cv::Mat kxy = (cv::Mat_<float>(3, 3) << 0.25f, 0.f, -0.25f, 0.f, 0.f, 0.f, -0.25f, 0.f, 0.25f);
  cv::filter2D(f, d.ix, CV_32F, kx, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  cv::filter2D(f, d.iy, CV_32F, kx.t(), cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  cv::filter2D(f, d.ixx, CV_32F, kxx, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  cv::filter2D(f, d.iyy, CV_32F, kxx.t(), cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  cv::filter2D(f, d.ixy, CV_32F, kxy, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  return d;
}

// The user's mask without the 1-pixel border where central differences are not defined.
cv::Mat InteriorMask(const cv::Size& size, const cv::Mat& mask) {
  cv::Mat m(size, CV_8U, cv::Scalar(0));
  if (size.width > 2 && size.height > 2) m(cv::Rect(1, 1, size.width - 2, size.height - 2)).setTo(255);
  if (!mask.empty()) m &= mask;
  return m;
}

}  // namespace

Status MiOptions::Validate() const {
  if (bins < 2 || bins > 256) return InvalidArgument("mutual information: bins must be in [2, 256]");
  return Status::Ok();
}

StatusOr<double> MutualInformation(const cv::Mat& moving, const cv::Mat& reference, const MiOptions& options,
                                   const cv::Mat& mask) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, mask));
  VMAP_ASSIGN_OR_RETURN(MiDerivatives d, Accumulate(ToFloatGray(moving), nullptr, nullptr, 0,
                                                    ToFloatGray(reference), options.bins, mask, options.simd));
  return d.value;
}

StatusOr<MiDerivatives> MiWithImageDerivatives(const cv::Mat& moving, const std::vector<cv::Mat>& d_moving,
                                               const std::vector<cv::Mat>& d2_moving, const cv::Mat& reference,
                                               const MiOptions& options, const cv::Mat& mask) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, mask));
  const int n = static_cast<int>(d_moving.size());
  if (n < 1 || n > kMaxParams) return InvalidArgument("mutual information: 1 or 2 parameters supported");
  if (static_cast<int>(d2_moving.size()) != n * (n + 1) / 2) {
    return InvalidArgument("mutual information: expected n (n + 1) / 2 second-derivative images");
  }
  for (const auto* v : {&d_moving, &d2_moving}) {
    for (const auto& m : *v) {
      if (m.size() != moving.size() || m.type() != CV_32F) {
        return InvalidArgument("mutual information: derivative images must be CV_32F of the image size");
      }
    }
  }
  return Accumulate(ToFloatGray(moving), d_moving.data(), d2_moving.data(), n, ToFloatGray(reference), options.bins,
                    mask, options.simd);
}

StatusOr<MiDerivatives> MiTranslationDerivatives(const cv::Mat& moving, const cv::Mat& reference,
                                                 const MiOptions& options, const cv::Mat& mask) {
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, mask));
  const cv::Mat f = ToFloatGray(moving);
  const ImageDerivatives d = CentralDifferences(f);
  return MiWithImageDerivatives(f, {d.ix, d.iy}, {d.ixx, d.ixy, d.iyy}, reference, options,
                                InteriorMask(f.size(), mask));
}

StatusOr<MiDerivatives> MiRotationDerivatives(const cv::Mat& moving, const cv::Mat& reference, const Camera& camera,
                                              const MiOptions& options, const cv::Mat& mask) {
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, mask));
  if (!(camera.fx > 0 && camera.fy > 0)) return InvalidArgument("mutual information: the camera has no focal length");
  const cv::Mat f = ToFloatGray(moving);
  const ImageDerivatives d = CentralDifferences(f);
  cv::Mat dw(f.size(), CV_32F), d2w(f.size(), CV_32F);
  for (int v = 0; v < f.rows; ++v) {
    const double y = (v - camera.cy) / camera.fy;
    const float *ixr = d.ix.ptr<float>(v), *iyr = d.iy.ptr<float>(v);
    const float *ixxr = d.ixx.ptr<float>(v), *ixyr = d.ixy.ptr<float>(v), *iyyr = d.iyy.ptr<float>(v);
    float *dwr = dw.ptr<float>(v), *d2wr = d2w.ptr<float>(v);
    for (int u = 0; u < f.cols; ++u) {
      const double x = (u - camera.cx) / camera.fx;
      // (5.19) and (5.20), in pixels per radian.
      const double lu = -camera.fx * (1 + x * x), lv = -camera.fy * x * y;
      const double hu = camera.fx * 2 * x * (1 + x * x), hv = camera.fy * y * (1 + 2 * x * x);
      const double ix = ixr[u], iy = iyr[u];
      dwr[u] = static_cast<float>(ix * lu + iy * lv);
      d2wr[u] = static_cast<float>(lu * lu * ixxr[u] + 2 * lu * lv * ixyr[u] + lv * lv * iyyr[u] + ix * hu + iy * hv);
    }
  }
  return MiWithImageDerivatives(f, {dw}, {d2w}, reference, options, InteriorMask(f.size(), mask));
}

Status MiRegistrationOptions::Validate() const {
  VMAP_RETURN_IF_ERROR(MiOptions{bins}.Validate());
  if (levels < 1 || levels > 8) return InvalidArgument("MI registration: levels must be in [1, 8]");
  if (max_iterations_per_level < 1) return InvalidArgument("MI registration: max_iterations_per_level must be >= 1");
  if (!(tolerance_px > 0)) return InvalidArgument("MI registration: tolerance_px must be positive");
  if (!(max_shift_fraction > 0 && max_shift_fraction < 0.45)) {
    return InvalidArgument("MI registration: max_shift_fraction must be in (0, 0.45)");
  }
  return Status::Ok();
}

StatusOr<MiRegistration> RegisterMi(const cv::Mat& moving, const cv::Mat& reference,
                                    const MiRegistrationOptions& options, const Eigen::Vector2d& initial_shift) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, cv::Mat()));
  const MiOptions mi_options{options.bins};
  std::vector<cv::Mat> pm{ToFloatGray(moving)}, pr{ToFloatGray(reference)};
  for (int l = 1; l < options.levels; ++l) {
    if (pm.back().cols < 32 || pm.back().rows < 32) break;
    cv::Mat a, b;
    cv::pyrDown(pm.back(), a);
    cv::pyrDown(pr.back(), b);
    pm.push_back(a);
    pr.push_back(b);
  }
  const int top = static_cast<int>(pm.size()) - 1;
  Eigen::Vector2d t = initial_shift / std::pow(2.0, top);
  MiRegistration out;
  for (int level = top; level >= 0; --level) {
    const cv::Mat& mv = pm[level];
    const cv::Mat& rf = pr[level];
    const int mx = static_cast<int>(std::ceil(options.max_shift_fraction * mv.cols));
    const int my = static_cast<int>(std::ceil(options.max_shift_fraction * mv.rows));
    // The compared domain: the level without its border band. Only it (and a 1-pixel margin for
    // the central differences) is warped and differentiated, and the histograms run over it
    // alone, without a mask: the same pixels and the same values as a whole-level warp under a
    // mask of the domain (the derivatives on the domain read the margin only; the warp of a
    // window is the warp of the whole level shifted by the window's corner, up to the rounding of
    // that sum in the warp's fixed-point coordinates).
    const cv::Rect domain(mx, my, mv.cols - 2 * mx, mv.rows - 2 * my);
    const cv::Rect window(mx - 1, my - 1, domain.width + 2, domain.height + 2);
    const cv::Rect inner(1, 1, domain.width, domain.height);  // the domain in the window
    const cv::Mat rf_domain = rf(domain);
    auto warp = [&](const Eigen::Vector2d& s) {
      const cv::Matx23d m(1, 0, s.x() + window.x, 0, 1, s.y() + window.y);
      cv::Mat w;  // w(x) = mv(x + window corner + s)
      cv::warpAffine(mv, w, m, window.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
      return w;
    };
    // MiTranslationDerivatives and MutualInformation on the domain.
    auto derivatives = [&](const cv::Mat& w) {
      const ImageDerivatives d = CentralDifferences(w);
      const cv::Mat dm[2] = {d.ix(inner), d.iy(inner)}, d2m[3] = {d.ixx(inner), d.ixy(inner), d.iyy(inner)};
      return Accumulate(w(inner), dm, d2m, 2, rf_domain, mi_options.bins, cv::Mat(), mi_options.simd);
    };
    auto mutual_information = [&](const cv::Mat& w) -> StatusOr<double> {
      VMAP_ASSIGN_OR_RETURN(MiDerivatives d, Accumulate(w(inner), nullptr, nullptr, 0, rf_domain, mi_options.bins,
                                                        cv::Mat(), mi_options.simd));
      return d.value;
    };
    auto clamp = [&](Eigen::Vector2d s) {
      s.x() = std::clamp(s.x(), -0.95 * mx, 0.95 * mx);
      s.y() = std::clamp(s.y(), -0.95 * my, 0.95 * my);
      return s;
    };
    t = clamp(t);
    double current_mi = 0.0;
    cv::Mat warped_t;  // warp(t) when the last candidate was accepted
    for (int it = 0; it < options.max_iterations_per_level; ++it) {
      if (warped_t.empty()) warped_t = warp(t);
      VMAP_ASSIGN_OR_RETURN(MiDerivatives d, derivatives(warped_t));
      current_mi = d.value;
      const Eigen::Matrix2d h = d.hessian;
      const Eigen::Vector2d g = d.gradient;
      Eigen::Vector2d step;
      if (h(0, 0) < 0 && h.determinant() > 0) {
        step = -h.inverse() * g;  // Newton on a concave model
      } else {
        const double gn = g.norm();
        if (!(gn > 0)) break;
        step = g / gn;  // one pixel uphill
      }
      if (step.norm() > 0.25 * std::min(mx, my)) step *= 0.25 * std::min(mx, my) / step.norm();
      bool accepted = false;
      for (int tries = 0; tries < 6; ++tries) {
        const Eigen::Vector2d cand = clamp(t + step);
        cv::Mat warped = warp(cand);
        VMAP_ASSIGN_OR_RETURN(double mi, mutual_information(warped));
        if (mi >= current_mi) {
          t = cand;
          warped_t = warped;
          current_mi = mi;
          accepted = true;
          break;
        }
        step *= 0.5;
      }
      ++out.iterations;
      if (!accepted || step.norm() < options.tolerance_px) break;
    }
    out.mi = current_mi;
    if (level > 0) t *= 2.0;
  }
  out.shift = t;
  return out;
}

Status MiZoomOptions::Validate() const {
  if (bins < 2 || bins > 256) return InvalidArgument("MI zoom: bins must be in [2, 256]");
  if (!std::isfinite(centre_log_zoom) || std::abs(centre_log_zoom) > 1.0) return InvalidArgument("MI zoom: centre_log_zoom must be in [-1, 1]");
  if (!(half_range >= 0 && half_range <= 0.7)) return InvalidArgument("MI zoom: half_range must be in [0, 0.7]");
  if (!(coarse_step > 0 && coarse_step <= 0.2)) return InvalidArgument("MI zoom: coarse_step must be in (0, 0.2]");
  if (half_range / coarse_step > 200) return InvalidArgument("MI zoom: more than 401 grid points");
  if (coarse_levels < 0 || coarse_levels > 4) return InvalidArgument("MI zoom: coarse_levels must be in 0..4");
  if (refinements < 0 || refinements > 8) return InvalidArgument("MI zoom: refinements must be in 0..8");
  return Status::Ok();
}

StatusOr<MiZoom> RegisterMiZoom(const cv::Mat& moving, const cv::Mat& reference, const Eigen::Vector2d& centre,
                                const Eigen::Vector2d& shift, const MiZoomOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, cv::Mat()));
  if (!centre.allFinite() || !shift.allFinite()) return InvalidArgument("MI zoom: centre or shift is not finite");
  const int steps = static_cast<int>(std::lround(options.half_range / options.coarse_step));
  const double lo = options.centre_log_zoom - steps * options.coarse_step;
  const double hi = options.centre_log_zoom + steps * options.coarse_step;
  // Refinements stay within one coarse step of the grid: the domain is fixed for that range.
  const double z_min = std::exp(lo - options.coarse_step);
  const MiOptions mi_options{options.bins};
  struct Level {
    cv::Mat mv, rf, rf_domain;
    cv::Rect domain;
    Eigen::Vector2d c, t;
  };
  auto make_level = [&](const cv::Mat& mv, const cv::Mat& rf, double scale) -> StatusOr<Level> {
    Level l{mv, rf, {}, {}, (centre.array() + 0.5) * scale - 0.5, shift * scale};
    const double src_c[2] = {l.c.x() + l.t.x(), l.c.y() + l.t.y()};
    const int size[2] = {mv.cols, mv.rows};
    int lo_px[2], hi_px[2];
    for (int a = 0; a < 2; ++a) {
      const double cc = a == 0 ? l.c.x() : l.c.y();
      if (!(cc >= 1 && cc <= size[a] - 2 && src_c[a] >= 1 && src_c[a] <= size[a] - 2)) {
        return InvalidArgument("MI zoom: the centre, or the centre plus the shift, is outside the image");
      }
      // x - c within [-(src_c - 1) z_min, (size - 2 - src_c) z_min]: sources 1 px inside.
      lo_px[a] = std::max(1, static_cast<int>(std::ceil(cc - (src_c[a] - 1) * z_min)));
      hi_px[a] = std::min(size[a] - 2, static_cast<int>(std::floor(cc + (size[a] - 2 - src_c[a]) * z_min)));
      if (hi_px[a] - lo_px[a] < 8) return FailedPrecondition("MI zoom: the compared domain is empty (centre or shift outside the image)");
    }
    l.domain = cv::Rect(lo_px[0], lo_px[1], hi_px[0] - lo_px[0] + 1, hi_px[1] - lo_px[1] + 1);
    l.rf_domain = l.rf(l.domain);
    return l;
  };
  auto mi_at = [&](const Level& l, double u) -> StatusOr<double> {
    const double iz = std::exp(-u);
    // dst(x') = mv(M x'), x = x' + domain corner, source c + (x - c) / z + t.
    const double ox = l.c.x() + l.t.x() + (l.domain.x - l.c.x()) * iz;
    const double oy = l.c.y() + l.t.y() + (l.domain.y - l.c.y()) * iz;
    const cv::Matx23d m(iz, 0, ox, 0, iz, oy);
    cv::Mat w;
    cv::warpAffine(l.mv, w, m, l.domain.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
    VMAP_ASSIGN_OR_RETURN(MiDerivatives d, Accumulate(w, nullptr, nullptr, 0, l.rf_domain, mi_options.bins, cv::Mat(),
                                                      mi_options.simd));
    return d.value;
  };
  const cv::Mat mv0 = ToFloatGray(moving), rf0 = ToFloatGray(reference);
  VMAP_ASSIGN_OR_RETURN(Level full, make_level(mv0, rf0, 1.0));
  Level coarse_storage;
  const Level* coarse = &full;
  if (options.coarse_levels > 0) {
    cv::Mat a = mv0, b = rf0;
    int done = 0;
    for (; done < options.coarse_levels && a.cols >= 64 && a.rows >= 64; ++done) {
      cv::Mat a2, b2;
      cv::pyrDown(a, a2);
      cv::pyrDown(b, b2);
      a = a2;
      b = b2;
    }
    if (done > 0) {
      VMAP_ASSIGN_OR_RETURN(coarse_storage, make_level(a, b, std::ldexp(1.0, -done)));
      coarse = &coarse_storage;
    }
  }
  MiZoom out;
  double best_u = options.centre_log_zoom, best = -1;
  int best_i = 0;
  for (int i = -steps; i <= steps; ++i) {
    const double u = options.centre_log_zoom + i * options.coarse_step;
    VMAP_ASSIGN_OR_RETURN(double v, mi_at(*coarse, u));
    if (v > best) {
      best = v;
      best_u = u;
      best_i = i;
    }
  }
  out.at_bound = steps > 0 && std::abs(best_i) == steps;
  double u0 = best_u, h = options.coarse_step;
  VMAP_ASSIGN_OR_RETURN(double f0, mi_at(full, u0));
  for (int r = 0; r < options.refinements; ++r) {
    VMAP_ASSIGN_OR_RETURN(double fm, mi_at(full, u0 - h));
    VMAP_ASSIGN_OR_RETURN(double fp, mi_at(full, u0 + h));
    const double second = fm - 2 * f0 + fp;
    out.curvature = -second / (h * h);
    double u = u0;
    if (second < 0) {
      u = u0 + std::clamp(0.5 * h * (fm - fp) / second, -h, h);
    } else {
      u = fp > fm ? u0 + h : u0 - h;  // not a peak: towards the higher side
    }
    u = std::clamp(u, lo - options.coarse_step, hi + options.coarse_step);
    if (u != u0) {
      VMAP_ASSIGN_OR_RETURN(f0, mi_at(full, u));
      u0 = u;
    }
    h *= 0.5;
  }
  out.zoom = std::exp(u0);
  out.mi = f0;
  return out;
}

Status RobustMiOptions::Validate() const {
  if (bins < 2 || bins > 256) return InvalidArgument("robust MI: bins must be in [2, 256]");
  if (tiles_x < 1 || tiles_y < 1 || tiles_x > 64 || tiles_y > 64) return InvalidArgument("robust MI: tiles must be in [1, 64]");
  if (!(outlier_ratio >= 0 && outlier_ratio < 1)) return InvalidArgument("robust MI: outlier_ratio must be in [0, 1)");
  if (!(max_rejected_fraction >= 0 && max_rejected_fraction < 1)) {
    return InvalidArgument("robust MI: max_rejected_fraction must be in [0, 1)");
  }
  if (!(min_tile_entropy >= 0)) return InvalidArgument("robust MI: min_tile_entropy must be >= 0");
  return Status::Ok();
}

StatusOr<RobustMi> OcclusionRobustMi(const cv::Mat& moving, const cv::Mat& reference, const Eigen::Vector2d& shift,
                                     const RobustMiOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  VMAP_RETURN_IF_ERROR(CheckPair(moving, reference, cv::Mat()));
  if (!std::isfinite(shift.x()) || !std::isfinite(shift.y())) return InvalidArgument("robust MI: shift is not finite");
  const cv::Mat mv = ToFloatGray(moving), rf = ToFloatGray(reference);
  // The compared domain: where the shifted moving image is defined.
  const int bx = int(std::ceil(std::abs(shift.x()))), by = int(std::ceil(std::abs(shift.y())));
  const cv::Rect domain(bx, by, mv.cols - 2 * bx, mv.rows - 2 * by);
  if (domain.width < 2 * options.tiles_x || domain.height < 2 * options.tiles_y) {
    return InvalidArgument("robust MI: the shift leaves too small a domain");
  }
  cv::Mat w;  // w(x) = mv(x + shift)
  cv::warpAffine(mv, w, cv::Matx23d(1, 0, shift.x(), 0, 1, shift.y()), mv.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  struct Tile {
    cv::Rect r;
    double ratio = 0;
    bool informative = false;
  };
  std::vector<Tile> tiles;
  for (int ty = 0; ty < options.tiles_y; ++ty) {
    for (int tx = 0; tx < options.tiles_x; ++tx) {
      const int x0 = domain.x + domain.width * tx / options.tiles_x, x1 = domain.x + domain.width * (tx + 1) / options.tiles_x;
      const int y0 = domain.y + domain.height * ty / options.tiles_y, y1 = domain.y + domain.height * (ty + 1) / options.tiles_y;
      Tile t;
      t.r = cv::Rect(x0, y0, x1 - x0, y1 - y0);
      const cv::Mat a = w(t.r).clone(), k = rf(t.r).clone();
      VMAP_ASSIGN_OR_RETURN(MiDerivatives self, Accumulate(a, nullptr, nullptr, 0, a, options.bins, cv::Mat(), true));
      if (self.value > options.min_tile_entropy) {
        VMAP_ASSIGN_OR_RETURN(MiDerivatives both, Accumulate(a, nullptr, nullptr, 0, k, options.bins, cv::Mat(), true));
        t.ratio = both.value / self.value;
        t.informative = true;
      }
      tiles.push_back(t);
    }
  }
  RobustMi out;
  std::vector<int> order;
  for (int i = 0; i < int(tiles.size()); ++i) {
    if (tiles[size_t(i)].informative) order.push_back(i);
  }
  out.tiles = int(order.size());
  std::vector<bool> keep(tiles.size(), true);
  if (!order.empty()) {
    std::sort(order.begin(), order.end(), [&](int a, int b) { return tiles[size_t(a)].ratio < tiles[size_t(b)].ratio; });
    const double median = tiles[size_t(order[order.size() / 2])].ratio;
    const int max_rejected = int(std::floor(options.max_rejected_fraction * double(order.size())));
    for (int i = 0; i < max_rejected && tiles[size_t(order[size_t(i)])].ratio < options.outlier_ratio * median; ++i) {
      keep[size_t(order[size_t(i)])] = false;
      ++out.rejected;
    }
  }
  cv::Mat all(rf.size(), CV_8U, cv::Scalar(0));
  out.mask = cv::Mat(rf.size(), CV_8U, cv::Scalar(0));
  // A tile flat in the moving image says nothing of the place (a plain wall, or a person's dark
  // coat filling it): it enters neither ratio.
  for (size_t i = 0; i < tiles.size(); ++i) {
    all(tiles[i].r).setTo(255);
    if (keep[i] && tiles[i].informative) out.mask(tiles[i].r).setTo(255);
  }
  auto ratio = [&](const cv::Mat& mask) -> StatusOr<double> {
    VMAP_ASSIGN_OR_RETURN(MiDerivatives self, Accumulate(w, nullptr, nullptr, 0, w, options.bins, mask, true));
    if (!(self.value > 0)) return 0.0;
    VMAP_ASSIGN_OR_RETURN(MiDerivatives both, Accumulate(w, nullptr, nullptr, 0, rf, options.bins, mask, true));
    return both.value / self.value;
  };
  VMAP_ASSIGN_OR_RETURN(out.full_ratio, ratio(all));
  if (out.tiles == 0) return out;  // nothing informative: ratio 0
  VMAP_ASSIGN_OR_RETURN(out.ratio, ratio(out.mask));
  return out;
}

StatusOr<int> BrightLevel(const cv::Mat& gray, double clip) {
  if (gray.empty() || gray.type() != CV_8UC1) return InvalidArgument("BrightLevel needs a non-empty 8-bit gray image");
  if (!(clip >= 0 && clip < 0.5)) return InvalidArgument("BrightLevel: clip must be in [0, 0.5)");
  std::array<int64_t, 256> hist{};
  for (int y = 0; y < gray.rows; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    for (int x = 0; x < gray.cols; ++x) ++hist[row[x]];
  }
  const int64_t cut = int64_t(std::floor(clip * double(gray.total())));
  int hi = 255;
  for (int64_t acc = 0; hi > 0; --hi) {
    acc += hist[size_t(hi)];
    if (acc > cut) break;
  }
  return hi;
}

StatusOr<cv::Mat> ScaleGain(const cv::Mat& gray, double gain) {
  if (gray.empty() || gray.type() != CV_8UC1) return InvalidArgument("ScaleGain needs a non-empty 8-bit gray image");
  if (!(gain > 0 && std::isfinite(gain))) return InvalidArgument("ScaleGain: the gain must be positive");
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<uint8_t>(i) = uint8_t(std::clamp(int(std::lround(i * gain)), 0, 255));
  cv::Mat out;
  cv::LUT(gray, lut, out);
  return out;
}

StatusOr<cv::Mat> NormalizeMiGain(const cv::Mat& gray) {
  VMAP_ASSIGN_OR_RETURN(const int hi, BrightLevel(gray));
  if (hi < 16) return gray.clone();
  return ScaleGain(gray, 255.0 / hi);
}

}  // namespace vmap
