"""Every colcos process's ``rclpy.init`` (with the colcos Fast DDS profile), and the tail of
every node's ``main``: init, spin until a signal, clean up, exit code."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from colcos_runtime import dds
from colcos_runtime.executor import LeanExecutor

N = TypeVar("N", bound=Node)
RCLError = _rclpy.RCLError


def init(argv: list[str] | None, *,
         signal_handler_options: SignalHandlerOptions | None = None) -> None:
    """``rclpy.init`` after naming colcos' Fast DDS profile (``dds.use_profile``)."""
    dds.use_profile()
    rclpy.init(args=argv, signal_handler_options=signal_handler_options)


def executor_for(node: Node) -> LeanExecutor:
    """A :class:`LeanExecutor` that spins ``node`` (every colcos node spins one)."""
    executor = LeanExecutor()
    executor.add_node(node)
    return executor


def spin_node(prog: str, make_node: Callable[[], N], argv: list[str], *,
              fatal: tuple[type[Exception], ...] = (), fatal_code: int = 2,
              close: Callable[[N], None] | None = None,
              no_node: Callable[[], None] | None = None,
              spin: Callable[[N, LeanExecutor], int] | None = None,
              interrupted: Callable[[N | None], int] | None = None) -> int:
    """Run the node ``make_node()`` builds until SIGINT/SIGTERM; returns the exit code.

    An exception of a ``fatal`` type (from building or spinning) is printed as
    ``prog: message`` and gives ``fatal_code``; an ``RCLError`` once the context is shut
    down (a signal under a running callback or wait) is the shutdown, code 0.
    ``close(node)`` runs before the node is destroyed; ``no_node()`` runs instead when the
    node was never built. ``spin(node, executor)``, where given, spins instead (until what
    the node waits for, or a signal) and returns the exit code. ``interrupted(node)``, where
    given, records the shutdown by a signal (``node`` None: not built yet) and returns the
    exit code.
    """
    init(argv)
    node: N | None = None
    code = 0
    try:
        node = make_node()
        if spin is None:
            executor_for(node).spin()
        else:
            code = spin(node, executor_for(node))
    except (KeyboardInterrupt, ExternalShutdownException):
        if interrupted is not None:
            code = interrupted(node)
    except Exception as err:
        # A callback that publishes while a signal shuts the context down fails with "the
        # publisher's context is invalid": that is the shutdown, not an error, even where
        # ``fatal`` names RuntimeError (RCLError's base).
        if isinstance(err, RCLError) and not rclpy.ok():
            if interrupted is not None:
                code = interrupted(node)
        elif isinstance(err, fatal):
            print(f"{prog}: {err}", file=sys.stderr)
            code = fatal_code
        else:
            raise
    finally:
        if node is not None:
            if close is not None:
                close(node)
            # rclpy's Node.destroy_node is unannotated; through a TypeVar mypy cannot tell
            # it is rclpy's (untyped_calls_exclude).
            node.destroy_node()  # type: ignore[no-untyped-call]
        elif no_node is not None:
            no_node()
        rclpy.try_shutdown()
    return code
