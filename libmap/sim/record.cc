#include "libmap/sim/record.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/io/calibration.h"
#include "libmap/robot/kinematics.h"
#include "libmap/sim/renderer.h"
#include "libmap/sim/sim_robot.h"
#include "libmap/sim/world.h"

namespace vmap::sim {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;

constexpr double kLookahead = 0.5;       // m: pure-pursuit look-ahead distance
constexpr double kGoalTolerance = 0.03;  // m: the run ends this close to the last waypoint

// Progress along a polyline path: the closest point, searched forward from the current segment
// so that a loop that passes near itself does not jump ahead.
class PathFollower {
 public:
  explicit PathFollower(const std::vector<Vector2d>& pts) : pts_(pts) {
    for (size_t i = 0; i + 1 < pts_.size(); ++i) total_ += (pts_[i + 1] - pts_[i]).norm();
  }

  // Updates the progress from the robot position; returns the distance to the path.
  double Update(const Vector2d& p) {
    double best = 1e30;
    size_t best_seg = seg_;
    double best_s = 0;
    for (size_t i = seg_; i + 1 < pts_.size() && i <= seg_ + 2; ++i) {
      const Vector2d e = pts_[i + 1] - pts_[i];
      const double len = e.norm();
      double s = std::clamp((p - pts_[i]).dot(e) / (len * len), 0.0, 1.0);
      if (i == seg_) s = std::max(s, seg_s_ / len);  // never move backwards on the segment
      const double d = (pts_[i] + e * s - p).norm();
      if (d < best - 1e-9) {
        best = d;
        best_seg = i;
        best_s = s * len;
      }
    }
    seg_ = best_seg;
    seg_s_ = best_s;
    return best;
  }

  double Remaining() const {
    double r = (pts_[seg_ + 1] - pts_[seg_]).norm() - seg_s_;
    for (size_t i = seg_ + 1; i + 1 < pts_.size(); ++i) r += (pts_[i + 1] - pts_[i]).norm();
    return r;
  }

  // The point `ahead` metres further along the path (clamped at its end).
  Vector2d Ahead(double ahead) const {
    size_t i = seg_;
    double s = seg_s_ + ahead;
    while (i + 1 < pts_.size()) {
      const double len = (pts_[i + 1] - pts_[i]).norm();
      if (s <= len) return pts_[i] + (pts_[i + 1] - pts_[i]) * (s / len);
      s -= len;
      ++i;
    }
    return pts_.back();
  }

  double total() const { return total_; }

 private:
  const std::vector<Vector2d>& pts_;
  size_t seg_ = 0;
  double seg_s_ = 0;
  double total_ = 0;
};

std::string CsvRow(int64_t frame, double t, const Pose2& p) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%lld,%.4f,%.6f,%.6f,%.6f\n", static_cast<long long>(frame), t,
                p.x, p.y, p.theta);
  return buf;
}

// Removes an earlier recording's files (only the names a recording writes).
Status ClearRecording(const fs::path& dir) {
  std::error_code ec;
  for (const char* f : {"odometry.csv", "groundtruth.csv", "camera.yaml"}) fs::remove(dir / f, ec);
  const fs::path frames = dir / "frames";
  if (fs::is_directory(frames, ec)) {
    for (const auto& e : fs::directory_iterator(frames, ec)) {
      if (e.path().extension() == ".png") fs::remove(e.path(), ec);
    }
  }
  if (ec) return IoError(dir.string() + ": cannot remove the earlier recording: " + ec.message());
  return Status::Ok();
}

// Writes a frame under a temporary name and renames it: a frame file is whole or absent. No fsync
// per frame (it would double the recording time); RunRecordSim syncs once before the CSVs.
Status WriteFrame(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      return IoError(tmp.string() + ": cannot write");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return IoError(path.string() + ": cannot write: " + ec.message());
  return Status::Ok();
}

Pose2 Relative(const Pose2& from, const Pose2& to) {
  const double c = std::cos(from.theta), s = std::sin(from.theta);
  const double dx = to.x - from.x, dy = to.y - from.y;
  return {c * dx + s * dy, -s * dx + c * dy, WrapAngle(to.theta - from.theta)};
}

}  // namespace

