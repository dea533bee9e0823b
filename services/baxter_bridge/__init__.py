"""baxter_bridge: the robot-side contract served by a real Baxter through rosbridge (roslibpy).

It maps the Baxter SDK (ROS 1) topics to the Motive keys of docs/contract.md and back,
and is the clock master in realtime mode. See docs/real-baxter.md.
"""
