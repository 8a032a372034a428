<?xml version="1.0"?>
<!-- footdrake quadruped: a LittleDog-sized robot, 3 DoF per leg (hip roll about x,
     hip pitch about y, knee about y). Joint limits are exactly Table 1 of the paper.
     Body 30 x 18 cm, 1.8 kg; legs 6.5 cm thigh + 6.5 cm shank (13 cm usable); 2.7 kg total.
     Generated once by hand-written script; edit freely but keep tests/test_model.py green. -->
<robot name="quadruped" xmlns:drake="http://drake.mit.edu">
  <material name="body_blue"><color rgba="0.2 0.35 0.7 1"/></material>
  <material name="leg_grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="foot_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="body">
    <inertial><mass value="1.8"/><inertia ixx="0.0051" ixy="0" ixz="0" iyy="0.01374" iyz="0" izz="0.01836"/></inertial>
    <visual><geometry><box size="0.30 0.18 0.04"/></geometry><material name="body_blue"/></visual>
    <visual><origin xyz="0.13 0 0.025"/><geometry><box size="0.04 0.10 0.012"/></geometry><material name="foot_black"/></visual>
    <collision name="body_box"><geometry><box size="0.30 0.18 0.04"/></geometry></collision>
  </link>
  <link name="LF_hip">
    <inertial><mass value="0.025"/><inertia ixx="1.73e-06" ixy="0" ixz="0" iyy="1.73e-06" iyz="0" izz="1.8e-06"/></inertial>
    <visual><origin rpy="0 1.5708 0"/><geometry><cylinder radius="0.012" length="0.03"/></geometry><material name="leg_grey"/></visual>
  </link>
  <joint name="LF_hip_roll" type="revolute">
    <parent link="body"/><child link="LF_hip"/><origin xyz="0.12 0.09 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="LF_thigh">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.72e-05" ixy="0" ixz="0" iyy="3.72e-05" iyz="0" izz="4.05e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.009" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <collision name="LF_thigh_capsule"><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.008" length="0.049"/></geometry></collision>
  </link>
  <joint name="LF_hip_pitch" type="revolute">
    <parent link="LF_hip"/><child link="LF_thigh"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.5" upper="2.4" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="LF_shank">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.64e-05" ixy="0" ixz="0" iyy="3.64e-05" iyz="0" izz="2.45e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.007" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <visual><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry><material name="foot_black"/></visual>
    <collision name="LF_shank_capsule"><origin xyz="0 0 -0.0245"/><geometry><capsule radius="0.006" length="0.033"/></geometry></collision>
    <collision name="LF_foot_sphere"><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="LF_knee" type="revolute">
    <parent link="LF_thigh"/><child link="LF_shank"/><origin xyz="0 0 -0.065"/><axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="1.0" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <frame name="LF_foot" link="LF_shank" xyz="0 0 -0.065" rpy="0 0 0"/>
  <link name="RF_hip">
    <inertial><mass value="0.025"/><inertia ixx="1.73e-06" ixy="0" ixz="0" iyy="1.73e-06" iyz="0" izz="1.8e-06"/></inertial>
    <visual><origin rpy="0 1.5708 0"/><geometry><cylinder radius="0.012" length="0.03"/></geometry><material name="leg_grey"/></visual>
  </link>
  <joint name="RF_hip_roll" type="revolute">
    <parent link="body"/><child link="RF_hip"/><origin xyz="0.12 -0.09 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="RF_thigh">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.72e-05" ixy="0" ixz="0" iyy="3.72e-05" iyz="0" izz="4.05e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.009" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <collision name="RF_thigh_capsule"><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.008" length="0.049"/></geometry></collision>
  </link>
  <joint name="RF_hip_pitch" type="revolute">
    <parent link="RF_hip"/><child link="RF_thigh"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.5" upper="2.4" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="RF_shank">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.64e-05" ixy="0" ixz="0" iyy="3.64e-05" iyz="0" izz="2.45e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.007" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <visual><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry><material name="foot_black"/></visual>
    <collision name="RF_shank_capsule"><origin xyz="0 0 -0.0245"/><geometry><capsule radius="0.006" length="0.033"/></geometry></collision>
    <collision name="RF_foot_sphere"><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="RF_knee" type="revolute">
    <parent link="RF_thigh"/><child link="RF_shank"/><origin xyz="0 0 -0.065"/><axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="1.0" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <frame name="RF_foot" link="RF_shank" xyz="0 0 -0.065" rpy="0 0 0"/>
  <link name="LH_hip">
    <inertial><mass value="0.025"/><inertia ixx="1.73e-06" ixy="0" ixz="0" iyy="1.73e-06" iyz="0" izz="1.8e-06"/></inertial>
    <visual><origin rpy="0 1.5708 0"/><geometry><cylinder radius="0.012" length="0.03"/></geometry><material name="leg_grey"/></visual>
  </link>
  <joint name="LH_hip_roll" type="revolute">
    <parent link="body"/><child link="LH_hip"/><origin xyz="-0.12 0.09 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="LH_thigh">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.72e-05" ixy="0" ixz="0" iyy="3.72e-05" iyz="0" izz="4.05e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.009" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <collision name="LH_thigh_capsule"><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.008" length="0.049"/></geometry></collision>
  </link>
  <joint name="LH_hip_pitch" type="revolute">
    <parent link="LH_hip"/><child link="LH_thigh"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="3.5" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="LH_shank">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.64e-05" ixy="0" ixz="0" iyy="3.64e-05" iyz="0" izz="2.45e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.007" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <visual><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry><material name="foot_black"/></visual>
    <collision name="LH_shank_capsule"><origin xyz="0 0 -0.0245"/><geometry><capsule radius="0.006" length="0.033"/></geometry></collision>
    <collision name="LH_foot_sphere"><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="LH_knee" type="revolute">
    <parent link="LH_thigh"/><child link="LH_shank"/><origin xyz="0 0 -0.065"/><axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="3.1" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <frame name="LH_foot" link="LH_shank" xyz="0 0 -0.065" rpy="0 0 0"/>
  <link name="RH_hip">
    <inertial><mass value="0.025"/><inertia ixx="1.73e-06" ixy="0" ixz="0" iyy="1.73e-06" iyz="0" izz="1.8e-06"/></inertial>
    <visual><origin rpy="0 1.5708 0"/><geometry><cylinder radius="0.012" length="0.03"/></geometry><material name="leg_grey"/></visual>
  </link>
  <joint name="RH_hip_roll" type="revolute">
    <parent link="body"/><child link="RH_hip"/><origin xyz="-0.12 -0.09 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="RH_thigh">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.72e-05" ixy="0" ixz="0" iyy="3.72e-05" iyz="0" izz="4.05e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.009" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <collision name="RH_thigh_capsule"><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.008" length="0.049"/></geometry></collision>
  </link>
  <joint name="RH_hip_pitch" type="revolute">
    <parent link="RH_hip"/><child link="RH_thigh"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="3.5" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <link name="RH_shank">
    <inertial><origin xyz="0 0 -0.0325"/><mass value="0.1"/><inertia ixx="3.64e-05" ixy="0" ixz="0" iyy="3.64e-05" iyz="0" izz="2.45e-06"/></inertial>
    <visual><origin xyz="0 0 -0.0325"/><geometry><capsule radius="0.007" length="0.065"/></geometry><material name="leg_grey"/></visual>
    <visual><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry><material name="foot_black"/></visual>
    <collision name="RH_shank_capsule"><origin xyz="0 0 -0.0245"/><geometry><capsule radius="0.006" length="0.033"/></geometry></collision>
    <collision name="RH_foot_sphere"><origin xyz="0 0 -0.065"/><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="RH_knee" type="revolute">
    <parent link="RH_thigh"/><child link="RH_shank"/><origin xyz="0 0 -0.065"/><axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="3.1" effort="4" velocity="25"/><dynamics damping="0.01"/>
  </joint>
  <frame name="RH_foot" link="RH_shank" xyz="0 0 -0.065" rpy="0 0 0"/>
  <transmission type="SimpleTransmission" name="LF_hip_roll_trans">
    <actuator name="LF_hip_roll_motor"/><joint name="LF_hip_roll"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="LF_hip_pitch_trans">
    <actuator name="LF_hip_pitch_motor"/><joint name="LF_hip_pitch"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="LF_knee_trans">
    <actuator name="LF_knee_motor"/><joint name="LF_knee"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="RF_hip_roll_trans">
    <actuator name="RF_hip_roll_motor"/><joint name="RF_hip_roll"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="RF_hip_pitch_trans">
    <actuator name="RF_hip_pitch_motor"/><joint name="RF_hip_pitch"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="RF_knee_trans">
    <actuator name="RF_knee_motor"/><joint name="RF_knee"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="LH_hip_roll_trans">
    <actuator name="LH_hip_roll_motor"/><joint name="LH_hip_roll"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="LH_hip_pitch_trans">
    <actuator name="LH_hip_pitch_motor"/><joint name="LH_hip_pitch"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="LH_knee_trans">
    <actuator name="LH_knee_motor"/><joint name="LH_knee"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="RH_hip_roll_trans">
    <actuator name="RH_hip_roll_motor"/><joint name="RH_hip_roll"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="RH_hip_pitch_trans">
    <actuator name="RH_hip_pitch_motor"/><joint name="RH_hip_pitch"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="RH_knee_trans">
    <actuator name="RH_knee_motor"/><joint name="RH_knee"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <drake:collision_filter_group name="robot">
    <drake:member link="body"/>
    <drake:member link="LF_hip"/>
    <drake:member link="LF_thigh"/>
    <drake:member link="LF_shank"/>
    <drake:member link="RF_hip"/>
    <drake:member link="RF_thigh"/>
    <drake:member link="RF_shank"/>
    <drake:member link="LH_hip"/>
    <drake:member link="LH_thigh"/>
    <drake:member link="LH_shank"/>
    <drake:member link="RH_hip"/>
    <drake:member link="RH_thigh"/>
    <drake:member link="RH_shank"/>
    <drake:ignored_collision_filter_group name="robot"/>
  </drake:collision_filter_group>
</robot>
