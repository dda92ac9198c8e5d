#include "simulator/perception/odometry.h"

#include <algorithm>
#include <cmath>

namespace restock::simulator::perception {

PlanarPose compose(const PlanarPose& a, const PlanarPose& b) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m, wrap_angle(a.yaw_rad + b.yaw_rad)};
}

PlanarPose inverse(const PlanarPose& a) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {-c * a.x_m - s * a.y_m, s * a.x_m - c * a.y_m, wrap_angle(-a.yaw_rad)};
}

PlanarPose between(const PlanarPose& a, const PlanarPose& b) { return compose(inverse(a), b); }

double wrap_angle(double rad) {
  double r = std::fmod(rad + M_PI, 2 * M_PI);
  if (r < 0) r += 2 * M_PI;
  return r - M_PI;
}

Odometry::Odometry(const PlanarPose& start, const OdometryDrift& drift)
    : drift_(drift), believed_(start), truth_(start), rng_(drift.seed) {}

PlanarPose Odometry::drive(const PlanarPose& target) {
  const PlanarPose from = believed_;
  const double dx = target.x_m - from.x_m, dy = target.y_m - from.y_m;
  const double dyaw = wrap_angle(target.yaw_rad - from.yaw_rad), distance = std::hypot(dx, dy);
  // Steps short in travel and in turn, so that a turn on the way bends the path as it should.
  const double step = drift_.step_m > 0 ? drift_.step_m : 0.05;
  const int steps = std::max(1, static_cast<int>(std::ceil(std::max(distance / step, std::abs(dyaw) / 0.05))));
  std::normal_distribution<double> normal(0, 1);
  PlanarPose commanded = from;
  for (int k = 1; k <= steps; ++k) {
    const double f = static_cast<double>(k) / steps;
    const PlanarPose next{from.x_m + f * dx, from.y_m + f * dy, wrap_angle(from.yaw_rad + f * dyaw)};
    // The step in the base's own frame, as its odometry measures it, made with the model's errors.
    PlanarPose d = between(commanded, next);
    const double length = std::hypot(d.x_m, d.y_m);
    const double sigma_m = drift_.noise_m_per_sqrt_m * std::sqrt(length);
    const double sigma_rad = drift_.noise_rad_per_sqrt_m * std::sqrt(length);
    d.x_m = (1 + drift_.scale_error) * d.x_m + sigma_m * normal(rng_);
    d.y_m = (1 + drift_.scale_error) * d.y_m + sigma_m * normal(rng_);
    d.yaw_rad =
        (1 + drift_.turn_scale_error) * d.yaw_rad + drift_.heading_drift_rad_per_m * length + sigma_rad * normal(rng_);
    truth_ = compose(truth_, d);
    commanded = next;
  }
  travelled_m_ += distance;
  believed_ = target;
  return truth_;
}

}  // namespace restock::simulator::perception
