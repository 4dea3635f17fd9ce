// Decoding what an ARCOS robot sends (../shared/ARCOS.md sections 4, 7, 8, 9): the SYNC2 reply
// (name/class/subclass), the standard SIP with every field including the optional tail, the
// CONFIGpac fields vmap needs, the P3-DX conversion factors chosen by subclass, and the
// integration of the 15-bit wrapping odometry counters into a pose.
// Wire units are kept in the decoded structs (mm, mm/s, 2^12 angle units per turn, decivolts,
// 0.1 deg/s); OdometryIntegrator and SipToRobotState convert to SI.
// Value types and pure functions; OdometryIntegrator is not thread safe (one owner).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/robot/arcos_packet.h"
#include "libmap/robot/robot.h"

namespace vmap::arcos {

// SYNC2 reply: three NUL-terminated strings (section 4.1). The subclass is lower-cased as ARIA
// does.
struct RobotIdentity {
  std::string name;      // e.g. "AMRISim" or the robot's FLASH name
  std::string klass;     // e.g. "Pioneer"
  std::string subclass;  // e.g. "p3dx", "p3dx-sh"
};
StatusOr<RobotIdentity> DecodeSync2Reply(const Packet& packet);

// Conversion factors of one robot model (section 9).
struct ConversionFactors {
  double dist_mm_per_unit = 1.0;     // XPOS/YPOS units -> mm (DistConvFactor)
  double vel_mm_s_per_unit = 1.0;    // wheel velocity units -> mm/s (VelConvFactor)
  double angle_rad_per_unit = 0.001534;  // THPOS units -> rad (AngleConvFactor, 2 pi / 4096)
  double range_mm_per_unit = 1.0;    // sonar range units -> mm (RangeConvFactor)
  double diff_conv = 0.0056;         // rad/s of rotation per mm/s of (R - L) / 2 (DiffConvFactor)
  double vel2_divisor_mm_s = 20.0;   // mm/s per VEL2 unit
  // Wheel track implied by diff_conv (omega = (R - L) / track), metres.
  double TrackMetres() const { return 2.0 / diff_conv / 1000.0; }
};
// "p3dx" (H8/AROS controller, DistConvFactor 0.485) or "p3dx-sh" (SH/ARCOS, 1.0), compared
// case-insensitively. Any other subclass is NotSupported: vmap never guesses the factors.
StatusOr<ConversionFactors> FactorsForSubclass(const std::string& subclass);

struct SonarReading {
  int number = 0;    // disc 0..31 (P3-DX: 0..15, front 0..7)
  int range = 0;     // range units (mm x RangeConvFactor)
  friend bool operator==(const SonarReading&, const SonarReading&) = default;
};

// The standard SIP (ID 0x32 / 0x33), every field in wire units (section 7 table).
struct Sip {
  uint8_t type = 0;          // 0x32 motors stopped, 0x33 moving
  uint16_t x_raw = 0;        // XPOS, 15-bit counter (already masked with 0x7FFF)
  uint16_t y_raw = 0;        // YPOS, 15-bit counter
  int16_t th_raw = 0;        // THPOS, angle units (2 pi / 4096 rad on a P3-DX)
  int16_t left_vel = 0;      // wheel velocity units (mm/s x VelConvFactor)
  int16_t right_vel = 0;
  uint8_t battery_dv = 0;    // decivolts
  uint16_t stall_bumpers = 0;  // bit 0 left stall, 1-7 rear bumpers, 8 right stall, 9-15 front
  int16_t control = 0;       // heading-servo setpoint, angle units (legacy)
  uint16_t flags = 0;        // bit 0 motors, 1-4 sonar arrays, 5 STOP button, 6 E_stall, ...
  uint8_t compass = 0;       // 2-degree units
  std::vector<SonarReading> sonar;  // only the new readings of this cycle
  // Optional tail (absent on older firmware; ARIA reads each one only if bytes remain).
  std::optional<uint8_t> grip_state;
  std::optional<uint8_t> anport;
  std::optional<uint8_t> analog;       // 0-255 = 0-5 V
  std::optional<uint8_t> digin;
  std::optional<uint8_t> digout;
  std::optional<uint16_t> battery_x10_dv;  // decivolts, higher precision
  std::optional<int8_t> charge_state;  // -1 unknown, 0 not charging, 1 bulk, 2 over, 3 float, 4 bal.
  std::optional<int16_t> rot_vel_tenth_deg_s;  // 0.1 deg/s
  std::optional<uint16_t> fault_flags;
  std::optional<int16_t> lat_vel;      // mm/s (Seekur; 0 on a P3)
  std::optional<int8_t> temperature_c;  // -127 = not available
  std::optional<uint8_t> state_of_charge;  // percent, 0 = n/a
  std::optional<uint32_t> uc_time;
  std::optional<uint32_t> flags3;

