"""A headless Chromium driven over the DevTools protocol: open a page, take screenshots.

Chromium's ``--screenshot`` fires before a WebAssembly viewer has loaded, so the page is
opened over the DevTools protocol and screenshots are polled. The real binary is launched
(Debian's /usr/bin wrapper does not exec, and killing it leaves the browser running) in a
process group of its own, killed on exit. Rendering goes through ANGLE on SwiftShader.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import signal
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

CHROMIUM = Path("/usr/lib/chromium/chromium-headless-shell")
FLAGS = ("--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-gpu-compositing", "--remote-debugging-address=127.0.0.1")


def poll_screenshots(url: str, port: int, until: Callable[[np.ndarray], bool],
                     timeout_s: float = 90.0, every_s: float = 3.0,
                     size: tuple[int, int] = (1280, 720)) -> np.ndarray:
    """Open ``url`` and screenshot it (RGB ``[H, W, 3]``) every ``every_s`` until ``until``
    accepts one or ``timeout_s`` passes; returns the last screenshot."""
    with tempfile.TemporaryDirectory(prefix="colcos-chromium-") as profile:
        proc = subprocess.Popen(
            [str(CHROMIUM), *FLAGS, f"--remote-debugging-port={port}",
             f"--window-size={size[0]},{size[1]}", f"--user-data-dir={profile}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True)
        try:
            return asyncio.run(_drive(url, port, until, timeout_s, every_s))
        finally:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _page_socket(port: int, timeout_s: float = 30.0) -> str:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                targets = json.load(r)
            return str(next(t for t in targets if t["type"] == "page")["webSocketDebuggerUrl"])
        except (OSError, StopIteration, ValueError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


async def _drive(url: str, port: int, until: Callable[[np.ndarray], bool], timeout_s: float,
                 every_s: float) -> np.ndarray:
    import websockets

    async with websockets.connect(_page_socket(port), max_size=2 ** 28) as ws:
        ids = iter(range(1, 1 << 30))

        async def call(method: str, **params: Any) -> dict[str, Any]:
            number = next(ids)
            await ws.send(json.dumps({"id": number, "method": method, "params": params}))
            while True:
                reply = json.loads(await ws.recv())
                if reply.get("id") == number:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return dict(reply["result"])

        await call("Page.enable")
        await call("Page.navigate", url=url)
        deadline = time.monotonic() + timeout_s
        while True:
            await asyncio.sleep(every_s)
            shot = await call("Page.captureScreenshot", format="png")
            png = np.frombuffer(base64.b64decode(shot["data"]), dtype=np.uint8)
            image = cv2.imdecode(png, cv2.IMREAD_COLOR)[:, :, ::-1]
            if until(image) or time.monotonic() > deadline:
                return np.ascontiguousarray(image)
