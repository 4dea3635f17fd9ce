#include "libmap/daemon/nav_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "libmap/daemon/map_camera.h"
#include "libmap/daemon/operator_socket.h"
#include "libmap/daemon/run_log.h"
#include "libmap/store/map_store.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string Fmt(const char* format, double a, double b = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), format, a, b);
  return buf;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t lo = size_t(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - double(lo));
}

std::optional<int64_t> KeyAt(const NavRoute& route, int position) {
  if (position < 0 || position >= int(route.keys.size())) return std::nullopt;
  return route.keys[size_t(position)].id.value;
}

// The run's result for the reason that ended it.
const char* ResultFor(StopReason reason) {
  switch (reason) {
    case StopReason::kEndOfRoute:
      return "success";
    case StopReason::kOperatorStop:
    case StopReason::kSignal:
      return "stopped";
    default:
      return "failed";
  }
}

// The frames must be the size of the images the route was taught with.
Status CheckCameraSize(const NavRoute& route, const std::string& map, const FrameSource& camera) {
  const cv::Size size = camera.size();
  if (size.width == route.camera.width && size.height == route.camera.height) return Status::Ok();
  return FailedPrecondition("camera " + camera.Name() + " delivers " + std::to_string(size.width) +
                            "x" + std::to_string(size.height) + " images, but route '" +
                            route.name + "' of map " + map + " was taught with " +
                            std::to_string(route.camera.width) + "x" +
                            std::to_string(route.camera.height) + " images");
}

}  // namespace

Status NavRunOptions::Validate() const {
  if (map_path.empty()) return InvalidArgument("navd run: no map (--db MAP.db)");
  VMAP_RETURN_IF_ERROR(navigator.Validate());
  if (!(camera_lost_s > 0)) return InvalidArgument("navd run: camera-lost time must be positive");
  if (max_seconds < 0) return InvalidArgument("navd run: max-seconds must not be negative");
  if (!(first_frame_timeout_s > 0))
    return InvalidArgument("navd run: the first-frame timeout must be positive");
  return Status::Ok();
}

