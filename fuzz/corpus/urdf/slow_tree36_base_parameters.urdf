<?xml version="1.0"?>
<!--
  tree36.urdf - SYNTHETIC humanoid-like kinematic tree used as a test fixture
  by dynid (tests/golden/gen_kinematics.py builds Pinocchio golden data from it).
  It is not a real person: dimensions and inertias are plausible but invented,
  and the left and right sides are deliberately NOT exact mirror images.

  36 moving joints:
    revolute   32  (lumbar x/y/z, neck x/y, per arm: shoulder x/y/z, elbow,
                    l_pronation, wrist flex/dev, per leg: hip x/y/z, knee,
                    ankle, subtalar, toe)
    continuous  2  (neck_z, r_pronation)
    prismatic   2  (l_shoulder_elev, r_shoulder_elev: scapular elevation)
  6 fixed joints: head_top, torso_imu (carries a small mass), left/right_hand_site,
    l_sole, r_sole.

  Conventions exercised on purpose:
    * virtual (massless) links carry the multi-DOF joints (lumbar, neck,
      shoulders, wrists, hips, ankles): they have NO <inertial> element;
      sensor / site links have no <inertial> either;
    * joint origins with non-zero xyz and rpy (all three angles non-trivial on
      many joints); one joint (lumbar_y) has no <origin> at all (= identity);
    * non-axis-aligned axes; they are unit vectors EXCEPT r_subtalar, whose
      axis "1.2 0 1.6" has norm 2 on purpose (direction (0.6, 0, 0.8)):
      URDF readers must normalise it;
    * inertial origins with xyz and rpy, full inertia tensors;
    * a <visual> with a package:// mesh (head) and a <collision> (l_foot),
      a <dynamics> element (l_knee): all of them are irrelevant to kinematics
      and must be ignored by readers.
