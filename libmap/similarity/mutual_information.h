// Mutual information between two images (thesis ch. 5, eqs. 5.1-5.21; [DM12], [DM13]): the value
// with N_c histogram bins and a cubic B-spline Parzen window, its gradient and Hessian with
// respect to a 2D image translation and to the robot's rotation, multi-scale Newton
// registration over a 2D translation (5.8-5.9), and (vmap) the zoom between two views along the
// optical axis (RegisterMiZoom: where along an edge MI maps are, from the view's expansion).
//
// Images: 8-bit (gray or BGR) or CV_32F gray in [0, 255], same size. "Moving" is the image whose
// pixels move with the parameters (the current image I), "reference" is fixed (the key image
// I_k). Everything here is pure computation: no state, thread-safe.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"

namespace vmap {

struct MiOptions {
  int bins = 8;  // N_c; intensities scaled by (N_c - 1) / 255 (5.7)
  // The joint histogram with AVX2 when the CPU has it; the results are the same either way (bit
  // for bit); false is for tests of the portable path.
  bool simd = true;
  Status Validate() const;
};

// MI = sum_ij p_ij log(p_ij / (p_i p_j)) (5.4 with the errata sign; nats), p from (5.5)-(5.6)
// with the cubic B-spline window (5.12). The histograms have N_c + 2 bins (one padding bin each
// side, centres -1 .. N_c) so that the window is a partition of unity over [0, N_c - 1].
// `mask` (optional CV_8U, same size): only nonzero pixels count.
StatusOr<double> MutualInformation(const cv::Mat& moving, const cv::Mat& reference, const MiOptions& options = {},
                                   const cv::Mat& mask = cv::Mat());

struct MiDerivatives {
  double value = 0.0;
  Eigen::VectorXd gradient;  // dMI / dparam
  Eigen::MatrixXd hessian;   // d2MI / dparam2 (exact, see below)
};

// The core of (5.10)-(5.16): given, per pixel, the moving intensity I (0..255), its derivatives
// dI/dq_k (`d_moving`, n images) and second derivatives d2I/dq_k dq_l (`d2_moving`, n*(n+1)/2
// images in the order (0,0), (0,1), ..., (0,n-1), (1,1), ...), all CV_32F, returns MI and its
// exact gradient and Hessian:
//   dMI  = sum_ij dp_ij log(p_ij / p_i)                                         (5.10)
//   d2MI = sum_ij [dp_ij dp_ij^T / p_ij + d2p_ij log(p_ij / p_i)] - sum_i dp_i dp_i^T / p_i
// The thesis's (5.11) (errata form) writes the first-order part as sum_ij dp^T dp (1/p_ij - 1/p_i),
// an approximation of the last sum; the exact form is what the finite-difference tests check.
StatusOr<MiDerivatives> MiWithImageDerivatives(const cv::Mat& moving, const std::vector<cv::Mat>& d_moving,
                                               const std::vector<cv::Mat>& d2_moving, const cv::Mat& reference,
                                               const MiOptions& options = {}, const cv::Mat& mask = cv::Mat());

// Derivatives with respect to t of MI(I(x + t), I_k(x)) at t = 0, pixels (L_x = identity in
// (5.15)-(5.16)). Image derivatives by central differences; the 1-pixel border is ignored.
StatusOr<MiDerivatives> MiTranslationDerivatives(const cv::Mat& moving, const cv::Mat& reference,
                                                 const MiOptions& options = {}, const cv::Mat& mask = cv::Mat());

// Derivatives with respect to the robot's rotation omega (radians), through the point interaction
// row L_x = (-(1 + x^2), -xy) (5.19) and its derivative H_x = (2x(1 + x^2), y(1 + 2x^2)) (5.20),
// x, y normalized by `camera` (distortion ignored), converted to pixels by fx, fy. This is the
// motion of the image of a camera rotating about its y axis, delta / Z neglected. The results are
// L_MIw (gradient, 1x1) and H_MIw (Hessian, 1x1) of (5.21)-(5.23).
StatusOr<MiDerivatives> MiRotationDerivatives(const cv::Mat& moving, const cv::Mat& reference, const Camera& camera,
                                              const MiOptions& options = {}, const cv::Mat& mask = cv::Mat());

struct MiRegistrationOptions {
  int bins = 8;
  int levels = 3;                   // pyramid levels (1 = full resolution only)
  int max_iterations_per_level = 20;
  double tolerance_px = 0.02;       // stop a level when the step is below this (that level's pixels)
  double max_shift_fraction = 0.2;  // |shift| per axis <= this * image size; the border band of that
                                    // width is excluded so the compared domain stays fixed
  Status Validate() const;
};

struct MiRegistration {
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();  // t maximizing MI(I(x + t), I_k(x)), pixels:
                                                    // the content of `reference` at x is at x + t in `moving`
  double mi = 0.0;                                  // MI at the optimum, full resolution (5.9)
  int iterations = 0;                               // Newton steps over all levels
};

// (5.8)-(5.9): coarse-to-fine Newton ascent (step -H^-1 g when H is negative definite, a gradient
// step otherwise, both with backtracking on MI) over a 2D translation.
StatusOr<MiRegistration> RegisterMi(const cv::Mat& moving, const cv::Mat& reference,
                                    const MiRegistrationOptions& options = {},
                                    const Eigen::Vector2d& initial_shift = Eigen::Vector2d::Zero());

// The zoom between two views along the optical axis (a vmap extension of ch. 5: where the key
// images are (how far along the edge the robot is) from the view's expansion, for MI maps, which
// keep no features). Model: reference(x) = moving(c + (x - c) / z + shift), c the principal
// point; z > 1 when the reference was taken nearer the scene. For a camera driving at a plane
// at depth Z, z = Z_moving / Z_reference. MI is evaluated at every log z of a grid on a level
// reduced `coarse_levels` times (the same compared domain for every z: the reference's pixels
// whose sources stay inside the moving image at the grid's smallest z), then the best grid point
// is refined on the full level by parabolas through it and its neighbours, halving the step.
struct MiZoomOptions {
  int bins = 8;
  double centre_log_zoom = 0.0;  // the grid's centre (a prediction)
  double half_range = 0.2;       // log z in centre +- half_range
  double coarse_step = 0.02;     // the grid's step in log z
  int coarse_levels = 1;         // pyrDown levels for the grid (0: the given level)
  int refinements = 2;           // parabola steps on the given level
  Status Validate() const;
};
struct MiZoom {
  double zoom = 1.0;     // z
  double mi = 0.0;       // MI at z on the given level
  double curvature = 0;  // -d2 MI / d(log z)^2 at the optimum by the last parabola (> 0: a peak)
  bool at_bound = false; // the grid's best was at an end of its range (the optimum may lie beyond)
};
StatusOr<MiZoom> RegisterMiZoom(const cv::Mat& moving, const cv::Mat& reference, const Eigen::Vector2d& centre,
                                const Eigen::Vector2d& shift = Eigen::Vector2d::Zero(), const MiZoomOptions& options = {});

// A global light gain between two views (vmap, for MI's fixed bins). MI's bins are fixed over
// 0..255 (5.7): under a light gain of 0.7 the view fills 70 % of them, its self-MI (the
// normalized MI's denominator) falls more than its MI with the key image, and normalized MI runs
// far above 1 (1.45 for the same view). BrightLevel is the (1 - clip) quantile of the
// intensities (clip of the pixels brighter); ScaleGain multiplies every pixel by `gain`
// (saturating): the current image scaled by BrightLevel(key) / BrightLevel(current) is on the key
// image's grey scale again.
StatusOr<int> BrightLevel(const cv::Mat& gray, double clip = 0.005);
StatusOr<cv::Mat> ScaleGain(const cv::Mat& gray, double gain);
// The image scaled so that its BrightLevel is 255 (a gain only: the dark end stays at 0), what
// navigation applies to the MI images of the law and the switching rules
// (NavRouteOptions::mi_gain_normalize). An image whose BrightLevel is under 16 (a black view) is
// returned as it is.
StatusOr<cv::Mat> NormalizeMiGain(const cv::Mat& gray);

// Normalized MI robust to occluders (a vmap extension of ch. 5: the thesis's global MI drops from
// 0.95 to 0.1 when a person walks close in front of the camera, and initial localization then
// preferred a key image 5 m away whose dark door matched the person). The registered pair (moving
// shifted by `shift`, as RegisterMi gives it) is cut into tiles; each tile's normalized MI
// MI(I_t, I_k,t) / MI(I_t, I_t) is compared with the median over the tiles that carry
// information, and the tiles far below it (an occluder in the moving image, or a part of the view
// that changed) are left out, at most `max_rejected_fraction` of them, the worst first. The result
// is the normalized MI of the kept pixels. A wrong place scores low on every tile, so few of its
// tiles are rejected and its score stays low.
struct RobustMiOptions {
  int bins = 8;
  int tiles_x = 6, tiles_y = 4;
  double outlier_ratio = 0.5;           // a tile below this times the median is an outlier
  double max_rejected_fraction = 0.4;   // of the informative tiles
  double min_tile_entropy = 0.05;       // nats: a flatter tile carries no information (left out, not voting)
  Status Validate() const;
};
struct RobustMi {
  double ratio = 0.0;       // MI / self-MI over the kept pixels (1 for identical images)
  double full_ratio = 0.0;  // the same over every tile
  int tiles = 0;            // informative tiles
  int rejected = 0;         // tiles left out
  // CV_8U, the reference's size (the registered frame): 255 on the kept informative tiles, 0 on
  // the rejected ones, the flat ones (no information in the moving image) and outside the domain.
  cv::Mat mask;
};
StatusOr<RobustMi> OcclusionRobustMi(const cv::Mat& moving, const cv::Mat& reference, const Eigen::Vector2d& shift,
                                     const RobustMiOptions& options = {});

}  // namespace vmap
