#include "libmap/robot/arcos_packet.h"
#include "libmap/robot/arcos_hex_test_util.h"

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace vmap::arcos {
namespace {

std::vector<uint8_t> Int(Command c, int v) {
  auto r = EncodeInt(c, v);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : std::vector<uint8_t>{};
}

// ARCOS.md section 2 worked examples.
TEST(ArcosChecksum, WorkedExamples) {
  EXPECT_EQ(Checksum(Hex("04 3B 01 00")), 0x053B);  // ENABLE 1, even length
  EXPECT_EQ(Checksum(Hex("01")), 0x0001);           // SYNC1, odd, no pairs
  EXPECT_EQ(Checksum(Hex("06 3B F4 01")), 0xFA3C);  // SETV 500, carry dropped
  EXPECT_EQ(Checksum(Hex("2A 2B 02 68 69 00")), 0x9593);
}

// Every client command of ARCOS.md section 10, byte for byte.
TEST(ArcosEncode, Section10ClientCommands) {
  EXPECT_EQ(EncodeNoArg(Command::kSync0), Hex("FA FB 03 00 00 00"));
  EXPECT_EQ(EncodeNoArg(Command::kPulse), Hex("FA FB 03 00 00 00"));
  EXPECT_EQ(EncodeNoArg(Command::kSync1), Hex("FA FB 03 01 00 01"));
  EXPECT_EQ(EncodeNoArg(Command::kOpen), Hex("FA FB 03 01 00 01"));
  EXPECT_EQ(EncodeNoArg(Command::kSync2), Hex("FA FB 03 02 00 02"));
  EXPECT_EQ(EncodeNoArg(Command::kClose), Hex("FA FB 03 02 00 02"));
  EXPECT_EQ(Int(Command::kOpen, 1), Hex("FA FB 06 01 3B 01 00 02 3B"));
  EXPECT_EQ(Int(Command::kClose, 1), Hex("FA FB 06 02 3B 01 00 03 3B"));
  EXPECT_EQ(Int(Command::kEnable, 1), Hex("FA FB 06 04 3B 01 00 05 3B"));
  EXPECT_EQ(Int(Command::kEnable, 0), Hex("FA FB 06 04 3B 00 00 04 3B"));
  EXPECT_EQ(Int(Command::kSonar, 1), Hex("FA FB 06 1C 3B 01 00 1D 3B"));
  EXPECT_EQ(EncodeNoArg(Command::kStop), Hex("FA FB 03 1D 00 1D"));
  EXPECT_EQ(EncodeNoArg(Command::kEStop), Hex("FA FB 03 37 00 37"));
  EXPECT_EQ(Int(Command::kVel, 300), Hex("FA FB 06 0B 3B 2C 01 37 3C"));
  EXPECT_EQ(Int(Command::kVel, -300), Hex("FA FB 06 0B 1B 2C 01 37 1C"));
  EXPECT_EQ(Int(Command::kVel, 0), Hex("FA FB 06 0B 3B 00 00 0B 3B"));
  EXPECT_EQ(Int(Command::kRVel, 10), Hex("FA FB 06 15 3B 0A 00 1F 3B"));
  EXPECT_EQ(Int(Command::kRVel, -10), Hex("FA FB 06 15 1B 0A 00 1F 1B"));
  EXPECT_EQ(Int(Command::kRVel, 0), Hex("FA FB 06 15 3B 00 00 15 3B"));
  EXPECT_EQ(Int(Command::kSetV, 500), Hex("FA FB 06 06 3B F4 01 FA 3C"));
  EXPECT_EQ(Int(Command::kSetRv, 100), Hex("FA FB 06 0A 3B 64 00 6E 3B"));
  EXPECT_EQ(Int(Command::kSetA, 300), Hex("FA FB 06 05 3B 2C 01 31 3C"));
  EXPECT_EQ(Int(Command::kSetA, -300), Hex("FA FB 06 05 1B 2C 01 31 1C"));
  EXPECT_EQ(Int(Command::kHead, 90), Hex("FA FB 06 0C 3B 5A 00 66 3B"));
  EXPECT_EQ(Int(Command::kDHead, -45), Hex("FA FB 06 0D 1B 2D 00 3A 1B"));
  EXPECT_EQ(Int(Command::kConfig, 1), Hex("FA FB 06 12 3B 01 00 13 3B"));
  EXPECT_EQ(Int(Command::kHostBaud, 2), Hex("FA FB 06 32 3B 02 00 34 3B"));
  // VEL2 in 20 mm/s units, ARIA form.
  EXPECT_EQ(EncodeVel2(10, 5), Hex("FA FB 06 20 3B 05 0A 25 45"));    // L +200, R +100
  EXPECT_EQ(EncodeVel2(-10, 10), Hex("FA FB 06 20 1B F6 09 16 24"));  // L -200, R +200
  EXPECT_EQ(EncodeVel2(10, -10), Hex("FA FB 06 20 3B F6 0A 16 45"));  // L +200, R -200
  EXPECT_EQ(EncodeVel2(-10, -10), Hex("FA FB 06 20 1B 0A 09 2A 24")); // L -200, R -200
  auto tty = EncodeString(Command::kTty2, "hi");
  ASSERT_TRUE(tty.ok());
  EXPECT_EQ(*tty, Hex("FA FB 08 2A 2B 02 68 69 00 95 93"));
  EXPECT_EQ(Int(Command::kSimExit, 0), Hex("FA FB 06 EF 3B 00 00 EF 3B"));
}

// The Player form of VEL2 carries the same 16-bit value: a robot decodes both identically.
TEST(ArcosEncode, Vel2FormsDecodeToTheSameValue) {
  auto aria = DecodeIntArgument(Hex("1B F6 09"));
  auto player = DecodeIntArgument(Hex("3B 0A F6"));
  ASSERT_TRUE(aria.ok());
  ASSERT_TRUE(player.ok());
  EXPECT_EQ(static_cast<uint16_t>(*aria), 0xF60A);
  EXPECT_EQ(static_cast<uint16_t>(*player), 0xF60A);
}

TEST(ArcosEncode, Vel2ClampsToSignedByte) {
  EXPECT_EQ(EncodeVel2(500, -500), EncodeVel2(127, -127));
}

TEST(ArcosEncode, RejectsOutOfRangeAndOversize) {
  EXPECT_FALSE(EncodeInt(Command::kVel, 32768).ok());
  EXPECT_FALSE(EncodeInt(Command::kVel, -32768).ok());
  EXPECT_TRUE(EncodeInt(Command::kVel, -32767).ok());
  EXPECT_FALSE(EncodeString(Command::kTty2, std::string(200, 'x')).ok());
  EXPECT_TRUE(EncodeString(Command::kTty2, std::string(190, 'x')).ok());
}

TEST(ArcosEncode, DecodeIntRoundTrip) {
  for (int v : {0, 1, -1, 300, -300, 32767, -32767}) {
    auto bytes = Int(Command::kVel, v);
    ASSERT_EQ(bytes.size(), 9u);
    auto back = DecodeIntArgument(std::span<const uint8_t>(bytes).subspan(4, 3));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, v);
  }
  EXPECT_FALSE(DecodeIntArgument(Hex("2B 01 00")).ok());
  EXPECT_FALSE(DecodeIntArgument(Hex("3B 01")).ok());
}

std::vector<Packet> ParseAll(PacketParser& p) {
  std::vector<Packet> out;
  for (int i = 0; i < 1000; ++i) {
    auto next = p.Next();
    if (!next) break;
    out.push_back(*next);
  }
  return out;
}

TEST(ArcosParser, ReadsByCountNotByHeaderInside) {
  // SETV 500 ends in FA 3C: a header hunt inside the packet would break it (pitfall 3).
  PacketParser p;
  auto setv = Int(Command::kSetV, 500);
  auto enable = Int(Command::kEnable, 1);
  p.Feed(setv);
  p.Feed(enable);
  auto got = ParseAll(p);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].id, 0x06);
  EXPECT_EQ(got[0].data, Hex("3B F4 01"));
  EXPECT_EQ(got[1].id, 0x04);
  EXPECT_EQ(p.bad_checksums(), 0);
  EXPECT_EQ(p.skipped_bytes(), 0);
}

