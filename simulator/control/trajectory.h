// Time-parameterised motions the controllers follow: a holonomic base path with speed and
// acceleration limits, and minimum-jerk joint moves.
#pragma once

#include <vector>

#include <Simbody.h>

namespace restock::simulator::control {

/// A planar pose: x, y in metres, yaw in radians.
struct PlanarPose {
  double x_m = 0, y_m = 0, yaw_rad = 0;
};

/// The time a trapezoidal profile needs for `distance` with top speed `speed` and acceleration
/// `acceleration`, and the time it spends accelerating. The knowledge base's rules derive move
/// durations with the same formula (rules/motion.dl).
struct TrapezoidTiming {
  double total_s = 0, accelerate_s = 0;
};
TrapezoidTiming trapezoid_timing(double distance, double speed, double acceleration);

/// A straight move of the base from one pose to another, translation and rotation on one
/// trapezoidal profile, timed by the slower of the two.
class BasePath {
 public:
  BasePath() = default;
  explicit BasePath(PlanarPose at) : from_(at), to_(at) {}
  /// Starts a move at `start_s`; returns its duration.
  double move(double start_s, PlanarPose from, PlanarPose to, double speed_mps, double acceleration_mps2,
              double turn_rate_radps);
  /// Pose, velocity and acceleration (each as x, y, yaw) at time t.
  void evaluate(double t, SimTK::Vec3& pose, SimTK::Vec3& velocity, SimTK::Vec3& acceleration) const;
  double end_s() const { return start_s_ + total_s_; }
  PlanarPose target() const { return to_; }

 private:
  double profile(double t, double& rate, double& rate2) const;  // s(t) in [0, 1]
  PlanarPose from_, to_;
  double dyaw_ = 0;
  double start_s_ = 0, total_s_ = 0, accelerate_s_ = 0;
};

/// One joint's minimum-jerk move from q0 to q1 over [start, start + duration], held before and after.
struct JointMove {
  double q0 = 0, q1 = 0, start_s = 0, duration_s = 0;
  void evaluate(double t, double& q, double& qdot) const;
  double end_s() const { return start_s + duration_s; }
};

}  // namespace restock::simulator::control
