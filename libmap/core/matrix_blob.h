// MatrixBlob: a dense row-major little-endian matrix as the map stores it in a BLOB column with
// `*_rows`, `*_cols` and `*_type` beside it (schema/FORMAT.md, "Matrix blobs"). Conversion to and
// from cv::Mat copies the data. Multi-channel Mats are stored with cols * channels columns.
#pragma once

#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"

namespace vmap {

enum class ElementType { kU8, kU16, kI32, kF32, kF64 };

// "u8", "u16", "i32", "f32", "f64": the values of the *_type columns.
const char* ElementTypeCode(ElementType t);
StatusOr<ElementType> ParseElementType(std::string_view code);
size_t ElementSize(ElementType t);

struct MatrixBlob {
  int rows = 0;
  int cols = 0;
  ElementType type = ElementType::kU8;
  std::string bytes;  // rows * cols * ElementSize(type) bytes, row-major, little-endian

  // Corruption when bytes.size() disagrees with the shape.
  Status Validate() const;
};

// Any continuous-or-not Mat of depth 8U, 16U, 32S, 32F or 64F.
StatusOr<MatrixBlob> MatrixBlobFromMat(const cv::Mat& m);
// A single-channel Mat of the blob's shape and type.
StatusOr<cv::Mat> MatFromMatrixBlob(const MatrixBlob& b);

}  // namespace vmap
