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
  start: [1.595, -3.099, 2.502, -2.232, -1.576, -2.675]
  goal: [-1.837, -1.793, 0.324, -0.798, 2.083, 1.413]
planning: {time_limit_s: 5.0, seed: 0}
