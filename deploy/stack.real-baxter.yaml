# The Motive stack on a real Baxter (docs/real-baxter.md): deploy/stack.yaml with one entry changed.
# The robot side is baxter_bridge (rosbridge to the Baxter SDK) instead of sim_baxter; every other
# entry is the same as in deploy/stack.yaml (tests/baxter_bridge/test_deploy.py checks it).
bus:
  ns: motive        # first key chunk
  robot: baxter     # second key chunk
router:
  config: deploy/zenoh/router.json5
  listen: tcp/127.0.0.1:7447
services:
  - service: ltm          # long-term memory first: the others read it at start
    set: ["seed=experiments/operational/ltm.yaml"]   # loaded only into an empty memory
  - service: baxter_bridge   # robot side (clock master, realtime); was: sim_baxter
    config: deploy/baxter_bridge.yaml
  - service: perception
  - service: motivation
    set: ["drives=experiments/operational/drives.yaml"]
  - service: policies
