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
      # retirement: 5 reaches within 80 steps while the world model predicted, on average,
      # more than half of each reach's effect (normalized error < 0.5; services/motivation/effectance.py).
      # 80, not 50: two virtual goals share the effectance drive and take turns, so a goal is
      # practised about half of the time (measured: a push goal reached 15 times in 250 steps)
      set: ["drives=experiments/bootstrap/drives.yaml", "graph_file=experiments/bootstrap/ltm.yaml", "seed={seed}",
            "effectance.retire_error=0.5", "effectance.retire_reaches=5", "effectance.retire_window=80",
            # a goal not reached for 150 steps is dropped (not mastered): not 80, two goals take
            # turns and one may hold the drive for ~100 steps (measured, seed 1: a push goal made
            # at 46 was pursued only after the grasp goal retired at 119, and abandoned at 126)
            "effectance.abandon_after=150",
            # a dropped goal's effect, when it happens again unpredicted 20 steps later or more,
            # is a new goal (its object may be back in reach; a mastered one waits 100 steps)
            "effectance.recreate_abandoned_after=20"]
    - service: policies
