# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Realtime options of a loop process, applied before ``rclpy.init()`` (no ROS import).

As ros2_control's controller manager offers them, four parameters of the plant,
controller and inverse nodes:

======================  ========  ==================================================  ======
parameter               default   effect                                              unit
======================  ========  ==================================================  ======
``realtime_priority``   0         1-98: SCHED_FIFO at that priority; 0: off            --
``lock_memory``         false     ``mlockall(MCL_CURRENT | MCL_FUTURE)``: no page       --
                                  faults on the loop path
``cpu_affinity``        []        run on these cores only; []: any                     core ids
``cpu_dma_latency_us``  -1        hold ``/dev/cpu_dma_latency`` open at this value     us
                                  while the process runs, so idle cores do not sleep
                                  deeply (as cyclictest does); -1: off
``nice``                0         -20..19: the niceness of every thread (normal,       --
                                  not realtime, scheduling); 0: left as it is
======================  ========  ==================================================  ======

``nice`` is for a process that must keep up but must not compete with the loop, such as
the recorder: SCHED_FIFO for it made the loop worse here (its threads queue with the
loop's, and the kernel throttles realtime threads that use more than 95 % of a core),
while at nice 0 it shares the cores left over by the loop equally with any background
job and fell behind with two CPU burners running (2 of 3 recordings of a 1 kHz bridge run
incomplete, one 22 % short; 8 of 9 complete at -10). At nice -10 it weighs about nine
times a nice-0 job.

They must take effect **before** rclpy creates its DDS threads, which inherit
the scheduling policy, affinity and memory locking of the thread that creates
them; set on a running node they would leave Fast DDS's threads at normal
priority (measured here: SCHED_FIFO set after start-up gave 7.4 % stale
commands with two CPU burners running, from process start 0.21 %). So
:func:`from_ros_args` reads them from the command line the node was started
with (``-p name:=value`` and ``--params-file``) and :func:`apply` applies them;
the node declares the same parameters (read-only) so they are listed,
validated and reported. Where the operating system refuses (no ``CAP_SYS_NICE``,
a ``ulimit -r`` of 0, no permission on ``/dev/cpu_dma_latency``), :func:`apply`
returns one warning per option and the node runs on without it.
"""
from __future__ import annotations

import ctypes
import ctypes.util
from dataclasses import dataclass, field
import os
import struct
from typing import Any, Sequence

__all__ = ['RealtimeOptions', 'OPTION_NAMES', 'from_ros_args', 'apply', 'Applied',
           'PRIORITY_RANGE', 'NICE_RANGE']

#: SCHED_FIFO priorities a node may ask for (99 is left to the kernel's own threads).
PRIORITY_RANGE = (1, 98)
OPTION_NAMES = ('realtime_priority', 'lock_memory', 'cpu_affinity', 'cpu_dma_latency_us',
                'nice')
#: Niceness a process may ask for (``nice``).
NICE_RANGE = (-20, 19)
_MCL_CURRENT, _MCL_FUTURE = 1, 2
_DMA_LATENCY_DEVICE = '/dev/cpu_dma_latency'


@dataclass(frozen=True)
class RealtimeOptions:
    """What to apply; the defaults change nothing."""

    realtime_priority: int = 0
    lock_memory: bool = False
    cpu_affinity: tuple[int, ...] = ()
    cpu_dma_latency_us: int = -1
    nice: int = 0

    @property
    def active(self) -> bool:
        return (self.realtime_priority > 0 or self.lock_memory or bool(self.cpu_affinity)
                or self.cpu_dma_latency_us >= 0 or self.nice != 0)

    def check(self, kind: str = 'parameter') -> None:
        """
        Raise ValueError (one line naming the option) for a value out of range.

        ``kind`` names what the value was given as: a node's ``parameter``, or a
        command-line ``option``.
        """
        lo, hi = PRIORITY_RANGE
        if not (self.realtime_priority == 0 or lo <= self.realtime_priority <= hi):
            raise ValueError(f"{kind} 'realtime_priority' = {self.realtime_priority!r} is "
                             f'not allowed: 0 (off) or in [{lo}, {hi}]')
        if any(c < 0 for c in self.cpu_affinity):
            raise ValueError(f"{kind} 'cpu_affinity' = {list(self.cpu_affinity)!r} is not "
                             'allowed: core ids >= 0')
        if self.cpu_dma_latency_us < -1:
            raise ValueError(f"{kind} 'cpu_dma_latency_us' = {self.cpu_dma_latency_us!r} "
                             'is not allowed: -1 (off) or >= 0')
        if not NICE_RANGE[0] <= self.nice <= NICE_RANGE[1]:
            raise ValueError(f"{kind} 'nice' = {self.nice!r} is not allowed: in "
                             f'[{NICE_RANGE[0]}, {NICE_RANGE[1]}] (0 = as it is)')


@dataclass
class Applied:
    """What :func:`apply` did: the options in effect and one warning per refusal."""

    options: RealtimeOptions
    in_effect: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    dma_fd: int | None = None   #: kept open for the life of the process

    def report(self) -> dict[str, Any]:
        """Diagnostics values: ``rt_<option>`` = what is in effect ('off' where refused)."""
        return {f'rt_{name}': self.in_effect.get(name, 'off') for name in OPTION_NAMES}


def _normalise(name: str, value: Any) -> Any:
    """Check a parameter value as rcl read it (YAML) for the option's type; return it."""
    if name == 'lock_memory':
        if isinstance(value, bool):
            return value
    elif name == 'cpu_affinity':
        if isinstance(value, str):
            parts = value.strip().strip('[]').split(',')
            try:
                return tuple(int(v) for v in parts if v.strip())
            except ValueError:
                pass
        elif isinstance(value, (list, tuple)) and all(
                isinstance(v, int) and not isinstance(v, bool) for v in value):
            return tuple(value)
        elif isinstance(value, int) and not isinstance(value, bool):
            return (value,)  # `-p cpu_affinity:=1`: YAML reads one core id as an integer
    elif isinstance(value, int) and not isinstance(value, bool):
        return value
    expected = {'lock_memory': 'true or false',
                'cpu_affinity': "comma-separated core ids, e.g. '0,1'"}.get(name, 'an integer')
    raise ValueError(f"parameter '{name}' = {value!r} is not allowed: expected {expected}")


def _parse_value(name: str, text: str) -> Any:
    import yaml
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    return _normalise(name, value)


def _from_params_file(path: str, node_name: str) -> dict[str, Any]:
    from . import safe_yaml
    try:
        data = safe_yaml.load(path) or {}
    except (OSError, safe_yaml.YamlFileError):
        # rcl reports an unreadable or invalid file itself, with its own error; an alias
        # bomb was refused before it expanded.
        return {}
    out: dict[str, Any] = {}
    if not isinstance(data, dict):
        return out
    for key in ('/**', node_name, '/' + node_name, '/**/' + node_name):
        entry = data.get(key)
        params = entry.get('ros__parameters') if isinstance(entry, dict) else None
        if isinstance(params, dict):
            for name in OPTION_NAMES:
                if name in params:
                    out[name] = _normalise(name, params[name])
    return out


def from_ros_args(argv: Sequence[str], node_name: str) -> RealtimeOptions:
    """
    Read the options given on a node's command line (``--ros-args -p`` / ``--params-file``).

    Later values win, as rcl does. Raises ValueError for a malformed value.
    """
    values: dict[str, Any] = {}
    args = list(argv)
    inside = False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg in ('-p', '--param') and i + 1 < len(args):
            name, sep, text = args[i + 1].partition(':=')
            name = name.split(':', 1)[-1] if ':' in name else name  # node:name form
            if sep and name in OPTION_NAMES:
                values[name] = _parse_value(name, text)
            i += 1
        elif inside and arg == '--params-file' and i + 1 < len(args):
            values.update(_from_params_file(args[i + 1], node_name))
            i += 1
        i += 1
    options = RealtimeOptions(
        realtime_priority=int(values.get('realtime_priority', 0)),
        lock_memory=bool(values.get('lock_memory', False)),
        cpu_affinity=tuple(values.get('cpu_affinity', ())),
        cpu_dma_latency_us=int(values.get('cpu_dma_latency_us', -1)),
        nice=int(values.get('nice', 0)))
    options.check()
    return options


def apply(options: RealtimeOptions) -> Applied:
    """
    Apply ``options`` to this process (its calling thread and every thread made later).

    Never raises for a refusal by the OS: each becomes a line in ``warnings``
    saying what is needed on a vehicle computer.
    """
    done = Applied(options)
    if options.cpu_affinity:
        try:
            os.sched_setaffinity(0, set(options.cpu_affinity))
            done.in_effect['cpu_affinity'] = sorted(os.sched_getaffinity(0))
        except (OSError, ValueError) as exc:
            done.warnings.append(f'cpu_affinity {list(options.cpu_affinity)} refused ({exc}); '
                                 'running on every core')
    if options.lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            done.in_effect['lock_memory'] = True
        else:
            err = ctypes.get_errno()
            done.warnings.append(f'lock_memory refused ({os.strerror(err)}); memory may page: '
                                 'raise `ulimit -l` (memlock in /etc/security/limits.conf) or '
                                 'grant CAP_IPC_LOCK')
    if options.realtime_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(options.realtime_priority))
            done.in_effect['realtime_priority'] = options.realtime_priority
        except (OSError, AttributeError) as exc:
            done.warnings.append(
                f'realtime_priority {options.realtime_priority} refused ({exc}); running at '
                'normal priority: allow it with `ulimit -r 98`, a line '
                "'@realtime - rtprio 98' in /etc/security/limits.conf, or CAP_SYS_NICE")
    if options.cpu_dma_latency_us >= 0:
        try:
            fd = os.open(_DMA_LATENCY_DEVICE, os.O_WRONLY)
            os.write(fd, struct.pack('i', options.cpu_dma_latency_us))
            done.dma_fd = fd  # the request lasts while the file stays open
            done.in_effect['cpu_dma_latency_us'] = options.cpu_dma_latency_us
        except OSError as exc:
            done.warnings.append(f'cpu_dma_latency_us {options.cpu_dma_latency_us} refused '
                                 f'({exc}); idle cores may sleep deeply: needs write access '
                                 f'to {_DMA_LATENCY_DEVICE}')
    if options.nice != 0:
        refused = _set_nice(options.nice)
        if refused is None:
            done.in_effect['nice'] = options.nice
        else:
            done.warnings.append(
                f'nice {options.nice} refused ({refused}); running at the niceness it had: '
                'allow it with `ulimit -e 40`, a line '
                "'@realtime - nice -20' in /etc/security/limits.conf, or CAP_SYS_NICE")
    return done


def _set_nice(nice: int) -> str | None:
    """
    Set the niceness of every thread of this process; return why not, or None.

    Linux keeps a niceness per thread (``PRIO_PROCESS`` of a thread id) and a new thread
    takes its creator's, so the threads made later follow the calling one; those made
    already (by an import) are set here too.
    """
    try:
        tids = [int(tid) for tid in os.listdir('/proc/self/task')]
    except OSError:
        tids = [0]
    for tid in tids:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, nice)
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except (OSError, AttributeError) as exc:
            return str(exc)
    return None
