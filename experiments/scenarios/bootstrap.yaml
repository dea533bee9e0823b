# Section 4.2 of the paper (bootstrapping skills): only novelty and effectance drive the
# robot. The green block can be grasped; the orange block, the button and the box are too
# small to grasp (narrower than the closed finger gap, 0.024 m: they slip); all can be pushed.
# Positions: m in the robot base frame (x forward, y left); objects rest on the table top
# (z = -0.18). Sizes [x, y, z] m. Colours: docs/contract.md "The experiment world".
name: bootstrap
description: "Section 4.2: green block (graspable), orange block, button, box (too small to grasp); all pushable"
objects:
  - {name: green_block, cls: green_brick, xy: [0.72, -0.22], jitter: 0.03, yaw_jitter: 0.15}
  - {name: orange_block, cls: orange_brick, xy: [0.72, -0.04], jitter: 0.03, size: [0.02, 0.02, 0.02], mass: 0.03}
  - {name: button, cls: button, xy: [0.62, 0.06], jitter: 0.02, size: [0.022, 0.022, 0.02], mass: 0.05}
  - {name: box, cls: box, xy: [0.68, -0.36], jitter: 0.03, size: [0.022, 0.022, 0.03], mass: 0.05}
# a brick that falls off the table is replaced (a person puts a new one down): the robot
# keeps something to learn on. Not while one is held: the delay is longer than a grasp.
supply:
  enabled: true
  region_center: [0.70, -0.14]
  region_size: [0.12, 0.20]
  keep: {green_brick: 1, orange_brick: 1}
  refill_delay_ticks: 15
  max_bricks: 3
light:
  initial: 1.0
  decay_per_tick: 0.0   # the light plays no part in 4.2
