#include "libmap/robot/arcos_sip.h"
#include "libmap/robot/arcos_hex_test_util.h"

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace vmap::arcos {
namespace {

// Parses exactly one checksum-valid packet out of `bytes`.
Packet ParseOne(const std::vector<uint8_t>& bytes) {
  PacketParser p;
  p.Feed(bytes);
  auto pk = p.Next();
  EXPECT_TRUE(pk.has_value());
  EXPECT_EQ(p.bad_checksums(), 0);
  EXPECT_EQ(p.buffered_bytes(), 0u);
  return pk.value_or(Packet{});
}

// The captured AMRISim SIP of ARCOS.md section 7 (16 sonar readings of 5000 mm).
std::vector<uint8_t> CapturedAmriSimSip() {
  std::string hex = "FA FB 56 32 00 00 00 00 00 00 00 00 00 00 82 00 00 00 00 1F 00 00 10 ";
  for (int i = 0; i < 16; ++i) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%02X 88 13 ", i);
    hex += buf;
  }
  hex += "00 00 00 FF FF 82 00 00 00 00 00 00 00 00 81 00 E8 2B";
  return Hex(hex);
}

const char* kSyntheticSip =
    "FA FB 28 32 E8 03 06 7F 00 04 64 00 9C FF 82 00 01 00 00 1F 00 00 02 00 F4 01 0F 88 13 00 "
    "00 00 FF FF 82 00 00 C3 FD 00 00 27 07";

TEST(ArcosSip, CapturedAmriSimSipFieldByField) {
  const Packet pk = ParseOne(CapturedAmriSimSip());  // also checks the captured checksum E8 2B
  ASSERT_TRUE(IsSip(pk));
  auto sip = DecodeSip(pk);
  ASSERT_TRUE(sip.ok()) << sip.status().ToString();
  EXPECT_EQ(sip->type, 0x32);
  EXPECT_EQ(sip->x_raw, 0);
  EXPECT_EQ(sip->y_raw, 0);
  EXPECT_EQ(sip->th_raw, 0);
  EXPECT_EQ(sip->left_vel, 0);
  EXPECT_EQ(sip->right_vel, 0);
  EXPECT_EQ(sip->battery_dv, 130);
  EXPECT_EQ(sip->stall_bumpers, 0);
  EXPECT_EQ(sip->control, 0);
  EXPECT_EQ(sip->flags, 0x001F);
  EXPECT_TRUE(sip->motors_enabled());
  EXPECT_EQ(sip->sonar_arrays(), 0x0F);
  EXPECT_FALSE(sip->stop_button());
  EXPECT_EQ(sip->compass, 0);
  ASSERT_EQ(sip->sonar.size(), 16u);
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(sip->sonar[i].number, i);
    EXPECT_EQ(sip->sonar[i].range, 5000);
  }
  EXPECT_EQ(sip->grip_state, 0);
  EXPECT_EQ(sip->anport, 0);
  EXPECT_EQ(sip->analog, 0);
  EXPECT_EQ(sip->digin, 0xFF);
  EXPECT_EQ(sip->digout, 0xFF);
  EXPECT_EQ(sip->battery_x10_dv, 130);
  EXPECT_EQ(sip->charge_state, 0);
  EXPECT_EQ(sip->rot_vel_tenth_deg_s, 0);
  EXPECT_EQ(sip->fault_flags, 0);
  EXPECT_EQ(sip->lat_vel, 0);
  EXPECT_EQ(sip->temperature_c, -127);
  EXPECT_EQ(sip->state_of_charge, 0);
  EXPECT_FALSE(sip->uc_time.has_value());
  EXPECT_FALSE(sip->flags3.has_value());
  EXPECT_DOUBLE_EQ(sip->BatteryVolts(), 13.0);
}

