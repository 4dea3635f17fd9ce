// SQLite implementation of MapStore. Every sqlite3_* call that can fail goes through Check(),
// which records the statement, the source line and sqlite3_errmsg in the returned Status.
#include <sqlite3.h>

#include <cerrno>
#include <cmath>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fstream>
#include <algorithm>
#include <map>
#include <system_error>

#include "libmap/core/files.h"
#include "libmap/core/sha256.h"
#include "libmap/store/map_store.h"
#include "libmap/store/migrations.h"

namespace vmap {

namespace fs = std::filesystem;

int LatestSchemaVersion() { return internal::Migrations().back().version; }

std::vector<double> CumulativeOdometryDistance(const std::vector<FrameRecord>& frames, bool* complete) {
  std::vector<double> along(frames.size(), 0.0);
  bool all = true;
  for (size_t i = 0; i < frames.size(); ++i) {
    all = all && frames[i].odometry.has_value();
    if (i == 0) continue;
    double step = 0.0;
    if (frames[i].odometry && frames[i - 1].odometry) {
      step = std::hypot(frames[i].odometry->x - frames[i - 1].odometry->x,
                        frames[i].odometry->y - frames[i - 1].odometry->y);
    }
    along[i] = along[i - 1] + step;
  }
  if (complete) *complete = all;
  return along;
}

namespace {

std::string NowIso8601() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

StatusCode CodeFor(int rc) {
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_FORMAT:
      return StatusCode::kCorruption;
    case SQLITE_IOERR:
    case SQLITE_FULL:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_READONLY:
      return StatusCode::kIoError;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return StatusCode::kFailedPrecondition;
    case SQLITE_CONSTRAINT:
      return StatusCode::kInvalidArgument;
    case SQLITE_INTERRUPT:
      return StatusCode::kCancelled;
    default:
      return StatusCode::kInternal;
  }
}

// A prepared statement owned by the store's cache; Reset() on every use.
class Statement {
 public:
  Statement(sqlite3* db, sqlite3_stmt* stmt, std::string sql) : db_(db), stmt_(stmt), sql_(std::move(sql)) {}
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  sqlite3_stmt* get() { return stmt_; }
  const std::string& sql() const { return sql_; }
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  std::string sql_;
};

class SqliteMapStore;

class SqliteTransaction : public Transaction {
 public:
  explicit SqliteTransaction(SqliteMapStore* store) : store_(store) {}
  ~SqliteTransaction() override;
  Status Commit() override;

 private:
  SqliteMapStore* store_;
  bool done_ = false;
};

class SqliteMapStore : public MapStore {
 public:
  SqliteMapStore(fs::path path, sqlite3* db, bool read_only)
      : path_(std::move(path)), db_(db), read_only_(read_only) {}
  ~SqliteMapStore() override {
    cache_.clear();
    sqlite3_close_v2(db_);
  }

  // Checks, sets up and migrates a freshly opened connection.
  Status Initialize();

  const fs::path& path() const override { return path_; }
  int schema_version() const override { return schema_version_; }

  StatusOr<std::unique_ptr<Transaction>> BeginWrite() override {
    if (in_transaction_) return FailedPrecondition("a transaction is already open on " + path_.string());
    VMAP_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE", __LINE__));
    in_transaction_ = true;
    return std::unique_ptr<Transaction>(new SqliteTransaction(this));
  }

  StatusOr<CameraId> FindOrAddCamera(const Camera& camera) override;
  StatusOr<Camera> GetCamera(CameraId id) override;
  StatusOr<SequenceId> AddSequence(const NewSequence& sequence) override;
  Status DeleteSequence(SequenceId id) override;
  StatusOr<std::optional<SequenceInfo>> FindSequence(const std::string& name) override;
  StatusOr<std::vector<SequenceInfo>> ListSequences() override;
  StatusOr<FrameId> AddFrame(const FrameRecord& frame, std::string_view bytes) override;
  StatusOr<std::vector<FrameRecord>> ListFrames(SequenceId sequence) override;
  StatusOr<FrameRecord> GetFrame(SequenceId sequence, int64_t index) override;
  StatusOr<std::string> ReadFrameImage(const FrameRecord& frame) override;
  StatusOr<KeyId> AddKeyImage(const KeyImageRecord& key, std::string_view image) override;
  Status DeleteKeyImages(SequenceId sequence) override;
  StatusOr<std::vector<KeyImageRecord>> ListKeyImages(SequenceId sequence) override;
  StatusOr<std::string> ReadKeyImage(KeyId key) override;
  Status PutFeatures(KeyId key, const FeatureSet& features) override;
  StatusOr<std::vector<FeatureSet>> GetFeatures(KeyId key) override;
  StatusOr<std::vector<KeyNode>> ListKeyNodes() override;
  StatusOr<EdgeId> AddEdge(const EdgeRecord& edge) override;
  StatusOr<std::vector<EdgeRecord>> ListEdges() override;
  Status DeleteEdge(EdgeId edge) override;
  Status PutLinkEvidence(EdgeId edge, const LinkEvidence& evidence) override;
  StatusOr<std::vector<LinkRecord>> ListLinks() override;
  Status AddRejectedLink(KeyId from, KeyId to) override;
  Status RemoveRejectedLink(KeyId from, KeyId to) override;
  StatusOr<std::vector<std::pair<KeyId, KeyId>>> ListRejectedLinks() override;
  StatusOr<int64_t> GraphRevision() override;
  Status PutPlace(const std::string& name, KeyId key) override;
  StatusOr<bool> DeletePlace(const std::string& name) override;
  StatusOr<std::vector<PlaceRecord>> ListPlaces() override;
  StatusOr<RouteId> PutRoute(const RouteRecord& route) override;
  StatusOr<std::optional<RouteRecord>> FindRoute(const std::string& name) override;
  StatusOr<std::vector<RouteRecord>> ListRoutes() override;
  StatusOr<bool> DeleteRoute(const std::string& name) override;
  StatusOr<bool> RenameRoute(const std::string& name, const std::string& new_name) override;
  StatusOr<std::vector<std::string>> Check(const ProgressFn& progress) override;
  int64_t SizeOnDisk() const override {
    std::error_code ec;
    int64_t total = 0;
    for (const char* suffix : {"", "-wal"}) {
      const auto n = fs::file_size(path_.string() + suffix, ec);
      if (!ec) total += int64_t(n);
    }
    return total;
  }

  // Used by SqliteTransaction.
  Status Exec(const char* sql, int line);
  void EndTransaction() { in_transaction_ = false; }

 private:
  Status Error(int rc, const std::string& what, int line) const {
    if (CodeFor(rc) == StatusCode::kCorruption) {
      return Corruption(path_.string() + ": the map file is damaged (" + sqlite3_errmsg(db_) + ", while " + what +
                        "; sqlite code " + std::to_string(rc) + ", sqlite_map_store.cc:" + std::to_string(line) +
                        "); restore it from a backup");
    }
    return Status(CodeFor(rc), path_.string() + ": " + what + ": " + sqlite3_errmsg(db_) +
                                   " (sqlite code " + std::to_string(rc) + ", sqlite_map_store.cc:" +
                                   std::to_string(line) + ")");
  }
  // Checks an sqlite3 return code; `what` names the statement.
  Status CheckRc(int rc, const std::string& what, int line) const {
    if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return Status::Ok();
    return Error(rc, what, line);
  }
  // The cached prepared statement for `sql`, reset and with bindings cleared.
  StatusOr<Statement*> Prepare(const char* sql, int line);
  // Steps a statement expected to produce no rows.
  Status StepDone(Statement* s, int line) {
    const int rc = sqlite3_step(s->get());
    Status st = rc == SQLITE_DONE ? Status::Ok() : Error(rc, "'" + s->sql() + "'", line);
    s->Reset();
    return st;
  }
  StatusOr<int64_t> QueryInt(const char* sql, int line);
  StatusOr<std::vector<SequenceInfo>> QuerySequences(const char* where_sql, const std::string* name);
  FrameRecord ReadFrameRow(sqlite3_stmt* s) const;
  StatusOr<std::vector<RouteRecord>> QueryRoutes(const std::string* name);
  Status CheckVisualMemory(std::vector<std::string>* problems);
  Status CheckGraph(std::vector<std::string>* problems);

