// The simulated world: products rest on table tops by contact and fall beyond their edges; the
// base reaches its waypoint; the arm's controller brings the gripper to its IK target.
#include <gtest/gtest.h>

#include <cmath>

#include "reasoner/knowledge/store.h"
#include "simulator/control/controllers.h"
#include "simulator/model/kinematics.h"
#include "simulator/world/scene.h"

namespace restock::simulator {
namespace {

using SimTK::Transform;
using SimTK::Vec3;

knowledge::World default_world() {
  reasoner::Diagnostics diag;
  auto world = knowledge::load_world(std::string(RESTOCK_SOURCE_DIR) + "/rules/default_store/world.yaml", diag);
  EXPECT_TRUE(world) << diag.format_all();
  return *world;
}

struct Sim {
  std::unique_ptr<world::Scene> scene;
  std::unique_ptr<control::Controllers> controllers;
  std::unique_ptr<SimTK::RungeKuttaMersonIntegrator> integrator;

  Sim(const knowledge::World& world, const std::vector<world::ProductSpec>& products) {
    reasoner::Diagnostics diag;
    scene = world::Scene::build(world, products, diag);
    EXPECT_TRUE(scene) << diag.format_all();
    controllers = std::make_unique<control::Controllers>(*scene);
    SimTK::State state = scene->initial_state(products);
    for (auto& r : scene->robots()) model::set_arm_home(scene->matter, state, r.model);
    scene->system.realize(state, SimTK::Stage::Position);
    controllers->tune(state);
    for (std::size_t r = 0; r < scene->robots().size(); ++r) {
      const auto& robot = scene->robots()[r];
      for (std::size_t j = 0; j < robot.model.joints.size(); ++j) {
        if (robot.model.joints[j].nq != 1) continue;
        double q = model::joint_q(scene->matter, state, robot.model.joints[j]);
        controllers->targets(r).joints[j] = control::JointMove{q, q, 0, 0};
      }
    }
    integrator = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(scene->system);
    integrator->setAccuracy(1e-3);
    integrator->setMaximumStepSize(0.02);
    integrator->initialize(state);
  }
  void run_to(double t) {
    while (integrator->getTime() < t - 1e-12) integrator->stepTo(t);
  }
  const SimTK::State& state() const { return integrator->getState(); }
};

TEST(Scene, ProductRestsOnTheTableTopAndFallsBeyondItsEdge) {
  knowledge::World world = default_world();
  const auto& table = world.tables[0];
  Transform top = world::Scene::pose_ground_table_top(table);
  double half = world.geometry.product_size_m / 2;
  std::vector<world::ProductSpec> products = {
      {"on_top", 1.0, top * Transform(Vec3(0, 0, half + 0.001))},
      // Its centre 2 cm beyond the table's edge: more than half of it overhangs.
      {"over_edge", 0.5, top * Transform(Vec3(0, table.width_m / 2 + 0.02, half + 0.001))}};
  Sim sim(world, products);
  sim.run_to(1.5);
  const auto& on_top = *sim.scene->product("on_top");
  const auto& over_edge = *sim.scene->product("over_edge");
  EXPECT_EQ(sim.scene->resting_place(sim.state(), on_top), table.name);
  EXPECT_NEAR(sim.scene->pose_ground_product(sim.state(), on_top).p()[2], table.height_m + half, 0.001);
  EXPECT_LT(sim.scene->product_speed(sim.state(), on_top).first, 1e-3);
  EXPECT_EQ(sim.scene->resting_place(sim.state(), over_edge), "floor");
  EXPECT_LT(sim.scene->pose_ground_product(sim.state(), over_edge).p()[2], half + 0.005);
}

TEST(Scene, BaseEndsWithinACentimetreAndADegreeOfItsWaypoint) {
  knowledge::World world = default_world();
  Sim sim(world, {});
  const auto* to = world.waypoint("wp_table_3");
  const auto& g = world.geometry;
  double duration = sim.controllers->targets(0).base.move(
      0, control::PlanarPose{0, 0, 0}, control::PlanarPose{to->x_m, to->y_m, to->yaw_rad}, g.base_speed_mps,
      g.base_acceleration_mps2, g.base_turn_rate_radps);
  // The rules' travel time for the same move (rules/motion.dl): 1.80 m at 0.5 m/s, 0.5 m/s^2.
  EXPECT_NEAR(duration, std::hypot(to->x_m, to->y_m) / 0.5 + 1.0, 1e-9);
  sim.run_to(duration + 0.1);
  const auto& robot = sim.scene->robots()[0];
  const auto& base = sim.scene->matter.getMobilizedBody(robot.model.joints[robot.base_joint].body);
  EXPECT_NEAR(base.getOneQ(sim.state(), 1), to->x_m, 0.01);
  EXPECT_NEAR(base.getOneQ(sim.state(), 2), to->y_m, 0.01);
  EXPECT_NEAR(std::remainder(base.getOneQ(sim.state(), 0) - to->yaw_rad, 2 * SimTK::Pi), 0, SimTK::Pi / 180);
}

TEST(Scene, ArmBringsTheGripperWithinTwoMillimetresOfItsTarget) {
  knowledge::World world = default_world();
  Sim sim(world, {});
  const auto& robot = sim.scene->robots()[0];
  // A point over a table top in front of the robot (at wp0, facing +x), pointing down.
  Transform target = model::top_down_pose(Vec3(0.7, 0.2, 0.85), 0.3);
  model::IkResult ik =
      model::solve_ik(sim.scene->matter, sim.state(), robot.model, *robot.tcp, robot.arm_joints, target);
  ASSERT_TRUE(ik.converged);
  auto& targets = sim.controllers->targets(0);
  for (std::size_t i = 0; i < robot.arm_joints.size(); ++i) {
    int j = robot.arm_joints[i];
    targets.joints[j] =
        control::JointMove{model::joint_q(sim.scene->matter, sim.state(), robot.model.joints[j]), ik.q[i], 0, 1.5};
  }
  sim.integrator->reinitialize(SimTK::Stage::Instance, false);
  sim.run_to(2.0);
  SimTK::State state = sim.state();
  sim.scene->system.realize(state, SimTK::Stage::Position);
  Vec3 tcp = model::pose_ground_link(sim.scene->matter, state, *robot.tcp).p();
  EXPECT_LT((tcp - target.p()).norm(), 0.002) << tcp;
}

// A product gripped by the grasp spring rises with the arm, and the wrist's force weighs it;
// released over the table top, it comes to rest there.
TEST(Scene, GraspLiftWeighAndRelease) {
  knowledge::World world = default_world();
  // The robot at the stock table's waypoint, a 0.6 kg cube in front of it on the table top.
  const auto* wp = world.waypoint(world.tables[0].waypoint);
  world.robots[0].start = wp->name;
  Transform top = world::Scene::pose_ground_table_top(world.tables[0]);
  double half = world.geometry.product_size_m / 2;
  std::vector<world::ProductSpec> products = {{"cube", 0.6, top * Transform(Vec3(-0.1, 0.0, half))}};
  Sim sim(world, products);
  sim.run_to(0.5);
  const auto& robot = sim.scene->robots()[0];
  auto& targets = sim.controllers->targets(0);
  const world::SceneProduct& cube = *sim.scene->product("cube");
  Vec3 p_cube = sim.scene->pose_ground_product(sim.state(), cube).p();
  auto move_arm_to = [&](const Vec3& p, double start, double duration) {
    Transform target = model::top_down_pose(p, wp->yaw_rad);
    model::IkResult ik =
        model::solve_ik(sim.scene->matter, sim.state(), robot.model, *robot.tcp, robot.arm_joints, target);
    ASSERT_TRUE(ik.converged) << p;
    for (std::size_t i = 0; i < robot.arm_joints.size(); ++i) {
      int j = robot.arm_joints[i];
      double q, v;
      targets.joints[j].evaluate(start, q, v);
      targets.joints[j] = control::JointMove{q, ik.q[i], start, duration};
    }
    sim.integrator->reinitialize(SimTK::Stage::Instance, false);
    sim.run_to(start + duration + 0.5);
  };
  move_arm_to(p_cube + Vec3(0, 0, 0.15), 0.5, 1.5);
  move_arm_to(p_cube, 2.5, 1.0);
  // Gripped: the spring holds the product where it is in the tool's frame.
  SimTK::State state = sim.state();
  sim.scene->system.realize(state, SimTK::Stage::Position);
  Transform tcp = model::pose_ground_link(sim.scene->matter, state, *robot.tcp);
  Transform rel = ~tcp * sim.scene->pose_ground_product(state, cube);
  ASSERT_LT(rel.p().norm(), 0.005) << rel.p();
  targets.holding = true;
  targets.held_body = cube.body;
  targets.pose_tcp_product = rel;
  targets.believed_mass_kg = 0.6;
  move_arm_to(p_cube + Vec3(0, 0, 0.2), 4.0, 1.0);
  Vec3 lifted = sim.scene->pose_ground_product(sim.state(), cube).p();
  EXPECT_NEAR(lifted[2], p_cube[2] + 0.2, 0.005);
  EXPECT_EQ(sim.scene->resting_place(sim.state(), cube), "");
  state = sim.state();
  sim.scene->system.realize(state, SimTK::Stage::Velocity);
  EXPECT_NEAR(sim.controllers->grasp_force(state, 0)[2] / 9.81, 0.6, 0.01);
  // Down again to just above the top, released: it rests on the table.
  move_arm_to(p_cube + Vec3(0, 0, 0.003), 5.5, 1.0);
  targets.holding = false;
  sim.integrator->reinitialize(SimTK::Stage::Instance, false);
  sim.run_to(8.0);
  EXPECT_EQ(sim.scene->resting_place(sim.state(), cube), world.tables[0].name);
  EXPECT_LT(sim.scene->product_speed(sim.state(), cube).first, 1e-3);
}

}  // namespace
}  // namespace restock::simulator
