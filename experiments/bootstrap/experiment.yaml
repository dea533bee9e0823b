# Section 4.2 / Fig. 7: skill bootstrapping from the cognitive drives only (novelty and
# effectance, equally weighted), on the 4.2 scene. Starts from the bootstrap LTM seed.
name: bootstrap
description: "Fig. 7: push and grasp learned from novelty and effectance"
# the step budget; the run ends earlier once push and grasp are learned (800: the first
# chance effect may come only after ~100 steps of exploration, and two skills follow; measured
# with 600, a seed-1 run learned the push at 567 and another one of the same seed not at all)
steps: 800
seed: 1
wall_timeout: 2400
record: true
# push (an object moved) and grasp (the holding sensor turned on) virtual goals retired
stop_when_retired: ["objects_moved", "delta(holding)"]
stack:
  services:
    - service: ltm
      set: ["db_path={run_dir}/ltm.sqlite", "seed=experiments/bootstrap/ltm.yaml"]
    - service: sim_baxter
      set: ["scenario=bootstrap", "seed={seed}"]
    - service: perception
    - service: motivation
      # retirement: 5 reaches within 120 steps while the world model predicted, on average,
      # 40 % or more of each reach's effect (normalized error < 0.6; services/motivation/effectance.py).
      # 0.6, not 0.5: the pushes the learner makes fast (0.2-0.4 m/s: its push model rates
      # fast highest at contact) move a brick 5-10 cm, and the world model misses those by
      # half or more (error 1.0); measured with 0.5 (session 4, seeds 1 and 3): push goals
      # reached 20 times, whose models had the Fig. 7 shape, were never retired (reach errors
      # 0.24-1.0, mean of five 0.52-0.69); with 0.6 the same reaches retire them at 423 and 430
      # 120, not 80 (session 3) or 50: a push takes the learner 20-30 steps (close the fingers,
      # go behind the object, push; a brick caught on the way is held and put down first).
      # Measured with 80 (session 4, seeds 1 and 3): push goals reached 16 and 20 times were
      # retired at 591 and never; the same reaches retire them at 382 and 477 with 120
      set: ["drives=experiments/bootstrap/drives.yaml", "graph_file=experiments/bootstrap/ltm.yaml", "seed={seed}",
            "effectance.retire_error=0.6", "effectance.retire_reaches=5", "effectance.retire_window=120",
            # a goal not reached for 150 steps is dropped (not mastered): not 80, two goals take
            # turns and one may hold the drive for ~100 steps (measured, seed 1: a push goal made
            # at 46 was pursued only after the grasp goal retired at 119, and abandoned at 126)
            "effectance.abandon_after=150",
            # a dropped goal's effect, when it happens again unpredicted 20 steps later or more,
            # is a new goal (its object may be back in reach; a mastered one waits 100 steps)
            "effectance.recreate_abandoned_after=20",
            # an unmastered virtual goal keeps an interest of at least 0.45 (effectance drive
            # 0.86, above novelty's usual 0.5-0.7) until retired or dropped: 4.2, "the drive
            # is fulfilled if the robot consistently achieves the virtual goal". Measured
            # without it (seed 3): a push goal made with error 0.40 faded to a drive of 0.2
            # once the world model predicted its pushes, was practised 17 times in 150
            # steps and dropped; nothing was learned in the 360 steps after
            "effectance.min_interest=0.45"]
    - service: policies
