#include "simulator/control/controllers.h"

#include <algorithm>
#include <cmath>

namespace restock::simulator::control {

using SimTK::MobilizedBody;
using SimTK::SpatialVec;
using SimTK::State;
using SimTK::Transform;
using SimTK::Vec3;

namespace {

/// The base's planar joint follows the robot's BasePath: q = (yaw, x, y).
class BaseMotion : public SimTK::Motion::Custom::Implementation {
 public:
  BaseMotion(const Controllers& owner, std::size_t robot) : owner_(owner), robot_(robot) {}
  SimTK::Motion::Level getLevel(const State&) const override { return SimTK::Motion::Position; }
  void calcPrescribedPosition(const State& s, int nq, SimTK::Real* q) const override {
    Vec3 pose, v, a;
    path().evaluate(s.getTime(), pose, v, a);
    if (nq == 3) q[0] = pose[2], q[1] = pose[0], q[2] = pose[1];
  }
  void calcPrescribedPositionDot(const State& s, int nq, SimTK::Real* qdot) const override {
    Vec3 pose, v, a;
    path().evaluate(s.getTime(), pose, v, a);
    if (nq == 3) qdot[0] = v[2], qdot[1] = v[0], qdot[2] = v[1];
  }
  void calcPrescribedPositionDotDot(const State& s, int nq, SimTK::Real* qdotdot) const override {
    Vec3 pose, v, a;
    path().evaluate(s.getTime(), pose, v, a);
    if (nq == 3) qdotdot[0] = a[2], qdotdot[1] = a[0], qdotdot[2] = a[1];
  }

 private:
  const BasePath& path() const { return owner_.targets(robot_).base; }
  const Controllers& owner_;
  std::size_t robot_;
};

class JointForces : public SimTK::Force::Custom::Implementation {
 public:
  explicit JointForces(const Controllers& owner) : owner_(owner) {}
  void calcForce(const State& state, SimTK::Vector_<SpatialVec>& body_forces, SimTK::Vector_<Vec3>&,
                 SimTK::Vector& mobility_forces) const override {
    owner_.apply_joint_forces(state, mobility_forces);
    owner_.apply_grasp_forces(state, body_forces);
  }
  SimTK::Real calcPotentialEnergy(const State&) const override { return 0; }

