# Section 4.3 of the paper (operational drives), the Fig. 10 timeline (400 steps):
# light starts high and decays; the robot restores it with the button (lamp switch);
# verification operator ~80-92 arrival (wants to see each stored piece), collection operator
# ~200-225 (brings the basket, waits for basket_target pieces); the button is removed at
# 250; the supply stops at ~345, the table is empty at ~370 (afterwards only a help request
# brings more).
# Positions: m in the robot base frame; bricks 0.04 m cubes (graspable), assembled =
# orange on green. Choices not fixed by the paper are commented. Everything lies where the
# right arm reaches with the gripper pointing down (x <= 0.76, or <= 0.80 for y in
# -0.40..-0.10) and clear of the left arm's home pose in the ceiling view.
name: operational
description: "Section 4.3: assemble orange on green, store (red), verification and collection operators, lamp"
objects:
  - {name: storage, cls: storage_area, xy: [0.62, -0.40]}
  - {name: assembly, cls: assembly_area, xy: [0.72, -0.20]}
  # the lamp switch: 0.05 m, pressed from above; heavy (choice: a switch fixed to the table, not
  # a block: exploration and the designer's push prior for G4 knocked a 0.3 kg button out of
  # the arm's reach in session 2, leaving the room dark for 70 steps)
  - {name: button, cls: button, xy: [0.52, 0.00], jitter: 0.01, graspable: false, mass: 30.0}
  - {name: green_brick_1, cls: green_brick, xy: [0.59, -0.05], jitter: 0.01, yaw_jitter: 0.15}
  - {name: orange_brick_1, cls: orange_brick, xy: [0.66, -0.03], jitter: 0.01, yaw_jitter: 0.15}
  - {name: basket, cls: basket, xy: [0.68, 0.16]}  # not on the table until the collector brings it
basket_xy: [0.68, 0.16]
light:
  initial: 1.0
  decay_per_tick: 0.015   # 1.0 -> 0.25 at tick 50 (mdb_motiven: -2 % of full per step)
  # the helper, when asked, turns the lamp on below this level (choice: a dim room, where the
  # robot's energy drive is near its limit of 0.35, not only a dark one; 0.3 made the first
  # request of each cycle come too early and go unanswered)
  dark_threshold: 0.45
  press_force: 3.0
supply:
  enabled: true           # one loose brick of each colour is kept on the table...
  region_center: [0.62, -0.04]
  region_size: [0.12, 0.12]
  keep: {green_brick: 1, orange_brick: 1}
  refill_delay_ticks: 3   # ...replaced 3 ticks after it was taken
  # pairs the helper brings when asked and no brick is left: one (choice: at our ~20-30 steps a
  # piece, two pairs brought by a helper called for light just as the bricks ran out lasted to
  # step 400, and the robot never ran out, explored or asked again: runs h1-d-8s, h1-e-2s)
  helper_refill: 1
operators:
  - role: verifier
    arrive: {min: 80, max: 92}
    max_stay: 70
    min_shown: 1
  - role: collector
    arrive: {min: 192, max: 208}
    # designer choices (the paper: the basket fills with 5 pieces in ~25 steps at ~17 steps a
    # piece; the authors' code: a basket of 4). Our skills take ~2-3 times longer per piece,
    # so the collector waits for 3 pieces and stays up to 90 ticks before leaving unsatisfied.
    max_stay: 90
    basket_target: 3
helper:
  delay_ticks: 3
  stay_ticks: 4
events:
  - {at: {min: 245, max: 255}, kind: remove_button}
  # the supply stops; the pair already on the table is used up in the next ~15-25 ticks, so
  # the table is empty at ~355-380, the paper's "bricks run out at ~370" (a stop as late as
  # 375 left no time before step 400 for novelty, a request and the refill)
  - {at: {min: 340, max: 355}, kind: bricks_run_out}
