// Driving the robot by hand for teach runs (`navd record --robot`): arrow keys in the terminal
// (raw mode through termios, restored on close) and a joystick through the Linux joystick API
// (/dev/input/js0) when one is present.
//   Up / Down (or w / s)     forward speed one step up / down (teach_speed / steps per step)
//   Left / Right (or a / d)  turn rate one step left / right
//   space                    halt: speed and turn to zero
//   q                        end the recording
// Joystick: axis 1 (stick forward) sets the speed, axis 0 the turn, proportionally, with a
// 10 % dead zone; button 0 halts. Ctrl-C stays a signal (ISIG is kept in raw mode).
//
// KeyDecoder and TeleopState are pure; TeleopInput reads file descriptors (a terminal, a pipe in
// tests, the joystick device). Thread safety: one thread uses each object.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "libmap/core/status.h"

namespace vmap {

enum class TeleopKey { kUp, kDown, kLeft, kRight, kHalt, kQuit };

// Turns terminal bytes into keys; escape sequences may be split across Feed calls.
class KeyDecoder {
 public:
  std::vector<TeleopKey> Feed(std::string_view bytes);

 private:
  std::string pending_;  // an unfinished escape sequence
};

struct TeleopEvent {
  enum class Kind { kKey, kAxis, kButton };
  Kind kind = Kind::kKey;
  TeleopKey key = TeleopKey::kHalt;  // kKey
  int number = 0;                    // axis or button number
  int value = 0;                     // axis -32767..32767; button 1 pressed, 0 released
};

// Decodes one struct js_event (8 bytes: u32 time ms, s16 value, u8 type, u8 number); the
// synthetic initial-state events are kept (they carry the stick's current position).
// nullopt for event types other than axis and button.
std::optional<TeleopEvent> DecodeJoystickEvent(const uint8_t bytes[8]);

// The operator's setpoint from the events so far.
class TeleopState {
 public:
  // max_v m/s, max_omega rad/s; the keys move in `steps` steps to either limit.
  TeleopState(double max_v, double max_omega, int steps = 5);
  void Apply(const TeleopEvent& event);
  double v() const { return v_; }
  double omega() const { return omega_; }
  bool quit() const { return quit_; }
  void Halt() { v_ = omega_ = 0.0; }

 private:
  double max_v_, max_omega_;
  int steps_;
  int v_steps_ = 0, omega_steps_ = 0;  // keyboard setpoint in steps
  double v_ = 0.0, omega_ = 0.0;
  bool quit_ = false;
};

class TeleopInput {
 public:
  virtual ~TeleopInput() = default;
  // Waits at most timeout_ms (0 = just look) for input and returns what arrived (maybe none).
  // An error means the input device failed (an unplugged joystick is dropped, not an error).
  virtual StatusOr<std::vector<TeleopEvent>> Poll(int timeout_ms) = 0;
  // A one-line description for the log: "keyboard (terminal), joystick /dev/input/js0".
  virtual std::string Describe() const = 0;
};

struct TeleopOptions {
  int keyboard_fd = 0;  // -1 = no keyboard; a terminal is put in raw mode, a pipe is read as is
  std::string joystick_path;  // "" = none; a missing device is fine (no joystick)
};

// Opens the inputs. The terminal's mode is restored when the returned object is destroyed.
StatusOr<std::unique_ptr<TeleopInput>> OpenTeleop(const TeleopOptions& options);

}  // namespace vmap
