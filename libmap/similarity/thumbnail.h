// Global appearance: the thumbnail descriptor that shortlists key images before the features
// verify them (initial localization in navigation, junction candidates in the graph).
#pragma once

#include <opencv2/core.hpp>

namespace vmap {

// The shortlist descriptor of an image (8-bit gray): a 32 x 24 area-reduced, blurred,
// zero-mean, unit-norm CV_32F thumbnail; the dot product of two is their normalized
// cross-correlation, insensitive to gain and offset changes of the light.
cv::Mat ShortlistDescriptor(const cv::Mat& gray);

}  // namespace vmap
