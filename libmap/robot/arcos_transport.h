// Byte links to an ARCOS robot (../shared/ARCOS.md sections 4 and 11): a serial port in raw 8N1
// mode without flow control (the robot's HOST port, 9600 baud at connect, optionally switched
// to 38400 by HOSTBAUD), or a TCP connection carrying the same bytes (MobileSim/AMRISim on port
// 8101, serial-to-TCP bridges). Every wait is a poll() with a timeout; nothing blocks forever.
// Ownership: a Transport owns its file descriptor and closes it on destruction.
// Thread safety: one thread may Read while another Writes; everything else (SetBaud, Drain,
// destruction) needs exclusive access.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "libmap/core/status.h"

namespace vmap::arcos {

class Transport {
 public:
  virtual ~Transport() = default;

  // "serial /dev/ttyS0 @9600" or "tcp 127.0.0.1:8101".
  virtual std::string Describe() const = 0;
  // The descriptor, for poll() by the owner. Valid for the lifetime of the Transport.
  virtual int fd() const = 0;
  virtual bool is_serial() const = 0;

  // Writes all bytes, waiting at most timeout_ms (milliseconds) for the link to take them.
  virtual Status Write(std::span<const uint8_t> bytes, int timeout_ms) = 0;
  // Waits at most timeout_ms for bytes and returns how many were read into `buffer`; 0 on
  // timeout. IoError when the peer closed the link (TCP end of stream, serial hang-up) or on any
  // other error.
  virtual StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) = 0;

  // Serial only: current line speed (0 for TCP), and a switch to another standard rate.
  virtual int baud() const = 0;
  virtual Status SetBaud(int baud) = 0;  // NotSupported on TCP
  // Serial only: waits until written bytes have left the port (before a baud change). No-op on
  // TCP.
  virtual Status Drain() = 0;
};

// Opens `path` (e.g. /dev/ttyS0, /dev/ttyUSB0, a pseudo-terminal) raw 8N1, no flow control,
// at `baud` (9600, 19200, 38400, 57600 or 115200), takes an advisory exclusive lock on it so a
// second vmap process cannot talk to the same robot, and flushes stale input.
StatusOr<std::unique_ptr<Transport>> OpenSerial(const std::string& path, int baud);

// Connects to host:port (name or numeric address) within timeout_ms, with TCP_NODELAY.
StatusOr<std::unique_ptr<Transport>> ConnectTcp(const std::string& host, int port,
                                                int timeout_ms);

}  // namespace vmap::arcos