StatusOr<NavRunResult> RunNavigation(const NavRunOptions& o, std::shared_ptr<const NavRoute> route,
                                     Robot& robot, FrameSource& camera, DriveGuard& guard,
                                     const LogFn& log, const NavRunProgressFn& progress) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  if (!route) return InvalidArgument("navd run: no route");
  VMAP_RETURN_IF_ERROR(CheckCameraSize(*route, o.map_path.string(), camera));
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<Navigator> navigator,
                        Navigator::Create(route, o.navigator));

  NavRunResult result;
  result.route = route->name;
  const auto t0 = Clock::now();
  auto now_s = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  // Grab in short slices so that the operator, the robot and the timeouts are looked at often.
  const double camera_timeout = guard.supervisor().options().camera_timeout_s;
  const int slice_ms = std::clamp(static_cast<int>(camera_timeout * 1000 / 4), 5, 50);

  // Nothing moves before the camera's first frame (a live camera takes a while to start).
  StatusOr<Grabbed> first = Grabbed{};
  for (;;) {
    first = camera.Grab(100);
    if (!first.ok()) return first.status().WithContext("navd run: camera " + camera.Name());
    if (first->status == GrabStatus::kFrame) break;
    if (first->status == GrabStatus::kEndOfStream)
      return NotFound("navd run: camera " + camera.Name() + " delivered no frame");
    if (now_s() > o.first_frame_timeout_s) {
      return IoError("navd run: camera " + camera.Name() + ": no frame within " +
                     Fmt("%.1f s", o.first_frame_timeout_s));
    }
  }

  std::unique_ptr<RunLogWriter> writer;
  if (o.write_log) {
    VMAP_ASSIGN_OR_RETURN(
        writer, RunLogWriter::Create({o.map_path, route->name, robot.Name(), camera.Name()}));
    result.log_path = writer->path();
    Log(log, LogLevel::kInfo, "run record " + writer->path().string());
  }
  // A run record that cannot be written ends the run like any other error.
  Status log_failure;
  auto logged = [&](const Status& s) {
    if (!s.ok() && log_failure.ok()) log_failure = s;
  };

  guard.Start(now_s(), route->name);
  StatusOr<Grabbed> pending = std::move(first);
  bool use_pending = true;
  double wanted_v = 0.0, wanted_omega = 0.0;
  double last_frame_time = now_s();
  std::optional<Pose2> last_pose;
  std::vector<double> processing_ms;
  std::string own_reason, own_detail;  // reasons the loop decides itself (not the guard's)
  bool camera_reported = false;

  for (;;) {
    StatusOr<Grabbed> grabbed = use_pending ? std::move(pending) : camera.Grab(slice_ms);
    use_pending = false;
    double now = now_s();
    std::optional<NavRunFrame> frame_record;

    if (!grabbed.ok()) {
      if (!camera_reported) {
        camera_reported = true;
        guard.OnError(now, "camera " + camera.Name() + ": " + grabbed.status().ToString());
      }
    } else if (grabbed->status == GrabStatus::kEndOfStream) {
      if (!camera_reported) {
        camera_reported = true;
        guard.OnError(now, "camera " + camera.Name() + " ended after " +
                               std::to_string(result.frames) + " frames");
      }
    } else if (grabbed->status == GrabStatus::kTimeout) {
      if (now - last_frame_time > o.camera_lost_s && !camera_reported) {
        camera_reported = true;
        own_reason = StopReasonName(StopReason::kCameraTimeout);
        own_detail = Fmt("no camera frame for %.2f s (camera-lost limit %.2f s)",
                         now - last_frame_time, o.camera_lost_s);
        guard.EndFor(StopReason::kCameraTimeout);
      }
    } else {
      std::optional<Pose2> odometry;
      if (auto state = robot.Read(); state.ok()) odometry = state->odometry;
      auto step = navigator->Step(grabbed->frame.image, now, odometry);
      if (!step.ok()) {
        guard.OnError(now, step.status().ToString());
        wanted_v = wanted_omega = 0.0;
      } else {
        wanted_v = step->v;
        wanted_omega = step->omega;
        processing_ms.push_back(step->ms);
        NavRunFrame f;
        f.t = now;
        f.frame = result.frames++;
        f.step = *step;
        f.prev_key = KeyAt(*route, step->prev);
        f.next_key = KeyAt(*route, step->next);
        if (odometry) {
          f.odometry = *odometry;
          if (last_pose)
            result.distance_m += std::hypot(odometry->x - last_pose->x, odometry->y - last_pose->y);
          last_pose = odometry;
        }
        guard.SetKeys(f.prev_key, f.next_key);
        if (step->state == NavState::kFailed) guard.OnLocalizationFailed(now, step->reason);
        if (step->state == NavState::kEnd) guard.OnEndOfRoute(now);
        frame_record = std::move(f);
      }
      // The camera is fresh from the end of the frame's processing on: the time the loop spent
      // localizing (the first frame searches the whole route) is not camera silence.
      now = now_s();
      guard.OnFrame(now);
      last_frame_time = now;
    }

    if (o.max_seconds > 0 && now >= o.max_seconds && own_reason.empty()) {
      own_reason = "max_seconds";
      own_detail = Fmt("the run reached max-seconds (%.1f s)", o.max_seconds);
    }
    if (!log_failure.ok() && own_reason.empty()) {
      own_reason = StopReasonName(StopReason::kError);
      own_detail = log_failure.ToString();
      guard.OnError(now, own_detail);
    }

    now = now_s();
    const bool stop_now = own_reason == "max_seconds";
    const DriveStep drive =
        guard.Step(now, stop_now ? 0.0 : wanted_v, stop_now ? 0.0 : wanted_omega);
    ++result.commands;
    for (const StopEvent& e : drive.stops) {
      if (writer) logged(writer->Stop(e));
      result.stops.push_back(e);
    }
    if (frame_record) {
      frame_record->drive = drive;
      if (writer) {
        RunFrameLog f;
        f.time = frame_record->t;
        f.frame = frame_record->frame;
        f.state = NavStateName(frame_record->step.state);
        f.prev_key = frame_record->prev_key;
        f.next_key = frame_record->next_key;
        f.v = drive.v;
        f.omega = drive.omega;
        f.odometry = frame_record->odometry;
        f.held = drive.holding;
        f.switched = frame_record->step.switched;
        f.omega_law = frame_record->step.omega_law;
        f.lines = frame_record->step.lines;
        f.points = frame_record->step.points;
        f.ms = frame_record->step.ms;
        logged(writer->Frame(f));
      }
      if (progress) progress(*frame_record);
    }
    if (drive.run_route) {
      result.next_route = *drive.run_route;
      own_reason = "operator_run";
      own_detail = "the operator asked to run route '" + *drive.run_route + "'";
      break;
    }
    if (drive.end || stop_now) {
      if (drive.end && own_reason.empty()) {
        result.reason = StopReasonName(drive.end_reason);
        for (const StopEvent& e : result.stops) {
          if (e.reason == drive.end_reason) result.detail = e.detail;
        }
        result.result = ResultFor(drive.end_reason);
      }
      break;
    }
  }

  // Stop first, whatever happened; then write down how it ended.
  const double end_time = now_s();
  const Status stopped = guard.Finish(end_time);
  result.robot_stopped = stopped.ok();
  if (!own_reason.empty()) {
    result.reason = own_reason;
    result.detail = own_detail;
    result.result = own_reason == "camera_timeout" || own_reason == "error" ? "failed" : "stopped";
  }
  if (!stopped.ok()) {
    result.result = "failed";
    result.detail += (result.detail.empty() ? "" : "; ") +
                     ("the robot could not be stopped: " + stopped.ToString());
  }
  result.seconds = end_time;
  result.key_switches = navigator->key_switches();
  result.relocalizations = navigator->relocalizations();
  result.command_rate_hz = end_time > 0 ? double(result.commands) / end_time : 0.0;
  result.processing_ms_median = Percentile(processing_ms, 0.5);
  result.processing_ms_p95 = Percentile(processing_ms, 0.95);
  if (writer) {
    const Status ended = writer->End(result.result, result.reason, result.distance_m);
    if (!ended.ok()) Log(log, LogLevel::kError, "run record: " + ended.ToString());
  }
  Log(log, result.result == "success" ? LogLevel::kInfo : LogLevel::kWarn,
      "run of route '" + route->name + "': " + result.result + " (" + result.reason +
          (result.detail.empty() ? "" : ": " + result.detail) + "), " +
          std::to_string(result.frames) + " frames, " + Fmt("%.2f m", result.distance_m));
  return result;
}

