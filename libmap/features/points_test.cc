#include "libmap/features/points.h"

#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "libmap/features/test_images_test_util.h"
#include "libmap/geometry/essential.h"

namespace vmap {
namespace {

using testing::LoadGray;
using testing::OfficeFrame;

TEST(PointsTest, FastCornersCoverTheImage) {
  VMAP_REQUIRE_FILE(OfficeFrame(50));
  const cv::Mat img = LoadGray(OfficeFrame(50));
  const auto corners = DetectCorners(img);
  EXPECT_LE(corners.size(), 500u);
  EXPECT_GT(corners.size(), 300u);
  std::vector<int> cells(64, 0);
  for (const auto& p : corners) cells[static_cast<int>(p.y * 8 / img.rows) * 8 + static_cast<int>(p.x * 8 / img.cols)]++;
  // This frame has large textureless areas; the grid still spreads the corners over them.
  EXPECT_GT(std::count_if(cells.begin(), cells.end(), [](int c) { return c > 0; }), 24);
  EXPECT_TRUE(DetectCorners(cv::Mat()).empty());
}

struct TrackStats {
  int tracked = 0;
  int accurate = 0;  // within 0.5 px of the truth
};

TrackStats Evaluate(const std::vector<TrackedPoint>& tracks, const std::vector<cv::Point2f>& truth) {
  TrackStats s;
  for (const auto& t : tracks) {
    ++s.tracked;
    if (cv::norm(t.position - truth[t.index]) < 0.5) ++s.accurate;
  }
  return s;
}

// A real frame against itself magnified by 15 % (the robot a few metres closer to the key image's
// scene) with auto-exposure changing gain and offset: the [DSRC11] model keeps the tracks accurate
// where plain LK loses or biases them.
TEST(PointsTest, ScaleAndContrastModelTracksWherePlainLkDegrades) {
  VMAP_REQUIRE_FILE(OfficeFrame(100));
  const cv::Mat ref = LoadGray(OfficeFrame(100));
  const cv::Mat warp = cv::getRotationMatrix2D(cv::Point2f(320, 240), 0.0, 1.15) +
                       (cv::Mat_<double>(2, 3) << 0, 0, 5, 0, 0, 3);
  cv::Mat cur;
  cv::warpAffine(ref, cur, warp, ref.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cur.convertTo(cur, CV_8U, 0.6, 40);
  const auto corners = DetectCorners(ref);
  std::vector<cv::Point2f> truth;
  cv::transform(corners, truth, warp);
  TrackOptions model, plain;
  plain.scale_contrast_model = false;
  const auto model_tracks = TrackCorners(ref, cur, corners, model);
  const TrackStats m = Evaluate(model_tracks, truth);
  std::vector<float> scales, gains;
  for (const auto& t : model_tracks) {
    scales.push_back(t.scale);
    gains.push_back(t.gain);
  }
  std::nth_element(scales.begin(), scales.begin() + scales.size() / 2, scales.end());
  std::nth_element(gains.begin(), gains.begin() + gains.size() / 2, gains.end());
  std::printf("median scale %.3f (true 1.15), median gain %.3f (true 1/0.6 = 1.667)\n", scales[scales.size() / 2],
              gains[gains.size() / 2]);
  EXPECT_NEAR(scales[scales.size() / 2], 1.15, 0.02);
  EXPECT_NEAR(gains[gains.size() / 2], 1 / 0.6, 0.1);  // the magnifying warp blurs: slightly higher
  const TrackStats p = Evaluate(TrackCorners(ref, cur, corners, plain), truth);
  std::printf("corners %zu: model tracked %d accurate %d; plain LK tracked %d accurate %d\n", corners.size(),
              m.tracked, m.accurate, p.tracked, p.accurate);
  EXPECT_GT(m.accurate, 0.5 * corners.size());
  EXPECT_GT(m.accurate, p.accurate);
  EXPECT_GT(static_cast<double>(m.accurate) / m.tracked, 0.8);
}

TEST(PointsTest, ConsecutiveRealFramesTrackWithBothModels) {
  VMAP_REQUIRE_FILE(OfficeFrame(100));
  const cv::Mat a = LoadGray(OfficeFrame(100)), b = LoadGray(OfficeFrame(101));
  const auto corners = DetectCorners(a);
  TrackOptions plain;
  plain.scale_contrast_model = false;
  const auto tm = TrackCorners(a, b, corners);
  const auto tp = TrackCorners(a, b, corners, plain);
  std::printf("frame-to-frame: model %zu, plain %zu of %zu\n", tm.size(), tp.size(), corners.size());
  EXPECT_GT(tm.size(), 0.5 * corners.size());
  EXPECT_GT(tp.size(), 0.5 * corners.size());
}

// A key image prepared once (ReferenceCorners) gives the tracks TrackCorners gives, bit for bit,
// through the frames after it; so does a mismatched patch radius (the patches are made again), and
// so do current frames prepared with PrepareCurrentTracking, and the AVX2 refinement against the
// portable one.
TEST(PointsTest, PreparedReferenceCornersTrackExactlyLikeTrackCorners) {
  VMAP_REQUIRE_FILE(OfficeFrame(100));
  const TrackingImage key = PrepareTracking(LoadGray(OfficeFrame(100)));
  const auto corners = DetectCorners(LoadGray(OfficeFrame(100)));
  const ReferenceCorners prepared = PrepareReferenceCorners(key, corners);
  TrackOptions wider;
  wider.patch_radius_px = 7;
  std::vector<cv::Point2f> predicted = corners;
  size_t compared = 0;
  for (int f = 101; f <= 112; ++f) {
    const TrackingImage cur = PrepareTracking(LoadGray(OfficeFrame(f)));
    const TrackingImage lean = PrepareCurrentTracking(LoadGray(OfficeFrame(f)));
    EXPECT_TRUE(lean.grad_x.empty());
    EXPECT_LT(lean.pyramid.size(), cur.pyramid.size());  // no derivative levels
    for (const TrackOptions& o : {TrackOptions{}, wider}) {
      TrackOptions portable = o;
      portable.simd = false;
      const auto expected = TrackCorners(key, cur, corners, portable, &predicted);
      for (const auto& got :
           {TrackCorners(key, cur, corners, o, &predicted),
            TrackCorners(prepared, cur, o, &predicted), TrackCorners(prepared, lean, o, &predicted),
            TrackCorners(prepared, lean, portable, &predicted)}) {
        ASSERT_EQ(got.size(), expected.size()) << f;
        for (size_t i = 0; i < got.size(); ++i) {
          EXPECT_EQ(got[i].index, expected[i].index);
          EXPECT_EQ(got[i].position, expected[i].position);
          EXPECT_EQ(got[i].scale, expected[i].scale);
          EXPECT_EQ(got[i].gain, expected[i].gain);
          EXPECT_EQ(got[i].bias, expected[i].bias);
          EXPECT_EQ(got[i].residual, expected[i].residual);
        }
        compared += got.size();
      }
      if (o.patch_radius_px == TrackOptions{}.patch_radius_px) {
        for (const auto& t : expected) predicted[size_t(t.index)] = t.position;
      }
    }
  }
  EXPECT_GT(compared, 2 * corners.size());  // the tracks compared (many are lost by frame 112)
}

Camera DeskCamera() {
  Camera c;
  c.width = 752;
  c.height = 480;
  std::ifstream k(testing::SharedData() / "desk_checkerboard" / "K.txt");
  double m[9] = {};
  for (double& v : m) k >> v;
  c.fx = m[0];
  c.cx = m[2];
  c.fy = m[4];
  c.cy = m[5];
  std::ifstream d(testing::SharedData() / "desk_checkerboard" / "D.txt");
  double k1 = 0, k2 = 0;
  d >> k1 >> k2;
  c.distortion = {k1, k2, 0.0, 0.0};
  return c;
}

TEST(PointsTest, WideBaselineOrbMatchesPassTheFivePointCheck) {
  VMAP_REQUIRE_FILE(testing::DeskFrame(1));
  const cv::Mat a = LoadGray(testing::DeskFrame(1)), b = LoadGray(testing::DeskFrame(6));
  const Camera cam = DeskCamera();
  ASSERT_GT(cam.fx, 400);
  const auto pa = DetectOrb(a), pb = DetectOrb(b);
  const auto matches = MatchDescribedPoints(pa, pb);
  std::vector<cv::Point2f> xa, xb;
  for (const auto& m : matches) {
    xa.push_back(pa.points[m.a]);
    xb.push_back(pb.points[m.b]);
  }
  ASSERT_GE(matches.size(), 50u);
  auto e = EstimateEssentialRansac(xa, xb, cam);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  std::printf("orb %d / %d, matched %zu, 5-point inliers %d\n", pa.size(), pb.size(), matches.size(), e->num_inliers);
  EXPECT_GT(e->num_inliers, 0.5 * matches.size());
}

}  // namespace
}  // namespace vmap

namespace vmap {
namespace {

// Ground truth on a real sequence: the desk sequence's poses (T_CW, world = checkerboard plane z = 0)
// map any pixel on the board from one frame to another through the plane.
struct DeskPose {
  cv::Matx33d r;
  cv::Vec3d t;
};

std::vector<DeskPose> DeskPoses() {
  std::vector<DeskPose> poses;
  std::ifstream in(testing::SharedData() / "desk_checkerboard" / "poses.txt");
  double w[3], t[3];
  while (in >> w[0] >> w[1] >> w[2] >> t[0] >> t[1] >> t[2]) {
    DeskPose p;
    cv::Rodrigues(cv::Vec3d(w[0], w[1], w[2]), p.r);
    p.t = cv::Vec3d(t[0], t[1], t[2]);
    poses.push_back(p);
  }
  return poses;
}

// Pixel of frame a -> board point (metres) -> pixel of frame b; false off the board's inner area.
bool MapThroughBoard(const Camera& cam, const DeskPose& a, const DeskPose& b, const cv::Point2f& px, cv::Point2f* out) {
  const auto n = NormalizePoints({px}, cam);
  const cv::Vec3d ray_c(n[0].x, n[0].y, 1.0);
  const cv::Vec3d centre = -(a.r.t() * a.t);
  const cv::Vec3d ray_w = a.r.t() * ray_c;
  if (std::abs(ray_w[2]) < 1e-9) return false;
  const double lambda = -centre[2] / ray_w[2];
  const cv::Vec3d x_w = centre + lambda * ray_w;
  if (x_w[0] < 0.02 || x_w[0] > 0.30 || x_w[1] < 0.02 || x_w[1] > 0.18) return false;
  std::vector<cv::Point2d> proj;
  cv::Vec3d rvec;
  cv::Rodrigues(b.r, rvec);
  const cv::Matx33d k(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::projectPoints(std::vector<cv::Point3d>{cv::Point3d(x_w)}, rvec, b.t, k, cam.distortion, proj);
  *out = cv::Point2f(static_cast<float>(proj[0].x), static_cast<float>(proj[0].y));
  return true;
}

// Key frame 1 tracked into frames further along the real sequence (the camera moves, the board's
// image changes scale and perspective): both trackers against the true positions. (The model's
// scale is not checked here: a checkerboard X-junction looks the same at every scale.)
TEST(PointsRealSequenceTest, ScaleContrastModelAgainstPlainLkOnTheDeskSequence) {
  VMAP_REQUIRE_FILE(testing::DeskFrame(1));
  const Camera cam = DeskCamera();
  const auto poses = DeskPoses();
  ASSERT_GE(poses.size(), 100u);
  const int key = 1;
  const cv::Mat key_img = LoadGray(testing::DeskFrame(key));
  const auto all = DetectCorners(key_img);
  TrackOptions plain;
  plain.scale_contrast_model = false;
  int total_model = 0, total_plain = 0;
  for (int f : {10, 40, 80}) {
    const cv::Mat cur = LoadGray(testing::DeskFrame(key + f));
    std::vector<cv::Point2f> corners, truth;
    for (const auto& p : all) {
      cv::Point2f q;
      if (MapThroughBoard(cam, poses[key - 1], poses[key + f - 1], p, &q)) {
        corners.push_back(p);
        truth.push_back(q);
      }
    }
    ASSERT_GT(corners.size(), 30u);
    auto accurate = [&](const std::vector<TrackedPoint>& tracks) {
      int n = 0;
      for (const auto& t : tracks) n += cv::norm(t.position - truth[t.index]) < 1.5 ? 1 : 0;
      return n;
    };
    const auto tm = TrackCorners(key_img, cur, corners);
    const auto tp = TrackCorners(key_img, cur, corners, plain);
    const int am = accurate(tm), ap = accurate(tp);
    double scale = 0;
    for (const auto& t : tm) scale += t.scale / tm.size();
    std::printf("desk key %d -> +%d: %zu board corners; model tracked %zu, accurate %d (mean scale %.3f); "
                "plain tracked %zu, accurate %d\n",
                key, f, corners.size(), tm.size(), am, scale, tp.size(), ap);
    total_model += am;
    total_plain += ap;
    // Never fewer right tracks, hardly more wrong ones (at +40 the board's period fools LK: plain
    // LK returns ~100 tracks one square off, the model's residual test rejects them).
    EXPECT_GE(am, ap) << f;
    EXPECT_LE(static_cast<int>(tm.size()) - am, static_cast<int>(tp.size()) - ap + 0.1 * corners.size()) << f;
  }
  EXPECT_GE(total_model, total_plain);
}

}  // namespace
}  // namespace vmap
