#include "libmap/robot/arcos_transport.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace vmap::arcos {
namespace {

using Clock = std::chrono::steady_clock;

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

// The peer went away: a reset (it closed with our bytes still unread, or its host dropped the
// link) or a write into a link it has already closed. Both mean the robot closed the link, as an
// end of stream does: which of a reset and an end of stream a read gets depends only on whether
// the robot had read everything we sent before it closed.
bool PeerClosed(int err) { return err == ECONNRESET || err == EPIPE; }

std::string ClosedByPeer(const std::string& description, int err) {
  return description + ": connection closed by the robot (" + std::strerror(err) + ")";
}

int RemainingMs(Clock::time_point deadline) {
  const auto left =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left > 0 ? static_cast<int>(left) : 0;
}

bool BaudConstant(int baud, speed_t* out) {
  switch (baud) {
    case 9600: *out = B9600; return true;
    case 19200: *out = B19200; return true;
    case 38400: *out = B38400; return true;
    case 57600: *out = B57600; return true;
    case 115200: *out = B115200; return true;
    default: return false;
  }
}

// Shared by serial and TCP: a non-blocking descriptor driven by poll().
class FdTransport : public Transport {
 public:
  FdTransport(int fd, std::string description) : fd_(fd), description_(std::move(description)) {}
  ~FdTransport() override {
    if (fd_ >= 0) ::close(fd_);
  }
  FdTransport(const FdTransport&) = delete;
  FdTransport& operator=(const FdTransport&) = delete;

  std::string Describe() const override { return description_; }
  int fd() const override { return fd_; }

  Status Write(std::span<const uint8_t> bytes, int timeout_ms) override {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = RawWrite(bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += static_cast<size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && PeerClosed(errno)) return IoError(ClosedByPeer(description_, errno));
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        return IoError(Errno("write to " + description_));
      }
      // The link is full: wait for room, bounded by the deadline.
      pollfd p{fd_, POLLOUT, 0};
      const int left = RemainingMs(deadline);
      const int r = ::poll(&p, 1, left);
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) return IoError(Errno("poll on " + description_));
      if (r == 0) {
        return IoError("write to " + description_ + " timed out after " +
                       std::to_string(timeout_ms) + " ms");
      }
      if ((p.revents & (POLLERR | POLLHUP | POLLNVAL)) && !(p.revents & POLLOUT)) {
        return IoError(description_ + ": connection closed");
      }
    }
    return Status::Ok();
  }

  StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) override {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, RemainingMs(deadline));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) return IoError(Errno("poll on " + description_));
      if (r == 0) return size_t{0};
      const ssize_t n = ::read(fd_, buffer.data(), buffer.size());
      if (n > 0) return static_cast<size_t>(n);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (RemainingMs(deadline) == 0) return size_t{0};
        continue;
      }
      // n == 0 after POLLIN is end of stream (TCP) or hang-up (tty); EIO is a pty hang-up.
      if (n == 0 || errno == EIO) return IoError(description_ + ": connection closed by the robot");
      if (PeerClosed(errno)) return IoError(ClosedByPeer(description_, errno));
      return IoError(Errno("read from " + description_));
    }
  }

 protected:
  virtual ssize_t RawWrite(const uint8_t* data, size_t n) { return ::write(fd_, data, n); }

  int fd_;
  std::string description_;
};

class SerialTransport final : public FdTransport {
 public:
  SerialTransport(int fd, std::string path, int baud)
      : FdTransport(fd, ""), path_(std::move(path)), baud_(baud) {
    UpdateDescription();
  }
  bool is_serial() const override { return true; }
  int baud() const override { return baud_; }

