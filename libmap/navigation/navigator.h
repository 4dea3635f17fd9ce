// Navigation along a taught route (thesis 4, 5.2.3, 6.2.3, 7.2.2): initial localization of the
// current image among the route's key images (I_P, I_N), successive localization (switching
// I_P <- I_N, I_N <- I_NN with the thesis's criteria for each family), the visual servoing law
// giving omega, and the lost / relocalize / fail logic. One Navigator is fed the camera frames of
// one run, in order; it never talks to the robot: the caller sends the (v, omega) it returns (the
// simulator loop in libmap/navsim, navd on the real robot, `navd replay` open-loop).
//
// Thread safety: a Navigator is used by one thread. The route it shares is immutable.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/navigation/control.h"
#include "libmap/navigation/nav_route.h"

namespace vmap {

struct LocalizationOptions {
  // Initial localization: the key images whose shortlist descriptor correlates best with the
  // current image are scored fully (with their neighbours); 0 scores every key image (thesis).
  int shortlist = 8;
  // Lines families: where the shortlist's best key image (after the climb along the route)
  // shares fewer features than this, every key image is scored (0 = never). A walker in view
  // misleads the global descriptor: in the full-size room (lines + points, from 2.98 m, walkers
  // of seed 3) the shortlist held key images 17-18 and 35-41 only, its best (41, near the
  // route's end) shared 14-15 features, and the four runs failed (three stopped for the end
  // 3.7-4.3 m short of it, one was lost 98 cm off the path);
  // scoring the whole route found key image 6 with 249-262 (the right places score 106-283 in
  // the full-size worlds, lines alone 30-81).
  int shortlist_min_matches = 40;
  // MI: the same where the shortlist's best (after the climb) scores below this normalized MI
  // (0 = never, the default). Off because walkers fool MI's scores either way. Full size, MI
  // under walker seeds 2-4: in the room the shortlist held no key image near the robot on 6 of 24
  // starts (part-way under seeds 2 and 3, from the start under seed 4; a walker in view), its best
  // scored 0.21-0.64, and the runs failed or went 55-105 cm wide. With 0.8, scoring the whole route
  // (12-14 ms per key image: 2 s for room_corridor's 143) found the right place on 3 of them (8.0,
  // 9.7 and 7.0 cm); on the other 3 the walker lowered the right key image's MI below a wrong
  // one's (seed 2 part-way under 0.7: key image 36 0.66, the right one, 8, 0.51). But in the CI
  // room (MI part-way, seed 34) the shortlist's best was right at 0.33 and the whole route found
  // a wrong key image at 0.39 (the run failed, 26 cm). The right places score 0.33-1.3.
  double shortlist_min_mi = 0.0;
  // MI routes (vmap): initial localization and relocalization score the key images by their
  // verified ORB points (matched, then the essential matrix's RANSAC inliers, weighted by
  // scale_sigma), as lines + points does, and by MI only where the points' best shares fewer than
  // min_initial_matches (a view with no texture). Needs ORB points on the key images
  // (NavRouteOptions::mi_points); a key image without any (plain walls: 24 of the full-size
  // corridor's 107) scores 0, and a route with none at all localizes by MI. Full size (22 December 08:00, MI, walker seeds 1-4, 48 runs) it
  // found the right place on the 6 room starts where a walker misled MI's scores (55-105 cm wide
  // or failed; with it 5.2-22 cm). Alone it failed two CI room cases (10.3, 17.7 cm): MI's scores
  // had put them a key image ahead, which hid MI's law turning early by its look-ahead. With that
  // look-ahead taken out (NavigatorOptions::lead_mi) and the zoom's place capped past I_N, the 48
  // runs: 3 over 10 cm and none failed (9 over, 5 failed, with MI's scores and the thesis's law).
  bool mi_initial_points = true;
  // The best key image must share at least this many features (lines, lines+points: matched
  // lines plus verified ORB points) or reach this normalized MI (MI: MI / MI(I_a, I_a)).
  int min_initial_matches = 12;
  // Lines families: the score of a key image is weighted by how much the shared features' pattern
  // is scaled between it and the current image (s, the median distance ratio of matched pairs):
  // exp(-ln(s)^2 / (2 scale_sigma^2)); 0 = off (the thesis's plain count). Counts alone cannot
  // tell a key image 1.4 m nearer the same wall from the right one.
  double scale_sigma = 0.2;
  double min_initial_mi_ratio = 0.2;
  // Successive localization: a switch criterion must hold for this many consecutive frames.
  int switch_frames = 2;
  double mi_epsilon = 0.15;  // (5.2.3.1) normalized-MI switch rule
  // MI: "MI with I_NN above MI with I_N" counts only where MI with I_NN reaches this (vmap; the
  // thesis compares the two at any level). Below it, with a walker filling the view, the two
  // differ by noise (0.01 between values of 0.2) and the rule raced along the route: room MI seed
  // 4 had I_P 0.85 m ahead of the robot in 7 s and ran 0.9 m wide in the first turn. With 0.225
  // (1.5 epsilon) all 16 MI closed-loop cases pass (15 with epsilon; with 2 epsilon room_corridor
  // was lost on seed 31, its views there score 0.2-0.3).
  double mi_higher_floor = 0.225;
  // MI: initial localization (and relocalization) scores key images with OcclusionRobustMi
  // (tiles far below the median, or flat, left out) instead of the normalized MI of the whole
  // image. On by default: a person standing 2 m ahead matched the dark door of the route's last
  // key image (score 0.33 against 0.08 for the right place) and the run ended at once, 3.5 m
  // short; with it 4 of 5 seeded `room` MI runs reach the end (1 of 5 without), room_corridor
  // 3 of 7 within 10 cm either way (2026-12-13). navd key `robust-mi-initial`.
  bool robust_mi_initial = true;
  // MI: the law's MI derivatives skip the tiles OcclusionRobustMi rejected against I_N and I_NN
  // (the switching, lost and end rules keep the thesis's normalized MI). Off by default: with it
  // (and the robust initial localization) no `room` MI run was within 10 cm (p95 14-34 cm) and
  // room_corridor / corridor did worse (2 of 7 and 1 of 2 seeds within target, against 3 of 7
  // and 2 of 2; 2026-12-13). navd key `robust-mi`.
  bool robust_mi = false;
  // The three-view criterion n(I_a, I_N, I_NN) > n(I_P, I_a, I_N) counts only when its left side
  // has at least this many lines (below, two small counts differ by noise).
  int min_three_view = 20;
  // The same for the two-view criterion n(I_a, I_NN) > n(I_a, I_N), n(I_a, I_P) (lines and
  // points): its left side must reach this. People filling the view left 2-8 features, and 3 vs 8
  // switched twice in 0.5 s (simulator room, lines+points: the robot then steered for key images
  // 1.6 m ahead of it). Where no criterion can hold, the odometry rule below switches.
  int min_two_view = 12;
  // The three-view and two-view criteria hold when their left side exceeds the right by this
  // fraction (0 = the thesis's strict >). With key images 8-12 cm apart in a turn (the rotation
  // cap of select-keys) both sides are nearly equal and noise decided: lines+points switched three
  // times in 1.2 s and steered 2-3 key images ahead of its place (room, 12 cm wide). 10 %: room
  // lines+points p95 over 10 seeded runs 6.3 -> 5.1 cm mean, 5 -> 4 failures.
  double switch_margin = 0.1;
  // Lines+points, a vmap deviation: when the relative pose of I_a and I_N can be estimated from
  // the essential matrix of at least this many of I_N's corners tracked into I_a, "the camera is
  // ahead of I_N's place" replaces the three-view rule (lines+points key images lie too far apart
  // for lines to match between them; see navigator.cc).
  int min_pose_points = 25;
  // vmap rule: after a switch, the next switch waits until the robot's odometry has covered this
  // fraction of the distance to the next switch's expected place: the taught length of the edge
  // it switched onto (the key images' odometry distance), or for MI, whose rule switches about
  // halfway to I_NN, half of that edge and half of the next; 0 = off. With the MI curvature
  // feed-forward (see curvature_feedforward) the gate keeps MI's rule from racing ahead where
  // the view matches little (room, light 0.7, normalized MI 0.1-0.3 for metres: the low rule
  // switched 17 teach frames ahead of the robot and the next turn came early; MI cases within
  // 10 cm, 8 -> 9 of 14 with the gate). Without odometry (robot or map) it has no effect, nor
  // after an initial localization (the place within the edge is unknown). A criterion that held
  // at the first frames of an edge is noise: in the room, lines+points switched twice within 4 cm
  // (KLT had locked I_NN's corners wrongly while it was far ahead) and cut the corner by 0.4 m.
  double min_switch_fraction = 0.5;
  // ... but never more than this distance (m). A switch that came late (the odometry in the edge
  // it left exceeded that edge's length) counts the excess as already covered.
  double max_switch_wait_m = 0.25;
  // vmap rule (lines, lines+points): when no image criterion has switched by the time the
  // odometry since the last switch exceeds this factor times the edge's taught length plus
  // `odometry_switch_margin_m`, the switch is made on odometry (rule "odometry"); 0 = off. People
  // filling the view left 0-8 features and no criterion held for 6 s: the robot, still servoing
  // on an I_N it had passed 0.6 m before, drove straight on where the path turned (simulator
  // room, 1 m off). Not after an initial localization (the place within the edge is unknown),
  // nor for MI (its rule switches late by design). After an odometry switch the navigator
  // passes every further edge the odometry is past (by the edge's length, without factor or
  // margin), and after an image switch too where the edge is shorter than the robot goes in
  // `switch_frames` frames: facing a blank wall select-keys makes every frame a key image, and
  // one switch every other frame fell behind (corridor: 0.7 m past the end; room_corridor: 0.2 m
  // behind in its first turn, then lost).
  double odometry_switch_factor = 1.5;
  double odometry_switch_margin_m = 0.15;
  // vmap rules: the robot's place along the edge (I_P, I_N) measured by the view's expansion
  // (NavStep::edge_fraction). Lines families: the distances between near-vertical lines seen in
  // I_P, I_a and I_N (1-2 cm median error on the simulator's teach frames). MI: the zoom of the
  // view towards I_N against the edge's own (RegisterMiZoom), on straight edges, where MI with
  // I_N is 0.5 or more. Where the place is known a measure more than 15 % of the edge (plus 2 cm)
  // from it is left out, and the odometry carries the place until its trust runs out; where it
  // is not, it is set only by 3 measures in a row that agree (1.4 cm median, 5 cm at the 90th
  // percentile on the short room's teach frames). Where the place is known MI switches at I_N's place, as the other
  // families do (its image rule switches about halfway to I_NN), and an image switch before it
  // keeps the robot that far behind the new I_P. Where it is measured,
  // the odometry since the last switch is pulled towards it by `expansion_gain` per frame (0 =
  // off: none of these rules); after an initial localization the place within the edge is known
  // from then on. For `expansion_trust_m` of odometry after such a measure the place is trusted:
  // - a switch waits while the place is more than (1 - expansion_veto) of the edge (and 3 cm)
  //   short of I_N (0 = no veto; lines + points weighted: NavigatorOptions::weighted_expansion_veto);
  // - once the place is past I_N the switch is made by odometry (rule "odometry", without
  //   odometry_switch_factor and margin), and on over every edge the odometry is past.
  // Down the full-size corridor the three-view rule switched 0.15-0.3 m before I_N's place, the
  // odometry rule carried that on, the turn at the corridor's end came 0.24 m early and the robot
  // cut it and ran 0.15 m wide for 20 m (lines, light 1.3: p95 13.0 -> 3.2 cm with these rules
  // and the lead compensation, LeadCompensation).
  // MI's place is trusted for twice expansion_trust_m (its zoom is measured on fewer frames), and
  // in the last metre of the route after a switch whatever was measured (the end wall's views
  // share little: the robot finishes on odometry). In that last metre a collapse of the
  // similarity is not "lost" for any family whose place is known.
  double expansion_gain = 0.5;
  // MI's own pull towards its zoom's place, per frame, where expansion_gain is on (not 0). The
  // zoom's measures that pass the gate are still biased in runs (a walker, the first half of an
  // edge): at 0.5, room_corridor from 30 % under 0.7, seed 8, four of them took the place 12 cm
  // behind before the turn into the corridor (15.7 cm wide; 7.4 at 0.3). Over the 96 full-size MI
  // rows of seeds 1-8 (three worlds, both starts and lights, walkers on), 0.5 -> 0.3: sum of the
  // lateral p95 452.2 -> 428.9 cm, rows over 10 cm 6 -> 3; room_corridor 143.0 -> 100.8 cm (its
  // three over 10 cm all within), the room 231.7 -> 241.3 and the corridor 77.5 -> 86.9 (at most
  // 5.8); 12 rows better by more than 2 cm, 9 worse (one new over 10 cm: the room from the start
  // under 1.3, seed 5, 7.1 -> 10.2).
  double mi_expansion_gain = 0.3;
  // MI: the zoom's place along the edge from the view's zoom towards both I_P and I_N (one more
  // MI registration, against I_P, on the frames whose zoom towards I_N is measured), not from the
  // view's zoom towards I_N against the edge's zoom, which is measured between the two taught key
  // images; where the zoom towards I_P has no peak, as before. On 36 full-size MI rows (seeds 1,
  // 3, 8; three worlds, both starts and lights, walkers on), over the 9444 frames where both
  // zooms had a peak, the place's error: median 3.0 -> 2.5 cm, 75th percentile 8.2 -> 6.3, 90th
  // 23.3 -> 19.7. Over the 96 rows of seeds 1-8: sum of the lateral p95 346.1 -> 338.6 cm, rows
  // over 10 cm 1 -> 0 (room_corridor from 30 % under 0.7, seed 8, 11.3 -> 3.8), the widest 11.3
  // -> 9.6; about 1 ms more per MI frame at the median, 4 at the p95. navd key
  // `mi-place-both-keys`; see "Since 24 December 10:00" in docs/navigation-journal.md.
  bool mi_place_both_keys = true;
  // Lines + points: where the lines do not measure the place (too few near-vertical lines), the
  // corners do, by the same expansion of pairs of scene points seen in I_P, I_a and I_N (their
  // differences of azimuth and of elevation). On the CI room's teach frames (20 s at 7.5
  // frames/s) the lines measured it on 12 frames, the corners on 97 more: 109 measures, median
  // error 3.6 mm, 1.3 cm at the 90th percentile. A corner place is taken as MI's zoom is (a
  // lone one can be far off): where the place is known, one more than 15 % of the edge (plus 2
  // cm) from it is left out, even when 3 in a row agree (corner measures are biased alike on
  // consecutive frames: three 2.6-4.8 cm behind set the full-size room's first curve back and
  // the robot ran 8.1 cm wide, 4.4 cm now); where it is not, 3 in a row that agree set it. From 40
  // part-way starts in the full-size room's first curve (2.94-3.08 m, light 0.7 and 1.3, both
  // laws) all 40 runs reach the end, 30 within 5 cm, the widest 9.5 cm; with the lines alone 29
  // were within 5 cm, 4 ran 11.6-28.7 cm wide and 3 were lost (58-79 cm). false = the lines
  // alone.
  bool corner_place = true;
  // A pair of corners of I_P and I_N met in the view (one scene point to the corners' place) is
  // kept only within this many pixels (Sampson distance) of the edge's two-view geometry, the
  // essential matrix of I_P's corners tracked into I_N (none: every pair kept). Corners on a
  // repeated pattern (the room's dashed poster) pair with the wrong dash in the view: in the
  // full-size room's first curve, least squares from 30 % under light 1.3, 3 of 10-15 pairs were
  // another dash's, a third of the pairs' fractions were off and their median put the robot at
  // 0.93 of the edge where it was at 0.55 (6.7 cm wide, 5.05 with the check). Of the room's 20
  // curve starts per law (2.94-3.08 m, light 0.7 and 1.3) weighted 18 within 5 cm, the widest
  // 6.8 (14, 11.7 without), least squares 16, the widest 6.1 (17, 8.5); 3-6 px alike. 0 = off.
  double corner_pair_epipolar_px = 4.0;
  // Lines + points: the first KLT track of a key image's corners into the view (when it becomes
  // I_N or I_NN) starts from where the rotation between the view and the key image puts them,
  // the taught heading at the robot's place (the key images' odometry) less the key image's;
  // false = from the corners' own positions (no motion). From no motion KLT loses corners that
  // move further than its pyramid reaches, and the ones it keeps are stuck at about no motion:
  // a pure translation fits them whatever it is, so the essential matrix's RANSAC keeps them.
  // Measured on the full-size room_corridor (least squares from the start, light 1.3): on the
  // frames where the view is turned more than 0.06 rad from I_N, the points' law (7.6) towards
  // I_N is 0.095 rad/s (median) from the true heading difference, and the lines' 0.014; with
  // the rotation 0.017. The points' law is blind in turns without it, and the lead compensation,
  // the veto and the curvature feed-forward were measured so: with it, the CI room's ten
  // lines + points cases ran 3.8-15 cm wide (corridor and room_corridor 0.4-4.2, passing); with
  // it and all of the look-ahead taken out (lead_lines_points.fraction 1) the full-size room's
  // four runs under light 0.7 2.4 / 3.9 / 3.6 / 8.3 cm (weighted, least squares; start, 30 %).
  // Measured again with the defaults of 24 December (docs/navigation-journal.md, "Since 24
  // December 06:30"): the full-size lines + points rows of seeds 1-2 go wider with it, the sum
  // of their p95 120.6 -> 228.5 cm over 48 rows and 2 -> 12 of them over 5 cm. Off.
  bool predict_key_rotation = false;
  // The same from the rotation the view itself shows (before predict_key_rotation): the key
  // image's and the view's shift by phase correlation at a quarter of the resolution, the
  // horizontal shift read as the bearing of the pixel it moves the principal point to, where
  // the correlation's peak (its response, 0-1) is over view_rotation_min_response. In the
  // full-size room's first curve the shifts of I_NN's first tracks were -119 and -94 px where
  // its tracked corners then moved by a median -121 and -94, and those first tracks kept 35-55
  // inliers (from no motion 8-13).
  // The law, look-ahead and veto were tuned with the points blind in turns: with this alone the
  // full-size lines + points runs go wider (least squares in the room 8.5-10.4 cm); with it, all
  // of the look-ahead taken out wherever the place is known and the robust points' law, the
  // room's eight runs are within 4.3 cm but three others of the 24 are not
  // (docs/navigation-journal.md, "Since 22 December 00:00"). Off. Both predictions go through
  // the camera's lens model (the shift's bearing by BearingOfShift, the corners turned by
  // TurnPixelsAboutVertical).
  bool view_key_rotation = false;
  // Where the rotation the two images' shift shows (as view_key_rotation's) turns the view from a
  // key image by more than this, rad, the key image's first track is made twice: from where
  // FirstPrediction puts its corners and from where that rotation puts them; each corner keeps
  // the track whose patch matches better (Navigator: AddTurnedFirstTracks), unless the merged
  // tracks have fewer essential-matrix inliers than the first alone (on the desk's checkerboard
  // the shift locked onto the pattern's period and each moved corner landed two squares off; the
  // replay then ran I_P two key images ahead of the view). 0 = off, the default for least
  // squares; the weighted law has its own (NavigatorOptions::weighted_turned_first_track_rad).
  // From no motion KLT's pyramid (3 levels, a 13 px window) reaches about 25 px, 0.05 rad at
  // f = 500 px. Full size, the 24 least-squares rows of seeds 1-2 with 0.08: 51.1 -> 57.5 cm (sum
  // of p95; room_corridor from the start under light 1.3, seed 1, 2.7 -> 6.4)
  // (docs/navigation-journal.md, "Since 24 December 12:30" and "Since 24 December 14:39").
  double turned_first_track_rad = 0;
  // The corners' place needs pairs of corners from at least this many scene points (0 = any
  // that give the 8 pair places AgreedFraction needs, which 4 can). In the full-size
  // room_corridor (weighted from 30 % under light 1.3, with view_key_rotation, points-law robust
  // and all of the look-ahead taken out) 4 corners set the place 8 cm ahead before the dense-key
  // turn into the corridor, and the robot cut the turn (11.0 cm; 4.7 with 6). With the defaults
  // 6 moves the full-size lines + points runs both ways (docs/navigation-journal.md, "Since 22
  // December 00:00"). Off.
  int corner_place_min_corners = 0;
  // Lines + points, where the place is known: this many corner measures in a row that its gate
  // leaves out (more than 15 % of the edge plus 2 cm from it) and that agree with each other (each
  // within that tolerance of the one before, in offset from the place) re-set it; 0 = never, and the
  // odometry carries a wrong place until expansion_trust_m runs out. Full size, room_corridor from
  // 30 % under light 0.7 (least squares seed 3, weighted seed 4): right after a switch four corner
  // places 4-8 % of an edge behind I_P, read while few corner pairs were known, took the place 12 cm
  // back; the gate, centred there, left out the measures that followed (seed 3: the 13 on that edge;
  // re-set by six of them the place is 1.2 cm off), the place stayed 9-14 cm behind for 1-1.3 m into
  // the turn into the corridor (10.4 and 8.2 cm wide; 2.4 and 2.5 with 6). Over the 96 lines +
  // points rows of seeds 1-4 (both laws, starts and lights, walkers on) 6 re-sets the place in those
  // two runs only; 4 moves six rows, by at most 2.3 cm (sum of p95 245.0 -> 243.2). With 3 (an earlier
  // rule) the full-size room's first curve was re-set on three measures biased alike (8.1 cm wide
  // there, 4.4 without). MI's zoom measures are biased alike over longer runs (a walker, one wall's
  // texture): 6 re-set room_corridor MI from the start under 0.7, seed 2, 0.2 m ahead before the
  // turn into the corridor (2.5 -> 16.2 cm); 12 moved 9 of the 48 MI rows of seeds 1-4 both ways
  // (sum 223.2 -> 229.3 cm). MI does not re-set so.
  int place_recover_votes = 6;
  double view_rotation_min_response = 0.05;
  double expansion_veto = 0.75;
  double expansion_trust_m = 3.0;
  // Lost: the features shared with I_N and I_NN both fall under these for `lost_seconds`. For
  // lines (+ points) the bar is lost_max_shared or half the features of the richer of I_N and
  // I_NN, whichever is lower: where the teach run saw a plain wall (the key images hold 1-4
  // lines) sharing 1 is as much as the view can share (full-size corridor, lines+points: lost
  // 0.3 m from the end, sharing 1 line with key images that hold 2). Between key images of one
  // feature each the view is never lost: the odometry carries the robot there.
  int lost_max_shared = 6;            // lines (+ points)
  double lost_mi_ratio = 0.1;         // MI: normalized MI with both under this
  double lost_seconds = 1.5;
  // After a stop for lost, initial localization is retried on every frame for this long before
  // the run fails; so is the very first one (the robot waits, stopped, in state kLost).
  double relocalize_seconds = 3.0;
  // Relocalization after lost scores only the key images within this many of the I_P where the
  // route was lost (the robot stood still since); 0 = the whole route, as the initial one.
  int relocalize_window = 4;
  // vmap rule: the view ran ahead of (I_N, I_NN). The image rules switch one key image per
  // switch_frames frames, and where key images lie closer than the view moves in that time (a
  // fast turn, blurred frames: select-keys puts a key image on each) they fall behind; two or
  // more key images behind, the view shares few features with I_N and I_NN alike and no rule
  // moves on (a handheld office sequence, its odd frames replayed against a map of its even
  // ones, no odometry: lines stayed on its first edge for all 97 frames, lines + points on one
  // edge for its last 73, 21 key images behind, never lost: a few shared features stayed above
  // the lost bar). Where the features shared with I_N and I_NN (MI: normalized MI with both)
  // stay under view_ahead_fraction of I_N's own for switch_frames frames, the key images up to
  // view_ahead_window past I_NN are scored as initial localization scores them; the best, when
  // it is past I_NN, scores at least min_two_view (MI: min_initial_mi_ratio) and
  // view_ahead_ratio times I_N and I_NN, sets (I_P, I_N) with its better neighbour (switch rule
  // "view-ahead"; the place along the edge is then unknown, as after a relocalization). Only in
  // runs without odometry (none seen yet): with it the odometry rules catch up (odometry_switch_factor, and
  // the catch-up after a switch), and in the simulator this rule moved on 2-3 key images where
  // the robot was not ahead (a walker or the light took the view's features; full size, seed 1:
  // 3 of the 36 line-family runs, two of them 2.5 -> 8.4 and 9.4 cm). 0 = off.
  int view_ahead_window = 3;
  double view_ahead_fraction = 0.25;
  double view_ahead_ratio = 2.0;
  // End of route: with I_N the last key image there is no I_NN to switch on; the robot drives on
  // for the odometry length of the last edge from the moment it switched onto it (half of it
  // when the run started in that segment); it also stops when the view is nearly the last key
  // image (normalized MI >= 0.9, or 70 % of its features matched), and only then in a run
  // without odometry, or on a frame without it (before 23 December it stopped on the switch onto
  // the last edge there); with odometry but no taught length of the last edge it stops on that
  // switch.
  Status Validate() const;
};

// Where the place along the edge is known, `fraction` of the difference between what the law
// gives on the taught path at that place, lambda (w_N (theta_N - theta) + w_NN (theta_NN -
// theta)), and what it gives aiming `aim_m` ahead of the place, lambda (theta(+aim_m) - theta),
// is taken out of the law's omega; theta is the key images' odometry heading interpolated along
// the taught path. fraction 0 = off; (1, 0) is a law on the heading of the path under the robot.
// Full-size runs (14 December, navd run, seed 1, walkers, from the start and part-way, light 0.7
// and 1.3; p95 over 3 worlds x 4): lines+points least squares with (0.5, 0) 5 of 12 over 5 cm
// (room 7.1, corridor 5.9, room_corridor 5.0-5.9), with (1, 0.04) 1 (room 8.3), with (0.75, 0.04)
// none (1.2-4.1 cm; weighted 1.3-3.8 cm). The corridor's end turn, where the key images are a few
// cm apart and the look-ahead is short, lagged by 0.18 rad with (0.5, 0). In the room's first
// turn the law gives 0.6 of the rotation to I_N and I_NN (both families), so all of the taught
// look-ahead (1) over-corrects where the key images are far apart; (1, 0.1) turned early
// everywhere (5.4-10.3 cm). Lines alone are best with (0.5, 0): all 12 under 4.3 cm; with (1,
// 0.04) or (0.75, 0.04) room_corridor's four runs were 5.7-7.7 cm.
struct LeadCompensation {
  double fraction = 0.5;
  double aim_m = 0.0;
};

struct NavigatorOptions {
  LocalizationOptions localization;
  LawWeights weights;
  CombineLaw law = CombineLaw::kWeighted;  // lines+points: (7.7) or (7.10)
  // The lines law uses the lines seen in I_a, I_N and I_NN (6.2.3.2) when at least this many
  // survive the three-view match, else the lines of I_a matched in I_N and in I_NN separately
  // (two-view). A vmap rule: with key images far apart (lines+points maps) the three-view set can
  // be 3-5 lines while 20-30 match each key image, and a law on 3 lines steered the room runs off
  // a straight path.
  int law_min_three_view = 8;
  VelocityOptions velocity;
  // vmap extension: add the taught path's curvature between I_P and I_N (from the key images'
  // odometry) times v to the law's omega; for MI the mean of that edge's and the next's (its
  // rule holds (I_P, I_N) from the middle of the one to the middle of the other). An edge of
  // 2 cm or less is measured on to the next key images. Without odometry in the map it has no
  // effect.
  bool curvature_feedforward = true;
  // vmap extension, where the place along the edge is known (see
  // LocalizationOptions::expansion_gain).
  // The law steers for I_N and I_NN, ahead of the robot: on a turn it turns early by the
  // distance to them, which depends on the key images' spacing. See LeadCompensation; one per
  // family, as measured (the route's family picks it).
  LeadCompensation lead_lines{0.5, 0.0};
  LeadCompensation lead_lines_points{0.75, 0.04};
  // MI: where the place is known and the view registers with I_N (normalized MI 0.5 or more).
  // Without it (the thesis's law) MI turned early by its look-ahead and came out of the room's
  // curve 10-14 cm inside it (the CI room from 30 %, localized by points, the place known within
  // 3 cm); see docs/navigation-journal.md, "Since 22 December 09:30".
  // 0.625 since 24 December 07:40 (docs/navigation-journal.md): 96 full-size MI rows of seeds 1-8
  // 398.6 -> 370.3 cm (sum of p95), 20 better and 8 worse by over 1 cm, the room from the start
  // median 6.9 -> 5.4 cm (widest 10.2 -> 7.7); 0.75 went wider where the place was set ahead.
  LeadCompensation lead_mi{0.625, 0.0};
  // MI where its place along the edge is not known (MiHalfway: no zoom measure within the trust,
  // as through the room's curve, whose edges the zoom cannot measure, and after an initial
  // localization): this fraction of the law's look-ahead is taken out, at the place its rule
  // implies, in turns only (the mean curvature of the edge and the next 0.1 /m or more; on the
  // straights the look-ahead is the teach run's wiggle). The rule holds (I_P, I_N) from about the
  // middle of that edge to the middle of the next, so the robot is taken to be half the edge plus
  // the odometry since the switch past I_P. The same gate on MI with I_N (0.5) as lead_mi; its aim
  // is not used. 0 = off. Without it MI turned early by its look-ahead wherever the place was not
  // known: the full-size room from 30 %, no walkers, light 1.3, seed 1, ran 0.1-0.18 rad ahead of
  // the taught heading into the curve and 9 cm inside it (p95 11.5 cm; 7.6 with 0.3, 4.3 with 0.5
  // ungated). Full size, 96 MI rows of seeds 1-8 (walkers on), 0.3: only the room's 16 rows from
  // 30 % change, their sum of p95 132.9 -> 102.5 cm (13 better, 3 worse); without walkers the
  // room's rows over 10 cm 6 -> 1. See docs/navigation-journal.md, "Since 24 December 01:40".
  // 0.4 since 24 December 08:30 (with lead_mi 0.625): the room's 16 rows from 30 % 102.7 -> 78.4 cm,
  // over 10 cm 2 -> 0 (seed 8 under 1.3 15.3 -> 3.8); no other row changes (journal, that entry).
  double lead_mi_halfway = 0.4;
  // Lines + points least squares (7.10) takes its look-ahead out (lead_lines_points) only where
  // the lines measured the place, not where the corners did (LocalizationOptions::corner_place):
  // there the views hold few lines, the least squares follows the corners, and taking the
  // look-ahead out over-corrected (the CI room's five least-squares cases 6.6-13.0 cm, 1.1-4.1
  // without). The weighted law (7.7) needs it there (the room's five weighted cases 3.2-5.8 cm,
  // 4.2-8.3 without). Both measured before the corners' place was gated and voted; with both,
  // least squares 1.1-4.1 cm (1.3-2.7 with carry_early_switch), weighted 2.6-5.5.
  // false (the default since LeastSquaresWeights::kPrecision) = wherever the place is known: with
  // the families weighed by their residual scale the law follows the lines as the weighted law
  // and the lines' law do, and needs the look-ahead out as they do. Full size, the 48
  // least-squares runs of walker seeds 1-4 with kPrecision: 1 over 5 cm with false (mean 2.4 cm),
  // 5 with true (mean 3.0; the room's part-way starts 5.1-6.1 cm, where the look-ahead stayed in).
  bool least_squares_lead_on_lines_place = false;
  // Lines, and lines + points least squares, where the place along the edge is known: an image
  // rule that switches before I_N's place keeps the robot that far behind the new I_P, as MI's do
  // (LocalizationOptions::expansion_gain), instead of dropping the difference. In the CI room's
  // first curve, after an image switch 6 cm early, the place ran 6 cm ahead of the robot for the
  // rest of the run (weighted seed 34, then a known failure; with the carry 5.2 cm, 5.5 without).
  // Measured for least squares: the CI room's five cases 1.3-2.7 cm (1.1-4.1 without), full size
  // (navd run, 12 runs) 1.3-4.4 cm (1.3-4.9), the room's 20 least-squares curve starts 16 within
  // 5 cm, the widest 8.5 cm (12, 9.5). Lines: the CI room's six seeds 1.8-4.3 cm (2.3-5.5: seed
  // 31 passes now), room_corridor 0.5-1.0 (0.4-1.0), corridor the same; full size 2.1-3.7 cm
  // (0.9-4.3; the corridor's runs under light 0.7 0.9 -> 3.0 and 1.0 -> 3.1). The weighted law
  // ran two CI room cases over 5 cm with it (seeds 31 and 32: 5.4 and 5.6 cm, 4.1 and 4.3
  // without), so it keeps dropping the difference. false = lines and least squares drop it too.
  bool carry_early_switch = true;
  // Lines + points weighted (7.7), which drops that difference: where the place along the edge is
  // known, a switch waits while the place is more than (1 - weighted_expansion_veto) of the edge
  // (and 3 cm) short of I_N, instead of LocalizationOptions::expansion_veto. In the CI room's
  // first curve (seed 34, then a known failure) a three-view switch came at 0.249 m of an edge of
  // 0.319 m (7.7 cm before I_N's true place), inside the 0.75 veto's 8 cm: the place ran 6 cm
  // ahead of the robot for 140 frames and the robot 5.5 cm wide. With 0.85 the CI room's five
  // weighted cases run 2.6-3.2 cm (2.6-5.5 with 0.75), the four in corridor and room_corridor
  // 0.5-1.3 (0.5-1.7), full size (navd run, 12 runs) 1.7-3.9 cm (1.0-4.4), of the room's 20
  // weighted curve starts 19 within 5 cm, the widest 7.9 (18, 29.8 in session 15's sweep of
  // another change). With 0.9 the CI room's seed 32 ran 5.2 cm. Least squares keeps 0.75: with
  // 0.85 its room seed 31 ran 10.3 cm wide (2.0).
  double weighted_expansion_veto = 0.85;
  // Lines + points weighted (7.7), which weighs the points' law by the corners' count: the
  // LocalizationOptions::turned_first_track_rad of that law. In the full-size room's first curve
  // the view is turned 0.13-0.26 rad from I_N, and of the 26-137 corners tracked into it from no
  // motion 0-4 per frame had moved by that rotation: the points' term read -0.04 to +0.04 rad/s
  // where the lines' read +0.01 to +0.17, and the law followed the corners (6.5 cm wide, from
  // 30 % under light 1.3, seed 2; 2.5 with 0.08). Full size, the 72 weighted rows of seeds 1-6:
  // sum of p95 210.5 -> 189.4 cm, rows over 5 cm 5 -> 1 (the room from 30 % under 1.3, seed 1,
  // 1.8 -> 5.5); over 0.02 rad the small turns, which KLT reaches from no motion, changed tracks
  // too and room_corridor went 2.8 -> 8.9 (docs/navigation-journal.md, "Since 24 December
  // 12:30"). 0 = off.
  double weighted_turned_first_track_rad = 0.08;
  // Lines + points weighted (7.7): LawWeights::nn_line_cap of that law's lines term (an I_NN line
  // weighs at most this many times an I_N line; with h1 = 0.7, h2 = 0.3 it binds where I_NN has
  // fewer than about a fifth of I_N's lines). In the full-size room's row from 30 % under light
  // 1.3, seed 1 (5.5 cm), no corner was tracked at key image 33 and the lines' term, over 14-23
  // lines to I_N and 3-5 to I_NN, jumped between -0.19 and +0.63 rad/s; 4.0 cm with the bound.
  // Full size, the 72 weighted rows of seeds 1-6: sum of p95 189.3 -> 178.5 cm, rows over 5 cm
  // 1 -> 0; with 1 instead, room_corridor from the start under 0.7, seed 6, stalled against a
  // wall in the turn into the corridor (docs/navigation-journal.md, "Since 24 December 15:20").
  // 0 = no bound.
  double weighted_nn_line_cap = 2.0;
  Status Validate() const;
};

// The route options a navigator with options `o` runs on: `ro`, with the MI key images' ORB
// points left out where initial localization does not use them
// (LocalizationOptions::mi_initial_points). navd run, navd replay and RunNavSim load their routes
// with it.
inline NavRouteOptions RouteOptionsFor(NavRouteOptions ro, const NavigatorOptions& o) {
  ro.mi_points = ro.mi_points && o.localization.mi_initial_points;
  return ro;
}

struct InitialLocalization {
  bool ok = false;
  int best = -1;            // route position of the best key image
  int prev = -1, next = -1; // (I_P, I_N) route positions
  double best_score = 0.0;  // matched features, or normalized MI
  int candidates = 0;       // key images fully scored
  bool whole_route = false; // the shortlist's best scored too low and every key image was scored
  // MI routes (LocalizationOptions::mi_initial_points): the scores are verified ORB points; false
  // where they are normalized MI (the points' best shared too few, or the option is off).
  bool by_points = false;
  std::vector<std::pair<int, double>> scores;  // (route position, score) of each, best first
  double ms = 0.0;
};

enum class NavState {
  kLocalized,  // servoing between I_P and I_N
  kLost,       // stopped, relocalizing
  kEnd,        // the route's end was reached: stopped (final)
  kFailed,     // lost and relocalization failed, or initial localization failed: stopped (final)
};
const char* NavStateName(NavState s);  // "localized", "lost", "end", "failed"

struct NavStep {
  NavState state = NavState::kLocalized;
  int prev = -1, next = -1;   // route positions of I_P and I_N (-1 when not localized)
  double v = 0.0;             // m/s to command
  double omega = 0.0;         // rad/s to command (after limits and filter)
  double omega_law = 0.0;     // rad/s as the law gave it, less its lead compensation (LeadCompensation)
  double omega_feedforward = 0.0;  // rad/s of the path-curvature feed-forward (NavigatorOptions)
  double omega_lead = 0.0;    // rad/s of the lead compensation taken out of the law (0 where none)
  // Each family's law term before (7.7) / (7.10) combine them (lines families; nullopt where the
  // family had no term). omega_law + omega_lead is the combined law's omega.
  std::optional<double> omega_lines, omega_points;
  bool switched = false;      // I_P, I_N moved forward on this frame
  // The criterion that held on this frame (whether or not it switched yet): "" none,
  // "three-view", "two-view", "ahead" (lines+points pose), "mi-higher", "mi-low", "odometry"
  // (the odometry past the edge; see LocalizationOptions::odometry_switch_factor, expansion_gain),
  // "view-ahead" (moved on by more than one key image; LocalizationOptions::view_ahead_window).
  const char* switch_rule = "";
  bool relocalized = false;   // initial localization ran (again) and succeeded on this frame
  int lines = 0;              // lines used by the law (three-view set, or two-view)
  int points = 0;             // points used by the law
  int shared_n = 0;           // features shared with I_N (lines + points), MI: 0
  int shared_nn = 0;          // with I_NN
  double mi_n = 0.0;          // MI families: normalized MI with I_N / I_NN
  double mi_nn = 0.0;
  // The place along (I_P, I_N) by the view's expansion, 0 at I_P, 1 at I_N (measured before this
  // frame's switch; lines families: vertical lines, MI: the zoom); nullopt when nothing tells or
  // (MI) the measure was left out.
  std::optional<double> edge_fraction;
  // The same measure before the gates and votes that may leave it out (MI: capped 0.1 m past I_N,
  // see kMiPastNextM in navigator.cc), and what made it:
  // "lines" (vertical lines), "corners" (lines + points), "zoom" (MI); "" where none.
  std::optional<double> edge_fraction_measured;
  const char* edge_fraction_source = "";
  // The navigator's place along (I_P, I_N) after this frame's switch, m: the odometry it counts
  // from I_P's place (early and late switches carried, pulled towards the measured places; after
  // an initial localization, from there until a place is measured; 0 without odometry). And
  // whether it holds the place as known (a place measured within the trust distance).
  double place_m = 0.0;
  bool place_known = false;
  double ms = 0.0;            // processing time of this frame (measurement + localization + control)
  std::string reason;         // why a final state was entered
};

class Navigator {
 public:
  static StatusOr<std::unique_ptr<Navigator>> Create(std::shared_ptr<const NavRoute> route,
                                                     const NavigatorOptions& options = {});
  ~Navigator();

