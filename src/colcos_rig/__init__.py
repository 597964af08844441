"""Drivers for the real ColCOSPhi-style rig: camera tracker, screen output, robot radio bridge.

The maths and the byte formats are plain modules (``frames``, ``tracking``, ``screen_out``,
``rigconfig``) with no rclpy import; the nodes (``*_node.py``) are thin adapters.
"""
