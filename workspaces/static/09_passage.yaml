# Static benchmark workspace 9: two walls leaving a narrow passage. Units: m, rad, s.
name: static_09_passage
description: two walls leaving a narrow passage
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: wall_a
  type: box
  size: [0.6, 0.03, 0.7]
  pose:
    xyz: [0.55, 0.12, 0.35]
    rpy: [0.0, 0.0, 0.3]
- name: wall_b
  type: box
  size: [0.6, 0.03, 0.7]
  pose:
    xyz: [-0.2, -0.5, 0.35]
    rpy: [0.0, 0.0, -0.4]
task:
  start: [-1.122, -1.964, 0.02, -0.638, -1.477, 0.037]
  goal: [2.617, -2.256, -1.401, 1.715, 2.118, 1.532]
planning: {time_limit_s: 5.0, seed: 0}
