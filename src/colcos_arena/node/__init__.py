"""The arena node, ``colcos-arena``: ``arena.py`` holds the ``ArenaNode`` (parameters, the
callbacks, the step loop, the start and the end), ``main.py`` the command line. The node's
ROS side: ``endpoints.py`` (its publishers, subscriptions and services, and the graph
questions of the start-up barrier), ``publish.py`` (one step's messages and the
``/arena/status`` DiagnosticArray) and ``records.py`` (the end of a trial: result.json,
trajectory.csv, the summary lines). The protocols it carries out are plain modules with no
rclpy: ``lockstep.py`` (the robots' answers, resends, deadlines and rejoins), ``startup.py``
(the start-up barrier), ``status.py`` (``/arena/status`` values and the progress line) and
``rig.py`` (rig mode's tracked poses and the ``tracking`` block of result.json).
"""
