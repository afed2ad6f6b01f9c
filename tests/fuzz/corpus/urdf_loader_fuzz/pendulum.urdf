<?xml version="1.0"?>
<robot name="p"><link name="base"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial><collision><geometry><box size="0.1 0.2 0.3"/></geometry></collision></link>
<link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial><collision><origin xyz="0 0 -0.2" rpy="0.1 0 0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></collision><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
<joint name="swing" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="20" velocity="10"/><dynamics damping="0.1" friction="0.2"/></joint></robot>
