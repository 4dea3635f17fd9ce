#include "libmap/similarity/thumbnail.h"

#include <opencv2/imgproc.hpp>

namespace vmap {

cv::Mat ShortlistDescriptor(const cv::Mat& gray) {
  cv::Mat small, f;
  cv::resize(gray, small, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  small.convertTo(f, CV_32F);
  cv::GaussianBlur(f, f, cv::Size(3, 3), 0.8);
  f -= cv::mean(f)[0];
  const double n = cv::norm(f);
  if (n > 1e-6) f /= n;
  return f;
}

}  // namespace vmap
