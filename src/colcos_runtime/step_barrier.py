"""The messages of the recorder's part in the lockstep barrier, for the arena and the
recorder alike (docs/interfaces.md, "The recorder in the lockstep barrier").

``names.STEP_SENT`` (diagnostic_msgs/DiagnosticArray, stamped with the step): one status
``colcos step`` whose key-values are, per topic, how many messages the arena has sent on it
(its publishers) or taken from it (the robots' wheel_cmd) since it started.
``names.STEP_RECORDED`` (std_msgs/UInt64): the sum of the counts of a request whose every
recorded topic the recorder has taken at least that many messages of.
"""

from __future__ import annotations

from collections.abc import Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import UInt64

from colcos_interfaces_py import codec

STATUS_NAME = "colcos step"


def request(counts: Iterable[tuple[str, int]], stamp_ns: int) -> DiagnosticArray:
    """The request of the step stamped ``stamp_ns``: ``counts`` as (topic, count)."""
    msg = DiagnosticArray(status=[DiagnosticStatus(
        level=DiagnosticStatus.OK, name=STATUS_NAME,
        values=[KeyValue(key=topic, value=str(count)) for topic, count in counts])])
    msg.header.stamp = codec.time_msg(stamp_ns)
    return msg


def request_counts(msg: DiagnosticArray) -> dict[str, int]:
    """The (topic: count) of a request.

    Raises:
        ValueError: ``msg`` is not a request (no ``colcos step`` status, or a count that
            is not an integer >= 0).
    """
    for status in msg.status:
        if status.name == STATUS_NAME:
            counts = {kv.key: int(kv.value) for kv in status.values}
            bad = [t for t, c in counts.items() if c < 0]
            if bad:
                raise ValueError(f"step request counts of {bad!r} must be >= 0")
            return counts
    raise ValueError(f"step request without a {STATUS_NAME!r} status: "
                     f"{[s.name for s in msg.status]!r}")


def confirmation(total: int) -> UInt64:
    """The recorder's answer to a request whose counts sum to ``total``."""
    return UInt64(data=total)
