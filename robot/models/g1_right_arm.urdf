<?xml version="1.0"?>
<!--
  Unitree G1 (rev 1.0, 4010 wrist motors, mode_machine 5) right arm, written for copre from published
  numbers (not copied from any file):
  * joint origins, axes, limits, efforts, velocities and link inertials of torso_link, the seven right-arm
    links and right_rubber_hand: unitreerobotics/unitree_ros `robots/g1_description/g1_29dof_rev_1_0.urdf`
    (commit d6f13aa), as tabulated in copre's robots.md §2.2.
  * The chain is rooted at torso_link (its mass is kept, but it is the fixed base). The waist joints are not
    part of this model: torso_link sits at (-0.0039635, 0, 0.044) from the pelvis when the waist is at zero,
    so with an upright pelvis gravity is (0, 0, -g) in the torso frame. torso_link's other fixed children
    (head, logo, IMU) and the left arm are left out.
  * collision geometry: copre's own estimate, no source gives it. Torso: a box 0.14 x 0.15 x 0.30 m (narrow
    enough that the shoulder pitch joint at y = -0.100 stays clear). Arm links: cylinders of radius
    0.025-0.03 m along the segments between the joint axes (upper arm and forearm about 0.06 m across).
    Rubber hand: a mitten about 0.10 m long, 0.07 m wide and 0.03 m thick.
  At q = 0 the upper arm hangs down and the forearm points forward.