  fs::path path_;
  sqlite3* db_;
  bool read_only_;
  int schema_version_ = 0;
  bool in_transaction_ = false;
  std::map<std::string, std::unique_ptr<Statement>> cache_;
};

SqliteTransaction::~SqliteTransaction() {
  if (!done_) {
    (void)store_->Exec("ROLLBACK", __LINE__);
    store_->EndTransaction();
  }
}

Status SqliteTransaction::Commit() {
  if (done_) return FailedPrecondition("transaction already finished");
  done_ = true;
  Status st = store_->Exec("COMMIT", __LINE__);
  if (!st.ok()) (void)store_->Exec("ROLLBACK", __LINE__);
  store_->EndTransaction();
  return st;
}

Status SqliteMapStore::Exec(const char* sql, int line) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
  if (rc == SQLITE_OK) return Status::Ok();
  std::string msg = err ? err : sqlite3_errmsg(db_);
  sqlite3_free(err);
  std::string shown(sql);
  if (shown.size() > 60) shown = shown.substr(0, 57) + "...";
  return Status(CodeFor(rc), path_.string() + ": '" + shown + "': " + msg + " (sqlite code " +
                                 std::to_string(rc) + ", sqlite_map_store.cc:" + std::to_string(line) + ")");
}

StatusOr<Statement*> SqliteMapStore::Prepare(const char* sql, int line) {
  auto it = cache_.find(sql);
  if (it != cache_.end()) {
    it->second->Reset();
    return it->second.get();
  }
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) return Error(rc, std::string("preparing '") + sql + "'", line);
  auto owned = std::make_unique<Statement>(db_, stmt, sql);
  Statement* raw = owned.get();
  cache_.emplace(sql, std::move(owned));
  return raw;
}

StatusOr<int64_t> SqliteMapStore::QueryInt(const char* sql, int line) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(sql, line));
  const int rc = sqlite3_step(s->get());
  if (rc != SQLITE_ROW) {
    Status st = Error(rc, std::string("'") + sql + "'", line);
    s->Reset();
    return st;
  }
  const int64_t v = sqlite3_column_int64(s->get(), 0);
  s->Reset();
  return v;
}

Status SqliteMapStore::Initialize() {
  VMAP_RETURN_IF_ERROR(CheckRc(sqlite3_busy_timeout(db_, 5000), "busy_timeout", __LINE__));
  // Reading the header pragmas does not write; nothing is changed before we know the file is ours.
  VMAP_ASSIGN_OR_RETURN(const int64_t app_id, QueryInt("PRAGMA application_id", __LINE__));
  VMAP_ASSIGN_OR_RETURN(const int64_t version, QueryInt("PRAGMA user_version", __LINE__));
  VMAP_ASSIGN_OR_RETURN(const int64_t objects, QueryInt("SELECT count(*) FROM sqlite_master", __LINE__));
  const bool empty = app_id == 0 && version == 0 && objects == 0;
  if (!empty && app_id != kMapApplicationId) {
    return InvalidArgument(path_.string() + ": a SQLite database but not a vmap map (application_id " +
                           std::to_string(app_id) + "); left untouched");
  }
  const int latest = LatestSchemaVersion();
  if (version > latest) {
    return NotSupported(path_.string() + ": written by a newer vmap (schema version " +
                        std::to_string(version) + "); this vmap supports schema versions up to " +
                        std::to_string(latest) + ". Upgrade vmap to open it.");
  }
  if (read_only_) {
    if (version < latest) {
      return FailedPrecondition(path_.string() + ": schema version " + std::to_string(version) +
                                " needs migrating to " + std::to_string(latest) +
                                "; open it once with a writing command (e.g. mapctl check)");
    }
    schema_version_ = int(version);
    return Exec("PRAGMA foreign_keys = ON", __LINE__);
  }
  VMAP_ASSIGN_OR_RETURN(Statement * jm, Prepare("PRAGMA journal_mode = WAL", __LINE__));
  {
    const int rc = sqlite3_step(jm->get());
    if (rc != SQLITE_ROW) {
      Status st = Error(rc, "PRAGMA journal_mode = WAL", __LINE__);
      jm->Reset();
      return st;
    }
    const std::string mode = reinterpret_cast<const char*>(sqlite3_column_text(jm->get(), 0));
    jm->Reset();
    if (mode != "wal") return IoError(path_.string() + ": cannot switch to WAL journal (got '" + mode + "')");
  }
  VMAP_RETURN_IF_ERROR(Exec("PRAGMA synchronous = NORMAL", __LINE__));
  VMAP_RETURN_IF_ERROR(Exec("PRAGMA foreign_keys = ON", __LINE__));
  if (version < latest) {
    // All missing migrations in one transaction: a failure leaves the file at its old version.
    VMAP_ASSIGN_OR_RETURN(auto txn, BeginWrite());
    for (const auto& m : internal::Migrations()) {
      if (m.version <= version) continue;
      Status st = Exec(m.sql, __LINE__);
      if (!st.ok()) return st.WithContext(std::string("migration ") + m.file);
      const std::string set_version = "PRAGMA user_version = " + std::to_string(m.version);
      VMAP_RETURN_IF_ERROR(Exec(set_version.c_str(), __LINE__));
    }
    const std::string set_app = "PRAGMA application_id = " + std::to_string(kMapApplicationId);
    VMAP_RETURN_IF_ERROR(Exec(set_app.c_str(), __LINE__));
    if (version == 0) {
      VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("INSERT INTO map_info(key, value) VALUES (?, ?)", __LINE__));
      for (const auto& [k, v] : {std::pair<std::string, std::string>{"created_by", "vmap " VMAP_VERSION},
                                 {"created_at", NowIso8601()}}) {
        sqlite3_bind_text(s->get(), 1, k.c_str(), -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(s->get(), 2, v.c_str(), -1, SQLITE_TRANSIENT);
        VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
      }
    }
    VMAP_RETURN_IF_ERROR(txn->Commit());
  }
  schema_version_ = latest;
  return Status::Ok();
}

// Binds the camera columns in the order name, width, height, fx, fy, cx, cy, distortion_count,
// distortion (parameters 1-9) of both the lookup and the insert.
void BindCamera(sqlite3_stmt* q, const Camera& c, const std::string& dist) {
  sqlite3_bind_text(q, 1, c.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(q, 2, c.width);
  sqlite3_bind_int(q, 3, c.height);
  sqlite3_bind_double(q, 4, c.fx);
  sqlite3_bind_double(q, 5, c.fy);
  sqlite3_bind_double(q, 6, c.cx);
  sqlite3_bind_double(q, 7, c.cy);
  sqlite3_bind_int(q, 8, int(c.distortion.size()));
  if (c.distortion.empty()) sqlite3_bind_null(q, 9);
  else sqlite3_bind_blob(q, 9, dist.data(), int(dist.size()), SQLITE_TRANSIENT);
}

StatusOr<CameraId> SqliteMapStore::FindOrAddCamera(const Camera& c) {
  const std::string dist(reinterpret_cast<const char*>(c.distortion.data()), c.distortion.size() * sizeof(double));
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
        "SELECT camera_id FROM cameras WHERE name = ? AND width = ? AND height = ? AND fx = ? AND "
        "fy = ? AND cx = ? AND cy = ? AND distortion_count = ? AND distortion IS ?", __LINE__));
    BindCamera(s->get(), c, dist);
    const int rc = sqlite3_step(s->get());
    if (rc == SQLITE_ROW) {
      const CameraId id{sqlite3_column_int64(s->get(), 0)};
      s->Reset();
      return id;
    }
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "finding a camera", __LINE__);
  }
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT INTO cameras(name, width, height, fx, fy, cx, cy, distortion_count, distortion) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", __LINE__));
  BindCamera(s->get(), c, dist);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return CameraId{sqlite3_last_insert_rowid(db_)};
}

