#include "libmap/similarity/mutual_information.h"

#include <cmath>
#include <filesystem>
#include <functional>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vmap {
namespace {

// A smooth analytic image, its gradient and Hessian: derivatives can be checked exactly.
struct Smooth {
  double operator()(double u, double v) const {
    return 128 + 50 * std::sin(0.07 * u + 0.5) * std::cos(0.05 * v - 0.3) + 40 * std::sin(0.031 * u - 0.047 * v + 1.0);
  }
  void Derivatives(double u, double v, double* fu, double* fv, double* fuu, double* fuv, double* fvv) const {
    const double s1 = std::sin(0.07 * u + 0.5), c1 = std::cos(0.07 * u + 0.5);
    const double s2 = std::sin(0.05 * v - 0.3), c2 = std::cos(0.05 * v - 0.3);
    const double s3 = std::sin(0.031 * u - 0.047 * v + 1.0), c3 = std::cos(0.031 * u - 0.047 * v + 1.0);
    *fu = 50 * 0.07 * c1 * c2 + 40 * 0.031 * c3;
    *fv = -50 * 0.05 * s1 * s2 - 40 * 0.047 * c3;
    *fuu = -50 * 0.07 * 0.07 * s1 * c2 - 40 * 0.031 * 0.031 * s3;
    *fuv = -50 * 0.07 * 0.05 * c1 * s2 + 40 * 0.031 * 0.047 * s3;
    *fvv = -50 * 0.05 * 0.05 * s1 * c2 - 40 * 0.047 * 0.047 * s3;
  }
};

constexpr int kW = 160, kH = 120;

// Image of `f` sampled at warp(u, v).
cv::Mat Render(const std::function<Eigen::Vector2d(double, double)>& warp, const Smooth& f) {
  cv::Mat m(kH, kW, CV_32F);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const Eigen::Vector2d p = warp(u, v);
      m.at<float>(v, u) = static_cast<float>(f(p.x(), p.y()));
    }
  }
  return m;
}

cv::Mat Reference() {
  cv::Mat m(kH, kW, CV_32F);
  Smooth f;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) m.at<float>(v, u) = static_cast<float>(200 - 0.6 * f(u - 2.5, v + 1.5) + 20 * std::cos(0.02 * u));
  }
  return m;
}

cv::Mat Translated(const Eigen::Vector2d& t) {
  return Render([&](double u, double v) { return Eigen::Vector2d(u + t.x(), v + t.y()); }, Smooth());
}

double Mi(const cv::Mat& a, const cv::Mat& b) {
  auto r = MutualInformation(a, b);
  EXPECT_TRUE(r.ok());
  return r.ok() ? *r : 0.0;
}

TEST(MutualInformationTest, ExactChainRuleMatchesFiniteDifferences) {
  const Smooth f;
  const cv::Mat ref = Reference();
  const Eigen::Vector2d t0(1.3, -0.7);
  cv::Mat fu(kH, kW, CV_32F), fv(kH, kW, CV_32F), fuu(kH, kW, CV_32F), fuv(kH, kW, CV_32F), fvv(kH, kW, CV_32F);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      double a, b, c, d, e;
      f.Derivatives(u + t0.x(), v + t0.y(), &a, &b, &c, &d, &e);
      fu.at<float>(v, u) = a;
      fv.at<float>(v, u) = b;
      fuu.at<float>(v, u) = c;
      fuv.at<float>(v, u) = d;
      fvv.at<float>(v, u) = e;
    }
  }
  auto analytic = [&](const Eigen::Vector2d& t) {
    auto r = MiWithImageDerivatives(Translated(t), {fu, fv}, {fuu, fuv, fvv}, ref);
    EXPECT_TRUE(r.ok());
    return *r;
  };
  const MiDerivatives d = analytic(t0);
  EXPECT_NEAR(d.value, Mi(Translated(t0), ref), 1e-9);
  const double h = 1e-2;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d e = Eigen::Vector2d::Zero();
    e(k) = h;
    const double g_fd = (Mi(Translated(t0 + e), ref) - Mi(Translated(t0 - e), ref)) / (2 * h);
    EXPECT_NEAR(d.gradient(k), g_fd, 1e-3 * std::abs(g_fd) + 1e-6) << "gradient " << k;
    for (int l = 0; l < 2; ++l) {
      // d2MI/dt_k dt_l: second differences of MI (the image derivatives are those at t0 only).
      Eigen::Vector2d el = Eigen::Vector2d::Zero();
      el(l) = h;
      const double h_fd = (Mi(Translated(t0 + e + el), ref) - Mi(Translated(t0 + e - el), ref) -
                           Mi(Translated(t0 - e + el), ref) + Mi(Translated(t0 - e - el), ref)) /
                          (4 * h * h);
      EXPECT_NEAR(d.hessian(k, l), h_fd, 2e-2 * std::abs(h_fd) + 1e-5) << "hessian " << k << l;
    }
  }
}

