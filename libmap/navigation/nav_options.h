// What a Navigator runs with: the settings a user chooses (NavSettings: navd.yaml and navd's
// command line) apart from the tuned constants of the method (NavTuning: a `tuning:` section of
// navd.yaml may set them, no flag each). The tuned constants that differ by feature family and
// law are one NavProfile per (family, law). Why each constant has the value it has, with the
// runs that chose it, is in docs/navigation-journal.md; docs/configuration.md lists the keys.
#pragma once

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/mapping/trackers.h"
#include "libmap/navigation/control.h"

namespace vmap {

// The settings a user chooses.
struct NavSettings {
  CombineLaw law = CombineLaw::kWeighted;  // lines + points: (7.7) or (7.10)
  double gain = 1.0;                       // lambda of the servoing laws
  double cruise_speed = 0.15;              // m/s (ch. 7)
  double turn_speed = 0.08;                // m/s while the commanded turn is fast (VelocityOptions)
  double max_omega = 0.6;                  // rad/s: the fastest turn the servoing commands
  double max_omega_rate = 1.5;             // rad/s^2
  // s, first-order low-pass on omega; 0 = off (the thesis fed the raw law; with few matched
  // features the law jumps by +-0.4 rad/s from frame to frame).
  double omega_filter_s = 0.3;
  // Lost: the view shares too little with I_N and I_NN for this long; the robot stops.
  double lost_seconds = 1.5;
  // After a stop for lost (and before the first frame localizes) initial localization is tried
  // on every frame for this long before the run fails.
  double relocalize_seconds = 3.0;
  Status Validate() const;
};

// Where the place along the edge is known, `fraction` of the difference between what the law
// gives on the taught path at that place, lambda (w_N (theta_N - theta) + w_NN (theta_NN -
// theta)), and what it gives aiming `aim_m` ahead of the place, lambda (theta(+aim_m) - theta),
// is taken out of the law's omega; theta is the key images' odometry heading interpolated along
// the taught path. The law steers for I_N and I_NN, ahead of the robot: in a turn it turns early
// by the distance to them. fraction 0 = off; (1, 0) is a law on the heading under the robot.
struct LeadCompensation {
  double fraction = 0.5;
  double aim_m = 0.0;
};

// The constants that differ by (family, law). NavTuning::Profile picks one.
struct NavProfile {
  // The look-ahead taken out where the place along the edge is known (MI: where the view also
  // registers with I_N, normalized MI 0.5 or more).
  LeadCompensation lead;
  // MI where the place is not known, in turns: this fraction of the look-ahead taken out at the
  // place its rule implies (half the edge plus the odometry since the switch). 0 = off.
  double lead_halfway = 0.0;
  // Where the place is known, a switch waits while the place is more than (1 - this) of the
  // edge (and 3 cm) short of I_N; 0 = no veto.
  double expansion_veto = 0.75;
  // Where the place is known, an image switch before I_N's place keeps the robot that far behind
  // the new I_P (false: the difference is dropped).
  bool carry_early_switch = true;
  // Lines + points: where the two images' shift shows the view turned from a key image by more
  // than this (rad), its corners' first track is made from no motion and from where that
  // rotation puts them, each keeping the better match (Navigator: AddTurnedFirstTracks). 0 = off.
  double turned_first_track_rad = 0.0;
  // The lines' robust law: an I_NN line weighs at most this many times an I_N line (0 = no
  // bound: each side's weight is shared among its lines, and a few I_NN lines then swing the fit).
  double nn_line_cap = 0.0;
  // Pull of the odometry's place along the edge towards the view's measure of it, per frame
  // (lines: the expansion of near-vertical lines and corners; MI: the zoom). 0 = off: none of the
  // place rules, the thesis's switching and the odometry rule alone.
  double place_gain = 0.5;
  // For this much odometry after a measure the place is trusted (NavPlace::Known).
  double place_trust_m = 3.0;
  Status Validate(const char* name) const;
};

// Initial localization and relocalization (4.1-4.3, 5.2.3.1, 6.2.3.1, 7.2.2.1).
struct LocalizationTuning {
  // The key images whose shortlist descriptor correlates best with the view are scored fully
  // (with the climb along the route); 0 scores every key image (the thesis).
  int shortlist = 8;
  // Lines families: where the shortlist's best shares fewer features than this, every key image
  // is scored (a walker in view misleads the global descriptor); 0 = never.
  int shortlist_min_matches = 40;
  // The best key image must share at least this many features (lines, lines + points: matched
  // lines plus verified ORB points), or reach this normalized MI (MI).
  int min_initial_matches = 12;
  double min_initial_mi_ratio = 0.2;
  // Lines families: a key image's score is weighted by exp(-ln(s)^2 / (2 scale_sigma^2)), s the
  // scale of the shared pattern between it and the view (counts alone cannot tell a key image
  // 1.4 m nearer the same wall from the right one); 0 = the plain count.
  double scale_sigma = 0.2;
  // MI: key images scored by their verified ORB points (as lines + points does), by MI only where
  // the points' best shares fewer than min_initial_matches. Needs NavRouteOptions::mi_points.
  bool mi_initial_points = true;
  // MI: scores by OcclusionRobustMi (tiles far below the median, or flat, left out) instead of the
  // whole image's normalized MI (a person 2 m ahead matched the dark door of the last key image).
  bool robust_mi_initial = true;
  // Relocalization after lost scores only the key images within this many of the I_P where the
  // route was lost (the robot stood still since); 0 = the whole route.
  int relocalize_window = 4;
  Status Validate() const;
};

// Successive localization: when I_P <- I_N, I_N <- I_NN (5.2.3.1, 6.2.3.1, 7.2.2.1, and vmap's
// rules on the odometry).
struct SwitchTuning {
  int switch_frames = 2;  // a criterion must hold on this many consecutive frames
  double mi_epsilon = 0.15;  // (5.2.3.1) normalized-MI rule
  // MI: "MI with I_NN above MI with I_N" counts only where MI with I_NN reaches this (below it,
  // with a walker filling the view, the two differ by noise).
  double mi_higher_floor = 0.225;
  // The three-view criterion counts only when its left side has this many lines, the two-view
  // one this many features (two small counts differ by noise).
  int min_three_view = 20;
  int min_two_view = 12;
  // Both hold when their left side exceeds the right by this fraction (0 = the thesis's >).
  double switch_margin = 0.1;
  // Lines + points: "the camera is ahead of I_N's place" (the essential matrix of at least this
  // many of I_N's corners tracked into the view) replaces the three-view rule.
  int min_pose_points = 25;
  // After a switch the next waits until the odometry has covered this fraction of the distance
  // to the next switch's expected place, but never more than max_switch_wait_m; 0 = off.
  double min_switch_fraction = 0.5;
  double max_switch_wait_m = 0.25;
  // Lines families: no image rule by the time the odometry since the last switch exceeds factor
  // x the edge's taught length + margin: switch on odometry. factor 0 = off.
  double odometry_switch_factor = 1.5;
  double odometry_switch_margin_m = 0.15;
  // An image rule may not put I_P further along the route than the odometry since the last
  // localization allows: the localization's place (the middle of its edge, give or take half the
  // edge) plus the odometry driven, (1 + odometry_bound_rate) times it, plus
  // odometry_bound_margin_m. A walker or a repeated pattern then cannot push the key images metres
  // ahead of the robot. Off without odometry.
  bool odometry_bound = true;
  double odometry_bound_rate = 0.15;
  double odometry_bound_margin_m = 0.3;
  Status Validate() const;
};

// The place along the edge (I_P, I_N) measured by the view (NavPlace, the view measurers).
struct PlaceTuning {
  // MI: the place from the view's zoom towards both I_P and I_N, not from the zoom towards I_N
  // against the edge's own zoom.
  bool mi_place_both_keys = true;
  // Lines + points: where the lines do not measure the place, the corners' expansion does.
  bool corner_place = true;
  // A pair of corners of I_P and I_N met in the view counts for the corners' place only within
  // this many pixels (Sampson) of the edge's two-view geometry (repeated patterns); 0 = off.
  double corner_pair_epipolar_px = 4.0;
  // Lines + points, where the place is known: this many corner measures in a row that the gate
  // leaves out and that agree with each other re-set it; 0 = never.
  int place_recover_votes = 6;
  // The turned first tracks (NavProfile::turned_first_track_rad) trust the two images' shift
  // only where the phase correlation's peak response is above this.
  double view_rotation_min_response = 0.05;
  Status Validate() const;
};

// Lost, and the rule for views that ran ahead of the key images in runs without odometry.
struct ProgressTuning {
  // Lost: the features shared with I_N and I_NN both under this (lines families; or half the
  // richer key image's features where that is lower) or normalized MI under lost_mi_ratio (MI),
  // for NavSettings::lost_seconds.
  int lost_max_shared = 6;
  double lost_mi_ratio = 0.1;
  // Runs without odometry: where the view shares under view_ahead_fraction of I_N's features
  // with I_N and I_NN for switch_frames frames, the key images up to view_ahead_window past I_NN
  // are scored; one that scores view_ahead_ratio times I_N and I_NN moves the navigator on to
  // it. window 0 = off.
  int view_ahead_window = 3;
  double view_ahead_fraction = 0.25;
  double view_ahead_ratio = 2.0;
  Status Validate() const;
};

// The laws' constants (ch. 5-7) other than the gain.
struct LawTuning {
  double h1 = 0.7;        // weight of the error to I_N (h1 for lines, g1 for points)
  double h2 = 0.3;        // weight of the error to I_NN
  double epsilon = 0.01;  // guard on J_a (6.13)
  FeatureLawForm lines_form = FeatureLawForm::kRobust;
  FeatureLawForm points_form = FeatureLawForm::kCentroid;
  LeastSquaresWeights least_squares = LeastSquaresWeights::kPrecision;
  double robust_scale_floor = 0.003;  // normalized units (LawWeights)
  // The lines law uses the three-view set (6.2.3.2) when at least this many lines survive it,
  // else the lines of I_a matched in I_N and in I_NN separately.
  int min_three_view = 8;
  // The taught path's curvature (the key images' odometry) times v added to the law's omega.
  bool curvature_feedforward = true;
  // |omega| above this counts as turning: the forward speed is NavSettings::turn_speed.
  double turn_omega = 0.05;
  Status Validate() const;
};

struct NavTuning {
  LocalizationTuning localization;
  SwitchTuning switching;
  PlaceTuning place;
  ProgressTuning progress;
  LawTuning law;
  NavProfile lines{{0.5, 0.0}, 0.0, 0.75, true, 0.0, 0.0, 0.5, 3.0};
  NavProfile lines_points_weighted{{0.75, 0.04}, 0.0, 0.85, false, 0.08, 2.0, 0.5, 3.0};
  NavProfile lines_points_least_squares{{0.75, 0.04}, 0.0, 0.75, true, 0.0, 0.0, 0.5, 3.0};
  NavProfile mi{{0.625, 0.0}, 0.4, 0.75, true, 0.0, 0.0, 0.3, 6.0};
  // The profile of a route's family and the law (the lines and MI families have one each).
  const NavProfile& Profile(KeyFamily family, CombineLaw law) const;
  NavProfile& Profile(KeyFamily family, CombineLaw law);
  Status Validate() const;
};

struct NavigatorOptions {
  NavSettings settings;
  NavTuning tuning;
  Status Validate() const;
};

// The law weights of the family's law(s): the gain from the settings, the rest from the tuning;
// `lines` adds the profile's nn_line_cap (the lines' law; the points' and MI's have none).
LawWeights LawWeightsFor(const NavigatorOptions& o, const NavProfile& profile, bool lines);
// The velocity shaping of the settings.
VelocityOptions VelocityFor(const NavigatorOptions& o);

}  // namespace vmap
