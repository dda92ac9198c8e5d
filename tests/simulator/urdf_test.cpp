// URDF loader: the shipped robot (names, limits, physically possible inertias of every link), mass
// and centre of mass of a small hand-written robot with a fixed-joint merge against values computed
// by hand, the root attached to the ground, and every kind of bad file refused with a message that
// names the element.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <regex>
#include <set>
#include <string>

#include "simulator/model/urdf.h"

namespace restock::simulator::model {
namespace {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

struct Loaded {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  reasoner::Diagnostics diag;
  std::optional<RobotModel> model;
};

std::unique_ptr<Loaded> load(const std::string& path, const UrdfOptions& options = {}) {
  auto loaded = std::make_unique<Loaded>();
  loaded->model = load_urdf(path, loaded->matter, loaded->forces, options, loaded->diag);
  return loaded;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "restock_urdf_" + std::to_string(::getpid()) + "_" + name + ".urdf";
  std::ofstream(path) << text;
  return path;
}

std::unique_ptr<Loaded> load_text(const std::string& name, const std::string& text, const UrdfOptions& options = {}) {
  const std::string path = write_temp(name, text);
  auto loaded = load(path, options);
  std::remove(path.c_str());
  return loaded;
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

// Eigenvalues of a symmetric 3x3 matrix (closed form), ascending.
std::array<double, 3> symmetric_eigenvalues(const SimTK::Mat33& a) {
  const double p1 = a(0, 1) * a(0, 1) + a(0, 2) * a(0, 2) + a(1, 2) * a(1, 2);
  std::array<double, 3> e{a(0, 0), a(1, 1), a(2, 2)};
  if (p1 > 0) {
    const double q = (a(0, 0) + a(1, 1) + a(2, 2)) / 3;
    const double p2 =
        (a(0, 0) - q) * (a(0, 0) - q) + (a(1, 1) - q) * (a(1, 1) - q) + (a(2, 2) - q) * (a(2, 2) - q) + 2 * p1;
    const double p = std::sqrt(p2 / 6);
    SimTK::Mat33 b = a;
    for (int i = 0; i < 3; ++i) b(i, i) -= q;
    b *= 1 / p;
    const double r = std::clamp(SimTK::det(b) / 2, -1.0, 1.0);
    const double phi = std::acos(r) / 3;
    e[2] = q + 2 * p * std::cos(phi);
    e[0] = q + 2 * p * std::cos(phi + 2 * SimTK::Pi / 3);
    e[1] = 3 * q - e[0] - e[2];
  }
  std::sort(e.begin(), e.end());
  return e;
}

void expect_physical_inertia(const SimTK::Mat33& inertia, const std::string& what) {
  const auto e = symmetric_eigenvalues(inertia);
  EXPECT_GT(e[0], 0) << what << ": not positive definite";
  EXPECT_GE(e[0] + e[1], e[2] * (1 - 1e-9)) << what << ": triangle inequality";
}

// ---------------------------------------------------------------------------------------------
// The shipped robot

TEST(ShippedRobot, LoadsWithTheContractNames) {
  auto r = load(default_robot_file());
  ASSERT_TRUE(r->model) << r->diag.format_all();
  EXPECT_EQ(r->diag.error_count(), 0u);
  EXPECT_TRUE(r->diag.all().empty()) << r->diag.format_all();
  const RobotModel& m = *r->model;
  EXPECT_EQ(m.name, "restock_mobile_manipulator");
  EXPECT_EQ(m.root_link, "world");

  const Link* world = m.link("world");
  ASSERT_NE(world, nullptr);
  EXPECT_EQ(world->body, SimTK::GroundIndex);

  ASSERT_NE(m.joint("base_joint"), nullptr);
  EXPECT_EQ(m.joint("base_joint")->type, Joint::Type::Planar);
  EXPECT_EQ(m.joint("base_joint")->nq, 3);
  for (int i = 1; i <= 6; ++i) {
    const Joint* j = m.joint("arm_joint_" + std::to_string(i));
    ASSERT_NE(j, nullptr) << i;
    EXPECT_EQ(j->type, Joint::Type::Revolute);
    EXPECT_TRUE(j->limited);
    EXPECT_LT(j->lower, j->upper);
    EXPECT_GE(j->velocity_limit, 1.5);
    EXPECT_LE(j->velocity_limit, 3.0);
    EXPECT_GT(j->effort_limit, 0);
    EXPECT_EQ(j->child_link, "arm_link_" + std::to_string(i));
  }
  for (const char* name : {"finger_left_joint", "finger_right_joint"}) {
    const Joint* j = m.joint(name);
    ASSERT_NE(j, nullptr) << name;
    EXPECT_EQ(j->type, Joint::Type::Prismatic);
    EXPECT_EQ(j->parent_link, "gripper_link");
    EXPECT_DOUBLE_EQ(j->lower, 0);
    EXPECT_DOUBLE_EQ(j->upper, 0.05);
    EXPECT_DOUBLE_EQ(j->effort_limit, 40);
  }
  for (const char* name : {"head_pan_joint", "head_tilt_joint"}) ASSERT_NE(m.joint(name), nullptr) << name;
  EXPECT_EQ(m.joints.size(), 1u + 6 + 2 + 2);

  // Fixed links are merged: the sensor frame, the palm and the TCP ride on the last arm link's body.
  const SimTK::MobilizedBodyIndex wrist_body = m.link("arm_link_6")->body;
  for (const char* name : {"wrist_ft_link", "gripper_link", "gripper_tcp"}) {
    ASSERT_NE(m.link(name), nullptr) << name;
    EXPECT_EQ(m.link(name)->body, wrist_body) << name;
  }
  EXPECT_EQ(m.link("camera_link")->body, m.link("head_tilt_link")->body);
  for (const char* name : {"base_link", "arm_link_1", "arm_link_2", "arm_link_3", "arm_link_4", "arm_link_5",
                           "finger_left_link", "finger_right_link", "head_pan_link", "head_tilt_link"})
    ASSERT_NE(m.link(name), nullptr) << name;

  // Depth first in file order: the arm's joints together, parents first.
  const std::vector<std::string> expected_order = {
      "base_joint",  "arm_joint_1",       "arm_joint_2",        "arm_joint_3",    "arm_joint_4",    "arm_joint_5",
      "arm_joint_6", "finger_left_joint", "finger_right_joint", "head_pan_joint", "head_tilt_joint"};
  ASSERT_EQ(m.joints.size(), expected_order.size());
  for (std::size_t i = 0; i < expected_order.size(); ++i) EXPECT_EQ(m.joints[i].name, expected_order[i]);
  // Parents first: each joint's parent link is on the ground or on a body built by an earlier joint.
  std::set<int> built{static_cast<int>(SimTK::GroundIndex)};
  for (const Joint& j : m.joints) {
    EXPECT_TRUE(built.count(static_cast<int>(m.link(j.parent_link)->body))) << j.name;
    built.insert(static_cast<int>(j.body));
  }

  EXPECT_NEAR(m.total_mass_kg, 57.5, 1e-9);
  EXPECT_NEAR(m.link("base_link")->mass_kg, 40, 1e-12);
  // Visuals carry the materials' colours.
  ASSERT_FALSE(m.link("base_link")->visuals.empty());
  EXPECT_EQ(m.link("base_link")->visuals[0].shape, Visual::Shape::Box);
  EXPECT_NEAR((m.link("base_link")->visuals[0].size_m - Vec3(0.5, 0.5, 0.35)).norm(), 0, 1e-12);
  EXPECT_NEAR(m.link("base_link")->visuals[0].pose_link_visual.p()[2], 0.175, 1e-12);
  EXPECT_NEAR(m.link("base_link")->visuals[0].rgba[0], 0.25, 1e-12);
  EXPECT_FALSE(m.link("finger_left_link")->collisions.empty());
}

TEST(ShippedRobot, EveryLinkInertiaIsPhysical) {
  // Read every <inertial> of the file directly, independently of the loader.
  std::ifstream in(default_robot_file());
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::regex link_re(R"re(<link name="([^"]+)">([\s\S]*?)</link>)re");
  const std::regex mass_re(R"re(<mass value="([^"]+)")re");
  const std::regex inertia_re(
      R"re(<inertia ixx="([^"]+)" ixy="([^"]+)" ixz="([^"]+)" iyy="([^"]+)" iyz="([^"]+)" izz="([^"]+)")re");
  int with_inertial = 0;
  double total_mass = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), link_re); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1], body = (*it)[2];
    std::smatch mass, inertia;
    if (!std::regex_search(body, mass, mass_re)) continue;
    ASSERT_TRUE(std::regex_search(body, inertia, inertia_re)) << name;
    ++with_inertial;
    const double m = std::stod(mass[1]);
    total_mass += m;
    EXPECT_GE(m, 0.1) << name;
    const double ixx = std::stod(inertia[1]), ixy = std::stod(inertia[2]), ixz = std::stod(inertia[3]);
    const double iyy = std::stod(inertia[4]), iyz = std::stod(inertia[5]), izz = std::stod(inertia[6]);
    expect_physical_inertia(SimTK::Mat33(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz), name);
  }
  EXPECT_EQ(with_inertial, 14);
  EXPECT_NEAR(total_mass, 57.5, 1e-9);

  // And every Simbody body the loader built (merged links summed), about its centre of mass.
  auto r = load(default_robot_file());
  ASSERT_TRUE(r->model) << r->diag.format_all();
  const SimTK::State& state = r->system.realizeTopology();
  double body_mass = 0;
  for (SimTK::MobilizedBodyIndex b(1); b < r->matter.getNumBodies(); ++b) {
    const SimTK::MassProperties mp = r->matter.getMobilizedBody(b).getBodyMassProperties(state);
    EXPECT_GT(mp.getMass(), 0);
    body_mass += mp.getMass();
    expect_physical_inertia(mp.calcCentralInertia().toMat33(), "body " + std::to_string(int(b)));
  }
  EXPECT_NEAR(body_mass, r->model->total_mass_kg, 1e-9);
}

TEST(ShippedRobot, LimitedJointsGetStops) {
  auto r = load(default_robot_file());
  ASSERT_TRUE(r->model);
  int limited = 0;
  for (const Joint& j : r->model->joints) limited += j.limited;
  EXPECT_EQ(limited, 10);  // all but the base's planar joint
  EXPECT_EQ(r->forces.getNumForces(), limited);
}

// ---------------------------------------------------------------------------------------------
// A small robot computed by hand

// A cart sliding along world x at height 0.5, with a payload fixed to it (turned 90 degrees about z,
// so its x is the cart's y) and a pendulum hinged on the payload about the payload's x.
const char* const kCart = R"(<?xml version="1.0"?>
<robot name="cart">
  <link name="world"/>
  <joint name="slide" type="prismatic">
    <parent link="world"/><child link="cart"/>
    <origin xyz="0 0 0.5"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <link name="cart">
    <inertial><origin xyz="0 0 0.1"/><mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial>
    <visual><geometry><box size="0.4 0.3 0.2"/></geometry><material name="red"><color rgba="1 0 0 1"/></material></visual>
  </link>
  <joint name="mount" type="fixed">
    <parent link="cart"/><child link="payload"/>
    <origin xyz="0.3 0 0.2" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="payload">
    <inertial><origin xyz="0.1 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.025"/></inertial>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="payload"/><child link="pendulum"/>
    <origin xyz="0 0.2 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="pendulum">
    <inertial><origin xyz="0 0 -0.4"/><mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 -0.2"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></visual>
  </link>
</robot>
)";

TEST(HandWritten, MergedBodyMassProperties) {
  auto r = load_text("cart", kCart);
  ASSERT_TRUE(r->model) << r->diag.format_all();
  const RobotModel& m = *r->model;
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[0].name, "slide");
  EXPECT_EQ(m.joints[1].name, "hinge");
  EXPECT_EQ(m.joints[1].type, Joint::Type::Continuous);
  EXPECT_FALSE(m.joints[1].limited);
  EXPECT_NEAR(m.total_mass_kg, 3.5, 1e-12);
  EXPECT_EQ(m.link("payload")->body, m.link("cart")->body);
  EXPECT_NEAR((m.link("payload")->pose_body_link.p() - Vec3(0.3, 0, 0.2)).norm(), 0, 1e-12);
  EXPECT_EQ(m.link("cart")->visuals.size(), 1u);
  EXPECT_NEAR(m.link("cart")->visuals[0].rgba[1], 0, 1e-12);
  ASSERT_EQ(m.link("pendulum")->visuals.size(), 1u);
  EXPECT_EQ(m.link("pendulum")->visuals[0].shape, Visual::Shape::Cylinder);
  EXPECT_NEAR((m.link("pendulum")->visuals[0].size_m - Vec3(0.02, 0.02, 0.4)).norm(), 0, 1e-12);

