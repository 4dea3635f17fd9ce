#include "libmap/daemon/teleop.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <optional>

namespace vmap {

std::vector<TeleopKey> KeyDecoder::Feed(std::string_view bytes) {
  std::vector<TeleopKey> keys;
  for (const char ch : bytes) {
    if (!pending_.empty()) {
      pending_ += ch;
      // ESC [ X or ESC O X (application cursor mode).
      if (pending_.size() == 2 && ch != '[' && ch != 'O') {
        pending_.clear();
      } else if (pending_.size() == 3) {
        switch (ch) {
          case 'A':
            keys.push_back(TeleopKey::kUp);
            break;
          case 'B':
            keys.push_back(TeleopKey::kDown);
            break;
          case 'C':
            keys.push_back(TeleopKey::kRight);
            break;
          case 'D':
            keys.push_back(TeleopKey::kLeft);
            break;
          default:
            break;
        }
        pending_.clear();
      }
      continue;
    }
    switch (ch) {
      case '\x1b':
        pending_ = ch;
        break;
      case 'w':
      case 'W':
        keys.push_back(TeleopKey::kUp);
        break;
      case 's':
      case 'S':
        keys.push_back(TeleopKey::kDown);
        break;
      case 'a':
      case 'A':
        keys.push_back(TeleopKey::kLeft);
        break;
      case 'd':
      case 'D':
        keys.push_back(TeleopKey::kRight);
        break;
      case ' ':
        keys.push_back(TeleopKey::kHalt);
        break;
      case 'q':
      case 'Q':
        keys.push_back(TeleopKey::kQuit);
        break;
      default:
        break;
    }
  }
  return keys;
}

std::optional<TeleopEvent> DecodeJoystickEvent(const uint8_t b[8]) {
  const int16_t value = static_cast<int16_t>(b[4] | (b[5] << 8));
  const uint8_t type = b[6] & 0x7F;  // 0x80: initial state
  TeleopEvent e;
  e.number = b[7];
  e.value = value;
  if (type == 0x01) {
    e.kind = TeleopEvent::Kind::kButton;
  } else if (type == 0x02) {
    e.kind = TeleopEvent::Kind::kAxis;
  } else {
    return std::nullopt;
  }
  return e;
}

TeleopState::TeleopState(double max_v, double max_omega, int steps)
    : max_v_(max_v), max_omega_(max_omega), steps_(std::max(1, steps)) {}

void TeleopState::Apply(const TeleopEvent& e) {
  switch (e.kind) {
    case TeleopEvent::Kind::kKey:
      switch (e.key) {
        case TeleopKey::kUp:
          v_steps_ = std::min(v_steps_ + 1, steps_);
          break;
        case TeleopKey::kDown:
          v_steps_ = std::max(v_steps_ - 1, -steps_);
          break;
        case TeleopKey::kLeft:
          omega_steps_ = std::min(omega_steps_ + 1, steps_);
          break;
        case TeleopKey::kRight:
          omega_steps_ = std::max(omega_steps_ - 1, -steps_);
          break;
        case TeleopKey::kHalt:
          v_steps_ = omega_steps_ = 0;
          break;
        case TeleopKey::kQuit:
          quit_ = true;
          v_steps_ = omega_steps_ = 0;
          break;
      }
      v_ = max_v_ * v_steps_ / steps_;
      omega_ = max_omega_ * omega_steps_ / steps_;
      break;
    case TeleopEvent::Kind::kAxis: {
      constexpr double kDeadZone = 0.1;
      double x = std::clamp(e.value / 32767.0, -1.0, 1.0);
      x = std::abs(x) < kDeadZone ? 0.0 : (x - std::copysign(kDeadZone, x)) / (1.0 - kDeadZone);
      // Stick forward / left give negative values.
      if (e.number == 1) v_ = -x * max_v_;
      if (e.number == 0) omega_ = -x * max_omega_;
      break;
    }
    case TeleopEvent::Kind::kButton:
      if (e.number == 0 && e.value) {
        v_steps_ = omega_steps_ = 0;
        v_ = omega_ = 0.0;
      }
      break;
  }
}

namespace {

class FdTeleop final : public TeleopInput {
 public:
  FdTeleop(int keyboard_fd, bool restore, termios saved, int joystick_fd, std::string joystick_path)
      : keyboard_fd_(keyboard_fd),
        restore_(restore),
        saved_(saved),
        joystick_fd_(joystick_fd),
        joystick_path_(std::move(joystick_path)) {}
  ~FdTeleop() override {
    if (restore_) ::tcsetattr(keyboard_fd_, TCSANOW, &saved_);
    if (joystick_fd_ >= 0) ::close(joystick_fd_);
  }

