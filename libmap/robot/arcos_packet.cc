#include "libmap/robot/arcos_packet.h"

#include <algorithm>
#include <cstdlib>
#include <string>

namespace vmap::arcos {

uint16_t Checksum(std::span<const uint8_t> id_and_data) {
  // ARCOS.md section 2: pairs summed high byte first, carries dropped; an odd last byte XORed
  // into the low byte.
  uint32_t c = 0;
  size_t i = 0;
  for (; i + 1 < id_and_data.size(); i += 2) {
    c += (static_cast<uint32_t>(id_and_data[i]) << 8) | id_and_data[i + 1];
    c &= 0xFFFF;
  }
  if (i < id_and_data.size()) c ^= id_and_data[i];
  return static_cast<uint16_t>(c);
}

StatusOr<std::vector<uint8_t>> Frame(const Packet& packet) {
  const size_t total = packet.data.size() + 6;  // FA FB COUNT ID ... CK CK
  if (total > kMaxSendBytes) {
    return InvalidArgument("ARCOS packet of " + std::to_string(total) +
                           " bytes exceeds the limit of " + std::to_string(kMaxSendBytes));
  }
  std::vector<uint8_t> out;
  out.reserve(total);
  out.push_back(kHeader0);
  out.push_back(kHeader1);
  out.push_back(static_cast<uint8_t>(packet.data.size() + 3));  // ID + data + checksum
  out.push_back(packet.id);
  out.insert(out.end(), packet.data.begin(), packet.data.end());
  const uint16_t ck = Checksum(std::span<const uint8_t>(out).subspan(3));
  out.push_back(static_cast<uint8_t>(ck >> 8));  // checksum is big-endian (section 1)
  out.push_back(static_cast<uint8_t>(ck & 0xFF));
  return out;
}

std::vector<uint8_t> EncodeNoArg(Command command) {
  // Cannot exceed the size limit.
  return *Frame(Packet{static_cast<uint8_t>(command), {}});
}

StatusOr<std::vector<uint8_t>> EncodeInt(Command command, int value) {
  if (value > 32767 || value < -32767) {
    return InvalidArgument("ARCOS int argument " + std::to_string(value) +
                           " is outside -32767..32767");
  }
  const uint8_t type = value < 0 ? kArgNegInt : kArgInt;
  const int magnitude = std::abs(value);
  return Frame(Packet{static_cast<uint8_t>(command),
                      {type, static_cast<uint8_t>(magnitude & 0xFF),
                       static_cast<uint8_t>((magnitude >> 8) & 0xFF)}});
}

StatusOr<std::vector<uint8_t>> EncodeString(Command command, std::string_view text) {
  if (text.size() > 255) return InvalidArgument("ARCOS string argument longer than 255 bytes");
  Packet p{static_cast<uint8_t>(command), {}};
  p.data.reserve(text.size() + 3);
  p.data.push_back(kArgString);
  p.data.push_back(static_cast<uint8_t>(text.size()));
  for (char ch : text) p.data.push_back(static_cast<uint8_t>(ch));
  p.data.push_back(0);  // ARIA comStr: NUL not counted by the length byte (section 3)
  return Frame(p);
}

std::vector<uint8_t> EncodeVel2(int left_units, int right_units) {
  const int l = std::clamp(left_units, -127, 127);
  const int r = std::clamp(right_units, -127, 127);
  const auto packed = static_cast<int16_t>(static_cast<uint16_t>(((l & 0xFF) << 8) | (r & 0xFF)));
  // |packed| <= 32767 because the high byte is at least -127 (0x81): never fails.
  return *EncodeInt(Command::kVel2, packed);
}

StatusOr<int> DecodeIntArgument(std::span<const uint8_t> data) {
  if (data.size() < 3) return InvalidArgument("ARCOS int argument needs 3 bytes");
  const int magnitude = data[1] | (data[2] << 8);
  if (data[0] == kArgInt) return static_cast<int>(static_cast<int16_t>(magnitude));
  if (data[0] == kArgNegInt) return -magnitude;
  return InvalidArgument("ARCOS argument type byte is not an int (0x3B/0x1B)");
}

void PacketParser::Feed(std::span<const uint8_t> bytes) {
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
}

std::optional<Packet> PacketParser::Next() {
  for (;;) {
    // Hunt for the header (section 1, receiver behaviour).
    while (!buffer_.empty() &&
           (buffer_[0] != kHeader0 || (buffer_.size() >= 2 && buffer_[1] != kHeader1))) {
      buffer_.pop_front();
      ++skipped_bytes_;
    }
    if (buffer_.size() < 3) return std::nullopt;
    const int count = buffer_[2];
    if (count < kMinCount) {  // impossible COUNT: this FA FB was not a header
      buffer_.pop_front();
      ++skipped_bytes_;
      continue;
    }
    const size_t total = static_cast<size_t>(count) + 3;
    if (buffer_.size() < total) return std::nullopt;  // read by COUNT: wait for the rest
    std::vector<uint8_t> body(buffer_.begin() + 3, buffer_.begin() + static_cast<long>(total));
    const uint16_t want = static_cast<uint16_t>((body[body.size() - 2] << 8) | body.back());
    body.resize(body.size() - 2);
    if (Checksum(body) != want) {
      ++bad_checksums_;
      buffer_.pop_front();  // drop one byte only: a real header may follow inside
      ++skipped_bytes_;
      continue;
    }
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<long>(total));
    Packet p;
    p.id = body[0];
    p.data.assign(body.begin() + 1, body.end());
    return p;
  }
}

}  // namespace vmap::arcos
