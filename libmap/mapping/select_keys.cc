#include "libmap/mapping/select_keys.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "libmap/core/image_io.h"
#include "libmap/core/matrix_blob.h"
#include "libmap/store/map_store.h"

namespace vmap {

Status SelectKeysOptions::Validate() const {
  if (map_path.empty()) return InvalidArgument("no map file given");
  if (sequence.empty()) return InvalidArgument("--sequence must not be empty");
  if (max_orb_points < 0) return InvalidArgument("--max-orb-points must not be negative");
  if (prepare_threads < 1 || prepare_threads > 16) return InvalidArgument("--threads must be 1..16");
  return thresholds.Validate();
}

namespace {

// Decodes and prepares frames on worker threads, ahead of the tracking, and hands them out in
// sequence order. Each worker owns a FramePreparer (the line detector is not thread-safe) and takes
// the next frame not yet taken, at most kAhead frames past the one the tracking waits for (that
// bounds the memory). Owns the store while it runs (its reads are serialized): the caller must not
// use the store until Join().
class FramePipeline {
 public:
  FramePipeline(MapStore& store, std::vector<FrameRecord> frames, KeyFamily family,
                const SelectionThresholds& t, int workers)
      : store_(store), frames_(std::move(frames)) {
    for (int i = 0; i < std::max(1, workers); ++i) {
      preparers_.push_back(std::make_unique<FramePreparer>(family, t, /*current_only=*/true));
    }
  }
  ~FramePipeline() { Join(); }

  void Start() {
    for (auto& p : preparers_) {
      threads_.emplace_back([this, preparer = p.get()] { Run(*preparer); });
    }
  }
  // The next prepared frame in sequence order, or the error that stopped the pipeline there.
  StatusOr<PreparedFrame> Next() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [this] { return done_.count(next_out_) > 0; });
    auto it = done_.find(next_out_);
    StatusOr<PreparedFrame> f = std::move(it->second);
    done_.erase(it);
    if (f.ok()) ++next_out_;
    cv_.notify_all();
    return f;
  }
  void Join() {
    {
      std::lock_guard lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  }

 private:
  void Run(const FramePreparer& preparer) {
    for (;;) {
      size_t i = 0;
      {
        std::unique_lock lock(mu_);
        cv_.wait(lock, [this] {
          return stop_ || failed_ || next_take_ >= frames_.size() ||
                 next_take_ < next_out_ + kAhead;
        });
        if (stop_ || failed_ || next_take_ >= frames_.size()) return;
        i = next_take_++;
      }
      StatusOr<PreparedFrame> p = Load(frames_[i], preparer);
      {
        std::lock_guard lock(mu_);
        // The frames before a failed one were all taken already: Next() still gets them first.
        if (!p.ok()) failed_ = true;
        done_.emplace(i, std::move(p));
      }
      cv_.notify_all();
    }
  }
  StatusOr<PreparedFrame> Load(const FrameRecord& f, const FramePreparer& preparer) {
    const std::string what = "frame " + std::to_string(f.index);
    StatusOr<std::string> bytes = [&] {
      std::lock_guard lock(store_mu_);
      return store_.ReadFrameImage(f);
    }();
    if (!bytes.ok()) return bytes.status();
    auto decoded = DecodeImage(*bytes);
    if (!decoded.ok()) return decoded.status().WithContext(store_.path().string() + ": " + what);
    return preparer.Prepare(f.index, decoded->pixels);
  }

  static constexpr size_t kAhead = 6;
  MapStore& store_;
  std::mutex store_mu_;  // MapStore is used by one thread at a time
  const std::vector<FrameRecord> frames_;
  std::vector<std::unique_ptr<FramePreparer>> preparers_;
  std::vector<std::thread> threads_;
  std::mutex mu_;
  std::condition_variable cv_;
  size_t next_take_ = 0;                            // guarded by mu_: the next frame a worker takes
  size_t next_out_ = 0;                             // guarded by mu_: the next frame Next() returns
  std::map<size_t, StatusOr<PreparedFrame>> done_;  // guarded by mu_: prepared, not yet returned
  bool failed_ = false;                             // guarded by mu_: a frame failed, take no more
  bool stop_ = false;                               // guarded by mu_
};

// A key image chosen by the selection, with what is stored for it.
struct ChosenKey {
  int64_t frame_index = 0;
  std::string image_png;  // grayscale
  int width = 0, height = 0;
  std::vector<FeatureSet> features;
  int shared_with_next = 0;     // features shared with the next key image
  int threshold_with_next = 0;  // the selection threshold they were held to
  bool forced_next = false;     // the next key image is the very next frame and shares less
};

StatusOr<ChosenKey> Choose(const PreparedFrame& f, KeyFamily family, const KeyTracker& tracker, int max_orb) {
  ChosenKey k;
  k.frame_index = f.index;
  k.width = f.gray.cols;
  k.height = f.gray.rows;
  VMAP_ASSIGN_OR_RETURN(k.image_png, EncodePng(f.gray));
  if (family == KeyFamily::kMi) return k;
  // Lines: f32 N x 4 (x1 y1 x2 y2), LBD u8 N x 32 (schema/FORMAT.md, key_features).
  const DetectedLines& lines = *f.lines;
  cv::Mat segs(lines.size(), 4, CV_32F);
  for (int i = 0; i < lines.size(); ++i) {
    const auto& s = lines.segments[size_t(i)];
    segs.at<float>(i, 0) = float(s.start.x());
    segs.at<float>(i, 1) = float(s.start.y());
    segs.at<float>(i, 2) = float(s.end.x());
    segs.at<float>(i, 3) = float(s.end.y());
  }
  FeatureSet fl{"lines", {}, std::nullopt};
  VMAP_ASSIGN_OR_RETURN(fl.geometry, MatrixBlobFromMat(segs));
  if (lines.size() > 0) {
    VMAP_ASSIGN_OR_RETURN(fl.descriptors, MatrixBlobFromMat(lines.descriptors));
  } else {
    fl.descriptors = MatrixBlob{0, 32, ElementType::kU8, {}};
  }
  k.features.push_back(std::move(fl));
  if (family == KeyFamily::kLinesPoints) {
    const auto& corners = tracker.key_corners();
    cv::Mat c(int(corners.size()), 4, CV_32F, cv::Scalar(0));
    for (size_t i = 0; i < corners.size(); ++i) {
      c.at<float>(int(i), 0) = corners[i].x;
      c.at<float>(int(i), 1) = corners[i].y;
    }
    FeatureSet fc{"fast", {}, std::nullopt};
    VMAP_ASSIGN_OR_RETURN(fc.geometry, MatrixBlobFromMat(c));
    k.features.push_back(std::move(fc));
    if (max_orb > 0) {
      const DescribedPoints orb = DetectOrb(f.gray, max_orb);
      cv::Mat g(orb.size(), 4, CV_32F, cv::Scalar(0));
      for (int i = 0; i < orb.size(); ++i) {
        g.at<float>(i, 0) = orb.points[size_t(i)].x;
        g.at<float>(i, 1) = orb.points[size_t(i)].y;
        g.at<float>(i, 3) = -1.0f;
      }
      FeatureSet fo{"orb", {}, std::nullopt};
      VMAP_ASSIGN_OR_RETURN(fo.geometry, MatrixBlobFromMat(g));
      if (orb.size() > 0) {
        VMAP_ASSIGN_OR_RETURN(fo.descriptors, MatrixBlobFromMat(orb.descriptors));
      } else {
        fo.descriptors = MatrixBlob{0, 32, ElementType::kU8, {}};
      }
      k.features.push_back(std::move(fo));
    }
  }
  return k;
}

}  // namespace

