// The taught path's geometry as the navigator uses it: edge lengths, the key images' odometry
// headings interpolated along the edges, the path's curvature, what the law gives on the taught
// path (for the lead compensation), and what is left of the route. Positions are route positions
// of key images; a place is metres of odometry past I_P (route position `prev`) along the taught
// path. Everything is a pure function of the route.
#pragma once

#include <optional>

#include "libmap/navigation/control.h"
#include "libmap/navigation/nav_route.h"

namespace vmap {

class TaughtPath {
 public:
  explicit TaughtPath(const NavRoute& route) : route_(route) {}

  int n_keys() const { return int(route_.keys.size()); }
  // The odometry length of edge p (key p to p + 1); < 0 where unknown.
  double EdgeLength(int p) const { return route_.edges[size_t(p)].length_m; }
  // The heading change of the key images' odometry over edge q; nullopt where either has none.
  std::optional<double> EdgeTurn(int q) const;
  // The path's curvature from key image p on: the heading change over the path length, from p
  // to p + 1, or on to the first key image more than 2 cm from p (facing plain walls every teach
  // frame is a key image, 2 cm apart at 15 frames/s, and edges that short carry no usable
  // heading change). nullopt without odometry.
  std::optional<double> PathCurvature(int p) const;
  // The taught heading at `place` m along edge (prev, prev + 1), clamped to the edge; nullopt
  // without odometry or a length.
  std::optional<double> HeadingOnEdge(int prev, double place) const;
  // The taught heading `place` m past key image prev, on past it over the next edges (an edge of
  // no length turns all at once); nullopt without odometry.
  std::optional<double> HeadingAt(int prev, double place) const;
  // What the law gives on the taught path with the robot's heading `here`: lambda (w_N
  // (theta_N - here) + w_NN (theta_NN - here)) for I_N = prev + 1 and I_NN = prev + 2
  // (SideWeights of h1, h2; I_N's alone on the last edge). nullopt without odometry.
  std::optional<double> LawLead(int prev, double here, const LawWeights& w) const;
  // The taught heading change from `place` m along edge (prev, prev + 1) to d m further along
  // the path. nullopt without odometry.
  std::optional<double> HeadingChangeAhead(int prev, double place, double d) const;
  // The taught path from key image prev to the end, less `place`; infinite where an edge ahead
  // has no taught length.
  double RemainingRoute(int prev, double place) const;

 private:
  const NavRoute& route_;
};

}  // namespace vmap