StatusOr<Camera> SqliteMapStore::GetCamera(CameraId id) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT name, width, height, fx, fy, cx, cy, distortion_count, distortion FROM cameras "
      "WHERE camera_id = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, id.value);
  const int rc = sqlite3_step(s->get());
  if (rc != SQLITE_ROW) {
    Status st = rc == SQLITE_DONE ? NotFound(path_.string() + ": no camera " + std::to_string(id.value))
                                  : Error(rc, "reading a camera", __LINE__);
    s->Reset();
    return st;
  }
  sqlite3_stmt* q = s->get();
  Camera c;
  c.name = reinterpret_cast<const char*>(sqlite3_column_text(q, 0));
  c.width = sqlite3_column_int(q, 1);
  c.height = sqlite3_column_int(q, 2);
  c.fx = sqlite3_column_double(q, 3);
  c.fy = sqlite3_column_double(q, 4);
  c.cx = sqlite3_column_double(q, 5);
  c.cy = sqlite3_column_double(q, 6);
  const int n = sqlite3_column_int(q, 7);
  const void* blob = sqlite3_column_blob(q, 8);
  const int bytes = sqlite3_column_bytes(q, 8);
  if (n > 0 && (blob == nullptr || bytes != n * int(sizeof(double)))) {
    s->Reset();
    return Corruption(path_.string() + ": camera " + std::to_string(id.value) + " has a damaged distortion blob");
  }
  c.distortion.resize(size_t(n));
  if (n > 0) std::memcpy(c.distortion.data(), blob, size_t(bytes));
  s->Reset();
  return c;
}

StatusOr<SequenceId> SqliteMapStore::AddSequence(const NewSequence& q) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT INTO sequences(name, source_kind, source, camera_id, width, height, created_at) "
      "VALUES (?, ?, ?, ?, ?, ?, ?)", __LINE__));
  sqlite3_bind_text(s->get(), 1, q.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s->get(), 2, q.source_kind.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s->get(), 3, q.source.c_str(), -1, SQLITE_TRANSIENT);
  if (q.camera) sqlite3_bind_int64(s->get(), 4, q.camera->value);
  else sqlite3_bind_null(s->get(), 4);
  sqlite3_bind_int(s->get(), 5, q.width);
  sqlite3_bind_int(s->get(), 6, q.height);
  const std::string now = NowIso8601();
  sqlite3_bind_text(s->get(), 7, now.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(s->get());
  s->Reset();
  if (rc == SQLITE_CONSTRAINT_UNIQUE) {
    return AlreadyExists(path_.string() + ": a sequence named '" + q.name + "' already exists");
  }
  if (rc != SQLITE_DONE) return Error(rc, "adding sequence '" + q.name + "'", __LINE__);
  return SequenceId{sqlite3_last_insert_rowid(db_)};
}

Status SqliteMapStore::DeleteSequence(SequenceId id) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("DELETE FROM sequences WHERE sequence_id = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, id.value);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return Exec("DELETE FROM cameras WHERE camera_id NOT IN "
              "(SELECT camera_id FROM sequences WHERE camera_id IS NOT NULL)", __LINE__);
}

StatusOr<std::vector<SequenceInfo>> SqliteMapStore::QuerySequences(const char* sql, const std::string* name) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(sql, __LINE__));
  if (name) sqlite3_bind_text(s->get(), 1, name->c_str(), -1, SQLITE_TRANSIENT);
  std::vector<SequenceInfo> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    sqlite3_stmt* q = s->get();
    SequenceInfo info;
    info.id = SequenceId{sqlite3_column_int64(q, 0)};
    info.name = reinterpret_cast<const char*>(sqlite3_column_text(q, 1));
    info.source_kind = reinterpret_cast<const char*>(sqlite3_column_text(q, 2));
    info.source = reinterpret_cast<const char*>(sqlite3_column_text(q, 3));
    if (sqlite3_column_type(q, 4) != SQLITE_NULL) info.camera_id = CameraId{sqlite3_column_int64(q, 4)};
    info.width = sqlite3_column_int(q, 5);
    info.height = sqlite3_column_int(q, 6);
    info.created_at = reinterpret_cast<const char*>(sqlite3_column_text(q, 7));
    info.frame_count = sqlite3_column_int64(q, 8);
    info.odometry_frames = sqlite3_column_int64(q, 9);
    info.referenced_frames = sqlite3_column_int64(q, 10);
    info.image_bytes = sqlite3_column_int64(q, 11);
    out.push_back(std::move(info));
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing sequences", __LINE__);
  for (auto& info : out) {
    if (info.camera_id) {
      VMAP_ASSIGN_OR_RETURN(info.camera, GetCamera(*info.camera_id));
    }
  }
  return out;
}

#define VMAP_SEQUENCE_COLUMNS                                                              \
  "SELECT s.sequence_id, s.name, s.source_kind, s.source, s.camera_id, s.width, s.height, " \
  "s.created_at, count(f.frame_id), count(f.odom_x), count(f.image_path), "                \
  "coalesce(sum(f.byte_size), 0) FROM sequences s LEFT JOIN frames f USING (sequence_id) "

StatusOr<std::optional<SequenceInfo>> SqliteMapStore::FindSequence(const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(auto v, QuerySequences(
      VMAP_SEQUENCE_COLUMNS "WHERE s.name = ? GROUP BY s.sequence_id", &name));
  if (v.empty()) return std::optional<SequenceInfo>();
  return std::optional<SequenceInfo>(std::move(v.front()));
}

StatusOr<std::vector<SequenceInfo>> SqliteMapStore::ListSequences() {
  return QuerySequences(VMAP_SEQUENCE_COLUMNS "GROUP BY s.sequence_id ORDER BY s.sequence_id", nullptr);
}

StatusOr<FrameId> SqliteMapStore::AddFrame(const FrameRecord& f, std::string_view bytes) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT INTO frames(sequence_id, frame_index, source_index, source_name, timestamp, odom_x, "
      "odom_y, odom_theta, encoding, width, height, channels, byte_size, sha256, image_path, image) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", __LINE__));
  sqlite3_stmt* q = s->get();
  sqlite3_bind_int64(q, 1, f.sequence.value);
  sqlite3_bind_int64(q, 2, f.index);
  sqlite3_bind_int64(q, 3, f.source_index);
  sqlite3_bind_text(q, 4, f.source_name.c_str(), -1, SQLITE_TRANSIENT);
  if (f.timestamp) sqlite3_bind_double(q, 5, *f.timestamp);
  else sqlite3_bind_null(q, 5);
  if (f.odometry) {
    sqlite3_bind_double(q, 6, f.odometry->x);
    sqlite3_bind_double(q, 7, f.odometry->y);
    sqlite3_bind_double(q, 8, f.odometry->theta);
  } else {
    sqlite3_bind_null(q, 6);
    sqlite3_bind_null(q, 7);
    sqlite3_bind_null(q, 8);
  }
  sqlite3_bind_text(q, 9, ImageEncodingName(f.encoding), -1, SQLITE_STATIC);
  sqlite3_bind_int(q, 10, f.width);
  sqlite3_bind_int(q, 11, f.height);
  sqlite3_bind_int(q, 12, f.channels);
  sqlite3_bind_int64(q, 13, f.byte_size);
  sqlite3_bind_text(q, 14, f.sha256.c_str(), -1, SQLITE_TRANSIENT);
  if (f.image_path.empty()) {
    sqlite3_bind_null(q, 15);
    sqlite3_bind_blob64(q, 16, bytes.data(), bytes.size(), SQLITE_STATIC);
  } else {
    sqlite3_bind_text(q, 15, f.image_path.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_null(q, 16);
  }
  const int rc = sqlite3_step(q);
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "adding frame " + std::to_string(f.index), __LINE__);
  return FrameId{sqlite3_last_insert_rowid(db_)};
}

