#include "simulator/model/kinematics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace restock::simulator::model {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

SimTK::Transform pose_ground_link(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state,
                                  const Link& link) {
  return matter.getMobilizedBody(link.body).getBodyTransform(state) * link.pose_body_link;
}

namespace {

const SimTK::MobilizedBody& one_coordinate_mobod(const SimTK::SimbodyMatterSubsystem& matter, const Joint& joint) {
  if (joint.nq != 1 || joint.nu != 1)
    throw std::invalid_argument("joint '" + joint.name + "' has more than one coordinate");
  return matter.getMobilizedBody(joint.body);
}

// Rotation from `from` to `to` as an axis-angle vector in ground (angle in [0, pi]).
Vec3 rotation_error(const Rotation& rotation_ground_target, const Rotation& rotation_ground_current) {
  const SimTK::Vec4 angle_axis = (rotation_ground_target * ~rotation_ground_current).convertRotationToAngleAxis();
  return angle_axis[0] * Vec3(angle_axis[1], angle_axis[2], angle_axis[3]);
}

}  // namespace

double joint_q(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state, const Joint& joint) {
  return one_coordinate_mobod(matter, joint).getOneQ(state, SimTK::MobilizerQIndex(0));
}

void set_joint_q(const SimTK::SimbodyMatterSubsystem& matter, SimTK::State& state, const Joint& joint, double q) {
  one_coordinate_mobod(matter, joint).setOneQ(state, SimTK::MobilizerQIndex(0), q);
}

double joint_u(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state, const Joint& joint) {
  return one_coordinate_mobod(matter, joint).getOneU(state, SimTK::MobilizerUIndex(0));
}

IkResult solve_ik(const SimTK::SimbodyMatterSubsystem& matter, const SimTK::State& state, const RobotModel& model,
                  const Link& link, const std::vector<int>& joints, const SimTK::Transform& target_ground_link,
                  const IkOptions& options) {
  // Steps are limited so that a far target is approached along a path the linearisation follows.
  constexpr double kMaxStepPositionM = 0.15, kMaxStepRotationRad = 0.5;

  std::vector<const Joint*> moving;
  for (int index : joints) {
    if (index < 0 || index >= static_cast<int>(model.joints.size()))
      throw std::invalid_argument("solve_ik: joint index out of range");
    const Joint& joint = model.joints[static_cast<std::size_t>(index)];
    one_coordinate_mobod(matter, joint);  // throws for a multi-coordinate joint
    moving.push_back(&joint);
  }
  const int n = static_cast<int>(moving.size());
  const int rows = options.orientation ? 6 : 3;

  SimTK::State s = state;
  std::vector<SimTK::UIndex> columns;
  IkResult result;
  result.q.resize(moving.size());
  for (int j = 0; j < n; ++j) {
    const Joint& joint = *moving[static_cast<std::size_t>(j)];
    columns.push_back(matter.getMobilizedBody(joint.body).getFirstUIndex(s));
    double q = joint_q(matter, s, joint);
    if (joint.limited) q = std::clamp(q, joint.lower, joint.upper);
    result.q[static_cast<std::size_t>(j)] = q;
    set_joint_q(matter, s, joint, q);
  }

  SimTK::Matrix jacobian_frame;
  Eigen::MatrixXd jacobian(rows, n);
  Eigen::VectorXd error(rows);
  const Eigen::MatrixXd damping = options.damping * options.damping * Eigen::MatrixXd::Identity(rows, rows);
  const Vec3 station_body = link.pose_body_link.p();
  for (result.iterations = 0;; ++result.iterations) {
    matter.getSystem().realize(s, SimTK::Stage::Position);
    const Transform pose_ground = pose_ground_link(matter, s, link);
    Vec3 position_error = target_ground_link.p() - pose_ground.p();
    Vec3 orientation_error = options.orientation ? rotation_error(target_ground_link.R(), pose_ground.R()) : Vec3(0);
    result.position_error_m = position_error.norm();
    result.orientation_error_rad = orientation_error.norm();
    result.converged = result.position_error_m <= options.position_tolerance_m &&
                       (!options.orientation || result.orientation_error_rad <= options.orientation_tolerance_rad);
    if (result.converged || result.iterations >= options.max_iterations) break;

    if (result.position_error_m > kMaxStepPositionM) position_error *= kMaxStepPositionM / result.position_error_m;
    if (result.orientation_error_rad > kMaxStepRotationRad)
      orientation_error *= kMaxStepRotationRad / result.orientation_error_rad;

    // Rows 0-2 angular velocity, 3-5 linear velocity of the link's origin, both in ground.
    matter.calcFrameJacobian(s, link.body, station_body, jacobian_frame);
    const int first_linear = options.orientation ? 3 : 0;
    for (int j = 0; j < n; ++j) {
      const int column = columns[static_cast<std::size_t>(j)];
      for (int r = 0; r < 3; ++r) {
        if (options.orientation) jacobian(r, j) = jacobian_frame(r, column);
        jacobian(first_linear + r, j) = jacobian_frame(3 + r, column);
      }
    }
    for (int r = 0; r < 3; ++r) {
      if (options.orientation) error(r) = orientation_error[r];
      error(first_linear + r) = position_error[r];
    }
    // Damped least squares: dq = J^T (J J^T + lambda^2 I)^-1 e.
    const Eigen::VectorXd step = jacobian.transpose() * (jacobian * jacobian.transpose() + damping).ldlt().solve(error);
    for (int j = 0; j < n; ++j) {
      const Joint& joint = *moving[static_cast<std::size_t>(j)];
      double& q = result.q[static_cast<std::size_t>(j)];
      q += step(j);
      if (joint.limited) q = std::clamp(q, joint.lower, joint.upper);
      set_joint_q(matter, s, joint, q);
    }
  }
  return result;
}

