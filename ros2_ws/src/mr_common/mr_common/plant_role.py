# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The shell shared by the nodes in the plant's role: plant, full vehicle, hardware bridge.

The mirror of :mod:`.answering`. Each of them publishes the plant's contract topics
(:data:`~mr_common.topics.PLANT_TOPICS`, per corner), takes ``damper/current_command``
per corner, waits for its peers before sample 0, schedules the loop through
:mod:`.loop_timing` (realtime hold and watchdog, lockstep gate, resend, fail-safe),
refuses and counts bad commands (unreadable bytes, NaN, out of range, a second
publisher on the command topic: :class:`~mr_common.publisher_guard.PublisherGuard`),
reports on ``diagnostics`` and ends with one final report. :class:`PlantRole` holds
all of that once; a node says only how it measures and steps:

=====================  ============================================================
hook                   what the node does there
=====================  ============================================================
``_begin()``           the loop starts (lockstep: publish sample 0, arm an ECU)
``_answered(c, i, f)``  lockstep: corner ``c`` is released with current ``i`` (A);
                       ``f``: the fail-safe (timeout or a refused hijack), not an answer
``_held(c, i)``        realtime: corner ``c`` holds the new valid command ``i`` (A)
``_run_over()``        no step is left to take
``_report_extra()``    the node's own diagnostics values
``_status_extra()``    (level, text): the node's own finding, first in the status message
``_supervise_extra()``  the node's own checks, every supervisor period
``_on_complete()``     the run ends (a bridge: the fail-safe command)
``_summary()``         the last log line
=====================  ============================================================

Exit codes, one rule for the three: 0 a run that ended (complete or stopped by a
signal); 1 a run that failed (the state diverged, the ECU failed); 2 a run that could
not start (bad parameters, or lockstep peers that never came: one line
``NODE: error: ...`` on stderr and no stats file).
"""
from __future__ import annotations

import enum
import json
from pathlib import Path
import sys
import threading
import time
from typing import Any, Iterable, Sequence

from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from . import diagnostics as diag
from . import loop_timing
from . import params as cp
from . import topics as t
from . import transport
from . import wire
from .clocks import now_ns_reader
from .publisher_guard import PublisherGuard
from .publishing import (awaited_publishers, diagnostics_publisher, lacking_note,
                         lacking_subscribers)
from .runner import realtime_report
from .transport import CountingPublisher

__all__ = ['PlantRole', 'Phase', 'Corner', 'EXIT_OK', 'EXIT_RUN_FAILED', 'EXIT_NOT_STARTED',
           'MAX_COMMAND_PUBLISHERS']

#: The exit codes of a plant-role node (see the module).
EXIT_OK, EXIT_RUN_FAILED, EXIT_NOT_STARTED = 0, 1, 2

#: The publisher guard of the command input, a parameter of every plant-role node.
MAX_COMMAND_PUBLISHERS = cp.Param(
    'max_command_publishers', 1, 'publishers damper/current_command may have (the inverse, or '
    'the controller for a current law); more = a hijack: every command is refused and the '
    'fail-safe current held (0 = not watched)', range=(0, 100))


class Phase(str, enum.Enum):
    """Where a plant-role node's run is (a str: it reads as its name in a report)."""

    IDLE = 'idle'        # a lifecycle node not active: nothing is published
    WAITING = 'waiting'  # for the peers, before sample 0
    RUNNING = 'running'
    DONE = 'done'


class Corner:
    """One corner's publishers, command input and scheduler (a plant and a bridge have one)."""

    __slots__ = ('index', 'name', 'pubs', 'send', 'stats', 'health', 'hold', 'gate', 'sub',
                 'topic', 'current_max_A', 'sent')

    def __init__(self, index: int, name: str, current_max_A: float) -> None:
        self.index = index
        self.name = name
        self.current_max_A = float(current_max_A)
        self.sent: tuple[Any, Any] = (None, None)  # body/velocity, damper/state as sent

    def label(self, topic: str) -> str:
        return f'{self.name}/{topic}' if self.name else topic