#define VMAP_FRAME_COLUMNS                                                                       \
  "SELECT frame_id, sequence_id, frame_index, source_index, source_name, timestamp, odom_x, "     \
  "odom_y, odom_theta, encoding, width, height, channels, byte_size, sha256, image_path FROM frames "

FrameRecord SqliteMapStore::ReadFrameRow(sqlite3_stmt* q) const {
  FrameRecord f;
  f.id = FrameId{sqlite3_column_int64(q, 0)};
  f.sequence = SequenceId{sqlite3_column_int64(q, 1)};
  f.index = sqlite3_column_int64(q, 2);
  f.source_index = sqlite3_column_int64(q, 3);
  f.source_name = reinterpret_cast<const char*>(sqlite3_column_text(q, 4));
  if (sqlite3_column_type(q, 5) != SQLITE_NULL) f.timestamp = sqlite3_column_double(q, 5);
  if (sqlite3_column_type(q, 6) != SQLITE_NULL) {
    f.odometry = Pose2{sqlite3_column_double(q, 6), sqlite3_column_double(q, 7), sqlite3_column_double(q, 8)};
  }
  const std::string enc = reinterpret_cast<const char*>(sqlite3_column_text(q, 9));
  f.encoding = enc == "jpeg" ? ImageEncoding::kJpeg : ImageEncoding::kPng;
  f.width = sqlite3_column_int(q, 10);
  f.height = sqlite3_column_int(q, 11);
  f.channels = sqlite3_column_int(q, 12);
  f.byte_size = sqlite3_column_int64(q, 13);
  f.sha256 = reinterpret_cast<const char*>(sqlite3_column_text(q, 14));
  if (sqlite3_column_type(q, 15) != SQLITE_NULL) {
    f.image_path = reinterpret_cast<const char*>(sqlite3_column_text(q, 15));
  }
  return f;
}

StatusOr<std::vector<FrameRecord>> SqliteMapStore::ListFrames(SequenceId sequence) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      VMAP_FRAME_COLUMNS "WHERE sequence_id = ? ORDER BY frame_index", __LINE__));
  sqlite3_bind_int64(s->get(), 1, sequence.value);
  std::vector<FrameRecord> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) out.push_back(ReadFrameRow(s->get()));
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing frames", __LINE__);
  return out;
}

StatusOr<FrameRecord> SqliteMapStore::GetFrame(SequenceId sequence, int64_t index) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      VMAP_FRAME_COLUMNS "WHERE sequence_id = ? AND frame_index = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, sequence.value);
  sqlite3_bind_int64(s->get(), 2, index);
  const int rc = sqlite3_step(s->get());
  if (rc != SQLITE_ROW) {
    Status st = rc == SQLITE_DONE ? NotFound(path_.string() + ": no frame " + std::to_string(index) +
                                             " in sequence " + std::to_string(sequence.value))
                                  : Error(rc, "reading a frame", __LINE__);
    s->Reset();
    return st;
  }
  FrameRecord f = ReadFrameRow(s->get());
  s->Reset();
  return f;
}

StatusOr<std::string> SqliteMapStore::ReadFrameImage(const FrameRecord& f) {
  std::string bytes;
  const std::string what = "frame " + std::to_string(f.index) + " (" +
                           (f.source_name.empty() ? "video" : f.source_name) + ")";
  if (f.image_path.empty()) {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("SELECT image FROM frames WHERE frame_id = ?", __LINE__));
    sqlite3_bind_int64(s->get(), 1, f.id.value);
    const int rc = sqlite3_step(s->get());
    if (rc != SQLITE_ROW) {
      Status st = rc == SQLITE_DONE ? NotFound(path_.string() + ": " + what + " is gone")
                                    : Error(rc, "reading " + what, __LINE__);
      s->Reset();
      return st;
    }
    const void* blob = sqlite3_column_blob(s->get(), 0);
    const int n = sqlite3_column_bytes(s->get(), 0);
    if (blob) bytes.assign(static_cast<const char*>(blob), size_t(n));
    s->Reset();
    if (int64_t(bytes.size()) != f.byte_size) {
      return Corruption(path_.string() + ": " + what + ": stored image has " + std::to_string(bytes.size()) +
                        " bytes, " + std::to_string(f.byte_size) + " were imported");
    }
    return bytes;
  }
  std::error_code ec;
  if (!fs::exists(f.image_path, ec)) {
    return NotFound(f.image_path + ": referenced image of " + what + " is missing (moved or deleted since import)");
  }
  VMAP_ASSIGN_OR_RETURN(bytes, ReadFileBytes(f.image_path));
  if (int64_t(bytes.size()) != f.byte_size || Sha256Hex(bytes) != f.sha256) {
    return Corruption(f.image_path + ": referenced image of " + what +
                      " changed since import (size or SHA-256 differs)");
  }
  return bytes;
}

StatusOr<std::vector<std::string>> SqliteMapStore::Check(const ProgressFn& progress) {
  std::vector<std::string> problems;
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("PRAGMA integrity_check(100)", __LINE__));
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      const std::string line = reinterpret_cast<const char*>(sqlite3_column_text(s->get(), 0));
      if (line != "ok") problems.push_back("sqlite integrity: " + line);
    }
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "PRAGMA integrity_check", __LINE__);
  }
  if (!problems.empty()) return problems;  // the rules below assume a readable file
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("PRAGMA foreign_key_check", __LINE__));
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      problems.push_back(std::string("foreign key: row ") + std::to_string(sqlite3_column_int64(s->get(), 1)) +
                         " of " + reinterpret_cast<const char*>(sqlite3_column_text(s->get(), 0)) +
                         " refers to a missing row of " +
                         reinterpret_cast<const char*>(sqlite3_column_text(s->get(), 2)));
    }
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "PRAGMA foreign_key_check", __LINE__);
  }
  VMAP_ASSIGN_OR_RETURN(const auto sequences, ListSequences());
  int64_t total = 0, done = 0;
  for (const auto& q : sequences) total += q.frame_count;
  for (const auto& q : sequences) {
    const std::string seq = "sequence '" + q.name + "'";
    if (q.camera && (q.camera->width != q.width || q.camera->height != q.height)) {
      problems.push_back(seq + ": camera is " + std::to_string(q.camera->width) + "x" +
                         std::to_string(q.camera->height) + " but frames are " + std::to_string(q.width) +
                         "x" + std::to_string(q.height));
    }
    VMAP_ASSIGN_OR_RETURN(const auto frames, ListFrames(q.id));
    for (size_t i = 0; i < frames.size(); ++i) {
      const FrameRecord& f = frames[i];
      const std::string fr = seq + " frame " + std::to_string(f.index);
      if (f.index != int64_t(i)) {
        problems.push_back(seq + ": frame indices are not contiguous (expected " + std::to_string(i) +
                           ", found " + std::to_string(f.index) + ")");
      }
      if (f.width != q.width || f.height != q.height) {
        problems.push_back(fr + ": " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                           " differs from the sequence size");
      }
      auto bytes = ReadFrameImage(f);
      if (!bytes.ok()) {
        if (bytes.status().code() != StatusCode::kCorruption && bytes.status().code() != StatusCode::kNotFound) {
          return bytes.status();
        }
        problems.push_back(fr + ": " + bytes.status().message());
      } else if (Sha256Hex(*bytes) != f.sha256) {
        problems.push_back(fr + ": stored image is damaged (SHA-256 differs from the one recorded at import)");
      }
      ++done;
      if (progress) progress(done, total);
    }
  }
  VMAP_RETURN_IF_ERROR(CheckVisualMemory(&problems));
  return problems;
}

