<?xml version="1.0"?>
<!--
  restock mobile manipulator: a holonomic base (planar joint: x, y, yaw), a 6-joint arm with a
  spherical wrist, a two-finger parallel gripper behind a wrist force-torque frame, and a pan/tilt
  head for the camera. Flat URDF (no xacro), primitive geometry only.

  Frames: every link frame has x forward, y left, z up when all joints are at zero. At zero the
  arm stands straight up (a candle) and the gripper points up.
  Inertias are those of the link's primitive shape with uniform density, about the centre of
  mass, in the link axes; masses are chosen, then the moments computed from the shapes.

  Arm geometry (base frame, metres): arm_joint_1 at (0.15, 0, 0.35) on the base top, shoulder
  (arm_joint_2) at z = 0.75, upper arm 0.55, forearm 0.55 from elbow to wrist pitch (arm_joint_4
  rolls the forearm 0.25 from the elbow), wrist pitch to TCP 0.24 (0.08 to the tool roll, 0.04
  flange, 0.02 force sensor, 0.10 palm face to TCP). Reach of the wrist pitch axis from the
  shoulder axis: 1.10 m. Top-down (TCP z down, any yaw) the TCP reaches 1.22 m ahead of the base
  centre at z 0.75 and 1.14 m at z 0.97; a table 0.45-0.85 m ahead, 0.8 m wide, top at 0.72 m is
  inside that with margin (tests/simulator/kinematics_test.cpp checks the whole top and 4 cm beyond).
  Home (simulator/model/kinematics.h, arm_home_q): TCP at (0.217, 0, 0.954) in base_link, pointing down.
