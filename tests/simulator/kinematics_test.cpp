// Kinematics of the shipped robot: forward kinematics against the URDF's chain composed by hand, the
// documented home pose, the gripper's opening, and inverse kinematics over the whole table top the
// world promises (top-down, several yaws) within tolerance and joint limits; joint limits and
// continuous joints on a small hand-written arm.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "simulator/model/kinematics.h"
#include "simulator/model/urdf.h"

namespace restock::simulator::model {
namespace {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

struct Robot {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  reasoner::Diagnostics diag;
  RobotModel model;
  SimTK::State state;

  const Joint& joint(const std::string& name) const { return *model.joint(name); }
  const Link& link(const std::string& name) const { return *model.link(name); }
  void set(const std::string& name, double q) { set_joint_q(matter, state, joint(name), q); }
  void set_base(double yaw, double x, double y) {
    const SimTK::MobilizedBody& base = matter.getMobilizedBody(joint("base_joint").body);
    base.setOneQ(state, SimTK::MobilizerQIndex(0), yaw);
    base.setOneQ(state, SimTK::MobilizerQIndex(1), x);
    base.setOneQ(state, SimTK::MobilizerQIndex(2), y);
  }
  Transform pose(const std::string& link_name) {
    system.realize(state, SimTK::Stage::Position);
    return pose_ground_link(matter, state, link(link_name));
  }
  std::vector<int> arm_joints() const {
    std::vector<int> out;
    for (const std::string& name : arm_joint_names()) out.push_back(model.joint_index(name));
    return out;
  }
};

std::unique_ptr<Robot> load_robot(const std::string& path = default_robot_file()) {
  auto r = std::make_unique<Robot>();
  auto model = load_urdf(path, r->matter, r->forces, {}, r->diag);
  if (!model) {
    ADD_FAILURE() << r->diag.format_all();
    return nullptr;
  }
  r->model = *model;
  r->state = r->system.realizeTopology();
  return r;
}

// A rotation by `angle` about `axis` (Rodrigues), built from its matrix: Simbody's angle-axis
// constructors trip GCC 12's -Warray-bounds under the sanitizers.
Rotation about(const Vec3& axis, double angle) {
  const Vec3 k = axis / axis.norm();
  const double c = std::cos(angle), s = std::sin(angle), v = 1 - c;
  return Rotation(SimTK::Mat33(c + k[0] * k[0] * v, k[0] * k[1] * v - k[2] * s, k[0] * k[2] * v + k[1] * s,  //
                               k[1] * k[0] * v + k[2] * s, c + k[1] * k[1] * v, k[1] * k[2] * v - k[0] * s,  //
                               k[2] * k[0] * v - k[1] * s, k[2] * k[1] * v + k[0] * s, c + k[2] * k[2] * v),
                  true);
}

double rotation_angle(const Rotation& a, const Rotation& b) { return (~a * b).convertRotationToAngleAxis()[0]; }

// One URDF joint: its origin, then the motion about or along its axis.
Transform revolute(const Vec3& origin, const Vec3& axis, double q) {
  return Transform(Vec3(origin)) * Transform(about(axis, q));
}
Transform prismatic(const Vec3& origin, const Vec3& axis, double q) { return Transform(origin + q * axis); }
Transform fixed(const Vec3& origin) { return Transform(origin); }

// The shipped URDF's chain, written out from the file's joint origins and axes.
struct HandChain {
  double yaw = 0, x = 0, y = 0;
  std::vector<double> arm = std::vector<double>(6, 0.0);
  double finger_left = 0, finger_right = 0, pan = 0, tilt = 0;

