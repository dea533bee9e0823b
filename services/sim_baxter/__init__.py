"""sim_baxter: the pybullet Baxter, its world, humans and scenarios behind the robot contract."""