std::string ColumnText(sqlite3_stmt* q, int col) {
  const unsigned char* t = sqlite3_column_text(q, col);
  return t ? reinterpret_cast<const char*>(t) : std::string();
}

StatusOr<MatrixBlob> ColumnMatrix(sqlite3_stmt* q, int blob, int rows, int cols, int type) {
  MatrixBlob m;
  m.rows = sqlite3_column_int(q, rows);
  m.cols = sqlite3_column_int(q, cols);
  VMAP_ASSIGN_OR_RETURN(m.type, ParseElementType(ColumnText(q, type)));
  const void* p = sqlite3_column_blob(q, blob);
  const int n = sqlite3_column_bytes(q, blob);
  if (p && n > 0) m.bytes.assign(static_cast<const char*>(p), size_t(n));
  VMAP_RETURN_IF_ERROR(m.Validate());
  return m;
}

}  // namespace

StatusOr<KeyId> SqliteMapStore::AddKeyImage(const KeyImageRecord& k, std::string_view image) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT INTO key_images(sequence_id, frame_id, key_index, family, encoding, width, height, channels, image) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", __LINE__));
  sqlite3_stmt* q = s->get();
  sqlite3_bind_int64(q, 1, k.sequence.value);
  sqlite3_bind_int64(q, 2, k.frame.value);
  sqlite3_bind_int64(q, 3, k.key_index);
  sqlite3_bind_text(q, 4, k.family.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(q, 5, ImageEncodingName(k.encoding), -1, SQLITE_STATIC);
  sqlite3_bind_int(q, 6, k.width);
  sqlite3_bind_int(q, 7, k.height);
  sqlite3_bind_int(q, 8, k.channels);
  sqlite3_bind_blob64(q, 9, image.data(), image.size(), SQLITE_STATIC);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return KeyId{sqlite3_last_insert_rowid(db_)};
}

Status SqliteMapStore::DeleteKeyImages(SequenceId sequence) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("DELETE FROM key_images WHERE sequence_id = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, sequence.value);
  return StepDone(s, __LINE__);
}

StatusOr<std::vector<KeyImageRecord>> SqliteMapStore::ListKeyImages(SequenceId sequence) {
  std::vector<KeyImageRecord> out;
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
        "SELECT k.key_id, k.sequence_id, k.frame_id, k.key_index, k.family, k.encoding, k.width, k.height, "
        "k.channels, f.frame_index, f.odom_x, f.odom_y, f.odom_theta FROM key_images k "
        "JOIN frames f USING (frame_id) WHERE k.sequence_id = ? ORDER BY k.key_index", __LINE__));
    sqlite3_bind_int64(s->get(), 1, sequence.value);
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      sqlite3_stmt* q = s->get();
      KeyImageRecord k;
      k.id = KeyId{sqlite3_column_int64(q, 0)};
      k.sequence = SequenceId{sqlite3_column_int64(q, 1)};
      k.frame = FrameId{sqlite3_column_int64(q, 2)};
      k.key_index = sqlite3_column_int64(q, 3);
      k.family = ColumnText(q, 4);
      k.encoding = ColumnText(q, 5) == "jpeg" ? ImageEncoding::kJpeg : ImageEncoding::kPng;
      k.width = sqlite3_column_int(q, 6);
      k.height = sqlite3_column_int(q, 7);
      k.channels = sqlite3_column_int(q, 8);
      k.frame_index = sqlite3_column_int64(q, 9);
      if (sqlite3_column_type(q, 10) != SQLITE_NULL) {
        k.odometry = Pose2{sqlite3_column_double(q, 10), sqlite3_column_double(q, 11), sqlite3_column_double(q, 12)};
      }
      out.push_back(std::move(k));
    }
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "listing key images", __LINE__);
  }
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT kind, count FROM key_features WHERE key_id = ? ORDER BY kind", __LINE__));
  for (auto& k : out) {
    sqlite3_bind_int64(s->get(), 1, k.id.value);
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      k.feature_counts.emplace_back(ColumnText(s->get(), 0), sqlite3_column_int64(s->get(), 1));
    }
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "counting features", __LINE__);
  }
  return out;
}

StatusOr<std::string> SqliteMapStore::ReadKeyImage(KeyId key) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("SELECT image FROM key_images WHERE key_id = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, key.value);
  const int rc = sqlite3_step(s->get());
  if (rc != SQLITE_ROW) {
    Status st = rc == SQLITE_DONE ? NotFound(path_.string() + ": no key image " + std::to_string(key.value))
                                  : Error(rc, "reading a key image", __LINE__);
    s->Reset();
    return st;
  }
  const void* p = sqlite3_column_blob(s->get(), 0);
  std::string bytes(p ? static_cast<const char*>(p) : "", size_t(sqlite3_column_bytes(s->get(), 0)));
  s->Reset();
  return bytes;
}

Status SqliteMapStore::PutFeatures(KeyId key, const FeatureSet& f) {
  VMAP_RETURN_IF_ERROR(f.geometry.Validate());
  if (f.descriptors) {
    VMAP_RETURN_IF_ERROR(f.descriptors->Validate());
    if (f.descriptors->rows != f.geometry.rows) {
      return InvalidArgument("features '" + f.kind + "': " + std::to_string(f.descriptors->rows) +
                             " descriptors for " + std::to_string(f.geometry.rows) + " features");
    }
  }
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT OR REPLACE INTO key_features(key_id, kind, count, geometry, geometry_rows, geometry_cols, "
      "geometry_type, descriptors, descriptors_rows, descriptors_cols, descriptors_type) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", __LINE__));
  sqlite3_stmt* q = s->get();
  sqlite3_bind_int64(q, 1, key.value);
  sqlite3_bind_text(q, 2, f.kind.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(q, 3, f.geometry.rows);
  // A zero-length blob must still be a blob, not NULL.
  sqlite3_bind_blob64(q, 4, f.geometry.bytes.empty() ? "" : f.geometry.bytes.data(), f.geometry.bytes.size(),
                      SQLITE_STATIC);
  sqlite3_bind_int(q, 5, f.geometry.rows);
  sqlite3_bind_int(q, 6, f.geometry.cols);
  sqlite3_bind_text(q, 7, ElementTypeCode(f.geometry.type), -1, SQLITE_STATIC);
  if (f.descriptors) {
    sqlite3_bind_blob64(q, 8, f.descriptors->bytes.empty() ? "" : f.descriptors->bytes.data(),
                        f.descriptors->bytes.size(), SQLITE_STATIC);
    sqlite3_bind_int(q, 9, f.descriptors->rows);
    sqlite3_bind_int(q, 10, f.descriptors->cols);
    sqlite3_bind_text(q, 11, ElementTypeCode(f.descriptors->type), -1, SQLITE_STATIC);
  } else {
    for (int i = 8; i <= 11; ++i) sqlite3_bind_null(q, i);
  }
  return StepDone(s, __LINE__);
}

