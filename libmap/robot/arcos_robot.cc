#include "libmap/robot/arcos_robot.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "libmap/robot/kinematics.h"

namespace vmap::arcos {
namespace {

using std::chrono::milliseconds;

int64_t MsBetween(TimeSource::TimePoint a, TimeSource::TimePoint b) {
  return std::chrono::duration_cast<milliseconds>(b - a).count();
}

// Pose `b`, expressed in the frame of pose `a`, brought into a's parent frame.
Pose2 Compose(const Pose2& a, const Pose2& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, WrapAngle(a.theta + b.theta)};
}

// A gap in our own sending longer than comm_stall_ms may have let the robot's watchdog stop it;
// it would resume the old setpoint on our next packet (ARCOS.md section 6), so zero it first.
bool CommStalled(TimeSource::TimePoint last_send, TimeSource::TimePoint now, int comm_stall_ms) {
  return MsBetween(last_send, now) > comm_stall_ms;
}

}  // namespace

Status ArcosOptions::Validate() const {
  if (refresh_ms <= 0 || refresh_ms >= 500) {
    return InvalidArgument("ARCOS refresh_ms must be 1..499: the robot needs a packet at least "
                           "every 500 ms");
  }
  if (sync_reply_timeout_ms <= 0 || max_sync_misses <= 0 || first_sip_timeout_ms <= 0 ||
      sip_timeout_ms <= 0 || comm_stall_ms <= 0 || write_timeout_ms <= 0 ||
      config_timeout_ms <= 0) {
    return InvalidArgument("ARCOS timeouts and counts must be positive");
  }
  if (!(limits.max_v > 0) || !(limits.max_omega > 0) || !(limits.max_accel > 0) ||
      !(limits.max_decel > 0) || !(limits.max_omega_accel > 0)) {
    return InvalidArgument("ARCOS robot limits must be positive");
  }
  if (HostBaudCode(switch_to_baud) < 0) {
    return InvalidArgument("ARCOS switch_to_baud " + std::to_string(switch_to_baud) +
                           " is not a HOSTBAUD rate");
  }
  return Status::Ok();
}

ArcosRobot::ArcosRobot(TransportFactory factory, ArcosOptions options)
    : factory_(std::move(factory)),
      options_(options),
      clock_(ClockOrSteady(options.clock)),
      epoch_(clock_.Now()) {
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  state_.sonar_mm.fill(kSonarNoEchoMm);
}

ArcosRobot::~ArcosRobot() {
  (void)Disconnect();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

StatusOr<std::unique_ptr<ArcosRobot>> ArcosRobot::Connect(TransportFactory factory,
                                                          ArcosOptions options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  if (!factory) return InvalidArgument("ARCOS robot needs a transport factory");
  std::unique_ptr<ArcosRobot> robot(new ArcosRobot(std::move(factory), options));
  if (robot->wake_fd_ < 0) return IoError(std::string("eventfd: ") + std::strerror(errno));
  VMAP_RETURN_IF_ERROR(robot->OpenAndHandshake());
  return robot;
}

std::string ArcosRobot::Name() const {
  std::lock_guard lock(mutex_);
  const std::string link = transport_ ? transport_->Describe() : "disconnected";
  return "arcos " + link + " (" + identity_.name + " " + identity_.klass + " " +
         identity_.subclass + ")";
}

RobotIdentity ArcosRobot::identity() const {
  std::lock_guard lock(mutex_);
  return identity_;
}

ConversionFactors ArcosRobot::factors() const {
  std::lock_guard lock(mutex_);
  return factors_;
}

ArcosRobot::Stats ArcosRobot::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

// ---------------------------------------------------------------------------------------------
// Sending (all under mutex_).

Status ArcosRobot::SendLocked(const std::vector<uint8_t>& bytes) {
  if (!transport_) return FailedPrecondition("ARCOS robot is not connected");
  VMAP_RETURN_IF_ERROR(transport_->Write(bytes, options_.write_timeout_ms));
  last_send_ = clock_.Now();
  ++stats_.packets_sent;
  return Status::Ok();
}

Status ArcosRobot::SendIntLocked(Command c, int value) {
  VMAP_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, EncodeInt(c, value));
  return SendLocked(bytes);
}

