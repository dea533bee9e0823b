# Drives of the operational experiment (paper section 4.3; Table 1; Fig. 6 and 9).
# Read by services/motivation (spec: services/motivation/spec.py). Every drive maps an input
# (a percept scalar of docs/contract.md section 4, an internal scalar of the motivation, or an
# expression of motive/expr.py over them) through a function, normalizes it to [0, 1] and
# weights it by its coefficient. The coefficients are those of case b of Fig. 9 (the one the
# paper keeps): only their ORDER matters (human 0.95 > task 0.85, energy 1.0 > task).
# The Fig. 9 sweep overrides them with `--set coefficients.<drive>=<value>`.
#
# What makes "only the order matters" true (Fig. 9), the design choices of this file:
# - selection `drive_first` (experiment.yaml sets it on the motivation): the drive with the
#   highest c_j * D_j that has an available goal takes control (section 2: "the drive with
#   the highest weighted value takes control"), then its most activated available goal. A
#   drive with no available goal passes control on (4.3.4: no bricks -> novelty).
# - every operational drive is 1 ("fully active") whenever its need is plainly unmet: the
#   task drive always, except on the step a piece is stored (no lingering satiation); the
#   human drive while a human waits; the energy drive once the light is below 0.35, where
#   the cameras stop being fully reliable (and 0 above 0.5). Two unmet needs then compare by their
#   coefficients alone, whatever the values.
version: 1
doc: Operational drives (task, human, energy, maintenance, integrity) and the cognitive drives
drives:

  task:
    kind: operational
    need: an assembled piece placed in the storage area
    # The paper: opD_task = 1 - assembled_detector * in_storage, "resetting to 0 the two sensor
    # values after the time point at which the drive is minimized". The product is 1 exactly
    # on the step a NEW assembled piece arrives in storage and the reset makes it 0 again at
    # once; with our percept (docs/contract.md s. 4: `assembled` is a piece still OUTSIDE
    # storage, `pieces_in_storage` a count) that sensor is the rising count below. Using the
    # contract's `assembled * in_storage` literally would keep the drive at 0 while one piece
    # is stored and the next one is being assembled.
    input: "delta(pieces_in_storage) > 0.5"
    function: {type: linear, slope: -1.0, offset: 1.0}   # 1 - assembled*in_storage
    coefficient: 0.85
    regulation:
      type: homeostatic
      # satiated by the storing itself: D_f is 0 on the step a piece arrives in storage and 1
      # again on the next ("resetting to 0 the two sensor values after the time point at
      # which the drive is minimized", 4.3.2). No fade: a satiation that lasted ~10 steps
      # (session 1) let the human and energy drives in after every stored piece even with
      # c_task above theirs, so the behaviour depended on the cycle time, not on the order.
      below: 0.05
      fade: {shape: linear, steps: 0}

  human:
    kind: operational
    need: the humans present are satisfied
    # High while a human is present and has not shown a thumbs-up; 0 with nobody present
    # (4.3: "this drive will affect the operation of the robot only when there are humans
    # nearby"). The thumbs-up marker is only shown while the human is satisfied.
    input: "human_present * (1 - thumbs_up)"
    function: {type: linear}
    coefficient: 0.95
    regulation:
      type: homeostatic
      # the need is met by the thumbs-up (not by the human leaving): rising edge of thumbs_up
      satisfied: "thumbs_up > 0.5"
      # a satisfied operator who lingers (or comes back at once) is not served again for a
      # while: 10 steps
      fade: {shape: linear, steps: 10}

  energy:
    kind: operational
    need: enough ambient light for the cameras
    # Fig. 6-right (and Fig. 3-left): opD_e = a^(b e), decreasing in the light level. The
    # authors' code used 0.8^(light/10) with light in lux (1000 when the lamp is on); our
    # `light` is in [0, 1], and b = 10 keeps the curve's shape over that range.
    input: light
    function: {type: power, a: 0.8, b: 10.0}
    # 0.8^5 = 0.328 at light 0.5 -> 0 (a bright room: the drive is 0 above light 0.5, as the
    # authors' curve, which is ~0 until the last 15 % of the lamp's range); 0.8^3.5 = 0.458 at
    # light 0.35 -> 1 (the drive limit, below it the camera images get noisy and objects start
    # to be missed). A stronger energy drive takes control between light ~0.37 (c_task /
    # c_energy 0.85) and 0.35 (equal), while the robot still sees; a weaker one never beats a
    # task drive that has an available goal.
    # History: session 1 normalized to 1 only at light 0, so a fully active task drive (0.85)
    # was beaten only below light 0.065, when the robot no longer sees: the order of c_energy
    # and c_task made no difference. Sessions 2-3 had lo at full light (0.107): the drive rose
    # from the moment the lamp went on, so whenever the task drive had no goal (the bricks
    # run out, Fig. 10 at ~370) the energy drive (0.3-0.7 by then) outranked novelty (~0.2)
    # and asked for light instead of novelty taking over.
    normalize: {lo: 0.327680, hi: 0.457947}
    coefficient: 1.0
    regulation:
      type: homeostatic
      # met when the lamp goes on (the light jumps up); the drive is ~0 at full light anyway,
      # a 3-step satiation only rides over the sensor settling
      satisfied: "delta(light) > 0.1"
      fade: {shape: linear, steps: 3}

  maintenance:
    kind: operational
    need: preventive maintenance after a number of operating hours (Table 1)
    # operating hours with a threshold (3.1): 0 up to 8 h, then rising to 1 over 30 min. A
    # 400-step run lasts 400 s of robot time, so it stays 0 in the paper's experiments.
    input: operating_time
    function: {type: piecewise, points: [[0, 0], [28800, 0], [30600, 1]]}
    coefficient: 0.3   # low: finish pending work first ("finish every pending task")
    regulation:
      type: homeostatic
      satisfied: "delta(operating_time) < 0"   # the hour counter was reset by maintenance
      fade: {shape: linear, steps: 0}

  integrity:
    kind: operational
    need: no pain (integrity preservation, Table 1)
    # opD_i = tanh(a I_m) (3.1, Fig. 3-right) on the motor effort in [0, 1]; a = 2 gives 0.46 at
    # half the effort limit and 0.96 at the limit.
    input: motor_effort
    function: {type: tanh, a: 2.0}
    coefficient: 0.2   # low: no goal reduces it in these experiments; it is monitored
    regulation:
      type: homeostatic   # zero pain is reachable; no satiation, it follows the effort
      below: 0.05
      fade: {shape: linear, steps: 0}

  novelty:
    kind: cognitive
    need: once-interesting states (novelty, 4.2)
    # cgD_o = 1 - Nov, with Nov the normalized novelty of the current state against the
    # trajectory buffer (services/motivation/novelty.py: M 20, N 25, n 0.5)
    input: novelty
    function: {type: linear, slope: -1.0, offset: 1.0}
    coefficient: 0.6
    regulation:
      type: heterostatic   # one can always seek more novelty: never zero
      floor: 0.05
      reduced_delta: 0.5

  effectance:
    kind: cognitive
    need: temporarily-interesting states (effectance, 4.2)
    # Fig. 6-left: rises with the world model's prediction error e, ~0 when the effect is
    # predicted. A logistic centred at e = 0.3 (the effect threshold of effectance.py and of
    # goal G2): 0.03 at e = 0, 0.5 at 0.3, 0.97 at 0.6.
    # e: the latest prediction error only. In 4.3 the skills are already learned (the LTM
    # holds their goals and utility models); here effectance reacts to a surprise for a step
    # and does not stay on an unmastered virtual goal (`virtual_error`, as in the bootstrap
    # experiment): with c_effectance 1.0 a lingering virtual goal would outrank the task,
    # the humans and the light whenever the executive's world model is imperfect, and
    # Fig. 9 says the behaviour depends only on the order of those three coefficients.
    input: prediction_error
    function: {type: logistic, k: 12.0, x0: 0.3}
    # no virtual goals here: 4.3 starts from learned skills, and a virtual goal fed by this
    # drive (c 1.0) would take the robot away from the task and the operators each time the
    # executive's world model is surprised. Its only goal is then G2, which is reached
    # (unavailable) exactly while the error is high, so effectance rarely takes control.
    virtual_goals: false
    coefficient: 1.0
    regulation:
      type: heterostatic
      floor: 0.01
      reduced_delta: 0.4
