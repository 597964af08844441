"""Viewers of a running deployment: the Foxglove WebSocket bridge (``colcos-foxglove``) and
the live Rerun view (``colcos-view --live``). ROS nodes that only watch the graph; the
things they draw come from the lab's scene model (``colcos_experiments.scene``)."""