TEST(MutualInformationTest, TranslationDerivativesMatchFiniteDifferences) {
  const cv::Mat ref = Reference();
  const Eigen::Vector2d t0(0.6, 1.1);
  auto d = MiTranslationDerivatives(Translated(t0), ref);
  ASSERT_TRUE(d.ok());
  // The same interior domain as the derivative (central differences skip a 1-pixel border).
  cv::Mat mask(kH, kW, CV_8U, cv::Scalar(0));
  mask(cv::Rect(1, 1, kW - 2, kH - 2)).setTo(255);
  auto mi = [&](const Eigen::Vector2d& t) { return *MutualInformation(Translated(t), ref, {}, mask); };
  const double h = 1e-2;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d e = Eigen::Vector2d::Zero();
    e(k) = h;
    const double g_fd = (mi(t0 + e) - mi(t0 - e)) / (2 * h);
    EXPECT_NEAR(d->gradient(k), g_fd, 2e-2 * std::abs(g_fd) + 1e-6) << k;
    const double h_fd = (mi(t0 + e) - 2 * mi(t0) + mi(t0 - e)) / (h * h);
    EXPECT_NEAR(d->hessian(k, k), h_fd, 3e-2 * std::abs(h_fd) + 1e-5) << k;
  }
  const Eigen::Vector2d ex(h, 0), ey(0, h);
  const double hxy = (mi(t0 + ex + ey) - mi(t0 + ex - ey) - mi(t0 - ex + ey) + mi(t0 - ex - ey)) / (4 * h * h);
  EXPECT_NEAR(d->hessian(0, 1), hxy, 3e-2 * std::abs(hxy) + 1e-5);
  EXPECT_DOUBLE_EQ(d->hessian(0, 1), d->hessian(1, 0));
}

// The small pinhole camera of these images (kW x kH, f = 150 px).
Camera TestCamera() {
  Camera cam;
  cam.width = kW;
  cam.height = kH;
  cam.fx = cam.fy = 150;
  cam.cx = 80;
  cam.cy = 60;
  return cam;
}

