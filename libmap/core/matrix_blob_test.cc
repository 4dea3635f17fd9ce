#include "libmap/core/matrix_blob.h"

#include <gtest/gtest.h>

namespace vmap {
namespace {

TEST(MatrixBlob, RoundTripsEveryType) {
  for (int depth : {CV_8U, CV_16U, CV_32S, CV_32F, CV_64F}) {
    cv::Mat m(7, 5, CV_MAKETYPE(depth, 1));
    cv::randu(m, 0, 200);
    auto b = MatrixBlobFromMat(m);
    ASSERT_TRUE(b.ok());
    EXPECT_EQ(b->rows, 7);
    EXPECT_EQ(b->cols, 5);
    EXPECT_TRUE(b->Validate().ok());
    auto back = MatFromMatrixBlob(*b);
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(cv::norm(*back, m, cv::NORM_INF), 0.0) << depth;
  }
}

TEST(MatrixBlob, LayoutIsRowMajorLittleEndian) {
  const cv::Mat m = (cv::Mat_<float>(2, 2) << 1.0f, 2.0f, 3.0f, 4.0f);
  auto b = MatrixBlobFromMat(m);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->type, ElementType::kF32);
  ASSERT_EQ(b->bytes.size(), 16u);
  // 2.0f = 0x40000000, little-endian: bytes 4..7 = 00 00 00 40.
  EXPECT_EQ(static_cast<unsigned char>(b->bytes[7]), 0x40);
  EXPECT_EQ(static_cast<unsigned char>(b->bytes[4]), 0x00);
}

TEST(MatrixBlob, MultiChannelAndRoiFlatten) {
  cv::Mat big(10, 10, CV_32FC2, cv::Scalar(1, 2));
  const cv::Mat roi = big(cv::Rect(2, 3, 4, 5));
  auto b = MatrixBlobFromMat(roi);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->rows, 5);
  EXPECT_EQ(b->cols, 8);
  EXPECT_TRUE(b->Validate().ok());
}

TEST(MatrixBlob, WrongSizeIsCorruption) {
  MatrixBlob b{3, 4, ElementType::kF64, std::string(95, '\0')};
  EXPECT_EQ(b.Validate().code(), StatusCode::kCorruption);
  EXPECT_EQ(MatFromMatrixBlob(b).status().code(), StatusCode::kCorruption);
  EXPECT_EQ(ParseElementType("f16").status().code(), StatusCode::kCorruption);
  EXPECT_EQ(*ParseElementType("i32"), ElementType::kI32);
}

}  // namespace
}  // namespace vmap