 private:
  const Controllers& owner_;
};

bool driven(const model::Joint& j) {
  return j.type == model::Joint::Type::Revolute || j.type == model::Joint::Type::Continuous ||
         j.type == model::Joint::Type::Prismatic;
}

/// The rotation vector (axis times angle) that turns `from` into `to`.
Vec3 rotation_error(const SimTK::Rotation& to, const SimTK::Rotation& from) {
  SimTK::Vec4 aa = (to * ~from).convertRotationToAngleAxis();
  return aa[0] * Vec3(aa[1], aa[2], aa[3]);
}

}  // namespace

Controllers::Controllers(world::Scene& scene, const ControlGains& gains) : scene_(scene), gains_(gains) {
  auto& robots = scene.robots();
  targets_.resize(robots.size());
  kp_.resize(robots.size());
  kd_.resize(robots.size());
  for (std::size_t r = 0; r < robots.size(); ++r) {
    const auto& robot = robots[r];
    Vec3 start = robot.pose_start;
    targets_[r].base = BasePath(PlanarPose{start[0], start[1], start[2]});
    targets_[r].joints.resize(robot.model.joints.size());
    kp_[r].assign(robot.model.joints.size(), 0);
    kd_[r].assign(robot.model.joints.size(), 0);
    MobilizedBody& base = scene.matter.updMobilizedBody(robot.model.joints[robot.base_joint].body);
    SimTK::Motion::Custom(base, new BaseMotion(*this, r));
  }
  SimTK::Force::Custom(scene.forces, new JointForces(*this));
  scene.system.realizeTopology();
}

void Controllers::tune(const State& state) {
  SimTK::Matrix mass;
  scene_.matter.calcM(state, mass);
  const double w = gains_.natural_frequency_radps, z = gains_.damping_ratio;
  for (std::size_t r = 0; r < targets_.size(); ++r) {
    const auto& model = scene_.robots()[r].model;
    for (std::size_t j = 0; j < model.joints.size(); ++j) {
      if (!driven(model.joints[j])) continue;
      const MobilizedBody& mobod = scene_.matter.getMobilizedBody(model.joints[j].body);
      int u = mobod.getFirstUIndex(state);
      // Gains in proportion to the inertia the joint moves: every joint gets the same natural
      // frequency, so no light distal joint (a finger, the last wrist joint) is stiffer than the rest.
      double m = std::max(mass(u, u), 1e-4);
      kp_[r][j] = m * w * w;
      kd_[r][j] = 2 * z * w * m;
    }
  }
}

void Controllers::apply_joint_forces(const State& state, SimTK::Vector& mobility_forces) const {
  const auto& matter = scene_.matter;
  // Gravity compensation: the generalized forces gravity puts on the robots' joints (and the
  // believed weight of a held product at the tool), cancelled.
  SimTK::Vector_<SpatialVec> gravity(matter.getNumBodies(), SpatialVec(Vec3(0), Vec3(0)));
  const Vec3 g(0, 0, -9.81);
  for (std::size_t r = 0; r < targets_.size(); ++r) {
    const auto& robot = scene_.robots()[r];
    for (const auto& joint : robot.model.joints) {
      const MobilizedBody& b = matter.getMobilizedBody(joint.body);
      double m = b.getBodyMass(state);
      Vec3 com_G = b.getBodyTransform(state).R() * b.getBodyMassCenterStation(state);
      gravity[joint.body] += SpatialVec(com_G % (m * g), m * g);
    }
    const RobotTargets& t = targets_[r];
    if (t.holding && robot.tcp) {
      const MobilizedBody& tcp_body = matter.getMobilizedBody(robot.tcp->body);
      Vec3 p_G = matter.getMobilizedBody(t.held_body).getBodyOriginLocation(state);
      Vec3 r_G = p_G - tcp_body.getBodyOriginLocation(state);
      Vec3 weight = t.believed_mass_kg * g;
      gravity[robot.tcp->body] += SpatialVec(r_G % weight, weight);
    }
  }
  SimTK::Vector gravity_u;
  matter.multiplyBySystemJacobianTranspose(state, gravity, gravity_u);
  const double t_now = state.getTime();
  for (std::size_t r = 0; r < targets_.size(); ++r) {
    const auto& model = scene_.robots()[r].model;
    for (std::size_t j = 0; j < model.joints.size(); ++j) {
      const model::Joint& joint = model.joints[j];
      if (!driven(joint) || kp_[r][j] == 0) continue;
      const MobilizedBody& mobod = matter.getMobilizedBody(joint.body);
      double q_d, qdot_d;
      targets_[r].joints[j].evaluate(t_now, q_d, qdot_d);
      double q = mobod.getOneQ(state, 0), u = mobod.getOneU(state, 0);
      int ui = mobod.getFirstUIndex(state);
      double tau = kp_[r][j] * (q_d - q) + kd_[r][j] * (qdot_d - u) - gravity_u[ui];
      if (joint.effort_limit > 0) tau = std::clamp(tau, -joint.effort_limit, joint.effort_limit);
      mobility_forces[ui] += tau;
    }
  }
}

SpatialVec Controllers::grasp_wrench(const State& state, const RobotTargets& t, std::size_t robot) const {
  const auto& matter = scene_.matter;
  const auto& tcp_link = *scene_.robots()[robot].tcp;
  const MobilizedBody& tcp_body = matter.getMobilizedBody(tcp_link.body);
  const MobilizedBody& product = matter.getMobilizedBody(t.held_body);
  Transform X_G_tcp = tcp_body.getBodyTransform(state) * tcp_link.pose_body_link;
  Transform X_G_want = X_G_tcp * t.pose_tcp_product;
  Transform X_G_p = product.getBodyTransform(state);
  // Velocity of the wanted pose: the tool body's velocity at the product's wanted origin.
  Vec3 station_B = ~tcp_body.getBodyTransform(state) * X_G_want.p();
  Vec3 v_want = tcp_body.findStationVelocityInGround(state, station_B);
  Vec3 w_want = tcp_body.getBodyAngularVelocity(state);
  Vec3 v = product.getBodyOriginVelocity(state), w = product.getBodyAngularVelocity(state);
  // The fingers' grip is physics, not control: a spring-damper with one natural frequency for
  // every product (its true mass and inertia), critically damped.
  double m = 1.0, inertia = 1e-3;
  for (const auto& p : scene_.products())
    if (p.body == t.held_body) m = p.mass_kg, inertia = p.mass_kg * p.size_m * p.size_m / 6;
  const double omega = gains_.grasp_frequency_radps;
  const double k = m * omega * omega, c = 2 * m * omega;
  const double kr = inertia * omega * omega, cr = 2 * inertia * omega;
  Vec3 force = k * (X_G_want.p() - X_G_p.p()) + c * (v_want - v);
  Vec3 torque = kr * rotation_error(X_G_want.R(), X_G_p.R()) + cr * (w_want - w);
  return SpatialVec(torque, force);
}

void Controllers::apply_grasp_forces(const State& state, SimTK::Vector_<SpatialVec>& body_forces) const {
  const auto& matter = scene_.matter;
  for (std::size_t r = 0; r < targets_.size(); ++r) {
    const RobotTargets& t = targets_[r];
    if (!t.holding) continue;
    SpatialVec wrench = grasp_wrench(state, t, r);
    const MobilizedBody& product = matter.getMobilizedBody(t.held_body);
    const MobilizedBody& tcp_body = matter.getMobilizedBody(scene_.robots()[r].tcp->body);
    product.applyBodyTorque(state, wrench[0], body_forces);
    product.applyForceToBodyPoint(state, Vec3(0), wrench[1], body_forces);
    // The reaction on the gripper, at the product's origin.
    Vec3 station_B = ~tcp_body.getBodyTransform(state) * product.getBodyOriginLocation(state);
    tcp_body.applyBodyTorque(state, -wrench[0], body_forces);
    tcp_body.applyForceToBodyPoint(state, station_B, -wrench[1], body_forces);
  }
}

Vec3 Controllers::grasp_force(const State& state, std::size_t robot) const {
  const RobotTargets& t = targets_[robot];
  if (!t.holding) return Vec3(0);
  return grasp_wrench(state, t, robot)[1];
}

}  // namespace restock::simulator::control
