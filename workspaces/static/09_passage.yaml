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
  start: [0.332, -0.156, -0.645, -0.736, -1.069, 2.46]
  goal: [2.608, -2.999, 1.423, -1.291, -0.107, 0.401]
planning: {time_limit_s: 5.0, seed: 0}
