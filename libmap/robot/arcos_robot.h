// The real Pioneer 3-DX behind the Robot interface: an ARCOS client that needs no ARIA
// (../shared/ARCOS.md). Connect() runs the SYNC0/1/2 handshake with echoes and retries (CLOSE
// and restart when the robot is already open and answers with SIPs; on serial, after two
// unanswered SYNCs, CLOSE once at every other standard rate), reads name/class/subclass,
// picks the conversion factors from the subclass, sends OPEN, zero velocities, accelerations,
// optionally switches a serial link to 38400 baud (HOSTBAUD), ENABLE 1, and waits for the first
// SIP. Then one I/O thread reads SIPs and re-sends the motion setpoint (VEL + RVEL, or VEL2)
// at least every refresh_ms (< 500 ms; the robot's watchdog stops it after 2 s of silence).
//
// Safety rules implemented here (ARCOS.md sections 4.2, 6 and 13):
//  - A robot silent for sip_timeout_ms (no valid SIP), a link closed by the peer or a failed
//    write is a fault: the driver tries VEL 0 / RVEL 0 / ENABLE 0, stops its thread, and every
//    later SetVelocity / Read returns the fault (a clear IoError) until Reconnect().
//  - After a reconnect, a wheel stall reported in a SIP, or a gap of more than comm_stall_ms in
//    our own sending, VEL 0 + RVEL 0 go out before anything else and the stale setpoint is
//    dropped (a robot revived from a watchdog stop would otherwise resume it).
//  - Stop(): VEL 0, RVEL 0, ENABLE 0; the link stays open and keeps being refreshed; a later
//    SetVelocity sends ENABLE 1 first. Disconnect() (and the destructor): VEL 0, RVEL 0,
//    ENABLE 0, CLOSE, then the thread is joined and the port closed.
//
// Units: the Robot interface is SI (m/s, rad/s); on the wire VEL is mm/s, RVEL deg/s (integer,
// so omega is quantised to 1 deg/s), VEL2 20 mm/s per unit.
// Time: every interval and deadline above is read from ArcosOptions::clock (the machine's steady
// clock by default), and the I/O thread waits on it; tests pass a ManualClock.
// Thread safety: every public method may be called from any thread (one mutex, see below);
// the Robot contract still expects one driving thread.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "libmap/core/clock.h"
#include "libmap/core/status.h"
#include "libmap/robot/arcos_packet.h"
#include "libmap/robot/arcos_sip.h"
#include "libmap/robot/arcos_transport.h"
#include "libmap/robot/robot.h"

namespace vmap::arcos {

struct ArcosOptions {
  RobotLimits limits;             // clamps every command; sent as SETA/SETRA at connect
  int sync_reply_timeout_ms = 1000;  // wait for each SYNC echo (ARIA: 1000 ms)
  int max_sync_misses = 10;       // SYNC timeouts before Connect gives up (ARIA, AMRISim: 10)
  int first_sip_timeout_ms = 2000;   // after OPEN + ENABLE
  int refresh_ms = 250;           // re-send the setpoint at least this often; must be < 500
  int sip_timeout_ms = 700;       // no valid SIP for this long is a fault (< 1 s)
  // A gap this long in our own sending means the robot may have stopped on its watchdog: zero
  // velocities are sent first and the stale setpoint is dropped. Normally > refresh_ms.
  int comm_stall_ms = 1000;
  int write_timeout_ms = 500;     // one packet must be accepted by the link within this
  // Serial only: after 2 unanswered SYNCs, send CLOSE once at each other standard rate (a robot
  // left at 38400 by a crashed session hears nothing at 9600).
  bool close_at_other_bauds = true;
  bool switch_baud = true;        // serial only: HOSTBAUD to switch_to_baud when AutoBaud == 2
  int switch_to_baud = 38400;
  int config_timeout_ms = 1000;   // wait for the CONFIGpac before a baud switch
  bool use_vel2 = false;          // independent wheel speeds (VEL2) instead of VEL + RVEL
  // Not owned; must outlive the robot. Null: the machine's clock (SteadyClock).
  TimeSource* clock = nullptr;