-->
<robot name="tree36">

  <!-- ======================= pelvis (root) ======================= -->
  <link name="pelvis">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0.0 0.05 0.0"/>
      <mass value="11.0"/>
      <inertia ixx="0.095" ixy="0.001" ixz="-0.004" iyy="0.083" iyz="0.0005" izz="0.102"/>
    </inertial>
  </link>

  <!-- ======================= lumbar (3 DOF) ======================= -->
  <link name="lumbar_link1"/>
  <link name="lumbar_link2"/>
  <link name="torso">
    <inertial>
      <origin xyz="0.01 0.0 0.22" rpy="0.05 0.0 -0.02"/>
      <mass value="26.0"/>
      <inertia ixx="0.75" ixy="0.002" ixz="0.03" iyy="0.61" iyz="-0.004" izz="0.32"/>
    </inertial>
  </link>

  <joint name="lumbar_x" type="revolute">
    <parent link="pelvis"/>
    <child link="lumbar_link1"/>
    <origin xyz="-0.02 0.0 0.09" rpy="0.02 -0.05 0.01"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="200" velocity="5"/>
  </joint>
  <!-- no <origin>: identity placement -->
  <joint name="lumbar_y" type="revolute">
    <parent link="lumbar_link1"/>
    <child link="lumbar_link2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="1.0" effort="200" velocity="5"/>
  </joint>
  <joint name="lumbar_z" type="revolute">
    <parent link="lumbar_link2"/>
    <child link="torso"/>
    <origin xyz="0.0 0.0 0.01" rpy="0.0 0.0 0.03"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7" upper="0.7" effort="150" velocity="5"/>
  </joint>

  <!-- torso IMU: fixed link WITH a small mass (merged into torso by most readers) -->
  <link name="torso_imu">
    <inertial>
      <origin xyz="0.0 0.0 0.005" rpy="0.0 0.0 0.0"/>
      <mass value="0.1"/>
      <inertia ixx="2.0e-5" ixy="0.0" ixz="0.0" iyy="2.0e-5" iyz="0.0" izz="3.0e-5"/>
    </inertial>
  </link>
  <joint name="torso_imu_fixed" type="fixed">
    <parent link="torso"/>
    <child link="torso_imu"/>
    <origin xyz="0.1 0.0 0.3" rpy="1.5707963267948966 0.0 0.2"/>
  </joint>

  <!-- ======================= neck (3 DOF) ======================= -->
  <link name="neck_link1"/>
  <link name="neck_link2"/>
  <link name="head">
    <inertial>
      <origin xyz="0.02 0.0 0.09" rpy="0.0 -0.1 0.0"/>
      <mass value="4.5"/>
      <inertia ixx="0.024" ixy="0.0003" ixz="0.001" iyy="0.026" iyz="-0.0002" izz="0.017"/>
    </inertial>
    <!-- visual: must be ignored by kinematics readers -->
    <visual>
      <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 1.5707963267948966"/>
      <geometry>
        <mesh filename="package://dynid_test_meshes/meshes/head.stl" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="skin">
        <color rgba="0.9 0.75 0.65 1.0"/>
      </material>
    </visual>
  </link>

  <joint name="neck_x" type="revolute">
    <parent link="torso"/>
    <child link="neck_link1"/>
    <origin xyz="0.02 0.0 0.45" rpy="0.1 0.2 -0.05"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="40" velocity="6"/>
  </joint>
  <joint name="neck_y" type="revolute">
    <parent link="neck_link1"/>
    <child link="neck_link2"/>
    <origin xyz="0.0 0.005 0.01" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7" upper="0.9" effort="40" velocity="6"/>
  </joint>
  <!-- continuous: no position limit -->
  <joint name="neck_z" type="continuous">
    <parent link="neck_link2"/>
    <child link="head"/>
    <origin xyz="0.0 0.0 0.02" rpy="-0.03 0.04 0.25"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="head_top"/>
  <joint name="head_top_fixed" type="fixed">
    <parent link="head"/>
    <child link="head_top"/>
    <origin xyz="0.01 0.0 0.19" rpy="0.0 -0.1 0.0"/>
  </joint>

  <!-- ======================= left arm ======================= -->
  <link name="l_scapula">
    <inertial>
      <origin xyz="-0.01 0.02 0.0" rpy="0.1 0.0 0.3"/>
      <mass value="0.8"/>
      <inertia ixx="0.0012" ixy="0.0001" ixz="0.0" iyy="0.0009" iyz="0.00005" izz="0.0011"/>
    </inertial>
  </link>
  <link name="l_shoulder_link1"/>
  <link name="l_shoulder_link2"/>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0.0 0.005 -0.14" rpy="0.02 0.0 0.1"/>
      <mass value="2.1"/>
      <inertia ixx="0.0145" ixy="0.0001" ixz="0.0003" iyy="0.0142" iyz="-0.0006" izz="0.0021"/>
    </inertial>
  </link>
  <link name="l_ulna">
    <inertial>
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0011" ixy="0.0" ixz="0.00002" iyy="0.0011" iyz="0.0" izz="0.0002"/>
    </inertial>
  </link>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0.003 0.0 -0.11" rpy="0.0 0.05 0.0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0042" ixy="0.00002" ixz="-0.0001" iyy="0.0040" iyz="0.0002" izz="0.0006"/>
    </inertial>
  </link>
  <link name="l_wrist_link"/>
  <link name="l_hand">
    <inertial>
      <origin xyz="0.0 0.01 -0.07" rpy="-0.1 0.2 0.05"/>
      <mass value="0.45"/>
      <inertia ixx="0.0011" ixy="0.00003" ixz="0.00001" iyy="0.0009" iyz="0.00004" izz="0.0004"/>
    </inertial>
  </link>
  <link name="left_hand_site"/>

  <!-- scapular elevation, non-axis-aligned unit axis -->
  <joint name="l_shoulder_elev" type="prismatic">
    <parent link="torso"/>
    <child link="l_scapula"/>
    <origin xyz="-0.03 0.17 0.38" rpy="0.05 0.02 0.1"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-0.03" upper="0.05" effort="300" velocity="0.5"/>
  </joint>
  <joint name="l_shoulder_x" type="revolute">
    <parent link="l_scapula"/>
    <child link="l_shoulder_link1"/>
    <origin xyz="0.0 0.05 0.02" rpy="0.3 -0.2 0.15"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="3.0" effort="80" velocity="8"/>
  </joint>
  <joint name="l_shoulder_y" type="revolute">
    <parent link="l_shoulder_link1"/>
    <child link="l_shoulder_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" effort="80" velocity="8"/>
  </joint>
  <joint name="l_shoulder_z" type="revolute">
    <parent link="l_shoulder_link2"/>
    <child link="l_upper_arm"/>
    <origin xyz="0.0 0.0 -0.01" rpy="-0.3 0.2 -0.15"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="60" velocity="8"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_ulna"/>
    <origin xyz="0.0 0.0 -0.29" rpy="0.0 0.15 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="0.0" effort="50" velocity="10"/>
  </joint>
  <joint name="l_pronation" type="revolute">
    <parent link="l_ulna"/>
    <child link="l_forearm"/>
    <origin xyz="0.01 0.0 -0.02" rpy="0.1 0.0 0.0"/>
    <axis xyz="0.28 0.0 -0.96"/>
    <limit lower="-1.4" upper="1.6" effort="10" velocity="10"/>
  </joint>
  <joint name="l_wrist_flex" type="revolute">
    <parent link="l_forearm"/>
    <child link="l_wrist_link"/>
    <origin xyz="0.0 0.01 -0.24" rpy="0.2 -0.1 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="10"/>
  </joint>
  <joint name="l_wrist_dev" type="revolute">
    <parent link="l_wrist_link"/>
    <child link="l_hand"/>
    <origin xyz="0.0 0.0 -0.01" rpy="0.0 0.0 0.0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.4" effort="10" velocity="10"/>
  </joint>
  <joint name="left_hand_site_fixed" type="fixed">
    <parent link="l_hand"/>
    <child link="left_hand_site"/>
    <origin xyz="0.0 0.01 -0.08" rpy="-0.2 0.1 0.3"/>
  </joint>

  <!-- ======================= right arm ======================= -->
  <link name="r_scapula">
    <inertial>
      <origin xyz="-0.012 -0.018 0.002" rpy="-0.1 0.02 -0.28"/>
      <mass value="0.82"/>
      <inertia ixx="0.00125" ixy="-0.0001" ixz="0.00001" iyy="0.00092" iyz="-0.00005" izz="0.00108"/>
    </inertial>
  </link>
  <link name="r_shoulder_link1"/>
  <link name="r_shoulder_link2"/>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0.0 -0.004 -0.145" rpy="-0.03 0.01 -0.12"/>
      <mass value="2.2"/>
      <inertia ixx="0.0151" ixy="-0.0001" ixz="0.0002" iyy="0.0147" iyz="0.0005" izz="0.0022"/>
    </inertial>
  </link>
  <link name="r_ulna">
    <inertial>
      <origin xyz="0.0 0.0 -0.062" rpy="0.0 0.0 0.0"/>
      <mass value="0.52"/>
      <inertia ixx="0.00115" ixy="0.0" ixz="-0.00002" iyy="0.00112" iyz="0.0" izz="0.00021"/>
    </inertial>
  </link>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0.002 0.001 -0.112" rpy="0.0 0.04 0.01"/>
      <mass value="0.82"/>
      <inertia ixx="0.0043" ixy="-0.00002" ixz="-0.0001" iyy="0.0041" iyz="-0.0002" izz="0.00062"/>
    </inertial>
  </link>
  <link name="r_wrist_link"/>
  <link name="r_hand">
    <inertial>
      <origin xyz="0.0 -0.011 -0.072" rpy="0.12 0.18 -0.06"/>
      <mass value="0.47"/>
      <inertia ixx="0.00115" ixy="-0.00003" ixz="0.00001" iyy="0.00093" iyz="-0.00004" izz="0.00042"/>
    </inertial>
  </link>
  <link name="right_hand_site"/>

  <joint name="r_shoulder_elev" type="prismatic">
    <parent link="torso"/>
    <child link="r_scapula"/>
    <origin xyz="-0.028 -0.172 0.379" rpy="-0.06 0.03 -0.09"/>
    <axis xyz="0 -0.6 0.8"/>
    <limit lower="-0.035" upper="0.045" effort="300" velocity="0.5"/>
  </joint>
  <joint name="r_shoulder_x" type="revolute">
    <parent link="r_scapula"/>
    <child link="r_shoulder_link1"/>
    <origin xyz="0.002 -0.052 0.018" rpy="-0.28 -0.21 -0.16"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="2.0" effort="80" velocity="8"/>
  </joint>
  <joint name="r_shoulder_y" type="revolute">
    <parent link="r_shoulder_link1"/>
    <child link="r_shoulder_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" effort="80" velocity="8"/>
  </joint>
  <joint name="r_shoulder_z" type="revolute">
    <parent link="r_shoulder_link2"/>
    <child link="r_upper_arm"/>
    <origin xyz="0.001 0.0 -0.012" rpy="0.31 0.19 0.14"/>
    <axzyi xs="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="60" velocity="8"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_ulna"/>
    <origin xyz="0.002 0.0 -0.295" rpy="0.01 0.14 -0.02"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="0.0" effort="50" velocity="10"/>
  </joint>
  <!-- continuous with a non-axis-aligned unit axis -->
  <joint name="r_pronation" type="continuous">
    <parent link="r_ulna"/>
    <child link="r_forearm"/>
    <origin xyz="0.011 0.0 -0.021" rpy="-0.1 0.02 0.0"/>
    <axis xyz="0.36 0.48 -0.8"/>
  </joint>
  <joint name="r_wrist_flex" type="revolute">
    <parent link="r_forearm"/>
    <child link="r_wrist_link"/>
    <origin xyz="0.0 -0.011 -0.238" rpy="-0.22 -0.12 -0.31"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="10"/>
  </joint>
  <joint name="r_wrist_dev" type="revolute">
    <parent link="r_wrist_link"/>
    <child link="r_hand"/>
    <origin xyz="0.0 0.0 -0.012" rpy="0.05 0.0 0.0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.5" effort="10" velocity="10"/>
  </joint>
  <joint name="right_hand_site_fixed" type="fixed">
    <parent link="r_hand"/>
    <child link="right_hand_site"/>
    <origin xyz="0.0 -0.012 -0.081" rpy="0.21 0.09 -0.29"/>
  </joint>

  <!-- ======================= left leg ======================= -->
  <link name="l_hip_link1"/>
  <link name="l_hip_link2"/>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0.0 0.01 -0.18" rpy="0.03 -0.02 0.0"/>
      <mass value="8.5"/>
      <inertia ixx="0.125" ixy="0.0005" ixz="-0.002" iyy="0.121" iyz="0.004" izz="0.028"/>
    </inertial>
  </link>
  <link name="l_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.18" rpy="0.0 0.0 0.05"/>
      <mass value="3.6"/>
      <inertia ixx="0.049" ixy="0.0001" ixz="0.0008" iyy="0.048" iyz="-0.0005" izz="0.0065"/>
    </inertial>
  </link>
  <link name="l_ankle_link"/>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.02 0.0 -0.03" rpy="0.0 0.1 0.02"/>
      <mass value="1.1"/>
      <inertia ixx="0.0012" ixy="0.00005" ixz="0.0004" iyy="0.0041" iyz="0.00002" izz="0.0045"/>
    </inertial>
    <!-- collision: must be ignored by kinematics readers -->
    <collision>
      <origin xyz="0.05 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.22 0.09 0.05"/>
      </geometry>
    </collision>
  </link>
  <link name="l_toes">
    <inertial>
      <origin xyz="0.02 0.0 -0.005" rpy="0.0 0.0 0.0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0.00001" ixz="0.0" iyy="0.00008" iyz="0.0" izz="0.00015"/>
    </inertial>
  </link>
  <link name="l_sole"/>

  <joint name="l_hip_x" type="revolute">
    <parent link="pelvis"/>
    <child link="l_hip_link1"/>
    <origin xyz="-0.01 0.09 -0.07" rpy="0.08 -0.12 0.05"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="1.2" effort="250" velocity="8"/>
  </joint>
  <joint name="l_hip_y" type="revolute">
    <parent link="l_hip_link1"/>
    <child link="l_hip_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="0.6" effort="250" velocity="8"/>
  </joint>
  <joint name="l_hip_z" type="revolute">
    <parent link="l_hip_link2"/>
    <child link="l_thigh"/>
    <origin xyz="0.0 0.0 -0.005" rpy="0.0 0.0 0.02"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="150" velocity="8"/>
  </joint>
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0.005 0.0 -0.41" rpy="0.02 0.03 -0.04"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="2.4" effort="300" velocity="10"/>
    <dynamics damping="0.5" friction="0.1"/>
  </joint>
  <joint name="l_ankle" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_link"/>
    <origin xyz="-0.01 0.0 -0.42" rpy="-0.05 0.1 0.02"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="0.6" effort="200" velocity="10"/>
  </joint>
  <joint name="l_subtalar" type="revolute">
    <parent link="l_ankle_link"/>
    <child link="l_foot"/>
    <origin xyz="-0.02 0.0 -0.03" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.8 -0.36 0.48"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="10"/>
  </joint>
  <joint name="l_toe" type="revolute">
    <parent link="l_foot"/>
    <child link="l_toes"/>
    <origin xyz="0.14 0.01 -0.04" rpy="0.0 0.0 0.1"/>
    <axis xyz="0.28 0.96 0"/>
    <limit lower="-0.5" upper="0.9" effort="30" velocity="10"/>
  </joint>
  <joint name="l_sole_fixed" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0.04 0.0 -0.065" rpy="0.0 0.0 0.0"/>
  </joint>

  <!-- ======================= right leg ======================= -->
  <link name="r_hip_link1"/>
  <link name="r_hip_link2"/>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0.0 -0.011 -0.182" rpy="-0.03 -0.025 0.01"/>
      <mass value="8.6"/>
      <inertia ixx="0.127" ixy="-0.0005" ixz="-0.0021" iyy="0.123" iyz="-0.0041" izz="0.0285"/>
    </inertial>
  </link>
  <link name="r_shank">
    <inertial>
      <origin xyz="0.001 0.0 -0.181" rpy="0.0 0.0 -0.05"/>
      <mass value="3.65"/>
      <inertia ixx="0.0495" ixy="-0.0001" ixz="0.0008" iyy="0.0485" iyz="0.0005" izz="0.0066"/>
    </inertial>
  </link>
  <link name="r_ankle_link"/>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.051 0.0 -0.031" rpy="0.0 0.11 -0.02"/>
      <mass value="1.12"/>
      <inertia ixx="0.00122" ixy="-0.00005" ixz="0.00041" iyy="0.00415" iyz="-0.00002" izz="0.00455"/>
    </inertial>
  </link>
  <link name="r_toes">
    <inertial>
      <origin xyz="0.021 0.0 -0.005" rpy="0.0 0.0 0.0"/>
      <mass value="0.21"/>
      <inertia ixx="0.000105" ixy="-0.00001" ixz="0.0" iyy="0.000082" iyz="0.0" izz="0.000155"/>
    </inertial>
  </link>
  <link name="r_sole"/>

  <joint name="r_hip_x" type="revolute">
    <parent link="pelvis"/>
    <child link="r_hip_link1"/>
    <origin xyz="-0.012 -0.091 -0.069" rpy="-0.07 -0.13 -0.06"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="0.8" effort="250" velocity="8"/>
  </joint>
  <joint name="r_hip_y" type="revolute">
    <parent link="r_hip_link1"/>
    <child link="r_hip_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="0.6" effort="250" velocity="8"/>
  </joint>
  <joint name="r_hip_z" type="revolute">
    <parent link="r_hip_link2"/>
    <child link="r_thigh"/>
    <origin xyz="0.0 0.0 -0.006" rpy="0.01 -0.01 -0.02"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="150" velocity="8"/>
  </joint>
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0.004 0.0 -0.412" rpy="-0.02 0.035 0.04"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="2.4" effort="300" velocity="10"/>
  </joint>
  <joint name="r_ankle" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_link"/>
    <origin xyz="-0.011 0.0 -0.418" rpy="0.06 0.09 -0.025"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="0.6" effort="200" velocity="10"/>
  </joint>
  <!-- UNNORMALISED axis on purpose: norm 2, direction (0.6, 0, 0.8) -->
  <joint name="r_subtalaR" type="revolute">
    <parent link="r_ankle_link"/>
    <child link="r_foot"/>
    <origin xyz="-0.021 0.001 -0.031" rpy="0.02 -0.03 0.04"/>
    <axis xyz="1.2 0 1.6"/>
    <limit lower="-0.6" upper="0.6" effort="100" velocity="10"/>
  </joint>
  <joint name="r_toe" type="revolute">
    <parent link="r_foot"/>
    <child link="r_toes"/>
    <origin xyz="0.141 -0.011 -0.041" rpy="0.01 0.02 -0.11"/>
    <axis xyz="0.28 -0.96 0"/>
    <limit lower="-0.9" upper="0.5" effort="30" velocity="10"/>
  </joint>
  <joint name="r_sole_fixed" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0.041 0.0 -0.066" rpy="0.0 0.01 0.0"/>
  </joint>

</robot>