StatusOr<SelectKeysResult> RunSelectKeys(const SelectKeysOptions& o, const SelectKeysProgressFn& progress,
                                         const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  VMAP_RETURN_IF_ERROR(o.Validate());
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const auto seq, store->FindSequence(o.sequence));
  if (!seq) return NotFound(o.map_path.string() + ": no sequence named '" + o.sequence + "'");
  VMAP_ASSIGN_OR_RETURN(const std::vector<FrameRecord> frames, store->ListFrames(seq->id));
  if (frames.size() < 2) {
    return InvalidArgument(o.map_path.string() + ": sequence '" + o.sequence + "' has " +
                           std::to_string(frames.size()) + " frame(s); at least 2 are needed");
  }
  SelectKeysResult result;
  result.route = o.route.empty() ? o.sequence : o.route;
  Camera camera;
  if (seq->camera) {
    camera = *seq->camera;
  } else {
    camera.width = seq->width;
    camera.height = seq->height;
    camera.fx = camera.fy = seq->width;
    camera.cx = 0.5 * (seq->width - 1);
    camera.cy = 0.5 * (seq->height - 1);
    result.camera_assumed = true;
  }

  // Odometry distance along the sequence, for the spacing cap and the edge costs.
  bool odometry = false;
  const std::vector<double> along = CumulativeOdometryDistance(frames, &odometry);
  const double max_spacing = o.thresholds.max_spacing_m;

  // Selection (the store belongs to the pipeline thread until Join).
  std::vector<ChosenKey> keys;
  {
    FramePipeline pipeline(*store, frames, o.family, o.thresholds, o.prepare_threads);
    pipeline.Start();
    auto tracker = MakeKeyTracker(o.family, o.thresholds, camera);
    const int64_t total = int64_t(frames.size());
    VMAP_ASSIGN_OR_RETURN(PreparedFrame key, pipeline.Next());
    VMAP_RETURN_IF_ERROR(tracker->Reset(key));
    PreparedFrame previous = key;  // I_c-1
    TrackStep last;                // the key image against I_c-1
    // Adds `f` (the tracker already reset on it) as a key image; the edge from the previous key
    // image gets what `last` measured between them.
    auto add_key = [&](const PreparedFrame& f, bool forced) -> Status {
      VMAP_ASSIGN_OR_RETURN(ChosenKey k, Choose(f, o.family, *tracker, o.max_orb_points));
      if (!keys.empty()) {
        keys.back().shared_with_next = last.shared();
        keys.back().threshold_with_next = last.threshold;
        keys.back().forced_next = forced;
      }
      keys.push_back(std::move(k));
      return Status::Ok();
    };
    VMAP_RETURN_IF_ERROR(add_key(key, false));  // the first frame is always a key image
    if (progress) progress(1, total);
    for (int64_t c = 1; c < total; ++c) {
      if (cancel && cancel->load()) {
        return Cancelled("selection interrupted; the key images of '" + o.sequence + "' are unchanged");
      }
      VMAP_ASSIGN_OR_RETURN(PreparedFrame current, pipeline.Next());
      VMAP_ASSIGN_OR_RETURN(TrackStep step, tracker->Step(current));
      // The spacing cap (a vmap rule, SelectionThresholds::max_spacing_m): I_c lies too far past
      // the key image along the odometry, so I_c-1 becomes one, as when the features run out.
      bool too_far = max_spacing > 0 && odometry &&
                     along[size_t(current.index)] - along[size_t(keys.back().frame_index)] > max_spacing;
      // The rotation cap (SelectionThresholds::max_rotation_rad), the same in heading.
      if (o.thresholds.max_rotation_rad > 0 && odometry) {
        const auto& a = frames[size_t(current.index)].odometry;
        const auto& b = frames[size_t(keys.back().frame_index)].odometry;
        if (a && b && std::abs(std::remainder(a->theta - b->theta, 2 * M_PI)) > o.thresholds.max_rotation_rad) too_far = true;
      }
      if (!step.similar || too_far) {
        // I_c-1 becomes the new key image (6.2.2) and I_c is measured against it. When I_c-1 is
        // the key image already, or does not represent I_c either, the view changed too much
        // between two frames and I_c is a key image too ("forced": the rule cannot hold there).
        if (previous.index != keys.back().frame_index) {
          VMAP_RETURN_IF_ERROR(tracker->Reset(previous));
          VMAP_RETURN_IF_ERROR(add_key(previous, false));
          VMAP_ASSIGN_OR_RETURN(step, tracker->Step(current));
        }
        if (!step.similar) {
          last = step;
          VMAP_RETURN_IF_ERROR(tracker->Reset(current));
          VMAP_RETURN_IF_ERROR(add_key(current, true));
          step = TrackStep{};
        }
      }
      last = step;
      previous = std::move(current);
      if (progress) progress(c + 1, total);
    }
    if (keys.back().frame_index != previous.index) {  // the last frame
      VMAP_RETURN_IF_ERROR(tracker->Reset(previous));
      VMAP_RETURN_IF_ERROR(add_key(previous, false));
    }
    pipeline.Join();
  }
  result.frames_read = int64_t(frames.size());


  // Everything is written in one transaction, replacing the previous selection.
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  VMAP_ASSIGN_OR_RETURN(const auto old_keys, store->ListKeyImages(seq->id));
  result.replaced = !old_keys.empty();
  VMAP_RETURN_IF_ERROR(store->DeleteKeyImages(seq->id));
  RouteRecord route;
  route.name = result.route;
  route.family = KeyFamilyName(o.family);
  route.sequence = seq->id;
  for (size_t i = 0; i < keys.size(); ++i) {
    const ChosenKey& k = keys[i];
    KeyImageRecord r;
    r.sequence = seq->id;
    r.frame = frames[size_t(k.frame_index)].id;
    r.key_index = int64_t(i);
    r.family = KeyFamilyName(o.family);
    r.encoding = ImageEncoding::kPng;
    r.width = k.width;
    r.height = k.height;
    r.channels = 1;
    VMAP_ASSIGN_OR_RETURN(const KeyId id, store->AddKeyImage(r, k.image_png));
    for (const auto& f : k.features) VMAP_RETURN_IF_ERROR(store->PutFeatures(id, f));
    if (!route.keys.empty()) {
      const ChosenKey& prev = keys[i - 1];
      EdgeRecord e;
      e.from = route.keys.back();
      e.to = id;
      e.kind = "sequence";
      e.cost = odometry ? along[size_t(k.frame_index)] - along[size_t(prev.frame_index)] : 1.0;
      e.shared_features = prev.shared_with_next;
      VMAP_RETURN_IF_ERROR(store->AddEdge(e).status());
      result.shared.push_back(prev.shared_with_next);
      result.thresholds.push_back(prev.threshold_with_next);
      result.forced.push_back(prev.forced_next);
      if (odometry) result.spacing_m.push_back(e.cost);
    }
    route.keys.push_back(id);
    result.key_frames.push_back(k.frame_index);
  }
  VMAP_RETURN_IF_ERROR(store->PutRoute(route).status());
  if (cancel && cancel->load()) return Cancelled("selection interrupted; the key images of '" + o.sequence + "' are unchanged");
  VMAP_RETURN_IF_ERROR(txn->Commit());
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.frames_per_second = result.seconds > 0 ? double(result.frames_read) / result.seconds : 0.0;
  return result;
}

}  // namespace vmap
