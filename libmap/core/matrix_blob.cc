#include "libmap/core/matrix_blob.h"

#include <bit>
#include <cstring>

namespace vmap {

static_assert(std::endian::native == std::endian::little,
              "matrix blobs are little-endian; a big-endian port must byte-swap here");

const char* ElementTypeCode(ElementType t) {
  switch (t) {
    case ElementType::kU8: return "u8";
    case ElementType::kU16: return "u16";
    case ElementType::kI32: return "i32";
    case ElementType::kF32: return "f32";
    case ElementType::kF64: return "f64";
  }
  return "?";
}

StatusOr<ElementType> ParseElementType(std::string_view code) {
  if (code == "u8") return ElementType::kU8;
  if (code == "u16") return ElementType::kU16;
  if (code == "i32") return ElementType::kI32;
  if (code == "f32") return ElementType::kF32;
  if (code == "f64") return ElementType::kF64;
  return Corruption("unknown matrix element type '" + std::string(code) + "'");
}

size_t ElementSize(ElementType t) {
  switch (t) {
    case ElementType::kU8: return 1;
    case ElementType::kU16: return 2;
    case ElementType::kI32:
    case ElementType::kF32: return 4;
    case ElementType::kF64: return 8;
  }
  return 0;
}

Status MatrixBlob::Validate() const {
  if (rows < 0 || cols < 0) return Corruption("matrix blob with a negative shape");
  const size_t expect = size_t(rows) * size_t(cols) * ElementSize(type);
  if (bytes.size() != expect) {
    return Corruption("matrix blob of " + std::to_string(rows) + "x" + std::to_string(cols) + " " +
                      ElementTypeCode(type) + " should hold " + std::to_string(expect) + " bytes, holds " +
                      std::to_string(bytes.size()));
  }
  return Status::Ok();
}

namespace {
StatusOr<ElementType> TypeOfDepth(int depth) {
  switch (depth) {
    case CV_8U: return ElementType::kU8;
    case CV_16U: return ElementType::kU16;
    case CV_32S: return ElementType::kI32;
    case CV_32F: return ElementType::kF32;
    case CV_64F: return ElementType::kF64;
    default: return InvalidArgument("matrix depth " + std::to_string(depth) + " has no blob type");
  }
}
int DepthOfType(ElementType t) {
  switch (t) {
    case ElementType::kU8: return CV_8U;
    case ElementType::kU16: return CV_16U;
    case ElementType::kI32: return CV_32S;
    case ElementType::kF32: return CV_32F;
    case ElementType::kF64: return CV_64F;
  }
  return CV_8U;
}
}  // namespace

StatusOr<MatrixBlob> MatrixBlobFromMat(const cv::Mat& m) {
  if (m.dims > 2) return InvalidArgument("matrix blobs are two-dimensional");
  MatrixBlob b;
  VMAP_ASSIGN_OR_RETURN(b.type, TypeOfDepth(m.depth()));
  b.rows = m.rows;
  b.cols = m.cols * m.channels();
  const size_t row_bytes = size_t(b.cols) * ElementSize(b.type);
  b.bytes.resize(size_t(b.rows) * row_bytes);
  for (int r = 0; r < m.rows; ++r) std::memcpy(b.bytes.data() + size_t(r) * row_bytes, m.ptr(r), row_bytes);
  return b;
}

StatusOr<cv::Mat> MatFromMatrixBlob(const MatrixBlob& b) {
  VMAP_RETURN_IF_ERROR(b.Validate());
  cv::Mat m(b.rows, b.cols, CV_MAKETYPE(DepthOfType(b.type), 1));
  if (!b.bytes.empty()) std::memcpy(m.data, b.bytes.data(), b.bytes.size());
  return m;
}

}  // namespace vmap
