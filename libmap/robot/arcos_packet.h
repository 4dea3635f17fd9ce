// ARCOS / P2OS packet framing (../shared/ARCOS.md sections 1-3 and 5): the FA FB header, the
// COUNT byte, the big-endian checksum, the argument encodings of client commands, and a stream
// parser that reads packets by COUNT and resynchronises after garbage or a bad checksum.
// These are pure functions and value types: no I/O, no clock. The parser is not thread safe (one
// reader owns it); everything else is safe to call from any thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "libmap/core/status.h"

namespace vmap::arcos {

// Header bytes of every packet in both directions (section 1).
inline constexpr uint8_t kHeader0 = 0xFA;
inline constexpr uint8_t kHeader1 = 0xFB;
// COUNT = ID + data + 2 checksum bytes, so the smallest packet has COUNT 3 (section 1).
inline constexpr int kMinCount = 3;
inline constexpr int kMaxCount = 255;
// Largest packet we send, header included: ARCOS ignores longer client packets (section 1).
inline constexpr size_t kMaxSendBytes = 200;

// Argument type bytes of client commands (section 3).
inline constexpr uint8_t kArgInt = 0x3B;     // positive int: 3B lo hi
inline constexpr uint8_t kArgNegInt = 0x1B;  // negative int: 1B lo hi with the magnitude
inline constexpr uint8_t kArgString = 0x2B;  // string: 2B len chars...

// Client command numbers (section 5). Only the ones vmap uses or tests.
enum class Command : uint8_t {
  kSync0 = 0,  // same number as PULSE
  kPulse = 0,
  kSync1 = 1,  // same number as OPEN
  kOpen = 1,
  kSync2 = 2,  // same number as CLOSE
  kClose = 2,
  kEnable = 4,   // int: 1 enable, 0 disable motors
  kSetA = 5,     // int: + translational accel, - decel, mm/s^2
  kSetV = 6,     // int: max translational velocity, mm/s
  kSetO = 7,     // reset odometry
  kSetRv = 10,   // int: max rotational velocity, deg/s
  kVel = 11,     // int: translational velocity, mm/s, + forward
  kHead = 12,    // int: absolute heading, degrees
  kDHead = 13,   // int: relative heading, degrees
  kConfig = 18,  // request a CONFIGpac (0x20)
  kRVel = 21,    // int: rotational velocity, deg/s, + counter-clockwise
  kSetRa = 23,   // int: + rotational accel, - decel, deg/s^2
  kSonar = 28,   // int: 1 enable / 0 disable sonar
  kStop = 29,    // stop, motors stay enabled
  kVel2 = 32,    // two signed bytes: high = left, low = right wheel, Vel2Divisor units
  kTty2 = 42,    // string to AUX1
  kHostBaud = 50,  // int 0..4 = 9600/19200/38400/57600/115200
  kEStop = 55,
  kSimExit = 239,  // simulator only
};

// Server packet types (ID byte of a packet from the robot, sections 1, 7, 8).
inline constexpr uint8_t kSipStopped = 0x32;  // standard SIP, motors stopped
inline constexpr uint8_t kSipMoving = 0x33;   // standard SIP, robot moving
inline constexpr uint8_t kConfigPac = 0x20;   // reply to CONFIG

// One packet without header, COUNT and checksum: the ID byte and the data bytes.
struct Packet {
  uint8_t id = 0;
  std::vector<uint8_t> data;
  friend bool operator==(const Packet&, const Packet&) = default;
};

// The ARCOS checksum of the ID and data bytes (section 2): 16-bit sum of big-endian byte pairs,
// an odd last byte XORed into the low byte. Sent high byte first.
uint16_t Checksum(std::span<const uint8_t> id_and_data);

// The whole wire packet FA FB COUNT ID data CK_HI CK_LO. Fails when it would exceed
// kMaxSendBytes.
StatusOr<std::vector<uint8_t>> Frame(const Packet& packet);

// Client commands, framed (section 3). EncodeInt fails when |value| > 32767: the magnitude of a
// negative value goes out with type 0x1B, as ARCOS expects. EncodeString appends a NUL that the
// length byte does not count (ARIA comStr) and fails when the packet would be too long.
std::vector<uint8_t> EncodeNoArg(Command command);
StatusOr<std::vector<uint8_t>> EncodeInt(Command command, int value);
StatusOr<std::vector<uint8_t>> EncodeString(Command command, std::string_view text);
// VEL2 in the ARIA form (section 5): left and right wheel speeds in Vel2Divisor units (20 mm/s
// on a P3-DX), each clamped to the signed-byte range -127..127, packed as (left << 8 | right)
// and sent as an int (negative packed values as magnitude + 0x1B).
std::vector<uint8_t> EncodeVel2(int left_units, int right_units);

// Decodes an int argument (type byte + 2 bytes) the way a robot does: for tests and the fake
// robot. Fails on a wrong type byte or a short buffer.
StatusOr<int> DecodeIntArgument(std::span<const uint8_t> data);

// A stream parser for the bytes of either direction. Feed it whatever the link delivers, then
// take packets with Next(). It hunts for FA FB, reads COUNT, waits for COUNT more bytes and
// checks the checksum; it never looks for a header inside a packet. After a bad checksum or an
// impossible COUNT it drops only the first header byte and hunts again from the next byte, so a
// real packet that started inside the rejected bytes is still found. (No byte is lost this way;
// a junk header with a large COUNT only delays the packets behind it until COUNT bytes arrived,
// at most 258 bytes, where ARIA would instead time the partial packet out after 100 ms.)
class PacketParser {
 public:
  void Feed(std::span<const uint8_t> bytes);
  // The next complete, checksum-valid packet, or nullopt when more bytes are needed.
  std::optional<Packet> Next();
  // Drops buffered bytes (e.g. after a baud rate change or a CLOSE).
  void Reset() { buffer_.clear(); }

  // Statistics since construction.
  int64_t bad_checksums() const { return bad_checksums_; }
  int64_t skipped_bytes() const { return skipped_bytes_; }  // bytes dropped while hunting
  size_t buffered_bytes() const { return buffer_.size(); }

 private:
  std::deque<uint8_t> buffer_;
  int64_t bad_checksums_ = 0;
  int64_t skipped_bytes_ = 0;
};

}  // namespace vmap::arcos
