#include "libmap/store/map_store.h"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/core/matrix_blob.h"
#include "libmap/core/sha256.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

class MapStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_store_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = dir_ / "map.db";
  }
  std::unique_ptr<MapStore> OpenOrDie(const fs::path& p, bool create = true) {
    OpenOptions o;
    o.create_if_missing = create;
    auto s = MapStore::Open(p, o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? std::move(s).value() : nullptr;
  }
  static std::string Hash(const fs::path& p) { return Sha256Hex(*ReadFileBytes(p)); }
  // Runs `sql` on the file with plain SQLite, behind the store's back (to damage or age a map).
  static void ExecRaw(const fs::path& p, const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(p.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sql;
    sqlite3_close(db);
  }

  // Adds a sequence with `n` embedded 4-byte "images" (the store does not decode).
  static SequenceId AddSequence(MapStore& s, const std::string& name, int n) {
    auto txn = s.BeginWrite();
    EXPECT_TRUE(txn.ok());
    Camera c;
    c.width = 64;
    c.height = 48;
    c.fx = c.fy = 50;
    c.cx = 32;
    c.cy = 24;
    c.distortion = {0.1, 0.01, 0, 0};
    auto cam = s.FindOrAddCamera(c);
    EXPECT_TRUE(cam.ok()) << cam.status().ToString();
    NewSequence q{name, "images", "/data/" + name, *cam, 64, 48};
    auto id = s.AddSequence(q);
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    for (int i = 0; i < n; ++i) {
      const std::string bytes = "img" + std::to_string(i);
      FrameRecord f;
      f.sequence = *id;
      f.index = i;
      f.source_index = 2 * i;
      f.source_name = "f" + std::to_string(i) + ".png";
      if (i % 2 == 0) f.odometry = Pose2{double(i), 0.5, 0.1};
      f.timestamp = 0.1 * i;
      f.width = 64;
      f.height = 48;
      f.channels = 1;
      f.byte_size = int64_t(bytes.size());
      f.sha256 = Sha256Hex(bytes);
      EXPECT_TRUE(s.AddFrame(f, bytes).ok());
    }
    EXPECT_TRUE((*txn)->Commit().ok());
    return *id;
  }

  fs::path dir_, path_;
};

TEST_F(MapStoreTest, CreatesMarkedWalFile) {
  { auto s = OpenOrDie(path_); ASSERT_TRUE(s); EXPECT_EQ(s->schema_version(), LatestSchemaVersion()); }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  auto q = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, sql, -1, &st, nullptr);
    sqlite3_step(st);
    std::string v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    return v;
  };
  EXPECT_EQ(q("PRAGMA application_id"), std::to_string(kMapApplicationId));
  EXPECT_EQ(q("PRAGMA user_version"), std::to_string(LatestSchemaVersion()));
  EXPECT_EQ(q("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(q("SELECT value FROM map_info WHERE key = 'created_by'").rfind("vmap ", 0), 0u);
  sqlite3_close(db);
}

TEST_F(MapStoreTest, MissingFileNotCreatedUnlessAsked) {
  auto s = MapStore::Open(path_);
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
  EXPECT_FALSE(fs::exists(path_));
}

TEST_F(MapStoreTest, SequencesAndFramesRoundTrip) {
  auto s = OpenOrDie(path_);
  const SequenceId id = AddSequence(*s, "hall", 5);
  auto info = s->FindSequence("hall");
  ASSERT_TRUE(info.ok() && info->has_value());
  EXPECT_EQ((*info)->id, id);
  EXPECT_EQ((*info)->frame_count, 5);
  EXPECT_EQ((*info)->odometry_frames, 3);
  ASSERT_TRUE((*info)->camera.has_value());
  EXPECT_EQ((*info)->camera->distortion.size(), 4u);
  EXPECT_DOUBLE_EQ((*info)->camera->distortion[0], 0.1);
  auto frames = s->ListFrames(id);
  ASSERT_TRUE(frames.ok());
  ASSERT_EQ(frames->size(), 5u);
  EXPECT_EQ((*frames)[3].source_index, 6);
  EXPECT_FALSE((*frames)[3].odometry.has_value());
  EXPECT_EQ(*(*frames)[4].odometry, (Pose2{4, 0.5, 0.1}));
  auto bytes = s->ReadFrameImage((*frames)[2]);
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(*bytes, "img2");
  auto problems = s->Check();
  ASSERT_TRUE(problems.ok());
  EXPECT_TRUE(problems->empty());
  // A second sequence with the same camera shares its row.
  AddSequence(*s, "hall2", 1);
  auto all = s->ListSequences();
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].camera_id, (*all)[1].camera_id);
}

