# Static benchmark workspace 4: an overhead beam and a low crate. Units: m, rad, s.
name: static_04_overhead
description: an overhead beam and a low crate
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: beam
  type: box
  size: [0.15, 1.4, 0.1]
  pose:
    xyz: [0.35, 0.0, 0.75]
    rpy: [0.0, 0.0, 0.0]
- name: crate
  type: box
  size: [0.3, 0.3, 0.2]
  pose:
    xyz: [0.55, 0.0, 0.1]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [-0.022, -1.88, -1.26, -2.838, -1.804, 2.951]
  goal: [0.825, -1.567, 1.353, -2.207, -1.213, -2.942]
planning: {time_limit_s: 5.0, seed: 0}
