#include "simulator/control/trajectory.h"

#include <algorithm>
#include <cmath>

namespace restock::simulator::control {

TrapezoidTiming trapezoid_timing(double distance, double speed, double acceleration) {
  distance = std::abs(distance);
  if (distance <= 0) return {0, 0};
  if (distance >= speed * speed / acceleration) return {distance / speed + speed / acceleration, speed / acceleration};
  double half = std::sqrt(distance / acceleration);
  return {2 * half, half};
}

double BasePath::move(double start_s, PlanarPose from, PlanarPose to, double speed_mps, double acceleration_mps2,
                      double turn_rate_radps) {
  from_ = from;
  to_ = to;
  dyaw_ = std::remainder(to.yaw_rad - from.yaw_rad, 2 * SimTK::Pi);
  double distance = std::hypot(to.x_m - from.x_m, to.y_m - from.y_m);
  // Turning accelerates at one turn rate per second squared (rules/motion.dl says the same).
  TrapezoidTiming translation = trapezoid_timing(distance, speed_mps, acceleration_mps2);
  TrapezoidTiming rotation = trapezoid_timing(dyaw_, turn_rate_radps, turn_rate_radps);
  const TrapezoidTiming& slower = translation.total_s >= rotation.total_s ? translation : rotation;
  start_s_ = start_s;
  total_s_ = std::max(slower.total_s, 0.1);
  accelerate_s_ = std::min(slower.accelerate_s > 0 ? slower.accelerate_s : total_s_ / 2, total_s_ / 2);
  return total_s_;
}

double BasePath::profile(double t, double& rate, double& rate2) const {
  rate = rate2 = 0;
  if (total_s_ <= 0 || t <= start_s_) return 0;
  double tau = t - start_s_;
  if (tau >= total_s_) return 1;
  const double ta = accelerate_s_, T = total_s_;
  const double a = 1.0 / (ta * (T - ta));  // s(T) = 1
  if (tau < ta) {
    rate2 = a;
    rate = a * tau;
    return 0.5 * a * tau * tau;
  }
  if (tau <= T - ta) {
    rate = a * ta;
    return 0.5 * a * ta * ta + a * ta * (tau - ta);
  }
  double left = T - tau;
  rate2 = -a;
  rate = a * left;
  return 1 - 0.5 * a * left * left;
}

void BasePath::evaluate(double t, SimTK::Vec3& pose, SimTK::Vec3& velocity, SimTK::Vec3& acceleration) const {
  double rate, rate2;
  double s = profile(t, rate, rate2);
  SimTK::Vec3 delta(to_.x_m - from_.x_m, to_.y_m - from_.y_m, dyaw_);
  pose = SimTK::Vec3(from_.x_m, from_.y_m, from_.yaw_rad) + s * delta;
  velocity = rate * delta;
  acceleration = rate2 * delta;
}

void JointMove::evaluate(double t, double& q, double& qdot) const {
  if (duration_s <= 0 || t >= start_s + duration_s) {
    q = q1;
    qdot = 0;
    return;
  }
  if (t <= start_s) {
    q = q0;
    qdot = 0;
    return;
  }
  double tau = (t - start_s) / duration_s;
  double s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
  double ds = 30 * tau * tau * (1 - 2 * tau + tau * tau) / duration_s;
  q = q0 + (q1 - q0) * s;
  qdot = (q1 - q0) * ds;
}

}  // namespace restock::simulator::control
