// The visual memory: one SQLite file holding cameras, teach sequences and their frames (and, as
// later migrations add them, key images, features, the graph, routes and navigation runs).
// MapStore is the only way into the file: nothing outside this module issues SQL.
//
// Opening a file applies the missing schema migrations in one transaction. A file written by a
// newer vmap, a SQLite file that is not a vmap map, or a file that is not SQLite is refused and
// left untouched. Files run in WAL mode with synchronous=NORMAL and foreign keys on.
//
// Thread safety: one MapStore per thread. Several processes may open the same file; writers
// are serialized by SQLite (a busy writer waits up to 5 s, then the call fails).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "libmap/core/image_io.h"
#include "libmap/core/matrix_blob.h"
#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

// The application_id of every vmap map ("VMAP" in ASCII).
inline constexpr int32_t kMapApplicationId = 0x564D4150;

// The newest schema version this build reads and writes.
int LatestSchemaVersion();

struct OpenOptions {
  bool create_if_missing = false;  // create an empty map when the file does not exist
  bool read_only = false;          // never write; a file needing migration is refused
};

struct NewSequence {
  std::string name;
  std::string source_kind;  // "images", "video", "robot" or "sim"
  std::string source;       // the folder or video path as given
  std::optional<CameraId> camera;
  int width = 0;  // pixels, the size of every frame
  int height = 0;
};

struct SequenceInfo {
  SequenceId id;
  std::string name;
  std::string source_kind;
  std::string source;
  std::optional<CameraId> camera_id;
  std::optional<Camera> camera;
  int width = 0;
  int height = 0;
  std::string created_at;  // ISO 8601 UTC
  int64_t frame_count = 0;
  int64_t odometry_frames = 0;    // frames whose odometry pose is known
  int64_t referenced_frames = 0;  // frames stored as a path (--reference) rather than bytes
  int64_t image_bytes = 0;        // sum of the encoded sizes of the frames
};

// A frame's metadata (everything but the image bytes).
struct FrameRecord {
  FrameId id;  // set by the store
  SequenceId sequence;
  int64_t index = 0;         // 0-based position in the sequence
  int64_t source_index = 0;  // position in the source
  std::string source_name;   // file name; empty for video frames
  std::optional<double> timestamp;  // seconds
  std::optional<Pose2> odometry;
  ImageEncoding encoding = ImageEncoding::kPng;
  int width = 0, height = 0, channels = 0;
  int64_t byte_size = 0;
  std::string sha256;      // hex
  std::string image_path;  // absolute path when referenced; empty when the bytes are stored
};

// A key image: a frame of a sequence chosen as a node of the visual memory.
struct KeyImageRecord {
  KeyId id;  // set by the store
  SequenceId sequence;
  FrameId frame;          // the source frame
  int64_t key_index = 0;  // 0, 1, ... in teaching order
  std::string family;     // "mi", "lines" or "lines+points"
  ImageEncoding encoding = ImageEncoding::kPng;
  int width = 0, height = 0, channels = 0;
  // Filled by ListKeyImages from the source frame and the stored features (ignored on add):
  int64_t frame_index = 0;
  std::optional<Pose2> odometry;
  std::vector<std::pair<std::string, int64_t>> feature_counts;  // (kind, count), by kind
};

// Features of one kind of a key image: one geometry row per feature (e.g. line segments f32
// N x 4: x1 y1 x2 y2 pixels; points f32 N x 4: x y size angle) and optional descriptors, one row
// per feature. Layouts per kind are in schema/FORMAT.md.
struct FeatureSet {
  std::string kind;  // "lines", "fast", "orb", ...
  MatrixBlob geometry;
  std::optional<MatrixBlob> descriptors;
};

struct EdgeRecord {
  EdgeId id;  // set by the store
  KeyId from, to;
  std::string kind;  // "sequence", "junction" or "manual"
  double cost = 1.0;  // metres when known
  int64_t shared_features = 0;
};

