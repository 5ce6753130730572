# Static benchmark workspace 6: a cluster of spheres at shoulder height. Units: m, rad, s.
name: static_06_spheres
description: a cluster of spheres at shoulder height
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: ball_1
  type: sphere
  size: [0.08]
  pose:
    xyz: [0.4, 0.2, 0.45]
- name: ball_2
  type: sphere
  size: [0.1]
  pose:
    xyz: [0.35, -0.25, 0.35]
- name: ball_3
  type: sphere
  size: [0.07]
  pose:
    xyz: [-0.3, 0.35, 0.5]
- name: ball_4
  type: sphere
  size: [0.09]
  pose:
    xyz: [0.1, 0.45, 0.25]
- name: ball_5
  type: sphere
  size: [0.06]
  pose:
    xyz: [0.5, 0.0, 0.2]
task:
  start: [0.635, -0.496, -1.854, 2.849, 0.519, -2.951]
  goal: [2.956, -0.507, 0.161, -2.732, 2.604, 0.083]
planning: {time_limit_s: 5.0, seed: 0}