Status ArcosRobot::SendZeroVelocityLocked() {
  vel_mm_s_ = rvel_deg_s_ = vel2_left_ = vel2_right_ = 0;
  if (options_.use_vel2) {
    VMAP_RETURN_IF_ERROR(SendLocked(EncodeVel2(0, 0)));
  } else {
    VMAP_RETURN_IF_ERROR(SendIntLocked(Command::kVel, 0));
    VMAP_RETURN_IF_ERROR(SendIntLocked(Command::kRVel, 0));
  }
  sent_setpoint_valid_ = true;
  return Status::Ok();
}

Status ArcosRobot::SendSetpointLocked() {
  if (options_.use_vel2) {
    VMAP_RETURN_IF_ERROR(SendLocked(EncodeVel2(vel2_left_, vel2_right_)));
  } else {
    VMAP_RETURN_IF_ERROR(SendIntLocked(Command::kVel, vel_mm_s_));
    VMAP_RETURN_IF_ERROR(SendIntLocked(Command::kRVel, rvel_deg_s_));
  }
  sent_setpoint_valid_ = true;
  return Status::Ok();
}

Status ArcosRobot::SendStopLocked() {
  VMAP_RETURN_IF_ERROR(SendZeroVelocityLocked());
  return SendIntLocked(Command::kEnable, 0);
}

void ArcosRobot::FaultLocked(Status fault) {
  if (fault_.ok()) fault_ = std::move(fault);
  // Best effort: a silent robot may still hear us. Errors are expected on a dead link.
  if (transport_) (void)SendStopLocked();
  motors_wanted_ = false;
  const uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
}

// ---------------------------------------------------------------------------------------------
// Robot interface.

Status ArcosRobot::SetVelocity(double v, double omega) {
  if (!std::isfinite(v) || !std::isfinite(omega)) {
    return InvalidArgument("ARCOS SetVelocity: velocities must be finite");
  }
  std::lock_guard lock(mutex_);
  if (!fault_.ok()) return fault_;
  if (!connected_) return FailedPrecondition("ARCOS robot is not connected");
  v = std::clamp(v, -options_.limits.max_v, options_.limits.max_v);
  omega = std::clamp(omega, -options_.limits.max_omega, options_.limits.max_omega);
  const int vel = static_cast<int>(std::lround(v * 1000.0));                   // mm/s
  const int rvel = static_cast<int>(std::lround(omega * 180.0 / std::numbers::pi));  // deg/s
  const WheelSpeeds w = WheelsFromUnicycle(v, omega, factors_.TrackMetres());
  const int left = static_cast<int>(std::lround(w.left * 1000.0 / factors_.vel2_divisor_mm_s));
  const int right = static_cast<int>(std::lround(w.right * 1000.0 / factors_.vel2_divisor_mm_s));

  Status s;
  if (CommStalled(last_send_, clock_.Now(), options_.comm_stall_ms)) {
    ++stats_.stall_zeroings;
    s = SendZeroVelocityLocked();
  }
  if (s.ok() && !motors_wanted_) {  // after Stop(): zero setpoint is already on the wire
    s = SendIntLocked(Command::kEnable, 1);
    if (s.ok()) motors_wanted_ = true;
  }
  const bool changed = options_.use_vel2 ? (left != vel2_left_ || right != vel2_right_)
                                         : (vel != vel_mm_s_ || rvel != rvel_deg_s_);
  vel_mm_s_ = vel;
  rvel_deg_s_ = rvel;
  vel2_left_ = std::clamp(left, -127, 127);
  vel2_right_ = std::clamp(right, -127, 127);
  // Unchanged setpoints are left to the refresh of the I/O thread (ARIA's state reflection).
  if (s.ok() && (changed || !sent_setpoint_valid_)) s = SendSetpointLocked();
  if (!s.ok()) {
    FaultLocked(s);
    return fault_;
  }
  return Status::Ok();
}

StatusOr<RobotState> ArcosRobot::Read() {
  std::lock_guard lock(mutex_);
  if (!fault_.ok()) return fault_;
  if (!connected_) return FailedPrecondition("ARCOS robot is not connected");
  return state_;
}

Status ArcosRobot::Stop() {
  std::lock_guard lock(mutex_);
  if (!transport_) return Status::Ok();  // nothing to stop: disconnected
  motors_wanted_ = false;
  Status s = SendStopLocked();
  if (!s.ok()) {
    FaultLocked(s);
    return s.WithContext("ARCOS stop not delivered");
  }
  return Status::Ok();
}

