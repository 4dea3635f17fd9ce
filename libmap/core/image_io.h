// Encoded images as the map stores them: detection of the encoding, a structural check that
// catches truncated or damaged files before the decoder sees them, decoding and PNG encoding.
// Frames keep the bytes exactly as imported; these helpers never recompress an imported file.
#pragma once

#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"

namespace vmap {

enum class ImageEncoding { kPng, kJpeg };

// "png" or "jpeg": the values of frames.encoding in the database.
const char* ImageEncodingName(ImageEncoding e);
StatusOr<ImageEncoding> ParseImageEncoding(std::string_view name);

// The encoding from the file's magic bytes; InvalidArgument when neither PNG nor JPEG.
StatusOr<ImageEncoding> DetectImageEncoding(std::string_view bytes);

// Walks the container: PNG chunk lengths and CRCs up to IEND; JPEG SOI ... EOI markers.
// Corruption with a description when the bytes are truncated or damaged.
Status CheckImageStructure(std::string_view bytes, ImageEncoding encoding);

struct DecodedImage {
  cv::Mat pixels;  // 8-bit, 1 or 3 channels (BGR) as stored, or 16-bit for 16-bit PNG
  ImageEncoding encoding;
};

// Detects, checks and decodes. Corruption when the file is damaged.
StatusOr<DecodedImage> DecodeImage(std::string_view bytes);

// Lossless PNG encoding of an 8-bit or 16-bit image with 1, 3 or 4 channels.
StatusOr<std::string> EncodePng(const cv::Mat& image);

// CRC-32 (ISO-HDLC, as PNG uses).
uint32_t Crc32(const void* data, size_t size, uint32_t crc = 0);

}  // namespace vmap