StatusOr<std::vector<FeatureSet>> SqliteMapStore::GetFeatures(KeyId key) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT kind, geometry, geometry_rows, geometry_cols, geometry_type, descriptors, descriptors_rows, "
      "descriptors_cols, descriptors_type FROM key_features WHERE key_id = ? ORDER BY kind", __LINE__));
  sqlite3_bind_int64(s->get(), 1, key.value);
  std::vector<FeatureSet> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    sqlite3_stmt* q = s->get();
    FeatureSet f;
    f.kind = ColumnText(q, 0);
    auto g = ColumnMatrix(q, 1, 2, 3, 4);
    if (!g.ok()) {
      s->Reset();
      return g.status().WithContext(path_.string() + ": key image " + std::to_string(key.value) + " features '" + f.kind + "'");
    }
    f.geometry = std::move(g).value();
    if (sqlite3_column_type(q, 5) != SQLITE_NULL) {
      auto d = ColumnMatrix(q, 5, 6, 7, 8);
      if (!d.ok()) {
        s->Reset();
        return d.status().WithContext(path_.string() + ": key image " + std::to_string(key.value) + " descriptors '" + f.kind + "'");
      }
      f.descriptors = std::move(d).value();
    }
    out.push_back(std::move(f));
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "reading features", __LINE__);
  return out;
}

StatusOr<EdgeId> SqliteMapStore::AddEdge(const EdgeRecord& e) {
  if (e.from == e.to) {
    return InvalidArgument(path_.string() + ": an edge from key image " + std::to_string(e.from.value) + " to itself");
  }
  if (!(e.cost >= 0.0) || !std::isfinite(e.cost)) {
    return InvalidArgument(path_.string() + ": edge cost must be finite and >= 0");
  }
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT INTO edges(from_key, to_key, kind, cost, shared_features, created_at) VALUES (?, ?, ?, ?, ?, ?)",
      __LINE__));
  sqlite3_stmt* q = s->get();
  sqlite3_bind_int64(q, 1, e.from.value);
  sqlite3_bind_int64(q, 2, e.to.value);
  sqlite3_bind_text(q, 3, e.kind.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(q, 4, e.cost);
  sqlite3_bind_int64(q, 5, e.shared_features);
  const std::string now = NowIso8601();
  sqlite3_bind_text(q, 6, now.c_str(), -1, SQLITE_TRANSIENT);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return EdgeId{sqlite3_last_insert_rowid(db_)};
}

StatusOr<std::vector<EdgeRecord>> SqliteMapStore::ListEdges() {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT edge_id, from_key, to_key, kind, cost, shared_features FROM edges ORDER BY edge_id", __LINE__));
  std::vector<EdgeRecord> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    sqlite3_stmt* q = s->get();
    out.push_back({EdgeId{sqlite3_column_int64(q, 0)}, KeyId{sqlite3_column_int64(q, 1)},
                   KeyId{sqlite3_column_int64(q, 2)}, ColumnText(q, 3), sqlite3_column_double(q, 4),
                   sqlite3_column_int64(q, 5)});
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing edges", __LINE__);
  return out;
}

StatusOr<RouteId> SqliteMapStore::PutRoute(const RouteRecord& r) {
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("DELETE FROM routes WHERE name = ?", __LINE__));
    sqlite3_bind_text(s->get(), 1, r.name.c_str(), -1, SQLITE_TRANSIENT);
    VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  }
  RouteId id;
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
        "INSERT INTO routes(name, family, sequence_id, created_at) VALUES (?, ?, ?, ?)", __LINE__));
    sqlite3_bind_text(s->get(), 1, r.name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s->get(), 2, r.family.c_str(), -1, SQLITE_TRANSIENT);
    if (r.sequence) sqlite3_bind_int64(s->get(), 3, r.sequence->value);
    else sqlite3_bind_null(s->get(), 3);
    const std::string now = NowIso8601();
    sqlite3_bind_text(s->get(), 4, now.c_str(), -1, SQLITE_TRANSIENT);
    VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
    id = RouteId{sqlite3_last_insert_rowid(db_)};
  }
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
        "INSERT INTO route_keys(route_id, position, key_id) VALUES (?, ?, ?)", __LINE__));
    for (size_t i = 0; i < r.keys.size(); ++i) {
      sqlite3_bind_int64(s->get(), 1, id.value);
      sqlite3_bind_int64(s->get(), 2, int64_t(i));
      sqlite3_bind_int64(s->get(), 3, r.keys[i].value);
      VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
    }
  }
  if (r.planned) {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
        "INSERT INTO planned_routes(route_id, from_node, to_node, via, cost_m, graph_revision) "
        "VALUES (?, ?, ?, ?, ?, ?)", __LINE__));
    std::string via;
    for (const auto& v : r.planned->via) via += (via.empty() ? "" : ",") + v;
    sqlite3_bind_int64(s->get(), 1, id.value);
    sqlite3_bind_text(s->get(), 2, r.planned->from.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s->get(), 3, r.planned->to.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s->get(), 4, via.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(s->get(), 5, r.planned->cost_m);
    sqlite3_bind_int64(s->get(), 6, r.planned->graph_revision);
    VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  }
  return id;
}

StatusOr<std::vector<RouteRecord>> SqliteMapStore::QueryRoutes(const std::string* name) {
  std::vector<RouteRecord> out;
  {
    VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
        name ? "SELECT r.route_id, r.name, r.family, r.sequence_id, r.created_at, p.route_id, p.from_node, "
               "p.to_node, p.via, p.cost_m, p.graph_revision FROM routes r LEFT JOIN planned_routes p "
               "USING (route_id) WHERE r.name = ?"
             : "SELECT r.route_id, r.name, r.family, r.sequence_id, r.created_at, p.route_id, p.from_node, "
               "p.to_node, p.via, p.cost_m, p.graph_revision FROM routes r LEFT JOIN planned_routes p "
               "USING (route_id) ORDER BY r.route_id",
        __LINE__));
    if (name) sqlite3_bind_text(s->get(), 1, name->c_str(), -1, SQLITE_TRANSIENT);
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      sqlite3_stmt* q = s->get();
      RouteRecord r;
      r.id = RouteId{sqlite3_column_int64(q, 0)};
      r.name = ColumnText(q, 1);
      r.family = ColumnText(q, 2);
      if (sqlite3_column_type(q, 3) != SQLITE_NULL) r.sequence = SequenceId{sqlite3_column_int64(q, 3)};
      r.created_at = ColumnText(q, 4);
      if (sqlite3_column_type(q, 5) != SQLITE_NULL) {
        PlannedRouteInfo p;
        p.from = ColumnText(q, 6);
        p.to = ColumnText(q, 7);
        const std::string via = ColumnText(q, 8);
        for (size_t b = 0; b < via.size();) {
          size_t e = via.find(',', b);
          if (e == std::string::npos) e = via.size();
          p.via.push_back(via.substr(b, e - b));
          b = e + 1;
        }
        p.cost_m = sqlite3_column_double(q, 9);
        p.graph_revision = sqlite3_column_int64(q, 10);
        r.planned = std::move(p);
      }
      out.push_back(std::move(r));
    }
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "listing routes", __LINE__);
  }
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT key_id FROM route_keys WHERE route_id = ? ORDER BY position", __LINE__));
  for (auto& r : out) {
    sqlite3_bind_int64(s->get(), 1, r.id.value);
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) r.keys.push_back(KeyId{sqlite3_column_int64(s->get(), 0)});
    s->Reset();
    if (rc != SQLITE_DONE) return Error(rc, "reading a route", __LINE__);
  }
  return out;
}

