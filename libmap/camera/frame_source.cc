#include "libmap/camera/frame_source.h"

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <thread>
#include <vector>

#include "libmap/camera/bounded_queue.h"
#include "libmap/core/files.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;
using SteadyTime = std::chrono::steady_clock;

constexpr const char* kForms =
    "expected v4l2:/dev/videoN[@WxH], cv:SOURCE, video:FILE, dir:FOLDER[@FPS] or sim";

Status BadUrl(std::string_view url, const std::string& why) {
  return InvalidArgument("bad camera URL \"" + std::string(url) + "\": " + why + " (" + kForms +
                         ")");
}

bool ParseInt(std::string_view text, int* out) {
  if (text.empty()) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return ec == std::errc() && ptr == text.data() + text.size();
}

bool ParseDouble(std::string_view text, double* out) {
  if (text.empty()) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return ec == std::errc() && ptr == text.data() + text.size() && std::isfinite(*out);
}

double Seconds(TimeSource::Duration d) { return std::chrono::duration<double>(d).count(); }

// Paces a replay: frame k is due one period after frame k-1 was handed out, never earlier, and a
// late consumer gets the next frame at once (no bursts to catch up).
class Pacer {
 public:
  Pacer(double fps, TimeSource& clock)
      : period_(fps > 0 ? std::chrono::duration_cast<TimeSource::Duration>(
                              std::chrono::duration<double>(1.0 / fps))
                        : TimeSource::Duration::zero()),
        clock_(clock) {}
  // Sleeps until the next frame is due, or until `deadline` when that comes first (false).
  bool WaitUntilDue(TimeSource::TimePoint deadline) const {
    if (next_due_ > deadline) {
      clock_.SleepUntil(deadline);
      return false;
    }
    clock_.SleepUntil(next_due_);
    return true;
  }
  // `at`: when the frame was handed out (its timestamp). The next one is due a period later, so
  // that no two timestamps lie closer than a period (due one period after the previous *due*
  // time, a frame released late by the scheduler was followed by one on time: 44 ms apart at
  // 20 frames/s on a loaded machine).
  void Delivered(TimeSource::TimePoint at) { next_due_ = at + period_; }
  void Start() { next_due_ = clock_.Now(); }

 private:
  TimeSource::Duration period_;
  TimeSource& clock_;
  TimeSource::TimePoint next_due_{};
};

class DirSource final : public FrameSource {
 public:
  DirSource(std::string folder, std::vector<fs::path> files, cv::Size size, double fps, bool loop,
            TimeSource& clock)
      : folder_(std::move(folder)),
        files_(std::move(files)),
        size_(size),
        clock_(clock),
        pacer_(fps, clock),
        loop_(loop) {}

  std::string Name() const override { return "dir:" + folder_; }
  cv::Size size() const override { return size_; }

  StatusOr<Grabbed> Grab(int timeout_ms) override {
    Grabbed out;
    if (closed_ || (next_ >= files_.size() && !loop_)) {
      out.status = GrabStatus::kEndOfStream;
      return out;
    }
    if (!started_) {
      started_ = true;
      opened_ = clock_.Now();
      pacer_.Start();
    }
    if (!pacer_.WaitUntilDue(clock_.Now() + std::chrono::milliseconds(std::max(0, timeout_ms)))) {
      out.status = GrabStatus::kTimeout;
      return out;
    }
    const auto released = clock_.Now();
    if (next_ >= files_.size()) next_ = 0;  // loop
    const fs::path& file = files_[next_];
    cv::Mat image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    if (image.empty()) return IoError(file.string() + ": cannot read the image");
    if (image.size() != size_) {
      return InvalidArgument(file.string() + ": image is " + std::to_string(image.cols) + "x" +
                             std::to_string(image.rows) + ", the folder's first image is " +
                             std::to_string(size_.width) + "x" + std::to_string(size_.height));
    }
    pacer_.Delivered(released);
    out.status = GrabStatus::kFrame;
    out.frame.image = std::move(image);
    out.frame.timestamp = Seconds(released - opened_);
    out.frame.index = delivered_++;
    out.frame.name = file.filename().string();
    ++next_;
    return out;
  }

  void Close() override { closed_ = true; }

 private:
  const std::string folder_;
  const std::vector<fs::path> files_;
  const cv::Size size_;
  TimeSource& clock_;
  Pacer pacer_;
  const bool loop_;
  bool started_ = false;
  bool closed_ = false;
  size_t next_ = 0;
  int64_t delivered_ = 0;
  TimeSource::TimePoint opened_{};
};

