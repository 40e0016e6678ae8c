<?xml version="1.0"?>
<!--
  ARX L5 arm, written for copre from published numbers (not copied from any file):
  * joint origins, axes and link inertials: real-stanford/arx5-sdk `models/L5.urdf` (commit 79240ef),
    as tabulated in copre's robots.md §1.7(a). This is the model the arx5-sdk uses for gravity compensation.
  * joint limits: arx5-sdk `include/app/config.h` RobotConfig for the L5 (commit 79240ef), robots.md §1.2:
    joint_pos_min/max, joint_vel_max (5, 5, 5.5, 5.5, 5, 5) and joint_torque_max (30, 40, 30, 15, 10, 10).
    The URDF's own ±10 rad / 100 N·m / 1000 rad/s placeholders are not used.
  * eef_link: 0.155 m along link6 x (arx5-sdk L5.urdf after commit d8e7d16).
  * collision geometry: copre's own estimate, no source gives it. Joints 1-3 use DM-J4340 motors and
    joints 4-6 DM-J4310 (about 56 mm across, modelled as cylinders of radius 0.028-0.030 m); the arm
    tubes are aluminium sections about 0.04-0.045 m across, placed between the joint axes; the gripper
    housing is about 0.09 m wide with two jaws (DM-J4310 driven, 0.088 m stroke) modelled half open,
    jaws opening along link6 y. At q = 0 the arm is folded: upper arm pointing back, forearm on top of it.
-->
<robot name="arx_l5">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.00013359 6.672E-05 0.031672" rpy="0 0 0"/>
      <mass value="0.42272"/>
      <inertia ixx="0.00060728" ixy="3.437e-7" ixz="9.790e-7" iyy="0.00060832" iyz="-1.696e-6" izz="1.917e-4"/>
    </inertial>
    <!-- base housing with the joint-1 motor -->
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.056"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.005056 -0.0078534 0.020887" rpy="0 0 0"/>
      <mass value="0.09728"/>
      <inertia ixx="0.00011" ixy="-0.00001" ixz="0.00001" iyy="0.00005" iyz="-0.00001" izz="0.00010"/>
    </inertial>
    <!-- turntable bracket -->
    <collision>
      <origin xyz="0.01 0 0.008" rpy="0 0 0"/>
      <geometry><box size="0.06 0.07 0.016"/></geometry>
    </collision>
    <!-- joint-2 motor (DM-J4340), axis along y -->
    <collision>
      <origin xyz="0.02 0 0.047" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.03" length="0.07"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="-0.12983 -0.00073729 -1.2236E-05" rpy="0 0 0"/>
      <mass value="1.1477"/>
      <inertia ixx="0.00057063" ixy="0.00011251" ixz="0.00001979" iyy="0.03669927" iyz="1.203e-8" izz="0.03683489"/>
    </inertial>
    <!-- upper-arm tube between the joint-2 and joint-3 motors -->
    <collision>
      <origin xyz="-0.132 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.045 0.045"/></geometry>
    </collision>
    <!-- joint-3 motor (DM-J4340) at the elbow, axis along y -->
    <collision>
      <origin xyz="-0.264 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.03" length="0.06"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.15404 5.5044E-07 -0.054689" rpy="0 0 0"/>
      <mass value="0.66"/>
      <inertia ixx="0.00178249" ixy="-0.00003986" ixz="0.00571" iyy="0.02486615" iyz="1.346e-5" izz="0.02329476"/>
    </inertial>
    <!-- elbow riser from the joint-3 axis to the forearm tube -->
    <collision>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.04 0.045 0.05"/></geometry>
    </collision>
    <!-- forearm tube, 0.06 m off the elbow axis -->
    <collision>
      <origin xyz="0.125 0 -0.06" rpy="0 0 0"/>
      <geometry><box size="0.17 0.04 0.04"/></geometry>
    </collision>
    <!-- joint-4 motor (DM-J4310), axis along y -->
    <collision>
      <origin xyz="0.245 0 -0.06" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.028" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.040231 0.0039307 -0.035335" rpy="0 0 0"/>
      <mass value="0.11714"/>
      <inertia ixx="0.00017832" ixy="0.00001697" ixz="0.0000776" iyy="0.00021182" iyz="-0.00001779" izz="0.00011328"/>
    </inertial>
    <!-- wrist bracket from the joint-4 axis to the joint-5 motor -->
    <collision>
      <origin xyz="0.045 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.04 0.045 0.04"/></geometry>
    </collision>
    <!-- joint-5 motor (DM-J4310), axis along z -->
    <collision>
      <origin xyz="0.06775 -5E-05 -0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.028" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.0036004 -1.5445E-05 0.055255" rpy="0 0 0"/>
      <mass value="0.6353"/>
      <inertia ixx="0.00254972" ixy="2.600e-7" ixz="-0.00021534" iyy="0.00255018" iyz="-5.980e-7" izz="0.00026961"/>
    </inertial>
    <!-- wrist body carrying the joint-6 motor (DM-J4310, axis along x) -->
    <collision>
      <origin xyz="0.005 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.05"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.005 0 0.0865" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.028" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.050676 -4.9137E-05 5.123E-05" rpy="0 0 0"/>
      <mass value="0.581000"/>
      <inertia ixx="0.00029" ixy="0.00000" ixz="0.00000" iyy="0.00028" iyz="-0.00001" izz="0.00045"/>
    </inertial>
    <!-- gripper housing with the gripper motor -->
    <collision>
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <geometry><box size="0.09 0.09 0.05"/></geometry>
    </collision>
    <!-- two jaws, half open (jaw centres 0.06 m apart) -->
    <collision>
      <origin xyz="0.13 0.03 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.012 0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.13 -0.03 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.012 0.03"/></geometry>
    </collision>
  </link>
  <link name="eef_link"/>

  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.0565" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="2.618" effort="30" velocity="5.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <origin xyz="0.02 0 0.047" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="3.50" effort="40" velocity="5.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <origin xyz="-0.264 0 0" rpy="3.1416 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="3.20" effort="30" velocity="5.5"/>
  </joint>
  <joint name="joint4" type="revolute">
    <origin xyz="0.245 0 -0.06" rpy="0 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.55" effort="15" velocity="5.5"/>
  </joint>
  <joint name="joint5" type="revolute">
    <origin xyz="0.06775 -5E-05 -0.0865" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="10" velocity="5.0"/>
  </joint>
  <joint name="joint6" type="revolute">
    <origin xyz="0.02895 0 0.0865" rpy="3.1416 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="5.0"/>
  </joint>
  <joint name="gripper_fixed_joint" type="fixed">
    <origin xyz="0.155 0 0" rpy="0 0 0"/>
    <parent link="link6"/>
    <child link="eef_link"/>
  </joint>
</robot>
