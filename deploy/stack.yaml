# The Motive stack on the simulated Baxter: `motive up` starts it under supervisord.
# Swap the robot side by replacing the sim_baxter entry with baxter_bridge (see docs/real-baxter.md);
# nothing else changes.
bus:
  ns: motive        # first key chunk
  robot: baxter     # second key chunk
router:
  config: deploy/zenoh/router.json5
  listen: tcp/127.0.0.1:7447
services:
  - service: ltm          # long-term memory first: the others read it at start
  - service: sim_baxter   # robot side (clock master)
  - service: perception
  - service: motivation
  - service: policies
