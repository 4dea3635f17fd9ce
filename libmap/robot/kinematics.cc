#include "libmap/robot/kinematics.h"

#include <cmath>
#include <numbers>

namespace vmap {

double WrapAngle(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a <= 0.0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

Pose2 IntegrateUnicycle(const Pose2& s, double v, double omega, double dt) {
  Pose2 p;
  const double dtheta = omega * dt;
  if (std::abs(dtheta) < 1e-9) {
    // Straight line (second-order term keeps it smooth as omega -> 0).
    p.x = s.x + v * dt * std::cos(s.theta + 0.5 * dtheta);
    p.y = s.y + v * dt * std::sin(s.theta + 0.5 * dtheta);
  } else {
    const double r = v / omega;
    p.x = s.x + r * (std::sin(s.theta + dtheta) - std::sin(s.theta));
    p.y = s.y - r * (std::cos(s.theta + dtheta) - std::cos(s.theta));
  }
  p.theta = WrapAngle(s.theta + dtheta);
  return p;
}

WheelSpeeds WheelsFromUnicycle(double v, double omega, double track) {
  return {v - 0.5 * omega * track, v + 0.5 * omega * track};
}

void UnicycleFromWheels(const WheelSpeeds& w, double track, double* v, double* omega) {
  *v = 0.5 * (w.left + w.right);
  *omega = (w.right - w.left) / track;
}

}  // namespace vmap