  const NavRoute& route() const { return *route_; }

  // Initial localization of `image` (8-bit gray or BGR of the route camera's size) over the
  // whole route; does not change the navigator's state.
  StatusOr<InitialLocalization> Localize(const cv::Mat& image);
  // Starts (or restarts) at a known pair (I_P, I_N) = (prev, prev + 1) instead of localizing.
  Status StartAt(int prev);

  // One frame: `t` s (monotonic, any origin), `odometry` when the robot reports it. The first
  // frame runs initial localization (unless StartAt was called). After kEnd or kFailed every
  // further step returns the same state with zero velocities. InvalidArgument for an image of
  // the wrong size or type (the state is unchanged).
  StatusOr<NavStep> Step(const cv::Mat& image, double t, const std::optional<Pose2>& odometry = std::nullopt);

  int key_switches() const { return switches_; }
  int relocalizations() const { return relocalizations_; }
  const std::optional<InitialLocalization>& first_localization() const { return first_; }

 private:
  struct Impl;
  Navigator(std::shared_ptr<const NavRoute> route, const NavigatorOptions& options);

  std::shared_ptr<const NavRoute> route_;
  NavigatorOptions options_;
  std::unique_ptr<Impl> impl_;
  int switches_ = 0;
  int relocalizations_ = 0;
  std::optional<InitialLocalization> first_;

 public:
  Navigator(const Navigator&) = delete;
  Navigator& operator=(const Navigator&) = delete;
};

}  // namespace vmap
