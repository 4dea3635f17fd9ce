#include "libmap/navigation/view_geometry.h"

#include <algorithm>
#include <cmath>

#include "libmap/geometry/trifocal.h"

namespace vmap {

std::vector<JoinedLine> JoinLineMatches(const std::vector<LineMatch>& key_to_other, const std::vector<LineMatch>& key_to_a) {
  std::vector<JoinedLine> out;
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

std::vector<JoinedLine> VerifyThreeView(const std::vector<JoinedLine>& j, const DetectedLines& key,
                                        const DetectedLines& other, const DetectedLines& a) {
  if (j.size() < 13) return j;
  std::vector<LineTriplet> t;
  t.reserve(j.size());
  for (const auto& m : j) t.push_back({{a.segments[size_t(m.a)], key.segments[size_t(m.key)], other.segments[size_t(m.other)]}});
  auto r = EstimateTrifocalRansac(t);
  if (!r.ok()) return {};
  std::vector<JoinedLine> out;
  for (int k : r->inliers) out.push_back(j[size_t(k)]);
  return out;
}

double PatternExpansion(const std::vector<cv::Point2f>& first_px, const std::vector<cv::Point2f>& second_px,
                        const std::vector<uint8_t>& mask) {
  std::vector<size_t> in;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) in.push_back(i);
  }
  const size_t n = in.size();
  if (n < 4) return 0;
  std::vector<double> ratio;
  ratio.reserve(2 * n);
  for (size_t step : {n / 3, n / 2}) {
    for (size_t i = 0; i < n; ++i) {
      const size_t a = in[i], b = in[(i + step) % n];
      const double dk = cv::norm(first_px[a] - first_px[b]);
      if (dk < 20) continue;  // px: too short for a stable ratio
      ratio.push_back(cv::norm(second_px[a] - second_px[b]) / dk);
    }
  }
  if (ratio.size() < 8) return 0;
  std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
  return ratio[ratio.size() / 2];
}

void AddPairFraction(double dp, double dn, double da, std::vector<double>& f) {
  if (!(dn * dp > 0 && dn * da > 0)) return;
  if (std::abs(dn) < kPairMinDistance || std::abs(dp) < kPairMinDistance || std::abs(da) < kPairMinDistance) return;
  if (std::abs(dn / dp - 1) < kPairMinExpansion) return;
  const double ip = 1 / std::abs(dp), in = 1 / std::abs(dn), ia = 1 / std::abs(da);
  f.push_back((ip - ia) / (ip - in));
}

std::optional<double> AgreedFraction(std::vector<double>& f) {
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

std::optional<double> MiEdgeFractionBothKeys(double z_ap, double z_an) {
  const double span = 1 / z_ap - 1 / z_an;
  if (!(std::abs(span) > 1e-6)) return std::nullopt;
  return (1 / z_ap - 1) / span;
}

}  // namespace vmap
