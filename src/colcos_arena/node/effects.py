"""The arena loop's words (``colcos_arena.node.loop``): the phase a trial is in, and what the
loop asks its node to do, plain records that the node turns into publishes, timers, files,
log lines and its exit code."""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass


class Phase(enum.Enum):
    """Where the trial is (``colcos_arena.node.loop`` says what each phase waits for)."""

    STARTING = "starting"
    RUNNING = "running"
    CONFIRMING = "confirming"
    PAUSED = "paused"
    ENDED = "ended"


class Level(enum.Enum):
    """The log level of a line."""

    INFO = "info"
    WARNING = "warning"
    ERROR = "error"


@dataclass(frozen=True)
class Log:
    """Log ``line`` at ``level``."""

    level: Level
    line: str


@dataclass(frozen=True)
class Publish:
    """Publish the step's messages (/clock, image, readings, poses) stamped ``stamp`` (ns)."""

    stamp: int


@dataclass(frozen=True)
class Resend:
    """Send robot ``robot``'s readings of this step again."""

    robot: int


@dataclass(frozen=True)
class AskRecorder:
    """Send the recorder the step barrier's request: ``counts`` (topic, count), the step's
    ``stamp`` (ns)."""

    counts: tuple[tuple[str, int], ...]
    stamp: int


@dataclass(frozen=True)
class SendStatus:
    """Publish ``/arena/status`` with ``values``, a warning if ``warn``, stamped ``stamp``."""

    values: Mapping[str, str]
    warn: bool
    stamp: int


@dataclass(frozen=True)
class Ticks:
    """Call the loop's ``tick`` every ``period_s`` from now on."""

    period_s: float


@dataclass(frozen=True)
class WakeIn:
    """Call the loop's ``wake`` in ``ns`` nanoseconds (a paced step waits for its time)."""

    ns: int


@dataclass(frozen=True)
class WriteResult:
    """Write trial 0's result.json and trajectory.csv (``result_files.write``'s values)."""

    interrupted: bool
    wall_s: float
    real_time_factor: float
    late_commands: int
    resent_readings: int
    rejected: Mapping[str, int]
    phase: str = "trial"
    stopped: str | None = None
    present: Sequence[str] | None = None


@dataclass(frozen=True)
class End:
    """The trial is over: the process exits with ``code`` (after a linger)."""

    code: int


Effect = Log | Publish | Resend | AskRecorder | SendStatus | Ticks | WakeIn | WriteResult | End
