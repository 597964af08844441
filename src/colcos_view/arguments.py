"""argparse types of the viewers' flags: each refuses a value naming it and what was
expected."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T", int, float)


def positive(kind: str, convert: Callable[[str], T]) -> Callable[[str], T]:
    """``convert(text)``, a finite number > 0 (else an error naming ``kind``)."""
    def parse(text: str) -> T:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {kind}") from None
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {kind}")
        return value
    return parse


def tcp_port(lowest: int) -> Callable[[str], int]:
    """A TCP port ``lowest`` .. 65535 (``lowest`` 0: 0 asks for any free port)."""
    def parse(text: str) -> int:
        try:
            port = int(text)
        except ValueError:
            port = -1
        if not lowest <= port <= 65535:
            raise argparse.ArgumentTypeError(
                f"{text!r}: expected a TCP port {lowest}-65535"
                + (" (0: any free port)" if lowest == 0 else ""))
        return port
    return parse