Status ArcosRobot::Disconnect() {
  Status result;
  {
    std::lock_guard lock(mutex_);
    if (!transport_) return Status::Ok();
    // ARCOS.md section 4.2 and pitfall 10: zero velocities, ENABLE 0, CLOSE.
    result = SendStopLocked();
    if (result.ok()) {
      auto close = EncodeInt(Command::kClose, 1);  // ARIA's form
      result = SendLocked(*close);
    }
    shutdown_ = true;
  }
  StopThread();
  std::lock_guard lock(mutex_);
  transport_.reset();
  connected_ = false;
  motors_wanted_ = false;
  return result.WithContext("ARCOS disconnect");
}

Status ArcosRobot::Reconnect() {
  (void)Disconnect();
  {
    std::lock_guard lock(mutex_);
    odometry_offset_ = state_.odometry;  // odometry continues from the last pose
  }
  return OpenAndHandshake();
}

void ArcosRobot::StopThread() {
  if (!io_thread_.joinable()) return;
  const uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
  io_thread_.join();
  uint64_t drained = 0;
  (void)!::read(wake_fd_, &drained, sizeof drained);
}

// ---------------------------------------------------------------------------------------------
// Connect sequence (caller thread; io_thread_ not running).

StatusOr<std::optional<Packet>> ArcosRobot::ReadPacketUntil(TimePoint deadline) {
  std::array<uint8_t, 512> buf{};
  for (;;) {
    if (auto pk = parser_.Next()) return std::optional<Packet>(std::move(*pk));
    if (MsBetween(clock_.Now(), deadline) <= 0) return std::optional<Packet>();
    // Wait on the clock, then read what is there (a hang-up reads as the link closing).
    pollfd p{transport_->fd(), POLLIN, 0};
    const int r = clock_.PollUntil({&p, 1}, deadline);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return IoError(transport_->Describe() + ": poll: " + std::strerror(errno));
    if (r == 0) continue;  // the deadline: checked above
    VMAP_ASSIGN_OR_RETURN(size_t n, transport_->Read(buf, 0));
    parser_.Feed(std::span<const uint8_t>(buf.data(), n));
  }
}

Status ArcosRobot::OpenAndHandshake() {
  StopThread();  // never running here; defensive
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<Transport> link, factory_());
  {
    std::lock_guard lock(mutex_);
    transport_ = std::move(link);
    fault_ = Status::Ok();
    shutdown_ = false;
    connected_ = false;
    motors_wanted_ = false;
    was_stalled_ = false;
    vel_mm_s_ = rvel_deg_s_ = vel2_left_ = vel2_right_ = 0;
  }
  parser_.Reset();
  auto fail = [&](const Status& s) {
    std::lock_guard lock(mutex_);
    if (transport_) {
      (void)SendStopLocked();
      (void)SendLocked(*EncodeInt(Command::kClose, 1));
    }
    transport_.reset();
    return s;
  };
  auto send = [&](const std::vector<uint8_t>& bytes) {
    std::lock_guard lock(mutex_);
    return SendLocked(bytes);
  };
  Status s = Sync();
  if (!s.ok()) {
    std::lock_guard lock(mutex_);
    transport_.reset();  // never opened: nothing to close
    return s;
  }
  auto factors = FactorsForSubclass(identity_.subclass);
  if (!factors.ok()) return fail(factors.status().WithContext(transport_->Describe()));
  {
    std::lock_guard lock(mutex_);
    factors_ = *factors;
  }
  odometry_.emplace(*factors);
  const std::string where = transport_->Describe();

  // OPEN (ARIA's int form, section 4.2), then zero velocities before anything else, then the
  // accelerations (they return to FLASH defaults on every connect).
  s = send(*EncodeInt(Command::kOpen, 1));
  if (s.ok()) {
    std::lock_guard lock(mutex_);
    s = SendZeroVelocityLocked();
    const auto& l = options_.limits;
    const int accel = static_cast<int>(std::lround(l.max_accel * 1000.0));   // mm/s^2
    const int decel = static_cast<int>(std::lround(l.max_decel * 1000.0));   // mm/s^2
    const int raccel = static_cast<int>(std::lround(l.max_omega_accel * 180.0 / std::numbers::pi));
    if (s.ok()) s = SendIntLocked(Command::kSetA, std::min(accel, 32767));
    if (s.ok()) s = SendIntLocked(Command::kSetA, -std::min(decel, 32767));
    if (s.ok()) s = SendIntLocked(Command::kSetRa, std::min(raccel, 32767));
    if (s.ok()) s = SendIntLocked(Command::kSetRa, -std::min(raccel, 32767));
  }
  if (s.ok() && transport_->is_serial() && options_.switch_baud) s = SwitchBaud();
  if (s.ok()) s = send(*EncodeInt(Command::kEnable, 1));
  if (!s.ok()) return fail(s.WithContext("ARCOS connect to " + where));

  // The first SIP sets the odometry baseline and proves the robot is open.
  const auto deadline = clock_.Now() + milliseconds(options_.first_sip_timeout_ms);
  for (;;) {
    auto pk = ReadPacketUntil(deadline);
    if (!pk.ok()) return fail(pk.status().WithContext("ARCOS connect, waiting for the first SIP"));
    if (!pk->has_value()) {
      return fail(IoError("ARCOS robot on " + where + " sent no SIP within " +
                          std::to_string(options_.first_sip_timeout_ms) + " ms after OPEN"));
    }
    if (!IsSip(**pk)) continue;  // e.g. a late CONFIGpac
    auto sip = DecodeSip(**pk);
    if (!sip.ok()) continue;  // a damaged SIP: wait for the next one
    std::lock_guard lock(mutex_);
    HandleSip(*sip, clock_.Now());
    if (!fault_.ok()) {
      transport_.reset();
      return fault_;
    }
    motors_wanted_ = true;
    connected_ = true;
    break;
  }
  io_thread_ = clock_.StartThread([this] { IoLoop(); });
  return Status::Ok();
}

