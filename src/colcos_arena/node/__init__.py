"""The arena node, ``colcos-arena``: ``arena.py`` holds the ``ArenaNode`` (its endpoints,
timers and logging, turning the loop's effects into messages), ``main.py`` the command line.
The trial runs in ``loop.py``, a plain module with no rclpy: one phase, events in and effects
out (``effects.py``), over ``single.py`` (the batch of one and what the arena keeps beside
it). The protocols it carries out are plain modules too: ``answers.py`` (the robots'
answers, resends, deadlines and rejoins), ``step_barrier.py`` (the recorder's confirmation of
each lockstep step), ``startup.py`` (the start-up barrier), ``pacing.py`` (``--pace``),
``status.py`` (``/arena/status`` values and the progress line) and ``rig.py`` (rig mode's
tracked poses and the ``tracking`` block of result.json). The node's ROS side:
``endpoints.py`` (its publishers, subscriptions and services, and the graph questions of the
start-up barrier), ``publish.py`` (one step's messages and the ``/arena/status``
DiagnosticArray), ``knobs.py`` (its parameters) and ``result_files.py`` (the end of a trial:
result.json, trajectory.csv, the summary lines).
"""
