// The stored features of a key image (schema/FORMAT.md, key_features) read back as the feature
// types of libmap/features: navigation (nav_route) and the graph's junction finder both read them.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/features/lines.h"
#include "libmap/features/points.h"
#include "libmap/store/map_store.h"

namespace vmap {

// A 'lines' set: f32 N x 4 segments with u8 N x 32 LBD descriptors. Corruption naming `key` when
// the shapes are not those.
StatusOr<DetectedLines> LinesFromFeatures(const FeatureSet& features, int width, int height, KeyId key);

// The x, y of a point set ('fast', 'orb', ...: f32 N x 4). Corruption naming `key` otherwise.
StatusOr<std::vector<cv::Point2f>> PointsFromFeatures(const FeatureSet& features, KeyId key);

// An 'orb' set with its u8 N x 32 descriptors. Corruption naming `key` otherwise.
StatusOr<DescribedPoints> OrbFromFeatures(const FeatureSet& features, KeyId key);

}  // namespace vmap