  bool left_stall() const { return (stall_bumpers & 0x0001) != 0; }
  bool right_stall() const { return (stall_bumpers & 0x0100) != 0; }
  uint8_t rear_bumpers() const { return (stall_bumpers >> 1) & 0x7F; }  // bit i = segment i
  uint8_t front_bumpers() const { return (stall_bumpers >> 9) & 0x7F; }
  bool motors_enabled() const { return (flags & 0x0001) != 0; }
  uint8_t sonar_arrays() const { return (flags >> 1) & 0x0F; }
  bool stop_button() const { return (flags & 0x0020) != 0; }
  bool e_stall() const { return (flags & 0x0040) != 0; }
  double BatteryVolts() const {  // the precise field when present
    return battery_x10_dv ? *battery_x10_dv / 10.0 : battery_dv / 10.0;
  }
};

bool IsSip(const Packet& packet);  // ID 0x32 or 0x33
// Fails (Corruption) when the packet is not a SIP or is shorter than its mandatory part (up to
// and including the sonar readings it announces). Trailing bytes beyond the known tail are
// ignored (newer firmware may add more).
StatusOr<Sip> DecodeSip(const Packet& packet);

// The CONFIGpac (ID 0x20) fields up to AutoBaud, plus the firmware string when present
// (section 8). Everything else is skipped.
struct ConfigPac {
  std::string type, subtype, serial, name;
  int rot_vel_top = 0, trans_vel_top = 0;  // deg/s, mm/s
  int sip_cycle_ms = 0;
  int host_baud = 0;      // HOSTBAUD code 0..4
  int watchdog_ms = 0;
  int rot_vel_max = 0, trans_vel_max = 0;  // deg/s, mm/s
  int auto_baud = 0;      // 2 = the robot can switch baud
  std::string firmware;   // empty when absent
};
StatusOr<ConfigPac> DecodeConfigPac(const Packet& packet);

// HOSTBAUD code of a baud rate (9600 -> 0 ... 115200 -> 4), or -1 for an unsupported rate.
int HostBaudCode(int baud);

// Integrates successive SIPs into a pose in the odometry frame of RobotState: origin and x axis
// at the robot's pose of the first SIP. The first SIP only sets the baseline (section 10: its
// raw x/y are not a signed position). XPOS/YPOS deltas unwrap at 0x8000 the way ARIA does
// (|delta| > 0x1000 means a wrap); THPOS deltas are normalised to (-pi, pi].
class OdometryIntegrator {
 public:
  explicit OdometryIntegrator(ConversionFactors factors) : factors_(factors) {}
  // Returns the pose after this SIP, metres / radians.
  Pose2 Update(const Sip& sip);
  const Pose2& pose() const { return pose_; }
  bool has_baseline() const { return has_baseline_; }
  void Reset() { has_baseline_ = false; pose_ = {}; }

 private:
  ConversionFactors factors_;
  bool has_baseline_ = false;
  uint16_t last_x_ = 0, last_y_ = 0;
  int16_t last_th_ = 0;
  double robot_x_mm_ = 0.0, robot_y_mm_ = 0.0;  // unwrapped, in the robot's own frame
  double robot_th0_ = 0.0;                       // robot-frame heading at the baseline, rad
  double robot_th_ = 0.0;                        // unwrapped robot-frame heading, rad
  Pose2 pose_;
};

// Fills the SIP-derived fields of `state` (everything but `time` and `odometry`): v and omega
// in SI (omega from ROTVEL when present, otherwise from the wheels with the shared kinematics),
// stalls, motors, STOP button, battery, and the front sonar discs 0..7 that this SIP updated
// (ranges at or beyond kSonarNoEchoMm are reported as kSonarNoEchoMm).
void ApplySipToState(const Sip& sip, const ConversionFactors& factors, RobotState* state);

}  // namespace vmap::arcos
