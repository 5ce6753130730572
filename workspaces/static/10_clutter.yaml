# Static benchmark workspace 10: mixed clutter of boxes, a sphere and a cylinder. Units: m, rad, s.
name: static_10_clutter
description: mixed clutter of boxes, a sphere and a cylinder
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: box_a
  type: box
  size: [0.18, 0.18, 0.25]
  pose:
    xyz: [0.5, 0.15, 0.125]
    rpy: [0.0, 0.0, 0.0]
- name: ball
  type: sphere
  size: [0.09]
  pose:
    xyz: [0.3, -0.35, 0.4]
- name: post
  type: cylinder
  size: [0.04, 0.8]
  pose:
    xyz: [-0.3, -0.3, 0.4]
    rpy: [0.0, 0.0, 0.0]
- name: slab
  type: box
  size: [0.4, 0.2, 0.03]
  pose:
    xyz: [0.0, 0.5, 0.6]
    rpy: [0.0, 0.0, 0.0]
- name: box_b
  type: box
  size: [0.12, 0.3, 0.18]
  pose:
    xyz: [-0.45, 0.2, 0.09]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [0.844, -0.484, -0.612, 0.04, -0.234, 0.782]
  goal: [2.065, -2.546, 2.438, -0.478, -0.248, -2.757]
planning: {time_limit_s: 5.0, seed: 0}
