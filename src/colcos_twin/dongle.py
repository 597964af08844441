"""The radio dongle the serial bridge opens: a pseudo-terminal, raw and non-blocking on the
twin's side, linked where the bridge looks for its port (``--port``)."""

from __future__ import annotations

import os
import tty
from pathlib import Path


class Dongle:
    """A pseudo-terminal whose far end is linked at ``link`` (an old link is replaced)."""

    def __init__(self, link: Path) -> None:
        self.link = link
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(self.path)
        self.write_failures = 0

    def read(self) -> bytes:
        """Every byte the bridge wrote since the last read (none once it closed its end)."""
        data = b""
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except BlockingIOError:
                break
            except OSError:  # the bridge closed the terminal: nothing to read now
                break
            if not chunk:
                break
            data += chunk
        return data

    def write(self, data: bytes) -> None:
        """Send ``data`` to the bridge; a full or closed terminal counts a write failure."""
        try:
            os.write(self.master, data)
        except (BlockingIOError, OSError):
            self.write_failures += 1

    def close(self) -> None:
        """Close both ends and remove the link."""
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link.is_symlink():
            self.link.unlink()