// An OpenCV VideoCapture read by a capture thread of its own, so that a blocked or dead device
// never blocks the caller past its timeout. On the machine's clock: its waits are on a device,
// a decoder and a queue between threads. Live cameras drop the oldest buffered frame; files
// are read ahead a few frames and paced in Grab.
class CaptureSource final : public FrameSource {
 public:
  CaptureSource(std::string name, cv::VideoCapture capture, bool live, double fps, int queue)
      : name_(std::move(name)),
        live_(live),
        pacer_(live ? 0.0 : fps, SteadyClock::Instance()),
        queue_(static_cast<size_t>(std::max(1, queue))),
        opened_(SteadyTime::now()) {
    size_ = cv::Size(static_cast<int>(capture.get(cv::CAP_PROP_FRAME_WIDTH)),
                     static_cast<int>(capture.get(cv::CAP_PROP_FRAME_HEIGHT)));
    thread_ = std::thread([this, cap = std::move(capture)]() mutable { Run(cap); });
  }
  ~CaptureSource() override { Close(); }

  std::string Name() const override { return name_; }
  cv::Size size() const override { return size_; }

  StatusOr<Grabbed> Grab(int timeout_ms) override {
    Grabbed out;
    if (ended_) {
      out.status = GrabStatus::kEndOfStream;
      return out;
    }
    if (!live_ && !started_) {
      started_ = true;
      pacer_.Start();
    }
    const auto deadline = SteadyTime::now() + std::chrono::milliseconds(std::max(0, timeout_ms));
    if (!live_) {
      if (!pacer_.WaitUntilDue(deadline)) return out;  // kTimeout
    }
    Item item;
    switch (queue_.PopUntil(deadline, &item)) {
      case BoundedQueue<Item>::PopResult::kTimeout:
        return out;
      case BoundedQueue<Item>::PopResult::kClosed:
        ended_ = true;
        out.status = GrabStatus::kEndOfStream;
        return out;
      case BoundedQueue<Item>::PopResult::kItem:
        break;
    }
    if (!item.status.ok()) {
      ended_ = true;
      return item.status;
    }
    if (item.end) {
      ended_ = true;
      out.status = GrabStatus::kEndOfStream;
      return out;
    }
    const auto released = SteadyTime::now();
    if (!live_) pacer_.Delivered(released);
    out.status = GrabStatus::kFrame;
    out.frame = std::move(item.frame);
    out.frame.index = delivered_++;
    if (!live_) out.frame.timestamp = Seconds(released - opened_);
    return out;
  }

  void Close() override {
    stop_.store(true);
    queue_.Close();
    if (thread_.joinable()) thread_.join();
    ended_ = true;
  }

 private:
  struct Item {
    Status status;
    bool end = false;
    Frame frame;
  };

  void Run(cv::VideoCapture& capture) {
    // A live camera that delivers nothing for this long is reported as broken (the caller's
    // own, shorter timeout stops the robot long before).
    constexpr auto kDeadDevice = std::chrono::seconds(3);
    auto last_ok = SteadyTime::now();
    while (!stop_.load()) {
      Item item;
      cv::Mat image;
      const bool ok = capture.read(image) && !image.empty();
      if (ok) {
        last_ok = SteadyTime::now();
        item.frame.image = std::move(image);
        item.frame.timestamp = Seconds(last_ok - opened_);
      } else if (!live_) {
        item.end = true;
      } else if (SteadyTime::now() - last_ok < kDeadDevice) {
        continue;
      } else {
        item.status = IoError(name_ + ": the camera delivers no more frames");
      }
      const bool last = !ok;
      if (live_) {
        if (queue_.PushDropOldest(std::move(item)) < 0) break;
      } else if (!queue_.Push(std::move(item))) {
        break;
      }
      if (last) break;
    }
    capture.release();
  }

  const std::string name_;
  const bool live_;
  Pacer pacer_;               // caller thread
  BoundedQueue<Item> queue_;  // capture thread -> caller
  const SteadyTime::time_point opened_;
  cv::Size size_;
  std::atomic<bool> stop_{false};
  std::thread thread_;     // started in the constructor, joined in Close()
  bool started_ = false;   // caller thread
  bool ended_ = false;     // caller thread
  int64_t delivered_ = 0;  // caller thread
};

