<?xml version="1.0"?>
<robot name="w"><link name="world"/><link name="base"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial><collision><geometry><mesh filename="package://x/base.stl"/></geometry></collision></link>
<joint name="float" type="floating"><parent link="world"/><child link="base"/></joint>
<link name="slide"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link><joint name="s" type="prismatic"><parent link="base"/><child link="slide"/><axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="100" velocity="1"/></joint>
<link name="wheel"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link><joint name="c" type="continuous"><parent link="slide"/><child link="wheel"/><axis xyz="0 0 1"/></joint>
<link name="cam"/><joint name="f" type="fixed"><parent link="wheel"/><child link="cam"/><origin xyz="0 0 0.1"/></joint></robot>