TEST(ArcosSip, SyntheticSipAsAriaDecodedIt) {
  auto sip = DecodeSip(ParseOne(Hex(kSyntheticSip)));
  ASSERT_TRUE(sip.ok()) << sip.status().ToString();
  EXPECT_EQ(sip->x_raw, 1000);
  EXPECT_EQ(sip->y_raw, 32518);  // raw 15-bit value of -250
  EXPECT_EQ(sip->th_raw, 1024);  // 90 degrees
  EXPECT_NEAR(sip->th_raw * 0.001534 * 180 / std::numbers::pi, 90.0, 0.01);
  EXPECT_EQ(sip->left_vel, 100);
  EXPECT_EQ(sip->right_vel, -100);
  EXPECT_EQ(sip->battery_dv, 130);
  EXPECT_EQ(sip->stall_bumpers, 0x0100);
  EXPECT_TRUE(sip->right_stall());
  EXPECT_FALSE(sip->left_stall());
  EXPECT_EQ(sip->front_bumpers(), 0);
  EXPECT_EQ(sip->rear_bumpers(), 0);
  EXPECT_TRUE(sip->motors_enabled());
  EXPECT_EQ(sip->flags, 0x001F);
  ASSERT_EQ(sip->sonar.size(), 2u);
  EXPECT_EQ(sip->sonar[0], (SonarReading{0, 500}));
  EXPECT_EQ(sip->sonar[1], (SonarReading{15, 5000}));
  EXPECT_EQ(sip->digin, 0xFF);
  EXPECT_EQ(sip->digout, 0xFF);
  EXPECT_EQ(sip->battery_x10_dv, 130);
  EXPECT_EQ(sip->charge_state, 0);
  ASSERT_TRUE(sip->rot_vel_tenth_deg_s.has_value());
  EXPECT_NEAR(*sip->rot_vel_tenth_deg_s / 10.0, -57.3, 1e-9);
  EXPECT_EQ(sip->fault_flags, 0);
  // The packet ends after FAULTFLAGS: the later tail fields are absent, not zero.
  EXPECT_FALSE(sip->lat_vel.has_value());
  EXPECT_FALSE(sip->temperature_c.has_value());
  EXPECT_FALSE(sip->state_of_charge.has_value());

  RobotState st;
  auto f = FactorsForSubclass("p3dx-sh");
  ASSERT_TRUE(f.ok());
  ApplySipToState(*sip, *f, &st);
  EXPECT_NEAR(st.v, 0.0, 1e-12);
  EXPECT_NEAR(st.omega, -57.3 * std::numbers::pi / 180, 1e-9);
  EXPECT_TRUE(st.right_stall);
  EXPECT_FALSE(st.left_stall);
  EXPECT_TRUE(st.motors_enabled);
  EXPECT_FALSE(st.stop_button);
  EXPECT_DOUBLE_EQ(st.battery_volts, 13.0);
  EXPECT_EQ(st.sonar_mm[0], 500);
  EXPECT_EQ(st.sonar_mm[1], 0);  // not updated by this SIP
}

TEST(ArcosSip, OldFirmwareSipWithoutTail) {
  // Mandatory part only (ends after the sonar block): decodes, tail fields absent, omega from
  // the wheels via DiffConvFactor.
  Packet pk;
  pk.id = 0x33;
  pk.data = Hex("10 00 20 00 00 00 C8 00 2C 01 7B 01 80 00 00 21 00 00 01 03 40 06");
  auto sip = DecodeSip(pk);
  ASSERT_TRUE(sip.ok()) << sip.status().ToString();
  EXPECT_EQ(sip->type, 0x33);
  EXPECT_EQ(sip->left_vel, 200);
  EXPECT_EQ(sip->right_vel, 300);
  EXPECT_EQ(sip->battery_dv, 0x7B);
  EXPECT_EQ(sip->stall_bumpers, 0x8001);
  EXPECT_TRUE(sip->left_stall());
  EXPECT_EQ(sip->front_bumpers(), 0x40);
  EXPECT_TRUE(sip->stop_button());  // flags 0x0021
  EXPECT_FALSE(sip->grip_state.has_value());
  EXPECT_FALSE(sip->battery_x10_dv.has_value());
  EXPECT_FALSE(sip->rot_vel_tenth_deg_s.has_value());
  ASSERT_EQ(sip->sonar.size(), 1u);
  EXPECT_EQ(sip->sonar[0], (SonarReading{3, 1600}));
  RobotState st;
  st.sonar_mm.fill(kSonarNoEchoMm);
  ApplySipToState(*sip, *FactorsForSubclass("p3dx"), &st);
  EXPECT_NEAR(st.v, 0.25, 1e-12);
  EXPECT_NEAR(st.omega, (300 - 200) / 2.0 * 0.0056, 1e-12);  // ARIA's formula, rad/s
  EXPECT_TRUE(st.stop_button);
  EXPECT_TRUE(st.left_stall);
  EXPECT_DOUBLE_EQ(st.battery_volts, 12.3);
  EXPECT_EQ(st.sonar_mm[3], 1600);
  EXPECT_EQ(st.sonar_mm[2], kSonarNoEchoMm);
}

