"""One executable, several commands: the command is the first of the program's own arguments
(``colcos-tracker calibrate FRAME.png``), or a flag among them (``colcos-view --live``).

Plain module: rclpy is imported only to strip the ROS arguments, when a command line is
dispatched, so a command that never starts ROS can be dispatched here as well.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

Command = Callable[[list[str], list[str]], int]
"""A command: ``command(argv, own)`` with the whole command line (program and ROS arguments,
what ``rclpy.init`` takes) and the program's own arguments after the command's word."""


def own_args(argv: Sequence[str]) -> list[str]:
    """The program's own arguments: ``argv`` without the program and the ROS arguments
    (``--ros-args ... [--]``, as ``rclpy.utilities.remove_ros_args`` strips them)."""
    from rclpy.utilities import remove_ros_args

    return list(remove_ros_args(list(argv)))[1:]


def dispatch(argv: Sequence[str], commands: Mapping[str, Command], default: Command, *,
             flags: Mapping[str, Command] | None = None) -> int:
    """Run the command ``argv`` names; returns its exit code.

    ``commands[word]`` runs when ``word`` is the first own argument, with the own arguments
    after it; ``flags[word]`` when ``word`` is any own argument (checked first), with the own
    arguments less that word; else ``default`` with all own arguments.
    """
    line = list(argv)
    own = own_args(line)
    for word, command in (flags or {}).items():
        if word in own:
            rest = list(own)
            rest.remove(word)
            return command(line, rest)
    if own and own[0] in commands:
        return commands[own[0]](line, own[1:])
    return default(line, own)
