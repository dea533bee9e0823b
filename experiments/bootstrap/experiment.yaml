# Section 4.2 / Fig. 7: skill bootstrapping from the cognitive drives only (novelty and
# effectance, equally weighted), on the 4.2 scene. Starts from the bootstrap LTM seed.
name: bootstrap
description: "Fig. 7: push and grasp learned from novelty and effectance"
steps: 400  # the step budget; the run ends earlier once push and grasp are learned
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
      # retirement: 5 reaches within 50 steps while the world model predicted, on average,
      # more than half of each reach's effect (normalized error < 0.5; services/motivation/effectance.py)
      set: ["drives=experiments/bootstrap/drives.yaml", "graph_file=experiments/bootstrap/ltm.yaml", "seed={seed}",
            "effectance.retire_error=0.5", "effectance.retire_reaches=5", "effectance.retire_window=50",
            "effectance.abandon_after=80"]  # a goal not reached for 80 steps is dropped (not mastered)
    - service: policies
