"""The Rerun server's addresses, command, start and stop, with a stand-in for the rerun
binary (a script that listens on the web port, or exits)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
import urllib.parse
from pathlib import Path

import pytest

from colcos_view import rerun_server
from colcos_view.rerun_server import RerunServer
from sockets import free_port

LISTENER = f"""#!{sys.executable}
import socket, sys, time
args = sys.argv
port = int(args[args.index("--web-viewer-port") + 1])
s = socket.socket()
s.bind((args[args.index("--bind") + 1], port))
s.listen()
print("listening", flush=True)
time.sleep(120)
"""


def _binary(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "rerun"
    path.write_text(text, encoding="utf-8")
    path.chmod(0o755)
    return path


def _gone(pid: int) -> bool:
    """Whether ``pid`` has exited (gone, or a zombie no one has reaped yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] == "Z"
    except (OSError, IndexError):
        return True


def test_the_proxy_and_the_viewer_url_are_built_from_the_parts() -> None:
    assert rerun_server.proxy_url("127.0.0.1", 9876) == "rerun+http://127.0.0.1:9876/proxy"
    assert rerun_server.proxy_url("::1", 81) == "rerun+http://[::1]:81/proxy"
    url = rerun_server.viewer_url("::1", 80, 81)
    assert url == "http://[::1]:80/?url=rerun%2Bhttp%3A%2F%2F%5B%3A%3A1%5D%3A81%2Fproxy"
    assert urllib.parse.parse_qs(urllib.parse.urlsplit(url).query)["url"] == [
        rerun_server.proxy_url("::1", 81)]


def test_without_a_file_the_server_serves_what_is_streamed_to_it() -> None:
    assert rerun_server.serve_command(None, "127.0.0.1", 1, 2, Path("/b/rerun")) == [
        "/b/rerun", "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", "1", "--port",
        "2"]


def test_a_server_that_exits_is_named_with_the_end_of_its_output(tmp_path: Path) -> None:
    binary = _binary(tmp_path, "#!/bin/sh\necho starting\necho 'port taken'\nexit 3\n")
    web = free_port()
    with pytest.raises(OSError) as failed:
        RerunServer.start(binary, "127.0.0.1", web, free_port(), tmp_path / "rerun.log")
    assert str(failed.value) == (f"the rerun server did not listen on 127.0.0.1:{web}: "
                                 "starting / port taken")


def test_a_started_server_answers_and_is_stopped_and_reaped(tmp_path: Path) -> None:
    binary = _binary(tmp_path, LISTENER)
    web, grpc = free_port(), free_port()
    with RerunServer.start(binary, "127.0.0.1", web, grpc, tmp_path / "rerun.log") as server:
        assert server.process.poll() is None
        assert server.viewer_url == rerun_server.viewer_url("127.0.0.1", web, grpc)
        assert server.proxy_url == f"rerun+http://127.0.0.1:{grpc}/proxy"
    assert server.process.returncode == -signal.SIGTERM


def test_the_server_gets_sigterm_when_its_parent_dies(tmp_path: Path) -> None:
    binary = _binary(tmp_path, LISTENER)
    parent = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom pathlib import Path\n"
         "from colcos_view.rerun_server import RerunServer\n"
         f"s = RerunServer.start(Path({str(binary)!r}), '127.0.0.1', {free_port()}, "
         f"{free_port()}, Path({str(tmp_path / 'rerun.log')!r}))\n"
         "print(s.process.pid, flush=True)\ntime.sleep(120)\n"],
        stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert parent.stdout is not None
        server = int(parent.stdout.readline())
        assert not _gone(server)
        parent.kill()  # no chance to stop it
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while not _gone(server):
            assert time.monotonic() < deadline, "the server outlived its parent"
            time.sleep(0.1)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        with contextlib.suppress(ProcessLookupError):  # the server, were it still there
            os.killpg(parent.pid, signal.SIGKILL)
