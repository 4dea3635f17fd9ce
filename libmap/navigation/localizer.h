// Initial localization and relocalization (thesis 4.1-4.3, 5.2.3.1, 6.2.3.1, 7.2.2.1): the key
// images of the route scored against the current view, the best with its better neighbour as
// (I_P, I_N). The score f(I_a, I_k) is the family's: matched lines (+ verified ORB points) for the
// lines families, weighted by how much the shared pattern is scaled; normalized MI for MI, or
// its key images' verified ORB points (LocalizationTuning::mi_initial_points).
// Not thread-safe: it keeps the current view's ORB points between the scores of one search.
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include "libmap/features/points.h"
#include "libmap/navigation/nav_frame.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/nav_route.h"

namespace vmap {

struct InitialLocalization {
  bool ok = false;
  int best = -1;            // route position of the best key image
  int prev = -1, next = -1; // (I_P, I_N) route positions
  double best_score = 0.0;  // matched features, or normalized MI
  int candidates = 0;       // key images fully scored
  bool whole_route = false; // the shortlist's best scored too low and every key image was scored
  // MI routes (LocalizationTuning::mi_initial_points): the scores are verified ORB points; false
  // where they are normalized MI (the points' best shared too few, or the option is off).
  bool by_points = false;
  std::vector<std::pair<int, double>> scores;  // (route position, score) of each, best first
  double ms = 0.0;
};

class Localizer {
 public:
  Localizer(const NavRoute& route, const NavTuning& tuning);

  // Over the whole route (a shortlist by the global descriptor, then a climb along the route
  // while a neighbour scores higher), or with `near` (relocalization after lost: the robot stood
  // still since it lost the route at I_P = near) over the key images within
  // LocalizationTuning::relocalize_window of it.
  InitialLocalization Localize(const NavFrame& frame, std::optional<int> near = std::nullopt);

  // ProgressTuning::view_ahead_window: of the key images from prev + 2 to view_ahead_window past
  // it, the best by the localization score, where it is past I_NN and scores at least the floor
  // (lines: SwitchTuning::min_two_view; MI: min_initial_mi_ratio) and view_ahead_ratio times I_N
  // and I_NN; the new I_P (the best and its better neighbour), or nullopt.
  std::optional<int> ScanAhead(const NavFrame& frame, int prev);

 private:
  double Score(const NavFrame& c, int k);
  InitialLocalization LocalizeBy(const NavFrame& c, std::optional<int> near);
  bool family_is_mi() const { return route_.family == KeyFamily::kMi; }

  const NavRoute& route_;
  const NavTuning& tuning_;
  std::optional<DescribedPoints> current_orb_;  // the view's ORB points, per search
  bool score_by_points_ = false;  // MI: Score counts verified ORB points instead of MI
  bool any_key_has_points_ = false;
};

}  // namespace vmap