  // By hand, in the cart's frame: payload centre (0.3, 0, 0.2) + Rz(90)(0.1, 0, 0) = (0.3, 0.1, 0.2);
  // mass 3, centre (2 (0, 0, 0.1) + (0.3, 0.1, 0.2)) / 3. Inertia about the cart origin: the cart's
  // diag(0.02, 0.03, 0.04) + 2 diag(0.01, 0.01, 0), the payload's diag(0.02, 0.01, 0.025) (x and y
  // swapped by the turn) + 1 (|c|^2 E - c c^T) with c = (0.3, 0.1, 0.2): diag(0.05, 0.13, 0.10),
  // products -0.03 (xy), -0.06 (xz), -0.02 (yz).
  const SimTK::State& state = r->system.realizeTopology();
  const SimTK::MassProperties mp = r->matter.getMobilizedBody(m.link("cart")->body).getBodyMassProperties(state);
  EXPECT_NEAR(mp.getMass(), 3.0, 1e-12);
  EXPECT_NEAR((mp.getMassCenter() - Vec3(0.1, 0.1 / 3, 0.4 / 3)).norm(), 0, 1e-12);
  const SimTK::Mat33 inertia = mp.getInertia().toMat33();
  const SimTK::Mat33 expected(0.11, -0.03, -0.06,  //
                              -0.03, 0.19, -0.02,  //
                              -0.06, -0.02, 0.165);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(inertia(i, j), expected(i, j), 1e-12) << i << j;
}

TEST(HandWritten, SystemCentreOfMass) {
  auto r = load_text("cart_com", kCart);
  ASSERT_TRUE(r->model) << r->diag.format_all();
  SimTK::State state = r->system.realizeTopology();
  r->system.realize(state, SimTK::Stage::Position);
  EXPECT_NEAR(r->matter.calcSystemMass(state), 3.5, 1e-12);
  // q = 0: cart centre (0, 0, 0.6), payload (0.3, 0.1, 0.7), pendulum hinge at (0.1, 0, 0.7) turning
  // about ground y, its centre 0.4 below: (0.1, 0, 0.3).
  EXPECT_NEAR((r->matter.calcSystemMassCenterLocationInGround(state) - Vec3(0.35, 0.1, 2.05) / 3.5).norm(), 0, 1e-12);

  // slide 0.2, hinge +90 degrees: the pendulum's centre turns from -z to -x about y.
  const SimTK::MobilizedBody& cart = r->matter.getMobilizedBody(r->model->joints[0].body);
  const SimTK::MobilizedBody& pendulum = r->matter.getMobilizedBody(r->model->joints[1].body);
  cart.setOneQ(state, SimTK::MobilizerQIndex(0), 0.2);
  pendulum.setOneQ(state, SimTK::MobilizerQIndex(0), SimTK::Pi / 2);
  r->system.realize(state, SimTK::Stage::Position);
  const Vec3 expected = (2 * Vec3(0.2, 0, 0.6) + Vec3(0.5, 0.1, 0.7) + 0.5 * Vec3(-0.1, 0, 0.7)) / 3.5;
  EXPECT_NEAR((r->matter.calcSystemMassCenterLocationInGround(state) - expected).norm(), 0, 1e-12);
}

TEST(HandWritten, RootWeldedAtTheGivenPose) {
  const char* const text = R"(<robot name="arm">
  <link name="base"><inertial><mass value="3"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="tip"/><origin xyz="0 0 1"/><axis xyz="0 1 0"/>
    <limit lower="0.5" upper="1" effort="10" velocity="1"/></joint>
  <link name="tip"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>)";
  UrdfOptions options;
  options.pose_ground_root = Transform(about({0, 0, 1}, 0.5), Vec3(1, 2, 0.3));
  auto r = load_text("welded", text, options);
  ASSERT_TRUE(r->model) << r->diag.format_all();
  EXPECT_EQ(r->model->root_link, "base");
  EXPECT_NE(r->model->link("base")->body, SimTK::GroundIndex);
  EXPECT_NEAR(r->model->total_mass_kg, 4, 1e-12);
  SimTK::State state = r->system.realizeTopology();
  r->system.realize(state, SimTK::Stage::Position);
  const SimTK::MobilizedBody& base = r->matter.getMobilizedBody(r->model->link("base")->body);
  EXPECT_NEAR((base.getBodyOriginLocation(state) - Vec3(1, 2, 0.3)).norm(), 0, 1e-12);
  // The joint starts inside its limits [0.5, 1].
  const SimTK::MobilizedBody& tip = r->matter.getMobilizedBody(r->model->joints[0].body);
  EXPECT_NEAR(tip.getOneQ(state, SimTK::MobilizerQIndex(0)), 0.5, 1e-12);
}

