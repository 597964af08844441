"""The robot side: the paper's behaviour controller (plain module) and its ROS node."""
