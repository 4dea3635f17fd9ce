#include "libmap/robot/arcos_fake_robot_test_util.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <numbers>

namespace vmap::arcos::testing {
namespace {

using std::chrono::milliseconds;

void PutU16(std::vector<uint8_t>* d, int v) {
  d->push_back(static_cast<uint8_t>(v & 0xFF));
  d->push_back(static_cast<uint8_t>((v >> 8) & 0xFF));
}

void PutStr(std::vector<uint8_t>* d, const std::string& s) {
  for (char c : s) d->push_back(static_cast<uint8_t>(c));
  d->push_back(0);
}

void MakeRaw(int fd) {
  termios tio{};
  if (::tcgetattr(fd, &tio) == 0) {
    ::cfmakeraw(&tio);
    ::tcsetattr(fd, TCSANOW, &tio);
  }
}

}  // namespace

int BindLoopback(int fd) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return -1;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return -1;
  return ntohs(addr.sin_port);
}

FakeRobot::FakeRobot(Link link, FakeConfig config)
    : link_(link), config_(std::move(config)), clock_(ClockOrSteady(config_.clock)) {
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (link_ == Link::kPty) {
    const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    char name[128] = {};
    if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0 ||
        ::ptsname_r(master, name, sizeof name) != 0) {
      setup_error_ = std::string("pseudo-terminal: ") + std::strerror(errno);
      if (master >= 0) ::close(master);
      return;
    }
    pty_path_ = name;
    pty_slave_fd_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (pty_slave_fd_ >= 0) MakeRaw(pty_slave_fd_);
    MakeRaw(master);
    client_fd_ = master;
    sessions_ = 1;
  } else {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    const int port = listen_fd_ < 0 ? -1 : BindLoopback(listen_fd_);
    if (port < 0 || ::listen(listen_fd_, 4)) {
      setup_error_ = std::string("loopback socket: ") + std::strerror(errno);
      return;
    }
    port_ = port;
  }
  x_mm_ = config_.start_x_raw * (config_.subclass == "p3dx" ? 0.485 : 1.0);  // raw start, mm
  if (config_.start_open) {
    synced_ = true;
    open_ = true;
    motors_ = true;
  }
  thread_ = clock_.StartThread([this] { Run(); });
}