TEST(HandWritten, MasslessLinksFixedToTheGroundAreAccepted) {
  const char* const text = R"(<robot name="r">
  <link name="world"/>
  <joint name="to_stand" type="fixed"><parent link="world"/><child link="stand"/><origin xyz="0 0 1"/></joint>
  <link name="stand"/>
  <joint name="j" type="continuous"><parent link="stand"/><child link="wheel"/><axis xyz="0 0 1"/></joint>
  <link name="wheel"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial></link>
  <joint name="tag_mount" type="fixed"><parent link="wheel"/><child link="tag"/><origin xyz="0.1 0 0"/></joint>
  <link name="tag"/>
</robot>)";
  auto r = load_text("massless_ok", text);
  ASSERT_TRUE(r->model) << r->diag.format_all();
  EXPECT_EQ(r->model->link("stand")->body, SimTK::GroundIndex);
  EXPECT_NEAR(r->model->link("stand")->pose_body_link.p()[2], 1, 1e-12);
  EXPECT_EQ(r->model->link("tag")->body, r->model->link("wheel")->body);
}

TEST(HandWritten, SkewAxesFloatingAndPlanarJoints) {
  const char* const text = R"(<robot name="r">
  <link name="world"/>
  <joint name="skew_pin" type="revolute"><parent link="world"/><child link="a"/><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.1"/>
    <axis xyz="1 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="skew_slider" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 -0.6 0.8"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="b"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="float" type="floating"><parent link="world"/><child link="c"/><origin xyz="1 0 0"/></joint>
  <link name="c"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="plane" type="planar"><parent link="world"/><child link="d"/><origin xyz="0 0 2"/><axis xyz="0 0 1"/></joint>
  <link name="d"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>)";
  auto r = load_text("skew", text);
  ASSERT_TRUE(r->model) << r->diag.format_all();
  const RobotModel& m = *r->model;
  EXPECT_EQ(m.joint("float")->type, Joint::Type::Floating);
  EXPECT_EQ(m.joint("float")->nq, 7);
  EXPECT_EQ(m.joint("float")->nu, 6);
  EXPECT_EQ(m.joint("plane")->nq, 3);
  SimTK::State state = r->system.realizeTopology();
  const double pin_q = 0.7, slider_q = 0.25;
  r->matter.getMobilizedBody(m.joint("skew_pin")->body).setOneQ(state, SimTK::MobilizerQIndex(0), pin_q);
  r->matter.getMobilizedBody(m.joint("skew_slider")->body).setOneQ(state, SimTK::MobilizerQIndex(0), slider_q);
  // Planar coordinates: rotation about the axis, then x and y of the joint frame.
  const SimTK::MobilizedBody& plane = r->matter.getMobilizedBody(m.joint("plane")->body);
  plane.setOneQ(state, SimTK::MobilizerQIndex(0), 0.5);
  plane.setOneQ(state, SimTK::MobilizerQIndex(1), 1.0);
  plane.setOneQ(state, SimTK::MobilizerQIndex(2), -2.0);
  r->system.realize(state, SimTK::Stage::Position);

  // URDF rpy: fixed-axis roll about x, pitch about y, yaw about z, i.e. R = Rz(yaw) Ry(pitch) Rx(roll).
  const Rotation rpy = about({0, 0, 1}, 0.1) * about({0, 1, 0}, -0.2) * about({1, 0, 0}, 0.3);
  const Transform expected_a = Transform(rpy, Vec3(0.1, 0.2, 0.3)) * Transform(about({1, 1, 0}, pin_q));
  const Transform expected_b = expected_a * Transform(Vec3(0, 0, 0.5) + slider_q * Vec3(0, -0.6, 0.8));
  const Transform a = r->matter.getMobilizedBody(m.link("a")->body).getBodyTransform(state);
  const Transform b = r->matter.getMobilizedBody(m.link("b")->body).getBodyTransform(state);
  EXPECT_NEAR((a.p() - expected_a.p()).norm(), 0, 1e-12);
  EXPECT_NEAR((~a.R() * expected_a.R()).convertRotationToAngleAxis()[0], 0, 1e-9);
  EXPECT_NEAR((b.p() - expected_b.p()).norm(), 0, 1e-12);
  EXPECT_NEAR((~b.R() * expected_b.R()).convertRotationToAngleAxis()[0], 0, 1e-9);
  const Transform d = plane.getBodyTransform(state);
  EXPECT_NEAR((d.p() - Vec3(1.0, -2.0, 2)).norm(), 0, 1e-12);
  EXPECT_NEAR((~d.R() * about({0, 0, 1}, 0.5)).convertRotationToAngleAxis()[0], 0, 1e-9);
  const Transform c = r->matter.getMobilizedBody(m.link("c")->body).getBodyTransform(state);
  EXPECT_NEAR((c.p() - Vec3(1, 0, 0)).norm(), 0, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Bad files: refused, with the element named and the file in the location, no crash.

struct BadCase {
  std::string name, text;
  std::vector<std::string> expected;  // substrings of the formatted errors
  bool has_line = true;
};

void expect_refused(const BadCase& c) {
  const std::string path = write_temp(c.name, c.text);
  auto r = load(path);
  std::remove(path.c_str());
  EXPECT_FALSE(r->model) << c.name;
  ASSERT_TRUE(r->diag.has_errors()) << c.name;
  const std::string all = r->diag.format_all(false);
  for (const std::string& e : c.expected) EXPECT_NE(all.find(e), std::string::npos) << c.name << ": " << all;
  const reasoner::Diagnostic& first = r->diag.all().front();
  ASSERT_NE(first.location.file, nullptr) << c.name;
  EXPECT_EQ(*first.location.file, path) << c.name;
  if (c.has_line) {
    EXPECT_GT(first.location.line, 0u) << c.name << ": " << all;
  }
  // Nothing was added to the system.
  EXPECT_EQ(r->matter.getNumBodies(), 1) << c.name;
}

const char* const kHead = R"(<?xml version="1.0"?>
<robot name="bad">
  <link name="world"/>
)";
const char* const kMassive =
    R"(<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>)";

