# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The ``main`` of a node process and the spin loop that stays responsive to signals."""
from __future__ import annotations

import gc
import sys
from typing import Any, Callable, Sequence

from . import realtime
from .params import NodeParameterError, Param

__all__ = ['spin_until_done', 'run_node', 'usage', 'REALTIME_PARAMS', 'realtime_report']


def spin_until_done(executor: Any, done: Any, context: Any, slice_s: float = 0.2,
                    stop: Any = None) -> None:
    """
    Spin ``executor`` until the future ``done`` (or ``stop``) completes or the context ends.

    Spins in short slices: ``EventsExecutor.spin()`` does not return on SIGINT
    or SIGTERM (measured: it keeps running, busy), while Python runs signal
    handlers between slices and inside callbacks.
    """
    while context.ok() and not done.done() and not (stop is not None and stop.done()):
        executor.spin_until_future_complete(done, timeout_sec=slice_s)


#: The realtime options (:mod:`.realtime`) as node parameters: read-only, since they act at
#: process start; :func:`run_node` applies them before ``rclpy.init``.
REALTIME_PARAMS = (
    Param('realtime_priority', 0, 'SCHED_FIFO priority of every thread of this process from '
          'its start (1-98; 0 = off); falls back with a warning where the OS refuses',
          range=(0, realtime.PRIORITY_RANGE[1])),
    Param('lock_memory', False, 'mlockall(MCL_CURRENT | MCL_FUTURE) at start (no page faults '
          'on the loop path)'),
    Param('cpu_affinity', '', "cores this process runs on, comma-separated ('' = any)"),
    Param('cpu_dma_latency_us', -1, 'hold /dev/cpu_dma_latency at this value (us) while the '
          'process runs, so idle cores do not sleep deeply (-1 = off)', range=(-1, 100000)),
)
#: What :func:`run_node` applied in this process (None: not a realtime-capable node).
_APPLIED: list[realtime.Applied | None] = [None]


def realtime_report() -> dict[str, Any]:
    """Diagnostics values of the realtime options in effect in this process."""
    applied = _APPLIED[0]
    return (applied.report() if applied is not None
            else realtime.Applied(realtime.RealtimeOptions()).report())


def usage(prog: str, params: Sequence[Param], description: str = '') -> str:
    """Return the ``--help`` text of a node: how to pass parameters, then each one."""
    lines = [f'usage: {prog} [--ros-args [-p NAME:=VALUE]... [--params-file FILE] '
             '[-r __ns:=/NAMESPACE]]']
    if description:
        lines += ['', description]
    lines += ['', 'parameters:']
    for param in params:
        lines.append(f'  {param.name} (default {param.default!r}; {param.allowed()})')
        lines.append(f'      {param.description}')
    return '\n'.join(lines)


def _asks_for_help(argv: Sequence[str]) -> bool:
    """``-h``/``--help`` among the arguments outside ``--ros-args ... --``."""
    inside = False
    for arg in argv[1:]:
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif not inside and arg in ('-h', '--help'):
            return True
    return False


def run_node(prog: str, build: Callable[[Any], Any], args: Sequence[str] | None = None,
             realtime_options: bool = False,
             help_params: Callable[[], Sequence[Param]] | None = None,
             description: str = '') -> int:
    """
    Run the ``main`` of a node process (ros2/examples style): init, build, spin, clean up.

    ``-h``/``--help`` (outside ``--ros-args``) prints :func:`usage` of
    ``help_params()`` and returns 0 without starting ROS.

    With ``realtime_options`` the node's :data:`REALTIME_PARAMS`, read from
    its command line, are applied first, before rclpy creates any thread
    (each refusal by the OS is one warning on stderr; the node runs on). After
    the node is built, the objects made so far are frozen out of the garbage
    collector's scans (``gc.freeze``), so a collection in the loop is short.

    ``build(context)`` returns the node, which must have a ``done`` future and
    may have ``finish()`` (called on every way out, e.g. to close a file) and
    ``exit_code``. SIGINT and SIGTERM end the spin loop gracefully: the
    handlers, installed before ``rclpy.init``, only set a flag, so no
    KeyboardInterrupt lands in the middle of a callback (a half-written MCAP
    chunk); the exit status is then 0. KeyboardInterrupt and
    ExternalShutdownException are still handled. A
    :class:`NodeParameterError` (or another ``ValueError``/``OSError`` raised
    while building), and ROS arguments rcl cannot parse (a malformed
    ``--params-file``), print one line ``PROG: error: ...`` on stderr and
    return 2.
    """
    import signal

    argv = list(sys.argv if args is None else args)
    if _asks_for_help(argv):
        print(usage(prog, help_params() if help_params is not None else (), description))
        return 0
    if realtime_options:
        try:
            options = realtime.from_ros_args(argv, prog)
        except ValueError as exc:
            print(f'{prog}: error: {_one_line(exc)}', file=sys.stderr, flush=True)
            return 2
        applied = _APPLIED[0] = realtime.apply(options)
        for warning in applied.warnings:
            print(f'{prog}: warning: {warning}', file=sys.stderr, flush=True)
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    stop = Future()

    def on_signal(signum: int, _frame: Any) -> None:
        if stop.done():
            raise KeyboardInterrupt  # a second signal: stop at once
        stop.set_result(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    context = Context()
    node = None
    executor = None
    code = 0
    try:
        try:
            rclpy.init(args=argv, context=context)
        except RuntimeError as exc:  # rclpy's RCLError: a malformed --params-file or argument
            text = _one_line(exc)
            if 'params file' in text:
                text = text.split(' at /', 1)[0]  # drop rcl's source locations
            print(f'{prog}: error: cannot read the ROS arguments: {text}', file=sys.stderr,
                  flush=True)
            return 2
        try:
            node = build(context)
        except (NodeParameterError, ValueError, OSError) as exc:
            print(f'{prog}: error: {_one_line(exc)}', file=sys.stderr, flush=True)
            return 2
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        gc.collect()
        gc.freeze()
        spin_until_done(executor, node.done, context, stop=stop)
        code = int(getattr(node, 'exit_code', 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        code = int(getattr(node, 'exit_code', 0)) if node is not None else 0
    finally:
        try:
            if node is not None:
                finish = getattr(node, 'finish', None)
                if finish is not None:
                    try:
                        finish()
                    except Exception as exc:  # noqa: BLE001 - report, still shut down
                        print(f'{prog}: error while finishing: {_one_line(exc)}',
                              file=sys.stderr, flush=True)
                        code = code or 1
                node.destroy_node()
            if executor is not None:
                executor.shutdown()
            try:
                rclpy.try_shutdown(context=context)
            except Exception:  # noqa: BLE001 - already shut down
                pass
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return code


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__
