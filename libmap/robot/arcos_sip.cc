#include "libmap/robot/arcos_sip.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>

#include "libmap/robot/kinematics.h"

namespace vmap::arcos {
namespace {

// Little-endian reader over a packet's data bytes (section 1: data is LSB first).
class Reader {
 public:
  explicit Reader(const std::vector<uint8_t>& data) : data_(data) {}
  size_t remaining() const { return data_.size() - pos_; }
  bool Has(size_t n) const { return remaining() >= n; }
  uint8_t U8() { return data_[pos_++]; }
  uint16_t U16() {
    const uint16_t v = static_cast<uint16_t>(data_[pos_] | (data_[pos_ + 1] << 8));
    pos_ += 2;
    return v;
  }
  int16_t I16() { return static_cast<int16_t>(U16()); }
  uint32_t U32() {
    const uint32_t lo = U16();
    const uint32_t hi = U16();
    return lo | (hi << 16);
  }
  // A NUL-terminated string; a missing NUL ends the string at the end of the data.
  std::string Str() {
    std::string s;
    while (pos_ < data_.size() && data_[pos_] != 0) s.push_back(static_cast<char>(data_[pos_++]));
    if (pos_ < data_.size()) ++pos_;  // the NUL
    return s;
  }

 private:
  const std::vector<uint8_t>& data_;
  size_t pos_ = 0;
};

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

StatusOr<RobotIdentity> DecodeSync2Reply(const Packet& packet) {
  if (packet.id != 2) return Corruption("SYNC2 reply has ID " + std::to_string(packet.id));
  Reader r(packet.data);
  RobotIdentity id;
  id.name = r.Str();
  id.klass = r.Str();
  id.subclass = Lower(r.Str());
  if (id.subclass.empty()) {
    return Corruption("SYNC2 reply carries no robot subclass (name \"" + id.name + "\")");
  }
  return id;
}

StatusOr<ConversionFactors> FactorsForSubclass(const std::string& subclass) {
  // ARCOS.md section 9 (ARIA params/p3dx.p and p3dx-sh.p, AMRISim's models).
  const std::string s = Lower(subclass);
  ConversionFactors f;
  if (s == "p3dx") {
    f.dist_mm_per_unit = 0.485;
    return f;
  }
  if (s == "p3dx-sh") {
    f.dist_mm_per_unit = 1.0;
    return f;
  }
  return NotSupported("robot subclass \"" + subclass +
                      "\" is not a Pioneer 3-DX (p3dx or p3dx-sh); its conversion factors are "
                      "unknown");
}

bool IsSip(const Packet& packet) { return packet.id == kSipStopped || packet.id == kSipMoving; }

StatusOr<Sip> DecodeSip(const Packet& packet) {
  if (!IsSip(packet)) return Corruption("packet ID " + std::to_string(packet.id) + " is not a SIP");
  Reader r(packet.data);
  Sip s;
  s.type = packet.id;
  // Mandatory part: section 7 offsets 1..19 (the ID byte is offset 0).
  if (!r.Has(19)) {
    return Corruption("SIP of " + std::to_string(packet.data.size()) +
                      " data bytes is shorter than its 19 mandatory bytes");
  }
  s.x_raw = r.U16() & 0x7FFF;  // 15-bit counters (section 7, ARIA's mask)
  s.y_raw = r.U16() & 0x7FFF;
  s.th_raw = r.I16();
  s.left_vel = r.I16();
  s.right_vel = r.I16();
  s.battery_dv = r.U8();
  s.stall_bumpers = r.U16();
  s.control = r.I16();
  s.flags = r.U16();
  s.compass = r.U8();
  const int n = r.U8();
  if (!r.Has(3 * static_cast<size_t>(n))) {
    return Corruption("SIP announces " + std::to_string(n) + " sonar readings but has room for " +
                      std::to_string(r.remaining() / 3));
  }
  s.sonar.reserve(n);
  for (int i = 0; i < n; ++i) {
    SonarReading sr;
    sr.number = r.U8();
    sr.range = r.U16();
    s.sonar.push_back(sr);
  }
  // Optional tail: each field only when its bytes are there (section 7, "never require a fixed
  // SIP length").
  if (r.Has(1)) s.grip_state = r.U8();
  if (r.Has(1)) s.anport = r.U8();
  if (r.Has(1)) s.analog = r.U8();
  if (r.Has(1)) s.digin = r.U8();
  if (r.Has(1)) s.digout = r.U8();
  if (r.Has(2)) s.battery_x10_dv = r.U16();
  if (r.Has(1)) s.charge_state = static_cast<int8_t>(r.U8());
  if (r.Has(2)) s.rot_vel_tenth_deg_s = r.I16();
  if (r.Has(2)) s.fault_flags = r.U16();
  if (r.Has(2)) s.lat_vel = r.I16();
  if (r.Has(1)) s.temperature_c = static_cast<int8_t>(r.U8());
  if (r.Has(1)) s.state_of_charge = r.U8();
  if (r.Has(4)) s.uc_time = r.U32();
  if (r.Has(4)) s.flags3 = r.U32();
  return s;
}

StatusOr<ConfigPac> DecodeConfigPac(const Packet& packet) {
  if (packet.id != kConfigPac) {
    return Corruption("packet ID " + std::to_string(packet.id) + " is not a CONFIGpac");
  }
  // Field order: ARCOS.md section 8.
  Reader r(packet.data);
  ConfigPac c;
  c.type = r.Str();
  c.subtype = r.Str();
  c.serial = r.Str();
  auto need = [&](size_t n, const char* field) -> Status {
    if (r.Has(n)) return Status::Ok();
    return Corruption(std::string("CONFIGpac ends before ") + field);
  };
  VMAP_RETURN_IF_ERROR(need(1 + 10, "RotVelTop"));
  r.U8();  // unused
  c.rot_vel_top = r.U16();
  c.trans_vel_top = r.U16();
  r.U16();  // RotAccelTop
  r.U16();  // TransAccelTop
  r.U16();  // PwmMax
  c.name = r.Str();
  VMAP_RETURN_IF_ERROR(need(8, "SipCycle"));
  c.sip_cycle_ms = r.U8();
  c.host_baud = r.U8();
  r.U8();   // Aux1Baud
  r.U16();  // HasGripper
  r.U16();  // FrontSonar
  r.U8();   // RearSonar
  VMAP_RETURN_IF_ERROR(need(15, "Watchdog"));
  r.U16();  // LowBattery
  r.U16();  // RevCount
  c.watchdog_ms = r.U16();
  r.U8();   // NormalMPacs
  r.U16();  // StallVal
  r.U16();  // StallCount
  r.U16();  // JoyVel
  r.U16();  // JoyRVel
  VMAP_RETURN_IF_ERROR(need(24, "RotVelMax"));
  c.rot_vel_max = r.U16();
  c.trans_vel_max = r.U16();
  for (int i = 0; i < 10; ++i) r.U16();  // RotAccel .. TransKI
  VMAP_RETURN_IF_ERROR(need(5, "AutoBaud"));
  r.U8();  // FrontBumps
  r.U8();  // RearBumps
  r.U8();  // Charger
  r.U8();  // SonarCycle
  c.auto_baud = r.U8();
  if (r.Has(1 + 2 + 1 + 1 + 2 + 2)) {
    r.U8();   // GyroType
    r.U16();  // DriftFactor
    r.U8();   // Aux2Baud
    r.U8();   // Aux3Baud
    r.U16();  // TicksMM
    r.U16();  // ShutdownVolts
    c.firmware = r.Str();
  }
  return c;
}

int HostBaudCode(int baud) {
  switch (baud) {
    case 9600: return 0;
    case 19200: return 1;
    case 38400: return 2;
    case 57600: return 3;
    case 115200: return 4;
    default: return -1;
  }
}

Pose2 OdometryIntegrator::Update(const Sip& sip) {
  if (!has_baseline_) {
    has_baseline_ = true;
    last_x_ = sip.x_raw;
    last_y_ = sip.y_raw;
    last_th_ = sip.th_raw;
    robot_x_mm_ = robot_y_mm_ = 0.0;
    robot_th0_ = sip.th_raw * factors_.angle_rad_per_unit;
    robot_th_ = 0.0;
    pose_ = {};
    return pose_;
  }
  // 15-bit wrap (section 7, ARIA processMotorPacket).
  auto unwrap = [](int d) {
    if (d > 0x1000) d -= 0x8000;
    if (d < -0x1000) d += 0x8000;
    return d;
  };
  const int dx = unwrap(static_cast<int>(sip.x_raw) - last_x_);
  const int dy = unwrap(static_cast<int>(sip.y_raw) - last_y_);
  // THPOS counts 2^12 units per turn: unwrap the raw delta into [-2048, 2048) before scaling,
  // so that AngleConvFactor's rounding (4096 x 0.001534 != 2 pi) does not leak in at a wrap.
  const int dth_units = ((static_cast<int>(sip.th_raw) - last_th_) % 4096 + 4096 + 2048) % 4096 -
                        2048;
  const double dth = dth_units * factors_.angle_rad_per_unit;
  last_x_ = sip.x_raw;
  last_y_ = sip.y_raw;
  last_th_ = sip.th_raw;
  robot_x_mm_ += dx * factors_.dist_mm_per_unit;
  robot_y_mm_ += dy * factors_.dist_mm_per_unit;
  robot_th_ += dth;
  // Express the robot's own (x, y) in the frame of the baseline pose.
  const double c = std::cos(robot_th0_), s = std::sin(robot_th0_);
  pose_.x = (c * robot_x_mm_ + s * robot_y_mm_) / 1000.0;
  pose_.y = (-s * robot_x_mm_ + c * robot_y_mm_) / 1000.0;
  pose_.theta = WrapAngle(robot_th_);
  return pose_;
}

void ApplySipToState(const Sip& sip, const ConversionFactors& f, RobotState* state) {
  const WheelSpeeds wheels{sip.left_vel * f.vel_mm_s_per_unit / 1000.0,
                           sip.right_vel * f.vel_mm_s_per_unit / 1000.0};
  double v = 0.0, omega = 0.0;
  UnicycleFromWheels(wheels, f.TrackMetres(), &v, &omega);
  if (sip.rot_vel_tenth_deg_s) {
    omega = *sip.rot_vel_tenth_deg_s / 10.0 * std::numbers::pi / 180.0;
  }
  state->v = v;
  state->omega = omega;
  state->left_stall = sip.left_stall();
  state->right_stall = sip.right_stall();
  state->motors_enabled = sip.motors_enabled();
  state->stop_button = sip.stop_button();
  state->battery_volts = sip.BatteryVolts();
  for (const SonarReading& r : sip.sonar) {
    if (r.number < 0 || r.number >= kFrontSonars) continue;
    const double mm = r.range * f.range_mm_per_unit;
    state->sonar_mm[r.number] =
        mm >= kSonarNoEchoMm ? kSonarNoEchoMm : static_cast<int>(std::lround(mm));
  }
}

}  // namespace vmap::arcos
