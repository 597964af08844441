"""The ``rerun`` server of the rerun-sdk wheel: Rerun's web viewer over HTTP and its gRPC
proxy, both bound to one host, serving a recording file or what a process streams to it.

The server is a child of the viewer's process that ends with it: it is stopped on the way out
(SIGTERM, SIGKILL after a grace period) and, on Linux, gets SIGTERM from the kernel when that
process dies however it dies (``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import argparse
import ctypes
import importlib.util
import signal
import socket
import subprocess
import time
import urllib.parse
from pathlib import Path
from types import TracebackType

from colcos_view import optional
from colcos_view.arguments import tcp_port
from colcos_view.errors import MissingDependencyError

HOST = "127.0.0.1"
WEB_PORT, GRPC_PORT = 9090, 9876  # Rerun's own defaults


def add_server_arguments(parser: argparse.ArgumentParser, *, save_help: str, shown: str,
                         grpc_help: str) -> None:
    """A Rerun server's flags: ``--save`` (a file instead), ``--host``, ``--port``,
    ``--grpc-port``; ``shown`` names what the servers make visible."""
    parser.add_argument("--save", type=Path, metavar="FILE.rrd", help=save_help)
    parser.add_argument("--host", default=HOST, help=f"address the servers bind to (default "
                        f"{HOST}; another address makes the {shown} visible to that network)")
    parser.add_argument("--port", type=tcp_port(1), default=WEB_PORT,
                        help=f"the web viewer's HTTP port (default {WEB_PORT})")
    parser.add_argument("--grpc-port", type=tcp_port(1), default=GRPC_PORT,
                        help=f"the gRPC port {grpc_help} (default {GRPC_PORT})")
READY_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 5.0
_PR_SET_PDEATHSIG = 1  # prctl(2): the signal a child gets when its parent dies


def _shown(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def proxy_url(host: str, grpc_port: int) -> str:
    """The server's gRPC proxy, where a recording stream connects and the viewer reads."""
    return f"rerun+http://{_shown(host)}:{grpc_port}/proxy"


def viewer_url(host: str, web_port: int, grpc_port: int) -> str:
    """The address that opens the web viewer on the recording the proxy serves."""
    source = urllib.parse.quote(proxy_url(host, grpc_port), safe="")
    return f"http://{_shown(host)}:{web_port}/?url={source}"


def rerun_binary() -> Path:
    """The rerun executable of the rerun-sdk wheel (``rerun_cli/rerun``), not the ``rerun``
    script, which runs it as a child that outlives the script when the script is killed.

    Raises:
        MissingDependencyError: it is not installed (the error says how to install it).
    """
    spec = importlib.util.find_spec("rerun_cli")
    binary = None if spec is None or spec.origin is None else (
        Path(spec.origin).parent / "rerun")
    if binary is None or not binary.is_file():
        raise MissingDependencyError(optional.missing(optional.RERUN_VIEWER))
    return binary


def serve_command(rrd: Path | None, host: str, web_port: int, grpc_port: int,
                  binary: Path) -> list[str]:
    """The command that serves ``rrd`` (None: what is streamed to the proxy) on ``host``
    only."""
    return [str(binary), "--serve-web", *([] if rrd is None else [str(rrd)]), "--bind", host,
            "--web-viewer-port", str(web_port), "--port", str(grpc_port)]


def wait_listening(host: str, port: int, server: subprocess.Popen[bytes],
                   timeout_s: float = READY_TIMEOUT_S) -> bool:
    """Whether ``port`` on ``host`` answers within ``timeout_s`` while ``server`` runs."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and server.poll() is None:
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return True
        except OSError:
            time.sleep(0.2)
    return False


class RerunServer:
    """A running rerun server (module docstring); a context manager that stops it."""

    def __init__(self, process: subprocess.Popen[bytes], host: str, web_port: int,
                 grpc_port: int) -> None:
        self.process = process
        self.host = host
        self.web_port = web_port
        self.grpc_port = grpc_port

    @classmethod
    def start(cls, binary: Path, host: str, web_port: int, grpc_port: int, log: Path,
              rrd: Path | None = None) -> RerunServer:
        """Start the server of ``rrd`` (None: of what is streamed to it), its output in
        ``log``; returns once its web port answers.

        Raises:
            OSError: it exited or did not listen (the message has the tail of its output).
        """
        # prctl is looked up here, so that the child between fork and exec only calls it.
        prctl = ctypes.CDLL(None, use_errno=True).prctl
        with open(log, "wb") as out:
            process = subprocess.Popen(
                serve_command(rrd, host, web_port, grpc_port, binary), stdout=out,
                stderr=subprocess.STDOUT,
                preexec_fn=lambda: prctl(_PR_SET_PDEATHSIG, signal.SIGTERM))
        server = cls(process, host, web_port, grpc_port)
        try:
            listening = wait_listening(host, web_port, process)
        except BaseException:  # Ctrl-C (or SIGTERM as Ctrl-C) while it starts
            server.stop()
            raise
        if not listening:
            server.stop()
            tail = log.read_text(errors="replace").strip().splitlines()[-3:]
            raise OSError(f"the rerun server did not listen on {host}:{web_port}: "
                          + " / ".join(tail))
        return server

    @property
    def proxy_url(self) -> str:
        return proxy_url(self.host, self.grpc_port)

    @property
    def viewer_url(self) -> str:
        return viewer_url(self.host, self.web_port, self.grpc_port)

    def wait(self) -> int:
        """Wait for the server to exit; its exit status."""
        return self.process.wait()

    def stop(self) -> None:
        """SIGTERM the server, SIGKILL after ``STOP_TIMEOUT_S``; reaped either way."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def __enter__(self) -> RerunServer:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self.stop()