namespace {

// A route ready to run: loaded, and its camera checked against the calibration given to navd.
StatusOr<std::shared_ptr<const NavRoute>> PrepareRoute(const NavdConfig& config, MapStore& store,
                                                       const std::string& name, const LogFn& log) {
  if (!config.calibration.empty()) {
    VMAP_RETURN_IF_ERROR(LoadCalibrationForRoute(config.calibration, store, name).status());
  }
  NavRouteOptions ro;
  ro.family = config.features;
  ro = RouteOptionsFor(ro, config.navigator);
  const auto t0 = Clock::now();
  VMAP_ASSIGN_OR_RETURN(std::shared_ptr<const NavRoute> route, LoadNavRoute(store, name, ro));
  Log(log, LogLevel::kInfo,
      "route '" + name + "': " + std::to_string(route->keys.size()) + " key images, " +
          KeyFamilyName(route->family) + ", loaded in " +
          Fmt("%.2f s", std::chrono::duration<double>(Clock::now() - t0).count()) +
          (config.calibration.empty()
               ? " (no --calibration given: the camera is assumed to be the map's)"
               : ""));
  return route;
}

}  // namespace

StatusOr<NavCommandResult> RunNavCommand(const NavdConfig& config,
                                         const CameraOptions& camera_options,
                                         const RobotFactoryOptions& robot_options,
                                         const std::atomic<int>* signal, const LogFn& log,
                                         const NavRunProgressFn& progress) {
  VMAP_RETURN_IF_ERROR(config.Validate());
  if (config.db.empty()) return InvalidArgument("navd run: no map (--db MAP.db)");
  if (config.camera.empty()) return InvalidArgument("navd run: no camera (--camera URL)");
  VMAP_RETURN_IF_ERROR(ParseCameraUrl(config.camera).status());
  const bool serve = config.serve || config.route.empty();
  NavRunOptions run_options;
  run_options.map_path = config.db;
  run_options.navigator = config.navigator;
  run_options.camera_lost_s = config.camera_lost_s;
  run_options.max_seconds = config.max_seconds;
  VMAP_RETURN_IF_ERROR(run_options.Validate());
  CameraOptions co = camera_options;
  if (config.camera_fps > 0) co.fps = config.camera_fps;

  // The map, the route and the camera before the robot: a wrong file or URL must not leave a
  // robot connected and enabled.
  if (!fs::exists(config.db)) return NotFound("navd run: no such map " + config.db);
  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<MapStore> store, MapStore::Open(config.db));
  std::shared_ptr<const NavRoute> route;
  std::unique_ptr<FrameSource> camera;
  if (!config.route.empty()) {
    VMAP_ASSIGN_OR_RETURN(route, PrepareRoute(config, *store, config.route, log));
    VMAP_ASSIGN_OR_RETURN(camera, OpenCamera(config.camera, co));
    VMAP_RETURN_IF_ERROR(CheckCameraSize(*route, config.db, *camera));
  }

  // The operator socket: a daemon without one cannot be told anything, a single run can still be
  // watched in the log and stopped with Ctrl-C.
  OperatorMailbox mailbox;
  std::unique_ptr<OperatorServer> server;
  {
    auto started = OperatorServer::Start(
        {config.socket}, [&mailbox](const OperatorRequest& r) { return mailbox.Handle(r); }, log);
    if (started.ok()) {
      server = std::move(*started);  // it logs where it listens
    } else if (serve) {
      return started.status().WithContext("navd run: operator socket");
    } else {
      Log(log, LogLevel::kWarn,
          "no operator socket (" + started.status().ToString() +
              "); navd status/stop will not reach this run (Ctrl-C stops it)");
    }
  }

  VMAP_ASSIGN_OR_RETURN(std::unique_ptr<Robot> robot, OpenConfiguredRobot(config, robot_options, log));

  DriveGuard guard(config.safety, *robot, log, &mailbox, signal);
  NavCommandResult out;
  auto signalled = [&] { return signal != nullptr && signal->load() != 0; };
  NavdStatus idle_status;  // published while no run is going on
  idle_status.state = "idle";
  std::optional<std::string> next =
      config.route.empty() ? std::nullopt : std::optional<std::string>(config.route);
  if (!next) Log(log, LogLevel::kInfo, "no route: waiting for the operator's `run ROUTE`");
  Status failure;
  for (;;) {
    if (next) {
      const std::string name = *next;
      next.reset();
      if (!route || route->name != name) {
        auto prepared = PrepareRoute(config, *store, name, log);
        if (!prepared.ok()) {
          Log(log, LogLevel::kError, "run " + name + ": " + prepared.status().ToString());
          if (!serve) {
            failure = prepared.status();
            break;
          }
          route.reset();
          continue;
        }
        route = *prepared;
      }
      if (!camera) {
        auto opened = OpenCamera(config.camera, co);
        if (!opened.ok()) {
          Log(log, LogLevel::kError, "run " + name + ": " + opened.status().ToString());
          if (!serve) {
            failure = opened.status();
            break;
          }
          continue;
        }
        camera = std::move(*opened);
      }
      auto run = RunNavigation(run_options, route, *robot, *camera, guard, log, progress);
      camera->Close();
      camera.reset();  // a finite source (dir:, video:) starts again from its first frame
      if (!run.ok()) {
        Log(log, LogLevel::kError, "run " + name + ": " + run.status().ToString());
        (void)robot->Stop();
        if (!serve) {
          failure = run.status();
          break;
        }
      } else {
        out.runs.push_back(*run);
        idle_status = guard.status();
        if (run->next_route) {
          next = run->next_route;
          continue;
        }
      }
    }
    if (signalled()) {
      out.signalled = true;
      break;
    }
    if (!serve) break;
    // Idle: the robot is stopped; wait for the operator (or a signal). The queue wait wakes at
    // once for a command; the 100 ms bound is for the signal flag.
    idle_status.state =
        out.runs.empty() || out.runs.back().result == "success" ? "idle" : "stopped";
    idle_status.v = idle_status.omega = 0.0;
    if (auto state = robot->Read(); state.ok()) idle_status.battery_volts = state->battery_volts;
    mailbox.Publish(idle_status);
    OperatorRequest request;
    if (mailbox.commands().PopFor(std::chrono::milliseconds(100), &request) !=
        BoundedQueue<OperatorRequest>::PopResult::kItem) {
      continue;
    }
    switch (request.command) {
      case OperatorRequest::Command::kRun:
        Log(log, LogLevel::kInfo, "operator: run route '" + request.route + "'");
        next = request.route;
        break;
      case OperatorRequest::Command::kStop:
        (void)robot->Stop();
        Log(log, LogLevel::kInfo, "operator: stop (no run in progress; the robot is stopped)");
        break;
      default:
        Log(log, LogLevel::kInfo,
            std::string("operator: ") + OperatorCommandName(request.command) +
                " ignored (no run in progress)");
        break;
    }
  }
  if (camera) camera->Close();
  const Status stopped = robot->Stop();
  if (!stopped.ok()) Log(log, LogLevel::kError, "could not stop the robot: " + stopped.ToString());
  robot.reset();  // the ARCOS driver disconnects: VEL 0, RVEL 0, ENABLE 0, CLOSE
  if (server) server->Stop();
  if (!failure.ok()) return failure;
  return out;
}

}  // namespace vmap