  Status SetBaud(int baud) override {
    speed_t speed;
    if (!BaudConstant(baud, &speed)) {
      return InvalidArgument("unsupported serial baud rate " + std::to_string(baud));
    }
    termios tio{};
    if (::tcgetattr(fd_, &tio) != 0) return IoError(Errno("tcgetattr " + path_));
    if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0) {
      return IoError(Errno("cfsetspeed " + path_));
    }
    if (::tcsetattr(fd_, TCSANOW, &tio) != 0) return IoError(Errno("tcsetattr " + path_));
    baud_ = baud;
    UpdateDescription();
    return Status::Ok();
  }

  Status Drain() override {
    if (::tcdrain(fd_) != 0) return IoError(Errno("tcdrain " + path_));
    return Status::Ok();
  }

 private:
  void UpdateDescription() { description_ = "serial " + path_ + " @" + std::to_string(baud_); }
  std::string path_;
  int baud_;
};

class TcpTransport final : public FdTransport {
 public:
  using FdTransport::FdTransport;
  bool is_serial() const override { return false; }
  int baud() const override { return 0; }
  Status SetBaud(int) override { return NotSupported("a TCP link has no baud rate"); }
  Status Drain() override { return Status::Ok(); }

 protected:
  // MSG_NOSIGNAL: a dropped peer must give EPIPE, not kill the process with SIGPIPE.
  ssize_t RawWrite(const uint8_t* data, size_t n) override {
    return ::send(fd_, data, n, MSG_NOSIGNAL);
  }
};

}  // namespace

StatusOr<std::unique_ptr<Transport>> OpenSerial(const std::string& path, int baud) {
  speed_t speed;
  if (!BaudConstant(baud, &speed)) {
    return InvalidArgument("unsupported serial baud rate " + std::to_string(baud) +
                           " (9600, 19200, 38400, 57600 or 115200)");
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return IoError(Errno("cannot open serial port " + path));
  auto transport = std::make_unique<SerialTransport>(fd, path, baud);  // owns fd from here
  if (!::isatty(fd)) return InvalidArgument(path + " is not a serial port (not a tty)");
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    return IoError(Errno("serial port " + path + " is in use by another process"));
  }
  // Raw 8N1, no flow control, VMIN = VTIME = 0 (ARCOS.md section 4, as ARIA and P2OS do).
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) return IoError(Errno("tcgetattr " + path));
  ::cfmakeraw(&tio);
  tio.c_cflag &= ~(PARENB | CSTOPB | CSIZE | CRTSCTS);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  tio.c_iflag &= ~(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0) {
    return IoError(Errno("cfsetspeed " + path));
  }
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) return IoError(Errno("tcsetattr " + path));
  ::tcflush(fd, TCIOFLUSH);
  return std::unique_ptr<Transport>(std::move(transport));
}

StatusOr<std::unique_ptr<Transport>> ConnectTcp(const std::string& host, int port,
                                                int timeout_ms) {
  const std::string where = host + ":" + std::to_string(port);
  if (port <= 0 || port > 65535) return InvalidArgument("bad TCP port in " + where);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* list = nullptr;
  const int gai = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &list);
  if (gai != 0) return IoError("cannot resolve " + where + ": " + ::gai_strerror(gai));
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  std::string last_error = "no address";
  for (addrinfo* ai = list; ai != nullptr; ai = ai->ai_next) {
    const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC,
                            ai->ai_protocol);
    if (fd < 0) {
      last_error = std::strerror(errno);
      continue;
    }
    auto transport = std::make_unique<TcpTransport>(fd, "tcp " + where);  // owns fd
    int rc = ::connect(fd, ai->ai_addr, ai->ai_addrlen);
    if (rc != 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      do {
        rc = ::poll(&p, 1, RemainingMs(deadline));
      } while (rc < 0 && errno == EINTR);
      if (rc == 0) {
        last_error = "timed out after " + std::to_string(timeout_ms) + " ms";
        continue;
      }
      int err = 0;
      socklen_t len = sizeof err;
      if (rc < 0 || ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) != 0) err = errno;
      rc = err == 0 ? 0 : -1;
      errno = err;
    }
    if (rc != 0) {
      last_error = std::strerror(errno);
      continue;
    }
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ::freeaddrinfo(list);
    return std::unique_ptr<Transport>(std::move(transport));
  }
  ::freeaddrinfo(list);
  return IoError("cannot connect to " + where + ": " + last_error);
}

}  // namespace vmap::arcos
