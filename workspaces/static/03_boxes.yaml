# Static benchmark workspace 3: boxes of several sizes on the table. Units: m, rad, s.
name: static_03_boxes
description: boxes of several sizes on the table
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: box_1
  type: box
  size: [0.2, 0.2, 0.3]
  pose:
    xyz: [0.45, 0.25, 0.15]
    rpy: [0.0, 0.0, 0.0]
- name: box_2
  type: box
  size: [0.15, 0.3, 0.2]
  pose:
    xyz: [0.5, -0.3, 0.1]
    rpy: [0.0, 0.0, 0.0]
- name: box_3
  type: box
  size: [0.25, 0.15, 0.4]
  pose:
    xyz: [-0.3, -0.4, 0.2]
    rpy: [0.0, 0.0, 0.0]
- name: box_4
  type: box
  size: [0.1, 0.1, 0.15]
  pose:
    xyz: [0.3, 0.5, 0.075]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [-2.955, -2.238, -1.423, 2.01, -0.414, 1.267]
  goal: [3.026, -1.475, 1.775, 2.228, -0.969, -0.975]
planning: {time_limit_s: 5.0, seed: 0}
