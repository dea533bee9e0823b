# Section 4.3 / Fig. 10: the operational run. Starts from the Fig. 8 LTM seed
# (experiments/operational/ltm.yaml), a fresh memory per run (db in the run directory).
name: operational
description: "Fig. 10: light decay, verification and collection operators, button removed, bricks run out"
steps: 400
seed: 1
wall_timeout: 1800
record: true
stack:
  services:
    - service: ltm
      set: ["db_path={run_dir}/ltm.sqlite", "seed=experiments/operational/ltm.yaml"]
    - service: sim_baxter
      # physics at 60 Hz, not the simulator's 120: the real-time factor (docs/performance.md,
      # "Whole stack", session 5); measured at 60 Hz: Fig. 9 28 of 28 runs, Fig. 10 stages and
      # the skill trials as at 120 Hz (docs/experiments.md). Bootstrap keeps 120 Hz (one of four
      # 60 Hz runs missed the push's Fig. 7 shape).
      set: ["scenario=operational", "seed={seed}", "physics_hz=60"]
    - service: perception
    - service: motivation
      # drive_first: the strongest drive with an available goal takes control (drives.yaml);
      # context_grace 2: the goal pursued survives a 1-2 step flicker of its context (the arm
      # hiding the basket or a piece from the ceiling camera flipped G5/G10 and G8/G11 each tick)
      set: ["drives=experiments/operational/drives.yaml", "seed={seed}", "selection=drive_first",
            "context_grace=2"]
    - service: policies