std::string massive_link(const std::string& name) { return "  <link name=\"" + name + "\">" + kMassive + "</link>\n"; }
std::string joint(const std::string& name, const std::string& type, const std::string& parent,
                  const std::string& child) {
  return "  <joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" +
         child + "\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n";
}

TEST(BadFiles, MissingParent) {
  expect_refused({"missing_parent",
                  std::string(kHead) + massive_link("a") + joint("j_a", "revolute", "world", "a") + massive_link("b") +
                      joint("j_b", "revolute", "ghost", "b") + "</robot>\n",
                  {"joint 'j_b'", "parent link 'ghost' is not defined"}});
}

TEST(BadFiles, MissingChildElement) {
  expect_refused({"missing_child",
                  std::string(kHead) + massive_link("a") +
                      "  <joint name=\"j_a\" type=\"fixed\"><parent link=\"world\"/></joint>\n</robot>\n",
                  {"joint 'j_a' has no child link"}});
}

TEST(BadFiles, KinematicLoop) {
  // world -> a, and b -> c -> d -> b: a loop off the tree.
  expect_refused({"loop",
                  std::string(kHead) + massive_link("a") + massive_link("b") + massive_link("c") + massive_link("d") +
                      joint("j_a", "revolute", "world", "a") + joint("j_bc", "revolute", "b", "c") +
                      joint("j_cd", "revolute", "c", "d") + joint("j_db", "revolute", "d", "b") + "</robot>\n",
                  {"kinematic loop", "j_bc", "j_cd", "j_db"}});
}

