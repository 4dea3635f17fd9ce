#include "libmap/core/image_io.h"

#include <opencv2/imgcodecs.hpp>

#include <gtest/gtest.h>

namespace vmap {
namespace {

cv::Mat Pattern(int w, int h, int type) {
  cv::Mat m(h, w, type);
  cv::randu(m, 0, 255);
  return m;
}

TEST(ImageIo, PngRoundTripIsLossless) {
  const cv::Mat img = Pattern(64, 48, CV_8UC3);
  auto png = EncodePng(img);
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(*DetectImageEncoding(*png), ImageEncoding::kPng);
  auto dec = DecodeImage(*png);
  ASSERT_TRUE(dec.ok()) << dec.status().ToString();
  EXPECT_EQ(cv::norm(dec->pixels, img, cv::NORM_INF), 0.0);
}

TEST(ImageIo, JpegDetectedAndDecoded) {
  std::vector<unsigned char> buf;
  ASSERT_TRUE(cv::imencode(".jpg", Pattern(40, 30, CV_8UC1), buf));
  const std::string bytes(buf.begin(), buf.end());
  auto dec = DecodeImage(bytes);
  ASSERT_TRUE(dec.ok()) << dec.status().ToString();
  EXPECT_EQ(dec->encoding, ImageEncoding::kJpeg);
  EXPECT_EQ(dec->pixels.cols, 40);
  EXPECT_EQ(dec->pixels.channels(), 1);
}

TEST(ImageIo, TruncatedAndFlippedFilesAreCorruption) {
  auto png = EncodePng(Pattern(32, 32, CV_8UC1));
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(DecodeImage(png->substr(0, png->size() / 2)).status().code(), StatusCode::kCorruption);
  std::string flipped = *png;
  flipped[flipped.size() / 2] ^= 0x40;
  EXPECT_EQ(DecodeImage(flipped).status().code(), StatusCode::kCorruption);

  std::vector<unsigned char> buf;
  ASSERT_TRUE(cv::imencode(".jpg", Pattern(40, 30, CV_8UC3), buf));
  const std::string jpg(buf.begin(), buf.end());
  EXPECT_EQ(DecodeImage(jpg.substr(0, jpg.size() - 100)).status().code(), StatusCode::kCorruption);
}

TEST(ImageIo, NotAnImage) {
  EXPECT_EQ(DetectImageEncoding("hello world").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DetectImageEncoding("").status().code(), StatusCode::kInvalidArgument);
}

TEST(ImageIo, Crc32KnownValue) {
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926u);
}

}  // namespace
}  // namespace vmap
