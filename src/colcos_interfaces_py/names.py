"""Topic, service, frame and joint names of the colcos graph (one place for every name)."""

from __future__ import annotations

import re

CLOCK = "/clock"
PHEROMONE_IMAGE = "/arena/pheromone_image"
ARENA_STATUS = "/arena/status"
# Keys and values of the arena's status that other nodes act on (the trial's state and time).
STATUS_STATE = "state"
STATUS_SIM_TIME = "sim_time_s"
STATE_WAITING, STATE_RUNNING, STATE_FINISHED = "waiting", "running", "finished"
# Which robots are done, the goal each done robot holds ("robot_2:0, robot_1:1"), which are
# unresponsive, and (rig mode) which have no tracked pose: comma-separated robot names.
STATUS_DONE_ROBOTS = "done_robots"
STATUS_ASSIGNED_GOALS = "assigned_goals"
STATUS_UNRESPONSIVE_ROBOTS = "unresponsive_robots"
STATUS_LOST = "lost"

# Relative names, resolved inside a robot's namespace (/robot_3/colour_sensors ...).
TRACKED_POSE = "tracked_pose"
COLOUR_SENSORS = "colour_sensors"
PROXIMITY = "proximity"
WHEEL_CMD = "wheel_cmd"
RELEASE_PHEROMONE = "release_pheromone"

ARENA_FRAME = "arena"
LEFT_WHEEL = "left_wheel"
RIGHT_WHEEL = "right_wheel"
WHEEL_JOINTS = (LEFT_WHEEL, RIGHT_WHEEL)

ARENA_NODE = "arena"
ROBOT_NODE = "robot"
BAG_RECORDER_NODE = "colcos_bag_recorder"  # colcos-bag record

# The recorder in the lockstep barrier (colcos-arena --wait-for-recorder): the arena's
# counts of one step's messages, and the recorder's confirmation that it has them. Hidden
# names (a part starting with "_"): `colcos-bag record --all` leaves them out.
STEP_SENT = "/arena/_step_sent"
STEP_RECORDED = f"/{BAG_RECORDER_NODE}/_step_recorded"

# The viewers (colcos_view): their nodes, and the channels colcos-foxglove derives from the
# scene model beside the graph's own topics (Foxglove channels, not ROS topics).
FOXGLOVE_NODE = "foxglove_bridge"
LIVE_VIEW_NODE = "colcos_view"
SCENE_CHANNEL = "/colcos/scene"
TF_CHANNEL = "/colcos/tf"
SCREEN_JPEG_CHANNEL = "/colcos/pheromone_image/compressed"

# Rig drivers (colcos_rig). Each publishes its status on the node's private topic, so a
# renamed node (``-r __node:=serial_bridge_2``) gets its own (``/serial_bridge_2/status``).
TRACKER_NODE = "tracker"
SERIAL_BRIDGE_NODE = "serial_bridge"
NODE_STATUS = "~/status"
TRACKER_STATUS = f"/{TRACKER_NODE}/status"
DISPLAY_NODE = "display"
# What the display shows, as it shows it (markers included), at a low rate: for remote
# monitoring, and the twin's screen light in a rehearsal.
DISPLAY_SURFACE = f"/{DISPLAY_NODE}/surface"
CAMERA_IMAGE = "/camera/image_raw"  # the tracker's default image_topic

# The rehearsal twin (colcos_twin): the bodies' true poses (geometry_msgs/PoseArray, frame
# arena, robot_1 .. robot_N in order), for measuring the tracker; no driver reads them.
TWIN_NODE = "twin"
TWIN_TRUTH = f"/{TWIN_NODE}/true_poses"
SERIAL_BRIDGE_STATUS = f"/{SERIAL_BRIDGE_NODE}/status"

_ROBOT = r"robot_([1-9][0-9]*)"  # a robot's name; its number in the group
_ROBOT_RE = re.compile(rf"^{_ROBOT}$")
_ROBOT_TOPIC_RE = re.compile(rf"^/({_ROBOT})/([^/]+)$")


def robot_name(index: int) -> str:
    """Name of robot ``index`` (1-based): ``robot_1`` ... ``robot_N``."""
    if index < 1:
        raise ValueError(f"robot index {index!r} must be >= 1")
    return f"robot_{index}"


def is_robot(name: str) -> bool:
    """Whether ``name`` is a robot's name as :func:`robot_name` writes it (``robot_3``)."""
    return _ROBOT_RE.fullmatch(name) is not None  # fullmatch: no trailing newline either


def robot_index(name: str) -> int:
    """Inverse of :func:`robot_name`; accepts ``robot_3`` or ``/robot_3``."""
    match = _ROBOT_RE.match(name.strip("/"))
    if match is None:
        raise ValueError(f"robot name {name!r} is not of the form robot_<n> with n >= 1")
    return int(match.group(1))


def robot_topic(robot: str, relative: str) -> str:
    """Absolute name of a robot's topic or service, e.g. ``/robot_3/wheel_cmd``."""
    return f"/{robot.strip('/')}/{relative}"


def split_robot_topic(topic: str) -> tuple[str, str] | None:
    """Inverse of :func:`robot_topic` for a name of the graph: ``/robot_3/wheel_cmd`` is
    ``("robot_3", "wheel_cmd")``; None for a name that is no robot's topic (``/arena/status``,
    ``/robot_0/wheel_cmd``, ``/robot_3/a/b``)."""
    match = _ROBOT_TOPIC_RE.match(topic)
    return None if match is None else (match.group(1), match.group(3))


def base_link(robot: str) -> str:
    """Frame of a robot's body, used as the frame of its sensor readings."""
    return f"{robot.strip('/')}/base_link"
