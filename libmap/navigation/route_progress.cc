#include "libmap/navigation/route_progress.h"

#include <algorithm>

namespace vmap {

RouteProgress::RouteProgress(const NavRoute& route, const NavTuning& tuning) : route_(route), tuning_(tuning) {}

int RouteProgress::KeyFeatures(int k) const {
  const NavKey& key = route_.keys[size_t(k)];
  return key.lines.size() + int(route_.family == KeyFamily::kLinesPoints ? key.corners.size() : 0);
}

void RouteProgress::Entered(int prev, bool by_switch) {
  // The view-ahead votes hold across an image switch (the view that shared little with the old
  // pair has run further ahead still), not across a relocalization or a move.
  if (!by_switch) view_ahead_votes_ = 0;
  collapsed_since_.reset();
  end_armed_ = false;
  end_remaining_ = -1;
  if (prev + 1 == n_keys() - 1) {
    // The last edge: driven for its odometry length from the switch onto it (half of it when the
    // run started in that segment).
    const double len = route_.edges[size_t(prev)].length_m;
    if (len >= 0) {
      end_remaining_ = by_switch ? len : 0.5 * len;
      end_armed_ = true;
    }
  }
}

bool RouteProgress::Collapsed(const ViewMeasure& m, const EdgePlace& place) const {
  if (place.Known() && place.Remaining() <= EdgePlace::kBlindFinishM) return false;
  const int prev = place.prev();
  const ProgressTuning& pt = tuning_.progress;
  if (route_.family == KeyFamily::kMi) {
    return m.mi_n < pt.lost_mi_ratio && (prev + 2 >= n_keys() || m.mi_nn < pt.lost_mi_ratio);
  }
  // Where the teach run saw a plain wall (key images of 1-4 lines) sharing 1 is as much as the
  // view can share: the bar is half the richer key image's features where that is lower.
  int richest = KeyFeatures(prev + 1);
  if (prev + 2 < n_keys()) richest = std::max(richest, KeyFeatures(prev + 2));
  return std::max(m.two_n, m.two_nn) < std::min(pt.lost_max_shared, richest / 2);
}

bool RouteProgress::LostAfter(bool collapsed, double t, double lost_seconds) {
  if (!collapsed) {
    collapsed_since_.reset();
    return false;
  }
  if (!collapsed_since_) collapsed_since_ = t;
  if (t - *collapsed_since_ < lost_seconds) return false;
  lost_since_ = t;
  collapsed_since_.reset();
  return true;
}

bool RouteProgress::AtEnd(const ViewMeasure& m, const EdgePlace& place, bool switched, bool measured_before,
                          bool run_has_odometry, bool odometry, double travelled) {
  const int prev = place.prev();
  // The image says the robot is at the last key image's place when the view is nearly that
  // image: MI normalized by I_a's own above 0.9, or most of its features matched.
  const int features = KeyFeatures(prev + 1);
  const double mi_last = measured_before ? m.mi_nn : m.mi_n;
  const int shared_last = measured_before ? m.two_nn : m.two_n;
  const bool at_last = route_.family == KeyFamily::kMi ? mi_last >= 0.9 : features > 0 && shared_last >= 0.7 * features;
  // In a run without odometry (a replayed recording) the view alone says when the end is reached.
  // With odometry but no taught length of the last edge the run ends on the switch onto it; a
  // frame without odometry in a run with it waits for the view or the next frame.
  bool end = at_last;
  if (run_has_odometry && !end_armed_) {
    end = true;
  } else if (run_has_odometry && odometry) {
    if (!switched) end_remaining_ -= travelled;
    end = end_remaining_ <= 0 || at_last;
    if (route_.family == KeyFamily::kMi && place.Known()) {
      // MI normalized by I_a's own is above 1 on most frames in low light: where the place along
      // the edge is known, it says when the robot is at the last key image's place.
      end = place.place_m() >= route_.edges[size_t(prev)].length_m;
    }
  }
  return end;
}

bool RouteProgress::ViewAheadDue(const ViewMeasure& m, int prev, bool run_has_odometry) {
  const ProgressTuning& pt = tuning_.progress;
  // Little: MI normalized by the view's own under view_ahead_fraction with both, or the shared
  // features under that fraction of I_N's own.
  const bool little = route_.family == KeyFamily::kMi ? std::max(m.mi_n, m.mi_nn) < pt.view_ahead_fraction
                                                      : std::max(m.two_n, m.two_nn) < pt.view_ahead_fraction * KeyFeatures(prev + 1);
  if (pt.view_ahead_window <= 0 || run_has_odometry || prev + 2 >= n_keys() || !little) {
    view_ahead_votes_ = 0;
    return false;
  }
  if (++view_ahead_votes_ < std::max(1, tuning_.switching.switch_frames)) return false;
  view_ahead_votes_ = 0;
  return true;
}

}  // namespace vmap
