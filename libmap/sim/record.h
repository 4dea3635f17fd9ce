// Teach recording in the simulator (`navd record --sim`): drives a named path of a world with a
// pure-pursuit controller on the ground truth (standing in for the operator) and writes what a
// real teach run gives, in the formats `mapctl import` reads:
//   DIR/frames/000000.png ...   the camera images (PNG)
//   DIR/odometry.csv            frame,timestamp,x,y,theta from the noisy wheel odometry
//   DIR/groundtruth.csv         the same columns, true pose in the world frame
//   DIR/camera.yaml             OpenCV FileStorage calibration
// Every file is written under a temporary name and renamed; the CSVs and camera.yaml are written
// after the last frame, odometry.csv last, so a run that failed half-way has no odometry.csv.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/sim/camera.h"

namespace vmap::sim {

// Light changes of a recording, from `--light` text: comma-separated key=value items
//   gain=G      global image gain (1 = as the world is lit)
//   offset=O    grey levels added
//   flicker=F   per-frame random gain change, standard deviation (e.g. 0.03)
//   ramp=G@T    the gain drifts linearly from 1 to G over the first T s (daylight, a dimmer)
//   dead=NAME   the ceiling light NAME is dead from the start; dead=NAME@T dies at T s
// e.g. "gain=0.8,offset=-10,ramp=0.6@30,dead=lamp2@5".
struct LightSpec {
  double gain = 1.0;
  double offset = 0.0;
  double flicker = 0.0;
  double ramp_gain = 1.0;                            // gain reached at ramp_time
  double ramp_time = 0.0;                            // s; 0 = no ramp
  std::vector<std::pair<std::string, double>> dead;  // bulb name, time (s) it dies
};
StatusOr<LightSpec> ParseLightSpec(const std::string& text);
// The global gain of the spec at time t (s), before flicker: gain times the ramp.
double LightGainAt(const LightSpec& spec, double t);

struct RecordSimOptions {
  std::filesystem::path world_file;
  std::string path_name;          // empty: the world's first path
  std::filesystem::path out_dir;  // created when missing
  double fps = 15.0;              // frames per second of simulated time
  double speed = 0.3;             // m/s, the operator's cruise speed
  uint64_t seed = 0;              // noise of odometry, sonar and images
  std::string light;              // LightSpec text; empty = the world's light
  bool color = false;             // BGR frames instead of grey
  double noise_sigma = 2.0;       // grey levels of sensor noise
  double exposure = 0.01;         // s, motion blur from rotation; 0 = none
  double max_seconds = 0.0;       // stop recording after this much simulated time; 0 = whole path
  bool overwrite = false;         // replace an earlier recording in out_dir
  SimCamera camera = DefaultSimCamera();

  // InvalidArgument naming the first bad option.
  Status Validate() const;
};

struct RecordSimResult {
  std::string world;
  std::string path;
  int64_t frames = 0;
  double sim_seconds = 0.0;
  double path_length = 0.0;     // m, of the taught path
  double distance = 0.0;        // m, driven (ground truth)
  bool reached_end = false;     // false when max_seconds cut the run
  Pose2 final_truth;            // world frame
  Pose2 final_odometry;         // odometry frame
  double odometry_drift = 0.0;  // m: |odometry - truth| at the end, in the start's frame
  double max_path_error = 0.0;  // m: largest distance of the robot from the taught polyline
  double wall_seconds = 0.0;
};

using RecordProgressFn = std::function<void(int64_t frames, double sim_seconds)>;

// `cancel` (may be null) is polled between frames; when set the run stops with Cancelled and
// no odometry.csv is written.
StatusOr<RecordSimResult> RunRecordSim(const RecordSimOptions& options,
                                       const RecordProgressFn& progress = {},
                                       const std::atomic<bool>* cancel = nullptr);

}  // namespace vmap::sim
