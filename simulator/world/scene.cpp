#include "simulator/world/scene.h"

#include <cmath>

#include <fmt/format.h>

#include "simulator/model/kinematics.h"

namespace restock::simulator::world {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

namespace {

reasoner::SourceLocation file_location(const std::string& file) {
  return {std::make_shared<const std::string>(file), 0, 0};
}

}  // namespace

Scene::Scene(const knowledge::World& world) : matter(system), forces(system), world_(world) {}

/// Compliant contact of the product cubes' corners with the table tops and the floor.
class ProductContact : public SimTK::Force::Custom::Implementation {
 public:
  explicit ProductContact(const Scene& scene) : scene_(scene) {}
  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& body_forces, SimTK::Vector_<Vec3>&,
                 SimTK::Vector&) const override {
    const SceneOptions& o = scene_.options_;
    const auto& tables = scene_.world_.tables;
    for (const auto& p : scene_.products_) {
      const SimTK::MobilizedBody& b = scene_.matter.getMobilizedBody(p.body);
      if (b.isLocked(state)) continue;  // asleep: at rest until touched
      const Transform& X_GB = b.getBodyTransform(state);
      const double h = p.size_m / 2;
      // A quarter of the mass on each of the four corners a resting cube stands on.
      const double corner_mass = p.mass_kg / 4, w = o.contact_frequency_radps;
      const double stiffness = corner_mass * w * w, damping = 2 * o.contact_damping_ratio * corner_mass * w;
      for (int i = 0; i < 8; ++i) {
        Vec3 corner_B((i & 1) ? h : -h, (i & 2) ? h : -h, (i & 4) ? h : -h);
        Vec3 p_G = X_GB * corner_B;
        if (p_G[2] > 0.02 && p_G[2] < 0.3) continue;  // nowhere near a surface
        double depth = -p_G[2];                       // below the floor
        for (const auto& t : tables) {
          Vec3 p_T = ~Scene::pose_ground_table_top(t) * p_G;
          if (std::abs(p_T[0]) <= t.depth_m / 2 && std::abs(p_T[1]) <= t.width_m / 2 && p_T[2] < 0 &&
              p_T[2] > -o.table_thickness_m)
            depth = std::max(depth, -p_T[2]);
        }
        if (depth <= 0) continue;
        Vec3 v_G = b.findStationVelocityInGround(state, corner_B);
        double normal = std::max(0.0, stiffness * depth - damping * v_G[2]);
        Vec3 slide(v_G[0], v_G[1], 0);
        double speed = slide.norm();
        Vec3 friction(0);
        if (speed > 1e-12)
          friction = -o.friction * normal * std::min(1.0, speed / o.stiction_speed_mps) * slide / speed;
        b.applyForceToBodyPoint(state, corner_B, Vec3(friction[0], friction[1], normal), body_forces);
      }
    }
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  const Scene& scene_;
};

const SceneProduct* Scene::product(const std::string& tag) const {
  for (const auto& p : products_)
    if (p.tag == tag) return &p;
  return nullptr;
}

const SceneRobot* Scene::robot(const std::string& name) const {
  for (const auto& r : robots_)
    if (r.name == name) return &r;
  return nullptr;
}

Transform Scene::pose_ground_table_top(const knowledge::Table& table) {
  return Transform(Rotation(table.yaw_rad, SimTK::ZAxis), Vec3(table.x_m, table.y_m, table.height_m));
}

std::unique_ptr<Scene> Scene::build(const knowledge::World& world, const std::vector<ProductSpec>& products,
                                    reasoner::Diagnostics& diag, const SceneOptions& options) {
  std::unique_ptr<Scene> scene(new Scene(world));
  Scene& s = *scene;
  SimTK::Force::Gravity(s.forces, s.matter, -SimTK::ZAxis, 9.81);
  s.options_ = options;
  SimTK::Force::Custom(s.forces, new ProductContact(s));

  // Robots, each from its URDF file, standing at its start waypoint.
  std::string robot_file = world.geometry.robot_file.empty() ? model::default_robot_file() : world.geometry.robot_file;
  s.robots_.reserve(world.robots.size());
  for (const auto& r : world.robots) {
    model::UrdfOptions uo;
    auto loaded = model::load_urdf(robot_file, s.matter, s.forces, uo, diag);
    if (!loaded) return nullptr;
    SceneRobot robot;
    robot.name = r.name;
    robot.model = std::move(*loaded);
    const model::RobotModel& m = robot.model;
    auto need_joint = [&](const std::string& name) {
      int i = m.joint_index(name);
      if (i < 0) diag.error(file_location(robot_file), "the robot has no joint '" + name + "', which restock drives");
      return i;
    };
    robot.base_joint = need_joint("base_joint");
    for (int i = 1; i <= 6; ++i) robot.arm_joints.push_back(need_joint(fmt::format("arm_joint_{}", i)));
    robot.finger_left = need_joint("finger_left_joint");
    robot.finger_right = need_joint("finger_right_joint");
    robot.head_pan = need_joint("head_pan_joint");
    robot.head_tilt = need_joint("head_tilt_joint");
    robot.tcp = m.link("gripper_tcp");
    if (!robot.tcp)
      diag.error(file_location(robot_file), "the robot has no link 'gripper_tcp' (its tool centre point)");
    if (robot.base_joint >= 0 && m.joints[robot.base_joint].type != model::Joint::Type::Planar)
      diag.error(file_location(robot_file), "joint 'base_joint' must be planar (the holonomic base)");
    if (diag.has_errors()) return nullptr;
    const knowledge::Waypoint* start = world.waypoint(r.start);
    robot.pose_start = Vec3(start->x_m, start->y_m, start->yaw_rad);
    s.robots_.push_back(std::move(robot));
    s.robots_.back().tcp = s.robots_.back().model.link("gripper_tcp");  // into the stored model
  }

  // Products: free cubes; ProductContact pushes their corners out of table tops and the floor.
  const double size = world.geometry.product_size_m;
  for (const auto& p : products) {
    if (!(p.mass_kg > 0)) {
      diag.error(
          {}, fmt::format("product '{}' has mass {} kg: a simulated product needs a positive mass", p.tag, p.mass_kg));
      return nullptr;
    }
    SimTK::Body::Rigid body(SimTK::MassProperties(p.mass_kg, Vec3(0), SimTK::UnitInertia::brick(Vec3(size / 2))));
    SimTK::MobilizedBody::Free mobod(s.matter.updGround(), Transform(), body, Transform());
    s.products_.push_back({p.tag, p.mass_kg, size, mobod.getMobilizedBodyIndex()});
  }
  s.system.realizeTopology();
  return scene;
}

SimTK::State Scene::initial_state(const std::vector<ProductSpec>& products) const {
  SimTK::State state = system.getDefaultState();
  for (const auto& spec : products)
    if (const SceneProduct* p = product(spec.tag))
      matter.getMobilizedBody(p->body).setQToFitTransform(state, spec.pose_ground_product);
  for (const auto& robot : robots_) {
    const model::Joint& base = robot.model.joints[robot.base_joint];
    const SimTK::MobilizedBody& mobod = matter.getMobilizedBody(base.body);
    // Planar: rotation about z, then x and y.
    mobod.setOneQ(state, 0, robot.pose_start[2]);
    mobod.setOneQ(state, 1, robot.pose_start[0]);
    mobod.setOneQ(state, 2, robot.pose_start[1]);
  }
  system.realize(state, SimTK::Stage::Position);
  return state;
}

Transform Scene::pose_ground_product(const SimTK::State& state, const SceneProduct& product) const {
  return matter.getMobilizedBody(product.body).getBodyTransform(state);
}

std::pair<double, double> Scene::product_speed(const SimTK::State& state, const SceneProduct& product) const {
  const SimTK::SpatialVec& v = matter.getMobilizedBody(product.body).getBodyVelocity(state);
  return {v[1].norm(), v[0].norm()};
}

std::string Scene::resting_place(const SimTK::State& state, const SceneProduct& product, double tolerance_m) const {
  Transform pose = pose_ground_product(state, product);
  for (const auto& t : world_.tables) {
    Vec3 p_top = (~pose_ground_table_top(t)) * pose.p();
    if (std::abs(p_top[0]) <= t.depth_m / 2 && std::abs(p_top[1]) <= t.width_m / 2 &&
        std::abs(p_top[2] - product.size_m / 2) <= tolerance_m)
      return t.name;
  }
  if (std::abs(pose.p()[2] - product.size_m / 2) <= tolerance_m) return "floor";
  return "";
}

}  // namespace restock::simulator::world
