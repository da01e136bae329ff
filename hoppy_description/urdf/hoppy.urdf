<?xml version="1.0"?>
<!--
  HOPPY: boom-mounted, two-motor hopping leg (Ramos et al., "HOPPY: An Open-source Kit for
  Education with Dynamic Legged Robots"). The rigid-body data of ../shared/HOPPY_MODEL.md,
  section 1, lives here and only here; motor, gearbox, spring, encoder, contact and driver
  parameters live in ../config/hoppy.yaml.

  Frame convention. The spec writes each transform as T_i = [R_i, R_i*r_i]: the joint rotates
  first and the link offset r_i is applied in the rotated frame. Here every joint origin sits
  at the START of its spec transform, so
    - the offset of spec transform i is the <origin> of the NEXT joint (the toe offset is the
      fixed toe_joint), and
    - link i's inertial origin is its own offset plus the spec CoM r_i, in link i's frame:
        post   (0, 0, HB)  + r1     boom  (LB, DB, 0) + r2
        thigh  (0, 0, -LH) + r3     shank (0, 0, -L)  + r4,  L = sqrt(LK^2 + DK^2)
  Inertia tensors are about the CoM in link i's frame (no rotation), exactly as in the spec.
  HB = 0.1965, LB = 0.556, DB = 0.048, LH = 0.096, LK = 0.1545, DK = 0.052,
  L = 0.1630161034990102 (full double precision). Verified numerically by the crate's tests
  against the original simulator's model (tests/data/original_model_states.json) and by
  Pinocchio (tests/python/test_model_pinocchio.py).

  Limits. boom_yaw_joint turns freely around the post (the robot hops in circles), so its
  limits are a wide +-10000 rad (about 1600 turns) rather than a stop. The passive joints have
  effort 0. The effort and velocity of hip_joint and knee_joint are the torque bound and the
  no-load speed (bound / slope of the back-EMF row) of the torque-speed polygons in
  config/hoppy.yaml; URDF requires these attributes, and the test urdf_limits_match_params
  fails if they ever diverge from the YAML. The model library does not enforce limits.

  Visual and collision geometry: simple shapes sized from the lengths above.
-->
<robot name="hoppy">
  <material name="hoppy_grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="hoppy_dark"><color rgba="0.2 0.2 0.2 1"/></material>
  <material name="hoppy_blue"><color rgba="0.15 0.35 0.8 1"/></material>
  <material name="hoppy_orange"><color rgba="0.95 0.5 0.1 1"/></material>

  <!-- Fixed to the world: the stand of the gantry post. -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.02"/></geometry>
      <material name="hoppy_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.02"/></geometry>
    </collision>
  </link>

  <!-- q1: gantry rotation about the vertical post. -->
  <joint name="boom_yaw_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="post_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-10000" upper="10000" effort="0" velocity="30"/>
  </joint>

  <!-- Link 1, M1: gantry post. CoM = (0, 0, HB) + r1. -->
  <link name="post_link">
    <inertial>
      <origin xyz="-0.0005666 0 0.13473489" rpy="0 0 0"/>
      <mass value="0.268"/>
      <inertia ixx="0.00115952" ixy="0" ixz="-0.00000703" iyy="0.00104649" iyz="0" izz="0.00030518"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.09825" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.1965"/></geometry>
      <material name="hoppy_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.09825" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.1965"/></geometry>
    </collision>
  </link>

  <!-- q2: boom pitch (positive lowers the hip). -->
  <joint name="boom_pitch_joint" type="revolute">
    <origin xyz="0 0 0.1965" rpy="0 0 0"/>
    <parent link="post_link"/>
    <child link="boom_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.35" effort="0" velocity="30"/>
  </joint>

  <!-- Link 2, M2: boom and hip base. CoM = (LB, DB, 0) + r2. -->
  <link name="boom_link">
    <inertial>
      <origin xyz="0.0540417 0.01121637 0.00001342" rpy="0 0 0"/>
      <mass value="2.365"/>
      <inertia ixx="0.00270252" ixy="0.01161483" ixz="-0.00006434" iyy="0.30208952" iyz="-0.00000838" izz="0.30305924"/>
    </inertial>
    <!-- boom: from the post to the hip, along x -->
    <visual>
      <origin xyz="0.278 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="0.556"/></geometry>
      <material name="hoppy_grey"/>
    </visual>
    <!-- hip base: motor housing spanning the boom-to-hip offset DB -->
    <visual>
      <origin xyz="0.556 0.024 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.048 0.05"/></geometry>
      <material name="hoppy_dark"/>
    </visual>
    <collision>
      <origin xyz="0.278 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="0.556"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.556 0.024 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.048 0.05"/></geometry>
    </collision>
  </link>

  <!-- q3: hip (hip motor). -->
  <joint name="hip_joint" type="revolute">
    <origin xyz="0.556 0.048 0" rpy="0 0 0"/>
    <parent link="boom_link"/>
    <child link="thigh_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="2.5" effort="4.3578" velocity="23.979870596693026"/>
  </joint>

  <!-- Link 3, M3: thigh. CoM = (0, 0, -LH) + r3. -->
  <link name="thigh_link">
    <inertial>
      <origin xyz="0.04825821 0.00027269 -0.01891299" rpy="0 0 0"/>
      <mass value="0.656"/>
      <inertia ixx="0.00082110" ixy="-0.00002821" ixz="0.00058518" iyy="0.00235762" iyz="-0.00001795" izz="0.00168340"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.048" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.096"/></geometry>
      <material name="hoppy_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.048" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.096"/></geometry>
    </collision>
  </link>

  <!-- q4: knee (knee motor through the belt). -->
  <joint name="knee_joint" type="revolute">
    <origin xyz="0 0 -0.096" rpy="0 0 0"/>
    <parent link="thigh_link"/>
    <child link="shank_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="0.0" effort="4.6656" velocity="22.404015056461734"/>
  </joint>

  <!-- Link 4, M4: shank (spec frame "toe"). CoM = (0, 0, -L) + r4. -->
  <link name="shank_link">
    <inertial>
      <origin xyz="0.00207136 0.02086667 -0.0179010934990102" rpy="0 0 0"/>
      <mass value="0.149"/>
      <inertia ixx="0.00039424" ixy="-0.00000379" ixz="-0.00000066" iyy="0.00032191" iyz="0.00003269" izz="0.00010442"/>
    </inertial>
    <!-- straight line from the knee to the toe, length L -->
    <visual>
      <origin xyz="0 0 -0.0815080517495051" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.1630161034990102"/></geometry>
      <material name="hoppy_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0815080517495051" rpy="0 0 0"/>
      <geometry><cylinder radius="0.008" length="0.1630161034990102"/></geometry>
    </collision>
  </link>

  <!-- The foot contact point: the end of T3toe. -->
  <joint name="toe_joint" type="fixed">
    <origin xyz="0 0 -0.1630161034990102" rpy="0 0 0"/>
    <parent link="shank_link"/>
    <child link="toe_link"/>
  </joint>

  <!-- Massless frame at the contact point; the foot sphere sits just above it. -->
  <link name="toe_link">
    <visual>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="hoppy_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
    </collision>
  </link>
</robot>