TEST(ArcosSip, RejectsShortOrForeignPackets) {
  Packet pk = ParseOne(Hex(kSyntheticSip));
  Packet short_sip = pk;
  short_sip.data.resize(18);
  EXPECT_EQ(DecodeSip(short_sip).status().code(), StatusCode::kCorruption);
  Packet cut_sonar = pk;
  cut_sonar.data.resize(22);  // announces 2 readings, has 1
  auto r = DecodeSip(cut_sonar);
  EXPECT_EQ(r.status().code(), StatusCode::kCorruption);
  EXPECT_NE(r.status().message().find("sonar"), std::string::npos);
  Packet other = pk;
  other.id = 0x20;
  EXPECT_FALSE(DecodeSip(other).ok());
}

TEST(ArcosSip, Sync2RepliesAndFactorsBySubclass) {
  auto id = DecodeSync2Reply(ParseOne(Hex(
      "FA FB 18 02 41 4D 52 49 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 33 64 78 00 EB BD")));
  ASSERT_TRUE(id.ok());
  EXPECT_EQ(id->name, "AMRISim");
  EXPECT_EQ(id->klass, "Pioneer");
  EXPECT_EQ(id->subclass, "p3dx");
  auto sh = DecodeSync2Reply(ParseOne(Hex("FA FB 1B 02 41 4D 52 49 53 69 6D 00 50 69 6F 6E 65 65 "
                                          "72 00 70 33 64 78 2D 73 68 00 5F 52")));
  ASSERT_TRUE(sh.ok());
  EXPECT_EQ(sh->subclass, "p3dx-sh");
  auto ms = DecodeSync2Reply(ParseOne(Hex("FA FB 1A 02 4D 6F 62 69 6C 65 53 69 6D 00 50 69 6F 6E "
                                          "65 65 72 00 70 33 64 78 00 93 45")));
  ASSERT_TRUE(ms.ok());
  EXPECT_EQ(ms->name, "MobileSim");

  auto p3dx = FactorsForSubclass(id->subclass);
  auto p3dxsh = FactorsForSubclass("P3DX-SH");
  ASSERT_TRUE(p3dx.ok());
  ASSERT_TRUE(p3dxsh.ok());
  EXPECT_DOUBLE_EQ(p3dx->dist_mm_per_unit, 0.485);
  EXPECT_DOUBLE_EQ(p3dxsh->dist_mm_per_unit, 1.0);
  EXPECT_DOUBLE_EQ(p3dx->angle_rad_per_unit, 0.001534);
  EXPECT_DOUBLE_EQ(p3dx->vel2_divisor_mm_s, 20.0);
  EXPECT_EQ(FactorsForSubclass("p3at").status().code(), StatusCode::kNotSupported);

  Packet no_subclass{2, Hex("41 00 42 00")};
  EXPECT_FALSE(DecodeSync2Reply(no_subclass).ok());
}

Sip RawSip(int x, int y, int th) {
  Sip s;
  s.x_raw = static_cast<uint16_t>(x & 0x7FFF);
  s.y_raw = static_cast<uint16_t>(y & 0x7FFF);
  s.th_raw = static_cast<int16_t>(th);
  return s;
}

TEST(ArcosOdometry, FirstSipIsTheBaselineAndCountersWrapAt15Bits) {
  OdometryIntegrator odo(*FactorsForSubclass("p3dx-sh"));
  // Baseline at the synthetic SIP's raw values: x = 1000, y = 32518 (-250 in 15 bits).
  Pose2 p = odo.Update(RawSip(1000, 32518, 0));
  EXPECT_EQ(p, Pose2{});
  // Drive +y across the wrap: 32518 -> 32767 -> 0 -> 250 is +500 mm.
  p = odo.Update(RawSip(1000, 32700, 0));
  p = odo.Update(RawSip(1000, 100, 0));
  p = odo.Update(RawSip(1000, 250, 0));
  EXPECT_NEAR(p.x, 0.0, 1e-12);
  EXPECT_NEAR(p.y, 0.5, 1e-12);
  // Drive -x across the wrap the other way: 1000 -> 0 -> 32767 -> 32268 is -1500 mm.
  p = odo.Update(RawSip(200, 250, 0));
  p = odo.Update(RawSip(32500, 250, 0));
  p = odo.Update(RawSip(32268, 250, 0));
  EXPECT_NEAR(p.x, -1.5, 1e-12);
}