  Status Validate() const;
};

// Opens a fresh link each time it is called (Connect and Reconnect call it).
using TransportFactory = std::function<StatusOr<std::unique_ptr<Transport>>()>;

class ArcosRobot final : public Robot {
 public:
  // Opens the link and runs the whole connect sequence. Fails with a message naming the link
  // and the step (no SYNC echo, unsupported subclass, no SIP after OPEN, ...).
  static StatusOr<std::unique_ptr<ArcosRobot>> Connect(TransportFactory factory,
                                                       ArcosOptions options = {});
  ~ArcosRobot() override;  // Disconnect(), errors ignored
  ArcosRobot(const ArcosRobot&) = delete;
  ArcosRobot& operator=(const ArcosRobot&) = delete;

  // "tcp 127.0.0.1:8101 (AMRISim Pioneer p3dx)".
  std::string Name() const override;
  Status SetVelocity(double v, double omega) override;
  StatusOr<RobotState> Read() override;
  Status Stop() override;

  // Zero velocities, ENABLE 0, CLOSE, join the I/O thread, close the link. Idempotent: a second
  // call returns OK. Returns the first write error (the robot may not have heard the stop).
  Status Disconnect();
  // Disconnect (errors ignored), open a new link and connect again. Odometry continues from the
  // last pose. The first motion commands after OPEN are VEL 0 / RVEL 0.
  Status Reconnect();

  // Robot identity from SYNC2, and the factors chosen from it.
  RobotIdentity identity() const;
  ConversionFactors factors() const;

  struct Stats {
    int64_t sips = 0;            // valid SIPs decoded
    int64_t bad_checksums = 0;   // packets dropped by the parser
    int64_t skipped_bytes = 0;   // garbage bytes skipped while hunting for a header
    int64_t packets_sent = 0;
    int64_t stall_zeroings = 0;  // times zero velocities were forced (wheel or comm stall)
  };
  Stats stats() const;

 private:
  using TimePoint = TimeSource::TimePoint;
  ArcosRobot(TransportFactory factory, ArcosOptions options);

  // Connect sequence on a fresh link; runs in the caller's thread while no I/O thread exists.
  Status OpenAndHandshake();
  Status Sync();
  Status SwitchBaud();
  Status CloseAtOtherBauds();
  // Reads until a packet arrives or the deadline passes (nullopt). Caller thread only, before
  // the I/O thread starts.
  StatusOr<std::optional<Packet>> ReadPacketUntil(TimePoint deadline);
  void HandleSip(const Sip& sip, TimePoint now);  // requires mutex_

  void IoLoop();
  void FaultLocked(Status fault);   // requires mutex_
  Status SendLocked(const std::vector<uint8_t>& bytes);  // requires mutex_
  Status SendIntLocked(Command c, int value);            // requires mutex_
  Status SendZeroVelocityLocked();                       // requires mutex_
  Status SendSetpointLocked();                           // requires mutex_
  Status SendStopLocked();   // VEL 0, RVEL 0, ENABLE 0; requires mutex_
  void StopThread();         // join the I/O thread; caller must not hold mutex_

  const TransportFactory factory_;
  const ArcosOptions options_;
  TimeSource& clock_;
  const TimePoint epoch_;    // RobotState::time origin
  int wake_fd_ = -1;         // eventfd: wakes the I/O thread for shutdown
  std::thread io_thread_;    // started by Connect/Reconnect, joined by StopThread

  // Owned by whoever runs the link: the connect sequence (caller thread) before io_thread_
  // starts, io_thread_ while it runs. Not guarded.
  PacketParser parser_;
  std::optional<OdometryIntegrator> odometry_;

  // mutex_ guards everything below, and every write to transport_ (writes from the caller and
  // from io_thread_ interleave whole packets only). io_thread_ reads transport_ without the
  // lock; transport_ is only replaced while io_thread_ is not running.
  mutable std::mutex mutex_;
  std::unique_ptr<Transport> transport_;
  RobotIdentity identity_;
  ConversionFactors factors_;
  bool connected_ = false;      // handshake done, link open
  bool shutdown_ = false;       // io_thread_ must exit
  Status fault_;                // first fault since the last connect; OK when none
  bool motors_wanted_ = false;  // false after Stop(): refresh sends PULSE, not the setpoint
  int vel_mm_s_ = 0;            // current setpoint on the wire units
  int rvel_deg_s_ = 0;
  int vel2_left_ = 0, vel2_right_ = 0;  // VEL2 units
  bool sent_setpoint_valid_ = false;    // the last sent motion command equals the setpoint
  TimePoint last_send_{};
  TimePoint last_sip_{};
  bool was_stalled_ = false;
  RobotState state_;
  Pose2 odometry_offset_;       // pose at the last reconnect, composed with the new odometry
  Stats stats_;
};

}  // namespace vmap::arcos
