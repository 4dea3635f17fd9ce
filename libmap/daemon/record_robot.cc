#include "libmap/daemon/record_robot.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/io/calibration.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string CsvRow(int64_t frame, double t, const Pose2& p) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%lld,%.6f,%.6f,%.6f,%.6f\n", static_cast<long long>(frame), t,
                p.x, p.y, p.theta);
  return buf;
}

Status PrepareOutput(const RecordRobotOptions& o) {
  std::error_code ec;
  const fs::path frames = o.out_dir / "frames";
  const bool earlier = fs::exists(o.out_dir / "odometry.csv", ec) ||
                       (fs::is_directory(frames, ec) && !fs::is_empty(frames, ec));
  if (earlier && !o.overwrite) {
    return AlreadyExists(o.out_dir.string() +
                         " already holds a recording (give --force to replace it)");
  }
  if (earlier) {
    fs::remove_all(frames, ec);
    for (const char* f : {"odometry.csv", "camera.yaml", "groundtruth.csv"})
      fs::remove(o.out_dir / f, ec);
  }
  fs::create_directories(frames, ec);
  if (ec) return IoError(frames.string() + ": cannot create: " + ec.message());
  return Status::Ok();
}

// The files that make the frames importable; called on every path after at least one frame.
Status WriteTrailer(const RecordRobotOptions& o, const std::string& odometry_csv) {
  if (o.calibration) {
    // cv::FileStorage picks the format from the extension: the temporary name ends in .yaml.
    const fs::path tmp = o.out_dir / "camera.tmp.yaml";
    VMAP_RETURN_IF_ERROR(SaveCameraYaml(*o.calibration, tmp));
    std::error_code ec;
    fs::rename(tmp, o.out_dir / "camera.yaml", ec);
    if (ec)
      return IoError((o.out_dir / "camera.yaml").string() + ": cannot write: " + ec.message());
  }
  return WriteFileAtomic(o.out_dir / "odometry.csv", odometry_csv);
}

bool EndsRecording(StopReason r) {
  return r == StopReason::kCameraTimeout || r == StopReason::kRobotFault ||
         r == StopReason::kSignal || r == StopReason::kError || r == StopReason::kOperatorStop;
}

}  // namespace

Status RecordRobotOptions::Validate() const {
  if (out_dir.empty()) return InvalidArgument("record: no output folder (--out)");
  VMAP_RETURN_IF_ERROR(safety.Validate());
  if (max_seconds < 0) return InvalidArgument("record: max-seconds must not be negative");
  if (!(teach_speed > 0) || !(teach_turn_rate > 0))
    return InvalidArgument("record: teach speeds must be positive");
  if (key_steps < 1) return InvalidArgument("record: key steps must be at least 1");
  return Status::Ok();
}