// The image of a camera rotating by alpha about its y axis: x -> tan(atan(x) - alpha),
// y -> y / (cos alpha + x sin alpha), whose first and second alpha-derivatives at 0 are (5.19)
// and (5.20).
TEST(MutualInformationTest, RotationDerivativesMatchFiniteDifferences) {
  const Camera cam = TestCamera();
  const cv::Mat ref = Reference();
  auto rotated = [&](double alpha) {
    return Render(
        [&](double u, double v) {
          const double x = (u - cam.cx) / cam.fx, y = (v - cam.cy) / cam.fy;
          const double xr = std::tan(std::atan(x) - alpha);
          const double yr = y / (std::cos(alpha) + x * std::sin(alpha));
          return Eigen::Vector2d(cam.fx * xr + cam.cx, cam.fy * yr + cam.cy);
        },
        Smooth());
  };
  auto d = MiRotationDerivatives(rotated(0.0), ref, cam);
  ASSERT_TRUE(d.ok());
  cv::Mat mask(kH, kW, CV_8U, cv::Scalar(0));
  mask(cv::Rect(1, 1, kW - 2, kH - 2)).setTo(255);
  auto mi = [&](double a) { return *MutualInformation(rotated(a), ref, {}, mask); };
  const double h = 1e-4;
  const double g_fd = (mi(h) - mi(-h)) / (2 * h);
  const double h_fd = (mi(h) - 2 * mi(0) + mi(-h)) / (h * h);
  EXPECT_NEAR(d->gradient(0), g_fd, 2e-2 * std::abs(g_fd) + 1e-4);
  EXPECT_NEAR(d->hessian(0, 0), h_fd, 3e-2 * std::abs(h_fd) + 1e-2);
  std::printf("L_MIw %.5f (fd %.5f)  H_MIw %.4f (fd %.4f)\n", d->gradient(0), g_fd, d->hessian(0, 0), h_fd);
}

// The AVX2 joint histogram makes the same sums as the portable loop, bit for bit: MI and its
// derivatives for 0, 1 and 2 parameters, 8-bit images with saturated pixels (the intensities at
// the ends of the bin range) and float images, with and without a mask, for several bin counts.
TEST(MutualInformationTest, SimdHistogramIsBitIdenticalToThePortableOne) {
  const Camera cam = TestCamera();
  const cv::Mat ref_f = Reference(), mov_f = Translated({1.3, -0.7});
  cv::Mat ref_8, mov_8;
  ref_f.convertTo(ref_8, CV_8U, 2.5, -200);  // saturates at both ends
  mov_f.convertTo(mov_8, CV_8U, 2.5, -200);
  cv::RNG rng(7);
  cv::Mat noisy(kH, kW, CV_32F);
  rng.fill(noisy, cv::RNG::UNIFORM, -20.0, 275.0);  // outside [0, 255] too: clamped
  cv::Mat mask(kH, kW, CV_8U, cv::Scalar(0));
  mask(cv::Rect(17, 11, 90, 70)).setTo(255);
  int saturated = 0;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) saturated += ref_8.at<uint8_t>(v, u) == 0 || ref_8.at<uint8_t>(v, u) == 255;
  }
  ASSERT_GT(saturated, 100);
  struct Pair {
    const char* name;
    cv::Mat moving, reference;
  };
  for (const Pair& pair : {Pair{"float", mov_f, ref_f}, Pair{"8-bit", mov_8, ref_8}, Pair{"noise", noisy, ref_8}}) {
    for (int bins : {8, 16, 5}) {
      for (const cv::Mat& m : {cv::Mat(), mask}) {
        SCOPED_TRACE(std::string(pair.name) + " bins " + std::to_string(bins) + (m.empty() ? "" : " masked"));
        MiOptions simd, portable;
        simd.bins = portable.bins = bins;
        portable.simd = false;
        auto v0 = MutualInformation(pair.moving, pair.reference, simd, m);
        auto v1 = MutualInformation(pair.moving, pair.reference, portable, m);
        ASSERT_TRUE(v0.ok() && v1.ok());
        EXPECT_EQ(*v0, *v1);
        EXPECT_GT(*v0, 0);
        auto t0 = MiTranslationDerivatives(pair.moving, pair.reference, simd, m);
        auto t1 = MiTranslationDerivatives(pair.moving, pair.reference, portable, m);
        ASSERT_TRUE(t0.ok() && t1.ok());
        EXPECT_EQ(t0->value, t1->value);
        for (int k = 0; k < 2; ++k) {
          EXPECT_EQ(t0->gradient(k), t1->gradient(k));
          for (int l = 0; l < 2; ++l) EXPECT_EQ(t0->hessian(k, l), t1->hessian(k, l));
        }
        EXPECT_NE(t0->gradient(0), 0);
        auto r0 = MiRotationDerivatives(pair.moving, pair.reference, cam, simd, m);
        auto r1 = MiRotationDerivatives(pair.moving, pair.reference, cam, portable, m);
        ASSERT_TRUE(r0.ok() && r1.ok());
        EXPECT_EQ(r0->value, r1->value);
        EXPECT_EQ(r0->gradient(0), r1->gradient(0));
        EXPECT_EQ(r0->hessian(0, 0), r1->hessian(0, 0));
        EXPECT_NE(r0->hessian(0, 0), 0);
      }
    }
  }
}

