// Kinematics of a loaded robot: forward kinematics of a link frame and inverse kinematics by
// damped least squares on Simbody's frame Jacobian.
#pragma once

#include <string>
#include <vector>

#include <Simbody.h>

#include "simulator/model/urdf.h"

namespace restock::simulator::model {

/// The pose of a link's frame in the ground frame for the state's positions
/// (the state must be realized to Position).
SimTK::Transform pose_ground_link(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state,
                                  const Link& link);

struct IkOptions {
  double damping = 0.05;  // lambda of damped least squares
  double position_tolerance_m = 1e-4;
  double orientation_tolerance_rad = 1e-3;
  int max_iterations = 200;
  bool orientation = true;  // also match the target's orientation
};

struct IkResult {
  bool converged = false;
  std::vector<double> q;  // one value per joint of `joints`, within their limits
  double position_error_m = 0, orientation_error_rad = 0;
  int iterations = 0;
};

/// Joint positions that put `link`'s frame at `target_ground_link`, moving only `joints` (all
/// one-coordinate joints: revolute, continuous, prismatic), starting from their values in `state`
/// and respecting their limits. `state` is not changed (a copy is used).
IkResult solve_ik(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state, const RobotModel& model,
                  const Link& link, const std::vector<int>& joints, const SimTK::Transform& target_ground_link,
                  const IkOptions& options = {});

/// Reads and writes one-coordinate joint values in a state.
double joint_q(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state, const Joint& joint);
void set_joint_q(const SimTK::SimbodyMatterSubsystem& matter, SimTK::State& state, const Joint& joint, double q);
double joint_u(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state, const Joint& joint);

/// A gripper TCP pose for a grasp from above: the TCP at `position_ground_m`, its z straight down
/// (ground -z) and its x at `yaw_rad` about the vertical from ground x (its y, the fingers' closing
/// direction, then points at yaw - 90 degrees).
SimTK::Transform top_down_pose(const SimTK::Vec3& position_ground_m, double yaw_rad);

/// The shipped robot's arm joints, shoulder first: arm_joint_1 .. arm_joint_6.
std::vector<std::string> arm_joint_names();

/// Home configuration of the shipped robot's arm (rad, arm_joint_1 .. arm_joint_6):
/// (0, -1.0, 2.3, 0, pi - 1.3, 0). The upper arm leans back, the forearm comes forward over the
/// base and the wrist pitch points the gripper straight down: the TCP is at pose_base_tcp_home()
/// in base_link, x 0.217 m (inside the 0.5 m footprint, ahead of the arm's mount at 0.15), y 0,
/// z 0.954 m (fingertips 0.934 m, clear of a 0.72 m table with a 6 cm product held), its z down, its
/// x towards the base's rear (yaw pi), the fingers closing along base y. The elbow is at x -0.313,
/// z 1.047, 6 cm behind the base's rear edge, in the arm's plane y = 0, clear of the mast at y 0.18.
/// From here damped least squares stays on the elbow-up branch over a table in front.
std::vector<double> arm_home_q();

/// Stowed: upper arm back and down, forearm up, gripper low over the base's front (the TCP about
/// x 0.16 m, z 0.69 m in base_link), everything below the head camera's view of a table in front.
/// The arm waits here empty-handed, so the camera sees the table it stands at.
std::vector<double> arm_stow_q();

/// Carrying: stowed, the wrist turned so that the gripper points straight down (the TCP about
/// x 0.05 m, z 0.66 m in base_link, over the base, below the head camera's view): the arm
/// carries a product here, leaving the camera the table it comes to.
std::vector<double> arm_carry_q();

/// The TCP's pose in base_link at arm_home_q() (computed from the URDF's chain).
SimTK::Transform pose_base_tcp_home();

/// Puts the arm joints of `model` at arm_home_q(); false when the model lacks one of them.
bool set_arm_home(const SimTK::SimbodyMatterSubsystem& matter, SimTK::State& state, const RobotModel& model);

}  // namespace restock::simulator::model