TEST_F(MapStoreTest, DuplicateNameIsAlreadyExists) {
  auto s = OpenOrDie(path_);
  AddSequence(*s, "hall", 1);
  auto txn = s->BeginWrite();
  auto again = s->AddSequence({"hall", "images", "x", std::nullopt, 10, 10});
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
}

TEST_F(MapStoreTest, UncommittedTransactionRollsBack) {
  auto s = OpenOrDie(path_);
  {
    auto txn = s->BeginWrite();
    ASSERT_TRUE(txn.ok());
    ASSERT_TRUE(s->AddSequence({"temp", "images", "x", std::nullopt, 10, 10}).ok());
  }
  auto all = s->ListSequences();
  EXPECT_TRUE(all->empty());
}

TEST_F(MapStoreTest, DeleteSequenceCascadesAndDropsUnusedCamera) {
  auto s = OpenOrDie(path_);
  const SequenceId id = AddSequence(*s, "hall", 3);
  ASSERT_TRUE(s->DeleteSequence(id).ok());
  EXPECT_TRUE(s->ListSequences()->empty());
  EXPECT_TRUE(s->ListFrames(id)->empty());
  EXPECT_EQ(s->GetCamera(CameraId{1}).status().code(), StatusCode::kNotFound);
}

TEST_F(MapStoreTest, RefusesNonSqliteFileUntouched) {
  { std::ofstream(path_) << "this is a text file, not a database\n"; }
  const std::string before = Hash(path_);
  auto s = MapStore::Open(path_, {true, false});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("not a SQLite database"), std::string::npos);
  EXPECT_EQ(Hash(path_), before);
  EXPECT_FALSE(fs::exists(path_.string() + "-wal"));
}

TEST_F(MapStoreTest, RefusesForeignSqliteFileUntouched) {
  ExecRaw(path_, "CREATE TABLE t(x); INSERT INTO t VALUES (1);");
  const std::string before = Hash(path_);
  auto s = MapStore::Open(path_);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("not a vmap map"), std::string::npos);
  EXPECT_EQ(Hash(path_), before);
}

TEST_F(MapStoreTest, RefusesNewerSchemaVersion) {
  { auto s = OpenOrDie(path_); }
  ExecRaw(path_, "PRAGMA user_version = " + std::to_string(LatestSchemaVersion() + 1));
  const std::string before = Hash(path_);
  auto s = MapStore::Open(path_);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kNotSupported);
  EXPECT_NE(s.status().message().find("newer vmap (schema version " + std::to_string(LatestSchemaVersion() + 1)),
            std::string::npos);
  EXPECT_NE(s.status().message().find("supports schema versions up to " + std::to_string(LatestSchemaVersion())),
            std::string::npos);
  EXPECT_EQ(Hash(path_), before);
}

TEST_F(MapStoreTest, TruncatedFileGivesCleanError) {
  {
    auto s = OpenOrDie(path_);
    AddSequence(*s, "hall", 200);
  }
  const auto size = fs::file_size(path_);
  ASSERT_GT(size, 8192u);
  fs::resize_file(path_, size / 2);
  auto s = MapStore::Open(path_);
  if (s.ok()) {
    // The header pages may survive; the damage must then surface as an error, not a crash.
    auto seqs = (*s)->ListSequences();
    auto problems = (*s)->Check();
    EXPECT_TRUE(!seqs.ok() || !problems.ok() || !problems->empty());
  } else {
    EXPECT_EQ(s.status().code(), StatusCode::kCorruption) << s.status().ToString();
    EXPECT_NE(s.status().message().find(path_.string()), std::string::npos);
  }
}

TEST_F(MapStoreTest, FlippedBytesAreFoundByCheck) {
  {
    auto s = OpenOrDie(path_);
    AddSequence(*s, "hall", 50);
  }
  // Flip bytes all over the file after the header; every outcome must be a clean error or a
  // problem report.
  std::string bytes = *ReadFileBytes(path_);
  for (size_t i = 200; i < bytes.size(); i += 997) bytes[i] = char(bytes[i] ^ 0x5a);
  { std::ofstream(path_, std::ios::binary | std::ios::trunc) << bytes; }
  auto s = MapStore::Open(path_);
  if (!s.ok()) {
    EXPECT_NE(s.status().code(), StatusCode::kOk);
    return;
  }
  auto problems = (*s)->Check();
  EXPECT_TRUE(!problems.ok() || !problems->empty());
}

