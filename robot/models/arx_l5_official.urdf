<?xml version="1.0"?>
<!--
  ARX L5 arm with ARX's own inertials, written for copre from published numbers (not copied from any file):
  * link inertials: the official ARX L5 SDK, ARXroboticsX/ARX_L5_SDK `follow1/src/arm_control/models/X5liteaa0.urdf`
    (commit ab56aab; identical in ARX_L5Pro_SDK cf6acec), as tabulated in copre's robots.md §1.7(b).
  * everything else (joint origins and axes, which are the same in every source; SDK joint limits; the eef_link
    0.155 m along link6 x; the collision geometry) is identical to arx_l5.urdf, whose header gives the sources.
  The simulator can use one file as the plant and the other as the nominal model: their gravity torques differ
  by 0.1-0.3 N·m on joints 2-3, the size of the model error a current-based contact detector sees.
-->
<robot name="arx_l5_official">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.00013359 6.672E-05 0.031672" rpy="0 0 0"/>
      <mass value="0.42272"/>
      <inertia ixx="0.00019" ixy="0.00000" ixz="0.00000" iyy="0.00019" iyz="0.00000" izz="0.00020"/>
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
      <inertia ixx="0.00061" ixy="0.00008" ixz="-0.00001" iyy="0.01676" iyz="0.00000" izz="0.01674"/>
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
      <mass value="0.74116"/>
      <inertia ixx="0.00070" ixy="-0.00009" ixz="-0.00061" iyy="0.00747" iyz="0.00003" izz="0.00732"/>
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
      <inertia ixx="0.00019" ixy="-0.00002" ixz="-0.00009" iyy="0.00023" iyz="0.00002" izz="0.00014"/>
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
      <inertia ixx="0.00084" ixy="0.00000" ixz="0.00007" iyy="0.00082" iyz="0.00000" izz="0.00026"/>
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
      <inertia ixx="0.00046" ixy="0.00000" ixz="0.00000" iyy="0.00051" iyz="0.00000" izz="0.00078"/>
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
