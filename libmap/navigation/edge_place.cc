#include "libmap/navigation/edge_place.h"

#include <algorithm>
#include <cmath>

namespace vmap {
namespace {

// Where the place is not known it is set only by kPlaceVotes measures in a row that agree with
// each other (their offset from the odometry within the gate's tolerance). Where it is known a
// measure more than kPlaceGate of the edge plus kPlaceGateM from it is left out and the odometry
// carries the place until its trust runs out.
constexpr int kPlaceVotes = 3;
constexpr double kPlaceGate = 0.15, kPlaceGateM = 0.02;
// MI where the place is counted from a switch but not trusted: its rule switches about halfway to
// I_NN, so the odometry's place is off by up to half an edge; measures more than kPlaceJump of
// the edge plus kPlaceJumpM from it do not vote.
constexpr double kPlaceJump = 0.5, kPlaceJumpM = 0.05;

}  // namespace

bool EdgePlace::Known() const {
  if (!(profile_.place_gain > 0)) return false;
  if (since_anchor_ <= profile_.place_trust_m) return true;
  return mi_ && counted_ && Remaining() <= kBlindFinishM;
}

double EdgePlace::RouteAt(int p) const {
  double at = 0;
  for (int q = 0; q < p && q + 1 < path_.n_keys(); ++q) {
    const double len = path_.EdgeLength(q);
    if (len < 0) return std::numeric_limits<double>::infinity();
    at += len;
  }
  return at;
}

double EdgePlace::MaxRouteByOdometry(double rate, double margin) const {
  return localization_route_ + localization_slack_ + (1 + rate) * since_localization_ + margin;
}

double EdgePlace::SwitchSpan(int p) const {
  const double len = path_.EdgeLength(p);
  if (!MiHalfway() || len <= 0 || p + 1 >= path_.n_keys() - 1) return len;
  const double next = path_.EdgeLength(p + 1);
  return next > 0 ? 0.5 * (len + next) : len;
}

void EdgePlace::Enter(int p, bool by_switch) {
  // A switch that came late (more odometry in the edge left than its expected span) credits the
  // excess to the next edge: the gate on the next switch then does not add to the delay.
  double carried = 0;
  if (by_switch && counted_ && p > 0) {
    const double left = SwitchSpan(p - 1);
    if (left > 0) carried = std::max(0.0, since_switch_ - left);
    // Where the place is known, an image rule that switched before I_N's place keeps the robot
    // that far behind the new I_P (NavProfile::carry_early_switch; MI's early switches in the
    // turns, where nothing is measured, added up otherwise).
    if (left > 0 && profile_.carry_early_switch && Known()) carried = std::max(-left, since_switch_ - left);
  }
  // The candidate's offset holds across switches only where the place is known (since_switch_
  // then moves on by the edge's length, as the place does).
  if (!Known() || !by_switch) candidate_.reset();
  if (!Known() || !by_switch) outlier_.reset();
  prev_ = p;
  if (!by_switch) {
    since_anchor_ = std::numeric_limits<double>::infinity();
    // A localization places the robot on edge (p, p + 1), somewhere along it.
    const double len = p + 1 < path_.n_keys() ? path_.EdgeLength(p) : 0.0;
    localization_route_ = len >= 0 ? RouteAt(p) + 0.5 * len : std::numeric_limits<double>::infinity();
    localization_slack_ = 0.5 * std::max(0.0, len);
    since_localization_ = 0;
  }
  since_switch_ = carried;
  counted_ = by_switch;
}

std::optional<double> EdgePlace::Update(std::optional<double> fraction, bool by_lines, bool odometry) {
  const double edge_len = path_.EdgeLength(prev_);
  // MI's zoom and the corners' expansion are biased in runs (a walker, one wall's texture, the
  // same corner pairs on consecutive frames): they pass the gate and the votes. The lines'
  // expansion is taken as it is.
  const bool corner_place = fraction && !mi_ && !by_lines;
  bool recover = false;
  if (fraction && (mi_ || corner_place) && edge_len > 0) {
    const double offset = *fraction * edge_len - since_switch_;
    const double tolerance = kPlaceGate * edge_len + kPlaceGateM;
    if (counted_ && Known()) {
      if (std::abs(offset) > tolerance && corner_place && tuning_.place_recover_votes > 0) {
        // Left out; the corners' measures left out in a row that agree with each other re-set the
        // place (PlaceTuning::place_recover_votes; MI's do not).
        if (outlier_ && std::abs(offset - *outlier_) <= tolerance) {
          ++outlier_votes_;
        } else {
          outlier_votes_ = 1;
        }
        outlier_ = offset;
        if (outlier_votes_ >= tuning_.place_recover_votes) {
          outlier_.reset();
          recover = true;
        } else {
          fraction.reset();
        }
      } else if (std::abs(offset) > tolerance) {
        fraction.reset();
      } else {
        outlier_.reset();
      }
      candidate_.reset();
    } else if (mi_ && counted_ && std::abs(offset) > kPlaceJump * edge_len + kPlaceJumpM) {
      fraction.reset();
      candidate_.reset();
    } else {
      // Counts the measure towards the candidate place: once kPlaceVotes in a row agree the place
      // is set from the measure (below: it was not known).
      if (candidate_ && std::abs(offset - *candidate_) <= tolerance) {
        ++candidate_votes_;
      } else {
        candidate_ = offset;
        candidate_votes_ = 1;
      }
      if (candidate_votes_ < kPlaceVotes) {
        fraction.reset();
      } else {
        candidate_.reset();
      }
    }
  }
  if (fraction && odometry && edge_len > 0 && profile_.place_gain > 0) {
    const double place = *fraction * edge_len;
    if (!counted_ || !Known() || recover) {
      // After an initial localization, or long without a measure, or the measures left out
      // agreeing: the place is known now.
      since_switch_ = place;
      counted_ = true;
    } else {
      since_switch_ += profile_.place_gain * (place - since_switch_);
    }
    since_anchor_ = 0;
  }
  return fraction;
}

}  // namespace vmap