// Why a junction or manual edge exists (schema v3 `link_evidence`; FORMAT.md).
struct LinkEvidence {
  std::string method = "manual";       // "auto" (link --auto) or "manual"
  std::string role = "manual";         // "merge", "diverge" or "manual"
  std::string verification = "none";   // "essential", "homography", "lines", "mi" or "none"
  int64_t matches = 0;                 // features matched between the two key images
  int64_t inliers = 0;                 // matches surviving the geometric verification
  int64_t consistent_pairs = 0;        // verified pairs (i+k, j+k) of the shared stretch
  double slope = 1.0;                  // the stretch's key indices of the other run per key of this one
  double score = 0.0;                  // the pair's verified overlap, 0..1
};

// An edge with its evidence, as the graph tools list them.
struct LinkRecord {
  EdgeRecord edge;
  std::optional<LinkEvidence> evidence;  // none for sequence edges
};

// The light index of every key image of the map: what the graph needs of a node.
struct KeyNode {
  KeyId id;
  SequenceId sequence;
  int64_t key_index = 0;
  std::string family;
};

// A name given to a key image (`mapctl place`).
struct PlaceRecord {
  std::string name;
  KeyId key;
  std::string created_at;  // set by the store
};

// How a planned route was planned (schema v3 `planned_routes`).
struct PlannedRouteInfo {
  std::string from, to;          // the nodes as the user named them
  std::vector<std::string> via;  // stops in between
  double cost_m = 0.0;
  int64_t graph_revision = 0;    // MapStore::GraphRevision() when it was planned
};

struct RouteRecord {
  RouteId id;  // set by the store
  std::string name;
  std::string family;
  std::optional<SequenceId> sequence;  // the teach run it follows, if any
  std::string created_at;              // set by the store
  std::vector<KeyId> keys;             // in driving order
  std::optional<PlannedRouteInfo> planned;  // set for routes planned across the graph
};

// Distance driven up to each frame, metres: the odometry path length from frame 0 (steps between
// two frames of which one has no odometry count 0). `complete` is set to whether every frame has
// odometry.
std::vector<double> CumulativeOdometryDistance(const std::vector<FrameRecord>& frames, bool* complete = nullptr);

// A write transaction. Commit() makes its changes durable; destroying it without Commit() rolls
// them back. At most one is open per MapStore.
class Transaction {
 public:
  virtual ~Transaction() = default;
  virtual Status Commit() = 0;
};

// Called with (done, total) while a long check runs.
using ProgressFn = std::function<void(int64_t done, int64_t total)>;

class MapStore {
 public:
  virtual ~MapStore() = default;

  // Opens (or creates) the map at `path`. Errors name the file.
  static StatusOr<std::unique_ptr<MapStore>> Open(const std::filesystem::path& path,
                                                  const OpenOptions& options = {});

  virtual const std::filesystem::path& path() const = 0;
  virtual int schema_version() const = 0;

  virtual StatusOr<std::unique_ptr<Transaction>> BeginWrite() = 0;

  // Cameras. FindOrAddCamera returns the id of an identical stored camera when there is one.
  virtual StatusOr<CameraId> FindOrAddCamera(const Camera& camera) = 0;
  virtual StatusOr<Camera> GetCamera(CameraId id) = 0;

  // Sequences. Names are unique. DeleteSequence removes its frames (and every record that later
  // migrations hang on it) and cameras no other sequence uses.
  virtual StatusOr<SequenceId> AddSequence(const NewSequence& sequence) = 0;
  virtual Status DeleteSequence(SequenceId id) = 0;
  virtual StatusOr<std::optional<SequenceInfo>> FindSequence(const std::string& name) = 0;
  virtual StatusOr<std::vector<SequenceInfo>> ListSequences() = 0;

  // Frames. With frame.image_path empty, `bytes` are stored; otherwise `bytes` is ignored and the
  // path, size and hash are kept. Indices must be added in order 0, 1, 2, ...
  virtual StatusOr<FrameId> AddFrame(const FrameRecord& frame, std::string_view bytes) = 0;
  virtual StatusOr<std::vector<FrameRecord>> ListFrames(SequenceId sequence) = 0;
  virtual StatusOr<FrameRecord> GetFrame(SequenceId sequence, int64_t index) = 0;
  // The encoded image of a frame: the stored bytes, or the referenced file after checking that
  // its size and SHA-256 are those recorded at import (Corruption / NotFound otherwise).
  virtual StatusOr<std::string> ReadFrameImage(const FrameRecord& frame) = 0;