StatusOr<std::unique_ptr<FrameSource>> OpenCapture(const CameraUrl& url,
                                                   const CameraOptions& options,
                                                   const std::string& name) {
  cv::VideoCapture capture;
  bool live = true;
  double fps = 0.0;
  switch (url.kind) {
    case CameraUrl::Kind::kV4l2: {
      int index = -1;
      if (ParseInt(url.target, &index)) {
        capture.open(index, cv::CAP_V4L2);
      } else {
        std::error_code ec;
        if (!fs::exists(url.target, ec)) return NotFound(name + ": no such device " + url.target);
        capture.open(url.target, cv::CAP_V4L2);
      }
      if (capture.isOpened() && url.width > 0) {
        capture.set(cv::CAP_PROP_FRAME_WIDTH, url.width);
        capture.set(cv::CAP_PROP_FRAME_HEIGHT, url.height);
      }
      break;
    }
    case CameraUrl::Kind::kOpenCv:
      capture.open(url.target);
      break;
    case CameraUrl::Kind::kVideo: {
      std::error_code ec;
      if (!fs::is_regular_file(url.target, ec))
        return NotFound(name + ": no such video file " + url.target);
      capture.open(url.target);
      live = false;
      fps = options.fps;
      if (fps == 0.0 && capture.isOpened()) fps = capture.get(cv::CAP_PROP_FPS);
      break;
    }
    default:
      return Internal("OpenCapture: not a capture URL");
  }
  if (!capture.isOpened()) return IoError(name + ": OpenCV cannot open it");
  if (url.kind == CameraUrl::Kind::kV4l2 && url.width > 0 &&
      (capture.get(cv::CAP_PROP_FRAME_WIDTH) != url.width ||
       capture.get(cv::CAP_PROP_FRAME_HEIGHT) != url.height)) {
    return NotSupported(name + ": the device does not deliver " + std::to_string(url.width) + "x" +
                        std::to_string(url.height) + " (it offers " +
                        std::to_string(int(capture.get(cv::CAP_PROP_FRAME_WIDTH))) + "x" +
                        std::to_string(int(capture.get(cv::CAP_PROP_FRAME_HEIGHT))) + ")");
  }
  return std::unique_ptr<FrameSource>(std::make_unique<CaptureSource>(
      name, std::move(capture), live, fps, live ? options.live_queue : 4));
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace

StatusOr<CameraUrl> ParseCameraUrl(std::string_view url) {
  CameraUrl out;
  if (url == "sim" || url.starts_with("sim:")) {
    out.kind = CameraUrl::Kind::kSim;
    if (url.size() > 4) out.target = std::string(url.substr(4));
    return out;
  }
  const size_t colon = url.find(':');
  if (colon == std::string_view::npos) return BadUrl(url, "no kind");
  const std::string_view kind = url.substr(0, colon);
  std::string_view rest = url.substr(colon + 1);
  if (rest.empty()) return BadUrl(url, "nothing after \"" + std::string(kind) + ":\"");
  if (kind == "v4l2") {
    out.kind = CameraUrl::Kind::kV4l2;
    const size_t at = rest.rfind('@');
    if (at != std::string_view::npos) {
      const std::string_view size = rest.substr(at + 1);
      const size_t x = size.find('x');
      if (x == std::string_view::npos || !ParseInt(size.substr(0, x), &out.width) ||
          !ParseInt(size.substr(x + 1), &out.height) || out.width <= 0 || out.height <= 0) {
        return BadUrl(url, "size must be WIDTHxHEIGHT, e.g. @640x480");
      }
      rest = rest.substr(0, at);
      if (rest.empty()) return BadUrl(url, "no device");
    }
    out.target = std::string(rest);
    return out;
  }
  if (kind == "dir") {
    out.kind = CameraUrl::Kind::kDir;
    const size_t at = rest.rfind('@');
    if (at != std::string_view::npos) {
      if (!ParseDouble(rest.substr(at + 1), &out.fps) || out.fps <= 0) {
        return BadUrl(url, "rate must be a positive number of frames per second, e.g. @15");
      }
      rest = rest.substr(0, at);
      if (rest.empty()) return BadUrl(url, "no folder");
    }
    out.target = std::string(rest);
    return out;
  }
  if (kind == "video") {
    out.kind = CameraUrl::Kind::kVideo;
    out.target = std::string(rest);
    return out;
  }
  if (kind == "cv") {
    out.kind = CameraUrl::Kind::kOpenCv;
    out.target = std::string(rest);
    return out;
  }
  return BadUrl(url, "unknown kind \"" + std::string(kind) + "\"");
}

Status CameraOptions::Validate() const {
  if (!std::isfinite(fps)) return InvalidArgument("camera fps must be a number");
  if (live_queue < 1 || live_queue > 64)
    return InvalidArgument("camera live_queue must be in 1..64");
  return Status::Ok();
}

StatusOr<std::unique_ptr<FrameSource>> OpenDirSource(const std::string& folder, double fps,
                                                     bool loop, TimeSource* clock) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) return NotFound("camera dir:" + folder + ": no such folder");
  if (!fs::is_directory(folder, ec))
    return InvalidArgument("camera dir:" + folder + ": not a folder");
  VMAP_ASSIGN_OR_RETURN(
      std::vector<fs::path> files,
      ListFilesNatural(folder, {".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff"}));
  if (files.empty())
    return NotFound("camera dir:" + folder +
                    ": no images (png, jpg, pgm, ppm, bmp, tif) in the folder");
  const cv::Mat first = cv::imread(files.front().string(), cv::IMREAD_UNCHANGED);
  if (first.empty()) return IoError(files.front().string() + ": cannot read the image");
  return std::unique_ptr<FrameSource>(std::make_unique<DirSource>(
      folder, std::move(files), first.size(), fps, loop, ClockOrSteady(clock)));
}

