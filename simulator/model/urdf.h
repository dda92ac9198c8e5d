// A robot model from a flat URDF file, built as Simbody mobilized bodies.
//
// revolute and continuous joints become Pin mobilizers, prismatic Slider, planar Planar,
// floating Free; fixed joints merge the child link into its parent body. Joint limits become
// stops. Frames: the pose of link L in its Simbody body B is `pose_body_link`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Simbody.h>

#include "reasoner/diagnostics.h"

namespace restock::simulator::model {

/// A primitive visual of a link, for drawing and rendering (metres, in the link's frame).
struct Visual {
  enum class Shape { Box, Cylinder, Sphere };
  Shape shape = Shape::Box;
  SimTK::Vec3 size_m{0};  // box: full edge lengths; cylinder: (radius, radius, length); sphere: (radius, ., .)
  SimTK::Transform pose_link_visual;
  SimTK::Vec4 rgba{0.7, 0.7, 0.7, 1};
};

/// A moving joint of the model (fixed joints are merged away).
struct Joint {
  enum class Type { Revolute, Continuous, Prismatic, Planar, Floating };
  std::string name, parent_link, child_link;
  Type type = Type::Revolute;
  SimTK::MobilizedBodyIndex body;  // the mobilized body this joint moves (the child's)
  // Generalized coordinates of the mobilizer: Planar 3 (rotation about the axis, then x and y of the
  // joint frame; for an axis other than z, x and y are Simbody's choice), Free 7 (quaternion, then
  // position).
  int nq = 1;
  int nu = 1;
  bool limited = false;         // revolute and prismatic with lower < upper
  double lower = 0, upper = 0;  // rad or m
  double velocity_limit = 0;    // rad/s or m/s (0: none given)
  double effort_limit = 0;      // N m or N (0: none given)
};

/// A link: the Simbody body it belongs to (itself, or the body a fixed joint merged it into).
struct Link {
  std::string name;
  SimTK::MobilizedBodyIndex body;
  SimTK::Transform pose_body_link;  // the link's frame in the body's frame
  std::vector<Visual> visuals;
  std::vector<Visual> collisions;  // the URDF's collision shapes (rgba unused)
  double mass_kg = 0;              // this link's own mass (before merging)
};

struct RobotModel {
  std::string name, file;
  std::string root_link;
  std::vector<Joint> joints;  // moving joints, parents before children
  std::vector<Link> links;    // every link of the file (merged ones included)
  double total_mass_kg = 0;   // every link's mass except those merged into the ground

  const Joint* joint(const std::string& name) const;
  const Link* link(const std::string& name) const;
  /// Index of a joint by name, or -1.
  int joint_index(const std::string& name) const;
};

struct UrdfOptions {
  /// Where the root link is attached to the ground. A root link named "world" (without inertia)
  /// is the ground itself and this pose is where its children are built from (its Link's
  /// pose_body_link, in Ground); any other root link (a "world" with an inertial included) is a
  /// body welded to the ground at this pose.
  SimTK::Transform pose_ground_root;
  /// Stops at joint limits (stiffness in N m/rad or N/m, dissipation in s/rad or s/m).
  double stop_stiffness = 1e4, stop_dissipation = 1;
};

/// Parses `path` and adds the robot's bodies to `matter` (and its joint stops to `forces`).
/// Returns nullopt with errors in `diag` naming the element: a file that does not parse, an
/// unsupported joint or geometry, a missing parent or child, a kinematic loop, a link without
/// mass (other than a "world" root or a link merged by a fixed joint into a massive one), an
/// inertia that is not physically possible (not positive definite or failing the triangle
/// inequality).
std::optional<RobotModel> load_urdf(const std::string& path, SimTK::SimbodyMatterSubsystem& matter,
                                    SimTK::GeneralForceSubsystem& forces, const UrdfOptions& options,
                                    reasoner::Diagnostics& diag);

/// The shipped robot: simulator/robots/restock_mobile_manipulator.urdf.
std::string default_robot_file();

}  // namespace restock::simulator::model
