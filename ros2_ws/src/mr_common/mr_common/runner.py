# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The ``main`` of a node process and the spin loop that stays responsive to signals."""
from __future__ import annotations

import gc
import os
import signal
import sys
import threading
from typing import Any, Callable, Sequence

from . import realtime
from .params import check_params_files, NodeParameterError, Param

__all__ = ['spin_until_done', 'run_node', 'usage', 'REALTIME_PARAMS', 'realtime_report',
           'freeze_heap', 'unfreeze_heap', 'TeardownWatchdog', 'TEARDOWN_WATCHDOG_S',
           'interrupt_on_sigint']

#: How long a node process may take to exit once its nodes begin to finish (s): their
#: final reports, rclpy's teardown and the interpreter's exit. Twice on a loaded host a
#: composed bridge logged its final report and never exited (a test runner gave up after
#: 90 s; not reproduced in 14 runs since). Far above a normal teardown (well under 3 s).
TEARDOWN_WATCHDOG_S = 20.0


def freeze_heap() -> None:
    """
    Collect, then move every object made so far out of the garbage collector's scans.

    Called once the nodes are built, before the loop spins: a full collection of a heap
    with torch, numba and rclpy loaded took 41 ms here (a realtime loop's watchdog is
    20 ms); after the freeze it scans only what the loop itself allocates.
    """
    gc.collect()
    gc.freeze()


def unfreeze_heap() -> None:
    """Undo :func:`freeze_heap` (a process that runs several graphs frees the old ones)."""
    gc.unfreeze()


class TeardownWatchdog:
    """
    End a node process that does not exit within ``seconds`` of the start of its teardown.

    Armed when the nodes begin to finish (final reports, fail-safe, files closed: well
    under a second), it ends the process with the run's status if the teardown is still
    under way then, or the
    interpreter is exiting (the main thread done, another thread not), first writing every
    thread's stack to stderr, so the log says where it hung. When :meth:`disarm` was called
    with the main thread still running (``run_node`` called from a test), it does nothing.
    """

    def __init__(self, prog: str, seconds: float = TEARDOWN_WATCHDOG_S) -> None:
        self.prog, self.seconds = prog, seconds
        self.code = 0
        self._returned = threading.Event()
        self._thread: threading.Thread | None = None

    def arm(self, code: int) -> None:
        """Start counting; ``code`` is the status the process ends with if it must."""
        self.code = code
        if self.seconds > 0 and self._thread is None:
            self._thread = threading.Thread(target=self._watch, name='teardown_watchdog',
                                            daemon=True)
            self._thread.start()

    def disarm(self) -> None:
        """``run_node`` returned: from here on only an interpreter exit that hangs counts."""
        self._returned.set()

    def _watch(self) -> None:
        import time
        main = threading.main_thread()
        deadline = time.monotonic() + self.seconds
        while (left := deadline - time.monotonic()) > 0:
            time.sleep(min(0.5, left))
        if self._returned.is_set() and main.is_alive():
            return  # run_node returned to a caller that goes on (a test): no hang
        import faulthandler
        print(f'{self.prog}: warning: the process did not exit within {self.seconds:g} s of '
              f'the start of its teardown; ending it with status {self.code} (stacks follow)',
              file=sys.stderr, flush=True)
        try:
            faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        except (OSError, ValueError, RuntimeError):
            pass
        os._exit(self.code)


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
    Param('nice', 0, 'niceness of every thread of this process from its start (-20-19; 0 = '
          'as it is), for normal (not realtime) scheduling', range=realtime.NICE_RANGE),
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


def stray_arguments(argv: Sequence[str]) -> list[str]:
    """
    Return the arguments a node would ignore: those outside ``--ros-args ... --``.

    rclpy leaves them to the program, and a node reads only its ROS parameters, so
    ``plant_node --rate 1000`` would run at the default rate without a word.
    """
    stray, inside = [], False
    for arg in argv[1:]:
        if arg == '--ros-args':
            inside = True
        elif arg == '--' and inside:
            inside = False
        elif not inside:
            stray.append(arg)
    return stray


