#include "libmap/ops/import.h"

#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <gtest/gtest.h>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/core/matrix_blob.h"
#include "libmap/core/sha256.h"
#include "libmap/ops/inspect.h"
#include "libmap/store/map_store.h"
#include "tests/support/synthetic.h"

namespace vmap {
namespace {

namespace fs = std::filesystem;

class ImportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("vmap_import_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    map_ = dir_ / "map.db";
    testing::SyntheticOptions so;
    so.frames = 12;
    testing::WriteSyntheticSequence(dir_ / "seq", so);
  }
  ImportOptions Options(const std::string& name = "hall") const {
    ImportOptions o;
    o.map_path = map_;
    o.name = name;
    o.images_dir = dir_ / "seq" / "frames";
    o.camera_file = dir_ / "seq" / "camera.yaml";
    o.odometry_file = dir_ / "seq" / "odometry.csv";
    return o;
  }
  std::string MapHash() const { return Sha256Hex(*ReadFileBytes(map_)); }
  // Imports a first sequence so the map exists, and returns its hash.
  std::string MakeExistingMap() {
    auto r = RunImport(Options("first"));
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return MapHash();
  }
  // Runs a bad import against an existing map: it must fail with `code`, name `needle` in its
  // message, and leave the map file byte for byte as it was.
  void ExpectRejectedUnchanged(const ImportOptions& o, StatusCode code, const std::string& needle) {
    const std::string before = MapHash();
    auto r = RunImport(o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), code) << r.status().ToString();
    EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
    EXPECT_EQ(MapHash(), before);
    auto s = RunInspect(map_);
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->sequences.size(), 1u);
  }

  fs::path dir_, map_;
};

TEST_F(ImportTest, FolderWithCameraAndOdometry) {
  auto r = RunImport(Options());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 12);
  EXPECT_EQ(r->odometry_frames, 12);
  EXPECT_TRUE(r->created_map);
  auto store = MapStore::Open(map_);
  ASSERT_TRUE(store.ok());
  auto seq = (*store)->FindSequence("hall");
  ASSERT_TRUE(seq.ok() && seq->has_value());
  EXPECT_EQ((*seq)->width, 160);
  ASSERT_TRUE((*seq)->camera.has_value());
  EXPECT_DOUBLE_EQ((*seq)->camera->fx, 128.0);
  auto frames = (*store)->ListFrames((*seq)->id);
  ASSERT_EQ(frames->size(), 12u);
  // Natural order: img2 before img10; odometry by name.
  EXPECT_EQ((*frames)[2].source_name, "img2.png");
  EXPECT_EQ((*frames)[10].source_name, "img10.png");
  ASSERT_TRUE((*frames)[10].odometry.has_value());
  EXPECT_NEAR((*frames)[10].odometry->x, 0.5, 1e-12);
  EXPECT_NEAR(*(*frames)[10].timestamp, 1.0, 1e-12);
  // Stored bytes are the file's bytes, not a re-encoding.
  auto bytes = (*store)->ReadFrameImage((*frames)[10]);
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(*bytes, *ReadFileBytes(dir_ / "seq" / "frames" / "img10.png"));
}

TEST_F(ImportTest, EveryAndMaxFramesAndMissingOdometryRows) {
  // Odometry only for some frames, by index.
  { std::ofstream(dir_ / "odo.csv") << "frame,timestamp,x,y,theta\n0,0,0,0,0\n4,0.4,0.2,0,0.1\n5,0.5,9,9,9\n"; }
  ImportOptions o = Options();
  o.odometry_file = dir_ / "odo.csv";
  o.every = 2;
  o.max_frames = 4;
  auto r = RunImport(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 4);          // source frames 0, 2, 4, 6
  EXPECT_EQ(r->odometry_frames, 2);  // 0 and 4; 5 is not imported
  auto store = MapStore::Open(map_);
  auto frames = (*store)->ListFrames((*(*store)->FindSequence("hall"))->id);
  EXPECT_EQ((*frames)[2].source_index, 4);
  EXPECT_FALSE((*frames)[1].odometry.has_value());
  EXPECT_FALSE((*frames)[1].timestamp.has_value());
}