StatusOr<RecordRobotResult> RunRecordRobot(const RecordRobotOptions& o, Robot& robot,
                                           FrameSource& camera, TeleopInput* teleop,
                                           const std::atomic<int>* signal, const LogFn& log,
                                           const RecordRobotProgressFn& progress) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  if (o.calibration) {
    VMAP_RETURN_IF_ERROR(
        CheckFrameSize(*o.calibration, o.calibration_origin, camera.size(), camera.Name()));
  }
  VMAP_RETURN_IF_ERROR(PrepareOutput(o));
  // From here on every exit goes through the end of this function, which stops the robot.
  const fs::path frames_dir = o.out_dir / "frames";
  SafetySupervisor supervisor(o.safety);
  TeleopState operator_input(o.teach_speed, o.teach_turn_rate, o.key_steps);
  RecordRobotResult result;
  std::string odometry_csv = "frame,timestamp,x,y,theta\n";
  Status failure;
  const auto t0 = Clock::now();
  auto now_s = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  // Grab in short slices so that keys, the robot and the camera timeout are looked at often.
  const int slice_ms = std::clamp(static_cast<int>(o.safety.camera_timeout_s * 1000 / 4), 5, 50);
  std::optional<Pose2> last_pose;
  cv::Size frame_size;
  double first_stamp = 0.0, last_stamp = 0.0;
  Log(log, LogLevel::kInfo,
      "recording to " + o.out_dir.string() + " from " + camera.Name() + " on " + robot.Name() +
          " with " + (teleop ? teleop->Describe() : std::string("no operator input")));

  // Wait for the first frame before anything moves (a live camera takes a while to start); the
  // camera timeout counts from it.
  constexpr double kFirstFrameTimeout = 5.0;
  StatusOr<Grabbed> pending = Grabbed{};
  for (;;) {
    if (signal && signal->load() != 0) break;
    pending = camera.Grab(100);
    if (!pending.ok() || pending->status != GrabStatus::kTimeout) break;
    if (now_s() > kFirstFrameTimeout) {
      pending = IoError(camera.Name() + ": no frame within " +
                        std::to_string(int(kFirstFrameTimeout)) + " s");
      break;
    }
  }
  supervisor.Start(now_s());
  bool use_pending = true;

  for (;;) {
    if (signal && signal->load() != 0) {
      supervisor.OnSignal(now_s(), signal->load());
      result.end = "signal";
      break;
    }
    StatusOr<Grabbed> grabbed = use_pending ? std::move(pending) : camera.Grab(slice_ms);
    use_pending = false;
    const double now = now_s();
    if (!grabbed.ok()) {
      failure = grabbed.status().WithContext("camera");
      supervisor.OnError(now, failure.message());
      break;
    }
    if (grabbed->status == GrabStatus::kEndOfStream) {
      result.end = "camera ended";
      break;
    }
    if (grabbed->status == GrabStatus::kFrame) supervisor.OnFrame(now);

    if (teleop) {
      auto events = teleop->Poll(0);
      if (!events.ok()) {
        failure = events.status();
        supervisor.OnError(now, failure.message());
        break;
      }
      for (const TeleopEvent& e : *events) {
        operator_input.Apply(e);
        // A key after a stall or STOP-button hold is the operator taking over again.
        if (supervisor.stopped() && e.kind == TeleopEvent::Kind::kKey &&
            e.key != TeleopKey::kQuit) {
          supervisor.Resume(now);
        }
      }
      if (operator_input.quit()) {
        result.end = "operator";
        break;
      }
    }

    auto state = robot.Read();
    if (!state.ok()) {
      failure = state.status().WithContext("robot");
      supervisor.OnRobotError(now, failure.message());
      break;
    }
    supervisor.OnRobotState(now, *state);

    if (grabbed->status == GrabStatus::kFrame) {
      const Frame& frame = grabbed->frame;
      if (result.frames == 0) {
        frame_size = frame.image.size();
        first_stamp = frame.timestamp;
      } else if (frame.image.size() != frame_size) {
        failure = InvalidArgument(camera.Name() + ": frame " + std::to_string(result.frames) +
                                  " changed size");
        supervisor.OnError(now, failure.message());
        break;
      }
      auto png = EncodePng(frame.image);
      char name[32];
      std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(result.frames));
      Status written = png.ok() ? WriteFileAtomic(frames_dir / name, *png) : png.status();
      if (!written.ok()) {
        failure = written;
        supervisor.OnError(now, failure.message());
        break;
      }
      odometry_csv += CsvRow(result.frames, frame.timestamp, state->odometry);
      if (last_pose)
        result.distance_m +=
            std::hypot(state->odometry.x - last_pose->x, state->odometry.y - last_pose->y);
      last_pose = state->odometry;
      last_stamp = frame.timestamp;
      ++result.frames;
    }

    const SafetySupervisor::Command cmd =
        supervisor.Filter(now, operator_input.v(), operator_input.omega());
    bool end = false;
    for (StopEvent& e : supervisor.TakeEvents()) {
      Log(log, LogLevel::kWarn, e.ToString());
      if (EndsRecording(e.reason)) end = true;
      if (!EndsRecording(e.reason) && e.reason != StopReason::kObstacle) operator_input.Halt();
      result.stops.push_back(std::move(e));
    }
    if (end) {
      if (failure.ok())
        failure = FailedPrecondition("recording stopped: " + result.stops.back().ToString());
      break;
    }
    if (const Status s = robot.SetVelocity(cmd.v, cmd.omega); !s.ok()) {
      failure = s.WithContext("robot");
      supervisor.OnRobotError(now, failure.message());
      break;
    }
    if (grabbed->status == GrabStatus::kFrame && progress)
      progress(result.frames, last_stamp - first_stamp, cmd.v, cmd.omega);
    if (o.max_seconds > 0 && now >= o.max_seconds) {
      result.end = "max-seconds";
      break;
    }
  }

  // Stop first, whatever happened; then keep what was recorded.
  const Status stopped = robot.Stop();
  if (!stopped.ok()) Log(log, LogLevel::kError, "could not stop the robot: " + stopped.ToString());
  for (StopEvent& e : supervisor.TakeEvents()) {
    Log(log, LogLevel::kWarn, e.ToString());
    result.stops.push_back(std::move(e));
  }
  if (!failure.ok()) Log(log, LogLevel::kError, "recording failed: " + failure.ToString());
  if (result.frames > 0) {
    const Status trailer = WriteTrailer(o, odometry_csv);
    if (!trailer.ok() && failure.ok()) failure = trailer;
  }
  if (failure.ok() && !stopped.ok()) failure = stopped.WithContext("robot");
  if (!failure.ok()) {
    return failure.WithContext("navd record (" + std::to_string(result.frames) +
                               " frames kept in " + o.out_dir.string() + ")");
  }
  result.seconds = last_stamp - first_stamp;
  if (last_pose) result.final_odometry = *last_pose;
  Log(log, LogLevel::kInfo,
      "recorded " + std::to_string(result.frames) + " frames (" + result.end + ")");
  return result;
}

StatusOr<RecordRobotResult> RunRecordCommand(const NavdConfig& config,
                                             const CameraOptions& camera_options,
                                             const RobotFactoryOptions& robot_options,
                                             TeleopInput* teleop, const std::atomic<int>* signal,
                                             const LogFn& log,
                                             const RecordRobotProgressFn& progress) {
  VMAP_RETURN_IF_ERROR(config.Validate());
  if (config.camera.empty()) return InvalidArgument("navd record: no camera (--camera URL)");
  if (config.out.empty()) return InvalidArgument("navd record: no output folder (--out DIR)");
  RecordRobotOptions o;
  o.out_dir = config.out;
  o.overwrite = config.force;
  o.safety = config.safety;
  o.max_seconds = config.max_seconds;
  o.teach_speed = config.teach_speed;
  o.teach_turn_rate = config.teach_turn_rate;
  if (!config.calibration.empty()) {
    VMAP_ASSIGN_OR_RETURN(o.calibration, LoadCameraYaml(config.calibration));
    o.calibration_origin = config.calibration;
  }
  VMAP_RETURN_IF_ERROR(o.Validate());
  CameraOptions co = camera_options;
  if (config.camera_fps > 0) co.fps = config.camera_fps;
  // The camera first: a wrong URL must not leave a robot connected and enabled.
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> camera, OpenCamera(config.camera, co));
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<Robot> robot, OpenConfiguredRobot(config, robot_options, log));
  auto result = RunRecordRobot(o, *robot, *camera, teleop, signal, log, progress);
  camera->Close();
  robot.reset();  // the ARCOS driver disconnects: VEL 0, RVEL 0, ENABLE 0, CLOSE
  return result;
}

}  // namespace vmap
