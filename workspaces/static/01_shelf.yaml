# Static benchmark workspace 1: a two-level shelf in front of the robot. Units: m, rad, s.
name: static_01_shelf
description: a two-level shelf in front of the robot
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: shelf_low
  type: box
  size: [0.35, 0.8, 0.02]
  pose:
    xyz: [0.6, 0.0, 0.25]
    rpy: [0.0, 0.0, 0.0]
- name: shelf_high
  type: box
  size: [0.35, 0.8, 0.02]
  pose:
    xyz: [0.6, 0.0, 0.55]
    rpy: [0.0, 0.0, 0.0]
- name: shelf_left
  type: box
  size: [0.35, 0.02, 0.6]
  pose:
    xyz: [0.6, 0.41, 0.3]
    rpy: [0.0, 0.0, 0.0]
- name: shelf_right
  type: box
  size: [0.35, 0.02, 0.6]
  pose:
    xyz: [0.6, -0.41, 0.3]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [-1.857, 0.033, -2.346, 1.756, 1.898, 1.484]
  goal: [2.882, -1.455, 1.929, 2.423, 3.081, 3.124]
planning: {time_limit_s: 5.0, seed: 0}
