<?xml version="1.0" ?>
<!-- Excerpt of baxter_description/urdf/baxter.urdf from Rethink Robotics'
     baxter_common repository (commit e380eeaa0721524efd7b6ea7236e0d934d790773),
     license BSD (baxter_description/package.xml): the kinematic chain from
     `base` to `right_gripper`. The <joint> elements are copied verbatim; the
     <link> elements are reduced to their names (their visual, collision and
     inertial data play no part in forward kinematics). See README.md. -->
<robot name="baxter">
  <link name="base"/>
  <link name="torso"/>
  <link name="right_arm_mount"/>
  <link name="right_upper_shoulder"/>
  <link name="right_lower_shoulder"/>
  <link name="right_upper_elbow"/>
  <link name="right_lower_elbow"/>
  <link name="right_upper_forearm"/>
  <link name="right_lower_forearm"/>
  <link name="right_wrist"/>
  <link name="right_hand"/>
  <link name="right_gripper_base"/>
  <link name="right_gripper"/>
  <joint name="torso_t0" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="base"/>
    <child link="torso"/>
    <limit effort="50000" lower="-3.01" upper="3.01" velocity="10000"/>
  </joint>
  <joint name="right_torso_arm_mount" type="fixed">
    <origin rpy="0 0 -0.7854" xyz="0.024645 -0.219645 0.118588"/>
    <parent link="torso"/>
    <child link="right_arm_mount"/>
  </joint>
  <joint name="right_s0" type="revolute">
    <origin rpy="0 0 0" xyz="0.055695 0 0.011038"/>
    <axis xyz="0 0 1"/>
    <parent link="right_arm_mount"/>
    <child link="right_upper_shoulder"/>
    <limit effort="50.0" lower="-1.70167993878" upper="1.70167993878" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_s1" type="revolute">
    <origin rpy="-1.57079632679 0 0" xyz="0.069 0 0.27035"/>
    <axis xyz="0 0 1"/>
    <parent link="right_upper_shoulder"/>
    <child link="right_lower_shoulder"/>
    <limit effort="100.0" lower="-2.147" upper="1.047" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_e0" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.102 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="right_lower_shoulder"/>
    <child link="right_upper_elbow"/>
    <limit effort="50.0" lower="-3.05417993878" upper="3.05417993878" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_e1" type="revolute">
    <origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.069 0 0.26242"/>
    <axis xyz="0 0 1"/>
    <parent link="right_upper_elbow"/>
    <child link="right_lower_elbow"/>
    <limit effort="50.0" lower="-0.05" upper="2.618" velocity="1.5"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_w0" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.10359 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="right_lower_elbow"/>
    <child link="right_upper_forearm"/>
    <limit effort="15.0" lower="-3.059" upper="3.059" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_w1" type="revolute">
    <origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.01 0 0.2707"/>
    <axis xyz="0 0 1"/>
    <parent link="right_upper_forearm"/>
    <child link="right_lower_forearm"/>
    <limit effort="15.0" lower="-1.57079632679" upper="2.094" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_w2" type="revolute">
    <origin rpy="1.57079632679 0 1.57079632679" xyz="0.115975 0 0"/>
    <axis xyz="0 0 1"/>
    <parent link="right_lower_forearm"/>
    <child link="right_wrist"/>
    <limit effort="15.0" lower="-3.059" upper="3.059" velocity="4.0"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_hand" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.11355"/>
    <axis xyz="0 0 1"/>
    <parent link="right_wrist"/>
    <child link="right_hand"/>
    <dynamics damping="0.7" friction="0.0"/>
  </joint>
  <joint name="right_gripper_base" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="right_hand"/>
    <child link="right_gripper_base"/>
  </joint>
  <joint name="right_endpoint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 0 0.025"/>
    <parent link="right_gripper_base"/>
    <child link="right_gripper"/>
  </joint>
</robot>
