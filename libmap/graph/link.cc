#include "libmap/graph/link.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <unordered_map>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "libmap/core/image_io.h"
#include "libmap/features/lines.h"
#include "libmap/features/points.h"
#include "libmap/geometry/essential.h"
#include "libmap/graph/graph.h"
#include "libmap/mapping/key_features.h"
#include "libmap/similarity/mutual_information.h"
#include "libmap/similarity/thumbnail.h"

namespace vmap {

Status LinkOptions::Validate() const {
  if (shortlist < 1) return InvalidArgument("--shortlist must be >= 1");
  if (!(min_similarity >= -1.0 && min_similarity <= 1.0)) return InvalidArgument("--min-similarity must be in [-1, 1]");
  if (min_consistent_pairs < 2) return InvalidArgument("--min-consistent-pairs must be >= 2");
  if (!(min_stretch_m >= 0)) return InvalidArgument("--min-stretch must be >= 0");
  if (!(loop_min_separation_m > 0)) return InvalidArgument("--loop-separation must be > 0");
  if (!(place_radius_m > 0)) return InvalidArgument("--place-radius must be > 0");
  if (!(loop_drift >= 0 && loop_drift <= 1)) return InvalidArgument("--loop-drift must be in [0, 1]");
  if (min_point_inliers < 5) return InvalidArgument("--min-point-inliers must be >= 5");
  if (!(min_point_inlier_ratio >= 0 && min_point_inlier_ratio <= 1)) return InvalidArgument("--min-inlier-ratio must be in [0, 1]");
  if (min_line_matches < 1) return InvalidArgument("--min-line-matches must be >= 1");
  if (!(min_mi_ratio > 0 && min_mi_ratio <= 1)) return InvalidArgument("--min-mi-ratio must be in (0, 1]");
  if (!(max_yaw_rad > 0 && max_yaw_rad <= 3.2)) return InvalidArgument("--max-yaw must be in (0, pi]");
  if (threads < 1 || threads > 64) return InvalidArgument("--threads must be in 1..64");
  if (!family.empty() && family != "mi" && family != "lines" && family != "lines+points") {
    return InvalidArgument("--features must be mi, lines or lines+points");
  }
  return Status::Ok();
}

namespace {

constexpr int kMiDownscale = 2;
constexpr int kOrbPoints = 1000;  // ORB points detected where a key image has none stored

// The steps (in key indices of the two runs) between consecutive pairs of a stretch: each run's
// key images are spaced by its own selection, and a pair whose key image has no mutual best
// partner leaves a gap of one or two.
// In a turn a run's key images are centimetres apart, and one key image of a run is the same place
// as two of the other's: (1, 0) and (0, 1).
constexpr std::pair<int, int> kChainSteps[] = {{1, 1}, {1, 2}, {2, 1}, {2, 2}, {1, 3}, {3, 1},
                                               {2, 3}, {3, 2}, {3, 3}, {1, 0}, {0, 1}};

// What verification needs of one key image, loaded once.
struct KeyData {
  KeyNode node;
  std::string name;        // SEQUENCE:INDEX
  Camera camera;
  cv::Mat thumbnail;       // ShortlistDescriptor
  DescribedPoints orb;     // lines+points
  DetectedLines lines;     // lines
  cv::Mat mi_image;        // MI: gray reduced by kMiDownscale
  double self_mi = 1.0;    // MI of mi_image with itself
  double spacing = 0.5;    // metres: mean of its run's sequence edges touching it (0.5 when unknown)
  double along = 0.0;      // metres along its run from its first key image (sequence edge costs)
  // The essential inliers with its run's key image place_radius_m away (none where that pair does
  // not verify: a turn).
  std::optional<int64_t> reference;
  std::optional<double> reference_measure;  // and minus its parallax
  std::optional<Pose2> odometry;  // its run's odometry at the key image
};

struct PairVerdict {
  bool accepted = false;   // the family's absolute thresholds hold (later: and the place tests)
  bool verified = false;   // the family's absolute thresholds hold
  std::string why;         // why not: "matches", "yaw", "inliers", "lines", "mi", "reference", "not nearest"
  // How near the views are, higher for nearer: minus their parallax (pixels); minus infinity
  // where the points do not verify.
  double measure = -std::numeric_limits<double>::infinity();
  LinkEvidence evidence;
};

// Runs fn(i) for i in [0, n) on `threads` threads; the first error wins.
Status ParallelFor(int64_t n, int threads, const std::function<Status(int64_t)>& fn,
                   const std::atomic<bool>* cancel) {
  std::atomic<int64_t> next{0};
  std::mutex mu;
  Status first = Status::Ok();
  auto worker = [&]() {
    for (;;) {
      if (cancel && cancel->load()) return;
      const int64_t i = next.fetch_add(1);
      if (i >= n) return;
      Status st = fn(i);
      if (!st.ok()) {
        std::lock_guard<std::mutex> lock(mu);
        if (first.ok()) first = st;
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  const int t = int(std::min<int64_t>(threads, std::max<int64_t>(n, 1)));
  for (int i = 1; i < t; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (cancel && cancel->load()) return Cancelled("interrupted; the map is unchanged");
  return first;
}

// The camera of a run's key images: its calibration, or (as select-keys assumes) f = the image
// width with the principal point at the centre.
Camera CameraOf(const SequenceInfo& q) {
  if (q.camera) return *q.camera;
  Camera c;
  c.width = q.width;
  c.height = q.height;
  c.fx = c.fy = q.width;
  c.cx = 0.5 * (q.width - 1);
  c.cy = 0.5 * (q.height - 1);
  return c;
}

// Key id -> the mean cost of the sequence edges touching it (its run's local key spacing, metres).
std::map<int64_t, double> SequenceSpacing(const std::vector<EdgeRecord>& edges) {
  std::map<int64_t, std::pair<double, int>> sum;
  for (const auto& e : edges) {
    if (e.kind != "sequence") continue;
    for (const KeyId k : {e.from, e.to}) {
      sum[k.value].first += e.cost;
      sum[k.value].second += 1;
    }
  }
  std::map<int64_t, double> out;
  for (const auto& [k, s] : sum) out[k] = s.first / s.second;
  return out;
}

// What verification needs of `d` (its node set): the decoded key image's thumbnail, and the
// family's features, read from the store where they are stored (ORB points for lines + points,
// LBD lines for lines) and computed otherwise (ORB points for lines and MI, MI's reduced image).
Status LoadKeyData(MapStore& store, KeyData* d) {
  const std::string& family = d->node.family;
  const std::string where = store.path().string() + ": key image " + d->name;
  VMAP_ASSIGN_OR_RETURN(const std::string bytes, store.ReadKeyImage(d->node.id));
  auto img = DecodeImage(bytes);
  if (!img.ok()) return img.status().WithContext(where);
  cv::Mat gray = img->pixels;
  if (gray.channels() == 3) cv::cvtColor(gray, gray, cv::COLOR_BGR2GRAY);
  else if (gray.channels() == 4) cv::cvtColor(gray, gray, cv::COLOR_BGRA2GRAY);
  d->thumbnail = ShortlistDescriptor(gray);
  if (family != "lines+points") d->orb = DetectOrb(gray, kOrbPoints);
  if (family == "mi") {
    cv::resize(gray, d->mi_image, cv::Size(gray.cols / kMiDownscale, gray.rows / kMiDownscale), 0, 0, cv::INTER_AREA);
    auto self = MutualInformation(d->mi_image, d->mi_image);
    if (!self.ok()) return self.status().WithContext(where);
    d->self_mi = *self;
    return Status::Ok();
  }
  VMAP_ASSIGN_OR_RETURN(const auto features, store.GetFeatures(d->node.id));
  for (const auto& f : features) {
    if (family == "lines+points" && f.kind == "orb") {
      auto orb = OrbFromFeatures(f, d->node.id);
      if (!orb.ok()) return orb.status().WithContext(store.path().string());
      d->orb = std::move(*orb);
    } else if (family == "lines" && f.kind == "lines") {
      auto l = LinesFromFeatures(f, gray.cols, gray.rows, d->node.id);
      if (!l.ok()) return l.status().WithContext(store.path().string());
      d->lines = std::move(*l);
    }
  }
  if (family == "lines+points" && d->orb.size() == 0) d->orb = DetectOrb(gray, kOrbPoints);
  if (family == "lines" && d->lines.size() == 0 && d->lines.descriptors.empty()) d->lines.descriptors = cv::Mat(0, 32, CV_8U);
  return Status::Ok();
}

// What the essential matrix says of two views: the rotation about the camera's vertical axis
// between them (cv::recoverPose picks the decomposition that puts the inliers in front of both
// cameras), and their parallax: the median, over the inliers, of how far a point of b moved from
// its place in a once b's rotation is taken out (pixels). The parallax grows with the distance
// between the two camera centres (for one scene): the pair of views with the least is the
// nearest.
struct EssentialMotion {
  double yaw = 0.0;       // rad
  double parallax = 0.0;  // pixels
};
EssentialMotion MotionOf(const EssentialRansacResult& e, const std::vector<cv::Point2f>& pa,
                         const std::vector<cv::Point2f>& pb, const Camera& camera) {
  EssentialMotion m;
  std::vector<cv::Point2d> na, nb;
  for (size_t i = 0; i < pa.size(); ++i) {
    if (!e.inlier_mask[i]) continue;
    na.emplace_back((pa[i].x - camera.cx) / camera.fx, (pa[i].y - camera.cy) / camera.fy);
    nb.emplace_back((pb[i].x - camera.cx) / camera.fx, (pb[i].y - camera.cy) / camera.fy);
  }
  if (na.size() < 5) return m;
  cv::Mat E(3, 3, CV_64F), R, t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) E.at<double>(r, c) = e.essential(r, c);
  }
  cv::recoverPose(E, na, nb, cv::Mat::eye(3, 3, CV_64F), R, t);
  if (R.empty()) return m;
  // Camera frame: x right, y down, z forward; a turn about y moves the optical axis in x-z.
  m.yaw = std::atan2(R.at<double>(0, 2), R.at<double>(2, 2));
  // x_b ~ R x_a + t, so R^T x_b ~ x_a + R^T t: what is left after the rotation is the parallax.
  std::vector<double> d;
  for (size_t i = 0; i < na.size(); ++i) {
    const cv::Mat xb = (cv::Mat_<double>(3, 1) << nb[i].x, nb[i].y, 1.0);
    const cv::Mat r = R.t() * xb;
    const double z = r.at<double>(2);
    if (z <= 1e-6) continue;
    d.push_back(camera.fx * std::hypot(r.at<double>(0) / z - na[i].x, r.at<double>(1) / z - na[i].y));
  }
  if (!d.empty()) {
    std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
    m.parallax = d[d.size() / 2];
  }
  return m;
}

class Verifier {
 public:
  explicit Verifier(const LinkOptions& o) : o_(o) {}

  // Every family's pairs are checked geometrically by their points (the key images' stored ORB
  // points for lines + points; for the other families ORB points detected on their key images):
  // line matches and MI also hold between views of a symmetric corridor facing opposite ways, or
  // of two corridors alike. The family's own measure must hold too, since navigation uses that
  // family across the junction: lines, the verified LBD matches; MI, the registered MI.
  PairVerdict Verify(const KeyData& a, const KeyData& b) const {
    PairVerdict v = VerifyPoints(a, b);
    if (!v.accepted) return v;
    if (a.node.family == "lines") {
      v.evidence.verification = "lines";
      const auto lines = MatchLines(a.lines, b.lines);
      v.accepted = int(lines.size()) >= o_.min_line_matches;
      if (!v.accepted) v.why = "lines";
    } else if (a.node.family == "mi") {
      v.evidence.verification = "mi";
      MiRegistrationOptions ro;
      ro.levels = 3;
      auto r = RegisterMi(b.mi_image, a.mi_image, ro);
      // A registration at the edge of its range is a view turned away, not the same view.
      const double max_shift = 0.15 * a.mi_image.cols;
      v.accepted = r.ok() && r->mi / std::max(a.self_mi, 1e-9) >= o_.min_mi_ratio && r->shift.norm() <= max_shift;
      if (!v.accepted) v.why = "mi";
    }
    return v;
  }

 private:
  // ORB matches, then the essential matrix's RANSAC inliers (a homography's where the views have
  // no baseline), and the views' yaw.
  PairVerdict VerifyPoints(const KeyData& a, const KeyData& b) const {
    PairVerdict v;
    v.evidence.method = "auto";
    v.evidence.verification = "essential";
    const auto matches = MatchDescribedPoints(a.orb, b.orb);
    v.evidence.matches = int64_t(matches.size());
    v.why = "matches";
    if (int(matches.size()) < o_.min_point_inliers) return v;
    std::vector<cv::Point2f> pa, pb;
    for (const auto& m : matches) {
      pa.push_back(a.orb.points[size_t(m.a)]);
      pb.push_back(b.orb.points[size_t(m.b)]);
    }
    ScopedOpenCvRngSeed seed;
    int inliers = 0;
    EssentialMotion motion;
    auto e = EstimateEssentialRansac(pa, pb, a.camera);
    if (e.ok()) {
      inliers = e->num_inliers;
      motion = MotionOf(*e, pa, pb, a.camera);
    }
    // Two views from (nearly) the same place have no baseline: the essential matrix's estimate
    // may fail there, and a homography explains them. Only then is one fitted.
    std::vector<uint8_t> mask;
    const cv::Mat h = 2 * inliers < int(matches.size()) ? cv::findHomography(pa, pb, cv::RANSAC, 3.0, mask, 2000, 0.999)
                                                        : cv::Mat();
    if (!h.empty()) {
      const int h_inliers = int(std::count(mask.begin(), mask.end(), uint8_t(1)));
      if (h_inliers > inliers) {
        inliers = h_inliers;
        v.evidence.verification = "homography";
        // Without a baseline the views differ by a rotation: the median horizontal shift of the
        // inliers is its yaw (x_b ~ x_a - fx tan(yaw)).
        // Its parallax is what the homography leaves: the noise of the points.
        std::vector<double> dx, residual;
        std::vector<cv::Point2f> mapped;
        cv::perspectiveTransform(pa, mapped, h);
        for (size_t i = 0; i < mask.size(); ++i) {
          if (!mask[i]) continue;
          dx.push_back(pb[i].x - pa[i].x);
          residual.push_back(std::hypot(pb[i].x - mapped[i].x, pb[i].y - mapped[i].y));
        }
        std::nth_element(dx.begin(), dx.begin() + long(dx.size() / 2), dx.end());
        std::nth_element(residual.begin(), residual.begin() + long(residual.size() / 2), residual.end());
        motion.yaw = std::atan2(-dx[dx.size() / 2], a.camera.fx);
        motion.parallax = residual[residual.size() / 2];
      }
    }
    // "Facing the same way": a view turned further shares the scene only at the image's edge
    // (two legs of a corner seeing one wall), which no robot can drive between.
    v.why = "yaw";
    if (std::abs(motion.yaw) > o_.max_yaw_rad) return v;
    v.evidence.inliers = inliers;
    v.measure = -motion.parallax;
    const double denom = double(std::max(1, std::min(a.orb.size(), b.orb.size())));
    v.evidence.score = std::clamp(double(inliers) / denom, 0.0, 1.0);
    v.accepted = inliers >= o_.min_point_inliers && double(inliers) >= o_.min_point_inlier_ratio * double(matches.size());
    v.why = v.accepted ? "" : "inliers";
    return v;
  }

 private:
  const LinkOptions& o_;
};

// A verified pair of key images: positions in one family's key list, a < b.
struct PairKey {
  int32_t a, b;
  friend bool operator<(const PairKey& x, const PairKey& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; }
  friend bool operator==(const PairKey& x, const PairKey& y) { return x.a == y.a && x.b == y.b; }
};

struct Stretch {
  std::vector<std::pair<int32_t, int32_t>> pairs;  // (position in run A, position in run B), in order
};

}  // namespace

StatusOr<LinkResult> RunLinkAuto(const LinkOptions& o, const LinkProgressFn& progress,
                                 const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  VMAP_RETURN_IF_ERROR(o.Validate());
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const auto nodes, store->ListKeyNodes());
  VMAP_ASSIGN_OR_RETURN(const auto sequences, store->ListSequences());
  VMAP_ASSIGN_OR_RETURN(const auto links, store->ListLinks());
  VMAP_ASSIGN_OR_RETURN(const auto rejected_list, store->ListRejectedLinks());
  std::map<int64_t, const SequenceInfo*> seq_by_id;
  for (const auto& q : sequences) seq_by_id[q.id.value] = &q;
  std::set<std::pair<int64_t, int64_t>> rejected, manual;
  for (const auto& [f, t] : rejected_list) rejected.insert({f.value, t.value});
  std::map<std::pair<int64_t, int64_t>, double> seq_cost;  // (from, to) -> sequence edge cost
  std::vector<EdgeRecord> edge_records;
  for (const auto& l : links) {
    edge_records.push_back(l.edge);
    if (l.edge.kind == "sequence") seq_cost[{l.edge.from.value, l.edge.to.value}] = l.edge.cost;
    if (l.edge.kind == "manual") manual.insert({l.edge.from.value, l.edge.to.value});
  }
  const std::map<int64_t, double> spacing = SequenceSpacing(edge_records);

  LinkResult result;
  // Key images by family, each family's ordered by (sequence, key index).
  std::map<std::string, std::vector<KeyData>> families;
  for (const auto& n : nodes) {
    if (!o.family.empty() && n.family != o.family) continue;
    KeyData d;
    d.node = n;
    families[n.family].push_back(std::move(d));
  }
  for (auto& [family, keys] : families) {
    std::sort(keys.begin(), keys.end(), [](const KeyData& x, const KeyData& y) {
      return x.node.sequence != y.node.sequence ? x.node.sequence < y.node.sequence : x.node.key_index < y.node.key_index;
    });
    result.key_images += int64_t(keys.size());
  }
  // Every key image is loaded (decoded, thumbnail, the family's features) and its pairs verified;
  // progress counts both passes.
  std::atomic<int64_t> done{0};
  const int64_t total = 2 * result.key_images;
  std::mutex progress_mu;
  auto tick = [&]() {
    const int64_t d = done.fetch_add(1) + 1;
    if (progress) {
      std::lock_guard<std::mutex> lock(progress_mu);
      progress(d, total);
    }
  };

  std::vector<FoundLink> found;
  const Verifier verifier(o);
  for (auto& [family, keys] : families) {
    // Load. Each thread opens its own store connection (a MapStore is one per thread).
    std::mutex store_mu;
    std::vector<std::unique_ptr<MapStore>> readers(size_t(o.threads));
    for (auto& r : readers) {
      OpenOptions ro;
      ro.read_only = true;
      VMAP_ASSIGN_OR_RETURN(r, MapStore::Open(o.map_path, ro));
    }
    int reader_next = 0;
    std::map<std::thread::id, int> slot_of;
    auto reader_for_thread = [&]() -> MapStore& {
      std::lock_guard<std::mutex> lock(store_mu);
      auto it = slot_of.find(std::this_thread::get_id());
      if (it == slot_of.end()) it = slot_of.emplace(std::this_thread::get_id(), reader_next++).first;
      return *readers[size_t(it->second)];
    };
    // Each run's odometry at its key images (the loop gate below).
    {
      std::map<int64_t, std::optional<Pose2>> odometry;
      std::set<int64_t> runs;
      for (const auto& d : keys) runs.insert(d.node.sequence.value);
      for (const int64_t q : runs) {
        VMAP_ASSIGN_OR_RETURN(const auto records, store->ListKeyImages(SequenceId{q}));
        for (const auto& r : records) odometry[r.id.value] = r.odometry;
      }
      for (auto& d : keys) d.odometry = odometry[d.node.id.value];
    }
    VMAP_RETURN_IF_ERROR(ParallelFor(int64_t(keys.size()), o.threads, [&](int64_t i) -> Status {
      KeyData& d = keys[size_t(i)];
      const SequenceInfo* q = seq_by_id.at(d.node.sequence.value);
      d.name = q->name + ":" + std::to_string(d.node.key_index);
      d.camera = CameraOf(*q);
      if (auto it = spacing.find(d.node.id.value); it != spacing.end()) d.spacing = it->second;
      VMAP_RETURN_IF_ERROR(LoadKeyData(reader_for_thread(), &d));
      tick();
      return Status::Ok();
    }, cancel));
    readers.clear();

    // Distances along each run (its sequence edges' costs), and each key image's reference: how
    // many essential inliers it shares with its own run's key image place_radius_m ahead (behind,
    // at the run's end). A pair of two runs is one place only where it shares at least as many:
    // in a corridor whose far end stays in view, views metres apart still share features, fewer
    // the farther; and two places alike share fewer than one place seen twice.
    for (size_t i = 0; i < keys.size(); ++i) {
      if (i == 0 || keys[i].node.sequence != keys[i - 1].node.sequence) continue;
      auto it = seq_cost.find({keys[i - 1].node.id.value, keys[i].node.id.value});
      keys[i].along = keys[i - 1].along + (it != seq_cost.end() ? it->second : 1.0);
    }
    {
      std::vector<std::pair<int, int>> refs;
      for (int i = 0; i < int(keys.size()); ++i) {
        int best = -1;
        double best_err = 0;
        for (int dir : {1, -1}) {
          for (int j = i + dir; j >= 0 && j < int(keys.size()) && keys[size_t(j)].node.sequence == keys[size_t(i)].node.sequence;
               j += dir) {
            const double err = std::abs(std::abs(keys[size_t(j)].along - keys[size_t(i)].along) - o.place_radius_m);
            if (best < 0 || err < best_err) best = j, best_err = err;
            if (std::abs(keys[size_t(j)].along - keys[size_t(i)].along) > o.place_radius_m) break;
          }
          if (best >= 0 && std::abs(keys[size_t(best)].along - keys[size_t(i)].along) >= 0.5 * o.place_radius_m) break;
        }
        if (best >= 0) refs.push_back({i, best});
      }
      std::vector<double> measure(refs.size()), parallax(refs.size());
      VMAP_RETURN_IF_ERROR(ParallelFor(int64_t(refs.size()), o.threads, [&](int64_t r) -> Status {
        const PairVerdict v = verifier.Verify(keys[size_t(refs[size_t(r)].first)], keys[size_t(refs[size_t(r)].second)]);
        measure[size_t(r)] = v.evidence.inliers > 0 ? double(v.evidence.inliers) : std::numeric_limits<double>::quiet_NaN();
        parallax[size_t(r)] = v.measure;
        return Status::Ok();
      }, cancel));
      for (size_t r = 0; r < refs.size(); ++r) {
        if (!std::isnan(measure[r])) {
          keys[size_t(refs[r].first)].reference = int64_t(measure[r]);
          keys[size_t(refs[r].first)].reference_measure = parallax[r];
        }
      }
    }

    // 1. Shortlist: thumbnails as rows of a matrix, their correlations block by block.
    const int n = int(keys.size());
    const int dim = keys.empty() ? 0 : int(keys[0].thumbnail.total());
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> desc(n, dim);
    for (int i = 0; i < n; ++i) {
      const cv::Mat& t = keys[size_t(i)].thumbnail;
      std::copy(t.ptr<float>(), t.ptr<float>() + dim, desc.row(i).data());
    }
    auto eligible = [&](int i, int j) {
      if (i == j) return false;
      const auto& a = keys[size_t(i)].node;
      const auto& b = keys[size_t(j)].node;
      if (a.sequence != b.sequence) return true;
      const KeyData& x = keys[size_t(i)];
      const KeyData& y = keys[size_t(j)];
      const double travelled = std::abs(x.along - y.along);
      if (travelled < o.loop_min_separation_m) return false;
      // Within one run the odometry bounds where a loop can close: its drift grows with the
      // distance driven between the two visits.
      if (x.odometry && y.odometry) {
        const double d = std::hypot(x.odometry->x - y.odometry->x, x.odometry->y - y.odometry->y);
        const double dth = std::abs(std::remainder(x.odometry->theta - y.odometry->theta, 2 * M_PI));
        if (d > o.place_radius_m + o.loop_drift * travelled) return false;
        if (dth > o.max_yaw_rad + o.loop_drift * travelled) return false;
      }
      return true;
    };
    std::set<PairKey> candidates;
    constexpr int kBlock = 256;
    for (int r0 = 0; r0 < n; r0 += kBlock) {
      const int rows = std::min(kBlock, n - r0);
      const Eigen::MatrixXf sim = desc.middleRows(r0, rows) * desc.transpose();
      for (int r = 0; r < rows; ++r) {
        const int i = r0 + r;
        std::vector<std::pair<float, int>> best;
        for (int j = 0; j < n; ++j) {
          if (!eligible(i, j) || sim(r, j) < o.min_similarity) continue;
          best.emplace_back(sim(r, j), j);
        }
        const size_t k = std::min(best.size(), size_t(o.shortlist));
        std::partial_sort(best.begin(), best.begin() + long(k), best.end(),
                          [](const auto& x, const auto& y) { return x.first != y.first ? x.first > y.first : x.second < y.second; });
        for (size_t c = 0; c < k; ++c) candidates.insert({std::min(i, best[c].second), std::max(i, best[c].second)});
      }
    }
    result.pairs_shortlisted += int64_t(candidates.size());

    // 2. Verification, then growth along the runs from the accepted pairs.
    std::map<PairKey, PairVerdict> verdicts;
    // (sequence, key index) -> position in `keys`
    std::map<std::pair<int64_t, int64_t>, int> position;
    for (int i = 0; i < n; ++i) position[{keys[size_t(i)].node.sequence.value, keys[size_t(i)].node.key_index}] = i;
    auto verify_all = [&](const std::vector<PairKey>& pairs) -> Status {
      std::vector<PairVerdict> out(pairs.size());
      VMAP_RETURN_IF_ERROR(ParallelFor(int64_t(pairs.size()), o.threads, [&](int64_t p) -> Status {
        const KeyData& a = keys[size_t(pairs[size_t(p)].a)];
        const KeyData& b = keys[size_t(pairs[size_t(p)].b)];
        PairVerdict v = verifier.Verify(a, b);
        v.verified = v.accepted;
        for (const KeyData* k : {&a, &b}) {
          if (v.accepted && ((k->reference && v.evidence.inliers < *k->reference) ||
                             (k->reference_measure && v.measure < *k->reference_measure))) {
            v.accepted = false;
            v.why = "reference";
          }
        }
        out[size_t(p)] = v;
        return Status::Ok();
      }, cancel));
      for (size_t p = 0; p < pairs.size(); ++p) verdicts[pairs[p]] = out[p];
      result.pairs_verified += int64_t(pairs.size());
      return Status::Ok();
    };
    std::vector<PairKey> batch(candidates.begin(), candidates.end());
    while (!batch.empty()) {
      VMAP_RETURN_IF_ERROR(verify_all(batch));
      std::set<PairKey> next;
      for (const auto& pk : batch) {
        if (!verdicts[pk].accepted) continue;
        const auto& a = keys[size_t(pk.a)].node;
        const auto& b = keys[size_t(pk.b)].node;
        // The diagonal steps a stretch grows by, and the pair's row and column neighbours that
        // tell whether it is the best of its row and column.
        for (const auto& [di, dj] : {std::pair{1, 1}, {-1, -1}, {1, 2}, {2, 1}, {-1, -2}, {-2, -1}, {0, 1}, {0, -1},
                                     {1, 0}, {-1, 0}}) {
          auto ia = position.find({a.sequence.value, a.key_index + di});
          auto ib = position.find({b.sequence.value, b.key_index + dj});
          if (ia == position.end() || ib == position.end() || !eligible(ia->second, ib->second)) continue;
          const PairKey q{std::min(ia->second, ib->second), std::max(ia->second, ib->second)};
          if (!verdicts.count(q)) next.insert(q);
        }
      }
      batch.assign(next.begin(), next.end());
    }
    for (int i = 0; i < n; ++i) tick();

    // Where a run's views overlap another's over metres (a corridor whose far end stays in view),
    // a key image verifies with several of the other run's key images around its place; its place
    // is the best of them. A pair is kept where it is the best, by the verification's measure, of
    // each of its key images against the other run's key images within 2 place_radius_m along that
    // run (ties to the lower index): local maxima, so that a run passing a place twice (a loop,
    // or a second run along it) keeps both.
    {
      std::map<int, std::vector<std::pair<int, double>>> partners;  // position -> (other, measure)
      for (const auto& [pk, v] : verdicts) {
        if (!v.accepted) continue;
        partners[pk.a].push_back({pk.b, v.measure});
        partners[pk.b].push_back({pk.a, v.measure});
      }
      auto is_local_best = [&](int x, int y, double m) {
        for (const auto& [z, mz] : partners[x]) {
          if (z == y || keys[size_t(z)].node.sequence != keys[size_t(y)].node.sequence) continue;
          if (std::abs(keys[size_t(z)].along - keys[size_t(y)].along) > 2 * o.place_radius_m) continue;
          if (mz > m || (mz == m && z < y)) return false;
        }
        return true;
      };
      std::vector<PairKey> drop;
      for (const auto& [pk, v] : verdicts) {
        if (v.accepted && !(is_local_best(pk.a, pk.b, v.measure) && is_local_best(pk.b, pk.a, v.measure))) {
          drop.push_back(pk);
        }
      }
      for (const auto& pk : drop) {
        verdicts[pk].accepted = false;
        verdicts[pk].why = "not nearest";
      }
    }

    // 3. Stretches: per ordered pair of runs (A before B, or A = B with i < j), the accepted pairs
    // as (i, j) key indices, chained by the longest path through the steps of kChainSteps.
    std::map<std::pair<int64_t, int64_t>, std::map<std::pair<int64_t, int64_t>, PairKey>> by_runs;
    for (const auto& [pk, v] : verdicts) {
      if (o.report_pairs) {
        result.pairs.push_back({keys[size_t(pk.a)].node.id, keys[size_t(pk.b)].node.id, keys[size_t(pk.a)].name,
                                keys[size_t(pk.b)].name, v.accepted, v.why, std::isfinite(v.measure) ? -v.measure : -1.0,
                                v.evidence});
      }
      if (!v.accepted) continue;
      ++result.pairs_accepted;
      int pa = pk.a, pb = pk.b;
      const auto* na = &keys[size_t(pa)].node;
      const auto* nb = &keys[size_t(pb)].node;
      if (nb->sequence < na->sequence || (nb->sequence == na->sequence && nb->key_index < na->key_index)) {
        std::swap(na, nb);
        std::swap(pa, pb);
      }
      by_runs[{na->sequence.value, nb->sequence.value}][{na->key_index, nb->key_index}] = PairKey{pa, pb};
    }
    for (auto& [runs, pairs] : by_runs) {
      // Longest chain ending at each pair, in (i, j) order.
      std::map<std::pair<int64_t, int64_t>, std::pair<int, std::pair<int64_t, int64_t>>> chain;  // len, prev
      for (const auto& [ij, pk] : pairs) {
        int best_len = 1;
        std::pair<int64_t, int64_t> prev{-1, -1};
        for (const auto& [di, dj] : kChainSteps) {
          auto it = chain.find({ij.first - di, ij.second - dj});
          if (it != chain.end() && it->second.first + 1 > best_len) {
            best_len = it->second.first + 1;
            prev = it->first;
          }
        }
        chain[ij] = {best_len, prev};
      }
      // Take the longest chains first; a pair serves one stretch.
      std::set<std::pair<int64_t, int64_t>> used;
      std::vector<std::pair<int, std::pair<int64_t, int64_t>>> ends;
      for (const auto& [ij, c] : chain) ends.push_back({c.first, ij});
      std::sort(ends.begin(), ends.end(), [](const auto& x, const auto& y) {
        return x.first != y.first ? x.first > y.first : x.second < y.second;
      });
      for (const auto& [len, end] : ends) {
        if (len < o.min_consistent_pairs || used.count(end)) continue;
        std::vector<std::pair<int64_t, int64_t>> path;
        for (auto ij = end; ij.first >= 0 && !used.count(ij); ij = chain[ij].second) path.push_back(ij);
        std::reverse(path.begin(), path.end());
        if (int(path.size()) < o.min_consistent_pairs) continue;
        for (const auto& ij : path) used.insert(ij);
        // Extend the stretch at both ends while the next pair outward verifies and its views are
        // as near (by parallax) as the stretch's median pair: where two runs come together or part
        // in a turn, the views of one place share fewer inliers than each shares with its own
        // run's key image a metre away, so the place tests above leave the ends out; but next to
        // a stretch the sequence is established already.
        {
          std::vector<double> parallax;
          for (const auto& ij : path) {
            const PairKey pk = pairs.at(ij);
            parallax.push_back(-verdicts.at(PairKey{std::min(pk.a, pk.b), std::max(pk.a, pk.b)}).measure);
          }
          std::nth_element(parallax.begin(), parallax.begin() + long(parallax.size() / 2), parallax.end());
          const double limit = parallax[parallax.size() / 2];
          for (const int dir : {-1, 1}) {
            for (;;) {
              const auto end = dir < 0 ? path.front() : path.back();
              std::optional<std::pair<int64_t, int64_t>> best;
              PairKey best_pk{};
              double best_measure = -std::numeric_limits<double>::infinity();
              for (const auto& [di, dj] : {std::pair{1, 1}, {1, 0}, {0, 1}, {1, 2}, {2, 1}}) {
                const std::pair<int64_t, int64_t> ij{end.first + dir * di, end.second + dir * dj};
                if (used.count(ij)) continue;
                auto ia = position.find({runs.first, ij.first});
                auto ib = position.find({runs.second, ij.second});
                if (ia == position.end() || ib == position.end() || !eligible(ia->second, ib->second)) continue;
                const PairKey q{std::min(ia->second, ib->second), std::max(ia->second, ib->second)};
                auto it = verdicts.find(q);
                if (it == verdicts.end()) {
                  PairVerdict v = verifier.Verify(keys[size_t(q.a)], keys[size_t(q.b)]);
                  v.verified = v.accepted;
                  ++result.pairs_verified;
                  it = verdicts.emplace(q, v).first;
                }
                const PairVerdict& v = it->second;
                if (!v.verified || -v.measure > limit || v.measure <= best_measure) continue;
                best = ij;
                best_pk = PairKey{ia->second, ib->second};
                best_measure = v.measure;
              }
              if (!best) break;
              used.insert(*best);
              pairs[*best] = best_pk;
              if (dir < 0) {
                path.insert(path.begin(), *best);
              } else {
                path.push_back(*best);
              }
            }
          }
        }
        const double di = double(path.back().first - path.front().first);
        const double dj = double(path.back().second - path.front().second);
        const double slope = di > 0 ? dj / di : 0.0;
        if (slope < 0.5 || slope > 2.0) continue;
        // Consistent over a distance, not only over key images: in a turn, three pairs of key
        // images span centimetres, and two corners that look alike pass them.
        const KeyData& first_a = keys[size_t(pairs.at(path.front()).a)];
        const KeyData& last_a = keys[size_t(pairs.at(path.back()).a)];
        const KeyData& first_b = keys[size_t(pairs.at(path.front()).b)];
        const KeyData& last_b = keys[size_t(pairs.at(path.back()).b)];
        if (std::abs(last_a.along - first_a.along) < o.min_stretch_m ||
            std::abs(last_b.along - first_b.along) < o.min_stretch_m) {
          continue;
        }
        ++result.stretches;
        // 4. Junction edges at the merge point (first pair) and the diverge point (last), each way.
        // The merge point is the stretch's first pair whose views are no farther apart (by
        // parallax) than three times the stretch's median, the diverge point its last such pair: where
        // the runs turn apart their last pair may see one scene from a metre apart.
        std::vector<double> stretch_parallax;
        auto parallax_of = [&](const std::pair<int64_t, int64_t>& ij) {
          const PairKey pk = pairs.at(ij);
          return -verdicts.at(PairKey{std::min(pk.a, pk.b), std::max(pk.a, pk.b)}).measure;
        };
        for (const auto& ij : path) stretch_parallax.push_back(parallax_of(ij));
        std::nth_element(stretch_parallax.begin(), stretch_parallax.begin() + long(stretch_parallax.size() / 2),
                         stretch_parallax.end());
        const double near_limit = 3.0 * stretch_parallax[stretch_parallax.size() / 2];
        size_t first = 0, last = path.size() - 1;
        while (first < last && parallax_of(path[first]) > near_limit) ++first;
        while (last > first && parallax_of(path[last]) > near_limit) --last;
        const auto merge_pair = path[first];
        const auto diverge_pair = path[last];
        for (const auto& [ij, role] : {std::pair{merge_pair, "merge"}, {diverge_pair, "diverge"}}) {
          const PairKey pk = pairs.at(ij);
          const KeyData& a = keys[size_t(pk.a)];
          const KeyData& b = keys[size_t(pk.b)];
          const PairVerdict& v = verdicts.at(PairKey{std::min(pk.a, pk.b), std::max(pk.a, pk.b)});
          for (const auto& [x, y] : {std::pair{&a, &b}, {&b, &a}}) {
            FoundLink l;
            l.from = x->node.id;
            l.to = y->node.id;
            l.from_name = x->name;
            l.to_name = y->name;
            l.evidence = v.evidence;
            l.evidence.role = role;
            l.evidence.consistent_pairs = int64_t(path.size());
            l.evidence.slope = x == &a ? slope : (slope > 0 ? 1.0 / slope : 0.0);
            // A junction costs the distance its overlap implies: nothing for the same view, up to
            // the local key spacing as the shared features go.
            l.cost = (1.0 - l.evidence.score) * 0.5 * (x->spacing + y->spacing);
            if (rejected.count({l.from.value, l.to.value})) {
              ++result.skipped_rejected;
              continue;
            }
            if (manual.count({l.from.value, l.to.value})) {
              ++result.skipped_manual;
              continue;
            }
            found.push_back(std::move(l));
          }
        }
      }
    }
  }
  // The same pair can end two stretches (a short loop): keep one edge per (from, to).
  std::sort(found.begin(), found.end(), [](const FoundLink& x, const FoundLink& y) {
    return x.from != y.from ? x.from < y.from : x.to != y.to ? x.to < y.to : x.evidence.consistent_pairs > y.evidence.consistent_pairs;
  });
  found.erase(std::unique(found.begin(), found.end(),
                          [](const FoundLink& x, const FoundLink& y) { return x.from == y.from && x.to == y.to; }),
              found.end());

  if (cancel && cancel->load()) return Cancelled("link interrupted; the map is unchanged");
  if (!o.dry_run) {
    VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
    for (const auto& l : links) {
      if (l.edge.kind != "junction") continue;
      if (!o.family.empty()) {
        auto it = std::find_if(nodes.begin(), nodes.end(), [&](const KeyNode& k) { return k.id == l.edge.from; });
        if (it != nodes.end() && it->family != o.family) continue;
      }
      VMAP_RETURN_IF_ERROR(store->DeleteEdge(l.edge.id));
      ++result.removed;
    }
    for (const auto& l : found) {
      EdgeRecord e;
      e.from = l.from;
      e.to = l.to;
      e.kind = "junction";
      e.cost = l.cost;
      e.shared_features = l.evidence.inliers;
      VMAP_ASSIGN_OR_RETURN(const EdgeId id, store->AddEdge(e));
      VMAP_RETURN_IF_ERROR(store->PutLinkEvidence(id, l.evidence));
    }
    if (cancel && cancel->load()) return Cancelled("link interrupted; the map is unchanged");
    VMAP_RETURN_IF_ERROR(txn->Commit());
  }
  result.junctions = std::move(found);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.key_images_per_second = result.seconds > 0 ? double(result.key_images) / result.seconds : 0.0;
  return result;
}

namespace {

// The graph and the two nodes of a manual link or unlink, checked.
struct ManualPair {
  KeyId from, to;
  std::string from_name, to_name;
};

StatusOr<ManualPair> ResolvePair(MapStore& store, const MapGraph& graph, const ManualLinkOptions& o) {
  ManualPair p;
  auto a = graph.Resolve(o.from);
  if (!a.ok()) return a.status().WithContext(store.path().string());
  auto b = graph.Resolve(o.to);
  if (!b.ok()) return b.status().WithContext(store.path().string());
  p.from = *a;
  p.to = *b;
  p.from_name = graph.NameOf(p.from);
  p.to_name = graph.NameOf(p.to);
  if (p.from == p.to) return InvalidArgument(store.path().string() + ": " + p.from_name + " cannot be linked to itself");
  const GraphNode* na = graph.Find(p.from);
  const GraphNode* nb = graph.Find(p.to);
  if (na->family != nb->family) {
    return InvalidArgument(store.path().string() + ": " + p.from_name + " is a " + na->family + " key image and " +
                           p.to_name + " a " + nb->family + " one; only key images of one family are linked");
  }
  return p;
}

}  // namespace

StatusOr<ManualLinkResult> RunLinkManual(const ManualLinkOptions& o) {
  if (!(o.cost < 0 || std::isfinite(o.cost))) return InvalidArgument("--cost must be finite");
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  VMAP_ASSIGN_OR_RETURN(const ManualPair p, ResolvePair(*store, graph, o));
  for (const auto& e : graph.edges()) {
    const bool same = (e.from == p.from && e.to == p.to) || (o.both_ways && e.from == p.to && e.to == p.from);
    if (same && e.kind == EdgeKind::kManual) {
      return InvalidArgument(store->path().string() + ": a manual edge " + graph.NameOf(e.from) + " -> " +
                             graph.NameOf(e.to) + " exists already");
    }
  }
  // The evidence: the pair verified as link --auto would.
  LinkOptions lo;
  lo.map_path = o.map_path;
  const Verifier verifier(lo);
  KeyData data[2];
  VMAP_ASSIGN_OR_RETURN(const auto sequences, store->ListSequences());
  VMAP_ASSIGN_OR_RETURN(const auto all_edges, store->ListEdges());
  const std::map<int64_t, double> spacing = SequenceSpacing(all_edges);
  for (int s = 0; s < 2; ++s) {
    const GraphNode& n = *graph.Find(s == 0 ? p.from : p.to);
    KeyData& d = data[s];
    d.node = {n.key, n.sequence, n.key_index, n.family};
    d.name = graph.NameOf(n.key);
    for (const auto& q : sequences) {
      if (q.id == n.sequence) d.camera = CameraOf(q);
    }
    if (auto it = spacing.find(n.key.value); it != spacing.end()) d.spacing = it->second;
    VMAP_RETURN_IF_ERROR(LoadKeyData(*store, &d));
  }
  PairVerdict v = verifier.Verify(data[0], data[1]);
  v.evidence.method = "manual";
  v.evidence.role = "manual";
  ManualLinkResult result;
  std::vector<std::pair<const KeyData*, const KeyData*>> dirs{{&data[0], &data[1]}};
  if (o.both_ways) dirs.push_back({&data[1], &data[0]});
  for (const auto& [x, y] : dirs) {
    FoundLink l;
    l.from = x->node.id;
    l.to = y->node.id;
    l.from_name = graph.NameOf(l.from);
    l.to_name = graph.NameOf(l.to);
    l.evidence = v.evidence;
    l.cost = o.cost >= 0 ? o.cost : (1.0 - v.evidence.score) * 0.5 * (x->spacing + y->spacing);
    result.links.push_back(l);
  }
  if (o.dry_run) return result;
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  for (const auto& l : result.links) {
    VMAP_ASSIGN_OR_RETURN(const EdgeId id, store->AddEdge({{}, l.from, l.to, "manual", l.cost, l.evidence.inliers}));
    VMAP_RETURN_IF_ERROR(store->PutLinkEvidence(id, l.evidence));
    VMAP_RETURN_IF_ERROR(store->RemoveRejectedLink(l.from, l.to));
  }
  VMAP_RETURN_IF_ERROR(txn->Commit());
  return result;
}

StatusOr<ManualLinkResult> RunUnlink(const ManualLinkOptions& o) {
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const MapGraph graph, MapGraph::Load(*store));
  VMAP_ASSIGN_OR_RETURN(const ManualPair p, ResolvePair(*store, graph, o));
  ManualLinkResult result;
  std::vector<EdgeId> remove;
  for (const auto& e : graph.edges()) {
    if (e.kind == EdgeKind::kSequence) continue;
    const bool hit = (e.from == p.from && e.to == p.to) || (o.both_ways && e.from == p.to && e.to == p.from);
    if (!hit) continue;
    FoundLink l;
    l.from = e.from;
    l.to = e.to;
    l.from_name = graph.NameOf(e.from);
    l.to_name = graph.NameOf(e.to);
    l.cost = e.cost;
    result.links.push_back(l);
    remove.push_back(e.id);
  }
  if (remove.empty()) {
    return NotFound(store->path().string() + ": no junction or manual edge " + p.from_name + " -> " + p.to_name +
                    (o.both_ways ? " or back" : "") + " (sequence edges are changed by select-keys only)");
  }
  result.rejected = o.both_ways ? 2 : 1;
  if (o.dry_run) return result;
  VMAP_ASSIGN_OR_RETURN(auto txn, store->BeginWrite());
  for (const EdgeId id : remove) VMAP_RETURN_IF_ERROR(store->DeleteEdge(id));
  VMAP_RETURN_IF_ERROR(store->AddRejectedLink(p.from, p.to));
  if (o.both_ways) VMAP_RETURN_IF_ERROR(store->AddRejectedLink(p.to, p.from));
  VMAP_RETURN_IF_ERROR(txn->Commit());
  return result;
}

}  // namespace vmap
