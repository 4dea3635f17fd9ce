#include "libmap/ops/import.h"

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <system_error>
#include <vector>

#include <opencv2/videoio.hpp>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/core/sha256.h"
#include "libmap/io/calibration.h"
#include "libmap/store/map_store.h"

namespace vmap {

namespace fs = std::filesystem;

Status ImportOptions::Validate() const {
  if (map_path.empty()) return InvalidArgument("no map file given");
  if (name.empty()) return InvalidArgument("--name must not be empty");
  if (images_dir.empty() == video_file.empty()) return InvalidArgument("give exactly one of --images and --video");
  if (every < 1) return InvalidArgument("--every must be at least 1");
  if (max_frames < 0) return InvalidArgument("--max-frames must not be negative");
  if (reference && !video_file.empty()) {
    return InvalidArgument("--reference applies to --images only (video frames are decoded and stored as PNG)");
  }
  return Status::Ok();
}

namespace {

// One frame read from the source, before it is stored.
struct SourceFrame {
  int64_t source_index = 0;
  std::string source_name;  // file name, empty for video
  std::string origin;       // for messages: the file path, or "VIDEO frame N"
  std::string bytes;        // encoded image
  std::string path;         // absolute path for --reference
  std::optional<double> timestamp;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int64_t ExpectedCount() const = 0;  // -1 when unknown
  // Next selected frame; std::nullopt at the end.
  virtual StatusOr<std::optional<SourceFrame>> Next() = 0;
};

class ImageFolderSource : public FrameSource {
 public:
  ImageFolderSource(std::vector<fs::path> files, int every, int64_t max_frames, bool reference)
      : files_(std::move(files)), every_(every), reference_(reference) {
    int64_t n = (int64_t(files_.size()) + every_ - 1) / every_;
    expected_ = max_frames > 0 ? std::min(n, max_frames) : n;
  }
  int64_t ExpectedCount() const override { return expected_; }
  StatusOr<std::optional<SourceFrame>> Next() override {
    if (emitted_ >= expected_) return std::optional<SourceFrame>();
    const int64_t i = emitted_ * every_;
    ++emitted_;
    SourceFrame f;
    f.source_index = i;
    f.source_name = files_[size_t(i)].filename().string();
    f.origin = files_[size_t(i)].string();
    VMAP_ASSIGN_OR_RETURN(f.bytes, ReadFileBytes(files_[size_t(i)]));
    if (reference_) {
      std::error_code ec;
      const fs::path abs = fs::canonical(files_[size_t(i)], ec);
      if (ec) return IoError(f.origin + ": " + ec.message());
      f.path = abs.string();
    }
    return std::optional<SourceFrame>(std::move(f));
  }

 private:
  std::vector<fs::path> files_;
  int every_;
  bool reference_;
  int64_t expected_ = 0;
  int64_t emitted_ = 0;
};

class VideoSource : public FrameSource {
 public:
  VideoSource(fs::path path, int every, int64_t max_frames) : path_(std::move(path)), every_(every), max_(max_frames) {}
  Status Open() {
    try {
      if (!cap_.open(path_.string(), cv::CAP_ANY) || !cap_.isOpened()) {
        return InvalidArgument(path_.string() + ": cannot open as a video (unknown format or damaged file)");
      }
    } catch (const cv::Exception& e) {
      return InvalidArgument(path_.string() + ": cannot open as a video: " + e.what());
    }
    const double n = cap_.get(cv::CAP_PROP_FRAME_COUNT);
    if (n > 0) {
      int64_t sel = (int64_t(n) + every_ - 1) / every_;
      expected_ = max_ > 0 ? std::min(sel, max_) : sel;
    }
    return Status::Ok();
  }
  int64_t ExpectedCount() const override { return expected_; }
  StatusOr<std::optional<SourceFrame>> Next() override {
    if (max_ > 0 && emitted_ >= max_) return std::optional<SourceFrame>();
    cv::Mat frame;
    try {
      // Skip to the next selected frame.
      while (next_index_ % every_ != 0) {
        if (!cap_.grab()) return std::optional<SourceFrame>();
        ++next_index_;
      }
      if (!cap_.read(frame) || frame.empty()) return std::optional<SourceFrame>();
    } catch (const cv::Exception& e) {
      return Corruption(path_.string() + ": frame " + std::to_string(next_index_) + ": " + e.what());
    }
    SourceFrame f;
    f.source_index = next_index_;
    f.origin = path_.string() + " frame " + std::to_string(next_index_);
    const double msec = cap_.get(cv::CAP_PROP_POS_MSEC);
    if (msec >= 0 && (msec > 0 || next_index_ == 0)) f.timestamp = msec / 1000.0;
    ++next_index_;
    ++emitted_;
    VMAP_ASSIGN_OR_RETURN(f.bytes, EncodePng(frame));
    return std::optional<SourceFrame>(std::move(f));
  }

