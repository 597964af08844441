"""Drivers for the real ColCOSPhi-style rig: camera tracker, screen output, robot radio bridge.

The maths and the byte formats are plain modules with no rclpy import: ``rig_config`` (the
rig YAML), ``markers``, ``detection``, ``calibration``, ``tracker``, ``screen_out``, ``frames``
and ``bridge``; the nodes (``*_node.py``) are thin adapters.
"""