StatusOr<LightSpec> ParseLightSpec(const std::string& text) {
  LightSpec spec;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) return InvalidArgument("--light: '" + item + "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    auto number = [&](const std::string& v) -> StatusOr<double> {
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !std::isfinite(d)) {
        return InvalidArgument("--light: '" + item + "': '" + v + "' is not a number");
      }
      return d;
    };
    if (key == "gain") {
      VMAP_ASSIGN_OR_RETURN(spec.gain, number(value));
      if (spec.gain <= 0) return InvalidArgument("--light: gain must be positive");
    } else if (key == "offset") {
      VMAP_ASSIGN_OR_RETURN(spec.offset, number(value));
    } else if (key == "flicker") {
      VMAP_ASSIGN_OR_RETURN(spec.flicker, number(value));
      if (spec.flicker < 0 || spec.flicker > 0.5)
        return InvalidArgument("--light: flicker must be in [0, 0.5]");
    } else if (key == "ramp") {
      const size_t at = value.find('@');
      if (at == std::string::npos)
        return InvalidArgument("--light: ramp= needs GAIN@SECONDS, e.g. ramp=0.6@30");
      VMAP_ASSIGN_OR_RETURN(spec.ramp_gain, number(value.substr(0, at)));
      VMAP_ASSIGN_OR_RETURN(spec.ramp_time, number(value.substr(at + 1)));
      if (spec.ramp_gain <= 0 || spec.ramp_time <= 0) {
        return InvalidArgument("--light: ramp gain and time must be positive");
      }
    } else if (key == "dead") {
      const size_t at = value.find('@');
      double when = 0.0;
      if (at != std::string::npos) {
        VMAP_ASSIGN_OR_RETURN(when, number(value.substr(at + 1)));
      }
      const std::string name = value.substr(0, at);
      if (name.empty()) return InvalidArgument("--light: dead= needs a light name");
      spec.dead.emplace_back(name, when);
    } else {
      return InvalidArgument("--light: unknown key '" + key +
                             "' (gain, offset, flicker, ramp, dead)");
    }
  }
  return spec;
}

double LightGainAt(const LightSpec& spec, double t) {
  if (spec.ramp_time <= 0) return spec.gain;
  return spec.gain * (1.0 + (spec.ramp_gain - 1.0) * std::clamp(t / spec.ramp_time, 0.0, 1.0));
}

Status RecordSimOptions::Validate() const {
  if (world_file.empty()) return InvalidArgument("--sim: a world file is required");
  if (out_dir.empty()) return InvalidArgument("--out: an output folder is required");
  if (!(fps > 0 && fps <= 100)) return InvalidArgument("--fps must be in (0, 100]");
  if (!(speed > 0 && speed <= 0.75))
    return InvalidArgument("--speed must be in (0, 0.75] m/s (Pioneer limit)");
  if (!(noise_sigma >= 0 && noise_sigma < 50))
    return InvalidArgument("noise sigma must be in [0, 50)");
  if (!(exposure >= 0 && exposure < 1)) return InvalidArgument("exposure must be in [0, 1) s");
  if (!(max_seconds >= 0)) return InvalidArgument("max seconds must be >= 0");
  const Camera& k = camera.intrinsics;
  if (k.width <= 0 || k.height <= 0 || k.fx <= 0 || k.fy <= 0)
    return InvalidArgument("camera: bad intrinsics");
  return Status::Ok();
}

