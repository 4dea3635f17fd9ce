#include "libmap/geometry/trifocal.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>

#include <Eigen/Dense>
#include <Eigen/SVD>

namespace vmap {
namespace {

constexpr int kMinimalSample = 13;  // 2 independent equations per triplet, 26 dof (2.21)

// Row-cofactors give the adjugate: adj(B) l is proportional to B^-1 l without dividing by det B,
// so a near-singular B gives a tiny (rejected) line instead of a numerical blow-up.
Eigen::Vector3d SolveAdjugate(const Eigen::Matrix3d& b, const Eigen::Vector3d& l) {
  const Eigen::Vector3d r0 = b.row(0), r1 = b.row(1), r2 = b.row(2);
  return r1.cross(r2) * l(0) + r2.cross(r0) * l(1) + r0.cross(r1) * l(2);
}

// Similarity H taking the endpoints of `view` to centroid 0, mean distance sqrt(2).
Eigen::Matrix3d NormalizingTransform(std::span<const LineTriplet> triplets, int view) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& tr : triplets) c += tr.view[view].start + tr.view[view].end;
  c /= 2.0 * static_cast<double>(triplets.size());
  double d = 0.0;
  for (const auto& tr : triplets) {
    d += (tr.view[view].start - c).norm() + (tr.view[view].end - c).norm();
  }
  d /= 2.0 * static_cast<double>(triplets.size());
  const double s = d > 0.0 ? std::sqrt(2.0) / d : 1.0;
  Eigen::Matrix3d h;
  h << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
  return h;
}

Eigen::Vector3d NormalizedLine(const Eigen::Matrix3d& h, const LineSegment2& seg) {
  const Eigen::Vector2d p = (h * seg.start.homogeneous()).hnormalized();
  const Eigen::Vector2d q = (h * seg.end.homogeneous()).hnormalized();
  return LineThrough(p, q);
}


// The tensor for points y_v = G_v x_v given T for points x_v, with H_v = G_v^-1:
// T'_i = sum_j H1(j, i) H2^-1 T_j H3^-T (lines map as l_y = G^-T l_x).
TrifocalTensor ChangeCoordinates(const std::array<Eigen::Matrix3d, 3>& t, const std::array<Eigen::Matrix3d, 3>& h) {
  const Eigen::Matrix3d h2_inv = h[1].inverse();
  const Eigen::Matrix3d h3_inv_t = h[2].inverse().transpose();
  TrifocalTensor out;
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    for (int j = 0; j < 3; ++j) m += h[0](j, i) * (h2_inv * t[j] * h3_inv_t);
    out.t[i] = m;
  }
  return out;
}

// Epipoles e' (view 2) and e'' (view 3) of a tensor: e'^T [u_1 u_2 u_3] = 0 and
// e''^T [v_1 v_2 v_3] = 0 with u_i, v_i the left and right null vectors of T_i (thesis 2.1.3.3).
void Epipoles(const std::array<Eigen::Matrix3d, 3>& t, Eigen::Vector3d* e2, Eigen::Vector3d* e3) {
  Eigen::Matrix3d u, v;
  for (int i = 0; i < 3; ++i) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(t[i], Eigen::ComputeFullU | Eigen::ComputeFullV);
    u.col(i) = svd.matrixU().col(2);
    v.col(i) = svd.matrixV().col(2);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> su(u.transpose(), Eigen::ComputeFullV);
  Eigen::JacobiSVD<Eigen::Matrix3d> sv(v.transpose(), Eigen::ComputeFullV);
  *e2 = su.matrixV().col(2).normalized();
  *e3 = sv.matrixV().col(2).normalized();
}

}  // namespace

Eigen::Vector3d TrifocalTensor::Transfer(int target, const Eigen::Vector3d& first,
                                         const Eigen::Vector3d& second) const {
  if (target == 0) {  // l_i = l'^T T_i l''
    return Eigen::Vector3d(first.dot(t[0] * second), first.dot(t[1] * second), first.dot(t[2] * second));
  }
  Eigen::Matrix3d b;
  if (target == 1) {
    // l = B l' with B(i, :) = (T_i l'')^T; first = l, second = l''.
    for (int i = 0; i < 3; ++i) b.row(i) = (t[i] * second).transpose();
  } else {
    // l = C l'' with C(i, :) = (T_i^T l')^T; first = l, second = l'.
    for (int i = 0; i < 3; ++i) b.row(i) = (t[i].transpose() * second).transpose();
  }
  return SolveAdjugate(b, first);
}