TEST(BadFiles, ClosedChain) {
  // b hangs from both a and world.
  expect_refused({"closed_chain",
                  std::string(kHead) + massive_link("a") + massive_link("b") + joint("j_a", "revolute", "world", "a") +
                      joint("j_ab", "revolute", "a", "b") + joint("j_wb", "revolute", "world", "b") + "</robot>\n",
                  {"kinematic loop", "link 'b'", "'j_ab'", "'j_wb'"}});
}

TEST(BadFiles, MeshGeometry) {
  expect_refused({"mesh",
                  std::string(kHead) + "  <link name=\"a\">" + kMassive +
                      "<visual><geometry><mesh filename=\"package://arm/a.stl\"/></geometry></visual></link>\n" +
                      joint("j_a", "revolute", "world", "a") + "</robot>\n",
                  {"link 'a'", "unsupported visual geometry <mesh>"}});
}

TEST(BadFiles, MasslessMovingLink) {
  expect_refused({"massless",
                  std::string(kHead) + "  <link name=\"a\"/>\n" + joint("j_a", "revolute", "world", "a") +
                      "  <link name=\"a_tip\"/>\n" +
                      "  <joint name=\"j_tip\" type=\"fixed\"><parent link=\"a\"/>"
                      "<child link=\"a_tip\"/></joint>\n</robot>\n",
                  {"link 'a' has no mass", "joint 'j_a'", "a_tip"}});
}