-->
<robot name="restock_mobile_manipulator">

  <material name="base_grey"><color rgba="0.25 0.27 0.30 1"/></material>
  <material name="arm_orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="sensor_blue"><color rgba="0.20 0.40 0.80 1"/></material>
  <material name="gripper_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="finger_black"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="head_white"><color rgba="0.90 0.90 0.92 1"/></material>

  <!-- The ground. The base's planar joint moves in its x-y plane. -->
  <link name="world"/>

  <!-- Frame on the floor at the base centre, x forward. A box; the mast is merged into it. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <mass value="40"/>
      <inertia ixx="1.24167" ixy="0" ixz="0" iyy="1.24167" iyz="0" izz="1.66667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><box size="0.5 0.5 0.35"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.175" rpy="0 0 0"/>
      <geometry><box size="0.5 0.5 0.35"/></geometry>
    </collision>
  </link>

  <!-- Holonomic base: coordinates (yaw about z, x, y) of base_link in world. -->
  <joint name="base_joint" type="planar">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <!-- Arm yaw at the mount on the base top, near the front. -->
  <joint name="arm_joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="arm_link_1"/>
    <origin xyz="0.15 0 0.35" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="150" velocity="2"/>
  </joint>

  <!-- Column from the mount to the shoulder. -->
  <link name="arm_link_1">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0569333" ixy="0" ixz="0" iyy="0.0569333" iyz="0" izz="0.0072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.4"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.4"/></geometry>
    </collision>
  </link>

  <!-- Shoulder pitch (z = 0.75 above the floor); positive tilts the arm forward. -->
  <joint name="arm_joint_2" type="revolute">
    <parent link="arm_link_1"/>
    <child link="arm_link_2"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="150" velocity="2"/>
  </joint>

  <!-- Upper arm. -->
  <link name="arm_link_2">
    <inertial>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.0904167" ixy="0" ixz="0" iyy="0.0904167" iyz="0" izz="0.004375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.55"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.55"/></geometry>
    </collision>
  </link>

  <!-- Elbow pitch. -->
  <joint name="arm_joint_3" type="revolute">
    <parent link="arm_link_2"/>
    <child link="arm_link_3"/>
    <origin xyz="0 0 0.55" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" effort="80" velocity="2"/>
  </joint>

  <!-- Forearm, elbow to wrist roll. -->
  <link name="arm_link_3">
    <inertial>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0114292" ixy="0" ixz="0" iyy="0.0114292" iyz="0" izz="0.002025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.25"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.25"/></geometry>
    </collision>
  </link>

  <!-- Wrist roll about the forearm axis. -->
  <joint name="arm_joint_4" type="revolute">
    <parent link="arm_link_3"/>
    <child link="arm_link_4"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="30" velocity="3"/>
  </joint>

  <!-- Forearm, wrist roll to wrist pitch. -->
  <link name="arm_link_4">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.01422" ixy="0" ixz="0" iyy="0.01422" iyz="0" izz="0.00144"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
      <material name="arm_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </collision>
  </link>

  <!-- Wrist pitch: points the gripper straight down in a top-down grasp. -->
  <joint name="arm_joint_5" type="revolute">
    <parent link="arm_link_4"/>
    <child link="arm_link_5"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="30" velocity="3"/>
  </joint>

  <!-- Wrist housing. -->
  <link name="arm_link_5">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00112" ixy="0" ixz="0" iyy="0.00112" iyz="0" izz="0.00096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
    </collision>
  </link>

  <!-- Tool roll about the gripper axis: the gripper's yaw about the vertical when pointing down. -->
  <!-- Two turns of range so any yaw is reachable from any start. -->
  <joint name="arm_joint_6" type="revolute">
    <parent link="arm_link_5"/>
    <child link="arm_link_6"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="15" velocity="3"/>
  </joint>

  <!-- Tool flange. -->
  <link name="arm_link_6">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.000439583" ixy="0" ixz="0" iyy="0.000439583" iyz="0" izz="0.0006125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.04"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.04"/></geometry>
    </collision>
  </link>

  <!-- The wrist force-torque sensor frame: the measured wrench is that of the gripper on this frame. -->
  <joint name="wrist_ft_joint" type="fixed">
    <parent link="arm_link_6"/>
    <child link="wrist_ft_link"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>

  <!-- Force-torque sensor disc; its frame is the sensing frame (the flange face). -->
  <link name="wrist_ft_link">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="6.79167e-05" ixy="0" ixz="0" iyy="6.79167e-05" iyz="0" izz="0.0001225"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="sensor_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
    </collision>
  </link>

  <joint name="gripper_joint" type="fixed">
    <parent link="wrist_ft_link"/>
    <child link="gripper_link"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>

  <!-- Palm; frame on its mounting face, z out of the gripper, fingers move along y. -->
  <link name="gripper_link">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00106" ixy="0" ixz="0" iyy="0.00026" iyz="0" izz="0.00116"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.14 0.04"/></geometry>
      <material name="gripper_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.06 0.14 0.04"/></geometry>
    </collision>
  </link>

  <!-- Fingers: q = 0 closed (inner faces touching at the TCP plane y = 0), q = 0.05 each is 10 cm open; -->
  <!-- a 6 cm cube is held at q = 0.03. Frames on the palm face at the finger's inner face. -->
  <joint name="finger_left_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="finger_left_link"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="40" velocity="0.1"/>
  </joint>

  <link name="finger_left_link">
    <inertial>
      <origin xyz="0 0.0075 0.04" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="5.52083e-05" ixy="0" ixz="0" iyy="5.66667e-05" iyz="0" izz="5.20833e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0075 0.04" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.08"/></geometry>
      <material name="finger_black"/>
    </visual>
    <collision>
      <origin xyz="0 0.0075 0.04" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.08"/></geometry>
    </collision>
  </link>

  <joint name="finger_right_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="finger_right_link"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="40" velocity="0.1"/>
  </joint>

  <link name="finger_right_link">
    <inertial>
      <origin xyz="0 -0.0075 0.04" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="5.52083e-05" ixy="0" ixz="0" iyy="5.66667e-05" iyz="0" izz="5.20833e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0075 0.04" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.08"/></geometry>
      <material name="finger_black"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0075 0.04" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.08"/></geometry>
    </collision>
  </link>

  <!-- Tool centre point between the finger pads, 2 cm above the fingertips (a held 6 cm cube's centre): -->
  <!-- z out of the gripper (down in a top-down grasp), y the fingers' closing direction. -->
  <joint name="gripper_tcp_joint" type="fixed">
    <parent link="gripper_link"/>
    <child link="gripper_tcp"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>

  <link name="gripper_tcp"/>

  <!-- Mast at the rear left of the base top, clear of the arm's plane at arm_joint_1 = 0. -->
  <joint name="head_mast_joint" type="fixed">
    <parent link="base_link"/>
    <child link="head_mast_link"/>
    <origin xyz="-0.15 0.18 0.35" rpy="0 0 0"/>
  </joint>

  <!-- Mast. -->
  <link name="head_mast_link">
    <inertial>
      <origin xyz="0 0 0.425" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.120729" ixy="0" ixz="0" iyy="0.120729" iyz="0" izz="0.000625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.85"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.85"/></geometry>
    </collision>
  </link>

  <!-- Head pan about z. -->
  <joint name="head_pan_joint" type="revolute">
    <parent link="head_mast_link"/>
    <child link="head_pan_link"/>
    <origin xyz="0 0 0.85" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="10" velocity="2"/>
  </joint>

  <!-- Pan stage. -->
  <link name="head_pan_link">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000243333" ixy="0" ixz="0" iyy="0.000243333" iyz="0" izz="0.00032"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
    </collision>
  </link>

  <!-- Head tilt about y; positive looks down. -->
  <joint name="head_tilt_joint" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="1.3" effort="10" velocity="2"/>
  </joint>

  <!-- Camera housing, frame on the tilt axis, reaching 8 cm forward of it. The axis stands 7 cm -->
  <!-- above the pan stage and the lens 8 cm ahead of the axis, so that looking down at a table -->
  <!-- top in front of the robot (up to 60 degrees below the horizontal) the pan stage stays out of -->
  <!-- the image. -->
  <link name="head_tilt_link">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00146" ixy="0" ixz="0" iyy="0.00068" iyz="0" izz="0.00178"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.10 0.16 0.06"/></geometry>
      <material name="head_white"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.10 0.16 0.06"/></geometry>
    </collision>
  </link>

  <!-- Camera frame on the housing's front face: x along the optical axis (viewing direction), y left, -->
  <!-- z up in the image (not the ROS optical convention z forward, x right, y down). -->
  <joint name="camera_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="camera_link"/>
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
  </joint>

  <link name="camera_link"/>

</robot>
