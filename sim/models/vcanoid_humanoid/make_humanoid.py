#!/usr/bin/env python3
"""Generates humanoid.urdf, the vcanoid reference humanoid.

The URDF is checked in; this script is its source. Inertias are computed here
from the same primitive shapes that the collision geometry uses, so the two
never disagree. Run it from this folder: ./make_humanoid.py > humanoid.urdf

Conventions: z up, x forward, y left. Pitch joints turn about +y, so a
negative hip pitch swings the leg forward and a positive knee bends it.
"""

import math

LINKS = []
JOINTS = []


def box_inertia(m, x, y, z):
    return (m / 12.0 * (y * y + z * z), m / 12.0 * (x * x + z * z), m / 12.0 * (x * x + y * y))


def cyl_inertia(m, r, h):
    # Axis along z.
    i = m / 12.0 * (3 * r * r + h * h)
    return (i, i, m * r * r / 2.0)


def sphere_inertia(m, r):
    i = 2.0 / 5.0 * m * r * r
    return (i, i, i)


def fmt(v):
    return " ".join("%.6g" % x for x in v)


def link(name, mass, shape, xyz, color="0.7 0.7 0.7 1"):
    """shape: ('box', x, y, z) | ('cylinder', r, h) | ('sphere', r) | None."""
    if shape[0] == "box":
        inertia = box_inertia(mass, *shape[1:])
        geom = '<box size="%s"/>' % fmt(shape[1:])
    elif shape[0] == "cylinder":
        inertia = cyl_inertia(mass, *shape[1:])
        geom = '<cylinder radius="%.6g" length="%.6g"/>' % shape[1:]
    else:
        inertia = sphere_inertia(mass, shape[1])
        geom = '<sphere radius="%.6g"/>' % shape[1]
    LINKS.append(
        f"""  <link name="{name}">
    <inertial>
      <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>
      <mass value="{mass:.6g}"/>
      <inertia ixx="{inertia[0]:.6g}" ixy="0" ixz="0" iyy="{inertia[1]:.6g}" iyz="0" izz="{inertia[2]:.6g}"/>
    </inertial>
    <visual>
      <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>
      <geometry>{geom}</geometry>
      <material name="{name}_color"><color rgba="{color}"/></material>
    </visual>
    <collision>
      <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>
      <geometry>{geom}</geometry>
    </collision>
  </link>"""
    )
    return mass


def frame_link(name):
    LINKS.append(f'  <link name="{name}"/>')


def joint(name, parent, child, xyz, axis, lower, upper, effort, velocity, damping=0.05):
    JOINTS.append(
        f"""  <joint name="{name}" type="revolute">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>
    <axis xyz="{fmt(axis)}"/>
    <limit lower="{lower:.6g}" upper="{upper:.6g}" effort="{effort:.6g}" velocity="{velocity:.6g}"/>
    <dynamics damping="{damping:.6g}" friction="0"/>
  </joint>"""
    )


def fixed(name, parent, child, xyz, rpy=(0, 0, 0)):
    JOINTS.append(
        f"""  <joint name="{name}" type="fixed">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>
  </joint>"""
    )


X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)
THIGH_M = 0.32
SHANK_M = 0.32
UPPER_ARM_M = 0.26
FOREARM_M = 0.22

total = 0.0
total += link("pelvis", 8.0, ("box", 0.20, 0.26, 0.12), (0, 0, 0), "0.2 0.2 0.25 1")

