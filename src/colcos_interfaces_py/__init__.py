"""The colcos contract: topic and service names, QoS, message conventions, robot spec.

Everything two colcos processes must agree on lives here, so that a simulated node can be
swapped for a real driver (camera tracker, robot radio bridge, bag replay) without either
side changing. Only message types from ROS 2 common_interfaces are used.
"""