StatusOr<std::optional<RouteRecord>> SqliteMapStore::FindRoute(const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(auto v, QueryRoutes(&name));
  if (v.empty()) return std::optional<RouteRecord>();
  return std::optional<RouteRecord>(std::move(v.front()));
}

StatusOr<std::vector<RouteRecord>> SqliteMapStore::ListRoutes() { return QueryRoutes(nullptr); }


StatusOr<std::vector<KeyNode>> SqliteMapStore::ListKeyNodes() {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT key_id, sequence_id, key_index, family FROM key_images ORDER BY key_id", __LINE__));
  std::vector<KeyNode> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    sqlite3_stmt* q = s->get();
    out.push_back({KeyId{sqlite3_column_int64(q, 0)}, SequenceId{sqlite3_column_int64(q, 1)},
                   sqlite3_column_int64(q, 2), ColumnText(q, 3)});
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing key images", __LINE__);
  return out;
}

Status SqliteMapStore::DeleteEdge(EdgeId edge) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("DELETE FROM edges WHERE edge_id = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, edge.value);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  if (sqlite3_changes(db_) == 0) return NotFound(path_.string() + ": no edge " + std::to_string(edge.value));
  return Status::Ok();
}

Status SqliteMapStore::PutLinkEvidence(EdgeId edge, const LinkEvidence& ev) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT OR REPLACE INTO link_evidence(edge_id, method, role, verification, matches, inliers, "
      "consistent_pairs, slope, score, created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", __LINE__));
  sqlite3_stmt* q = s->get();
  sqlite3_bind_int64(q, 1, edge.value);
  sqlite3_bind_text(q, 2, ev.method.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(q, 3, ev.role.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(q, 4, ev.verification.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(q, 5, ev.matches);
  sqlite3_bind_int64(q, 6, ev.inliers);
  sqlite3_bind_int64(q, 7, ev.consistent_pairs);
  sqlite3_bind_double(q, 8, ev.slope);
  sqlite3_bind_double(q, 9, ev.score);
  const std::string now = NowIso8601();
  sqlite3_bind_text(q, 10, now.c_str(), -1, SQLITE_TRANSIENT);
  return StepDone(s, __LINE__);
}

StatusOr<std::vector<LinkRecord>> SqliteMapStore::ListLinks() {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT e.edge_id, e.from_key, e.to_key, e.kind, e.cost, e.shared_features, l.edge_id, l.method, l.role, "
      "l.verification, l.matches, l.inliers, l.consistent_pairs, l.slope, l.score FROM edges e "
      "LEFT JOIN link_evidence l USING (edge_id) ORDER BY e.edge_id", __LINE__));
  std::vector<LinkRecord> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    sqlite3_stmt* q = s->get();
    LinkRecord r;
    r.edge = {EdgeId{sqlite3_column_int64(q, 0)}, KeyId{sqlite3_column_int64(q, 1)},
              KeyId{sqlite3_column_int64(q, 2)}, ColumnText(q, 3), sqlite3_column_double(q, 4),
              sqlite3_column_int64(q, 5)};
    if (sqlite3_column_type(q, 6) != SQLITE_NULL) {
      LinkEvidence ev;
      ev.method = ColumnText(q, 7);
      ev.role = ColumnText(q, 8);
      ev.verification = ColumnText(q, 9);
      ev.matches = sqlite3_column_int64(q, 10);
      ev.inliers = sqlite3_column_int64(q, 11);
      ev.consistent_pairs = sqlite3_column_int64(q, 12);
      ev.slope = sqlite3_column_double(q, 13);
      ev.score = sqlite3_column_double(q, 14);
      r.evidence = ev;
    }
    out.push_back(std::move(r));
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing edges", __LINE__);
  return out;
}

Status SqliteMapStore::AddRejectedLink(KeyId from, KeyId to) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT OR IGNORE INTO rejected_links(from_key, to_key, created_at) VALUES (?, ?, ?)", __LINE__));
  sqlite3_bind_int64(s->get(), 1, from.value);
  sqlite3_bind_int64(s->get(), 2, to.value);
  const std::string now = NowIso8601();
  sqlite3_bind_text(s->get(), 3, now.c_str(), -1, SQLITE_TRANSIENT);
  return StepDone(s, __LINE__);
}

Status SqliteMapStore::RemoveRejectedLink(KeyId from, KeyId to) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "DELETE FROM rejected_links WHERE from_key = ? AND to_key = ?", __LINE__));
  sqlite3_bind_int64(s->get(), 1, from.value);
  sqlite3_bind_int64(s->get(), 2, to.value);
  return StepDone(s, __LINE__);
}

StatusOr<std::vector<std::pair<KeyId, KeyId>>> SqliteMapStore::ListRejectedLinks() {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT from_key, to_key FROM rejected_links ORDER BY from_key, to_key", __LINE__));
  std::vector<std::pair<KeyId, KeyId>> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    out.emplace_back(KeyId{sqlite3_column_int64(s->get(), 0)}, KeyId{sqlite3_column_int64(s->get(), 1)});
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing rejected links", __LINE__);
  return out;
}

StatusOr<int64_t> SqliteMapStore::GraphRevision() {
  return QueryInt("SELECT coalesce((SELECT CAST(value AS INTEGER) FROM map_info WHERE key = 'graph_revision'), 0)",
                  __LINE__);
}

Status SqliteMapStore::PutPlace(const std::string& name, KeyId key) {
  if (name.empty()) return InvalidArgument(path_.string() + ": a place needs a name");
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "INSERT OR REPLACE INTO places(name, key_id, created_at) VALUES (?, ?, ?)", __LINE__));
  sqlite3_bind_text(s->get(), 1, name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(s->get(), 2, key.value);
  const std::string now = NowIso8601();
  sqlite3_bind_text(s->get(), 3, now.c_str(), -1, SQLITE_TRANSIENT);
  return StepDone(s, __LINE__);
}

StatusOr<bool> SqliteMapStore::DeletePlace(const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("DELETE FROM places WHERE name = ?", __LINE__));
  sqlite3_bind_text(s->get(), 1, name.c_str(), -1, SQLITE_TRANSIENT);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return sqlite3_changes(db_) > 0;
}

StatusOr<std::vector<PlaceRecord>> SqliteMapStore::ListPlaces() {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare(
      "SELECT name, key_id, created_at FROM places ORDER BY name", __LINE__));
  std::vector<PlaceRecord> out;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    out.push_back({ColumnText(s->get(), 0), KeyId{sqlite3_column_int64(s->get(), 1)}, ColumnText(s->get(), 2)});
  }
  s->Reset();
  if (rc != SQLITE_DONE) return Error(rc, "listing places", __LINE__);
  return out;
}

StatusOr<bool> SqliteMapStore::DeleteRoute(const std::string& name) {
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("DELETE FROM routes WHERE name = ?", __LINE__));
  sqlite3_bind_text(s->get(), 1, name.c_str(), -1, SQLITE_TRANSIENT);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return sqlite3_changes(db_) > 0;
}

StatusOr<bool> SqliteMapStore::RenameRoute(const std::string& name, const std::string& new_name) {
  if (new_name.empty()) return InvalidArgument(path_.string() + ": a route needs a name");
  VMAP_ASSIGN_OR_RETURN(auto taken, FindRoute(new_name));
  if (taken && new_name != name) {
    return InvalidArgument(path_.string() + ": a route named '" + new_name + "' exists already");
  }
  VMAP_ASSIGN_OR_RETURN(Statement * s, Prepare("UPDATE routes SET name = ? WHERE name = ?", __LINE__));
  sqlite3_bind_text(s->get(), 1, new_name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s->get(), 2, name.c_str(), -1, SQLITE_TRANSIENT);
  VMAP_RETURN_IF_ERROR(StepDone(s, __LINE__));
  return sqlite3_changes(db_) > 0;
}