TEST(BadFiles, InertiaNotPositiveDefinite) {
  expect_refused({"not_positive",
                  std::string(kHead) +
                      "  <link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0.02\" ixz=\"0\" "
                      "iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\n" +
                      joint("j_a", "revolute", "world", "a") + "</robot>\n",
                  {"link 'a'", "not positive definite"}});
}

TEST(BadFiles, InertiaTriangleInequality) {
  expect_refused({"triangle",
                  std::string(kHead) +
                      "  <link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"0.1\" ixy=\"0\" ixz=\"0\" "
                      "iyy=\"0.1\" iyz=\"0\" izz=\"0.5\"/></inertial></link>\n" +
                      joint("j_a", "revolute", "world", "a") + "</robot>\n",
                  {"link 'a'", "triangle inequality"}});
}

TEST(BadFiles, NegativeMass) {
  expect_refused({"negative_mass",
                  std::string(kHead) +
                      "  <link name=\"a\"><inertial><mass value=\"-1\"/><inertia ixx=\"0.1\" ixy=\"0\" ixz=\"0\" "
                      "iyy=\"0.1\" iyz=\"0\" izz=\"0.1\"/></inertial></link>\n" +
                      joint("j_a", "revolute", "world", "a") + "</robot>\n",
                  {"link 'a'", "negative mass"}});
}

