# Static benchmark workspace 11: an L-shaped wall behind and beside the robot. Units: m, rad, s.
name: static_11_corner
description: an L-shaped wall behind and beside the robot
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: wall_back
  type: box
  size: [0.03, 1.2, 0.9]
  pose:
    xyz: [-0.4, 0.0, 0.45]
    rpy: [0.0, 0.0, 0.0]
- name: wall_side
  type: box
  size: [0.8, 0.03, 0.9]
  pose:
    xyz: [0.0, 0.6, 0.45]
    rpy: [0.0, 0.0, 0.0]
- name: ledge
  type: box
  size: [0.3, 0.3, 0.02]
  pose:
    xyz: [0.45, -0.35, 0.35]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [-2.176, -2.078, 0.037, 0.993, 1.681, -2.455]
  goal: [1.511, -2.652, 2.231, 0.119, 2.308, -0.266]
planning: {time_limit_s: 5.0, seed: 0}
