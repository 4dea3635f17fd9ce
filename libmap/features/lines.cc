#include "libmap/features/lines.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/line_descriptor.hpp>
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

}  // namespace

Status LineDetectorOptions::Validate() const {
  if (min_length_px < 2) return InvalidArgument("line detector: min_length_px must be >= 2");
  if (max_lines < 1) return InvalidArgument("line detector: max_lines must be >= 1");
  if (gradient_threshold < 1) return InvalidArgument("line detector: gradient_threshold must be >= 1");
  return Status::Ok();
}

struct LineDetector::Impl {
  cv::Ptr<cv::ximgproc::EdgeDrawing> edge_drawing;
  cv::Ptr<cv::line_descriptor::BinaryDescriptor> lbd;
};

LineDetector::LineDetector(const LineDetectorOptions& options) : options_(options), impl_(std::make_unique<Impl>()) {
  impl_->edge_drawing = cv::ximgproc::createEdgeDrawing();
  cv::ximgproc::EdgeDrawing::Params params;
  params.GradientThresholdValue = options.gradient_threshold;
  params.MinLineLength = options.min_length_px;
  impl_->edge_drawing->setParams(params);
  impl_->lbd = cv::line_descriptor::BinaryDescriptor::createBinaryDescriptor();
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

  std::vector<cv::line_descriptor::KeyLine> keylines;
  keylines.reserve(segs.size());
  const float max_dim = static_cast<float>(std::max(gray.cols, gray.rows));
  for (size_t i = 0; i < segs.size(); ++i) {
    const auto& s = segs[i];
    cv::line_descriptor::KeyLine k;
    k.startPointX = k.sPointInOctaveX = static_cast<float>(s.start.x());
    k.startPointY = k.sPointInOctaveY = static_cast<float>(s.start.y());
    k.endPointX = k.ePointInOctaveX = static_cast<float>(s.end.x());
    k.endPointY = k.ePointInOctaveY = static_cast<float>(s.end.y());
    const Eigen::Vector2d m = s.Midpoint();
    k.pt = cv::Point2f(static_cast<float>(m.x()), static_cast<float>(m.y()));
    k.lineLength = static_cast<float>(s.Length());
    k.angle = static_cast<float>(s.Angle());
    k.octave = 0;
    k.class_id = static_cast<int>(i);
    k.response = k.lineLength / max_dim;
    k.size = k.lineLength;
    k.numOfPixels = static_cast<int>(k.lineLength);
    keylines.push_back(k);
  }
  DetectedLines out;
  out.image_width = gray.cols;
  out.image_height = gray.rows;
  if (keylines.empty()) {
    out.descriptors = cv::Mat(0, 32, CV_8U);
    return out;
  }
  cv::Mat desc;
  impl_->lbd->compute(gray, keylines, desc);
  // compute() may drop keylines; keep segments and descriptor rows aligned through class_id.
  out.descriptors = cv::Mat(0, desc.cols, CV_8U);
  for (size_t r = 0; r < keylines.size() && static_cast<int>(r) < desc.rows; ++r) {
    const int id = keylines[r].class_id;
    if (id < 0 || id >= static_cast<int>(segs.size())) continue;
    out.segments.push_back(segs[id]);
    out.descriptors.push_back(desc.row(static_cast<int>(r)));
  }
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
