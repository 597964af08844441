"""The far end of one radio dongle: the robots' firmware as the PC's serial port meets it.

Bytes in (the PC's command frames), bytes out (telemetry frames), no I/O; times are seconds
on the twin's clock (``now_s``, from its start, as ``Silent.from_s``). The PC's bytes are
split into command frames (``frames.FrameParser``); each frame then crosses the air on its
own, in either direction: lost with probability ``loss``, else with probability
``corruption`` one byte replaced by another value, and delayed by ``latency_s``. A
corrupted byte in the header or trailer gets the frame dropped by the receiving parser (the
firmware's here, the serial bridge's for telemetry: ``bad_trailer``/``skipped_bytes``); one
in the payload goes unnoticed unless it breaks the opcode, since the format has no checksum
(a changed ID, speed or colour count is taken as sent).

The firmware decodes each arriving frame (``frames.decode_command``): ``MWS`` sets the
wheels of its robot (ID 200: every robot), ``DR n`` queues n telemetry replies, made from
``make_telemetry`` at the first :meth:`RadioTwin.due` at or after the request's arrival and
reaching the PC ``latency_s`` after it. A robot that gets no ``MWS`` for ``command_timeout_s`` stops
its wheels by itself (the firmware watchdog of docs/rig.md). A ``Silent`` robot, from its
``from_s``, takes no frame and sends none (its watchdog still runs). Whatever cannot be
used is counted (:meth:`RadioTwin.status`) and dropped, never raised.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from colcos_rig import frames
from colcos_rig.errors import FrameError
from colcos_twin.config import RadioSettings, Silent
from colcos_twin.errors import TwinConfigError, TwinError

class RadioTwin:
    """The robots ``ids`` (name -> radio ID) behind one dongle, with its impairments."""

    def __init__(self, ids: Mapping[str, int], settings: RadioSettings,
                 silent: Sequence[Silent], rng: np.random.Generator,
                 faults_from_s: float = 0.0) -> None:
        by_id: dict[int, str] = {}
        for name, rid in ids.items():
            if isinstance(rid, bool) or not isinstance(rid, int) or not 0 <= rid <= 255 \
                    or rid == frames.BROADCAST_ID or rid in by_id:
                raise TwinConfigError(f"radio ID {name}={rid!r}: expected 0 .. 255, not "
                                      f"{frames.BROADCAST_ID} (broadcast), once each")
            by_id[rid] = name
        silent_from: dict[str, float] = {}
        for s in silent:
            if s.robot not in ids:
                raise TwinConfigError(f"silent robot {s.robot!r} is not on this radio "
                                      f"({', '.join(ids) or 'no robots'})")
            silent_from[s.robot] = min(s.from_s, silent_from.get(s.robot, math.inf))
        self._silent_base = silent_from  # from_s of each silent robot
        self.ids = dict(ids)
        self.settings = settings
        self.rng = rng
        self._by_id = dict(sorted(by_id.items()))
        self._silent_from: dict[str, float] = {}
        self.start_faults(faults_from_s)
        self._parser = frames.FrameParser(frames.COMMAND_FRAME_LEN)
        self._counts: Counter[str] = Counter()
        self._seq = 0  # arrival order of frames with equal times
        self._to_robot: list[tuple[float, int, bytes]] = []  # (arrival, seq, frame)
        self._replies: list[tuple[float, int, str]] = []  # (requested at, seq, robot)
        self._to_pc: list[tuple[float, int, bytes]] = []  # (arrival at the PC, seq, frame)
        self._wheels = {name: (0.0, 0.0) for name in ids}
        self._last_command: dict[str, float] = {}

    def start_faults(self, at_s: float) -> None:
        """Count the silent robots' ``from_s`` from ``at_s`` (radio time; ``math.inf``:
        not yet, e.g. until a trial starts)."""
        self._silent_from = {robot: at_s + from_s
                             for robot, from_s in self._silent_base.items()}

    def wheels(self, robot: str) -> tuple[float, float]:
        """(left, right) rad/s the robot's firmware runs, as of the last call with a time."""
        return self._wheels[robot]

    def requested(self, robot: str) -> bool:
        """The robot has taken a telemetry request (the PC has started polling it)."""
        return self._counts[f"requests {robot}"] > 0

    def commands(self, robot: str) -> int:
        """``MWS`` frames the robot has taken so far (a changed count: a new command)."""
        return self._counts[f"commands {robot}"]

    def silent(self, robot: str, now_s: float) -> bool:
        """True once the robot's radio is silent."""
        return now_s >= self._silent_from.get(robot, math.inf)

    def receive(self, data: bytes, now_s: float) -> None:
        """Bytes the PC wrote at ``now_s``: their frames go on the air."""
        self.advance(now_s)
        for payload in self._parser.feed(data):
            sent = self._air(frames.frame(payload), "to_robot")
            if sent is not None:
                heapq.heappush(self._to_robot, (now_s + self.settings.latency_s, self._next(),
                                                sent))
        self.advance(now_s)

    def advance(self, now_s: float) -> None:
        """Deliver the command frames whose time has come; stop robots whose last ``MWS``
        is ``command_timeout_s`` old."""
        if not math.isfinite(now_s):
            raise TwinError(f"radio time {now_s!r} s: expected a finite number")
        while self._to_robot and self._to_robot[0][0] <= now_s:
            at, _, data = heapq.heappop(self._to_robot)
            self._watchdog(at)
            self._firmware(data, at)
        self._watchdog(now_s)

    def due(self, now_s: float,
            make_telemetry: Callable[[str], frames.Telemetry]) -> bytes:
        """The telemetry bytes that reach the PC by ``now_s``, in order of arrival.

        Replies whose request has arrived are made now (``make_telemetry(robot)``; the
        record's ``robot_id`` is set to the robot's radio ID) and reach the PC
        ``latency_s`` after the request's arrival (the robot answers as the request comes,
        so a request taken before the robot fell silent is answered).
        """
        self.advance(now_s)
        while self._replies and self._replies[0][0] <= now_s:
            at, _, robot = heapq.heappop(self._replies)
            record = dataclasses.replace(make_telemetry(robot), robot_id=self.ids[robot])
            try:
                data = frames.encode_telemetry(record)
            except FrameError as err:
                raise TwinError(f"{robot}'s telemetry cannot be sent: {err}") from err
            self._counts[f"telemetry {robot}"] += 1
            sent = self._air(data, "to_pc")
            if sent is not None:
                heapq.heappush(self._to_pc, (at + self.settings.latency_s, self._next(), sent))
        out = bytearray()
        while self._to_pc and self._to_pc[0][0] <= now_s:
            out += heapq.heappop(self._to_pc)[2]
            self._counts["to_pc sent"] += 1
        return bytes(out)

    def status(self) -> dict[str, int]:
        """Counts: frames each way (PC -> robot ``to_robot``: good, malformed and skipped
        bytes as parsed, lost, corrupted (of which in header or trailer), undecodable,
        unknown IDs, other opcodes, bad arguments, not taken by a silent robot; robot -> PC
        ``to_pc``: made, lost, corrupted (of which in header or trailer), sent) and per robot
        ``commands`` (MWS taken), ``requests`` (DR taken), ``telemetry`` (replies made) and
        watchdog ``stops``."""
        keys = ["to_robot frames", "to_robot bad_trailer", "to_robot short_frame",
                "to_robot skipped_bytes", "to_robot lost", "to_robot corrupted",
                "to_robot corrupted_framing", "to_robot undecodable", "to_robot unknown_id",
                "to_robot other_opcode", "to_robot bad_args", "to_robot silent",
                "to_pc frames", "to_pc lost", "to_pc corrupted", "to_pc corrupted_framing",
                "to_pc sent"]
        parsed = {f"to_robot {k}": v for k, v in self._parser.counts.items()}
        values = {k: parsed.get(k, self._counts[k]) for k in keys}
        for robot in self.ids:
            for what in ("commands", "requests", "telemetry", "stops"):
                values[f"{what} {robot}"] = self._counts[f"{what} {robot}"]
        return values

    def _watchdog(self, now_s: float) -> None:
        """Stop the wheels of robots whose last ``MWS`` came ``command_timeout_s`` ago."""
        timeout = self.settings.command_timeout_s
        if timeout > 0.0:
            for robot, last in self._last_command.items():
                if now_s >= last + timeout and self._wheels[robot] != (0.0, 0.0):
                    self._wheels[robot] = (0.0, 0.0)
                    self._counts[f"stops {robot}"] += 1

    def _next(self) -> int:
        self._seq += 1
        return self._seq

    def _air(self, data: bytes, way: str) -> bytes | None:
        """One frame across the air: None if lost, else as it arrives (maybe corrupted)."""
        if way == "to_pc":
            self._counts["to_pc frames"] += 1
        lost = self.rng.random() < self.settings.loss
        corrupt = self.rng.random() < self.settings.corruption
        if lost:
            self._counts[f"{way} lost"] += 1
            return None
        if not corrupt:
            return data
        at = int(self.rng.integers(len(data)))
        changed = bytearray(data)
        changed[at] = (changed[at] + int(self.rng.integers(1, 256))) % 256
        self._counts[f"{way} corrupted"] += 1
        if at < len(frames.HEADER) or at >= len(data) - len(frames.TRAILER):
            self._counts[f"{way} corrupted_framing"] += 1
        return bytes(changed)

    def _firmware(self, data: bytes, at: float) -> None:
        """A command frame arriving at ``at``, as the robots' firmware takes it."""
        try:
            command = frames.decode_command(data)
        except FrameError:
            self._counts["to_robot undecodable"] += 1
            return
        if command.robot_id == frames.BROADCAST_ID:
            robots = list(self._by_id.values())
        elif command.robot_id in self._by_id:
            robots = [self._by_id[command.robot_id]]
        else:
            self._counts["to_robot unknown_id"] += 1
            return
        listening = [r for r in robots if not self.silent(r, at)]
        if len(listening) < len(robots):
            self._counts["to_robot silent"] += 1
        if command.opcode is frames.Opcode.WHEEL_SPEEDS:
            left, right = command.floats(2)
            if not (math.isfinite(left) and math.isfinite(right)):
                self._counts["to_robot bad_args"] += 1
                return
            for robot in listening:
                self._wheels[robot] = (left, right)
                self._last_command[robot] = at
                self._counts[f"commands {robot}"] += 1
        elif command.opcode is frames.Opcode.REQUEST_TELEMETRY:
            count = command.args[0]
            if count == 0:
                self._counts["to_robot bad_args"] += 1
                return
            for robot in listening:
                self._counts[f"requests {robot}"] += 1
                for _ in range(count):
                    heapq.heappush(self._replies, (at, self._next(), robot))
        else:
            self._counts["to_robot other_opcode"] += 1