Status ArcosRobot::Sync() {
  // ARCOS.md section 4.1: SYNC0, SYNC1, SYNC2, each only after the right echo; any error
  // restarts from SYNC0; SIPs mean the robot is still open from an earlier client: CLOSE first.
  const std::string where = transport_->Describe();
  auto send = [&](const std::vector<uint8_t>& bytes) {
    std::lock_guard lock(mutex_);
    return SendLocked(bytes);
  };
  // After our CLOSE a simulator closes the socket (section 5, CLOSE): open a new link.
  auto reopen = [&]() -> Status {
    VMAP_ASSIGN_OR_RETURN(std::unique_ptr<Transport> link, factory_());
    std::lock_guard lock(mutex_);
    transport_ = std::move(link);
    parser_.Reset();
    return Status::Ok();
  };
  int state = 0;
  int misses = 0;
  int closes = 0;
  std::string last_problem = "no reply";
  const auto give_up =
      clock_.Now() + milliseconds(options_.sync_reply_timeout_ms) * (options_.max_sync_misses + 2);
  for (;;) {
    if (misses >= options_.max_sync_misses || clock_.Now() >= give_up) {
      return IoError("no ARCOS handshake with " + where + " after " + std::to_string(misses) +
                     " unanswered SYNC packets (last: " + last_problem +
                     "); is the robot powered, the cable plugged, the baud rate right?");
    }
    VMAP_RETURN_IF_ERROR(send(EncodeNoArg(static_cast<Command>(state))));
    const auto deadline = clock_.Now() + milliseconds(options_.sync_reply_timeout_ms);
    bool restart = false;
    while (!restart) {
      auto pk = ReadPacketUntil(deadline);
      if (!pk.ok()) {
        if (closes > 0 && closes <= 3) {  // the peer hung up after our CLOSE
          VMAP_RETURN_IF_ERROR(reopen().WithContext("ARCOS reconnect after CLOSE"));
          state = 0;
          restart = true;
          continue;
        }
        return pk.status().WithContext("ARCOS handshake");
      }
      if (!pk->has_value()) {
        ++misses;
        last_problem = "no reply to SYNC" + std::to_string(state);
        state = 0;
        restart = true;
        if (misses == 2 && transport_->is_serial() && options_.close_at_other_bauds) {
          VMAP_RETURN_IF_ERROR(CloseAtOtherBauds());
        }
        continue;
      }
      const Packet& p = **pk;
      if (p.id == state && (state == 2 || p.data.empty())) {
        if (state < 2) {
          ++state;
          break;  // send the next SYNC
        }
        VMAP_ASSIGN_OR_RETURN(RobotIdentity id, DecodeSync2Reply(p));
        std::lock_guard lock(mutex_);
        identity_ = std::move(id);
        return Status::Ok();
      }
      if (IsSip(p) || p.id == kConfigPac) {
        if (++closes > 3) {
          return IoError("ARCOS robot on " + where + " keeps sending SIPs after 3 CLOSE commands");
        }
        last_problem = "robot was already open";
        VMAP_RETURN_IF_ERROR(send(*EncodeInt(Command::kClose, 1)));
        // Let the SIP stream die down (at most 500 ms), then start over.
        const auto drain_end = clock_.Now() + milliseconds(500);
        for (;;) {
          const auto quiet = std::min(drain_end, clock_.Now() + milliseconds(150));
          auto more = ReadPacketUntil(quiet);
          if (!more.ok() || !more->has_value() || clock_.Now() >= drain_end) break;
        }
        parser_.Reset();
        state = 0;
        restart = true;
        continue;
      }
      // Out of sequence (e.g. a late echo of a retried SYNC): restart from SYNC0.
      last_problem = "out-of-sequence reply ID " + std::to_string(p.id);
      state = 0;
      restart = true;
    }
  }
}