TEST(ArcosOdometry, P3dxDistConvAndBaselineHeading) {
  // p3dx (0.485 mm/unit); the robot starts at heading 90 deg in its own frame, so its +y motion
  // is our +x (forward at connect time).
  OdometryIntegrator odo(*FactorsForSubclass("p3dx"));
  odo.Update(RawSip(0, 0, 1024));
  Pose2 p = odo.Update(RawSip(0, 416, 1024));
  EXPECT_NEAR(p.x, 416 * 0.485 / 1000, 1e-9);  // ~202 mm (ARCOS.md section 9 live check)
  EXPECT_NEAR(p.y, 0.0, 1e-5);  // 1024 units is 90 deg to 2e-5 rad
  EXPECT_NEAR(p.theta, 0.0, 1e-12);
  // Turn left by 1024 units (~90 deg) across the 4096-unit heading wrap of the robot.
  odo.Update(RawSip(0, 416, 2047));
  p = odo.Update(RawSip(0, 416, -2048));
  EXPECT_NEAR(p.theta, 1024 * 0.001534, 1e-12);
  p = odo.Update(RawSip(0, 416, -1024));
  EXPECT_NEAR(std::abs(p.theta), 2048 * 0.001534, 1e-3);  // ~180 deg
}

TEST(ArcosConfigPac, DecodesFieldsInAriaOrder) {
  // A CONFIGpac built in the order of ARCOS.md section 8 with AMRISim's values.
  Packet pk;
  pk.id = 0x20;
  auto str = [&](const std::string& s) {
    for (char c : s) pk.data.push_back(static_cast<uint8_t>(c));
    pk.data.push_back(0);
  };
  auto u8 = [&](int v) { pk.data.push_back(static_cast<uint8_t>(v)); };
  auto u16 = [&](int v) {
    pk.data.push_back(static_cast<uint8_t>(v & 0xFF));
    pk.data.push_back(static_cast<uint8_t>((v >> 8) & 0xFF));
  };
  str("Pioneer"); str("p3dx"); str("SIM"); u8(0);
  u16(9999); u16(9999); u16(9999); u16(9999); u16(400);
  str("AMRISim");
  u8(100); u8(0); u8(0); u16(0); u16(1); u8(0);
  u16(110); u16(16570); u16(2000); u8(0); u16(0); u16(0); u16(0); u16(0);
  u16(150); u16(3000); u16(100); u16(100); for (int i = 0; i < 3; ++i) u16(0);
  u16(300); u16(300); for (int i = 0; i < 3; ++i) u16(0);
  u8(0); u8(0); u8(0); u8(0); u8(2); u8(0); u16(0); u8(0); u8(0); u16(0); u16(0);
  str("S.0");
  auto c = DecodeConfigPac(pk);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->type, "Pioneer");
  EXPECT_EQ(c->subtype, "p3dx");
  EXPECT_EQ(c->serial, "SIM");
  EXPECT_EQ(c->name, "AMRISim");
  EXPECT_EQ(c->rot_vel_top, 9999);
  EXPECT_EQ(c->sip_cycle_ms, 100);
  EXPECT_EQ(c->watchdog_ms, 2000);
  EXPECT_EQ(c->rot_vel_max, 150);
  EXPECT_EQ(c->trans_vel_max, 3000);
  EXPECT_EQ(c->auto_baud, 2);
  EXPECT_EQ(c->firmware, "S.0");
  pk.data.resize(40);
  EXPECT_EQ(DecodeConfigPac(pk).status().code(), StatusCode::kCorruption);
  EXPECT_EQ(HostBaudCode(38400), 2);
  EXPECT_EQ(HostBaudCode(4800), -1);
}

}  // namespace
}  // namespace vmap::arcos