-->
<robot name="g1_right_arm">
  <link name="torso_link">
    <inertial>
      <origin xyz="0.000931 0.000346 0.15082" rpy="0 0 0"/>
      <mass value="6.78"/>
      <inertia ixx="0.05905" ixy="3.3302E-05" ixz="-0.0017715" iyy="0.047014" iyz="-2.2399E-05" izz="0.025652"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry><box size="0.14 0.15 0.30"/></geometry>
    </collision>
  </link>
  <link name="right_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 -0.035892 -0.011628" rpy="0 0 0"/>
      <mass value="0.718"/>
      <inertia ixx="0.0004291" ixy="9.2E-06" ixz="6.4E-06" iyy="0.000453" iyz="-2.26E-05" izz="0.000423"/>
    </inertial>
    <!-- shoulder pitch motor housing, along the pitch axis (y) -->
    <collision>
      <origin xyz="0 -0.02 -0.005" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.03" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="right_shoulder_roll_link">
    <inertial>
      <origin xyz="-0.000227 -0.00727 -0.063243" rpy="0 0 0"/>
      <mass value="0.643"/>
      <inertia ixx="0.0006177" ixy="1E-06" ixz="8.7E-06" iyy="0.0006912" iyz="5.3E-06" izz="0.0003894"/>
    </inertial>
    <!-- upper arm, first half -->
    <collision>
      <origin xyz="0 -0.004 -0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="right_shoulder_yaw_link">
    <inertial>
      <origin xyz="0.010773 0.002949 -0.072009" rpy="0 0 0"/>
      <mass value="0.734"/>
      <inertia ixx="0.0009988" ixy="-7.9E-06" ixz="0.0001412" iyy="0.0010605" iyz="2.86E-05" izz="0.0004354"/>
    </inertial>
    <!-- upper arm, second half, down to the elbow motor -->
    <collision>
      <origin xyz="0.008 0 -0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.07"/></geometry>
    </collision>
    <!-- elbow motor, along the elbow axis (y) -->
    <collision>
      <origin xyz="0.015783 0 -0.080518" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="right_elbow_link">
    <inertial>
      <origin xyz="0.064956 -0.004454 -0.010062" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0002891" ixy="-6.53E-05" ixz="1.72E-05" iyy="0.0004152" iyz="5.6E-06" izz="0.0004197"/>
    </inertial>
    <!-- forearm, along x -->
    <collision>
      <origin xyz="0.06 -0.002 -0.01" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.028" length="0.07"/></geometry>
    </collision>
  </link>
  <link name="right_wrist_roll_link">
    <inertial>
      <origin xyz="0.01713944778 -0.00053759094 0.00000048864" rpy="0 0 0"/>
      <mass value="0.08544498"/>
      <inertia ixx="0.00004821544023" ixy="0.00000424511021" ixz="0.00000000510599" iyy="0.00003722899093" iyz="0.00000000123525" izz="0.00005482106541"/>
    </inertial>
    <collision>
      <origin xyz="0.019 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
    </collision>
  </link>
  <link name="right_wrist_pitch_link">
    <inertial>
      <origin xyz="0.02299989837 0.00111685314 -0.00111658096" rpy="0 0 0"/>
      <mass value="0.48404956"/>
      <inertia ixx="0.00016579646273" ixy="0.00001231206746" ixz="0.00001231699194" iyy="0.00042954057410" iyz="-0.00000081417712" izz="0.00042953697654"/>
    </inertial>
    <!-- the two 4010 wrist motors -->
    <collision>
      <origin xyz="0.023 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="right_wrist_yaw_link">
    <inertial>
      <origin xyz="0.02200381568 -0.00049485096 0.00053861123" rpy="0 0 0"/>
      <mass value="0.08457647"/>
      <inertia ixx="0.00004929128828" ixy="0.00000045735494" ixz="0.00000445867591" iyy="0.00005973338134" iyz="-0.00000043217198" izz="0.00003928083826"/>
    </inertial>
    <collision>
      <origin xyz="0.022 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.022" length="0.03"/></geometry>
    </collision>
  </link>
  <link name="right_rubber_hand">
    <inertial>
      <origin xyz="0.05361310808 0.00295905240 0.00215413091" rpy="0 0 0"/>
      <mass value="0.170"/>
      <inertia ixx="0.00010099485234748" ixy="-0.00003618590790516" ixz="-0.00000074301518642" iyy="0.00028135871571621" iyz="-0.00000330189743286" izz="0.00021894770413514"/>
    </inertial>
    <!-- mitten: palm facing the body (+y for the right hand at q = 0) -->
    <collision>
      <origin xyz="0.055 0.003 0" rpy="0 0 0"/>
      <geometry><box size="0.10 0.03 0.07"/></geometry>
    </collision>
  </link>

  <joint name="right_shoulder_pitch_joint" type="revolute">
    <origin xyz="0.0039563 -0.10021 0.24778" rpy="-0.27931 5.4949E-05 0.00019159"/>
    <parent link="torso_link"/>
    <child link="right_shoulder_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0892" upper="2.6704" effort="25" velocity="37"/>
  </joint>
  <joint name="right_shoulder_roll_joint" type="revolute">
    <origin xyz="0 -0.038 -0.013831" rpy="0.27925 0 0"/>
    <parent link="right_shoulder_pitch_link"/>
    <child link="right_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.2515" upper="1.5882" effort="25" velocity="37"/>
  </joint>
  <joint name="right_shoulder_yaw_joint" type="revolute">
    <origin xyz="0 -0.00624 -0.1032" rpy="0 0 0"/>
    <parent link="right_shoulder_roll_link"/>
    <child link="right_shoulder_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="2.618" effort="25" velocity="37"/>
  </joint>
  <joint name="right_elbow_joint" type="revolute">
    <origin xyz="0.015783 0 -0.080518" rpy="0 0 0"/>
    <parent link="right_shoulder_yaw_link"/>
    <child link="right_elbow_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0472" upper="2.0944" effort="25" velocity="37"/>
  </joint>
  <joint name="right_wrist_roll_joint" type="revolute">
    <origin xyz="0.100 -0.00188791 -0.010" rpy="0 0 0"/>
    <parent link="right_elbow_link"/>
    <child link="right_wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.972222054" upper="1.972222054" effort="25" velocity="37"/>
  </joint>
  <joint name="right_wrist_pitch_joint" type="revolute">
    <origin xyz="0.038 0 0" rpy="0 0 0"/>
    <parent link="right_wrist_roll_link"/>
    <child link="right_wrist_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.614429558" upper="1.614429558" effort="5" velocity="22"/>
  </joint>
  <joint name="right_wrist_yaw_joint" type="revolute">
    <origin xyz="0.046 0 0" rpy="0 0 0"/>
    <parent link="right_wrist_pitch_link"/>
    <child link="right_wrist_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.614429558" upper="1.614429558" effort="5" velocity="22"/>
  </joint>
  <joint name="right_hand_palm_joint" type="fixed">
    <origin xyz="0.0415 -0.003 0" rpy="0 0 0"/>
    <parent link="right_wrist_yaw_link"/>
    <child link="right_rubber_hand"/>
  </joint>
</robot>
