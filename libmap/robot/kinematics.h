// Unicycle / differential-drive kinematics shared by the simulated Pioneer and the real driver
// (thesis (2.34) with the erratum of METHOD.md). Units: metres, radians, seconds.
#pragma once

#include "libmap/core/types.h"

namespace vmap {

// Pose after driving at constant (v, omega) for dt seconds from `start`: the exact arc.
Pose2 IntegrateUnicycle(const Pose2& start, double v, double omega, double dt);

// Wheel linear speeds (m/s) of a differential drive with wheel separation `track` (m).
struct WheelSpeeds {
  double left = 0.0;
  double right = 0.0;
};
WheelSpeeds WheelsFromUnicycle(double v, double omega, double track);
// (v, omega) from wheel speeds: v = (r + l) / 2, omega = (r - l) / track.
void UnicycleFromWheels(const WheelSpeeds& w, double track, double* v, double* omega);

// Angle wrapped to (-pi, pi].
double WrapAngle(double a);

}  // namespace vmap