FakeRobot::~FakeRobot() {
  Stop();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (pty_slave_fd_ >= 0) ::close(pty_slave_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

std::string FakeRobot::url() const {
  if (link_ == Link::kPty) return "arcos:" + pty_path_;
  return "arcos-tcp:127.0.0.1:" + std::to_string(port_);
}

TransportFactory FakeRobot::factory() const {
  if (link_ == Link::kPty) {
    return [path = pty_path_] { return OpenSerial(path, 9600); };
  }
  return [port = port_] { return ConnectTcp("127.0.0.1", port, 1000); };
}

void FakeRobot::Stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  const uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  CloseClient();
}

void FakeRobot::GoSilent() {
  std::lock_guard lock(mutex_);
  silent_ = true;
}

void FakeRobot::DropConnection() {
  {
    std::lock_guard lock(mutex_);
    drop_ = true;
  }
  const uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
}

void FakeRobot::SetStallBits(uint16_t bits) {
  std::lock_guard lock(mutex_);
  stall_bits_ = bits;
}

std::vector<FakeRobot::Received> FakeRobot::received() const {
  std::lock_guard lock(mutex_);
  return received_;
}

bool FakeRobot::WaitForClose(int timeout_ms) const {
  // Real time: the callers (navd's end-to-end tests) run the fake on the machine's clock.
  using Real = std::chrono::steady_clock;
  const auto until = Real::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (!received_.empty() && received_.back().packet.id == static_cast<uint8_t>(Command::kClose))
        return true;
    }
    if (Real::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

TimeSource::TimePoint FakeRobot::last_sip_sent() const {
  std::lock_guard lock(mutex_);
  return last_sip_;
}

double FakeRobot::x_mm() const {
  std::lock_guard lock(mutex_);
  return x_mm_;
}

int FakeRobot::sessions() const {
  std::lock_guard lock(mutex_);
  return sessions_;
}

void FakeRobot::CloseClient() {
  if (client_fd_ >= 0) ::close(client_fd_);
  client_fd_ = -1;
}

void FakeRobot::SendBytes(const std::vector<uint8_t>& bytes) {
  if (client_fd_ < 0) return;
  size_t done = 0;
  for (int tries = 0; done < bytes.size() && tries < 100; ++tries) {
    const ssize_t n = link_ == Link::kTcp
                          ? ::send(client_fd_, bytes.data() + done, bytes.size() - done,
                                   MSG_NOSIGNAL)
                          : ::write(client_fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<size_t>(n);
    } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{client_fd_, POLLOUT, 0};
      ::poll(&p, 1, 10);
    } else {
      return;  // peer gone
    }
  }
}

void FakeRobot::SendSip() {
  // Motion model: the commanded velocities, applied at once (ARCOS.md section 7 layout).
  const double dt = config_.sip_period_ms / 1000.0;
  if (motors_) {
    th_deg_ += rvel_ * dt;
    x_mm_ += vel_ * std::cos(th_deg_ * std::numbers::pi / 180) * dt;
    y_mm_ += vel_ * std::sin(th_deg_ * std::numbers::pi / 180) * dt;
  }
  const double dist_conv = config_.subclass == "p3dx" ? 0.485 : 1.0;
  Packet sip;
  sip.id = motors_ && (vel_ != 0 || rvel_ != 0) ? kSipMoving : kSipStopped;
  auto& d = sip.data;
  PutU16(&d, static_cast<int>(std::lround(x_mm_ / dist_conv)) & 0x7FFF);
  PutU16(&d, static_cast<int>(std::lround(y_mm_ / dist_conv)) & 0x7FFF);
  const int th_units = static_cast<int>(std::lround(th_deg_ / 360.0 * 4096));
  PutU16(&d, ((th_units % 4096) + 4096 + 2048) % 4096 - 2048);
  const int half_track_rvel = static_cast<int>(std::lround(rvel_ * std::numbers::pi / 180 /
                                                           0.0056));  // (R - L) / 2
  PutU16(&d, motors_ ? vel_ - half_track_rvel : 0);
  PutU16(&d, motors_ ? vel_ + half_track_rvel : 0);
  d.push_back(130);  // 13.0 V
  PutU16(&d, stall_bits_);
  PutU16(&d, 0);  // control
  PutU16(&d, (motors_ ? 0x0001 : 0) | 0x001E);
  d.push_back(0);  // compass
  d.push_back(8);  // front discs 0..7
  for (int i = 0; i < 8; ++i) {
    d.push_back(static_cast<uint8_t>(i));
    PutU16(&d, i == 3 ? config_.sonar3_mm : 5000);
  }
  d.insert(d.end(), {0, 0, 0, 0xFF, 0xFF});  // grip, anport, analog, digin, digout
  PutU16(&d, 131);                            // battery x10: 13.1 V
  d.push_back(0);                             // charge state
  PutU16(&d, motors_ ? rvel_ * 10 : 0);       // ROTVEL, 0.1 deg/s
  PutU16(&d, 0);                              // fault flags
  PutU16(&d, 0);                              // lat vel
  d.push_back(0x81);                          // temperature -127
  d.push_back(0);                             // state of charge
  std::vector<uint8_t> bytes = *Frame(sip);
  if (config_.inject_garbage) {
    std::vector<uint8_t> junk = {0x00, 0xFA, 0x13, 0xFB, 0xFA, 0xFA, 0xFB, 0x02, 0x77};
    std::vector<uint8_t> bad = bytes;
    bad[bad.size() - 1] ^= 0x5A;  // bad checksum
    junk.insert(junk.end(), bad.begin(), bad.end());
    junk.insert(junk.end(), bytes.begin(), bytes.end());
    bytes = std::move(junk);
  }
  SendBytes(bytes);
  last_sip_ = clock_.Now();
}

void FakeRobot::HandlePacket(const Packet& p) {
  received_.push_back({clock_.Now(), sessions_, p});
  auto arg = [&]() -> int {
    auto v = DecodeIntArgument(p.data);
    return v.ok() ? *v : 0;
  };
  if (!open_) {
    if (!config_.answer_sync) return;
    if (p.id <= 2 && p.data.empty() && !(synced_ && p.id == 1)) {
      if (config_.inject_garbage) SendBytes({0xFA, 0x00, 0xFB, 0xFA, 0xFB, 0x07, 0x01, 0x55});
      if (p.id == 2) {  // SYNC2: name, class, subclass
        Packet reply{2, {}};
        PutStr(&reply.data, config_.name);
        PutStr(&reply.data, config_.klass);
        PutStr(&reply.data, config_.subclass);
        SendBytes(*Frame(reply));
        synced_ = true;
      } else {
        SendBytes(*Frame(p));  // wait mode: echo verbatim
        synced_ = false;
      }
      return;
    }
    if (synced_ && p.id == 1) {  // OPEN, either form
      open_ = true;
      motors_ = false;  // a real robot starts with motors disabled
      vel_ = rvel_ = 0;
      next_sip_ = clock_.Now();
    }
    return;
  }
  switch (p.id) {
    case 2:  // CLOSE
      open_ = false;
      synced_ = false;
      motors_ = false;
      if (config_.close_socket_on_close && link_ == Link::kTcp) CloseClient();
      break;
    case 4: motors_ = arg() != 0; break;
    case 11: vel_ = arg(); break;
    case 21: rvel_ = arg(); break;
    case 32: {  // VEL2: high byte left, low byte right, 20 mm/s units
      const auto packed = static_cast<uint16_t>(arg());
      const int left = static_cast<int8_t>(packed >> 8) * 20;
      const int right = static_cast<int8_t>(packed & 0xFF) * 20;
      vel_ = (left + right) / 2;
      rvel_ = static_cast<int>(std::lround((right - left) / 2.0 * 0.0056 * 180 / std::numbers::pi));
      break;
    }
    case 18: {  // CONFIG: a CONFIGpac in the order of ARCOS.md section 8
      Packet c{kConfigPac, {}};
      auto& d = c.data;
      PutStr(&d, config_.klass);
      PutStr(&d, config_.subclass);
      PutStr(&d, "FAKE");
      d.push_back(0);
      for (int v : {360, 2200, 300, 300, 400}) PutU16(&d, v);
      PutStr(&d, config_.name);
      d.insert(d.end(), {100, 0, 0});
      PutU16(&d, 0);
      PutU16(&d, 1);
      d.push_back(0);
      PutU16(&d, 110);
      PutU16(&d, 16570);
      PutU16(&d, 2000);
      d.push_back(0);
      for (int i = 0; i < 4; ++i) PutU16(&d, 0);
      for (int v : {150, 3000, 100, 100, 0, 0, 0, 300, 300, 0, 0, 0}) PutU16(&d, v);
      d.insert(d.end(), {0, 0, 0, 0, static_cast<uint8_t>(config_.auto_baud), 0});
      PutU16(&d, 0);
      d.insert(d.end(), {0, 0});
      PutU16(&d, 0);
      PutU16(&d, 0);
      PutStr(&d, "F.1");
      SendBytes(*Frame(c));
      break;
    }
    default: break;  // PULSE, SETA, SETRA, HOSTBAUD, ...: recorded only
  }
}

void FakeRobot::Run() {
  // Real time: never outlive a test, whatever its clock does.
  const auto end_of_life = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  std::vector<uint8_t> buf(1024);
  for (;;) {
    int fd = -1;
    TimeSource::TimePoint wake_at = clock_.Now() + milliseconds(20);
    {
      std::lock_guard lock(mutex_);
      if (stop_ || std::chrono::steady_clock::now() > end_of_life) return;
      if (drop_) {
        drop_ = false;
        CloseClient();
        open_ = synced_ = motors_ = false;
      }
      fd = client_fd_;
      if (fd >= 0 && open_ && !silent_) wake_at = std::min(wake_at, next_sip_);
    }
    const bool accepting = fd < 0 && link_ == Link::kTcp;
    pollfd fds[2] = {{wake_fd_, POLLIN, 0}, {accepting ? listen_fd_ : fd, POLLIN, 0}};
    const int r = clock_.PollUntil({fds, fds[1].fd >= 0 ? size_t{2} : size_t{1}}, wake_at);
    if (r > 0 && (fds[0].revents & POLLIN)) {
      uint64_t v;
      (void)!::read(wake_fd_, &v, sizeof v);
    }
    std::lock_guard lock(mutex_);
    if (accepting) {
      if (r > 0 && (fds[1].revents & POLLIN)) {
        const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (c >= 0) {
          // Every packet leaves at once, as from a robot's serial line: Nagle would hold one
          // back until the driver's delayed ACK (40 ms of real time, however the clock runs).
          const int one = 1;
          (void)::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          client_fd_ = c;
          ++sessions_;
          parser_.Reset();
          open_ = config_.start_open && sessions_ == 1;
          synced_ = open_;
          motors_ = open_;
          next_sip_ = clock_.Now();
        }
      }
      continue;
    }
    if (client_fd_ >= 0 && r > 0 && fds[1].fd == client_fd_ && (fds[1].revents & POLLIN)) {
      const ssize_t n = ::read(client_fd_, buf.data(), buf.size());
      if (n > 0) {
        parser_.Feed(std::span<const uint8_t>(buf.data(), static_cast<size_t>(n)));
        while (auto pk = parser_.Next()) HandlePacket(*pk);
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        if (link_ == Link::kTcp) CloseClient();  // the driver hung up
      }
    } else if (client_fd_ >= 0 && r > 0 && (fds[1].revents & (POLLHUP | POLLERR)) &&
               link_ == Link::kTcp) {
      CloseClient();
    }
    if (client_fd_ >= 0 && open_ && !silent_ && clock_.Now() >= next_sip_) {
      SendSip();
      next_sip_ += milliseconds(config_.sip_period_ms);
      if (next_sip_ < clock_.Now()) next_sip_ = clock_.Now() + milliseconds(config_.sip_period_ms);
    }
  }
}

}  // namespace vmap::arcos::testing
