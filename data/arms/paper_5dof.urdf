<?xml version="1.0"?>
<!-- The paper's 5-DOF arm (data/arms/paper_5dof.yaml) written as URDF, metres and radians:
     each joint origin is RotX(alpha_{i-1}) TransX(a_{i-1}) of the modified DH table, d5 = 0.171 m
     is the fixed joint to the tool link. FK of this file equals FK of the YAML file. -->
<robot name="paper_5dof_urdf">
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="link3"/>
  <link name="link4"/>
  <link name="link5"/>
  <link name="tool"/>
  <joint name="yaw" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1" velocity="1"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.103 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="0.7853981633974483" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.129 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.129 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist_roll" type="continuous">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="link5"/><child link="tool"/>
    <origin xyz="0 0 0.171" rpy="0 0 0"/>
  </joint>
</robot>
