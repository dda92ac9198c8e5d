// The simulated store: one Simbody system holding the floor, the table tops, the product cubes
// (free bodies with their true masses, resting by compliant contact) and the robots loaded from
// URDF. Built from the one world description the knowledge base reads (knowledge::World).
//
// Contact is our own compliant force element: each corner of a cube that sinks into a table
// top's slab (within its rectangle) or below the floor is pushed out by a spring-damper along the
// surface's normal, with regularised Coulomb friction. A table top ends at its edges, so a cube
// released beyond one falls to the floor. (Simbody 3.7's sphere-against-triangle-mesh tracker
// was tried first: a cube resting on a mesh top took steps so small that one simulated second
// did not finish in a minute.)
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>

#include "reasoner/diagnostics.h"
#include "reasoner/knowledge/store.h"
#include "simulator/model/urdf.h"

namespace restock::simulator::world {

/// A product as the simulation starts it: where it stands and what it really weighs.
struct ProductSpec {
  std::string tag;
  double mass_kg = 0;
  SimTK::Transform pose_ground_product;  // the cube's centre
};

/// One robot of the scene: its model and the joints the controllers drive.
struct SceneRobot {
  std::string name;
  model::RobotModel model;
  int base_joint = -1;          // index into model.joints (planar)
  std::vector<int> arm_joints;  // shoulder to wrist
  int finger_left = -1, finger_right = -1, head_pan = -1, head_tilt = -1;
  const model::Link* tcp = nullptr;  // tool centre point between the fingertips, +z out of the gripper
  SimTK::Vec3 pose_start{0};         // (x, y, yaw) of its start waypoint
};

/// A box that stands in the scene for the cameras only (an occluder a scenario puts there): no
/// body, no contact.
struct Obstacle {
  std::string name;
  SimTK::Transform pose_ground_centre;
  SimTK::Vec3 size_m{0};
};

struct SceneProduct {
  std::string tag;
  double mass_kg = 0, size_m = 0;
  SimTK::MobilizedBodyIndex body;
};

/// Contact parameters. Each corner's spring is scaled to the cube's mass so that every cube
/// rests with the same natural frequency: it sinks g / w^2 (0.1 mm at 300 rad/s) whatever it
/// weighs, and no light cube is a stiffer system to integrate than a heavy one.
struct SceneOptions {
  double contact_frequency_radps = 300;
  double contact_damping_ratio = 0.7;
  double friction = 0.8;             // Coulomb coefficient
  double stiction_speed_mps = 0.02;  // below it friction grows linearly with the sliding speed
  double table_thickness_m = 0.04;
};

class Scene {
 public:
  /// Builds the system; nullptr (errors in diag, naming the robot file or table) when a robot
  /// file does not load or a product does not stand on a table top.
  static std::unique_ptr<Scene> build(const knowledge::World& world, const std::vector<ProductSpec>& products,
                                      reasoner::Diagnostics& diag, const SceneOptions& options = {});

  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter;
  SimTK::GeneralForceSubsystem forces;

  const knowledge::World& world() const { return world_; }
  std::vector<SceneRobot>& robots() { return robots_; }
  const std::vector<SceneRobot>& robots() const { return robots_; }
  const std::vector<SceneProduct>& products() const { return products_; }
  const SceneProduct* product(const std::string& tag) const;
  std::vector<Obstacle>& obstacles() { return obstacles_; }
  const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  const SceneRobot* robot(const std::string& name) const;

  /// The frame on a table's top surface: origin at the top's centre, z up, x along its depth.
  static SimTK::Transform pose_ground_table_top(const knowledge::Table& table);
  /// The default state with every product on its start pose and every robot at its start
  /// waypoint in its home configuration, realized to Position.
  SimTK::State initial_state(const std::vector<ProductSpec>& products) const;

  /// Where a product is in the state: on a table top (its centre over the top, its bottom at the
  /// top's height within `tolerance_m`), on the floor, or neither ("" then).
  std::string resting_place(const SimTK::State& state, const SceneProduct& product, double tolerance_m = 0.01) const;
  SimTK::Transform pose_ground_product(const SimTK::State& state, const SceneProduct& product) const;
  /// Linear and angular speed of a product (m/s, rad/s).
  std::pair<double, double> product_speed(const SimTK::State& state, const SceneProduct& product) const;

 private:
  explicit Scene(const knowledge::World& world);
  friend class ProductContact;
  knowledge::World world_;
  SceneOptions options_;
  std::vector<SceneRobot> robots_;
  std::vector<SceneProduct> products_;
  std::vector<Obstacle> obstacles_;
};

}  // namespace restock::simulator::world