  // Key images. DeleteKeyImages removes a sequence's key images with their features, the edges
  // that touch them and every route that uses one of them.
  virtual StatusOr<KeyId> AddKeyImage(const KeyImageRecord& key, std::string_view image) = 0;
  virtual Status DeleteKeyImages(SequenceId sequence) = 0;
  virtual StatusOr<std::vector<KeyImageRecord>> ListKeyImages(SequenceId sequence) = 0;
  virtual StatusOr<std::string> ReadKeyImage(KeyId key) = 0;

  // Features of a key image; PutFeatures replaces a set of the same kind.
  virtual Status PutFeatures(KeyId key, const FeatureSet& features) = 0;
  virtual StatusOr<std::vector<FeatureSet>> GetFeatures(KeyId key) = 0;

  // Every key image of the map, lightly (no images, no features), ordered by key id.
  virtual StatusOr<std::vector<KeyNode>> ListKeyNodes() = 0;

  // The graph. AddEdge refuses (InvalidArgument) an edge whose key images are missing or equal,
  // or that exists already with the same kind. DeleteEdge removes an edge with its evidence.
  virtual StatusOr<EdgeId> AddEdge(const EdgeRecord& edge) = 0;
  virtual StatusOr<std::vector<EdgeRecord>> ListEdges() = 0;
  virtual Status DeleteEdge(EdgeId edge) = 0;
  // The evidence of a junction or manual edge; replaces an earlier one.
  virtual Status PutLinkEvidence(EdgeId edge, const LinkEvidence& evidence) = 0;
  // Every edge with its evidence, ordered by edge id.
  virtual StatusOr<std::vector<LinkRecord>> ListLinks() = 0;
  // Pairs `mapctl unlink` rejected; AddRejectedLink is idempotent, RemoveRejectedLink too.
  virtual Status AddRejectedLink(KeyId from, KeyId to) = 0;
  virtual Status RemoveRejectedLink(KeyId from, KeyId to) = 0;
  virtual StatusOr<std::vector<std::pair<KeyId, KeyId>>> ListRejectedLinks() = 0;
  // Counts every change to the edges (a trigger of schema v3): a planned route keeps the value it
  // was planned at.
  virtual StatusOr<int64_t> GraphRevision() = 0;

  // Places. PutPlace names a key image (replacing the place of that name); DeletePlace returns
  // whether there was one.
  virtual Status PutPlace(const std::string& name, KeyId key) = 0;
  virtual StatusOr<bool> DeletePlace(const std::string& name) = 0;
  virtual StatusOr<std::vector<PlaceRecord>> ListPlaces() = 0;

  // Routes. PutRoute replaces a route of the same name. DeleteRoute and RenameRoute return
  // whether the route existed; renaming onto an existing name is InvalidArgument.
  virtual StatusOr<RouteId> PutRoute(const RouteRecord& route) = 0;
  virtual StatusOr<std::optional<RouteRecord>> FindRoute(const std::string& name) = 0;
  virtual StatusOr<std::vector<RouteRecord>> ListRoutes() = 0;
  virtual StatusOr<bool> DeleteRoute(const std::string& name) = 0;
  virtual StatusOr<bool> RenameRoute(const std::string& name, const std::string& new_name) = 0;

  // SQLite's integrity and foreign-key checks plus vmap's own consistency rules (frame indices
  // contiguous, sizes agree with the sequence and camera, stored and referenced images match
  // their recorded size and hash). Returns the problems found; empty when the map is clean.
  virtual StatusOr<std::vector<std::string>> Check(const ProgressFn& progress = {}) = 0;

  // Bytes on disk: the database file plus its WAL.
  virtual int64_t SizeOnDisk() const = 0;
};

}  // namespace vmap
