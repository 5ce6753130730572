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
  start: [-1.324, -2.616, -0.983, -1.681, -1.745, 2.453]
  goal: [-2.462, -2.37, -0.943, -2.457, -0.634, 2.964]
planning: {time_limit_s: 5.0, seed: 0}
