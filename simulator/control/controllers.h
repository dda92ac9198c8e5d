// The controllers of a scene's robots, as Simbody force elements and motions:
// - the base follows its BasePath by prescribed motion of the planar joint (no wheels);
// - every other driven joint tracks its JointMove with PD plus gravity compensation, within
//   the joint's effort limit, gains scaled to the mass matrix's diagonal;
// - a grasp holds a product to the gripper by a 6-DOF spring-damper between the tool centre
//   point and the product, with the offset it had when the fingers closed; its force is what
//   the wrist sensor measures.
// Targets change only between integration intervals; whoever changes them reinitialises the
// integrator.
#pragma once

#include <vector>

#include <Simbody.h>

#include "simulator/control/trajectory.h"
#include "simulator/world/scene.h"

namespace restock::simulator::control {

/// What one robot's controllers follow.
struct RobotTargets {
  BasePath base;
  std::vector<JointMove> joints;  // one per model joint; used for arm, fingers and head
  // A held product: its body, the pose it had in the tool frame when gripped, and the mass the
  // robot believes it has (the listed one until weighed), for gravity compensation.
  bool holding = false;
  SimTK::MobilizedBodyIndex held_body;
  SimTK::Transform pose_tcp_product;
  double believed_mass_kg = 0;
};

struct ControlGains {
  double natural_frequency_radps = 30, damping_ratio = 1.0;
  // The grip's natural frequency: a held product sags g / w^2 (2.7 mm at 60 rad/s).
  double grasp_frequency_radps = 60;
};

/// Owns the targets and installs the force elements and base motions in the scene.
/// Must be created before the scene's system is realized for the first time after it; the
/// constructor re-realizes the topology.
class Controllers {
 public:
  Controllers(world::Scene& scene, const ControlGains& gains = {});

  RobotTargets& targets(std::size_t robot) { return targets_[robot]; }
  const RobotTargets& targets(std::size_t robot) const { return targets_[robot]; }

  /// Computes the joint gains from the mass matrix in `state` (home configuration).
  void tune(const SimTK::State& state);

  /// The force the grasp spring exerts on the held product (ground frame, N), or zero; the
  /// state must be realized to Velocity.
  SimTK::Vec3 grasp_force(const SimTK::State& state, std::size_t robot) const;

  // Used by the force elements.
  void apply_joint_forces(const SimTK::State& state, SimTK::Vector& mobility_forces) const;
  void apply_grasp_forces(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& body_forces) const;
  const world::Scene& scene() const { return scene_; }

 private:
  SimTK::SpatialVec grasp_wrench(const SimTK::State& state, const RobotTargets& t, std::size_t robot) const;
  world::Scene& scene_;
  ControlGains gains_;
  std::vector<RobotTargets> targets_;
  std::vector<std::vector<double>> kp_, kd_;  // per robot, per model joint
};

}  // namespace restock::simulator::control