StatusOr<std::unique_ptr<FrameSource>> OpenCamera(const CameraUrl& url,
                                                  const CameraOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  switch (url.kind) {
    case CameraUrl::Kind::kSim:
      if (!options.sim_factory) {
        return NotSupported(
            "camera sim: the simulated camera is only available with the simulator (--robot sim)");
      }
      return options.sim_factory(url, options);
    case CameraUrl::Kind::kDir: {
      double fps = url.fps > 0 ? url.fps : options.fps;
      if (fps == 0.0) fps = kDefaultDirFps;
      return OpenDirSource(url.target, fps, options.loop, options.clock);
    }
    case CameraUrl::Kind::kV4l2:
      return OpenCapture(url, options, "camera v4l2:" + url.target);
    case CameraUrl::Kind::kOpenCv:
      return OpenCapture(url, options, "camera cv:" + url.target);
    case CameraUrl::Kind::kVideo:
      return OpenCapture(url, options, "camera video:" + url.target);
  }
  return Internal("OpenCamera: unknown kind");
}

StatusOr<std::unique_ptr<FrameSource>> OpenCamera(std::string_view url,
                                                  const CameraOptions& options) {
  VMAP_ASSIGN_OR_RETURN(CameraUrl parsed, ParseCameraUrl(url));
  return OpenCamera(parsed, options);
}

Status CheckCameraMatches(const Camera& given, const std::string& given_origin,
                          const Camera& expected, const std::string& expected_origin) {
  std::vector<std::string> diffs;
  if (given.width != expected.width || given.height != expected.height) {
    diffs.push_back("image size " + std::to_string(given.width) + "x" +
                    std::to_string(given.height) + " vs " + std::to_string(expected.width) + "x" +
                    std::to_string(expected.height));
  }
  constexpr double kPixelTolerance = 0.5;
  const std::pair<const char*, std::pair<double, double>> params[] = {
      {"fx", {given.fx, expected.fx}},
      {"fy", {given.fy, expected.fy}},
      {"cx", {given.cx, expected.cx}},
      {"cy", {given.cy, expected.cy}}};
  for (const auto& [label, values] : params) {
    if (!(std::abs(values.first - values.second) <= kPixelTolerance)) {
      diffs.push_back(std::string(label) + " " + Num(values.first) + " vs " + Num(values.second));
    }
  }
  constexpr double kDistortionTolerance = 1e-4;
  const size_t n = std::max(given.distortion.size(), expected.distortion.size());
  for (size_t i = 0; i < n; ++i) {
    const double a = i < given.distortion.size() ? given.distortion[i] : 0.0;
    const double b = i < expected.distortion.size() ? expected.distortion[i] : 0.0;
    if (!(std::abs(a - b) <= kDistortionTolerance)) {
      diffs.push_back("distortion[" + std::to_string(i) + "] " + Num(a) + " vs " + Num(b));
    }
  }
  if (diffs.empty()) return Status::Ok();
  std::string message =
      "calibration " + given_origin + " does not match the camera of " + expected_origin + ": ";
  for (size_t i = 0; i < diffs.size(); ++i) message += (i ? ", " : "") + diffs[i];
  return FailedPrecondition(message + " (navigate with the calibration the map was taught with)");
}

Status CheckFrameSize(const Camera& camera, const std::string& camera_origin, cv::Size frame_size,
                      const std::string& source_name) {
  if (camera.width == frame_size.width && camera.height == frame_size.height) return Status::Ok();
  return FailedPrecondition(
      "calibration " + camera_origin + " is for " + std::to_string(camera.width) + "x" +
      std::to_string(camera.height) + " images but " + source_name + " delivers " +
      std::to_string(frame_size.width) + "x" + std::to_string(frame_size.height));
}

}  // namespace vmap