 private:
  fs::path path_;
  int every_;
  int64_t max_;
  cv::VideoCapture cap_;
  int64_t expected_ = -1;
  int64_t emitted_ = 0;
  int64_t next_index_ = 0;
};

// Odometry rows keyed by source index. For image folders, rows naming a file are resolved to its
// position; a row naming no image of the source is an error.
StatusOr<std::map<int64_t, OdometryRow>> IndexOdometry(const std::vector<OdometryRow>& rows,
                                                       const std::vector<fs::path>* files,
                                                       const std::string& origin) {
  std::map<std::string, int64_t> by_name;
  if (files) {
    for (size_t i = 0; i < files->size(); ++i) by_name[(*files)[i].filename().string()] = int64_t(i);
  }
  std::map<int64_t, OdometryRow> out;
  for (const auto& r : rows) {
    int64_t index = 0;
    const std::string where = origin + ":" + std::to_string(r.line);
    if (r.index) {
      index = *r.index;
      if (files && index >= int64_t(files->size())) {
        return InvalidArgument(where + ": frame " + std::to_string(index) + " is past the last image (" +
                               std::to_string(files->size()) + " images)");
      }
    } else {
      if (!files) return InvalidArgument(where + ": a video's frames are named by index, not '" + r.name + "'");
      // Accept a bare file name or a path ending in one.
      auto it = by_name.find(fs::path(r.name).filename().string());
      if (it == by_name.end()) return InvalidArgument(where + ": frame '" + r.name + "' is not an image of the folder");
      index = it->second;
    }
    if (!out.emplace(index, r).second) {
      return InvalidArgument(where + ": frame " + std::to_string(index) + " is given twice (by name and index)");
    }
  }
  return out;
}

void RemoveMapFiles(const fs::path& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(path.string() + suffix, ec);
}

StatusOr<ImportResult> ImportInto(MapStore& store, const ImportOptions& o, FrameSource& source,
                                  const std::optional<Camera>& camera,
                                  const std::map<int64_t, OdometryRow>& odometry,
                                  const ImportProgressFn& progress, const std::atomic<bool>* cancel) {
  ImportResult result;
  VMAP_ASSIGN_OR_RETURN(const auto existing, store.FindSequence(o.name));
  if (existing && !o.replace) {
    return AlreadyExists(o.map_path.string() + ": sequence '" + o.name +
                         "' already exists (use --replace to overwrite it)");
  }
  VMAP_ASSIGN_OR_RETURN(auto txn, store.BeginWrite());
  if (existing) {
    VMAP_RETURN_IF_ERROR(store.DeleteSequence(existing->id));
    result.replaced = true;
  }
  std::optional<CameraId> camera_id;
  if (camera) {
    VMAP_ASSIGN_OR_RETURN(camera_id, store.FindOrAddCamera(*camera));
  }
  const int64_t total = source.ExpectedCount();
  int64_t index = 0;
  int width = 0, height = 0;
  std::string first_origin;
  SequenceId seq;
  while (true) {
    if (cancel && cancel->load()) return Cancelled("import interrupted; " + o.map_path.string() + " is unchanged");
    VMAP_ASSIGN_OR_RETURN(auto next, source.Next());
    if (!next) break;
    SourceFrame& sf = *next;
    auto enc = DetectImageEncoding(sf.bytes);
    if (!enc.ok()) return enc.status().WithContext(sf.origin);
    auto decoded = DecodeImage(sf.bytes);
    if (!decoded.ok()) return decoded.status().WithContext(sf.origin);
    const cv::Mat& px = decoded->pixels;
    if (index == 0) {
      width = px.cols;
      height = px.rows;
      first_origin = sf.origin;
      if (camera && (camera->width != width || camera->height != height)) {
        return InvalidArgument(o.camera_file.string() + ": calibration is for " + std::to_string(camera->width) +
                               "x" + std::to_string(camera->height) + " images but " + sf.origin + " is " +
                               std::to_string(width) + "x" + std::to_string(height));
      }
      NewSequence ns;
      ns.name = o.name;
      ns.source_kind = o.images_dir.empty() ? "video" : "images";
      ns.source = o.images_dir.empty() ? o.video_file.string() : o.images_dir.string();
      ns.camera = camera_id;
      ns.width = width;
      ns.height = height;
      VMAP_ASSIGN_OR_RETURN(seq, store.AddSequence(ns));
    } else if (px.cols != width || px.rows != height) {
      return InvalidArgument(sf.origin + ": image is " + std::to_string(px.cols) + "x" + std::to_string(px.rows) +
                             " but " + first_origin + " is " + std::to_string(width) + "x" +
                             std::to_string(height) + " (all frames of a sequence must have one size)");
    }
    FrameRecord f;
    f.sequence = seq;
    f.index = index;
    f.source_index = sf.source_index;
    f.source_name = sf.source_name;
    f.timestamp = sf.timestamp;
    if (auto it = odometry.find(sf.source_index); it != odometry.end()) {
      f.odometry = it->second.pose;
      if (it->second.timestamp) f.timestamp = it->second.timestamp;
      ++result.odometry_frames;
    }
    f.encoding = *enc;
    f.width = px.cols;
    f.height = px.rows;
    f.channels = px.channels();
    f.byte_size = int64_t(sf.bytes.size());
    f.sha256 = Sha256Hex(sf.bytes);
    f.image_path = sf.path;
    auto added = store.AddFrame(f, sf.bytes);
    if (!added.ok()) return added.status().WithContext(sf.origin);
    result.image_bytes += f.byte_size;
    ++index;
    if (progress) progress(index, total);
  }
  if (index == 0) {
    return InvalidArgument((o.images_dir.empty() ? o.video_file : o.images_dir).string() +
                           ": no frames to import");
  }
  if (cancel && cancel->load()) return Cancelled("import interrupted; " + o.map_path.string() + " is unchanged");
  VMAP_RETURN_IF_ERROR(txn->Commit());
  result.sequence = seq;
  result.frames = index;
  result.width = width;
  result.height = height;
  return result;
}

}  // namespace

StatusOr<ImportResult> RunImport(const ImportOptions& o, const ImportProgressFn& progress,
                                 const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  VMAP_RETURN_IF_ERROR(o.Validate());

  // Everything that can be checked without the map is checked first.
  std::optional<Camera> camera;
  if (!o.camera_file.empty()) {
    VMAP_ASSIGN_OR_RETURN(camera, LoadCameraYaml(o.camera_file));
  }
  std::vector<OdometryRow> odom_rows;
  if (!o.odometry_file.empty()) {
    VMAP_ASSIGN_OR_RETURN(odom_rows, LoadOdometryCsv(o.odometry_file));
  }
  std::unique_ptr<FrameSource> source;
  std::map<int64_t, OdometryRow> odometry;
  if (!o.images_dir.empty()) {
    VMAP_ASSIGN_OR_RETURN(auto files, ListFilesNatural(o.images_dir, {".png", ".jpg", ".jpeg"}));
    if (files.empty()) return InvalidArgument(o.images_dir.string() + ": no PNG or JPEG images in this folder");
    VMAP_ASSIGN_OR_RETURN(odometry, IndexOdometry(odom_rows, &files, o.odometry_file.string()));
    source = std::make_unique<ImageFolderSource>(std::move(files), o.every, o.max_frames, o.reference);
  } else {
    VMAP_ASSIGN_OR_RETURN(odometry, IndexOdometry(odom_rows, nullptr, o.odometry_file.string()));
    auto video = std::make_unique<VideoSource>(o.video_file, o.every, o.max_frames);
    std::error_code ec;
    if (!fs::exists(o.video_file, ec)) return NotFound(o.video_file.string() + ": no such file");
    VMAP_RETURN_IF_ERROR(video->Open());
    source = std::move(video);
  }

  std::error_code ec;
  const bool map_existed = fs::exists(o.map_path, ec);
  StatusOr<ImportResult> result = Internal("unreachable");
  {
    OpenOptions open;
    open.create_if_missing = true;
    auto store = MapStore::Open(o.map_path, open);
    if (!store.ok()) return store.status();
    result = ImportInto(**store, o, *source, camera, odometry, progress, cancel);
  }  // the store is closed (and the transaction rolled back) here
  if (!result.ok()) {
    if (!map_existed) RemoveMapFiles(o.map_path);
    return result;
  }
  result->created_map = !map_existed;
  result->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace vmap