Status ArcosRobot::CloseAtOtherBauds() {
  // A robot left open at another rate by an earlier session's HOSTBAUD hears nothing we send at
  // ours: CLOSE it at each standard rate, then come back (ARIA's tryHarderToConnect, ARCOS.md
  // section 4.1). Garbage at the robot's real rate fails its checksum and is ignored.
  const int home = transport_->baud();
  for (int rate : {9600, 38400, 115200, 19200, 57600}) {
    if (rate == home) continue;
    VMAP_RETURN_IF_ERROR(transport_->SetBaud(rate));
    {
      std::lock_guard lock(mutex_);
      VMAP_RETURN_IF_ERROR(SendLocked(*EncodeInt(Command::kClose, 1)));
    }
    VMAP_RETURN_IF_ERROR(transport_->Drain());  // out at this rate before the next change
  }
  VMAP_RETURN_IF_ERROR(transport_->SetBaud(home));
  parser_.Reset();
  return Status::Ok();
}

Status ArcosRobot::SwitchBaud() {
  // ARCOS.md section 4.2 step 4, as ARIA does: CONFIG, and when AutoBaud == 2 HOSTBAUD, change
  // the local rate, PULSE; revert when nothing arrives within 900 ms.
  const int current = transport_->baud();
  const int target = options_.switch_to_baud;
  if (target <= current) return Status::Ok();
  auto send = [&](const std::vector<uint8_t>& bytes) {
    std::lock_guard lock(mutex_);
    return SendLocked(bytes);
  };
  VMAP_RETURN_IF_ERROR(send(*EncodeInt(Command::kConfig, 1)));
  const auto deadline = clock_.Now() + milliseconds(options_.config_timeout_ms);
  std::optional<ConfigPac> config;
  while (!config) {
    VMAP_ASSIGN_OR_RETURN(std::optional<Packet> pk, ReadPacketUntil(deadline));
    if (!pk) return Status::Ok();  // no CONFIGpac: stay at the current rate
    if (pk->id != kConfigPac) continue;
    auto c = DecodeConfigPac(*pk);
    if (!c.ok()) return Status::Ok();
    config = *c;
  }
  if (config->auto_baud != 2) return Status::Ok();
  VMAP_RETURN_IF_ERROR(send(*EncodeInt(Command::kHostBaud, HostBaudCode(target))));
  VMAP_RETURN_IF_ERROR(transport_->Drain());
  // The robot needs a moment to switch its UART (ARIA waits 10 ms each side). One bounded wait,
  // not a polling loop.
  clock_.SleepFor(milliseconds(10));
  VMAP_RETURN_IF_ERROR(transport_->SetBaud(target));
  clock_.SleepFor(milliseconds(10));
  parser_.Reset();
  VMAP_RETURN_IF_ERROR(send(EncodeNoArg(Command::kPulse)));
  VMAP_ASSIGN_OR_RETURN(std::optional<Packet> answer,
                        ReadPacketUntil(clock_.Now() + milliseconds(900)));
  if (answer) return Status::Ok();  // the robot talks at the new rate
  VMAP_RETURN_IF_ERROR(transport_->SetBaud(current));
  parser_.Reset();
  return send(EncodeNoArg(Command::kPulse));
}