SimTK::Transform top_down_pose(const SimTK::Vec3& position_ground_m, double yaw_rad) {
  // Columns are the TCP's axes in ground: x at the yaw, y = z cross x, z down (exactly orthonormal).
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const Rotation rotation_ground_tcp(SimTK::Mat33(c, s, 0,   //
                                                  s, -c, 0,  //
                                                  0, 0, -1),
                                     true);
  return Transform(rotation_ground_tcp, position_ground_m);
}

std::vector<std::string> arm_joint_names() {
  return {"arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5", "arm_joint_6"};
}

std::vector<double> arm_home_q() { return {0.0, -1.0, 2.3, 0.0, SimTK::Pi - 1.3, 0.0}; }

std::vector<double> arm_stow_q() { return {0.0, -2.0, 2.8, 0.0, SimTK::Pi - 1.3, 0.0}; }

std::vector<double> arm_carry_q() { return {0.0, -2.0, 2.8, 0.0, SimTK::Pi - 0.8, 0.0}; }

SimTK::Transform pose_base_tcp_home() {
  // The URDF's chain in the arm's plane (base x-z): shoulder at (0.15, 0.75), upper arm 0.55 at
  // q2 from vertical, forearm 0.55 at q2 + q3, then 0.24 from the wrist pitch to the TCP, down.
  const std::vector<double> q = arm_home_q();
  const double shoulder_x = 0.15, shoulder_z = 0.75, upper_arm = 0.55, forearm = 0.55, wrist_tcp = 0.24;
  const double x = shoulder_x + upper_arm * std::sin(q[1]) + forearm * std::sin(q[1] + q[2]);
  const double z = shoulder_z + upper_arm * std::cos(q[1]) + forearm * std::cos(q[1] + q[2]) - wrist_tcp;
  // Pointing down with arm_joint_4 = arm_joint_6 = 0: the wrist pitch sum is pi about base y.
  const Rotation rotation_base_tcp(SimTK::Mat33(-1, 0, 0,  //
                                                0, 1, 0,   //
                                                0, 0, -1),
                                   true);
  return Transform(rotation_base_tcp, Vec3(x, 0, z));
}

bool set_arm_home(const SimTK::SimbodyMatterSubsystem& matter, SimTK::State& state, const RobotModel& model) {
  const std::vector<std::string> names = arm_joint_names();
  const std::vector<double> q = arm_home_q();
  for (const std::string& name : names)
    if (!model.joint(name)) return false;
  for (std::size_t i = 0; i < names.size(); ++i) set_joint_q(matter, state, *model.joint(names[i]), q[i]);
  return true;
}

}  // namespace restock::simulator::model
