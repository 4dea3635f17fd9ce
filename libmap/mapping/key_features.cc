#include "libmap/mapping/key_features.h"

#include <string>

namespace vmap {

StatusOr<DetectedLines> LinesFromFeatures(const FeatureSet& fs, int width, int height, KeyId key) {
  VMAP_ASSIGN_OR_RETURN(cv::Mat g, MatFromMatrixBlob(fs.geometry));
  DetectedLines lines;
  lines.image_width = width;
  lines.image_height = height;
  if (g.rows == 0) {
    lines.descriptors = cv::Mat(0, 32, CV_8U);
    return lines;
  }
  if (g.cols != 4 || g.type() != CV_32F || !fs.descriptors) {
    return Corruption("key image " + std::to_string(key.value) + ": 'lines' features are not f32 N x 4 with descriptors");
  }
  VMAP_ASSIGN_OR_RETURN(cv::Mat d, MatFromMatrixBlob(*fs.descriptors));
  if (d.rows != g.rows || d.cols != 32 || d.type() != CV_8U) {
    return Corruption("key image " + std::to_string(key.value) + ": 'lines' descriptors are not u8 N x 32");
  }
  for (int i = 0; i < g.rows; ++i) {
    lines.segments.push_back(LineSegment2{{g.at<float>(i, 0), g.at<float>(i, 1)}, {g.at<float>(i, 2), g.at<float>(i, 3)}});
  }
  lines.descriptors = d.clone();
  return lines;
}

StatusOr<std::vector<cv::Point2f>> PointsFromFeatures(const FeatureSet& fs, KeyId key) {
  VMAP_ASSIGN_OR_RETURN(cv::Mat g, MatFromMatrixBlob(fs.geometry));
  std::vector<cv::Point2f> pts;
  if (g.rows == 0) return pts;
  if (g.cols != 4 || g.type() != CV_32F) {
    return Corruption("key image " + std::to_string(key.value) + ": '" + fs.kind + "' features are not f32 N x 4");
  }
  for (int i = 0; i < g.rows; ++i) pts.emplace_back(g.at<float>(i, 0), g.at<float>(i, 1));
  return pts;
}

StatusOr<DescribedPoints> OrbFromFeatures(const FeatureSet& fs, KeyId key) {
  DescribedPoints orb;
  VMAP_ASSIGN_OR_RETURN(orb.points, PointsFromFeatures(fs, key));
  if (!fs.descriptors) {
    if (orb.points.empty()) {
      orb.descriptors = cv::Mat(0, 32, CV_8U);
      return orb;
    }
    return Corruption("key image " + std::to_string(key.value) + ": 'orb' points have no descriptors");
  }
  VMAP_ASSIGN_OR_RETURN(cv::Mat d, MatFromMatrixBlob(*fs.descriptors));
  if (d.rows != orb.size() || (d.rows > 0 && (d.cols != 32 || d.type() != CV_8U))) {
    return Corruption("key image " + std::to_string(key.value) + ": 'orb' descriptors do not match its points");
  }
  orb.descriptors = d.clone();
  return orb;
}

}  // namespace vmap
