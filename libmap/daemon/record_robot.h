// Teach recording with a real robot and camera (`navd record --robot URL --camera URL --out DIR`):
// the operator drives with the keyboard or a joystick (teleop.h) while every camera frame and the
// robot's odometry at that moment are written in the import format of `mapctl import`:
//   DIR/frames/000000.png ...   the frames, lossless, as the camera delivered them
//   DIR/odometry.csv            frame,timestamp,x,y,theta (frame index, s since the camera
//                               opened, metres and radians in the robot's odometry frame)
//   DIR/camera.yaml             the calibration, when one was given (its size must be the
//                               camera's)
// The safety supervisor filters every command (sonar slow-down and stop, stall, STOP button).
// The recording ends when the operator presses q, on SIGINT/SIGTERM, after max_seconds, or when
// a finite camera (dir:, video:) ends: the robot is stopped (zero velocities, motors disabled)
// and the files are written. A lost camera (no frame for camera_timeout), a robot fault or any
// error stops the robot first, then writes what was recorded (it imports), then returns the
// error. A stall or the STOP button holds the robot until the operator presses a key again.
// CSV and YAML are written under temporary names and renamed, odometry.csv last.
// Thread safety: runs in the caller's thread; `signal` may be set from a signal handler.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "libmap/camera/frame_source.h"
#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/daemon/config.h"
#include "libmap/daemon/log.h"
#include "libmap/daemon/robot_factory.h"
#include "libmap/daemon/safety.h"
#include "libmap/daemon/teleop.h"
#include "libmap/robot/robot.h"

namespace vmap {

struct RecordRobotOptions {
  std::filesystem::path out_dir;  // created when missing
  bool overwrite = false;  // replace an earlier recording (frames/, odometry.csv, camera.yaml)
  std::optional<Camera> calibration;
  std::string calibration_origin;  // the file it came from, for messages
  SafetyOptions safety;
  double max_seconds = 0.0;      // 0 = no limit
  double teach_speed = 0.3;      // m/s, keyboard full speed
  double teach_turn_rate = 0.5;  // rad/s, keyboard full turn
  int key_steps = 5;

  Status Validate() const;
};

struct RecordRobotResult {
  int64_t frames = 0;
  double seconds = 0.0;     // from the first to the last frame
  double distance_m = 0.0;  // odometry path length
  Pose2 final_odometry;
  std::string end;  // why it ended: "operator", "signal", "max-seconds", "camera ended"
  std::vector<StopEvent> stops;  // every stop the supervisor made, in order
};

// Called after each written frame.
using RecordRobotProgressFn =
    std::function<void(int64_t frames, double seconds, double v, double omega)>;

// `teleop` may be null (no operator input: the robot stays still, useful with a joystick-less
// service). `signal` (may be null) holds 0, or the number of a received SIGINT/SIGTERM.
StatusOr<RecordRobotResult> RunRecordRobot(const RecordRobotOptions& options, Robot& robot,
                                           FrameSource& camera, TeleopInput* teleop,
                                           const std::atomic<int>* signal, const LogFn& log,
                                           const RecordRobotProgressFn& progress = {});

// Everything `navd record --robot` does after parsing: opens the calibration, the camera and the
// robot named by `config` (robot_options supplies the sim hook and the log), records, and closes
// them (the robot is stopped and disconnected on every path).
// The robot's limits and VEL2 choice come from `config` (over those of robot_options.arcos).
StatusOr<RecordRobotResult> RunRecordCommand(const NavdConfig& config,
                                             const CameraOptions& camera_options,
                                             const RobotFactoryOptions& robot_options,
                                             TeleopInput* teleop, const std::atomic<int>* signal,
                                             const LogFn& log,
                                             const RecordRobotProgressFn& progress = {});

}  // namespace vmap