namespace {

// e = (x_s^T l, x_e^T l) and J J^T of the Sampson error (see TrifocalLineError); `line_norms` gets
// |l'_xy| |l''_xy| of the cross-product lines (the scale between e and the rows of A).
void SampsonTerms(const TrifocalTensor& tensor, const LineTriplet& triplet, Eigen::Vector2d* e_out,
                  Eigen::Matrix2d* jjt_out, double* line_norms) {
  const LineSegment2& s1 = triplet.view[1];
  const LineSegment2& s2 = triplet.view[2];
  const Eigen::Vector3d a1 = s1.start.homogeneous(), b1 = s1.end.homogeneous();
  const Eigen::Vector3d a2 = s2.start.homogeneous(), b2 = s2.end.homogeneous();
  const Eigen::Vector3d l1 = a1.cross(b1), l2 = a2.cross(b2);
  auto skew = [](const Eigen::Vector3d& v) {
    Eigen::Matrix3d m;
    m << 0, -v(2), v(1), v(2), 0, -v(0), -v(1), v(0), 0;
    return m;
  };
  // d(a x b)/da = -[b]_x, d(a x b)/db = [a]_x; only the x, y columns vary.
  const Eigen::Matrix<double, 3, 2> dl1_da = (-skew(b1)).leftCols<2>(), dl1_db = skew(a1).leftCols<2>();
  const Eigen::Matrix<double, 3, 2> dl2_da = (-skew(b2)).leftCols<2>(), dl2_db = skew(a2).leftCols<2>();
  const Eigen::Vector3d l = tensor.Transfer(0, l1, l2);
  Eigen::Vector2d e;
  Eigen::Matrix<double, 2, 12> j = Eigen::Matrix<double, 2, 12>::Zero();
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d x = (k == 0 ? triplet.view[0].start : triplet.view[0].end).homogeneous();
    e(k) = x.dot(l);
    const Eigen::Matrix3d m = x(0) * tensor.t[0] + x(1) * tensor.t[1] + x(2) * tensor.t[2];  // e = l1^T M l2
    j.block<1, 2>(k, 2 * k) = l.head<2>().transpose();
    const Eigen::RowVector3d de_dl1 = (m * l2).transpose();
    const Eigen::RowVector3d de_dl2 = (m.transpose() * l1).transpose();
    j.block<1, 2>(k, 4) = de_dl1 * dl1_da;
    j.block<1, 2>(k, 6) = de_dl1 * dl1_db;
    j.block<1, 2>(k, 8) = de_dl2 * dl2_da;
    j.block<1, 2>(k, 10) = de_dl2 * dl2_db;
  }
  *e_out = e;
  *jjt_out = j * j.transpose();
  if (line_norms) *line_norms = l1.head<2>().norm() * l2.head<2>().norm();
}

}  // namespace

double TrifocalLineError(const TrifocalTensor& tensor, const LineTriplet& triplet) {
  // Sampson approximation of the geometric error (thesis 2.1.3.4 b, [HZ03]): e^T (J J^T)^-1 e
  // with e = (x_s^T l, x_e^T l), l the line transferred from views 2 and 3, x_s, x_e the
  // endpoints of view 1, J = de / d(the 12 endpoint coordinates). Unlike a transfer error it
  // stays well conditioned for the short baselines of a robot driving forward.
  Eigen::Vector2d e;
  Eigen::Matrix2d jjt;
  SampsonTerms(tensor, triplet, &e, &jjt, nullptr);
  const double det = jjt.determinant();
  if (!(std::abs(det) > 0.0)) return std::numeric_limits<double>::infinity();
  const double err2 = e.dot(jjt.inverse() * e);
  return std::isfinite(err2) && err2 >= 0.0 ? std::sqrt(err2) : std::numeric_limits<double>::infinity();
}

