<?xml version="1.0"?>
<!--
  Kinova MICO v1, 6 DOF, non-spherical (60 degree) wrist, 2-finger KG-2 gripper (kinova-ros type
  m1n6s200), written for refground from the published kinematics gathered in
  reference/mico.md. Links are simple shapes (cylinders and boxes), not Kinova's meshes.

  Sources (all through reference/mico.md):
    KR   = Kinovarobotics/kinova-ros noetic-devel 924781d3dfe2: m1n6s200.xacro (joint origins,
           axes, limits), kinova_common.xacro and kinova_finger_set.xacro (fingers),
           kinova_inertial.xacro (masses, centres of mass).
    MESH = bounding boxes of KR's STL meshes (reference/mico.md §2 "Mesh envelope sizes"),
           used to size the primitives.
  Every moving joint turns about its local z axis (reference/mico.md §0). The URDF joint angle
  in rad equals the real actuator angle in degrees times pi/180 (reference/mico.md §0).
  Inertia diagonals are those derived from KR's cylinder models (reference/mico.md §2 table).
-->
<robot name="m1n6s200">
  <material name="carbon">
    <color rgba="0.12 0.12 0.13 1.0"/>
  </material>
  <material name="ring">
    <color rgba="0.55 0.56 0.60 1.0"/>
  </material>
  <material name="finger">
    <color rgba="0.25 0.25 0.27 1.0"/>
  </material>

  <!-- Base: MESH cylinder r 0.041, z 0 -> 0.1568; KR mass 0.46784 kg, COM z 0.1255. -->
  <link name="m1n6s200_link_base">
    <inertial>
      <origin xyz="0 0 0.1255" rpy="0 0 0"/>
      <mass value="0.46784"/>
      <inertia ixx="9.51e-4" ixy="0" ixz="0" iyy="9.51e-4" iyz="0" izz="3.74e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0784" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041" length="0.1568"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0784" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041" length="0.1568"/></geometry>
    </collision>
  </link>

  <!-- Shoulder: MESH cylinder r 0.041, local z -0.160 -> 0; KR mass 0.7477 kg, COM (0 -0.002 -0.0605).
       The ring (MESH big ring, diameter 0.089 x 0.023) sits at the joint. -->
  <link name="m1n6s200_link_1">
    <inertial>
      <origin xyz="0 -0.002 -0.0605" rpy="0 0 0"/>
      <mass value="0.7477"/>
      <inertia ixx="1.52e-3" ixy="0" ixz="0" iyy="1.52e-3" iyz="0" izz="5.98e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041" length="0.16"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.0115" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0445" length="0.023"/></geometry>
      <material name="ring"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041" length="0.16"/></geometry>
    </collision>
  </link>

  <!-- Upper arm: MESH x +-0.041, y -0.331 -> 0.041, z -0.044 -> 0 (0.290 m between the J2 and J3
       axes, KR); KR mass 0.85968 kg, COM (0 -0.145 -0.0076). -->
  <link name="m1n6s200_link_2">
    <inertial>
      <origin xyz="0 -0.145 -0.0076" rpy="0 0 0"/>
      <mass value="0.85968"/>
      <inertia ixx="4.67e-3" ixy="0" ixz="0" iyy="3.87e-4" iyz="0" izz="4.67e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.145 -0.022" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.035" length="0.29"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.022" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0445" length="0.044"/></geometry>
      <material name="ring"/>
    </visual>
    <visual>
      <origin xyz="0 -0.29 -0.022" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041" length="0.044"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 -0.145 -0.022" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.035" length="0.33"/></geometry>
    </collision>
  </link>

  <!-- Forearm: MESH x +-0.041, y -0.041 -> 0.123, z -0.043 -> 0.023; KR mass 0.606 kg,
       COM (0 0.0463 -0.0065). -->
  <link name="m1n6s200_link_3">
    <inertial>
      <origin xyz="0 0.0463 -0.0065" rpy="0 0 0"/>
      <mass value="0.606"/>
      <inertia ixx="3.84e-4" ixy="0" ixz="0" iyy="1.21e-4" iyz="0" izz="3.84e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0.05 -0.0086" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.031" length="0.12"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0445" length="0.023"/></geometry>
      <material name="ring"/>
    </visual>
    <collision>
      <origin xyz="0 0.05 -0.0086" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.031" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- Wrist segments: MESH x +-0.0315, y -0.053 -> 0.0315, z -0.091 -> 0; the segment runs
       0.0741 m at 30 degrees from local -z (KR origin 0 -0.03703 -0.06414). KR mass 0.426367 kg,
       COM (0 -0.037 -0.0642). The small ring (MESH diameter 0.068 x 0.0195) is at the joint. -->
  <link name="m1n6s200_link_4">
    <inertial>
      <origin xyz="0 -0.037 -0.0642" rpy="0 0 0"/>
      <mass value="0.426367"/>
      <inertia ixx="7.7e-5" ixy="0" ixz="0" iyy="7.7e-5" iyz="0" izz="1.43e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0185 -0.032" rpy="-0.5235988 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.074"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.00975" rpy="0 0 0"/>
      <geometry><cylinder radius="0.034" length="0.0195"/></geometry>
      <material name="ring"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0185 -0.032" rpy="-0.5235988 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.074"/></geometry>
    </collision>
  </link>

  <link name="m1n6s200_link_5">
    <inertial>
      <origin xyz="0 -0.037 -0.0642" rpy="0 0 0"/>
      <mass value="0.426367"/>
      <inertia ixx="7.7e-5" ixy="0" ixz="0" iyy="7.7e-5" iyz="0" izz="1.43e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0185 -0.032" rpy="-0.5235988 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.074"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.00975" rpy="0 0 0"/>
      <geometry><cylinder radius="0.034" length="0.0195"/></geometry>
      <material name="ring"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0185 -0.032" rpy="-0.5235988 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.074"/></geometry>
    </collision>
  </link>

  <!-- Hand: MESH x +-0.0315, y +-0.054, z -0.120 -> 0: a wrist cylinder, then the palm box that
       carries the finger pivots (z -0.11482, y +-0.03095, KR finger_set). KR mass 0.78 kg,
       COM (0 0 -0.06). -->
  <link name="m1n6s200_link_6">
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.78"/>
      <inertia ixx="3.71e-4" ixy="0" ixz="0" iyy="3.71e-4" iyz="0" izz="6.24e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.075"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.00975" rpy="0 0 0"/>
      <geometry><cylinder radius="0.034" length="0.0195"/></geometry>
      <material name="ring"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.0975" rpy="0 0 0"/>
      <geometry><box size="0.063 0.108 0.045"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.075"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.0975" rpy="0 0 0"/>
      <geometry><box size="0.063 0.108 0.045"/></geometry>
    </collision>
  </link>

  <!-- Tool frame, no body: KR end_effector = link_6 + (0 0 -0.160), rpy (pi 0 pi/2); +z points
       out of the palm (approach), +x is the finger-opening direction (reference/mico.md §1). -->
  <link name="m1n6s200_end_effector">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>

  <!-- Fingers. Proximal phalanx: 0.0441 m between pivots (KR, GraspIt); MESH x -0.007 -> 0.051,
       y -0.021 -> 0.005, z +-0.0115. Distal phalanx: MESH x -0.0095 -> 0.044, y -0.015 -> 0.0055,
       z +-0.011. Local +y is the closing side (positive q closes, reference/mico.md §3).
       KR mass 0.01 kg each, COM (0.022 0 0). The pads are a little thicker than the mesh on
       the closing side so that they hold objects in simulation. -->
  <link name="m1n6s200_link_finger_1">
    <inertial>
      <origin xyz="0.022 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="7.9e-7" ixy="0" ixz="0" iyy="7.9e-7" iyz="0" izz="8e-8"/>
    </inertial>
    <visual>
      <origin xyz="0.022 -0.008 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.026 0.023"/></geometry>
      <material name="finger"/>
    </visual>
    <collision>
      <origin xyz="0.022 -0.008 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.026 0.023"/></geometry>
    </collision>
  </link>
  <link name="m1n6s200_link_finger_tip_1">
    <inertial>
      <origin xyz="0.022 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="7.9e-7" ixy="0" ixz="0" iyy="7.9e-7" iyz="0" izz="8e-8"/>
    </inertial>
    <visual>
      <origin xyz="0.0205 -0.0045 0" rpy="0 0 0"/>
      <geometry><box size="0.047 0.02 0.022"/></geometry>
      <material name="finger"/>
    </visual>
    <collision>
      <origin xyz="0.0205 -0.0045 0" rpy="0 0 0"/>
      <geometry><box size="0.047 0.02 0.022"/></geometry>
    </collision>
  </link>
  <link name="m1n6s200_link_finger_2">
    <inertial>
      <origin xyz="0.022 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="7.9e-7" ixy="0" ixz="0" iyy="7.9e-7" iyz="0" izz="8e-8"/>
    </inertial>
    <visual>
      <origin xyz="0.022 -0.008 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.026 0.023"/></geometry>
      <material name="finger"/>
    </visual>
    <collision>
      <origin xyz="0.022 -0.008 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.026 0.023"/></geometry>
    </collision>
  </link>
  <link name="m1n6s200_link_finger_tip_2">
    <inertial>
      <origin xyz="0.022 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="7.9e-7" ixy="0" ixz="0" iyy="7.9e-7" iyz="0" izz="8e-8"/>
    </inertial>
    <visual>
      <origin xyz="0.0205 -0.0045 0" rpy="0 0 0"/>
      <geometry><box size="0.047 0.02 0.022"/></geometry>
      <material name="finger"/>
    </visual>
    <collision>
      <origin xyz="0.0205 -0.0045 0" rpy="0 0 0"/>
      <geometry><box size="0.047 0.02 0.022"/></geometry>
    </collision>
  </link>

  <!-- Arm joints: origins and axes from KR m1n6s200.xacro (reference/mico.md §1 table); limits,
       velocities and efforts from KR (reference/mico.md §2): J2 50-310 deg, J3 35-325 deg,
       36 deg/s for J1-J3, 48 deg/s for J4-J6. KR declares J1, J4, J5, J6 continuous. -->
  <joint name="m1n6s200_joint_1" type="continuous">
    <parent link="m1n6s200_link_base"/>
    <child link="m1n6s200_link_1"/>
    <origin xyz="0 0 0.15675" rpy="0 3.14159265359 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.6283"/>
  </joint>
  <joint name="m1n6s200_joint_2" type="revolute">
    <parent link="m1n6s200_link_1"/>
    <child link="m1n6s200_link_2"/>
    <origin xyz="0 0.0016 -0.11875" rpy="-1.57079632679 0 3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.87266" upper="5.41052" effort="80" velocity="0.6283"/>
  </joint>
  <joint name="m1n6s200_joint_3" type="revolute">
    <parent link="m1n6s200_link_2"/>
    <child link="m1n6s200_link_3"/>
    <origin xyz="0 -0.290 0" rpy="0 3.14159265359 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.61087" upper="5.67232" effort="40" velocity="0.6283"/>
  </joint>
  <joint name="m1n6s200_joint_4" type="continuous">
    <parent link="m1n6s200_link_3"/>
    <child link="m1n6s200_link_4"/>
    <origin xyz="0 0.1231 -0.0086" rpy="-1.57079632679 0 3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.8378"/>
  </joint>
  <joint name="m1n6s200_joint_5" type="continuous">
    <parent link="m1n6s200_link_4"/>
    <child link="m1n6s200_link_5"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.0471975512 0 3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.8378"/>
  </joint>
  <joint name="m1n6s200_joint_6" type="continuous">
    <parent link="m1n6s200_link_5"/>
    <child link="m1n6s200_link_6"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.0471975512 0 3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.8378"/>
  </joint>
  <joint name="m1n6s200_joint_end_effector" type="fixed">
    <parent link="m1n6s200_link_6"/>
    <child link="m1n6s200_end_effector"/>
    <origin xyz="0 0 -0.1600" rpy="3.14159265359 0 1.57079632679"/>
  </joint>

  <!-- Finger joints: pivots in link_6 from KR kinova_finger_set.xacro (reference/mico.md §3),
       rpy (-pi/2, 0.649262, +-pi/2); distal joints at (0.044 -0.003 0) in the proximal frame
       (KR kinova_common.xacro). Limits proximal 0-1.51 rad, distal 0-2.0 rad, velocity 1 rad/s,
       effort 2 N m (KR 2019, reference/mico.md §2). -->
  <joint name="m1n6s200_joint_finger_1" type="revolute">
    <parent link="m1n6s200_link_6"/>
    <child link="m1n6s200_link_finger_1"/>
    <origin xyz="-0.0025 0.03095 -0.11482" rpy="-1.57079632679 0.649262 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.51" effort="2" velocity="1"/>
  </joint>
  <joint name="m1n6s200_joint_finger_tip_1" type="revolute">
    <parent link="m1n6s200_link_finger_1"/>
    <child link="m1n6s200_link_finger_tip_1"/>
    <origin xyz="0.044 -0.003 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2.0" effort="2" velocity="1"/>
  </joint>
  <joint name="m1n6s200_joint_finger_2" type="revolute">
    <parent link="m1n6s200_link_6"/>
    <child link="m1n6s200_link_finger_2"/>
    <origin xyz="-0.0025 -0.03095 -0.11482" rpy="-1.57079632679 0.649262 -1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.51" effort="2" velocity="1"/>
  </joint>
  <joint name="m1n6s200_joint_finger_tip_2" type="revolute">
    <parent link="m1n6s200_link_finger_2"/>
    <child link="m1n6s200_link_finger_tip_2"/>
    <origin xyz="0.044 -0.003 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2.0" effort="2" velocity="1"/>
  </joint>
</robot>