TEST(MutualInformationTest, RejectsBadInput) {
  const cv::Mat a(10, 10, CV_8U, cv::Scalar(1)), b(10, 12, CV_8U, cv::Scalar(1));
  EXPECT_EQ(MutualInformation(a, b).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(MutualInformation(a, a, MiOptions{1}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(MutualInformation(cv::Mat(), a).status().code(), StatusCode::kInvalidArgument);
  MiRegistrationOptions bad;
  bad.levels = 0;
  EXPECT_EQ(RegisterMi(a, a, bad).status().code(), StatusCode::kInvalidArgument);
}

std::filesystem::path Office(int n) {
  char name[32];
  std::snprintf(name, sizeof(name), "rgb%05d.png", n);
  return std::filesystem::path(VMAP_SHARED_DATA_DIR) / "real" / "office_realsense" / "rgb" / name;
}

#define REQUIRE_OFFICE()                                                         \
  if (!std::filesystem::exists(Office(100))) GTEST_SKIP() << "no " << Office(100)

TEST(MutualInformationRealTest, MiOfAnImageWithItselfIsTheMaximum) {
  REQUIRE_OFFICE();
  const cv::Mat a = cv::imread(Office(100).string(), cv::IMREAD_GRAYSCALE);
  const double self = Mi(a, a);
  EXPECT_GT(self, 0.5);
  for (int s : {1, 2, 5}) {
    cv::Mat shifted;
    cv::warpAffine(a, shifted, cv::Matx23d(1, 0, s, 0, 1, 0), a.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    EXPECT_LT(Mi(shifted, a), self) << s;
  }
  for (int f : {101, 110, 150}) EXPECT_LT(Mi(cv::imread(Office(f).string(), cv::IMREAD_GRAYSCALE), a), self) << f;
}

TEST(MutualInformationRealTest, RegistrationRecoversAKnownShift) {
  REQUIRE_OFFICE();
  const cv::Mat a = cv::imread(Office(120).string(), cv::IMREAD_GRAYSCALE);
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(6.4, -3.7), Eigen::Vector2d(-21.3, 9.6)}) {
    cv::Mat moved;  // moved(x) = a(x - d): the content moves by d
    cv::warpAffine(a, moved, cv::Matx23d(1, 0, d.x(), 0, 1, d.y()), a.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    auto r = RegisterMi(moved, a);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    std::printf("true (%.2f, %.2f) found (%.3f, %.3f) MI %.3f in %d steps\n", d.x(), d.y(), r->shift.x(), r->shift.y(),
                r->mi, r->iterations);
    EXPECT_NEAR(r->shift.x(), d.x(), 0.3);
    EXPECT_NEAR(r->shift.y(), d.y(), 0.3);
  }
}

TEST(MutualInformationRealTest, RegisteredMiDecreasesWithDistanceAlongTheSequence) {
  REQUIRE_OFFICE();
  const cv::Mat a = cv::imread(Office(60).string(), cv::IMREAD_GRAYSCALE);
  std::vector<double> mi;
  for (int k : {1, 4, 10, 25, 60}) {
    auto r = RegisterMi(cv::imread(Office(60 + k).string(), cv::IMREAD_GRAYSCALE), a);
    ASSERT_TRUE(r.ok());
    mi.push_back(r->mi);
    std::printf("frame +%d: MI %.4f shift (%.1f, %.1f)\n", k, r->mi, r->shift.x(), r->shift.y());
  }
  for (size_t i = 1; i < mi.size(); ++i) EXPECT_LT(mi[i], mi[i - 1]) << i;
}

// A textured 320x240 view: smoothed noise (structure at every scale, as a room's walls are not).
cv::Mat Textured(uint64_t seed) {
  cv::Mat noise(240, 320, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(0, 0), 3.0);
  cv::normalize(smooth, smooth, 20, 235, cv::NORM_MINMAX);
  cv::Mat out;
  smooth.convertTo(out, CV_8U);
  return out;
}

TEST(OcclusionRobustMi, IdenticalImagesScoreOneAndRejectNothing) {
  const cv::Mat a = Textured(1);
  auto r = OcclusionRobustMi(a, a, Eigen::Vector2d::Zero());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->ratio, 1.0, 1e-9);
  EXPECT_NEAR(r->full_ratio, 1.0, 1e-9);
  EXPECT_EQ(r->rejected, 0);
  EXPECT_EQ(r->tiles, 24);
  EXPECT_EQ(cv::countNonZero(r->mask), a.total());
}

// A dark person-sized block over a quarter of the view: the global MI drops, the robust one keeps
// most of it and masks the block's tiles; an unrelated view stays low either way.
TEST(OcclusionRobustMi, AnOccluderIsLeftOutAndAnotherPlaceIsNot) {
  const cv::Mat key = Textured(2);
  cv::Mat seen = key.clone();
  seen(cv::Rect(100, 0, 80, 240)).setTo(40);
  auto r = OcclusionRobustMi(seen, key, Eigen::Vector2d::Zero());
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->full_ratio, 0.85);
  EXPECT_GT(r->ratio, r->full_ratio + 0.1);
  EXPECT_GT(r->rejected, 0);
  EXPECT_LE(r->rejected, int(0.4 * r->tiles));
  EXPECT_EQ(r->mask.at<uint8_t>(120, 140), 0);  // inside the block
  EXPECT_EQ(r->mask.at<uint8_t>(120, 20), 255);
  auto other = OcclusionRobustMi(seen, Textured(3), Eigen::Vector2d::Zero());
  ASSERT_TRUE(other.ok());
  EXPECT_LT(other->ratio, 0.5 * r->ratio);
  // The shift is the registration's: content of the key at x is at x + shift in the moving image.
  cv::Mat shifted;
  cv::warpAffine(key, shifted, cv::Matx23d(1, 0, 3, 0, 1, -2), key.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  auto aligned = OcclusionRobustMi(shifted, key, Eigen::Vector2d(3, -2));
  ASSERT_TRUE(aligned.ok());
  EXPECT_GT(aligned->ratio, 0.9);
  auto misaligned = OcclusionRobustMi(shifted, key, Eigen::Vector2d(-3, 2));
  EXPECT_LT(misaligned->ratio, aligned->ratio - 0.1);
}

TEST(OcclusionRobustMi, BadInputIsRefused) {
  const cv::Mat a = Textured(1);
  EXPECT_FALSE(OcclusionRobustMi(a, cv::Mat(), Eigen::Vector2d::Zero()).ok());
  EXPECT_FALSE(OcclusionRobustMi(a, a(cv::Rect(0, 0, 100, 100)).clone(), Eigen::Vector2d::Zero()).ok());
  EXPECT_FALSE(OcclusionRobustMi(a, a, Eigen::Vector2d(NAN, 0)).ok());
  EXPECT_FALSE(OcclusionRobustMi(a, a, Eigen::Vector2d(200, 0)).ok());
  RobustMiOptions bad;
  bad.tiles_x = 0;
  EXPECT_FALSE(OcclusionRobustMi(a, a, Eigen::Vector2d::Zero(), bad).ok());
  bad = {};
  bad.max_rejected_fraction = 1.0;
  EXPECT_FALSE(bad.Validate().ok());
}

// A 160x120 view of a textured plane from a camera zoomed by z about c and shifted: view(x) =
// scene(c + (x - c) / z + t), the scene a larger texture.
cv::Mat ZoomedView(const cv::Mat& scene, double z, const Eigen::Vector2d& c, const Eigen::Vector2d& t) {
  const double iz = 1.0 / z;
  const Eigen::Vector2d o = Eigen::Vector2d(80, 60);  // where the view's c lies in the scene, minus c
  const cv::Matx23d m(iz, 0, o.x() + c.x() + t.x() - c.x() * iz, 0, iz, o.y() + c.y() + t.y() - c.y() * iz);
  cv::Mat view;
  cv::warpAffine(scene, view, m, cv::Size(160, 120), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  return view;
}

TEST(MiZoom, RecoversAKnownZoom) {
  const cv::Mat scene = Textured(4);  // 320x240
  const Eigen::Vector2d c(78.3, 61.2);
  const cv::Mat moving = ZoomedView(scene, 1.0, c, Eigen::Vector2d::Zero());
  for (double z : {0.88, 0.95, 1.0, 1.03, 1.07, 1.16}) {
    // The reference seen from nearer (z > 1) and turned a little (a shift the caller knows).
    const Eigen::Vector2d t(2.5, -1.0);
    const cv::Mat reference = ZoomedView(scene, z, c, t);
    auto r = RegisterMiZoom(moving, reference, c, t);
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_NEAR(std::log(r->zoom), std::log(z), 0.003) << z;
    EXPECT_GT(r->curvature, 0) << z;
    EXPECT_FALSE(r->at_bound) << z;
  }
  // Outside the grid's range the optimum is at its end, and says so.
  MiZoomOptions narrow;
  narrow.half_range = 0.04;
  auto r = RegisterMiZoom(moving, ZoomedView(scene, 1.16, c, Eigen::Vector2d::Zero()), c, Eigen::Vector2d::Zero(), narrow);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->at_bound);
  // Centred on a prediction, a narrow grid finds it.
  narrow.centre_log_zoom = std::log(1.15);
  r = RegisterMiZoom(moving, ZoomedView(scene, 1.16, c, Eigen::Vector2d::Zero()), c, Eigen::Vector2d::Zero(), narrow);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(std::log(r->zoom), std::log(1.16), 0.003);
  EXPECT_FALSE(r->at_bound);
}

// The peak's curvature says how much of the view the zoom explains (navigation gates the view's
// zoom by it): with a quarter of the view's width covered by something the key image does not hold
// (a walker: another texture, which no zoom maps onto the scene), the zoom is still found, but the
// peak is markedly flatter than the clean view's (26 against 54), and flatter still with 40 %
// covered (18).
TEST(MiZoom, ACoveredViewPeaksFlatter) {
  const cv::Mat scene = Textured(4);
  const cv::Mat other = Textured(7);
  const Eigen::Vector2d c(78.3, 61.2), t(2.5, -1.0);
  // The current view (moving, as navigation passes it) and the key image nearer the scene.
  const cv::Mat view = ZoomedView(scene, 1.0, c, Eigen::Vector2d::Zero());
  const cv::Mat key = ZoomedView(scene, 1.07, c, t);
  auto covered = [&](int width) {
    cv::Mat v = view.clone();
    other(cv::Rect(0, 0, width, 120)).copyTo(v(cv::Rect(40, 0, width, 120)));
    return v;
  };
  auto clean = RegisterMiZoom(view, key, c, t);
  auto quarter = RegisterMiZoom(covered(40), key, c, t);
  auto more = RegisterMiZoom(covered(64), key, c, t);
  ASSERT_TRUE(clean.ok() && quarter.ok() && more.ok());
  std::printf("MI zoom peak curvature: clean %.1f, a quarter covered %.1f, 40 %% covered %.1f\n", clean->curvature,
              quarter->curvature, more->curvature);
  EXPECT_NEAR(std::log(quarter->zoom), std::log(1.07), 0.01);
  EXPECT_LT(quarter->curvature, 0.7 * clean->curvature);
  EXPECT_LT(more->curvature, quarter->curvature);
}

TEST(MiZoom, BadInputIsRefused) {
  const cv::Mat a = Textured(1);
  const Eigen::Vector2d c(160, 120);
  EXPECT_FALSE(RegisterMiZoom(a, cv::Mat(), c).ok());
  EXPECT_FALSE(RegisterMiZoom(a, a(cv::Rect(0, 0, 100, 100)).clone(), c).ok());
  EXPECT_FALSE(RegisterMiZoom(a, a, Eigen::Vector2d(NAN, 0)).ok());
  EXPECT_FALSE(RegisterMiZoom(a, a, Eigen::Vector2d(-50, 120)).ok());  // no domain
  MiZoomOptions bad;
  bad.coarse_step = 0;
  EXPECT_FALSE(RegisterMiZoom(a, a, c, Eigen::Vector2d::Zero(), bad).ok());
  bad = {};
  bad.half_range = 2;
  EXPECT_FALSE(bad.Validate().ok());
}


// A view under a global light gain (the simulator's light 0.7: each grey level times 0.7).
cv::Mat Dimmed(const cv::Mat& a, double gain) {
  cv::Mat out;
  a.convertTo(out, CV_8U, gain);
  return out;
}

TEST(MiGain, TheKeysGainIsRestoredAndNormalizedMiIsOneAgain) {
  const cv::Mat key = Textured(5);
  const cv::Mat dim = Dimmed(key, 0.7);
  const int bk = *BrightLevel(key), bd = *BrightLevel(dim);
  EXPECT_NEAR(double(bd) / bk, 0.7, 0.01);
  auto restored = ScaleGain(dim, double(bk) / bd);
  ASSERT_TRUE(restored.ok());
  // The same image again, to the rounding of the two grey scales.
  EXPECT_LE(cv::norm(*restored, key, cv::NORM_INF), 2.0);
  // Normalized MI of the dim view with the key image, before and after. The dim view fills
  // fewer of MI's 8 bins, so its self-MI falls more than its MI with the key does, and the ratio
  // of the same view runs far above 1 (the full-size runs under light 0.7 showed normalized MI
  // above 1 on most frames); on the key's grey scale it is 1 again.
  const double before = *MutualInformation(dim, key) / *MutualInformation(dim, dim);
  const double after = *MutualInformation(*restored, key) / *MutualInformation(*restored, *restored);
  std::printf("normalized MI of the 0.7 view with the key: %.3f before, %.3f after\n", before, after);
  EXPECT_GT(std::abs(before - 1), 0.2);
  EXPECT_NEAR(after, 1.0, 0.03);
  // Each view scaled on its own to a BrightLevel of 255: the same image again.
  EXPECT_LE(cv::norm(*NormalizeMiGain(dim), *NormalizeMiGain(key), cv::NORM_INF), 2.0);
  EXPECT_EQ(*BrightLevel(*NormalizeMiGain(dim)), 255);
  // Saturation: a gain above 1 clips at 255.
  auto bright = ScaleGain(key, 3.0);
  double lo = 0, hi = 0;
  cv::minMaxLoc(*bright, &lo, &hi);
  EXPECT_EQ(hi, 255);
}

TEST(MiGain, BadInputIsRefused) {
  EXPECT_FALSE(BrightLevel(cv::Mat()).ok());
  EXPECT_FALSE(BrightLevel(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(0))).ok());
  EXPECT_FALSE(BrightLevel(Textured(1), 0.5).ok());
  EXPECT_FALSE(ScaleGain(cv::Mat(10, 10, CV_32F, cv::Scalar(0)), 1.0).ok());
  EXPECT_FALSE(ScaleGain(Textured(1), 0.0).ok());
  EXPECT_FALSE(ScaleGain(Textured(1), NAN).ok());
  EXPECT_FALSE(NormalizeMiGain(cv::Mat()).ok());
  const cv::Mat black(20, 20, CV_8U, cv::Scalar(5));
  EXPECT_EQ(cv::norm(*NormalizeMiGain(black), black, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace vmap