TEST(ArcosParser, CapturedSync2ReplyByteByByte) {
  PacketParser p;
  const auto bytes = Hex(
      "FA FB 18 02 41 4D 52 49 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 33 64 78 00 EB BD");
  std::vector<Packet> got;
  for (uint8_t b : bytes) {
    p.Feed(std::span<const uint8_t>(&b, 1));
    if (auto next = p.Next()) got.push_back(*next);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 0x02);
  EXPECT_EQ(got[0].data.size(), 21u);
  // Re-framing gives the captured bytes back.
  auto framed = Frame(got[0]);
  ASSERT_TRUE(framed.ok());
  EXPECT_EQ(*framed, bytes);
  // Odd-length variant (p3dx-sh) and the MobileSim-named reply.
  for (const char* hex :
       {"FA FB 1B 02 41 4D 52 49 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 33 64 78 2D 73 68 00 5F 52",
        "FA FB 1A 02 4D 6F 62 69 6C 65 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 33 64 78 00 93 45"}) {
    PacketParser q;
    q.Feed(Hex(hex));
    auto pk = q.Next();
    ASSERT_TRUE(pk.has_value()) << hex;
    EXPECT_EQ(*Frame(*pk), Hex(hex));
  }
}

TEST(ArcosParser, SkipsGarbageAndResyncsAfterBadChecksum) {
  PacketParser p;
  auto enable = Int(Command::kEnable, 1);
  auto vel = Int(Command::kVel, -300);
  auto bad = vel;
  bad.back() ^= 0x55;  // corrupt checksum
  std::vector<uint8_t> stream = Hex("00 FA 13 FB FA FA");  // junk, a lone FA, FA FA
  stream.insert(stream.end(), enable.begin(), enable.end());
  stream.insert(stream.end(), bad.begin(), bad.end());
  stream.insert(stream.end(), vel.begin(), vel.end());
  p.Feed(stream);
  auto got = ParseAll(p);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].id, 0x04);
  EXPECT_EQ(got[1].id, 0x0B);
  EXPECT_EQ(got[1].data, Hex("1B 2C 01"));
  EXPECT_EQ(p.bad_checksums(), 1);
  EXPECT_GT(p.skipped_bytes(), 6);
  EXPECT_EQ(p.buffered_bytes(), 0u);
}

TEST(ArcosParser, FindsPacketInsideARejectedOne) {
  // A spurious header with a large COUNT swallows a real packet; after the checksum fails the
  // parser must find the real packet inside the rejected bytes.
  PacketParser p;
  auto enable = Int(Command::kEnable, 1);
  std::vector<uint8_t> stream = Hex("FA FB 0A 99");  // claims 10 more bytes
  stream.insert(stream.end(), enable.begin(), enable.end());
  stream.insert(stream.end(), enable.begin(), enable.end());
  p.Feed(stream);
  auto got = ParseAll(p);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].id, 0x04);
  EXPECT_EQ(got[1].id, 0x04);
  EXPECT_EQ(p.bad_checksums(), 1);
}

TEST(ArcosParser, ImpossibleCountAndPartialPackets) {
  PacketParser p;
  p.Feed(Hex("FA FB 02 FA FB 03 1D 00"));  // COUNT 2 is impossible; then a partial STOP
  EXPECT_FALSE(p.Next().has_value());
  p.Feed(Hex("1D"));
  auto got = p.Next();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->id, 0x1D);
  EXPECT_TRUE(got->data.empty());
  EXPECT_FALSE(p.Next().has_value());
}

}  // namespace
}  // namespace vmap::arcos