StatusOr<TrifocalTensor> EstimateTrifocalLinear(std::span<const LineTriplet> triplets, const TrifocalTensor* prior) {
  const int n = static_cast<int>(triplets.size());
  if (n < kMinimalSample) {
    return InvalidArgument("trifocal tensor needs at least 13 line triplets, got " + std::to_string(n));
  }
  std::array<Eigen::Matrix3d, 3> h, h_inv;
  for (int v = 0; v < 3; ++v) {
    h[v] = NormalizingTransform(triplets, v);
    h_inv[v] = h[v].inverse();
  }
  TrifocalTensor prior_n;
  if (prior != nullptr) prior_n = ChangeCoordinates(prior->t, h_inv);

  // (2.21) with the line of view 1 written through its two endpoints: the line transferred from
  // views 2 and 3 must contain both endpoints, x^T (l'^T T_i l'')_i = 0, two independent equations
  // per triplet (the third row of [l]_x v = 0 is their combination). Unknown t(9 i + 3 q + r) = T_i(q, r).
  Eigen::MatrixXd a(2 * n, 27);
  for (int k = 0; k < n; ++k) {
    const LineSegment2& s0 = triplets[k].view[0];
    const Eigen::Vector3d l1 = NormalizedLine(h[1], triplets[k].view[1]);
    const Eigen::Vector3d l2 = NormalizedLine(h[2], triplets[k].view[2]);
    if (s0.Length() == 0 || l1.head<2>().squaredNorm() == 0 || l2.head<2>().squaredNorm() == 0) {
      return InvalidArgument("trifocal tensor: triplet " + std::to_string(k) + " has a zero-length segment");
    }
    const Eigen::Matrix3d outer = l1 * l2.transpose();  // outer(q, r) = l'_q l''_r
    // With a prior, each row is divided by its Sampson standard deviation: the algebraic fit then
    // approximates the geometric one (iteratively reweighted least squares).
    double weight[2] = {1.0, 1.0};
    if (prior != nullptr) {
      LineTriplet tn;
      for (int v = 0; v < 3; ++v) {
        tn.view[v].start = (h[v] * triplets[k].view[v].start.homogeneous()).hnormalized();
        tn.view[v].end = (h[v] * triplets[k].view[v].end.homogeneous()).hnormalized();
      }
      Eigen::Vector2d e_prior;
      Eigen::Matrix2d jjt;
      double line_norms = 1.0;
      SampsonTerms(prior_n, tn, &e_prior, &jjt, &line_norms);
      // Cauchy weight on the prior's geometric error (scale 1 px, pixels through h's scale is close
      // enough): the last outliers inside the threshold bias a plain least-squares fit.
      double robust = 1.0;
      if (std::abs(jjt.determinant()) > 0.0) {
        const double err2 = e_prior.dot(jjt.inverse() * e_prior) / (h[0](0, 0) * h[0](0, 0));
        if (std::isfinite(err2) && err2 >= 0.0) robust = 1.0 / std::sqrt(1.0 + err2);
      }
      for (int e = 0; e < 2; ++e) {
        if (jjt(e, e) > 0.0 && std::isfinite(jjt(e, e))) weight[e] = robust * line_norms / std::sqrt(jjt(e, e));
      }
    }
    for (int e = 0; e < 2; ++e) {
      const Eigen::Vector3d x = h[0] * (e == 0 ? s0.start : s0.end).homogeneous();
      for (int i = 0; i < 3; ++i) {
        for (int q = 0; q < 3; ++q) {
          for (int r = 0; r < 3; ++r) a(2 * k + e, 9 * i + 3 * q + r) = weight[e] * x(i) * outer(q, r);
        }
      }
    }
  }
  // Null vector from the 27x27 normal matrix: after the normalization its conditioning is fine
  // for double precision, and it is several times faster than an SVD of the tall A (RANSAC calls
  // this thousands of times).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 27, 27>> eig(a.transpose() * a);
  Eigen::Matrix<double, 27, 1> t = eig.eigenvectors().col(0);
  std::array<Eigen::Matrix3d, 3> tn;
  auto unpack = [&tn](const Eigen::Matrix<double, 27, 1>& v) {
    for (int i = 0; i < 3; ++i) {
      for (int q = 0; q < 3; ++q) {
        for (int r = 0; r < 3; ++r) tn[i](q, r) = v(9 * i + 3 * q + r);
      }
    }
  };
  unpack(t);
  if (n > kMinimalSample) {
    // Algebraic minimization (HZ alg. 16.2): with the epipoles of the linear solution fixed,
    // T_i = a_i e''^T - e' b_i^T is linear in the 18 entries of a_i, b_i (t = E x); minimize
    // |A t| over |t| = 1 in the range of E. The result is a geometrically valid tensor, which is
    // what keeps the transfer of lines far from the data accurate.
    Eigen::Vector3d e2, e3;
    Epipoles(tn, &e2, &e3);
    Eigen::Matrix<double, 27, 18> e = Eigen::Matrix<double, 27, 18>::Zero();
    for (int i = 0; i < 3; ++i) {
      for (int q = 0; q < 3; ++q) {
        for (int r = 0; r < 3; ++r) {
          e(9 * i + 3 * q + r, 3 * i + q) += e3(r);       // a_i(q) e''(r)
          e(9 * i + 3 * q + r, 9 + 3 * i + r) -= e2(q);   // - e'(q) b_i(r)
        }
      }
    }
    Eigen::JacobiSVD<Eigen::Matrix<double, 27, 18>> se(e, Eigen::ComputeFullU);
    int rank = 0;
    for (int k = 0; k < 18; ++k) rank += se.singularValues()(k) > 1e-9 * se.singularValues()(0) ? 1 : 0;
    const Eigen::MatrixXd ur = se.matrixU().leftCols(rank);
    const Eigen::MatrixXd au = a * ur;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> sa(au.transpose() * au);
    const Eigen::Matrix<double, 27, 1> tv = ur * sa.eigenvectors().col(0);
    unpack(tv);
  }
  // De-normalization: lines map as l^ = H^-T l, hence T_i = sum_j H1(j, i) H2^-1 T^_j H3^-T.
  TrifocalTensor out = ChangeCoordinates(tn, h);
  double norm = 0.0;
  for (const auto& m : out.t) norm += m.squaredNorm();
  norm = std::sqrt(norm);
  if (!(norm > 0.0)) return InvalidArgument("trifocal tensor: degenerate configuration");
  for (auto& m : out.t) m /= norm;
  return out;
}

