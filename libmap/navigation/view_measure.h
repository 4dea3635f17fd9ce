// What the current view says about the pair (I_P, I_N) and I_NN, one measurer per feature
// family behind one interface: the quantities of the switching criteria (6.2.3.1, 7.2.2.1,
// 5.2.3.1), the law's term (6.13, 7.6-7.10, 5.23), the place along the edge where the view's
// expansion tells it, and the shared features the lost rule counts. A measurer keeps per-key
// caches (KLT predictions, control-level images) for I_P, I_N and I_NN only.
#pragma once

#include <memory>
#include <optional>

#include "libmap/navigation/control.h"
#include "libmap/navigation/nav_frame.h"
#include "libmap/navigation/nav_options.h"
#include "libmap/navigation/nav_route.h"

namespace vmap {

// MI: below this normalized MI with I_N the zoom is noise (a walker, low light), and the lead
// compensation is left out.
inline constexpr double kMiRegisteredMin = 0.5;

struct ViewMeasure {
  // The place along (I_P, I_N), 0 at I_P, 1 at I_N, from the view's expansion; nullopt where
  // nothing tells.
  std::optional<double> edge_fraction;
  bool place_by_lines = false;  // edge_fraction is the lines' (not the corners' or MI's zoom)
  // Switching quantities.
  int three_next = 0;   // n(I_a, I_N, I_NN)
  int three_prev = 0;   // n(I_P, I_a, I_N)
  int two_nn = 0;       // n(I_a, I_NN)
  int two_n = 0;        // n(I_a, I_N)
  int two_p = 0;        // n(I_P, I_a)
  double mi_n = 0, mi_nn = 0;  // normalized MI with I_N, I_NN
  bool pose_known = false;  // lines + points: the relative pose of I_a and I_N was estimated
  bool passed_n = false;    // and puts I_a's camera centre ahead of I_N's
  std::optional<LawTerm> law;
  int law_lines = 0, law_points = 0;
  std::optional<double> omega_lines, omega_points;  // each family's term before they combine
};

class ViewMeasurer {
 public:
  virtual ~ViewMeasurer() = default;
  // The view against I_P = prev, I_N = prev + 1 and I_NN = prev + 2 (where it exists).
  virtual ViewMeasure Measure(const NavFrame& frame, int prev) = 0;
  // Drops the caches of key images other than prev .. prev + 2.
  virtual void Keep(int prev) = 0;
};

// The measurer of the route's family, with the options' profile for (family, law).
std::unique_ptr<ViewMeasurer> MakeViewMeasurer(const NavRoute& route, const NavigatorOptions& options);

}  // namespace vmap
