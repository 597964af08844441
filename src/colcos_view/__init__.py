"""The viewers: everything that draws a run, a bag or a running graph. A run directory or a
bag is read into one view of a run (``run_source``, ``bag_source``); its figures, video and
Rerun recording, and the live Rerun view and Foxglove bridge (ROS nodes that only watch the
graph), all draw from one scene model (``colcos_view.scene``). Entry points: ``cli``."""