Status TrifocalRansacOptions::Validate() const {
  if (!(threshold_px > 0.0)) return InvalidArgument("trifocal RANSAC: threshold_px must be positive");
  if (max_iterations < 1) return InvalidArgument("trifocal RANSAC: max_iterations must be >= 1");
  if (!(confidence > 0.0 && confidence < 1.0)) {
    return InvalidArgument("trifocal RANSAC: confidence must be in (0, 1)");
  }
  if (refinement_rounds < 0) return InvalidArgument("trifocal RANSAC: refinement_rounds must be >= 0");
  return Status::Ok();
}

StatusOr<TrifocalRansacResult> EstimateTrifocalRansac(std::span<const LineTriplet> triplets,
                                                      const TrifocalRansacOptions& options) {
  VMAP_RETURN_IF_ERROR(options.Validate());
  const int n = static_cast<int>(triplets.size());
  if (n < kMinimalSample) {
    return FailedPrecondition("trifocal RANSAC needs at least 13 line triplets, got " + std::to_string(n));
  }
  std::mt19937_64 rng(options.seed);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::vector<LineTriplet> sample(kMinimalSample);
  std::vector<LineTriplet> lo_subset;

  // MSAC score (truncated squared error, lower is better): unlike the inlier count it prefers the
  // model that fits its inliers best, which keeps a biased model from winning on a tie.
  const double thr2 = options.threshold_px * options.threshold_px;
  auto classify = [&](const TrifocalTensor& t, std::vector<int>* inliers) {
    inliers->clear();
    double cost = 0.0;
    for (int k = 0; k < n; ++k) {
      const double e = TrifocalLineError(t, triplets[k]);
      if (e <= options.threshold_px) {
        inliers->push_back(k);
        cost += e * e;
      } else {
        cost += thr2;
      }
    }
    return cost;
  };
  // One step of the shrinking-threshold re-estimation: refit `model` (Sampson-weighted by itself)
  // on the triplets within k * threshold of it. False when too few remain or the fit fails.
  auto refit_within = [&](double k, TrifocalTensor* model) {
    lo_subset.clear();
    for (int q = 0; q < n; ++q) {
      if (TrifocalLineError(*model, triplets[q]) <= k * options.threshold_px) lo_subset.push_back(triplets[q]);
    }
    if (static_cast<int>(lo_subset.size()) <= kMinimalSample) return false;
    auto refined = EstimateTrifocalLinear(lo_subset, model);
    if (!refined.ok()) return false;
    *model = *refined;
    return true;
  };

  TrifocalRansacResult best;
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<int> inliers;
  int needed = options.max_iterations;
  int it = 0;
  for (; it < needed && it < options.max_iterations; ++it) {
    // Partial Fisher-Yates: the first 13 entries of `order` are a uniform sample.
    for (int s = 0; s < kMinimalSample; ++s) {
      std::uniform_int_distribution<int> pick(s, n - 1);
      std::swap(order[s], order[pick(rng)]);
      sample[s] = triplets[order[s]];
    }
    auto model = EstimateTrifocalLinear(sample);
    if (!model.ok()) continue;
    double cost = classify(*model, &inliers);
    // Local optimization (LO-RANSAC, Chum et al. 2003) for every promising sample, not only a new
    // best: a 13-line minimal solution from noisy endpoints is poor, so its score says little about
    // where it leads. Re-estimate (Sampson-weighted) on the triplets within a shrinking threshold,
    // 3x down to 1x: the loose first sets pull the model towards the whole consensus.
    const bool promising = cost < best_cost || static_cast<int>(inliers.size()) >= std::max<int>(
                                                   2 * kMinimalSample, best.inliers.size() / 2);
    if (!promising) continue;
    TrifocalTensor local = *model;
    for (double k : {3.0, 2.0, 1.5, 1.0}) {
      if (!refit_within(k, &local)) break;
    }
    std::vector<int> local_inliers;
    const double local_cost = classify(local, &local_inliers);
    if (local_cost < cost) {
      cost = local_cost;
      model = local;
      inliers = local_inliers;
    }
    if (cost < best_cost) {
      best_cost = cost;
      best.tensor = *model;
      best.inliers = inliers;
      // (2.20): N = log(1 - p) / log(1 - w^m).
      const double w = static_cast<double>(best.inliers.size()) / n;
      const double pw = std::pow(w, kMinimalSample);
      if (pw >= 1.0) {
        needed = it + 1;
      } else if (pw > 0.0) {
        const double est = std::log(1.0 - options.confidence) / std::log1p(-pw);
        needed = static_cast<int>(std::min<double>(options.max_iterations, std::ceil(est)));
      }
    }
  }
  best.iterations = it;
  if (static_cast<int>(best.inliers.size()) < kMinimalSample) {
    return FailedPrecondition("trifocal RANSAC: no consistent set of 13 line triplets among " +
                              std::to_string(n));
  }
  // Final polish from the best model: the same shrinking-threshold re-estimation, repeated while
  // the MSAC score improves, then the consensus set of the final model.
  for (int round = 0; round < options.refinement_rounds; ++round) {
    bool improved = false;
    TrifocalTensor local = best.tensor;
    for (double k : {3.0, 2.0, 1.5, 1.0}) {
      if (!refit_within(k, &local)) break;
      const double cost = classify(local, &inliers);
      if (cost < best_cost) {
        best_cost = cost;
        best.tensor = local;
        best.inliers = inliers;
        improved = true;
      }
    }
    if (!improved) break;
  }
  return best;
}

}  // namespace vmap
