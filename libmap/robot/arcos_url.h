// Robot URLs for the ARCOS driver (issue 7): `arcos:/dev/ttyS0[@BAUD]` (serial, 9600 baud unless
// given) and `arcos-tcp:HOST:PORT` (MobileSim/AMRISim on 8101, serial-to-TCP bridges).
// The `sim` and `none` kinds belong to the caller (navd), which hands the ARCOS ones to
// OpenArcosRobot. Pure parsing is thread safe; OpenArcosRobot connects (blocking, bounded by the
// handshake timeouts of the options).
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "libmap/core/status.h"
#include "libmap/robot/arcos_robot.h"
#include "libmap/robot/robot.h"

namespace vmap::arcos {

struct ArcosUrl {
  enum class Kind { kSerial, kTcp };
  Kind kind = Kind::kSerial;
  std::string path;  // serial device
  int baud = 9600;   // serial connect rate (ARIA connects at 9600, ARCOS.md section 4)
  std::string host;  // TCP
  int port = 0;      // TCP
};

// True when `url` starts with "arcos:" or "arcos-tcp:".
bool IsArcosUrl(std::string_view url);
// InvalidArgument with the expected forms when `url` is malformed.
StatusOr<ArcosUrl> ParseArcosUrl(std::string_view url);
// A factory that opens the link of `url` (TCP connect timeout: tcp_timeout_ms).
TransportFactory MakeTransportFactory(const ArcosUrl& url, int tcp_timeout_ms = 2000);
// Parses `url` and connects a Pioneer through it.
StatusOr<std::unique_ptr<Robot>> OpenArcosRobot(std::string_view url,
                                                const ArcosOptions& options = {});

}  // namespace vmap::arcos