TEST_F(MapStoreTest, DamagedBlobFoundByHash) {
  {
    auto s = OpenOrDie(path_);
    AddSequence(*s, "hall", 3);
  }
  ExecRaw(path_, "UPDATE frames SET image = CAST('imgX' AS BLOB) WHERE frame_index = 1");
  auto s = OpenOrDie(path_, false);
  auto problems = s->Check();
  ASSERT_TRUE(problems.ok());
  ASSERT_EQ(problems->size(), 1u);
  EXPECT_NE((*problems)[0].find("frame 1"), std::string::npos);
  EXPECT_NE((*problems)[0].find("SHA-256"), std::string::npos);
}

TEST_F(MapStoreTest, ReferencedImageMovedOrChanged) {
  auto s = OpenOrDie(path_);
  const fs::path img = dir_ / "frame.png";
  { std::ofstream(img, std::ios::binary) << "PNGDATA"; }
  auto txn = s->BeginWrite();
  auto id = s->AddSequence({"ref", "images", dir_.string(), std::nullopt, 10, 10});
  FrameRecord f;
  f.sequence = *id;
  f.width = f.height = 10;
  f.channels = 1;
  f.byte_size = 7;
  f.sha256 = Sha256Hex("PNGDATA");
  f.image_path = img.string();
  ASSERT_TRUE(s->AddFrame(f, "").ok());
  ASSERT_TRUE((*txn)->Commit().ok());
  auto frame = s->GetFrame(*id, 0);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(*s->ReadFrameImage(*frame), "PNGDATA");
  { std::ofstream(img, std::ios::binary) << "PNGDATB"; }
  auto changed = s->ReadFrameImage(*frame);
  EXPECT_EQ(changed.status().code(), StatusCode::kCorruption);
  EXPECT_NE(changed.status().message().find("changed since import"), std::string::npos);
  fs::remove(img);
  auto moved = s->ReadFrameImage(*frame);
  EXPECT_EQ(moved.status().code(), StatusCode::kNotFound);
  EXPECT_NE(moved.status().message().find(img.string()), std::string::npos);
  auto problems = s->Check();
  ASSERT_TRUE(problems.ok());
  EXPECT_EQ(problems->size(), 1u);
}

// Every committed database of an older (or the current) schema opens, migrates and reads back.
TEST_F(MapStoreTest, CommittedSchemaFixturesOpenAndReadBack) {
  const fs::path fixtures = fs::path(VMAP_SOURCE_DIR) / "schema" / "testdata";
  int seen = 0;
  for (int v = 1; v <= LatestSchemaVersion(); ++v) {
    const fs::path src = fixtures / ("v" + std::to_string(v) + ".db");
    if (!fs::exists(src)) continue;
    ++seen;
    const fs::path copy = dir_ / src.filename();
    fs::copy_file(src, copy, fs::copy_options::overwrite_existing);
    auto s = OpenOrDie(copy, false);
    ASSERT_TRUE(s) << src;
    EXPECT_EQ(s->schema_version(), LatestSchemaVersion());
    auto seqs = s->ListSequences();
    ASSERT_TRUE(seqs.ok());
    ASSERT_EQ(seqs->size(), 1u) << src;
    const SequenceInfo& q = (*seqs)[0];
    EXPECT_EQ(q.name, "fixture");
    EXPECT_EQ(q.frame_count, 3);
    EXPECT_EQ(q.odometry_frames, 2);
    ASSERT_TRUE(q.camera.has_value());
    EXPECT_DOUBLE_EQ(q.camera->fx, 40.0);
    auto problems = s->Check();
    ASSERT_TRUE(problems.ok());
    EXPECT_TRUE(problems->empty()) << (*problems)[0];
  }
  EXPECT_GE(seen, 1) << "schema/testdata/v1.db is missing";
}

}  // namespace
}  // namespace vmap

