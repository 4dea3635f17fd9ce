// Junctions between teach runs: `mapctl link --auto` finds where two runs (or one run twice, a
// loop) see the same place facing the same way, and joins their key images with `junction`
// edges; `mapctl link A B` / `unlink A B` edit the graph by hand.
//
// The search, for the key images of one feature family:
//  1. a shortlist by global similarity: each key image's thumbnail (ShortlistDescriptor, the
//     normalized cross-correlation of 32 x 24 blurred thumbnails) against every other run's and
//     its own run's away from its neighbours; the `shortlist` best above `min_similarity`;
//  2. geometric verification of each candidate pair by its points: ORB matches (the key images'
//     stored ones for lines + points, detected on the key images for the other families) and the
//     5-point essential matrix's RANSAC inliers (a homography's where the views have no
//     baseline), the two views turned less than max_yaw_rad apart; and the family's own
//     matching, since navigation uses it across the junction: lines, the LBD matches that pass
//     the pairwise geometric check; MI, the mutual information after registration against the
//     key image's own (line matches and MI alone hold between the two ways of a symmetric
//     corridor);
//  3. sequence consistency, as SeqSLAM and DLoopDetector reject look-alike places: verified pairs
//     are first thinned to local maxima (for each key image, the nearest of the other run's key
//     images within 2 place_radius_m, both ways; nearest by the views' parallax: the median
//     motion of the inliers once the rotation the essential matrix gives is taken out), whose
//     inliers and parallax are also at least as good as each key image's with its own run's key
//     image `place_radius_m` away; they are then chained through steps of 0 to 3 key indices on
//     both runs (each run's key images are spaced by its own selection), verifying the
//     neighbours of the shortlist's pairs as the chain grows; a stretch needs
//     `min_consistent_pairs` pairs over `min_stretch_m` of both runs, and a slope between 0.5
//     and 2;
//  4. the stretch is extended at both ends while the next pair outward verifies and its views are
//     as near (by parallax) as the stretch's median pair; at both ends of it, the merge point (its
//     first pair no farther apart than three times that median) and the diverge point (its last
//     such pair), a junction edge each way between the two key images, with the evidence of that
//     pair.
// A forward camera at a 90-degree crossing shares little view: a pair may verify on the floor's
// and ceiling's tiles, but no stretch does. A look-alike corridor or two corners alike may pass
// the shortlist and even a pair's verification, but not a stretch of a metre.
// Within one run, the run's odometry gates where a loop can close (loop_drift).
//
// Each run replaces the map's automatic junctions in one transaction (the same map gives the
// same set: the result does not depend on the thread count); manual edges are kept and pairs a
// user unlinked (rejected_links) are never joined again.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/store/map_store.h"

namespace vmap {

struct LinkOptions {
  std::filesystem::path map_path;
  bool dry_run = false;            // find, report, write nothing
  std::string family;              // only this family ("" = every family of the map)
  int shortlist = 8;               // candidates per key image by global similarity
  double min_similarity = 0.3;     // thumbnail correlation below which a pair is not verified
  int min_consistent_pairs = 3;    // verified pairs a stretch needs
  double min_stretch_m = 1.0;      // and the length it needs along both runs (metres of odometry)
  // Key images of one run less than this far apart along it (metres of odometry; key images where
  // the run has none) are neighbours, not a loop.
  double loop_min_separation_m = 3.0;
  // A pair is one place only where it shares at least as many inliers, with no more parallax, as
  // each of its key images with its own run's key image this far away (metres along the run).
  double place_radius_m = 1.0;
  // Within one run, a loop closes only where the run's own odometry puts the two key images within
  // place_radius_m plus this fraction of the distance driven between them (and their headings
  // within max_yaw_rad plus this fraction, in rad per metre): odometry drifts, but not by metres
  // over a room.
  double loop_drift = 0.05;
  // Verification: ORB points and the essential matrix's RANSAC inliers for every family; lines
  // also need verified LBD matches, MI the registered MI over the key image's own.
  int min_point_inliers = 40;
  double max_yaw_rad = 0.5;        // views turned further apart than this are not one place
  double min_point_inlier_ratio = 0.4;  // inliers / matches
  int min_line_matches = 20;
  double min_mi_ratio = 0.6;
  int threads = 2;                 // decoding and verification threads
  bool report_pairs = false;       // fill LinkResult::pairs (every verified pair, for diagnosis)
  Status Validate() const;
};

// One pair whose verification ran.
struct VerifiedPair {
  KeyId a, b;
  std::string a_name, b_name;
  bool accepted = false;
  std::string rejected;   // why not: "matches", "yaw", "inliers", "lines", "mi", "reference", "not nearest"
  double parallax = -1;   // pixels; < 0 where the points did not verify
  LinkEvidence evidence;
};

struct FoundLink {
  KeyId from, to;
  std::string from_name, to_name;  // SEQUENCE:INDEX
  double cost = 0.0;               // metres (schema/FORMAT.md, "Edge costs")
  LinkEvidence evidence;
};

struct LinkResult {
  int64_t key_images = 0;
  int64_t pairs_shortlisted = 0;   // pairs the shortlist proposed
  int64_t pairs_verified = 0;      // pairs whose verification ran (shortlist and chain growth)
  int64_t pairs_accepted = 0;      // of those, the pairs that passed it
  int64_t stretches = 0;           // consistent stretches found
  int64_t skipped_rejected = 0;    // junctions not added: the pair was unlinked by hand
  int64_t skipped_manual = 0;      // not added: a manual edge joins the pair already
  int64_t removed = 0;             // earlier automatic junctions replaced (0 with dry_run)
  std::vector<FoundLink> junctions;  // written (or, with dry_run, that would be)
  std::vector<VerifiedPair> pairs;   // with LinkOptions::report_pairs
  double seconds = 0.0;
  double key_images_per_second = 0.0;
};

using LinkProgressFn = std::function<void(int64_t done, int64_t total)>;

// NotFound for a missing map; Cancelled (nothing written) when `cancel` is set.
StatusOr<LinkResult> RunLinkAuto(const LinkOptions& options, const LinkProgressFn& progress = {},
                                 const std::atomic<bool>* cancel = nullptr);

struct ManualLinkOptions {
  std::filesystem::path map_path;
  std::string from, to;   // nodes: place, SEQUENCE:INDEX or key id
  bool both_ways = false; // also to -> from
  double cost = -1.0;     // metres; < 0: from the pair's verification (as link --auto)
  bool dry_run = false;
};

struct ManualLinkResult {
  std::vector<FoundLink> links;  // added (unlink: removed)
  int64_t rejected = 0;          // unlink: pairs recorded so that --auto never joins them again
};

// Adds manual edges (the verification's evidence is stored; a pair that does not verify is still
// linked: the user decides). InvalidArgument for a key linked to itself, two families, or a
// manual edge that exists already; NotFound for unknown nodes. Removes the pair from the rejected
// ones. Nothing is written on error.
StatusOr<ManualLinkResult> RunLinkManual(const ManualLinkOptions& options);
// Removes every junction and manual edge from -> to (and to -> from with both_ways) and records
// the pair as rejected. NotFound when no such edge exists; nothing is written then.
StatusOr<ManualLinkResult> RunUnlink(const ManualLinkOptions& options);

}  // namespace vmap
