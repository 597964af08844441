"""The arena node, ``colcos-arena``: ``arena.py`` holds the ``ArenaNode`` (its ROS wiring
only: publishers, subscriptions, services, timers, parameters), ``main.py`` the command line;
the protocols it carries out are plain modules with no rclpy: ``lockstep.py`` (the robots'
answers, resends, deadlines and rejoins), ``startup.py`` (the start-up barrier),
``status.py`` (``/arena/status`` and the progress line) and ``rig.py`` (rig mode's tracked
poses and the ``tracking`` block of result.json).
"""