TEST_F(ImportTest, RosCameraFormat) {
  {
    std::ofstream(dir_ / "ros.yaml") << "image_width: 160\nimage_height: 120\ncamera_name: cam\n"
                                        "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [100, 0, 80, 0, 101, 60, 0, 0, 1]\n"
                                        "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
                                        "  data: [0.1, 0, 0, 0, 0]\n";
  }
  ImportOptions o = Options();
  o.camera_file = dir_ / "ros.yaml";
  ASSERT_TRUE(RunImport(o).ok());
  auto s = RunInspect(map_);
  ASSERT_TRUE(s.ok());
  const auto j = SummaryToJson(*s);
  EXPECT_EQ(j["schema_version"], LatestSchemaVersion());
  EXPECT_EQ(j["sequences"][0]["camera"]["fy"], 101.0);
  EXPECT_EQ(j["sequences"][0]["camera"]["width"], 160);
  EXPECT_EQ(j["sequences"][0]["odometry_frames"], 12);
  EXPECT_EQ(j["sequences"][0]["frames"], 12);
}

TEST_F(ImportTest, JpegFolderWithoutCamera) {
  testing::SyntheticOptions so;
  so.frames = 5;
  so.extension = ".jpg";
  testing::WriteSyntheticSequence(dir_ / "jpg", so);
  ImportOptions o;
  o.map_path = map_;
  o.name = "jpg";
  o.images_dir = dir_ / "jpg" / "frames";
  auto r = RunImport(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto s = RunInspect(map_);
  EXPECT_TRUE(SummaryToJson(*s)["sequences"][0]["camera"].is_null());
  auto store = MapStore::Open(map_);
  auto frames = (*store)->ListFrames((*(*store)->FindSequence("jpg"))->id);
  EXPECT_EQ((*frames)[0].encoding, ImageEncoding::kJpeg);
}

TEST_F(ImportTest, VideoFramesStoredAsPng) {
  const fs::path video = dir_ / "run.avi";
  {
    cv::VideoWriter w(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(160, 120));
    ASSERT_TRUE(w.isOpened());
    testing::SyntheticOptions so;
    so.frames = 9;
    for (int i = 0; i < 9; ++i) w.write(testing::SyntheticFrame(so, i));
  }
  ImportOptions o;
  o.map_path = map_;
  o.name = "video";
  o.video_file = video;
  o.every = 2;
  auto r = RunImport(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 5);  // 0, 2, 4, 6, 8
  auto store = MapStore::Open(map_);
  auto frames = (*store)->ListFrames((*(*store)->FindSequence("video"))->id);
  ASSERT_EQ(frames->size(), 5u);
  EXPECT_EQ((*frames)[0].encoding, ImageEncoding::kPng);
  EXPECT_EQ((*frames)[3].source_index, 6);
  EXPECT_EQ((*frames)[0].source_name, "");
  EXPECT_EQ((*frames)[0].width, 160);
}

TEST_F(ImportTest, DuplicateNameRefusedUnlessReplace) {
  MakeExistingMap();
  ExpectRejectedUnchanged(Options("first"), StatusCode::kAlreadyExists, "--replace");
  ImportOptions o = Options("first");
  o.replace = true;
  o.max_frames = 3;
  auto r = RunImport(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->replaced);
  auto s = RunInspect(map_);
  ASSERT_EQ(s->sequences.size(), 1u);
  EXPECT_EQ(s->sequences[0].frame_count, 3);
}

TEST_F(ImportTest, FailedReplaceKeepsTheOldSequence) {
  MakeExistingMap();
  fs::copy_file(dir_ / "seq" / "frames" / "img0.png", dir_ / "seq" / "frames" / "img5.png",
                fs::copy_options::overwrite_existing);
  { std::ofstream(dir_ / "seq" / "frames" / "img7.png", std::ios::binary | std::ios::trunc) << "garbage"; }
  ImportOptions o = Options("first");
  o.replace = true;
  ExpectRejectedUnchanged(o, StatusCode::kInvalidArgument, "img7.png");
  auto s = RunInspect(map_);
  EXPECT_EQ(s->sequences[0].frame_count, 12);
}

TEST_F(ImportTest, CorruptImageNamesFileAndChangesNothing) {
  MakeExistingMap();
  const fs::path victim = dir_ / "seq" / "frames" / "img6.png";
  const std::string bytes = *ReadFileBytes(victim);
  { std::ofstream(victim, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2); }
  ExpectRejectedUnchanged(Options(), StatusCode::kCorruption, "img6.png");
}

TEST_F(ImportTest, DifferingSizesRefused) {
  MakeExistingMap();
  cv::imwrite((dir_ / "seq" / "frames" / "img3.png").string(), cv::Mat(100, 100, CV_8UC3, cv::Scalar(1, 2, 3)));
  ExpectRejectedUnchanged(Options(), StatusCode::kInvalidArgument, "img3.png: image is 100x100");
}

TEST_F(ImportTest, CalibrationSizeMismatchRefused) {
  MakeExistingMap();
  {
    std::ofstream(dir_ / "cam640.yaml") << "image_width: 640\nimage_height: 480\n"
                                           "camera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 240, 0, 0, 1]}\n";
  }
  ImportOptions o = Options();
  o.camera_file = dir_ / "cam640.yaml";
  ExpectRejectedUnchanged(o, StatusCode::kInvalidArgument, "cam640.yaml: calibration is for 640x480");
}

TEST_F(ImportTest, MalformedCalibrationRefused) {
  MakeExistingMap();
  { std::ofstream(dir_ / "bad.yaml") << "image_width: 160\nimage_height: 120\ncamera_matrix: [1, 2\n"; }
  ImportOptions o = Options();
  o.camera_file = dir_ / "bad.yaml";
  ExpectRejectedUnchanged(o, StatusCode::kInvalidArgument, "bad.yaml:");
}

TEST_F(ImportTest, MalformedOdometryRefused) {
  MakeExistingMap();
  { std::ofstream(dir_ / "bad.csv") << "frame,timestamp,x,y,theta\nimg0.png,0,0,0,0\nimg1.png,0.1,zero,0,0\n"; }
  ImportOptions o = Options();
  o.odometry_file = dir_ / "bad.csv";
  ExpectRejectedUnchanged(o, StatusCode::kInvalidArgument, "bad.csv:3");
  { std::ofstream(dir_ / "unknown.csv") << "frame,timestamp,x,y,theta\nimg99.png,0,0,0,0\n"; }
  o.odometry_file = dir_ / "unknown.csv";
  ExpectRejectedUnchanged(o, StatusCode::kInvalidArgument, "unknown.csv:2: frame 'img99.png' is not an image");
  { std::ofstream(dir_ / "past.csv") << "frame,timestamp,x,y,theta\n12,0,0,0,0\n"; }
  o.odometry_file = dir_ / "past.csv";
  ExpectRejectedUnchanged(o, StatusCode::kInvalidArgument, "past.csv:2: frame 12 is past the last image");
}

TEST_F(ImportTest, FailedImportDoesNotLeaveANewMapBehind) {
  ImportOptions o = Options();
  o.images_dir = dir_ / "nothing-here";
  auto r = RunImport(o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_FALSE(fs::exists(map_));
  // A failure after the map was created also removes it.
  { std::ofstream(dir_ / "seq" / "frames" / "img11.png", std::ios::trunc) << "x"; }
  r = RunImport(Options());
  EXPECT_FALSE(r.ok());
  EXPECT_FALSE(fs::exists(map_));
  EXPECT_FALSE(fs::exists(map_.string() + "-wal"));
}

TEST_F(ImportTest, CancelRollsBack) {
  const std::string before = MakeExistingMap();
  std::atomic<bool> cancel{false};
  auto r = RunImport(Options(), [&](int64_t done, int64_t) { if (done == 5) cancel = true; }, &cancel);
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(MapHash(), before);
}

TEST_F(ImportTest, ReferenceStoresPathsAndDetectsChanges) {
  ImportOptions o = Options();
  o.reference = true;
  auto r = RunImport(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto store = MapStore::Open(map_);
  auto seq = *(*store)->FindSequence("hall");
  EXPECT_EQ(seq->referenced_frames, 12);
  auto frames = (*store)->ListFrames(seq->id);
  EXPECT_EQ((*frames)[4].image_path, fs::canonical(dir_ / "seq" / "frames" / "img4.png").string());
  EXPECT_TRUE((*store)->ReadFrameImage((*frames)[4]).ok());
  fs::rename(dir_ / "seq" / "frames" / "img4.png", dir_ / "moved.png");
  auto moved = (*store)->ReadFrameImage((*frames)[4]);
  EXPECT_EQ(moved.status().code(), StatusCode::kNotFound);
  EXPECT_NE(moved.status().message().find("img4.png"), std::string::npos);
  // The map file holds no image bytes: far smaller than the images.
  EXPECT_LT((*store)->SizeOnDisk(), seq->image_bytes);
}

TEST_F(ImportTest, OptionsValidate) {
  ImportOptions o = Options();
  o.video_file = dir_ / "x.avi";
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  o = Options();
  o.every = 0;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  o = Options();
  o.images_dir.clear();
  o.video_file = dir_ / "x.avi";
  o.reference = true;
  EXPECT_NE(o.Validate().message().find("--reference"), std::string::npos);
}

}  // namespace
}  // namespace vmap

namespace vmap {
namespace {

TEST_F(ImportTest, InspectReportsKeyImagesSpacingAndRoutes) {
  ASSERT_TRUE(RunImport(Options()).ok());
  {
    auto store = MapStore::Open(map_);
    ASSERT_TRUE(store.ok());
    auto seq = *(*store)->FindSequence("hall");
    auto frames = (*store)->ListFrames(seq->id);
    auto txn = (*store)->BeginWrite();
    std::vector<KeyId> keys;
    int64_t index = 0;
    for (int fi : {0, 4, 10}) {  // odometry x = 0.05 * i: spacings 0.2 m and 0.3 m
      KeyImageRecord k;
      k.sequence = seq->id;
      k.frame = (*frames)[size_t(fi)].id;
      k.key_index = index++;
      k.family = "lines";
      k.width = 2;
      k.height = 2;
      k.channels = 1;
      auto id = (*store)->AddKeyImage(k, *EncodePng(cv::Mat(2, 2, CV_8UC1, cv::Scalar(3))));
      ASSERT_TRUE(id.ok());
      keys.push_back(*id);
      ASSERT_TRUE((*store)->PutFeatures(*id, {"lines", *MatrixBlobFromMat(cv::Mat(fi + 2, 4, CV_32F)), std::nullopt}).ok());
    }
    ASSERT_TRUE((*store)->AddEdge({{}, keys[0], keys[1], "sequence", 0.2, 10}).ok());
    RouteRecord r{{}, "hall", "lines", seq->id, "", keys};
    ASSERT_TRUE((*store)->PutRoute(r).ok());
    ASSERT_TRUE((*txn)->Commit().ok());
  }
  auto s = RunInspect(map_);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const auto j = SummaryToJson(*s);
  const auto& q = j["sequences"][0];
  EXPECT_EQ(q["key_images"], 3);
  EXPECT_EQ(q["key_family"], "lines");
  EXPECT_NEAR(q["key_features"]["lines"].get<double>(), (2 + 6 + 12) / 3.0, 1e-9);
  EXPECT_NEAR(q["key_spacing_m"]["mean"].get<double>(), 0.25, 1e-9);
  EXPECT_NEAR(q["key_spacing_m"]["min"].get<double>(), 0.2, 1e-9);
  EXPECT_NEAR(q["key_spacing_m"]["max"].get<double>(), 0.3, 1e-9);
  ASSERT_EQ(j["routes"].size(), 1u);
  EXPECT_EQ(j["routes"][0]["name"], "hall");
  EXPECT_EQ(j["routes"][0]["key_images"], 3);
  EXPECT_EQ(j["routes"][0]["sequence"], "hall");
  EXPECT_EQ(j["edges"]["sequence"], 1);
  const std::string text = SummaryToText(*s);
  EXPECT_NE(text.find("key images 3 (lines, 7 lines per key image)"), std::string::npos) << text;
  EXPECT_NE(text.find("0.25 m apart (min 0.20, max 0.30)"), std::string::npos) << text;
}

}  // namespace
}  // namespace vmap
