// Cameras for navd (issue 7): one frame-source interface over live V4L2 cameras (or any OpenCV
// VideoCapture source), video files, folders of images replayed at a given rate, and the
// simulator (wired by the caller through CameraOptions::sim_factory). Sources are named by URLs:
//   v4l2:/dev/video0[@640x480]   a V4L2 device (or v4l2:0, a device index), optional size
//   cv:SOURCE                    any string cv::VideoCapture opens (GStreamer pipeline, RTSP...)
//   video:FILE                   a video file, replayed at its own rate (or --fps)
//   dir:FOLDER[@FPS]             the PNG/JPEG images of FOLDER in natural order ("2" < "10")
//   sim                          the simulated camera (needs CameraOptions::sim_factory)
// Timestamps are seconds on the steady clock since the source was opened (dir: since its first
// grab); dir: sources read and wait on CameraOptions::clock, so tests can replay them on a
// ManualClock.
// Thread safety: a FrameSource is used by one thread (live sources capture on a thread of their
// own, which they start at open and join in Close/the destructor).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>

#include "libmap/core/clock.h"
#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

struct Frame {
  cv::Mat image;           // 8-bit grey or BGR, as the source delivers it
  double timestamp = 0.0;  // s since the source was opened (time of capture or delivery)
  int64_t index = 0;       // 0, 1, 2 ... in delivery order
  std::string name;        // the file name for dir: sources; empty otherwise
};

enum class GrabStatus {
  kFrame,        // a new frame
  kTimeout,      // nothing arrived within the timeout (the camera may be lost: the caller decides)
  kEndOfStream,  // a finite source (dir:, video:) has delivered its last frame
};

struct Grabbed {
  GrabStatus status = GrabStatus::kTimeout;
  Frame frame;  // set when status == kFrame
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The URL it was opened from, or a short name.
  virtual std::string Name() const = 0;
  // Frame size in pixels (known after open; a live camera reports what the driver chose).
  virtual cv::Size size() const = 0;
  // Waits at most timeout_ms (>= 0) for the next frame. An error means the source is broken
  // (device unplugged, unreadable file) and will not recover.
  virtual StatusOr<Grabbed> Grab(int timeout_ms) = 0;
  // Releases the device; later Grabs report kEndOfStream. Idempotent.
  virtual void Close() = 0;
};

struct CameraUrl {
  enum class Kind { kV4l2, kOpenCv, kVideo, kDir, kSim };
  Kind kind = Kind::kV4l2;
  std::string target;  // device path or index, cv source string, file or folder; empty for sim
  int width = 0;       // v4l2 requested size; 0 = the driver's default
  int height = 0;
  double fps = 0.0;  // dir: rate from the URL; 0 = not given
};

// InvalidArgument naming the URL and listing the accepted forms when it is malformed.
StatusOr<CameraUrl> ParseCameraUrl(std::string_view url);

inline constexpr double kDefaultDirFps = 15.0;

struct CameraOptions;
using SimCameraFactory =
    std::function<StatusOr<std::unique_ptr<FrameSource>>(const CameraUrl&, const CameraOptions&)>;

struct CameraOptions {
  // Replay rate of dir: (when the URL gives none) and video: sources, frames per second;
  // 0 = the source's own rate: kDefaultDirFps for dir:, the file's rate for video: (as fast as
  // the caller grabs when the file has none). Negative = as fast as the caller grabs.
  double fps = 0.0;
  // dir: replay forever instead of ending after the last image.
  bool loop = false;
  // Live sources: frames buffered between the capture thread and the caller (oldest dropped).
  int live_queue = 2;
  // The hook for `sim`: navd installs one that builds the simulator's camera.
  SimCameraFactory sim_factory;
  // dir: sources: the clock that paces the replay and stamps the frames. Not owned, outlives the
  // source; null: the machine's clock.
  TimeSource* clock = nullptr;

  Status Validate() const;
};

// Opens the source. NotFound for a missing device, file or folder (and an empty folder);
// NotSupported for `sim` without a factory; IoError when OpenCV cannot open or read it.
StatusOr<std::unique_ptr<FrameSource>> OpenCamera(const CameraUrl& url,
                                                  const CameraOptions& options = {});
StatusOr<std::unique_ptr<FrameSource>> OpenCamera(std::string_view url,
                                                  const CameraOptions& options = {});

// The dir: replay source directly (tests and `navd replay` use it without a URL); fps <= 0 =
// as fast as the caller grabs. `clock` as CameraOptions::clock.
StatusOr<std::unique_ptr<FrameSource>> OpenDirSource(const std::string& folder, double fps,
                                                     bool loop = false,
                                                     TimeSource* clock = nullptr);

// Refuses a calibration that is not the map's camera: the image size must be equal and the
// intrinsics agree within 0.5 px (fx, fy, cx, cy) and 1e-4 per distortion coefficient (missing
// coefficients count as zero). The message names both sides, e.g.
//   "calibration cam.yaml does not match the camera of map m.db: fx 520 vs 600".
Status CheckCameraMatches(const Camera& given, const std::string& given_origin,
                          const Camera& expected, const std::string& expected_origin);
// The frames must have the calibration's size.
Status CheckFrameSize(const Camera& camera, const std::string& camera_origin, cv::Size frame_size,
                      const std::string& source_name);

}  // namespace vmap