Status SqliteMapStore::CheckGraph(std::vector<std::string>* problems) {
  VMAP_ASSIGN_OR_RETURN(const auto nodes, ListKeyNodes());
  VMAP_ASSIGN_OR_RETURN(const auto sequences, ListSequences());
  std::map<int64_t, const KeyNode*> by_id;
  for (const auto& n : nodes) by_id[n.id.value] = &n;
  std::map<int64_t, std::string> seq_name;
  for (const auto& q : sequences) seq_name[q.id.value] = q.name;
  auto name = [&](KeyId k) {
    auto it = by_id.find(k.value);
    if (it == by_id.end()) return "key " + std::to_string(k.value);
    return seq_name[it->second->sequence.value] + ":" + std::to_string(it->second->key_index);
  };
  VMAP_ASSIGN_OR_RETURN(const auto links, ListLinks());
  std::map<std::pair<int64_t, int64_t>, int> joined;  // (from, to) -> edges
  std::map<int64_t, std::vector<std::pair<int64_t, int64_t>>> seq_edges;  // sequence -> (from idx, to idx)
  for (const auto& l : links) {
    const auto& e = l.edge;
    auto a = by_id.find(e.from.value), b = by_id.find(e.to.value);
    if (a == by_id.end() || b == by_id.end()) continue;  // the foreign-key check reports it
    ++joined[{e.from.value, e.to.value}];
    const std::string what = e.kind + " edge " + std::to_string(e.id.value) + " (" + name(e.from) + " -> " +
                             name(e.to) + ")";
    if (a->second->family != b->second->family) {
      problems->push_back(what + " joins key images of two families (" + a->second->family + ", " +
                          b->second->family + ")");
    }
    if (e.kind == "sequence") {
      if (a->second->sequence != b->second->sequence || b->second->key_index != a->second->key_index + 1) {
        problems->push_back(what + " does not join consecutive key images of one teach run");
      } else {
        seq_edges[a->second->sequence.value].emplace_back(a->second->key_index, b->second->key_index);
      }
    } else if (!l.evidence) {
      problems->push_back(what + " has no evidence (link_evidence)");
    }
  }
  // A run's sequence edges are contiguous: key i -> i + 1 for every i.
  std::map<int64_t, int64_t> keys_per_seq;
  for (const auto& n : nodes) ++keys_per_seq[n.sequence.value];
  for (const auto& [seq, count] : keys_per_seq) {
    auto& v = seq_edges[seq];
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    if (int64_t(v.size()) != count - 1) {
      problems->push_back("sequence '" + seq_name[seq] + "': " + std::to_string(v.size()) + " sequence edges for " +
                          std::to_string(count) + " key images (expected " + std::to_string(count - 1) +
                          ", one between each consecutive pair)");
    }
  }
  VMAP_ASSIGN_OR_RETURN(const auto routes, ListRoutes());
  for (const auto& r : routes) {
    for (size_t i = 0; i + 1 < r.keys.size(); ++i) {
      if (!joined.count({r.keys[i].value, r.keys[i + 1].value})) {
        problems->push_back("route '" + r.name + "': key images " + std::to_string(i) + " and " +
                            std::to_string(i + 1) + " (" + name(r.keys[i]) + ", " + name(r.keys[i + 1]) +
                            ") are not joined by an edge");
      }
    }
    for (const auto& k : r.keys) {
      auto it = by_id.find(k.value);
      if (it != by_id.end() && it->second->family != r.family) {
        problems->push_back("route '" + r.name + "' (" + r.family + ") uses key image " + name(k) + " of family " +
                            it->second->family);
        break;
      }
    }
  }
  return Status::Ok();
}

Status SqliteMapStore::CheckVisualMemory(std::vector<std::string>* problems) {
  VMAP_ASSIGN_OR_RETURN(const auto sequences, ListSequences());
  for (const auto& q : sequences) {
    VMAP_ASSIGN_OR_RETURN(const auto keys, ListKeyImages(q.id));
    const std::string seq = "sequence '" + q.name + "'";
    for (size_t i = 0; i < keys.size(); ++i) {
      const auto& k = keys[i];
      const std::string key = seq + " key image " + std::to_string(k.key_index);
      if (k.key_index != int64_t(i)) {
        problems->push_back(seq + ": key image indices are not contiguous (expected " + std::to_string(i) +
                            ", found " + std::to_string(k.key_index) + ")");
      }
      auto frame = GetFrame(q.id, k.frame_index);
      if (!frame.ok() || frame->id != k.frame) problems->push_back(key + ": its source frame is not in the sequence");
      auto image = ReadKeyImage(k.id);
      if (!image.ok()) return image.status();
      auto decoded = DecodeImage(*image);
      if (!decoded.ok()) {
        problems->push_back(key + ": stored image is damaged: " + decoded.status().message());
      } else if (decoded->pixels.cols != k.width || decoded->pixels.rows != k.height) {
        problems->push_back(key + ": stored image size differs from its record");
      }
      auto features = GetFeatures(k.id);
      if (!features.ok()) {
        if (features.status().code() != StatusCode::kCorruption) return features.status();
        problems->push_back(key + ": " + features.status().message());
      }
    }
  }
  VMAP_ASSIGN_OR_RETURN(const auto routes, ListRoutes());
  for (const auto& r : routes) {
    if (r.keys.empty()) problems->push_back("route '" + r.name + "' has no key images");
  }
  return CheckGraph(problems);
}

namespace {

bool HasSqliteHeader(const fs::path& path, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = std::strerror(errno);
    return false;
  }
  char header[16] = {};
  in.read(header, 16);
  return in.gcount() == 16 && std::memcmp(header, "SQLite format 3", 16) == 0;
}

}  // namespace

StatusOr<std::unique_ptr<MapStore>> MapStore::Open(const fs::path& path, const OpenOptions& options) {
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  if (!exists && (!options.create_if_missing || options.read_only)) {
    return NotFound(path.string() + ": no such map");
  }
  if (exists) {
    if (fs::is_directory(path, ec)) return InvalidArgument(path.string() + ": is a directory, not a map");
    const auto size = fs::file_size(path, ec);
    if (ec) return IoError(path.string() + ": " + ec.message());
    std::string error;
    if (size > 0 && !HasSqliteHeader(path, &error)) {
      if (!error.empty()) return IoError(path.string() + ": cannot read: " + error);
      return InvalidArgument(path.string() + ": not a SQLite database (so not a vmap map); left untouched");
    }
  }
  sqlite3* db = nullptr;
  const int flags = (options.read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE) |
                    (exists ? 0 : SQLITE_OPEN_CREATE) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close_v2(db);
    return Status(CodeFor(rc), path.string() + ": cannot open: " + msg);
  }
  sqlite3_extended_result_codes(db, 1);
  auto store = std::make_unique<SqliteMapStore>(path, db, options.read_only);
  Status st = store->Initialize();
  if (!st.ok()) {
    store.reset();
    if (!exists) {  // do not leave an empty file behind when creating it failed
      fs::remove(path, ec);
      fs::remove(path.string() + "-wal", ec);
      fs::remove(path.string() + "-shm", ec);
    }
    return st;
  }
  return std::unique_ptr<MapStore>(std::move(store));
}

}  // namespace vmap
