// Planar poses of the robot's base and how its odometry drifts.
//
// The base is planar (URDF `base_joint`: x, y, yaw of base_link in ground). A controller drives
// the base until its odometry says it has arrived; the odometry errs, so the base truly ends
// somewhere else. The drift model turns a commanded move (from the pose the robot believes it is
// at to the pose it is told to reach) into the true move: the distance scaled, the turn scaled,
// the heading drifting with every metre, and seeded random-walk noise; errors accumulate until
// the belief is corrected (by the localizer, localization.h).
#pragma once

#include <cstdint>
#include <random>

#include "simulator/control/trajectory.h"

namespace restock::simulator::perception {

using control::PlanarPose;

/// a then b: b given in a's frame.
PlanarPose compose(const PlanarPose& a, const PlanarPose& b);
PlanarPose inverse(const PlanarPose& a);
/// b in a's frame: inverse(a) then b.
PlanarPose between(const PlanarPose& a, const PlanarPose& b);
/// An angle in [-pi, pi).
double wrap_angle(double rad);

/// Odometry errors, per move the base is commanded to make. Every default is zero: no drift.
/// Meant to be set from a scenario file, one key per field.
struct OdometryDrift {
  double scale_error = 0;              // the base truly travels (1 + e) times the commanded distance
  double turn_scale_error = 0;         // and turns (1 + e) times the commanded turn
  double heading_drift_rad_per_m = 0;  // its heading turns this much more (left) per metre travelled
  double noise_m_per_sqrt_m = 0;       // random walk of its position, per axis: sigma after one metre
  double noise_rad_per_sqrt_m = 0;     // random walk of its heading: sigma after one metre
  double step_m = 0.05;                // errors are integrated in steps of this much travel
  std::uint64_t seed = 1;              // the noise's generator (one model, one sequence of moves: one result)
};

/// The pose a robot believes its base is at and the pose it is truly at.
class Odometry {
 public:
  explicit Odometry(const PlanarPose& start, const OdometryDrift& drift = {});

  /// A straight move (translation and rotation together, as control::BasePath does it) from the
  /// believed pose to `target_believed`: the belief becomes the target, the truth moves by the
  /// commanded motion with the model's errors. Returns the true pose reached.
  PlanarPose drive(const PlanarPose& target_believed);
  /// The belief is corrected (the localizer's estimate): the robot now believes it is at `pose`.
  void correct(const PlanarPose& pose) { believed_ = pose; }

  const PlanarPose& believed() const { return believed_; }
  const PlanarPose& truth() const { return truth_; }
  /// Commanded path length since the start (metres): what the localizer's odometry noise grows by.
  double travelled_m() const { return travelled_m_; }
  const OdometryDrift& drift() const { return drift_; }

 private:
  OdometryDrift drift_;
  PlanarPose believed_, truth_;
  double travelled_m_ = 0;
  std::mt19937_64 rng_;
};

}  // namespace restock::simulator::perception