  std::string Describe() const override {
    std::string s = keyboard_fd_ >= 0 ? (restore_ ? "keyboard (terminal)" : "keyboard (pipe)") : "";
    if (joystick_fd_ >= 0) s += (s.empty() ? "" : ", ") + std::string("joystick ") + joystick_path_;
    return s.empty() ? "no input" : s;
  }

  StatusOr<std::vector<TeleopEvent>> Poll(int timeout_ms) override {
    std::vector<TeleopEvent> events;
    pollfd fds[2];
    int n = 0;
    const int key_slot = keyboard_fd_ >= 0 ? n++ : -1;
    if (key_slot >= 0) fds[key_slot] = {keyboard_fd_, POLLIN, 0};
    const int js_slot = joystick_fd_ >= 0 ? n++ : -1;
    if (js_slot >= 0) fds[js_slot] = {joystick_fd_, POLLIN, 0};
    if (n == 0) return events;
    const int r = ::poll(fds, n, std::max(0, timeout_ms));
    if (r < 0) {
      if (errno == EINTR) return events;
      return IoError(std::string("teleop: poll: ") + std::strerror(errno));
    }
    if (key_slot >= 0 && fds[key_slot].revents) {
      char buf[64];
      const ssize_t got = ::read(keyboard_fd_, buf, sizeof(buf));
      if (got > 0) {
        for (TeleopKey k : decoder_.Feed(std::string_view(buf, static_cast<size_t>(got)))) {
          TeleopEvent e;
          e.key = k;
          events.push_back(e);
        }
      } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
        keyboard_fd_ = -1;  // end of input (a closed pipe, /dev/null): no more keys
        restore_ = false;
      }
    }
    if (js_slot >= 0 && fds[js_slot].revents) {
      uint8_t buf[8 * 16];
      const ssize_t got = ::read(joystick_fd_, buf, sizeof(buf));
      if (got > 0) {
        for (ssize_t i = 0; i + 8 <= got; i += 8) {
          if (auto e = DecodeJoystickEvent(buf + i)) events.push_back(*e);
        }
      } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
        // Unplugged: drop it and halt (the stick's last position must not stay commanded).
        ::close(joystick_fd_);
        joystick_fd_ = -1;
        TeleopEvent halt;
        halt.key = TeleopKey::kHalt;
        events.push_back(halt);
      }
    }
    return events;
  }

 private:
  int keyboard_fd_;
  bool restore_;
  termios saved_;
  int joystick_fd_;
  std::string joystick_path_;
  KeyDecoder decoder_;
};

}  // namespace

StatusOr<std::unique_ptr<TeleopInput>> OpenTeleop(const TeleopOptions& options) {
  termios saved{};
  bool restore = false;
  if (options.keyboard_fd >= 0 && ::isatty(options.keyboard_fd)) {
    if (::tcgetattr(options.keyboard_fd, &saved) != 0) {
      return IoError(std::string("keyboard: tcgetattr: ") + std::strerror(errno));
    }
    termios raw = saved;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);  // ISIG kept: Ctrl-C stays SIGINT
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    if (::tcsetattr(options.keyboard_fd, TCSANOW, &raw) != 0) {
      return IoError(std::string("keyboard: tcsetattr: ") + std::strerror(errno));
    }
    restore = true;
  }
  int js = -1;
  if (!options.joystick_path.empty()) {
    js = ::open(options.joystick_path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (js < 0 && errno != ENOENT && errno != ENODEV) {
      const std::string e = std::strerror(errno);
      if (restore) ::tcsetattr(options.keyboard_fd, TCSANOW, &saved);
      return IoError("joystick " + options.joystick_path + ": " + e);
    }
  }
  return std::unique_ptr<TeleopInput>(
      std::make_unique<FdTeleop>(options.keyboard_fd, restore, saved, js, options.joystick_path));
}

}  // namespace vmap
