"""The Fast DDS profile every colcos participant runs with (``fastdds.xml`` beside this).

Call :func:`use_profile` before ``rclpy.init``: Fast DDS reads the profiles file named by
``FASTRTPS_DEFAULT_PROFILES_FILE`` (Fast DDS 2.x, as in ROS 2 Jazzy) when the first
participant of the process is created. A file you name yourself wins.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILE = Path(__file__).with_name("fastdds.xml")
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def use_profile(environ: MutableMapping[str, str] = os.environ) -> str:
    """Name colcos' profile in ``environ`` unless a profile is named already; return it."""
    return environ.setdefault(PROFILE_ENV, str(PROFILE))
