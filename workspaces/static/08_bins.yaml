# Static benchmark workspace 8: two open bins on the table. Units: m, rad, s.
name: static_08_bins
description: two open bins on the table
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: bin_1_front
  type: box
  size: [0.02, 0.3, 0.15]
  pose:
    xyz: [0.35, 0.4, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_1_back
  type: box
  size: [0.02, 0.3, 0.15]
  pose:
    xyz: [0.65, 0.4, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_1_left
  type: box
  size: [0.3, 0.02, 0.15]
  pose:
    xyz: [0.5, 0.55, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_1_right
  type: box
  size: [0.3, 0.02, 0.15]
  pose:
    xyz: [0.5, 0.25, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_2_front
  type: box
  size: [0.02, 0.3, 0.15]
  pose:
    xyz: [0.35, -0.4, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_2_back
  type: box
  size: [0.02, 0.3, 0.15]
  pose:
    xyz: [0.65, -0.4, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_2_left
  type: box
  size: [0.3, 0.02, 0.15]
  pose:
    xyz: [0.5, -0.25, 0.075]
    rpy: [0.0, 0.0, 0.0]
- name: bin_2_right
  type: box
  size: [0.3, 0.02, 0.15]
  pose:
    xyz: [0.5, -0.55, 0.075]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [1.962, -1.475, 1.276, -0.245, 0.559, 2.482]
  goal: [-1.42, -0.1, -1.174, -2.089, -0.24, -2.361]
planning: {time_limit_s: 5.0, seed: 0}