class PlantRole:
    """
    Mixin base of the plant-role nodes: ``class PlantNode(PlantRole, Node)``.

    A subclass calls :meth:`_start_plant_role` once its parameters are read and its model
    is built, then implements the hooks of the module table. Public while running:
    :attr:`phase`, :attr:`done`, :attr:`exit_code`, :attr:`guard`, :attr:`malformed`,
    :attr:`corners`; with one corner also :attr:`stats`, :attr:`hold`, :attr:`gate`,
    :attr:`health`.
    """

    #: ``hardware_id`` of the diagnostics status.
    hardware_id = ''
    #: Report keys a multi-corner node adds up over its corners.
    _SUMMED = ('fallback',)

    def _start_plant_role(self, params: dict[str, Any], *, n_steps: int, dt_s: float,
                          current_max_A: Sequence[float], corners: Sequence[str] = ('',),
                          clock_owner: bool = False,
                          extra_publishers: Iterable[CountingPublisher] = (),
                          rtt_memory: int = 512, supervisor_period_s: float = 0.02,
                          phase: Phase = Phase.WAITING) -> None:
        """Create the publishers, the command inputs, the schedulers, the timers."""
        p = self.params = params
        self.lockstep = p['mode'] == 'lockstep'
        self.dt_s = dt_s
        self.dt_ns = int(round(dt_s * 1e9))
        self.n_steps = n_steps
        self.phase = phase
        self.exit_code = EXIT_OK
        self.error: str | None = None
        self.interrupted = False
        self.malformed = 0
        self.done = Future()
        self._finished = False
        self._last_stamp = -1
        self._running_ns = 0
        # The bridge's bus reader shares the schedulers with the executor's callbacks.
        self._lock = threading.RLock()
        self._refusals = diag.Refusals(self.get_logger())
        self._clock_ns = now_ns_reader(self.get_clock())  # the stamps' clock
        raw = self.raw_codec = wire.raw_codec_ok()
        self._rtt_memory = rtt_memory
        self.corners: list[Corner] = []
        for i, (name, i_max) in enumerate(zip(corners, current_max_A)):
            c = Corner(i, name, i_max)
            c.pubs = {topic: CountingPublisher(self, t.TOPIC_BY_NAME[topic].msg_type,
                                               c.label(topic)) for topic in t.PLANT_TOPICS}
            # The loop publishes through raw senders (half the cost of publish(); bytes).
            c.send = tuple(pub.raw_sender() if raw else pub.publish
                           for pub in c.pubs.values())
            c.sub = transport.create_subscription(
                self, Vector3Stamped, c.label(t.CURRENT_COMMAND),
                wire.guarded(lambda data, c=c: self._on_command(c, data),
                             lambda exc, c=c: self._on_malformed(c, exc)), t.control_qos())
            c.topic = c.sub.topic_name  # a property that takes the handle's lock
            self.corners.append(c)
        self._reset_loop()
        # /clock has one publisher, and only in lockstep (a silent one would keep a
        # composed recorder waiting for its first message).
        self._pub_clock = (CountingPublisher(self, ClockMsg, t.CLOCK)
                           if self.lockstep and clock_owner else None)
        self._extra_pubs = tuple(extra_publishers)
        self._pub_diag = diagnostics_publisher(self)
        self._awaited = awaited_publishers(self, self._data_publishers(),
                                           p['wait_for_subscribers'])
        self.guard = PublisherGuard(self, {c.topic: p['max_command_publishers']
                                           for c in self.corners})
        now = time.monotonic_ns()
        self.startup = loop_timing.StartupGate(int(p['settle_s'] * 1e9),
                                               int(p['start_timeout_s'] * 1e9), now)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._supervisor = self.create_timer(supervisor_period_s, self._supervise, clock=steady)
        self._diag_timer = self.create_timer(p['diagnostics_period_s'],
                                             self._publish_diagnostics, clock=steady)

    def _reset_loop(self) -> None:
        """Start the loop's counters and schedulers afresh (a lifecycle node's activation)."""
        p = self.params
        failsafe = p['failsafe_current_A']
        capacity = self.n_steps + 1 if self.n_steps > 0 else loop_timing.RTT_KEPT
        for c in self.corners:
            c.stats = loop_timing.LoopStats(capacity)
            # WARN above 1 % stale commands in a diagnostics period, ERROR above 10 % or
            # on any fail-safe fallback: a loop that misses its deadline says so.
            c.health = loop_timing.LoopHealth()
            c.hold = loop_timing.RealtimeHold(c.stats, int(p['command_timeout_ms'] * 1e6),
                                              failsafe, memory=self._rtt_memory)
            c.gate = loop_timing.LockstepGate(c.stats, int(p['lockstep_timeout_ms'] * 1e6),
                                              failsafe)
            c.sent = (None, None)
        if len(self.corners) == 1:
            c = self.corners[0]
            self.stats, self.hold, self.gate, self.health = c.stats, c.hold, c.gate, c.health
        self._last_stamp = -1
        self.interrupted = False

    # -- hooks -----------------------------------------------------------------------------
    def _begin(self) -> None:
        """Start the loop (the peers matched)."""

    def _answered(self, corner: Corner, current: float, failsafe: bool) -> None:
        """Lockstep: ``corner`` is released with ``current`` (A)."""
        raise NotImplementedError

    def _held(self, corner: Corner, current: float) -> None:
        """Realtime: ``corner`` holds the new command ``current`` (A)."""

    def _run_over(self) -> bool:
        raise NotImplementedError

    def _report_extra(self) -> dict[str, Any]:
        return {}

    def _status_extra(self) -> tuple[int, str]:
        return loop_timing.OK, ''

    def _supervise_extra(self, now_ns: int) -> None:
        """Run the node's own checks, every supervisor period (the lock held)."""

    def _on_complete(self) -> None:
        """Stop what the node runs (the run ends; the lock held)."""

    def _summary(self) -> str:
        s = self.corners[0].stats.as_dict()
        return (f"{self.params['mode']}: {s['steps']} steps at {s['achieved_rate_hz']:.1f} Hz, "
                f"RTT p50 {s['rtt_p50_ms']:.3f} / p99 {s['rtt_p99_ms']:.3f} / max "
                f"{s['rtt_max_ms']:.3f} ms, stale {s['stale']} "
                f"({100 * s['stale_fraction']:.2f} %), fallback {s['fallback']}, dropped "
                f"{s['dropped']}, late {s['late']}, resent {s['resent']}, malformed "
                f'{self.malformed}')

    # -- commands --------------------------------------------------------------------------
    def _on_command(self, corner: Corner, data: bytes) -> None:
        with self._lock:
            stats = corner.stats
            stamp, current, _force, _ = wire.decode_vector3_stamped(data)
            if not (0.0 <= current <= corner.current_max_A + t.CURRENT_TOLERANCE_A):
                stats.refused()  # NaN, inf or out of [0, I_max]: never applied
                self._refusals.refuse(corner.label(t.CURRENT_COMMAND),
                                      f'dropped a command with x = {current!r} A (NaN, inf '
                                      f'or outside [0, {corner.current_max_A:g}] A)')
                return
            stats.commands += 1
            current = min(current, corner.current_max_A)
            now = time.monotonic_ns()
            if self.guard.refuses(corner.topic):
                # Hijacked: no command is applied. Lockstep steps on with the fail-safe
                # current (a fallback), realtime holds it (RealtimeHold.blocked).
                if (self.lockstep and self.phase is Phase.RUNNING
                        and corner.gate.offer(stamp, now)):
                    if not self._run_over():
                        stats.failsafe_step()
                    self._answered(corner, corner.gate.failsafe_current, True)
                return
            if self.phase is not Phase.RUNNING:
                stats.late += 1
                self._late(corner, stamp)
            elif self.lockstep:
                if corner.gate.offer(stamp, now):
                    self._answered(corner, current, False)
                else:
                    self._late(corner, stamp)
            elif corner.hold.offer(stamp, current, now):
                self._held(corner, current)
            else:
                self._late(corner, stamp)

    def _on_malformed(self, corner: Corner, exc: wire.MalformedMessage) -> None:
        with self._lock:
            corner.stats.commands += 1
            self.malformed += 1
        self._refusals.refuse(f'{corner.label(t.CURRENT_COMMAND)} (malformed)',
                              f'dropped: {exc}')

    def _late(self, corner: Corner, stamp: int) -> None:
        self._refusals.refuse(f'{corner.label(t.CURRENT_COMMAND)} (late)',
                              f'ignored a command stamped {stamp} ns: it answers no awaited '
                              'sample (from the past, the future or another run)')

    # -- publishing ------------------------------------------------------------------------
    def _publish_corner(self, corner: Corner, stamp: int, velocity: float, stroke: float,
                        stroke_rate: float, force: float, acceleration: float,
                        tire_load: float) -> None:
        """Publish one corner's sample ``stamp`` on the contract topics (the hot path)."""
        vel = wire.encode_twist_linear_z(stamp, velocity)
        state = wire.encode_vector3_stamped(stamp, stroke, stroke_rate, force)
        corner.sent = (vel, state)
        send_vel, send_state, send_acc, send_load = corner.send  # t.PLANT_TOPICS
        send_vel(vel)
        send_state(state)
        send_acc(wire.encode_accel_linear_z(stamp, acceleration))
        send_load(wire.encode_wrench_force_z(stamp, tire_load))

    def _publish_clock(self, stamp: int) -> None:
        if self._pub_clock is not None:
            self._pub_clock.publish(wire.encode_clock(stamp))

    def _resend(self, corner: Corner) -> None:
        """Resend a corner's controller inputs once (an answer may have been lost)."""
        vel, state = corner.sent
        if vel is not None:
            corner.pubs[t.BODY_VELOCITY].publish(vel)
            corner.pubs[t.DAMPER_STATE].publish(state)

    def _data_publishers(self) -> tuple[CountingPublisher, ...]:
        clock = () if self._pub_clock is None else (self._pub_clock,)
        return (*(q for c in self.corners for q in c.pubs.values()), *self._extra_pubs, *clock)

    def published(self) -> dict[str, int]:
        """Messages published so far, per resolved topic."""
        return {pub.topic_name: pub.count for pub in (*self._data_publishers(), self._pub_diag)}

    # -- start-up and supervision ----------------------------------------------------------
    def _missing(self) -> list[Corner]:
        """Corners whose damper/state lacks subscribers or whose command has no publisher."""
        wanted = self.params['min_subscribers']
        if not wanted:
            return []
        return [c for c in self.corners
                if c.pubs[t.DAMPER_STATE].publisher.get_subscription_count() < wanted
                or self.count_publishers(c.topic) < 1]

    def _no_peers_text(self) -> str:
        waited = f"{self.params['start_timeout_s']:g} s"
        missing = self._missing()
        if missing and len(self.corners) > 1:
            return (f'no controller for corner(s) {[c.name for c in missing]} after {waited} '
                    '(each needs a node on <corner>/damper/state publishing '
                    f'<corner>/damper/current_command){lacking_note(self._awaited)}')
        if missing:
            c = missing[0]
            return (f'no peers after {waited} (damper/state has '
                    f'{c.pubs[t.DAMPER_STATE].publisher.get_subscription_count()} '
                    f'subscriber(s), damper/current_command {self.count_publishers(c.topic)} '
                    f'publisher(s)){lacking_note(self._awaited)}')
        return (f"no reader after {waited} on {', '.join(lacking_subscribers(self._awaited))} "
                "(the topics of 'wait_for_subscribers', e.g. a recorder's)")

    def _supervise(self) -> None:
        now = time.monotonic_ns()
        with self._lock:
            self.guard.check()
            for c in self.corners:
                c.hold.blocked = c.topic in self.guard.extra
            if self.phase is Phase.WAITING:
                ready = not self._missing() and not lacking_subscribers(self._awaited)
                action = self.startup.poll(ready, now)
                if action == loop_timing.START:
                    self._start()
                elif action == loop_timing.GIVE_UP:
                    if self.lockstep:  # no loop can run: the graph was not set up
                        self._fail(EXIT_NOT_STARTED, self._no_peers_text())
                    else:
                        self.get_logger().warning(f'{self._no_peers_text()}; starting anyway '
                                                  '(fail-safe current until commands arrive)')
                        self._start()
            elif self.phase is Phase.RUNNING and self.lockstep:
                for c in self.corners:
                    action = c.gate.poll(now)
                    if action == loop_timing.RESEND:
                        self._resend(c)
                    elif action == loop_timing.FALLBACK and self.phase is Phase.RUNNING:
                        self._answered(c, c.gate.failsafe_current, True)
            self._supervise_extra(now)

    def _start(self) -> None:
        self.phase = Phase.RUNNING
        self._running_ns = time.monotonic_ns()
        self.get_logger().info('peers matched; running')
        if self.lockstep:
            for c in self.corners:
                c.stats.started(self._running_ns)
        self._begin()

    def _fail(self, code: int, text: str) -> None:
        """End the run with exit ``code`` and one error line (see the module's rule)."""
        self.error = text
        self.exit_code = max(self.exit_code, code)
        if code == EXIT_RUN_FAILED:
            self.get_logger().error(text)
        self._complete()

    # -- reporting and the end -------------------------------------------------------------
    def report(self) -> dict[str, Any]:
        """Everything the diagnostics carry, as a dict."""
        p = self.params
        out: dict[str, Any] = {diag.ROLE_KEY: t.ROLE_PLANT, 'mode': p['mode'],
                               'loop_rate_hz': p['loop_rate_hz'], 'dt_s': self.dt_s,
                               'n_steps': self.n_steps}
        if len(self.corners) == 1:
            out.update(self.corners[0].stats.as_dict())
        else:
            first = None
            worst_stale = 0.0
            for c in self.corners:
                d = c.stats.as_dict()
                first = first or d
                worst_stale = max(worst_stale, d['stale_fraction'])
                out.update({f'{c.name}.{key}': value for key, value in d.items()})
            out.update({'steps': first['steps'], 'achieved_rate_hz': first['achieved_rate_hz'],
                        'stale_fraction_max_corner': worst_stale,
                        **{key: sum(c.stats.as_dict()[key] for c in self.corners)
                           for key in self._SUMMED}})
        out.update({'malformed': self.malformed, **self.guard.report(),
                    diag.COMPLETE_KEY: self.phase is Phase.DONE and not self.exit_code,
                    'interrupted': self.interrupted,
                    'level': loop_timing.LEVEL_NAMES[max(c.health.level for c in self.corners)],
                    'worst_level': loop_timing.LEVEL_NAMES[max(c.health.worst
                                                               for c in self.corners)],
                    **self._report_extra(), **realtime_report()})
        if self.error:
            out['error'] = self.error
        for pub in self._data_publishers():  # the recorder's 'none lost' check
            out[diag.PUBLISHED_PREFIX + pub.topic_name] = pub.count
        # The diagnostics topic counts the message being built.
        out[diag.PUBLISHED_PREFIX + self._pub_diag.topic_name] = self._pub_diag.count + 1
        return out

    def _publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        with self._lock:
            level = loop_timing.OK
            if self.phase in (Phase.RUNNING, Phase.DONE):
                level = max(c.health.update(c.stats) for c in self.corners)
            extra_level, extra_text = self._status_extra()
            if extra_level > level:
                level = extra_level
            if self.exit_code != 0 or self.guard.hijacked:
                level = loop_timing.ERROR
            for c in self.corners:  # the worst level of the run says what was published
                c.health.worst = max(c.health.worst, level)
            message = ('complete' if self.phase is Phase.DONE else self.phase.value)
            status = diag.diagnostic_status(self.get_fully_qualified_name(), self.hardware_id,
                                            self.report(), message=message, level=level,
                                            finding=extra_text)
            stamp = (wire.ns_to_time(max(self._last_stamp, 0)) if self.lockstep
                     else self.get_clock().now().to_msg())
        self._pub_diag.publish(diag.diagnostic_array(stamp, [status]))

    def _complete(self) -> None:
        with self._lock:
            if self.phase is Phase.DONE:
                return
            self.phase = Phase.DONE
            self._on_complete()
        # One final report: the recorder's 'none lost' check reads the published counts
        # of the last diagnostics message.
        for timer in (self._supervisor, self._diag_timer):
            timer.cancel()
        self._publish_diagnostics()
        if not self.done.done():
            self.done.set_result(self.exit_code)

    def stop_reporting(self) -> None:
        """Stop the periodic diagnostics (the in-process graph, before the recorder closes)."""
        self._diag_timer.cancel()

    def finish(self) -> None:
        """End the run once: final report, let reliable readers take the last samples, log."""
        if self._finished:
            return
        self._finished = True
        if self.phase is not Phase.DONE and self.context.ok():
            self.interrupted = self.phase is Phase.RUNNING  # stopped before duration_s
            self._complete()
        if self.exit_code == EXIT_NOT_STARTED and self.error:
            print(f'{self.get_name()}: error: {self.error}', file=sys.stderr, flush=True)
            return  # nothing ran: nothing written
        if self.context.ok():
            deadline = time.monotonic() + 2.0  # in all, for readers that went away
            for pub in (self._pub_diag, *self._data_publishers()):
                pub.wait_for_all_acked(max(0.0, deadline - time.monotonic()))
        if self.params['stats_file']:
            try:
                # the loop's start on CLOCK_MONOTONIC: a benchmark places its stalls by it
                start = self.corners[0].stats.first_tick_ns
                Path(self.params['stats_file']).write_text(json.dumps(
                    {**self.report(), 'loop_start_monotonic_ns': start}, indent=1))
            except OSError as exc:
                self.get_logger().error(f'stats_file: {exc}')
        self.get_logger().info(self._summary())