StatusOr<RecordSimResult> RunRecordSim(const RecordSimOptions& o, const RecordProgressFn& progress,
                                       const std::atomic<bool>* cancel) {
  const auto wall_start = std::chrono::steady_clock::now();
  VMAP_RETURN_IF_ERROR(o.Validate());
  VMAP_ASSIGN_OR_RETURN(LightSpec light, ParseLightSpec(o.light));
  VMAP_ASSIGN_OR_RETURN(World world, LoadWorld(o.world_file));
  for (const auto& [name, when] : light.dead) {
    const int b = world.FindBulb(name);
    if (b < 0)
      return NotFound("--light: " + o.world_file.string() + " has no light named '" + name + "'");
    world.bulbs[size_t(b)].dead_from = when;
  }
  const TeachPath* path = world.FindPath(o.path_name);
  if (!path) return NotFound(o.world_file.string() + ": no path named '" + o.path_name + "'");

  // Output folder: refuse to mix with an earlier recording unless asked to replace it.
  std::error_code ec;
  const fs::path frames_dir = o.out_dir / "frames";
  if (fs::exists(o.out_dir / "odometry.csv", ec) ||
      (fs::is_directory(frames_dir, ec) && !fs::is_empty(frames_dir, ec))) {
    if (!o.overwrite) {
      return AlreadyExists(o.out_dir.string() +
                           ": holds an earlier recording (use --force to replace it)");
    }
    VMAP_RETURN_IF_ERROR(ClearRecording(o.out_dir));
  }
  fs::create_directories(frames_dir, ec);
  if (ec) return IoError(frames_dir.string() + ": cannot create: " + ec.message());

  const Vector2d p0 = path->waypoints[0], p1 = path->waypoints[1];
  const Pose2 start{p0.x(), p0.y(), std::atan2(p1.y() - p0.y(), p1.x() - p0.x())};
  SimPioneerOptions robot_options;
  robot_options.seed = o.seed;
  // A whole number of steps of at most 10 ms per frame, so that frames fall exactly at k / fps.
  const double frame_period = 1.0 / o.fps;
  robot_options.step = frame_period / std::ceil(frame_period / 0.01 - 1e-9);
  SimPioneer robot(world, start, robot_options);
  Renderer renderer(world, o.camera);
  PathFollower follower(path->waypoints);

  RecordSimResult result;
  result.world = world.name;
  result.path = path->name;
  result.path_length = follower.total();
  const double time_limit = 3.0 * follower.total() / o.speed + 20.0;
  std::string odometry_csv = "frame,timestamp,x,y,theta\n", truth_csv = odometry_csv;
  bool done = false;
  Pose2 previous = start;
  double last_frame_time = -1.0;
  for (int64_t k = 0; !done; ++k) {
    if (cancel && cancel->load())
      return Cancelled("recording interrupted after " + std::to_string(k) + " frames");
    const double t_frame = double(k) / o.fps;
    // Drive to the frame's time: the operator (pure pursuit on the true pose) at every step.
    while (robot.time() < t_frame - 1e-9 && !done) {
      const Pose2& p = robot.ground_truth();
      const Vector2d pos(p.x, p.y);
      result.max_path_error = std::max(result.max_path_error, follower.Update(pos));
      const double remaining = follower.Remaining();
      if (remaining < kGoalTolerance) {
        done = true;
        result.reached_end = true;
        break;
      }
      const Vector2d target = follower.Ahead(kLookahead);
      const Vector2d d = target - pos;
      const double alpha = WrapAngle(std::atan2(d.y(), d.x()) - p.theta);
      const double dist = std::max(0.05, d.norm());
      // Slow down in sharp turns and brake smoothly onto the last waypoint.
      double v = o.speed * std::max(0.2, std::cos(alpha));
      v = std::min(v, std::sqrt(2.0 * 0.5 * robot_options.limits.max_decel * remaining) + 0.02);
      const double omega = 2.0 * v * std::sin(alpha) / dist;
      VMAP_RETURN_IF_ERROR(robot.SetVelocity(v, omega));
      robot.Advance(robot_options.step);
      const Pose2& q = robot.ground_truth();
      result.distance += std::hypot(q.x - previous.x, q.y - previous.y);
      previous = q;
      if (robot.time() > time_limit) {
        return FailedPrecondition(o.world_file.string() + ": path '" + path->name +
                                  "': the robot did not reach the end within " +
                                  std::to_string(int(time_limit)) + " s (stuck near " +
                                  std::to_string(q.x) + ", " + std::to_string(q.y) + ")");
      }
    }
    if (o.max_seconds > 0 && t_frame > o.max_seconds + 1e-9) break;
    // The end was reached right after the previous frame: nothing new to show.
    if (k > 0 && robot.time() <= last_frame_time + 1e-9) break;
    last_frame_time = robot.time();

    FrameEffects fx;
    fx.color = o.color;
    fx.noise_sigma = o.noise_sigma;
    fx.omega = robot.omega();
    fx.exposure = o.exposure;
    fx.seed = o.seed;
    fx.frame = k;
    fx.gain = LightGainAt(light, robot.time());
    fx.offset = light.offset;
    if (light.flicker > 0) {
      // A per-frame gain change, deterministic in (seed, frame).
      const uint64_t h = HashMix(o.seed * 31 + uint64_t(k) * 977 + 12345);
      const double u = double(h >> 11) * (1.0 / 9007199254740992.0);
      fx.gain *= 1.0 + light.flicker * (2.0 * u - 1.0) * 1.7320508;  // uniform with sd = flicker
    }
    const cv::Mat image = renderer.Render(robot.ground_truth(), robot.time(), fx);
    VMAP_ASSIGN_OR_RETURN(std::string png, EncodePng(image));
    char name[32];
    std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(k));
    VMAP_RETURN_IF_ERROR(WriteFrame(frames_dir / name, png));
    odometry_csv += CsvRow(k, robot.time(), robot.odometry());
    truth_csv += CsvRow(k, robot.time(), robot.ground_truth());
    ++result.frames;
    if (progress) progress(result.frames, robot.time());
  }
  VMAP_RETURN_IF_ERROR(robot.Stop());

  result.sim_seconds = robot.time();
  result.final_truth = robot.ground_truth();
  result.final_odometry = robot.odometry();
  const Pose2 truth_in_start = Relative(start, robot.ground_truth());
  result.odometry_drift =
      std::hypot(truth_in_start.x - robot.odometry().x, truth_in_start.y - robot.odometry().y);

  ::sync();  // the frames reach the disk before the files that say the recording is complete
  VMAP_RETURN_IF_ERROR(WriteFileAtomic(o.out_dir / "groundtruth.csv", truth_csv));
  // cv::FileStorage picks the format from the extension: the temporary name must end in .yaml.
  const fs::path camera_tmp = o.out_dir / "camera.tmp.yaml";
  Camera camera = o.camera.intrinsics;
  VMAP_RETURN_IF_ERROR(SaveCameraYaml(camera, camera_tmp));
  fs::rename(camera_tmp, o.out_dir / "camera.yaml", ec);
  if (ec) return IoError((o.out_dir / "camera.yaml").string() + ": cannot write: " + ec.message());
  VMAP_RETURN_IF_ERROR(WriteFileAtomic(o.out_dir / "odometry.csv", odometry_csv));
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace vmap::sim