namespace vmap {
namespace {

class VisualMemoryTest : public MapStoreTest {
 protected:
  // A sequence of 6 frames with key images on frames 0, 2, 5, with line features.
  void MakeKeys() {
    store_ = OpenOrDie(path_);
    seq_ = AddSequence(*store_, "hall", 6);
    auto frames = store_->ListFrames(seq_);
    auto txn = store_->BeginWrite();
    ASSERT_TRUE(txn.ok());
    int64_t index = 0;
    for (int fi : {0, 2, 5}) {
      KeyImageRecord k;
      k.sequence = seq_;
      k.frame = (*frames)[size_t(fi)].id;
      k.key_index = index++;
      k.family = "lines";
      k.width = 4;
      k.height = 3;
      k.channels = 1;
      auto png = EncodePng(cv::Mat(3, 4, CV_8UC1, cv::Scalar(fi * 10)));
      auto id = store_->AddKeyImage(k, *png);
      ASSERT_TRUE(id.ok()) << id.status().ToString();
      keys_.push_back(*id);
      cv::Mat segs(fi + 1, 4, CV_32F, cv::Scalar(1.5f));
      cv::Mat desc(fi + 1, 32, CV_8U, cv::Scalar(7));
      FeatureSet f{"lines", *MatrixBlobFromMat(segs), *MatrixBlobFromMat(desc)};
      ASSERT_TRUE(store_->PutFeatures(*id, f).ok());
    }
    for (size_t i = 0; i + 1 < keys_.size(); ++i) {
      ASSERT_TRUE(store_->AddEdge({{}, keys_[i], keys_[i + 1], "sequence", 0.5, 20}).ok());
    }
    RouteRecord r;
    r.name = "hall";
    r.family = "lines";
    r.sequence = seq_;
    r.keys = keys_;
    ASSERT_TRUE(store_->PutRoute(r).ok());
    ASSERT_TRUE((*txn)->Commit().ok());
  }
  std::unique_ptr<MapStore> store_;
  SequenceId seq_;
  std::vector<KeyId> keys_;
};

TEST_F(VisualMemoryTest, KeyImagesFeaturesEdgesRoutesRoundTrip) {
  MakeKeys();
  auto keys = store_->ListKeyImages(seq_);
  ASSERT_TRUE(keys.ok()) << keys.status().ToString();
  ASSERT_EQ(keys->size(), 3u);
  EXPECT_EQ((*keys)[2].frame_index, 5);
  ASSERT_EQ((*keys)[1].feature_counts.size(), 1u);
  EXPECT_EQ((*keys)[1].feature_counts[0], (std::pair<std::string, int64_t>{"lines", 3}));
  EXPECT_TRUE((*keys)[2].odometry.has_value() == false);  // frame 5 has no odometry
  EXPECT_TRUE((*keys)[1].odometry.has_value());
  auto f = store_->GetFeatures(keys_[2]);
  ASSERT_TRUE(f.ok());
  ASSERT_EQ(f->size(), 1u);
  auto segs = MatFromMatrixBlob((*f)[0].geometry);
  EXPECT_EQ(segs->rows, 6);
  EXPECT_FLOAT_EQ(segs->at<float>(5, 3), 1.5f);
  EXPECT_EQ((*f)[0].descriptors->cols, 32);
  auto img = DecodeImage(*store_->ReadKeyImage(keys_[1]));
  EXPECT_EQ(img->pixels.at<uint8_t>(0, 0), 20);
  auto edges = store_->ListEdges();
  ASSERT_EQ(edges->size(), 2u);
  EXPECT_EQ((*edges)[1].from, keys_[1]);
  EXPECT_DOUBLE_EQ((*edges)[1].cost, 0.5);
  auto route = store_->FindRoute("hall");
  ASSERT_TRUE(route.ok() && route->has_value());
  EXPECT_EQ((*route)->keys, keys_);
  EXPECT_TRUE(store_->Check()->empty());
}

TEST_F(VisualMemoryTest, ReplacingKeysDropsTheirRoutesEdgesAndFeatures) {
  MakeKeys();
  auto txn = store_->BeginWrite();
  ASSERT_TRUE(store_->DeleteKeyImages(seq_).ok());
  ASSERT_TRUE((*txn)->Commit().ok());
  EXPECT_TRUE(store_->ListKeyImages(seq_)->empty());
  EXPECT_TRUE(store_->ListEdges()->empty());
  EXPECT_TRUE(store_->ListRoutes()->empty());
  EXPECT_TRUE(store_->GetFeatures(keys_[0])->empty());
}

TEST_F(VisualMemoryTest, DeletingTheSequenceRemovesEverythingHungOnIt) {
  MakeKeys();
  auto t2 = store_->BeginWrite();
  ASSERT_TRUE(store_->DeleteSequence(seq_).ok());
  ASSERT_TRUE((*t2)->Commit().ok());
  EXPECT_TRUE(store_->ListRoutes()->empty());
  EXPECT_TRUE(store_->ListEdges()->empty());
}

TEST_F(VisualMemoryTest, PutRouteReplacesByName) {
  MakeKeys();
  RouteRecord r;
  r.name = "hall";
  r.family = "lines";
  r.keys = {keys_[2], keys_[1]};
  ASSERT_TRUE(store_->PutRoute(r).ok());
  auto routes = store_->ListRoutes();
  ASSERT_EQ(routes->size(), 1u);
  EXPECT_EQ((*routes)[0].keys, (std::vector<KeyId>{keys_[2], keys_[1]}));
  EXPECT_FALSE((*routes)[0].sequence.has_value());
}

TEST_F(VisualMemoryTest, MismatchedFeatureShapesRefused) {
  MakeKeys();
  FeatureSet f{"orb", *MatrixBlobFromMat(cv::Mat(5, 4, CV_32F)), *MatrixBlobFromMat(cv::Mat(4, 32, CV_8U))};
  EXPECT_EQ(store_->PutFeatures(keys_[0], f).code(), StatusCode::kInvalidArgument);
  FeatureSet bad{"orb", MatrixBlob{5, 4, ElementType::kF32, std::string(10, 'x')}, std::nullopt};
  EXPECT_EQ(store_->PutFeatures(keys_[0], bad).code(), StatusCode::kCorruption);
}

TEST_F(VisualMemoryTest, CheckFindsDamagedKeyImage) {
  MakeKeys();
  store_.reset();
  ExecRaw(path_, "UPDATE key_images SET image = substr(image, 1, 20) WHERE key_index = 1");
  auto s = OpenOrDie(path_, false);
  auto problems = s->Check();
  ASSERT_TRUE(problems.ok()) << problems.status().ToString();
  ASSERT_EQ(problems->size(), 1u);
  EXPECT_NE((*problems)[0].find("key image 1"), std::string::npos) << (*problems)[0];
}

// Schema v3: junction evidence, rejected pairs, places, planned routes and the graph revision.
TEST_F(VisualMemoryTest, LinksPlacesAndPlannedRoutesRoundTrip) {
  MakeKeys();
  auto rev0 = store_->GraphRevision();
  ASSERT_TRUE(rev0.ok()) << rev0.status().ToString();
  auto txn = store_->BeginWrite();
  ASSERT_TRUE(txn.ok());
  auto id = store_->AddEdge({{}, keys_[2], keys_[0], "manual", 0.05, 0});
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  LinkEvidence ev;
  ev.method = "manual";
  ev.matches = 40;
  ev.inliers = 31;
  ev.score = 0.6;
  ASSERT_TRUE(store_->PutLinkEvidence(*id, ev).ok());
  ASSERT_TRUE(store_->AddRejectedLink(keys_[0], keys_[2]).ok());
  ASSERT_TRUE(store_->AddRejectedLink(keys_[0], keys_[2]).ok());  // idempotent
  ASSERT_TRUE(store_->PutPlace("door", keys_[1]).ok());
  RouteRecord r;
  r.name = "round";
  r.family = "lines";
  r.keys = {keys_[1], keys_[2], keys_[0], keys_[1]};
  r.planned = PlannedRouteInfo{"hall:1", "door", {"hall:2", "hall:0"}, 1.05, 0};
  ASSERT_TRUE(store_->PutRoute(r).ok());
  ASSERT_TRUE((*txn)->Commit().ok());

  EXPECT_EQ(*store_->GraphRevision(), *rev0 + 1);
  auto links = store_->ListLinks();
  ASSERT_TRUE(links.ok());
  ASSERT_EQ(links->size(), 3u);
  EXPECT_FALSE((*links)[0].evidence.has_value());
  ASSERT_TRUE((*links)[2].evidence.has_value());
  EXPECT_EQ((*links)[2].evidence->inliers, 31);
  EXPECT_DOUBLE_EQ((*links)[2].evidence->score, 0.6);
  EXPECT_EQ(store_->ListRejectedLinks()->size(), 1u);
  auto places = store_->ListPlaces();
  ASSERT_EQ(places->size(), 1u);
  EXPECT_EQ((*places)[0].key, keys_[1]);
  auto round = store_->FindRoute("round");
  ASSERT_TRUE(round.ok() && round->has_value());
  ASSERT_TRUE((*round)->planned.has_value());
  EXPECT_EQ((*round)->planned->via, (std::vector<std::string>{"hall:2", "hall:0"}));
  EXPECT_DOUBLE_EQ((*round)->planned->cost_m, 1.05);
  EXPECT_FALSE((*round)->sequence.has_value());
  EXPECT_TRUE(store_->Check()->empty()) << store_->Check()->front();

  // Renaming onto a taken name is refused; deleting reports whether the route was there.
  EXPECT_EQ(store_->RenameRoute("round", "hall").status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(*store_->RenameRoute("round", "loop"));
  EXPECT_FALSE(*store_->RenameRoute("round", "loop2"));
  EXPECT_TRUE((*store_->FindRoute("loop"))->planned.has_value());
  EXPECT_TRUE(*store_->DeleteRoute("loop"));
  EXPECT_FALSE(*store_->DeleteRoute("loop"));
  EXPECT_TRUE(*store_->DeletePlace("door"));
  EXPECT_FALSE(*store_->DeletePlace("door"));

  // An edge to itself is refused; deleting an edge takes its evidence.
  EXPECT_EQ(store_->AddEdge({{}, keys_[1], keys_[1], "manual", 0.0, 0}).status().code(),
            StatusCode::kInvalidArgument);
  ASSERT_TRUE(store_->DeleteEdge(*id).ok());
  EXPECT_EQ(store_->DeleteEdge(*id).code(), StatusCode::kNotFound);
  EXPECT_EQ(store_->ListLinks()->size(), 2u);
  EXPECT_EQ(*store_->GraphRevision(), *rev0 + 2);
}

TEST_F(VisualMemoryTest, CheckFindsBrokenGraphRules) {
  MakeKeys();
  RouteRecord r;
  r.name = "jump";
  r.family = "lines";
  r.keys = {keys_[0], keys_[2]};  // no edge 0 -> 2
  ASSERT_TRUE(store_->PutRoute(r).ok());
  ASSERT_TRUE(store_->AddEdge({{}, keys_[2], keys_[0], "junction", 0.1, 0}).ok());  // no evidence
  store_.reset();
  ExecRaw(path_, "DELETE FROM edges WHERE kind = 'sequence' AND edge_id = (SELECT min(edge_id) FROM edges)");
  auto s = OpenOrDie(path_, false);
  auto problems = s->Check();
  ASSERT_TRUE(problems.ok()) << problems.status().ToString();
  std::string all;
  for (const auto& p : *problems) all += p + "\n";
  EXPECT_NE(all.find("route 'jump': key images 0 and 1 (hall:0, hall:2) are not joined"), std::string::npos) << all;
  EXPECT_NE(all.find("has no evidence"), std::string::npos) << all;
  EXPECT_NE(all.find("sequence 'hall': 1 sequence edges for 3 key images"), std::string::npos) << all;
}

// A map of schema version 2 (key images, edges, a route) migrates to the graph schema and keeps
// them; its graph revision starts at 0.
TEST_F(MapStoreTest, SchemaV2FixtureMigratesToTheGraph) {
  const fs::path src = fs::path(VMAP_SOURCE_DIR) / "schema" / "testdata" / "v2.db";
  ASSERT_TRUE(fs::exists(src));
  const fs::path copy = dir_ / "v2.db";
  fs::copy_file(src, copy, fs::copy_options::overwrite_existing);
  auto s = OpenOrDie(copy, false);
  ASSERT_TRUE(s);
  EXPECT_GE(s->schema_version(), 3);
  auto nodes = s->ListKeyNodes();
  ASSERT_TRUE(nodes.ok());
  ASSERT_EQ(nodes->size(), 2u);
  EXPECT_EQ((*nodes)[1].key_index, 1);
  EXPECT_EQ((*nodes)[1].family, "lines");
  auto links = s->ListLinks();
  ASSERT_EQ(links->size(), 1u);
  EXPECT_EQ((*links)[0].edge.kind, "sequence");
  auto route = s->FindRoute("fixture");
  ASSERT_TRUE(route.ok() && route->has_value());
  EXPECT_EQ((*route)->keys.size(), 2u);
  EXPECT_FALSE((*route)->planned.has_value());
  EXPECT_EQ(*s->GraphRevision(), 0);
  EXPECT_TRUE(s->ListPlaces()->empty());
  EXPECT_TRUE(s->Check()->empty());
}

}  // namespace
}  // namespace vmap
