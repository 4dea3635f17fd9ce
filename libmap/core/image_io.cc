#include "libmap/core/image_io.h"

#include <array>
#include <cstring>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace vmap {
namespace {

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

const std::array<uint32_t, 256>& CrcTable() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  return table;
}

uint32_t ReadBe32(const unsigned char* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

Status CheckPng(std::string_view bytes) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  size_t pos = 8;
  bool seen_ihdr = false, seen_idat = false;
  while (true) {
    if (pos + 12 > n) return Corruption("PNG truncated at byte " + std::to_string(pos) + " (no IEND chunk)");
    const uint32_t len = ReadBe32(p + pos);
    if (len > 0x7fffffffu || pos + 12 + size_t(len) > n) {
      return Corruption("PNG chunk at byte " + std::to_string(pos) + " runs past the end of the file");
    }
    const char* type = reinterpret_cast<const char*>(p + pos + 4);
    const uint32_t crc = ReadBe32(p + pos + 8 + len);
    if (Crc32(p + pos + 4, size_t(len) + 4) != crc) {
      return Corruption("PNG chunk '" + std::string(type, 4) + "' at byte " + std::to_string(pos) +
                        " has a bad CRC");
    }
    if (std::memcmp(type, "IHDR", 4) == 0) seen_ihdr = true;
    if (std::memcmp(type, "IDAT", 4) == 0) seen_idat = true;
    pos += 12 + size_t(len);
    if (std::memcmp(type, "IEND", 4) == 0) break;
  }
  if (!seen_ihdr || !seen_idat) return Corruption("PNG without IHDR or IDAT chunk");
  return Status::Ok();
}

Status CheckJpeg(std::string_view bytes) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t end = bytes.size();
  // Some cameras pad files; the end-of-image marker must be the last non-padding bytes.
  while (end > 2 && (p[end - 1] == 0x00 || p[end - 1] == 0xff) && !(p[end - 2] == 0xff && p[end - 1] == 0xd9)) {
    --end;
  }
  if (end < 4 || p[end - 2] != 0xff || p[end - 1] != 0xd9) {
    return Corruption("JPEG truncated (no end-of-image marker)");
  }
  return Status::Ok();
}

}  // namespace

uint32_t Crc32(const void* data, size_t size, uint32_t crc) {
  const auto& t = CrcTable();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = t[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
  return ~crc;
}

const char* ImageEncodingName(ImageEncoding e) {
  return e == ImageEncoding::kPng ? "png" : "jpeg";
}

StatusOr<ImageEncoding> ParseImageEncoding(std::string_view name) {
  if (name == "png") return ImageEncoding::kPng;
  if (name == "jpeg") return ImageEncoding::kJpeg;
  return InvalidArgument("unknown image encoding '" + std::string(name) + "'");
}

StatusOr<ImageEncoding> DetectImageEncoding(std::string_view bytes) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngSignature, 8) == 0) return ImageEncoding::kPng;
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xff &&
      static_cast<unsigned char>(bytes[1]) == 0xd8 && static_cast<unsigned char>(bytes[2]) == 0xff) {
    return ImageEncoding::kJpeg;
  }
  if (bytes.empty()) return InvalidArgument("empty file, not an image");
  return InvalidArgument("not a PNG or JPEG image");
}

Status CheckImageStructure(std::string_view bytes, ImageEncoding encoding) {
  return encoding == ImageEncoding::kPng ? CheckPng(bytes) : CheckJpeg(bytes);
}

StatusOr<DecodedImage> DecodeImage(std::string_view bytes) {
  VMAP_ASSIGN_OR_RETURN(const ImageEncoding enc, DetectImageEncoding(bytes));
  VMAP_RETURN_IF_ERROR(CheckImageStructure(bytes, enc));
  cv::Mat pixels;
  try {
    const cv::Mat buf(1, int(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    pixels = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return Corruption(std::string("cannot decode image: ") + e.what());
  }
  if (pixels.empty()) return Corruption(std::string("cannot decode ") + ImageEncodingName(enc) + " image");
  return DecodedImage{pixels, enc};
}

StatusOr<std::string> EncodePng(const cv::Mat& image) {
  if (image.empty()) return InvalidArgument("cannot encode an empty image");
  const int depth = image.depth();
  if ((depth != CV_8U && depth != CV_16U) || (image.channels() != 1 && image.channels() != 3 &&
                                               image.channels() != 4)) {
    return InvalidArgument("PNG needs an 8- or 16-bit image with 1, 3 or 4 channels");
  }
  std::vector<unsigned char> out;
  try {
    if (!cv::imencode(".png", image, out, {cv::IMWRITE_PNG_COMPRESSION, 3})) {
      return Internal("PNG encoding failed");
    }
  } catch (const cv::Exception& e) {
    return Internal(std::string("PNG encoding failed: ") + e.what());
  }
  return std::string(out.begin(), out.end());
}

}  // namespace vmap
