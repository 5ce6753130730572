# Static benchmark workspace 12: an arch over the front of the table. Units: m, rad, s.
name: static_12_arch
description: an arch over the front of the table
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: arch_left
  type: box
  size: [0.1, 0.1, 0.6]
  pose:
    xyz: [0.55, 0.35, 0.3]
    rpy: [0.0, 0.0, 0.0]
- name: arch_right
  type: box
  size: [0.1, 0.1, 0.6]
  pose:
    xyz: [0.55, -0.35, 0.3]
    rpy: [0.0, 0.0, 0.0]
- name: arch_top
  type: box
  size: [0.1, 0.8, 0.08]
  pose:
    xyz: [0.55, 0.0, 0.64]
    rpy: [0.0, 0.0, 0.0]
- name: bar
  type: capsule
  size: [0.03, 0.6]
  pose:
    xyz: [0.2, -0.55, 0.3]
    rpy: [0.0, 1.571, 0.0]
task:
  start: [1.853, -2.343, -1.515, 2.513, -0.644, -2.216]
  goal: [2.054, -0.344, -0.425, -0.414, 0.404, 2.877]
planning: {time_limit_s: 5.0, seed: 0}