TEST(BadFiles, UnknownJointType) {
  expect_refused({"ball",
                  std::string(kHead) + massive_link("a") + joint("j_a", "ball", "world", "a") + "</robot>\n",
                  {"joint 'j_a'", "unsupported joint type 'ball'"}});
}

TEST(BadFiles, DuplicateNames) {
  expect_refused({"duplicate",
                  std::string(kHead) + massive_link("a") + massive_link("a") + joint("j_a", "revolute", "world", "a") +
                      "</robot>\n",
                  {"link 'a' is defined twice"}});
}

TEST(BadFiles, TwoRoots) {
  expect_refused({"two_roots",
                  std::string(kHead) + massive_link("a") + "</robot>\n",
                  {"link 'a' is not attached to the tree of root link 'world'"}});
}

TEST(BadFiles, LimitsReversed) {
  expect_refused({"reversed",
                  std::string(kHead) + massive_link("a") +
                      "  <joint name=\"j_a\" type=\"prismatic\"><parent link=\"world\"/><child link=\"a\"/>"
                      "<axis xyz=\"1 0 0\"/><limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/></joint>\n"
                      "</robot>\n",
                  {"joint 'j_a'", "lower limit"}});
}

TEST(BadFiles, BadNumber) {
  // A value urdfdom itself refuses: its message is passed on, located at the joint.
  expect_refused({"bad_number",
                  std::string(kHead) + massive_link("a") +
                      "  <joint name=\"j_a\" type=\"revolute\"><parent link=\"world\"/><child link=\"a\"/>"
                      "<origin xyz=\"0 zero 0\"/><axis xyz=\"0 0 1\"/>"
                      "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n</robot>\n",
                  {"URDF:", "joint [j_a]", "[zero]"}});
}

TEST(BadFiles, UnparsableXml) {
  expect_refused({"unparsable",
                  std::string(kHead) + "  <link name=\"a\">\n  <joint name=\"j\"\n</robot>\n",
                  {"not well-formed XML"}});
}

TEST(BadFiles, NotARobot) {
  expect_refused({"not_robot", "<?xml version=\"1.0\"?>\n<world name=\"w\"/>\n", {"no <robot> root element"}});
}

TEST(BadFiles, EmptyFile) { expect_refused({"empty", "", {"not well-formed XML"}, /*has_line=*/false}); }

TEST(BadFiles, MissingFile) {
  reasoner::Diagnostics diag;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter(system);
  SimTK::GeneralForceSubsystem forces(system);
  const std::string path = ::testing::TempDir() + "restock_no_such_robot.urdf";
  EXPECT_FALSE(load_urdf(path, matter, forces, {}, diag));
  ASSERT_TRUE(diag.has_errors());
  EXPECT_NE(diag.format_all(false).find("cannot open robot file '" + path + "'"), std::string::npos)
      << diag.format_all(false);
}

}  // namespace
}  // namespace restock::simulator::model
