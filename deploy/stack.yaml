# The Motive stack on the simulated Baxter: `motive up` starts it under supervisord.
# Swap the robot side by replacing the sim_baxter entry with baxter_bridge (see docs/real-baxter.md);
# nothing on the cognitive side changes.
bus:
  ns: motive        # first key chunk
  robot: baxter     # second key chunk
router:
  config: deploy/zenoh/router.json5
  listen: tcp/127.0.0.1:7447
services:
  - service: ltm          # long-term memory first: the others read it at start
    set: ["seed=experiments/operational/ltm.yaml"]   # loaded only into an empty memory
  - service: sim_baxter   # robot side (clock master; tick 0 once every other service listens)
    set: ["scenario=operational"]
  - service: perception
  - service: motivation
    set: ["drives=experiments/operational/drives.yaml"]
  - service: policies
