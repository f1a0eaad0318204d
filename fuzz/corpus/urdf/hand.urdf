<?xml version="1.0"?>
<!-- A 3-joint test arm. <joint name="in_comment"> must be ignored. -->
<robot name="hand_arm">
  <link name="world"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="flange"/>
  <link name="camera"/>
  <joint name="j1" type="continuous">
    <parent link="world"/>
    <child link="l1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.1 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.3 0 0"/>
    <axis xyz="2 0 0"/>
    <limit lower="0" upper="0.2" effort="10" velocity="1"/>
  </joint>
  <joint name="flange.joint" type="fixed">
    <parent link="l3"/>
    <child link="flange"/>
    <origin xyz="0 0 0.01" rpy="0 0.5 0"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <parent link="l1"/>
    <child link="camera"/>
    <origin xyz="0 0.2 0"/>
  </joint>
  <transmission name="t1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
</robot>