def run_node(prog: str, build: Callable[[Any], Any], args: Sequence[str] | None = None,
             realtime_options: bool = False,
             help_params: Callable[[], Sequence[Param]] | None = None,
             description: str = '',
             options_reader: Callable[[Sequence[str], str], realtime.RealtimeOptions]
             | None = None,
             intra_process_bus: bool = False) -> int:
    """
    Run the ``main`` of a node process (ros2/examples style): init, build, spin, clean up.

    ``build`` may return a list of nodes (a container): they spin on one executor, over
    the context's :mod:`~mr_common.intra_process` bus when ``intra_process_bus``; the
    process ends when any of them is done, its status the largest of theirs, and each
    one's ``finish()`` is called. ``options_reader(argv, prog)`` replaces
    :func:`realtime.from_ros_args` (a container merges its nodes' options).

    ``-h``/``--help`` (outside ``--ros-args``) prints :func:`usage` of
    ``help_params()`` and returns 0 without starting ROS.

    With ``realtime_options`` the node's :data:`REALTIME_PARAMS`, read from
    its command line, are applied first, before rclpy creates any thread
    (each refusal by the OS is one warning on stderr; the node runs on). After
    the node is built, the objects made so far are frozen out of the garbage
    collector's scans (:func:`freeze_heap`), so a collection in the loop is short.

    ``build(context)`` returns the node, which must have a ``done`` future and
    may have ``finish()`` (called on every way out, e.g. to close a file) and
    ``exit_code``. SIGINT and SIGTERM end the spin loop gracefully: the
    handlers, installed before ``rclpy.init``, only set a flag, so no
    KeyboardInterrupt lands in the middle of a callback (a half-written MCAP
    chunk); the exit status is then 0. KeyboardInterrupt and
    ExternalShutdownException are still handled. While the nodes are finished (their
    files closed) further signals are ignored, and afterwards a :class:`TeardownWatchdog`
    bounds the process's exit. A
    :class:`NodeParameterError` (or another ``ValueError``/``OSError`` raised
    while building), and ROS arguments rcl cannot parse (a malformed
    ``--params-file``), print one line ``PROG: error: ...`` on stderr and
    return 2; so do arguments the node would ignore (:func:`stray_arguments`).
    """
    import signal

    argv = list(sys.argv if args is None else args)
    if _asks_for_help(argv):
        print(usage(prog, help_params() if help_params is not None else (), description))
        return 0
    stray = stray_arguments(argv)
    if stray:
        print(f"{prog}: error: unrecognised argument(s) {' '.join(stray)}: a node takes its "
              f'parameters after --ros-args, as --ros-args -p NAME:=VALUE; {prog} --help '
              'lists them', file=sys.stderr, flush=True)
        return 2
    try:
        check_params_files(argv)  # before rcl reads one (it reads a FIFO or /dev/zero forever)
    except ValueError as exc:
        print(f'{prog}: error: cannot read the ROS arguments: {_one_line(exc)}',
              file=sys.stderr, flush=True)
        return 2
    if realtime_options:
        try:
            options = (options_reader or realtime.from_ros_args)(argv, prog)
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
    watchdog = TeardownWatchdog(prog)

    finishing = []  # set once the nodes are being finished

    def on_signal(signum: int, _frame: Any) -> None:
        if finishing:
            # A KeyboardInterrupt now could land inside a file's last write (a recording
            # left unreadable); the teardown is bounded by the watchdog instead.
            return
        if stop.done():
            raise KeyboardInterrupt  # a second signal: stop at once
        stop.set_result(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    context = Context()
    nodes: list[Any] = []
    executor = None
    code = 0
    bus = None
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
        if intra_process_bus:
            from . import intra_process
            bus = intra_process.enable(context)
        try:
            built = build(context)
            nodes.extend(built if isinstance(built, (list, tuple)) else [built])
        except (NodeParameterError, ValueError, OSError) as exc:
            print(f'{prog}: error: {_one_line(exc)}', file=sys.stderr, flush=True)
            return 2
        executor = EventsExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        done = _process_done(nodes)
        freeze_heap()
        spin_until_done(executor, done, context, stop=stop)
        code = _exit_code(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = _exit_code(nodes)
    finally:
        finishing.append(True)
        if nodes:  # from here on the process's end is bounded (signals are ignored)
            watchdog.arm(_exit_code(nodes) if code == 0 else code)
        try:
            if bus is not None:
                bus.close()
            for node in nodes:
                finish = getattr(node, 'finish', None)
                if finish is not None:
                    try:
                        finish()
                    except Exception as exc:  # noqa: BLE001 - report, still shut down
                        print(f'{prog}: error while finishing: {_one_line(exc)}',
                              file=sys.stderr, flush=True)
                        code = code or 1
            watchdog.code = code  # the run is over and reported
            for node in nodes:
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
            watchdog.disarm()
    return code


def _exit_code(nodes: Sequence[Any]) -> int:
    return max((int(getattr(node, 'exit_code', 0)) for node in nodes), default=0)


def _process_done(nodes: Sequence[Any]) -> Any:
    """
    Return the future that ends the process: its node's, or in a container the first one's.

    A node with ``ends_its_process = True`` (the recorder: it finishes after the plant's
    final report, which a plant composed beside it publishes when it is done) ends the
    process instead; with several such nodes, when they all are.
    """
    last = [node for node in nodes if getattr(node, 'ends_its_process', False)]
    if len(nodes) == 1:
        return nodes[0].done
    if not last:
        return _first_done(n.done for n in nodes)
    return _all_done([node.done for node in last])


def _all_done(futures: Sequence[Any]) -> Any:
    """Return a future that completes when every one of ``futures`` has."""
    from rclpy.task import Future
    every = Future()

    def check(_future: Any) -> None:
        if not every.done() and all(f.done() for f in futures):
            every.set_result(max(int(f.result() or 0) for f in futures))
    for future in futures:
        future.add_done_callback(check)
    return every


def _first_done(futures: Any) -> Any:
    """Return a future that completes when the first of ``futures`` does."""
    from rclpy.task import Future
    first = Future()
    for future in futures:
        future.add_done_callback(lambda f: first.done() or first.set_result(f.result()))
    return first


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__


def interrupt_on_sigint() -> None:
    """
    Make SIGINT raise KeyboardInterrupt in this process, whatever it inherited.

    A shell without job control starts a background command (``cmd &`` in a script, a CI
    step, nohup) with SIGINT ignored, and Python then leaves it ignored: a command that
    stops on SIGINT (run_graph, calibrate_damper) would go on for ever after
    ``kill -INT``. Called first thing by those commands' ``main``.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
