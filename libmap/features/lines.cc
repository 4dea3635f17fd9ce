#include "libmap/features/lines.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/edge_drawing.hpp>

namespace vmap {
namespace {

double WrapAngle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

cv::Mat ToGray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

// Mean image gradient along the segment, by central differences at a few samples.
Eigen::Vector2d MeanGradient(const cv::Mat& gray, const LineSegment2& s) {
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  constexpr int kSamples = 9;
  for (int k = 0; k < kSamples; ++k) {
    const Eigen::Vector2d p = s.start + (s.end - s.start) * (k + 0.5) / kSamples;
    const int x = std::clamp(static_cast<int>(std::lround(p.x())), 1, gray.cols - 2);
    const int y = std::clamp(static_cast<int>(std::lround(p.y())), 1, gray.rows - 2);
    g.x() += static_cast<double>(gray.at<uint8_t>(y, x + 1)) - gray.at<uint8_t>(y, x - 1);
    g.y() += static_cast<double>(gray.at<uint8_t>(y + 1, x)) - gray.at<uint8_t>(y - 1, x);
  }
  return g;
}

// LBD descriptors [ZK13] of lines detected at full resolution: what OpenCV's
// line_descriptor::BinaryDescriptor::compute returns for keylines of octave 0 with its default
// parameters (9 bands of 7 rows, a 5x5 Gaussian blur with sigma 1, then 3x3 Sobel gradients), with
// the same float operations in the same order, so that the 32-byte descriptors are bit-identical
// (lines_test.cc compares the two). compute() spends its time sampling the line support region,
// one pixel after the other with an out-of-line roundf; here eight rows of the region are sampled
// at once (AVX2, when the CPU has it), which is exact because each row is its own chain of float
// operations.
constexpr int kLbdBands = 9;
constexpr int kLbdBandWidth = 7;
constexpr int kLbdRows = kLbdBands * kLbdBandWidth;  // height of the line support region
constexpr int kLbdRowsPadded = 64;                   // a multiple of the vector width

// The support region of one line: row r starts at (x[r], y[r]) and steps `length` times by
// (dl0, dl1). The gradients are packed as int32 dx | dy << 16 per pixel.
struct LbdRegion {
  const int32_t* gradients;
  int width, max_x, max_y;
  std::array<float, kLbdRowsPadded> x, y;
  int length;
  float dl0, dl1;
};

// Per row: the sums of the positive and negative gradient projections on the line direction
// (dL) and on its clockwise normal (dO), unweighted.
struct LbdRowSums {
  std::array<float, kLbdRowsPadded> pos_l, neg_l, pos_o, neg_o;
};

// roundf (halfway cases away from zero) for |x| < 2^31: x - trunc(x) is exact.
inline int RoundHalfAway(float x) {
  const int t = static_cast<int>(x);
  const float frac = x - static_cast<float>(t);
  return t + (frac >= 0.5f ? 1 : 0) - (frac <= -0.5f ? 1 : 0);
}

void LbdRowSumsScalar(const LbdRegion& g, LbdRowSums* out) {
  const float do0 = -g.dl1, do1 = g.dl0;
  for (int row = 0; row < kLbdRows; ++row) {
    float x = g.x[size_t(row)], y = g.y[size_t(row)];
    float pl = 0, nl = 0, po = 0, no = 0;
    for (int col = 0; col < g.length; ++col) {
      const int xi = std::clamp(RoundHalfAway(x), 0, g.max_x);
      const int yi = std::clamp(RoundHalfAway(y), 0, g.max_y);
      const int32_t packed = g.gradients[yi * g.width + xi];
      const float gdx = static_cast<int16_t>(packed & 0xffff),
                  gdy = static_cast<int16_t>(packed >> 16);
      const float g_l = gdx * g.dl0 + gdy * g.dl1;
      const float g_o = gdx * do0 + gdy * do1;
      // As `if (g > 0) p += g; else n -= g;`: adding or subtracting +0 changes nothing.
      pl += g_l > 0 ? g_l : 0.0f;
      nl -= g_l > 0 ? 0.0f : g_l;
      po += g_o > 0 ? g_o : 0.0f;
      no -= g_o > 0 ? 0.0f : g_o;
      x += g.dl0;
      y += g.dl1;
    }
    out->pos_l[size_t(row)] = pl;
    out->neg_l[size_t(row)] = nl;
    out->pos_o[size_t(row)] = po;
    out->neg_o[size_t(row)] = no;
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
#define VMAP_LBD_AVX2 1
// The scalar loop with one row per lane: the same IEEE single operations, no FMA (the target is
// avx2 only, so nothing is contracted).
__attribute__((target("avx2"))) inline __m256i RoundHalfAwayAvx2(__m256 v) {
  const __m256i t = _mm256_cvttps_epi32(v);
  const __m256 frac = _mm256_sub_ps(v, _mm256_cvtepi32_ps(t));
  const __m256i up = _mm256_castps_si256(_mm256_cmp_ps(frac, _mm256_set1_ps(0.5f), _CMP_GE_OQ));
  const __m256i down = _mm256_castps_si256(_mm256_cmp_ps(frac, _mm256_set1_ps(-0.5f), _CMP_LE_OQ));
  return _mm256_add_epi32(_mm256_sub_epi32(t, up), down);  // the masks are -1
}

__attribute__((target("avx2"))) void LbdRowSumsAvx2(const LbdRegion& g, LbdRowSums* out) {
  const __m256 dl0 = _mm256_set1_ps(g.dl0), dl1 = _mm256_set1_ps(g.dl1);
  const __m256 do0 = _mm256_set1_ps(-g.dl1), do1 = dl0;
  const __m256 zero = _mm256_setzero_ps();
  const __m256i izero = _mm256_setzero_si256(), max_x = _mm256_set1_epi32(g.max_x),
                max_y = _mm256_set1_epi32(g.max_y), width = _mm256_set1_epi32(g.width);
  for (int row = 0; row < kLbdRowsPadded; row += 8) {
    __m256 x = _mm256_loadu_ps(&g.x[size_t(row)]), y = _mm256_loadu_ps(&g.y[size_t(row)]);
    __m256 pl = zero, nl = zero, po = zero, no = zero;
    for (int col = 0; col < g.length; ++col) {
      const __m256i xi = _mm256_min_epi32(_mm256_max_epi32(RoundHalfAwayAvx2(x), izero), max_x);
      const __m256i yi = _mm256_min_epi32(_mm256_max_epi32(RoundHalfAwayAvx2(y), izero), max_y);
      const __m256i index = _mm256_add_epi32(_mm256_mullo_epi32(yi, width), xi);
      const __m256i packed = _mm256_i32gather_epi32(g.gradients, index, 4);
      const __m256 gdx = _mm256_cvtepi32_ps(_mm256_srai_epi32(_mm256_slli_epi32(packed, 16), 16));
      const __m256 gdy = _mm256_cvtepi32_ps(_mm256_srai_epi32(packed, 16));
      const __m256 g_l = _mm256_add_ps(_mm256_mul_ps(gdx, dl0), _mm256_mul_ps(gdy, dl1));
      const __m256 g_o = _mm256_add_ps(_mm256_mul_ps(gdx, do0), _mm256_mul_ps(gdy, do1));
      const __m256 l_pos = _mm256_cmp_ps(g_l, zero, _CMP_GT_OQ),
                   o_pos = _mm256_cmp_ps(g_o, zero, _CMP_GT_OQ);
      pl = _mm256_add_ps(pl, _mm256_and_ps(l_pos, g_l));
      nl = _mm256_sub_ps(nl, _mm256_andnot_ps(l_pos, g_l));
      po = _mm256_add_ps(po, _mm256_and_ps(o_pos, g_o));
      no = _mm256_sub_ps(no, _mm256_andnot_ps(o_pos, g_o));
      x = _mm256_add_ps(x, dl0);
      y = _mm256_add_ps(y, dl1);
    }
    _mm256_storeu_ps(&out->pos_l[size_t(row)], pl);
    _mm256_storeu_ps(&out->neg_l[size_t(row)], nl);
    _mm256_storeu_ps(&out->pos_o[size_t(row)], po);
    _mm256_storeu_ps(&out->neg_o[size_t(row)], no);
  }
}
#endif

class LbdExtractor {
 public:
  explicit LbdExtractor(bool simd) {
#ifdef VMAP_LBD_AVX2
    avx2_ = simd && __builtin_cpu_supports("avx2");
#else
    (void)simd;
#endif
    // Local weights across three bands (sigma (2 w + 1) / 2 in integer arithmetic, as OpenCV) and
    // global weights across the support region.
    const double u_local = (kLbdBandWidth * 3 - 1) / 2;
    const double sigma_local = (kLbdBandWidth * 2 + 1) / 2;
    for (int i = 0; i < 3 * kLbdBandWidth; ++i) {
      const double d = i - u_local;
      local_[size_t(i)] =
          static_cast<float>(std::exp(d * d * (-1 / (2 * sigma_local * sigma_local))));
    }
    const double u_global = (kLbdRows - 1) / 2;
    for (int i = 0; i < kLbdRows; ++i) {
      const double d = i - u_global;
      global_[size_t(i)] = static_cast<float>(std::exp(d * d * (-1 / (2 * u_global * u_global))));
    }
  }

  // One row of 32 bytes per segment, in order. `gray`: 8-bit, one channel.
  cv::Mat Compute(const cv::Mat& gray, const std::vector<LineSegment2>& segs) {
    cv::GaussianBlur(gray, blurred_, cv::Size(5, 5), 1);
    cv::Sobel(blurred_, dx_, CV_16S, 1, 0, 3);
    cv::Sobel(blurred_, dy_, CV_16S, 0, 1, 3);
    packed_.create(dx_.size(), CV_32S);
    for (int r = 0; r < dx_.rows; ++r) {
      const int16_t* gx = dx_.ptr<int16_t>(r);
      const int16_t* gy = dy_.ptr<int16_t>(r);
      int32_t* p = packed_.ptr<int32_t>(r);
      for (int c = 0; c < dx_.cols; ++c)
        p[c] = int32_t(uint32_t(uint16_t(gx[c])) | (uint32_t(uint16_t(gy[c])) << 16));
    }
    cv::Mat out(static_cast<int>(segs.size()), 32, CV_8U);
    std::array<float, kLbdBands * 8> desc;
    for (size_t i = 0; i < segs.size(); ++i) {
      Describe(segs[i], desc.data());
      Binarize(desc.data(), out.ptr<uint8_t>(static_cast<int>(i)));
    }
    return out;
  }

 private:
  // The 72 floats of one line: per band, the means of the positive and negative gradient
  // projections on the line direction and on its normal, then their standard deviations;
  // normalized, clipped at 0.4 and normalized again.
  void Describe(const LineSegment2& s, float* desc) const {
    const float sx = static_cast<float>(s.start.x()), sy = static_cast<float>(s.start.y());
    const float ex = static_cast<float>(s.end.x()), ey = static_cast<float>(s.end.y());
    const float direction = static_cast<float>(s.Angle());
    LbdRegion g;
    g.gradients = packed_.ptr<int32_t>();
    g.width = packed_.cols;
    g.max_x = packed_.cols - 1;
    g.max_y = packed_.rows - 1;
    g.length = static_cast<int>(static_cast<float>(s.Length()));  // columns of the region
    const int half_length = (g.length - 1) / 2;
    constexpr int kHalfRows = (kLbdRows - 1) / 2;
    const float mid_x = static_cast<float>(0.5 * (sx + ex));
    const float mid_y = static_cast<float>(0.5 * (sy + ey));
    g.dl0 = std::cos(direction);
    g.dl1 = std::sin(direction);
    float row_x = -g.dl0 * half_length + g.dl1 * kHalfRows + mid_x;
    float row_y = -g.dl1 * half_length - g.dl0 * kHalfRows + mid_y;
    for (int row = 0; row < kLbdRowsPadded; ++row) {
      g.x[size_t(row)] = row_x;
      g.y[size_t(row)] = row_y;
      if (row + 1 < kLbdRows) {  // the padding rows repeat the last one
        row_x -= g.dl1;
        row_y += g.dl0;
      }
    }
    LbdRowSums rows;
#ifdef VMAP_LBD_AVX2
    if (avx2_) {
      LbdRowSumsAvx2(g, &rows);
    } else {
      LbdRowSumsScalar(g, &rows);
    }
#else
    LbdRowSumsScalar(g, &rows);
#endif
    // Band sums: [0] positive along dL, [1] negative along dL, [2], [3] the same along dO; [4..7]
    // the same for the squares.
    std::array<std::array<float, 8>, kLbdBands> band{};
    for (int row = 0; row < kLbdRows; ++row) {
      const size_t i = size_t(row);
      const float gw = global_[i];
      const float sums[4] = {gw * rows.pos_l[i], gw * rows.neg_l[i], gw * rows.pos_o[i],
                             gw * rows.neg_o[i]};
      const float squares[4] = {sums[0] * sums[0], sums[1] * sums[1], sums[2] * sums[2],
                                sums[3] * sums[3]};
      // A row counts for its band and, with less weight, for the bands above and below.
      const int b = row / kLbdBandWidth, r = row % kLbdBandWidth;
      auto add = [&](int target, float w) {
        for (int k = 0; k < 4; ++k) band[size_t(target)][size_t(k)] += w * sums[k];
        for (int k = 0; k < 4; ++k) band[size_t(target)][size_t(4 + k)] += w * w * squares[k];
      };
      add(b, local_[size_t(r + kLbdBandWidth)]);
      if (b - 1 >= 0) add(b - 1, local_[size_t(r + 2 * kLbdBandWidth)]);
      if (b + 1 < kLbdBands) add(b + 1, local_[size_t(r)]);
    }
    // The first and last bands have rows of two bands only.
    const float inv_edge = static_cast<float>(1.0 / (kLbdBandWidth * 2.0));
    const float inv_inner = static_cast<float>(1.0 / (kLbdBandWidth * 3.0));
    for (int b = 0; b < kLbdBands; ++b) {
      const float inv = (b == 0 || b == kLbdBands - 1) ? inv_edge : inv_inner;
      float* d = desc + 8 * b;
      for (int k = 0; k < 4; ++k) {
        const float mean = band[size_t(b)][size_t(k)] * inv;
        d[k] = mean;
        d[4 + k] = std::sqrt(band[size_t(b)][size_t(4 + k)] * inv - mean * mean);
      }
    }
    float norm_mean = 0, norm_std = 0;
    for (int b = 0; b < kLbdBands; ++b) {
      for (int k = 0; k < 4; ++k) norm_mean += desc[8 * b + k] * desc[8 * b + k];
      for (int k = 4; k < 8; ++k) norm_std += desc[8 * b + k] * desc[8 * b + k];
    }
    norm_mean = 1 / std::sqrt(norm_mean);
    norm_std = 1 / std::sqrt(norm_std);
    for (int b = 0; b < kLbdBands; ++b) {
      for (int k = 0; k < 4; ++k) desc[8 * b + k] *= norm_mean;
      for (int k = 4; k < 8; ++k) desc[8 * b + k] *= norm_std;
    }
    // Clipping limits the weight of strong non-linear illumination changes [ZK13].
    for (int i = 0; i < kLbdBands * 8; ++i) {
      if (desc[i] > 0.4) desc[i] = 0.4f;
    }
    float norm = 0;
    for (int i = 0; i < kLbdBands * 8; ++i) norm += desc[i] * desc[i];
    norm = 1 / std::sqrt(norm);
    for (int i = 0; i < kLbdBands * 8; ++i) desc[i] *= norm;
  }

  // 32 bytes: bit i of byte k compares element i of two bands (the band pairs of OpenCV's table).
  static void Binarize(const float* desc, uint8_t* out) {
    static constexpr int kPairs[32][2] = {
        {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}, {0, 6}, {1, 2}, {1, 3}, {1, 4}, {1, 5}, {1, 6},
        {2, 3}, {2, 4}, {2, 5}, {2, 6}, {2, 7}, {2, 8}, {3, 4}, {3, 5}, {3, 6}, {3, 7}, {3, 8},
        {4, 5}, {4, 6}, {4, 7}, {4, 8}, {5, 6}, {5, 7}, {5, 8}, {6, 7}, {6, 8}, {7, 8}};
    for (int k = 0; k < 32; ++k) {
      const float* a = desc + 8 * kPairs[k][0];
      const float* b = desc + 8 * kPairs[k][1];
      uint8_t byte = 0;
      for (int i = 0; i < 8; ++i) byte |= static_cast<uint8_t>((a[i] > b[i] ? 1 : 0) << i);
      out[k] = byte;
    }
  }

  bool avx2_ = false;
  std::array<float, 3 * kLbdBandWidth> local_{};
  std::array<float, kLbdRows> global_{};
  cv::Mat blurred_, dx_, dy_, packed_;  // reused between calls
};

}  // namespace

Status LineDetectorOptions::Validate() const {
  if (min_length_px < 2) return InvalidArgument("line detector: min_length_px must be >= 2");
  if (max_lines < 1) return InvalidArgument("line detector: max_lines must be >= 1");
  if (gradient_threshold < 1) return InvalidArgument("line detector: gradient_threshold must be >= 1");
  return Status::Ok();
}

struct LineDetector::Impl {
  explicit Impl(bool simd) : lbd(simd) {}
  cv::Ptr<cv::ximgproc::EdgeDrawing> edge_drawing;
  LbdExtractor lbd;
};

LineDetector::LineDetector(const LineDetectorOptions& options)
    : options_(options), impl_(std::make_unique<Impl>(options.simd)) {
  impl_->edge_drawing = cv::ximgproc::createEdgeDrawing();
  cv::ximgproc::EdgeDrawing::Params params;
  params.GradientThresholdValue = options.gradient_threshold;
  params.MinLineLength = options.min_length_px;
  impl_->edge_drawing->setParams(params);
}

LineDetector::~LineDetector() = default;

StatusOr<DetectedLines> LineDetector::Detect(const cv::Mat& image) {
  VMAP_RETURN_IF_ERROR(options_.Validate());
  if (image.empty() || image.depth() != CV_8U) {
    return InvalidArgument("line detector: expected a non-empty 8-bit image");
  }
  const cv::Mat gray = ToGray(image);
  impl_->edge_drawing->detectEdges(gray);
  std::vector<cv::Vec4f> raw;
  impl_->edge_drawing->detectLines(raw);

  std::vector<LineSegment2> segs;
  segs.reserve(raw.size());
  for (const auto& r : raw) {
    LineSegment2 s{{r[0], r[1]}, {r[2], r[3]}};
    if (s.Length() < options_.min_length_px) continue;
    const Eigen::Vector2d d = s.end - s.start;
    if (MeanGradient(gray, s).dot(Eigen::Vector2d(d.y(), -d.x())) < 0) std::swap(s.start, s.end);
    segs.push_back(s);
  }
  std::sort(segs.begin(), segs.end(), [](const auto& x, const auto& y) { return x.Length() > y.Length(); });
  if (static_cast<int>(segs.size()) > options_.max_lines) segs.resize(options_.max_lines);

  DetectedLines out;
  out.image_width = gray.cols;
  out.image_height = gray.rows;
  out.descriptors = segs.empty() ? cv::Mat(0, 32, CV_8U) : impl_->lbd.Compute(gray, segs);
  out.segments = std::move(segs);
  return out;
}

std::vector<LineMatch> MatchLines(const DetectedLines& a, const DetectedLines& b, const LineMatchOptions& options) {
  std::vector<LineMatch> out;
  if (a.size() == 0 || b.size() == 0) return out;
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> ab;
  matcher.knnMatch(a.descriptors, b.descriptors, ab, 2);
  std::vector<cv::DMatch> ba;
  if (options.cross_check) matcher.match(b.descriptors, a.descriptors, ba);

  // Descriptor stage: distance, ratio, cross-check, length ratio.
  std::vector<LineMatch> cand;
  for (const auto& m : ab) {
    if (m.empty() || m[0].distance > options.max_distance) continue;
    if (m.size() > 1 && options.ratio < 1.0 && m[0].distance >= options.ratio * m[1].distance) continue;
    if (options.cross_check && ba[m[0].trainIdx].trainIdx != m[0].queryIdx) continue;
    const double la = a.segments[m[0].queryIdx].Length(), lb = b.segments[m[0].trainIdx].Length();
    if (std::min(la, lb) < options.min_length_ratio * std::max(la, lb)) continue;
    cand.push_back({m[0].queryIdx, m[0].trainIdx, static_cast<int>(m[0].distance)});
  }
  if (!options.geometric_check || cand.size() < 3) {
    std::sort(cand.begin(), cand.end(), [](const auto& x, const auto& y) { return x.a < y.a; });
    return cand;
  }

  // Dominant in-plane rotation: mode of a 5-degree histogram of the angle changes.
  const int n = static_cast<int>(cand.size());
  std::vector<double> dtheta(n);
  std::array<int, 72> hist{};
  for (int k = 0; k < n; ++k) {
    dtheta[k] = WrapAngle(b.segments[cand[k].b].Angle() - a.segments[cand[k].a].Angle());
    hist[std::clamp(static_cast<int>((dtheta[k] + M_PI) / (2 * M_PI) * 72), 0, 71)]++;
  }
  const int mode_bin = static_cast<int>(std::max_element(hist.begin(), hist.end()) - hist.begin());
  const double mode = -M_PI + (mode_bin + 0.5) * 2 * M_PI / 72;
  const double max_change = options.max_angle_change_deg * M_PI / 180;
  std::vector<LineMatch> kept;
  for (int k = 0; k < n; ++k) {
    if (std::abs(WrapAngle(dtheta[k] - mode)) <= max_change) kept.push_back(cand[k]);
  }
  cand.swap(kept);
  const int m = static_cast<int>(cand.size());
  if (m < 3) return cand;

  // Pairwise consistency [ZK13]: relative angle and projection ratio of the other line's midpoint.
  auto projection_ratio = [](const LineSegment2& base, const LineSegment2& other) {
    const Eigen::Vector2d d = base.end - base.start;
    return (other.Midpoint() - base.start).dot(d) / d.squaredNorm();
  };
  const double sa = options.pair_angle_sigma_deg * M_PI / 180, sr = options.pair_ratio_sigma;
  Eigen::MatrixXd consistency = Eigen::MatrixXd::Identity(m, m);
  for (int i = 0; i < m; ++i) {
    const LineSegment2& ai = a.segments[cand[i].a];
    const LineSegment2& bi = b.segments[cand[i].b];
    for (int j = i + 1; j < m; ++j) {
      const LineSegment2& aj = a.segments[cand[j].a];
      const LineSegment2& bj = b.segments[cand[j].b];
      const double dang = WrapAngle(WrapAngle(aj.Angle() - ai.Angle()) - WrapAngle(bj.Angle() - bi.Angle()));
      const double dr = 0.5 * (std::abs(projection_ratio(ai, aj) - projection_ratio(bi, bj)) +
                               std::abs(projection_ratio(aj, ai) - projection_ratio(bj, bi)));
      const double s = std::exp(-0.5 * (dang * dang) / (sa * sa) - 0.5 * (dr * dr) / (sr * sr));
      consistency(i, j) = consistency(j, i) = s;
    }
  }
  // Spectral matching: principal eigenvector by power iteration, then greedy acceptance of the
  // matches in decreasing order while they agree with those already accepted.
  Eigen::VectorXd x = Eigen::VectorXd::Ones(m) / std::sqrt(static_cast<double>(m));
  for (int it = 0; it < 30; ++it) {
    Eigen::VectorXd y = consistency * x;
    const double norm = y.norm();
    if (!(norm > 0)) break;
    x = y / norm;
  }
  std::vector<int> order(m);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int i, int j) { return x(i) > x(j); });
  std::vector<int> accepted;
  std::vector<bool> used_a(a.size(), false), used_b(b.size(), false);
  for (int i : order) {
    if (used_a[cand[i].a] || used_b[cand[i].b]) continue;
    double support = 0.0;
    for (int j : accepted) support += consistency(i, j);
    if (!accepted.empty() && support / accepted.size() < options.min_support) continue;
    accepted.push_back(i);
    used_a[cand[i].a] = used_b[cand[i].b] = true;
  }
  for (int i : accepted) out.push_back(cand[i]);
  std::sort(out.begin(), out.end(), [](const auto& p, const auto& q) { return p.a < q.a; });
  return out;
}

std::vector<LineTripletMatch> MatchThreeViews(const DetectedLines& v0, const DetectedLines& v1,
                                              const DetectedLines& v2, const LineMatchOptions& options,
                                              const std::vector<LineMatch>* m01) {
  std::vector<LineMatch> computed;
  if (m01 == nullptr) {
    computed = MatchLines(v0, v1, options);
    m01 = &computed;
  }
  std::vector<LineTripletMatch> out;
  if (m01->empty()) return out;
  DetectedLines sub;
  sub.image_width = v0.image_width;
  sub.image_height = v0.image_height;
  sub.descriptors = cv::Mat(0, v0.descriptors.cols, CV_8U);
  for (const auto& m : *m01) {
    sub.segments.push_back(v0.segments[m.a]);
    sub.descriptors.push_back(v0.descriptors.row(m.a));
  }
  for (const auto& m : MatchLines(sub, v2, options)) {
    out.push_back({(*m01)[m.a].a, (*m01)[m.a].b, m.b});
  }
  return out;
}

}  // namespace vmap