for side, s in (("left", 1), ("right", -1)):
    p = side + "_"
    total += link(p + "hip_yaw_link", 1.0, ("cylinder", 0.05, 0.06), (0, 0, -0.02))
    total += link(p + "hip_roll_link", 1.0, ("box", 0.08, 0.08, 0.06), (0, 0, 0))
    total += link(p + "thigh", 4.0, ("cylinder", 0.055, THIGH_M), (0, 0, -THIGH_M / 2), "0.8 0.8 0.85 1")
    total += link(p + "shank", 2.5, ("cylinder", 0.045, SHANK_M), (0, 0, -SHANK_M / 2), "0.8 0.8 0.85 1")
    total += link(p + "ankle_pitch_link", 0.4, ("box", 0.05, 0.05, 0.04), (0, 0, 0))
    total += link(p + "foot", 1.2, ("box", 0.22, 0.10, 0.03), (0.03, 0, -0.05), "0.15 0.15 0.15 1")
    joint(p + "hip_yaw", "pelvis", p + "hip_yaw_link", (0, s * 0.09, -0.07), Z, -0.8, 0.8, 60, 15)
    lo, hi = (-0.4, 0.6) if s > 0 else (-0.6, 0.4)
    joint(p + "hip_roll", p + "hip_yaw_link", p + "hip_roll_link", (0, 0, -0.06), X, lo, hi, 120, 15)
    joint(p + "hip_pitch", p + "hip_roll_link", p + "thigh", (0, 0, 0), Y, -2.0, 1.0, 150, 15)
    joint(p + "knee", p + "thigh", p + "shank", (0, 0, -THIGH_M), Y, 0.0, 2.4, 200, 15)
    joint(p + "ankle_pitch", p + "shank", p + "ankle_pitch_link", (0, 0, -SHANK_M), Y, -0.9, 0.6, 100, 15)
    joint(p + "ankle_roll", p + "ankle_pitch_link", p + "foot", (0, 0, 0), X, -0.4, 0.4, 50, 15)

total += link("torso", 16.0, ("box", 0.18, 0.30, 0.36), (0, 0, 0.20), "0.25 0.3 0.5 1")
joint("torso_yaw", "pelvis", "torso", (0, 0, 0.06), Z, -1.0, 1.0, 80, 10)
frame_link("imu_link")
fixed("imu_joint", "torso", "imu_link", (0, 0, 0.15))

for side, s in (("left", 1), ("right", -1)):
    p = side + "_"
    total += link(p + "shoulder_link", 0.5, ("sphere", 0.045), (0, 0, 0))
    total += link(p + "upper_arm", 1.5, ("cylinder", 0.04, UPPER_ARM_M), (0, 0, -UPPER_ARM_M / 2), "0.8 0.8 0.85 1")
    total += link(p + "forearm", 1.0, ("cylinder", 0.035, FOREARM_M), (0, 0, -FOREARM_M / 2), "0.8 0.8 0.85 1")
    total += link(p + "hand", 0.4, ("box", 0.08, 0.04, 0.10), (0, 0, -0.05), "0.15 0.15 0.15 1")
    joint(p + "shoulder_pitch", "torso", p + "shoulder_link", (0, s * 0.20, 0.34), Y, -3.0, 1.5, 40, 10)
    lo, hi = (-0.3, 2.5) if s > 0 else (-2.5, 0.3)
    joint(p + "shoulder_roll", p + "shoulder_link", p + "upper_arm", (0, s * 0.04, 0), X, lo, hi, 40, 10)
    joint(p + "elbow", p + "upper_arm", p + "forearm", (0, 0, -UPPER_ARM_M), Y, -2.5, 0.1, 30, 10)
    joint(p + "wrist", p + "forearm", p + "hand", (0, 0, -FOREARM_M), Z, -1.5, 1.5, 10, 10)

total += link("neck_link", 0.3, ("cylinder", 0.03, 0.06), (0, 0, 0.03))
total += link("head", 3.0, ("box", 0.16, 0.14, 0.18), (0, 0, 0.09), "0.9 0.9 0.9 1")
joint("neck_yaw", "torso", "neck_link", (0, 0, 0.40), Z, -1.2, 1.2, 10, 8)
joint("head_pitch", "neck_link", "head", (0, 0, 0.06), Y, -0.6, 0.8, 10, 8)
frame_link("head_camera")
fixed("head_camera_joint", "head", "head_camera", (0.08, 0, 0.10))

print('<?xml version="1.0"?>')
print("<!-- Generated by make_humanoid.py; edit that script, not this file. -->")
print("<!-- vcanoid reference humanoid: %.1f kg, 23 actuated revolute joints. -->" % total)
print('<robot name="vcanoid_humanoid">')
print("\n".join(LINKS))
print("\n".join(JOINTS))
print("</robot>")
