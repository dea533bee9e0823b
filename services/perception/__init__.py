"""Perception: camera images and proprioception to the Percept the cognitive side lives on.

Reads only the robot-side contract (images, camera info, joints, grippers, range, clock);
never simulator state. See docs/perception.md for the pipeline and its parameters.
"""