// ---------------------------------------------------------------------------------------------
// I/O thread.

void ArcosRobot::HandleSip(const Sip& sip, TimePoint now) {
  last_sip_ = now;
  ++stats_.sips;
  const Pose2 p = odometry_->Update(sip);
  state_.time = std::chrono::duration<double>(now - epoch_).count();
  state_.odometry = Compose(odometry_offset_, p);
  ApplySipToState(sip, factors_, &state_);
  const bool stalled = sip.left_stall() || sip.right_stall();
  if (stalled && !was_stalled_ && transport_) {
    // A wheel stall: drop the setpoint so the robot does not push on (section 13, pitfall 7).
    ++stats_.stall_zeroings;
    Status s = SendZeroVelocityLocked();
    if (!s.ok()) FaultLocked(s);
  }
  was_stalled_ = stalled;
}

void ArcosRobot::IoLoop() {
  std::array<uint8_t, 512> buf{};
  int fd = -1;
  std::string where;
  {
    std::lock_guard lock(mutex_);
    fd = transport_->fd();  // transport_ is not replaced while this thread runs
    where = transport_->Describe();
  }
  for (;;) {
    TimePoint wake_at;
    {
      std::lock_guard lock(mutex_);
      if (shutdown_ || !fault_.ok()) return;
      const auto now = clock_.Now();
      const auto next = std::min(last_send_ + milliseconds(options_.refresh_ms),
                                 last_sip_ + milliseconds(options_.sip_timeout_ms));
      wake_at = std::clamp(next + milliseconds(1), now, now + milliseconds(1000));
    }
    pollfd fds[2] = {{wake_fd_, POLLIN, 0}, {fd, POLLIN, 0}};
    const int r = clock_.PollUntil(fds, wake_at);
    if (r < 0 && errno != EINTR) {
      std::lock_guard lock(mutex_);
      FaultLocked(IoError(std::string("poll: ") + std::strerror(errno)));
      return;
    }
    if (r > 0 && (fds[0].revents & POLLIN)) {
      uint64_t v = 0;
      (void)!::read(wake_fd_, &v, sizeof v);
    }
    Status read_status;
    if (r > 0 && fds[1].revents != 0) {
      auto n = transport_->Read(buf, 0);
      if (n.ok()) {
        parser_.Feed(std::span<const uint8_t>(buf.data(), *n));
      } else {
        read_status = n.status();
      }
    }
    std::vector<Sip> sips;
    while (auto pk = parser_.Next()) {
      if (!IsSip(*pk)) continue;  // CONFIGpac, IOpac, ...: not used while running
      auto sip = DecodeSip(*pk);
      if (sip.ok()) sips.push_back(std::move(*sip));
    }

    std::lock_guard lock(mutex_);
    if (shutdown_ || !fault_.ok()) return;
    const auto now = clock_.Now();
    stats_.bad_checksums = parser_.bad_checksums();
    stats_.skipped_bytes = parser_.skipped_bytes();
    for (const Sip& sip : sips) HandleSip(sip, now);
    if (!fault_.ok()) return;
    if (!read_status.ok()) {
      FaultLocked(read_status.WithContext("ARCOS robot link lost"));
      return;
    }
    const int64_t silent_ms = MsBetween(last_sip_, now);
    if (silent_ms >= options_.sip_timeout_ms) {
      FaultLocked(IoError("ARCOS robot on " + where + " sent no SIP for " +
                          std::to_string(silent_ms) + " ms: robot silent or link broken"));
      return;
    }
    if (MsBetween(last_send_, now) >= options_.refresh_ms) {
      Status s;
      if (CommStalled(last_send_, now, options_.comm_stall_ms)) {
        ++stats_.stall_zeroings;
        s = SendZeroVelocityLocked();  // the old setpoint is stale: drop it
      } else if (motors_wanted_) {
        s = SendSetpointLocked();
      } else {
        s = SendLocked(EncodeNoArg(Command::kPulse));
      }
      if (!s.ok()) {
        FaultLocked(s.WithContext("ARCOS keep-alive"));
        return;
      }
    }
  }
}

}  // namespace vmap::arcos
