// Test helper: a fake Pioneer running ARCOS in a thread of the test, on a pseudo-terminal or on
// a loopback TCP socket (127.0.0.1, ephemeral port). It answers the handshake like ARCOS (echoes
// SYNC0/SYNC1 in wait mode, names itself on SYNC2, streams SIPs after OPEN), integrates the
// commanded VEL/RVEL/VEL2 into its 15-bit odometry counters, records every packet it receives
// with its arrival time, and can inject garbage and bad checksums, go silent or drop the link.
// Every wait is a poll() with a timeout on FakeConfig::clock (the SIP period, arrival times),
// so a test can run the fake and the driver on one ManualClock; the thread exits on Stop() or
// after 30 s of real time at most.
// Thread safety: all public methods may be called from the test thread while the fake runs.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "libmap/core/clock.h"
#include "libmap/robot/arcos_packet.h"
#include "libmap/robot/arcos_robot.h"

namespace vmap::arcos::testing {

struct FakeConfig {
  std::string name = "FakeBot";
  std::string klass = "Pioneer";
  std::string subclass = "p3dx";  // DistConvFactor 0.485
  bool start_open = false;     // already OPEN from an earlier client: answers with SIPs
  bool answer_sync = true;     // false: a dead robot that never answers
  bool close_socket_on_close = false;  // as AMRISim does on CLOSE (TCP only)
  // Junk bytes before every handshake reply, junk and a corrupted SIP before every SIP.
  bool inject_garbage = false;
  int sip_period_ms = 50;
  int auto_baud = 2;           // CONFIGpac AutoBaud
  uint16_t start_x_raw = 32600;  // close to the 15-bit wrap
  int sonar3_mm = 1234;        // range of front disc 3; the others report 5000
  TimeSource* clock = nullptr;  // not owned, outlives the fake; null: the machine's clock
};

class FakeRobot {
 public:
  enum class Link { kPty, kTcp };
  struct Received {
    TimeSource::TimePoint when;  // on FakeConfig::clock
    int session = 0;  // TCP connection number (1-based); always 1 on a pty
    Packet packet;
  };

  FakeRobot(Link link, FakeConfig config);
  ~FakeRobot();  // Stop()
  FakeRobot(const FakeRobot&) = delete;
  FakeRobot& operator=(const FakeRobot&) = delete;

  bool ok() const { return setup_error_.empty(); }
  const std::string& setup_error() const { return setup_error_; }
  // The robot URL and a transport factory for the driver.
  std::string url() const;
  TransportFactory factory() const;

  void Stop();
  void GoSilent();                    // stop sending anything, keep reading
  void DropConnection();              // close the link (pty master or TCP socket)
  void SetStallBits(uint16_t bits);   // STALL_AND_BUMPERS of the next SIPs

  std::vector<Received> received() const;
  // Waits until the last packet received is CLOSE, at most timeout_ms; false if it never came.
  // A driver's Disconnect() returns once CLOSE is written, before this thread has read it.
  bool WaitForClose(int timeout_ms) const;
  TimeSource::TimePoint last_sip_sent() const;  // on FakeConfig::clock
  double x_mm() const;  // the fake's own odometry, mm in its frame
  int sessions() const;

 private:
  void Run();
  void HandlePacket(const Packet& p);   // requires mutex_
  void SendSip();                       // requires mutex_
  void SendBytes(const std::vector<uint8_t>& bytes);  // requires mutex_
  void CloseClient();                   // requires mutex_

  const Link link_;
  const FakeConfig config_;
  TimeSource& clock_;
  std::string setup_error_;
  std::string pty_path_;
  int port_ = 0;
  int listen_fd_ = -1;
  int pty_slave_fd_ = -1;  // kept open so the driver's close does not hang the master up
  int wake_fd_ = -1;
  std::thread thread_;

  // mutex_ guards everything below (the fake thread and the test thread both touch it).
  mutable std::mutex mutex_;
  int client_fd_ = -1;     // pty master, or the accepted TCP socket
  bool stop_ = false;
  bool silent_ = false;
  bool drop_ = false;
  int sessions_ = 0;
  bool synced_ = false;
  bool open_ = false;
  bool motors_ = false;
  int vel_ = 0, rvel_ = 0;  // mm/s, deg/s
  double x_mm_ = 0, y_mm_ = 0, th_deg_ = 0;
  uint16_t stall_bits_ = 0;
  TimeSource::TimePoint last_sip_{};
  TimeSource::TimePoint next_sip_{};
  PacketParser parser_;
  std::vector<Received> received_;
};

// Binds TCP socket fd to an ephemeral port of the loopback interface (127.0.0.1, nothing
// reachable from outside) and returns the port, -1 on failure (errno says why).
int BindLoopback(int fd);

}  // namespace vmap::arcos::testing
