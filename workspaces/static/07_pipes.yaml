# Static benchmark workspace 7: horizontal pipes crossing the workspace. Units: m, rad, s.
name: static_07_pipes
description: horizontal pipes crossing the workspace
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: pipe_1
  type: capsule
  size: [0.04, 1.2]
  pose:
    xyz: [0.4, 0.0, 0.4]
    rpy: [1.571, 0.0, 0.0]
- name: pipe_2
  type: capsule
  size: [0.04, 1.2]
  pose:
    xyz: [0.0, 0.4, 0.55]
    rpy: [0.0, 1.571, 0.0]
- name: pipe_3
  type: capsule
  size: [0.035, 0.9]
  pose:
    xyz: [-0.35, 0.0, 0.25]
    rpy: [1.571, 0.0, 0.0]
task:
  start: [0.933, -0.14, 0.017, 1.475, -0.055, -2.661]
  goal: [-2.336, -0.307, -2.225, -2.793, -1.016, 0.592]
planning: {time_limit_s: 5.0, seed: 0}
