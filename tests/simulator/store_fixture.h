// A robot standing at a table of the shipped default store, its head camera ready to look: the
// scene the perception and localization tests and the localization benchmark render.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "reasoner/knowledge/store.h"
#include "simulator/model/kinematics.h"
#include "simulator/perception/camera.h"
#include "simulator/perception/odometry.h"
#include "simulator/world/scene.h"

namespace restock::simulator::fixture {

/// rules/default_store/world.yaml; throws with the diagnostics when it does not load.
inline knowledge::World default_world() {
  reasoner::Diagnostics diag;
  auto world = knowledge::load_world(std::string(RESTOCK_SOURCE_DIR) + "/rules/default_store/world.yaml", diag);
  if (!world) throw std::runtime_error(diag.format_all());
  return *world;
}

/// The shipped head camera's intrinsics; throws when they do not load.
inline perception::CameraInfo head_camera() {
  reasoner::Diagnostics diag;
  auto info = perception::load_camera_info(perception::default_camera_info_file(), diag);
  if (!info) throw std::runtime_error(diag.format_all());
  return *info;
}

/// A product cube's pose standing on a table top at (x, y) of the top's frame, turned by yaw.
inline SimTK::Transform on_table(const knowledge::World& world, const std::string& table, double x, double y,
                                 double yaw = 0) {
  return world::Scene::pose_ground_table_top(*world.table(table)) *
         SimTK::Transform(SimTK::Rotation(yaw, SimTK::ZAxis), SimTK::Vec3(x, y, world.geometry.product_size_m / 2));
}

/// The base's planar pose as a 3-D transform (base_link's origin is on the floor).
inline SimTK::Transform pose3(const perception::PlanarPose& p) {
  return SimTK::Transform(SimTK::Rotation(p.yaw_rad, SimTK::ZAxis), SimTK::Vec3(p.x_m, p.y_m, 0));
}

/// The world's robot standing at `table`'s waypoint among `products`, its arm stowed
/// (model::arm_stow_q: folded back and down, out of the head camera's view; the home pose's
/// forearm and gripper hide the right half of a table in front).
struct RobotAtTable {
  knowledge::World world;
  std::vector<world::ProductSpec> specs;
  std::unique_ptr<world::Scene> scene;
  SimTK::State state;
  const world::SceneRobot* robot = nullptr;

  RobotAtTable(knowledge::World w, std::vector<world::ProductSpec> products, const std::string& table)
      : world(std::move(w)), specs(std::move(products)) {
    for (auto& r : world.robots) r.start = world.table(table)->waypoint;
    reasoner::Diagnostics diag;
    scene = world::Scene::build(world, specs, diag);
    if (!scene) throw std::runtime_error(diag.format_all());
    state = scene->initial_state(specs);
    robot = &scene->robots()[0];
    const std::vector<double> stowed = model::arm_stow_q();
    for (std::size_t i = 0; i < stowed.size(); ++i)
      model::set_joint_q(scene->matter, state, robot->model.joints[robot->arm_joints[i]], stowed[i]);
    scene->system.realize(state, SimTK::Stage::Position);
  }

  /// Puts the base truly at `pose`.
  void place_base(const perception::PlanarPose& pose) {
    const SimTK::MobilizedBody& base = scene->matter.getMobilizedBody(robot->model.joints[robot->base_joint].body);
    base.setOneQ(state, 0, pose.yaw_rad);
    base.setOneQ(state, 1, pose.x_m);
    base.setOneQ(state, 2, pose.y_m);
    scene->system.realize(state, SimTK::Stage::Position);
  }

  /// Points the head at a ground point: the camera's pose then, and whether the head got there.
  std::pair<SimTK::Transform, bool> aim_at(const SimTK::Vec3& target) {
    const perception::HeadAim a = perception::aim_head(*scene, state, *robot, target);
    model::set_joint_q(scene->matter, state, robot->model.joints[robot->head_pan], a.pan);
    model::set_joint_q(scene->matter, state, robot->model.joints[robot->head_tilt], a.tilt);
    scene->system.realize(state, SimTK::Stage::Position);
    return {*perception::pose_ground_camera(*scene, state, *robot), a.reachable};
  }
};

}  // namespace restock::simulator::fixture