  Transform base() const { return Transform(about({0, 0, 1}, yaw), Vec3(x, y, 0)); }
  Transform link6() const {
    return base() * revolute({0.15, 0, 0.35}, {0, 0, 1}, arm[0]) * revolute({0, 0, 0.40}, {0, 1, 0}, arm[1]) *
           revolute({0, 0, 0.55}, {0, 1, 0}, arm[2]) * revolute({0, 0, 0.25}, {0, 0, 1}, arm[3]) *
           revolute({0, 0, 0.30}, {0, 1, 0}, arm[4]) * revolute({0, 0, 0.08}, {0, 0, 1}, arm[5]);
  }
  Transform wrist_ft() const { return link6() * fixed({0, 0, 0.04}); }
  Transform gripper() const { return wrist_ft() * fixed({0, 0, 0.02}); }
  Transform tcp() const { return gripper() * fixed({0, 0, 0.10}); }
  Transform left() const { return gripper() * prismatic({0, 0, 0.04}, {0, 1, 0}, finger_left); }
  Transform right() const { return gripper() * prismatic({0, 0, 0.04}, {0, -1, 0}, finger_right); }
  Transform camera() const {
    return base() * fixed({-0.15, 0.18, 0.35}) * revolute({0, 0, 0.85}, {0, 0, 1}, pan) *
           revolute({0, 0, 0.12}, {0, 1, 0}, tilt) * fixed({0.08, 0, 0});
  }
};

void expect_same_pose(const Transform& a, const Transform& b, const std::string& what) {
  EXPECT_NEAR((a.p() - b.p()).norm(), 0, 1e-12) << what;
  EXPECT_NEAR(rotation_angle(a.R(), b.R()), 0, 1e-9) << what;
}

TEST(ForwardKinematics, MatchesTheUrdfChainByHand) {
  auto r = load_robot();
  ASSERT_TRUE(r);
  const std::vector<HandChain> configurations = [] {
    std::vector<HandChain> out(4);
    out[1].arm = {0.3, -0.4, 1.1, 0.2, 0.9, -2.0};
    out[1].finger_left = 0.01;
    out[1].finger_right = 0.03;
    out[2] = out[1];
    out[2].yaw = 2.1;
    out[2].x = 1.5;
    out[2].y = -0.7;
    out[2].pan = -0.6;
    out[2].tilt = 0.8;
    out[3].yaw = -0.4;
    out[3].arm = {-2.5, 1.8, -2.2, 3.0, -2.0, 5.5};
    out[3].finger_left = out[3].finger_right = 0.05;
    out[3].pan = 2.0;
    out[3].tilt = -0.5;
    return out;
  }();
  for (std::size_t c = 0; c < configurations.size(); ++c) {
    const HandChain& h = configurations[c];
    r->set_base(h.yaw, h.x, h.y);
    const std::vector<std::string> names = arm_joint_names();
    for (std::size_t i = 0; i < names.size(); ++i) r->set(names[i], h.arm[i]);
    r->set("finger_left_joint", h.finger_left);
    r->set("finger_right_joint", h.finger_right);
    r->set("head_pan_joint", h.pan);
    r->set("head_tilt_joint", h.tilt);
    const std::string tag = "configuration " + std::to_string(c) + ": ";
    expect_same_pose(r->pose("base_link"), h.base(), tag + "base_link");
    expect_same_pose(r->pose("arm_link_6"), h.link6(), tag + "arm_link_6");
    expect_same_pose(r->pose("wrist_ft_link"), h.wrist_ft(), tag + "wrist_ft_link");
    expect_same_pose(r->pose("gripper_link"), h.gripper(), tag + "gripper_link");
    expect_same_pose(r->pose("gripper_tcp"), h.tcp(), tag + "gripper_tcp");
    expect_same_pose(r->pose("finger_left_link"), h.left(), tag + "finger_left_link");
    expect_same_pose(r->pose("finger_right_link"), h.right(), tag + "finger_right_link");
    expect_same_pose(r->pose("camera_link"), h.camera(), tag + "camera_link");
    EXPECT_NEAR(joint_q(r->matter, r->state, r->joint("arm_joint_3")), h.arm[2], 0) << tag;
  }
}

TEST(ForwardKinematics, FingersCloseAtTheTcpAndHoldACubeAtThreeCentimetres) {
  auto r = load_robot();
  ASSERT_TRUE(r);
  for (double q : {0.0, 0.03, 0.05}) {
    r->set("finger_left_joint", q);
    r->set("finger_right_joint", q);
    const Transform tcp = r->pose("gripper_tcp");
    // Finger frames sit on their inner faces: in the TCP frame at y = +q and -q, between the palm
    // and the TCP along z.
    const Vec3 left_tcp = ~tcp * r->pose("finger_left_link").p();
    const Vec3 right_tcp = ~tcp * r->pose("finger_right_link").p();
    EXPECT_NEAR(left_tcp[1], q, 1e-12);
    EXPECT_NEAR(right_tcp[1], -q, 1e-12);
    EXPECT_NEAR(left_tcp[0], 0, 1e-12);
    EXPECT_NEAR(left_tcp[2], -0.06, 1e-12);
    EXPECT_NEAR(left_tcp[1] - right_tcp[1], 2 * q, 1e-12);  // 0.03 each: a 6 cm gap
  }
}

TEST(Home, TcpIsWhereDocumented) {
  auto r = load_robot();
  ASSERT_TRUE(r);
  ASSERT_TRUE(set_arm_home(r->matter, r->state, r->model));
  const std::vector<double> home = arm_home_q();
  const std::vector<std::string> names = arm_joint_names();
  for (std::size_t i = 0; i < names.size(); ++i) {
    const Joint& j = r->joint(names[i]);
    EXPECT_GT(home[i], j.lower) << j.name;
    EXPECT_LT(home[i], j.upper) << j.name;
  }
  const Transform tcp = r->pose("gripper_tcp");
  expect_same_pose(tcp, pose_base_tcp_home(), "home");
  EXPECT_NEAR(tcp.p()[0], 0.217, 5e-4);
  EXPECT_NEAR(tcp.p()[1], 0.0, 1e-12);
  EXPECT_NEAR(tcp.p()[2], 0.954, 5e-4);
  EXPECT_NEAR(tcp.z()[2], -1, 1e-12);               // pointing down
  EXPECT_NEAR(tcp.y()[1], 1, 1e-12);                // fingers close along base y
  EXPECT_LT(std::abs(tcp.p()[0]), 0.25);            // inside the footprint
  EXPECT_GT(tcp.p()[2] - 0.02 - 0.06 - 0.72, 0.1);  // a held cube clears a table by 10 cm
  const Vec3 elbow = r->pose("arm_link_3").p();
  EXPECT_NEAR(elbow[0], -0.313, 5e-4);
  EXPECT_NEAR(elbow[2], 1.047, 5e-4);

  // The same in the ground frame with the base elsewhere.
  r->set_base(1.0, 2.0, -3.0);
  const Transform pose_ground_base = r->pose("base_link");
  expect_same_pose(r->pose("gripper_tcp"), pose_ground_base * pose_base_tcp_home(), "home, moved base");
}

TEST(Home, TopDownPoseConvention) {
  const Transform pose = top_down_pose(Vec3(1, 2, 3), SimTK::Pi / 2);
  EXPECT_NEAR((pose.p() - Vec3(1, 2, 3)).norm(), 0, 0);
  EXPECT_NEAR((pose.z() - Vec3(0, 0, -1)).norm(), 0, 1e-15);
  EXPECT_NEAR((pose.x() - Vec3(0, 1, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((pose.y() - Vec3(1, 0, 0)).norm(), 0, 1e-15);  // yaw - 90 degrees
  // The home TCP is the top-down pose at yaw pi.
  EXPECT_NEAR(rotation_angle(top_down_pose(Vec3(0), SimTK::Pi).R(), pose_base_tcp_home().R()), 0, 1e-12);
}

struct GridStats {
  int solves = 0, failures = 0, max_iterations = 0;
  double max_position_error_m = 0, max_orientation_error_rad = 0, seconds = 0;
};

// IK from home to every target of the grid, with the base at `pose_ground_base`; targets in the
// base frame.
GridStats solve_grid(Robot& r, double yaw, double x, double y, const std::vector<double>& xs,
                     const std::vector<double>& ys, const std::vector<double>& zs, const std::vector<double>& yaws,
                     const IkOptions& options = {}) {
  r.set_base(yaw, x, y);
  EXPECT_TRUE(set_arm_home(r.matter, r.state, r.model));
  const Transform pose_ground_base = r.pose("base_link");
  const std::vector<int> joints = r.arm_joints();
  const Link& tcp = r.link("gripper_tcp");
  GridStats stats;
  for (double tx : xs)
    for (double ty : ys)
      for (double tz : zs)
        for (double tyaw : yaws) {
          const Transform target = pose_ground_base * top_down_pose(Vec3(tx, ty, tz), tyaw);
          const auto start = std::chrono::steady_clock::now();
          const IkResult result = solve_ik(r.matter, r.state, r.model, tcp, joints, target, options);
          stats.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          ++stats.solves;
          stats.max_iterations = std::max(stats.max_iterations, result.iterations);
          const std::string where = "target (" + std::to_string(tx) + ", " + std::to_string(ty) + ", " +
                                    std::to_string(tz) + ") yaw " + std::to_string(tyaw);
          if (!result.converged) {
            ++stats.failures;
            ADD_FAILURE() << where << ": not converged, errors " << result.position_error_m << " m "
                          << result.orientation_error_rad << " rad";
            continue;
          }
          // Check the answer independently: put the joints there and measure.
          SimTK::State check = r.state;
          for (std::size_t i = 0; i < joints.size(); ++i) {
            const Joint& j = r.model.joints[static_cast<std::size_t>(joints[i])];
            EXPECT_GE(result.q[i], j.lower) << where << " " << j.name;
            EXPECT_LE(result.q[i], j.upper) << where << " " << j.name;
            set_joint_q(r.matter, check, j, result.q[i]);
          }
          r.system.realize(check, SimTK::Stage::Position);
          const Transform reached = pose_ground_link(r.matter, check, tcp);
          const double position_error = (reached.p() - target.p()).norm();
          const double orientation_error = rotation_angle(reached.R(), target.R());
          EXPECT_LE(position_error, options.position_tolerance_m) << where;
          EXPECT_LE(orientation_error, options.orientation_tolerance_rad * (1 + 1e-6)) << where;
          stats.max_position_error_m = std::max(stats.max_position_error_m, position_error);
          stats.max_orientation_error_rad = std::max(stats.max_orientation_error_rad, orientation_error);
        }
  return stats;
}

void print(const char* what, const GridStats& s) {
  std::printf(
      "[ figures  ] %s: %d solves, %d failed, %.3f ms per solve, at most %d iterations, max error %.2e m "
      "%.2e rad\n",
      what, s.solves, s.failures, 1e3 * s.seconds / std::max(1, s.solves), s.max_iterations, s.max_position_error_m,
      s.max_orientation_error_rad);
}

const std::vector<double> kYaws = {0, SimTK::Pi / 4, SimTK::Pi / 2, -SimTK::Pi / 2, 3 * SimTK::Pi / 4, SimTK::Pi};

TEST(InverseKinematics, ReachesTheWholeTableTopFromAbove) {
  // The world's table: top at z 0.72, from 0.45 to 0.85 ahead of the base centre, y in [-0.4, 0.4];
  // the TCP from the grasp height of a 6 cm cube (0.75) to the lift height (0.97).
  auto r = load_robot();
  ASSERT_TRUE(r);
  const GridStats s =
      solve_grid(*r, 0, 0, 0, {0.45, 0.55, 0.65, 0.75, 0.85}, {-0.4, -0.2, 0, 0.2, 0.4}, {0.75, 0.86, 0.97}, kYaws);
  print("table grid", s);
  EXPECT_EQ(s.failures, 0);
  EXPECT_EQ(s.solves, 5 * 5 * 3 * 6);
}

TEST(InverseKinematics, ReachesBeyondTheTableWithMargin) {
  // 4 cm beyond every edge and above the lift height, with the base moved and turned: the reach has
  // margin for a base that stops off its waypoint.
  auto r = load_robot();
  ASSERT_TRUE(r);
  const GridStats s = solve_grid(*r, 2.3, -1.0, 4.0, {0.41, 0.89}, {-0.44, 0.44}, {0.74, 1.01}, kYaws);
  print("margin corners", s);
  EXPECT_EQ(s.failures, 0);
}

TEST(InverseKinematics, ConvergesFurtherWhenAsked) {
  auto r = load_robot();
  ASSERT_TRUE(r);
  IkOptions tight;
  tight.position_tolerance_m = 1e-8;
  tight.orientation_tolerance_rad = 1e-7;
  const GridStats s = solve_grid(*r, 0, 0, 0, {0.45, 0.85}, {-0.4, 0, 0.4}, {0.75, 0.97}, {0, SimTK::Pi}, tight);
  print("tight tolerance", s);
  EXPECT_EQ(s.failures, 0);
  EXPECT_LE(s.max_position_error_m, 1e-8);
}

TEST(InverseKinematics, PositionOnlyAndUnreachable) {
  auto r = load_robot();
  ASSERT_TRUE(r);
  ASSERT_TRUE(set_arm_home(r->matter, r->state, r->model));
  const std::vector<int> joints = r->arm_joints();
  const Link& tcp = r->link("gripper_tcp");
  IkOptions position_only;
  position_only.orientation = false;
  const IkResult near =
      solve_ik(r->matter, r->state, r->model, tcp, joints, Transform(Vec3(0.6, 0.3, 1.2)), position_only);
  EXPECT_TRUE(near.converged);
  EXPECT_LE(near.position_error_m, 1e-4);

  // 3 m away: no solution; the answer stays within the limits and says so.
  const IkResult far = solve_ik(r->matter, r->state, r->model, tcp, joints, top_down_pose(Vec3(3, 0, 0.8), 0));
  EXPECT_FALSE(far.converged);
  EXPECT_GT(far.position_error_m, 1.0);
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = r->model.joints[static_cast<std::size_t>(joints[i])];
    EXPECT_GE(far.q[i], j.lower);
    EXPECT_LE(far.q[i], j.upper);
  }
  // The caller's state is untouched.
  for (std::size_t i = 0; i < joints.size(); ++i)
    EXPECT_EQ(joint_q(r->matter, r->state, r->model.joints[static_cast<std::size_t>(joints[i])]), arm_home_q()[i]);
}

TEST(JointHelpers, ReadWriteAndRefuseMultiCoordinateJoints) {
  auto r = load_robot();
  ASSERT_TRUE(r);
  const Joint& elbow = r->joint("arm_joint_3");
  set_joint_q(r->matter, r->state, elbow, 0.7);
  EXPECT_EQ(joint_q(r->matter, r->state, elbow), 0.7);
  r->matter.getMobilizedBody(elbow.body).setOneU(r->state, SimTK::MobilizerUIndex(0), -0.25);
  EXPECT_EQ(joint_u(r->matter, r->state, elbow), -0.25);
  EXPECT_THROW(joint_q(r->matter, r->state, r->joint("base_joint")), std::invalid_argument);
  EXPECT_THROW(solve_ik(r->matter, r->state, r->model, r->link("gripper_tcp"), {r->model.joint_index("base_joint")},
                        Transform()),
               std::invalid_argument);
}

// Two links in a vertical plane: a continuous shoulder (no limits) and an elbow limited to [0, 1].
const char* const kTwoLink = R"(<robot name="two_link">
  <link name="world"/>
  <joint name="shoulder" type="continuous"><parent link="world"/><child link="upper"/><axis xyz="0 1 0"/></joint>
  <link name="upper"><inertial><origin xyz="0 0 0.25"/><mass value="1"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1" effort="10" velocity="1"/></joint>
  <link name="lower"><inertial><origin xyz="0 0 0.25"/><mass value="1"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="lower"/><child link="tip"/><origin xyz="0 0 0.5"/></joint>
  <link name="tip"/>
</robot>)";

TEST(InverseKinematics, ClampsLimitedJointsAndLeavesContinuousOnesUnbounded) {
  const std::string path = ::testing::TempDir() + "restock_two_link_" + std::to_string(::getpid()) + ".urdf";
  std::ofstream(path) << kTwoLink;
  auto r = load_robot(path);
  std::remove(path.c_str());
  ASSERT_TRUE(r);
  const std::vector<int> joints = {r->model.joint_index("shoulder"), r->model.joint_index("elbow")};
  IkOptions position_only;
  position_only.orientation = false;
  const auto tip_at = [&](double shoulder, double elbow) {
    SimTK::State s = r->state;
    set_joint_q(r->matter, s, r->joint("shoulder"), shoulder);
    set_joint_q(r->matter, s, r->joint("elbow"), elbow);
    r->system.realize(s, SimTK::Stage::Position);
    return pose_ground_link(r->matter, s, r->link("tip")).p();
  };

  // Start beyond +pi on the continuous joint: the answer continues there instead of wrapping.
  r->set("shoulder", 3.4);
  r->set("elbow", 0.5);
  const IkResult unbounded =
      solve_ik(r->matter, r->state, r->model, r->link("tip"), joints, Transform(tip_at(3.6, 0.4)), position_only);
  ASSERT_TRUE(unbounded.converged);
  EXPECT_NEAR(unbounded.q[0], 3.6, 1e-3);
  EXPECT_NEAR(unbounded.q[1], 0.4, 1e-3);

  // A target that needs the elbow at 1.5 (or its mirror -1.5), beyond the limit: the elbow is held
  // at its upper limit and the solver says it did not get there.
  r->set("shoulder", 0.2);
  r->set("elbow", 0.3);
  const IkResult clamped =
      solve_ik(r->matter, r->state, r->model, r->link("tip"), joints, Transform(tip_at(0.2, 1.5)), position_only);
  EXPECT_FALSE(clamped.converged);
  EXPECT_NEAR(clamped.q[1], 1.0, 1e-9);
  EXPECT_GT(clamped.position_error_m, 1e-2);
}

}  // namespace
}  // namespace restock::simulator::model
