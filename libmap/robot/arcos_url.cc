#include "libmap/robot/arcos_url.h"

#include <charconv>

namespace vmap::arcos {
namespace {

constexpr std::string_view kSerialScheme = "arcos:";
constexpr std::string_view kTcpScheme = "arcos-tcp:";

Status Malformed(std::string_view url, const std::string& why) {
  return InvalidArgument("bad robot URL \"" + std::string(url) + "\": " + why +
                         " (expected arcos:/dev/ttyS0[@9600] or arcos-tcp:HOST:PORT)");
}

bool ParseInt(std::string_view text, int* out) {
  if (text.empty()) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return ec == std::errc() && ptr == text.data() + text.size();
}

}  // namespace

bool IsArcosUrl(std::string_view url) {
  return url.starts_with(kSerialScheme) || url.starts_with(kTcpScheme);
}

StatusOr<ArcosUrl> ParseArcosUrl(std::string_view url) {
  ArcosUrl out;
  if (url.starts_with(kTcpScheme)) {
    out.kind = ArcosUrl::Kind::kTcp;
    const std::string_view rest = url.substr(kTcpScheme.size());
    const size_t colon = rest.rfind(':');
    if (colon == std::string_view::npos) return Malformed(url, "no port");
    std::string_view host = rest.substr(0, colon);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {  // [::1]
      host = host.substr(1, host.size() - 2);
    }
    if (host.empty()) return Malformed(url, "no host");
    if (!ParseInt(rest.substr(colon + 1), &out.port) || out.port <= 0 || out.port > 65535) {
      return Malformed(url, "port must be 1..65535");
    }
    out.host = std::string(host);
    return out;
  }
  if (url.starts_with(kSerialScheme)) {
    out.kind = ArcosUrl::Kind::kSerial;
    std::string_view rest = url.substr(kSerialScheme.size());
    const size_t at = rest.rfind('@');
    if (at != std::string_view::npos) {
      if (!ParseInt(rest.substr(at + 1), &out.baud) || HostBaudCode(out.baud) < 0) {
        return Malformed(url, "baud must be 9600, 19200, 38400, 57600 or 115200");
      }
      rest = rest.substr(0, at);
    }
    if (rest.empty()) return Malformed(url, "no serial device");
    out.path = std::string(rest);
    return out;
  }
  return Malformed(url, "unknown scheme");
}

TransportFactory MakeTransportFactory(const ArcosUrl& url, int tcp_timeout_ms) {
  if (url.kind == ArcosUrl::Kind::kTcp) {
    return [host = url.host, port = url.port, tcp_timeout_ms] {
      return ConnectTcp(host, port, tcp_timeout_ms);
    };
  }
  return [path = url.path, baud = url.baud] { return OpenSerial(path, baud); };
}

StatusOr<std::unique_ptr<Robot>> OpenArcosRobot(std::string_view url,
                                                const ArcosOptions& options) {
  VMAP_ASSIGN_OR_RETURN(ArcosUrl parsed, ParseArcosUrl(url));
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<ArcosRobot> robot,
                        ArcosRobot::Connect(MakeTransportFactory(parsed), options));
  return std::unique_ptr<Robot>(std::move(robot));
}

}  // namespace vmap::arcos
