"""Experiments: the paper's sweeps (and users' own) over the batch engine or the ROS system."""
