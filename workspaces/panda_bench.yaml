# A Franka Panda (example-robot-data's "panda") at a bench: its planning group is the SRDF's arm
# (seven joints); the fingers are locked open. Units: m, rad, s.
name: panda_bench
description: a Panda reaching across a divider on its bench
robot:
  model: panda
  locked: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
obstacles:
- name: workstation
  type: box
  size: [1.6, 1.6, 0.04]
  pose: {xyz: [0.3, 0.0, -0.02], rpy: [0.0, 0.0, 0.0]}
- name: divider
  type: box
  size: [0.4, 0.03, 0.45]
  pose: {xyz: [0.55, 0.0, 0.225], rpy: [0.0, 0.0, 0.0]}
task:
  start: [1.326, 1.278, -1.128, -0.821, 1.112, 1.387, -1.821]
  goal: [-0.775, 0.251, 0.42, -2.226, 1.359, 3.723, 0.554]
planning: {time_limit_s: 5.0, seed: 0}
