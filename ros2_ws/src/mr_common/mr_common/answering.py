# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The shell shared by the nodes that answer the plant sample by sample.

The controller node and the inverse node both pair two inputs by the stamp
of the plant sample, answer each sample once with that stamp, answer a
repeated sample (a lockstep plant resending) from a cache, reset their state
when the plant restarts, refuse and count bad input, inject test faults on
their answers and report it all on ``diagnostics``. :class:`AnsweringNode`
holds that once; a subclass says what its inputs are, what a restart resets
and how a joined sample is answered. Contract: :mod:`.topics`.
"""
from __future__ import annotations

from typing import Any, Mapping

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from . import diagnostics as diag, transport
from . import faults
from . import loop_timing
from . import params as cp
from . import publishing
from . import runner
from . import stamp_join
from . import topics as t
from . import wire

__all__ = ['AnsweringNode', 'ANSWERING_PARAMS']

#: Parameters every answering node takes, after its own.
ANSWERING_PARAMS = (
    cp.Param('reset_gap_s', 0.5, 'a stamp gap longer than this (s) means the plant restarted',
             range=(1e-3, 3600.0)),
    cp.Param('diagnostics_period_s', 1.0, 'period of the diagnostics report (s)',
             range=(0.05, 3600.0)),
) + faults.FAULT_PARAMS + runner.REALTIME_PARAMS


class AnsweringNode(Node):
    """
    Base of the controller and inverse nodes (a thin ``Node`` subclass).

    Subclasses call :meth:`_start_answering` once their parameters are read,
    then create their subscriptions, whose callbacks hand validated values to
    :meth:`_offer`; they implement :meth:`_reset_state`, :meth:`_answer` and
    optionally :meth:`_report_extra`.
    """

    #: ``hardware_id`` of the diagnostics status (the package).
    hardware_id = ''
    #: The node's role in the contract (:data:`mr_common.topics.ROLES`), in its diagnostics.
    role = ''
    #: What the two joined inputs are called in refusal messages.
    pair_label = ''

    def _start_answering(self, slots: tuple[str, str], answer_type: type, answer_topic: str,
                         params: Mapping[str, Any]) -> None:
        """Counters, the stamp join, the answer and diagnostics publishers, fault injection."""
        self.join = stamp_join.StampJoin(slots, reset_gap_ns=int(params['reset_gap_s'] * 1e9))
        self.answered = 0
        self.dropped = 0
        self.bad_output = 0
        self.repeats = 0
        self.resets = 0
        self.raw_codec = wire.raw_codec_ok()
        self._msg: Any = None  # the last answer, as sent (republished for a repeat)
        self._pub = transport.CountingPublisher(self, answer_type, answer_topic)
        self.faults = faults.FaultInjector(self, self._pub.publish, params['fault_drop_fraction'],
                                           params['fault_delay_ms'], params['fault_seed'])
        # Answers are wire.encode_* bytes when the raw codec works: the raw sender is half
        # the cost of publish() (the full-vehicle graph has four to eight answers a sample).
        self._send = (self.faults.publish if self.faults.active
                      else self._pub.raw_sender() if self.raw_codec else self._pub.publish)
        self._refusals = diag.Refusals(self.get_logger())
        self._unmatched_seen = 0
        self._seen = (0, 0, 0)  # refused, unmatched, answered at the last report
        self.malformed = 0
        self._level = self._worst = loop_timing.OK
        self._pub_diag = publishing.diagnostics_publisher(self)
        self._diag_timer = self.create_timer(params['diagnostics_period_s'],
                                             self.publish_diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.done = Future()  # never completes by itself: the node runs until stopped

    # -- inputs ----------------------------------------------------------------------------
    def _decode_state(self, data: bytes) -> tuple[int, float, float, float] | None:
        """``damper/state`` as (stamp, stroke, rate, force), or None (refused and counted)."""
        stamp, x, rate, force = wire.decode_vector3_stamped(data)
        if not (t.within(x, t.LIMITS['stroke_m'])
                and t.within(rate, t.LIMITS['stroke_rate_m_per_s'])
                and t.within(force, t.LIMITS['force_N'])):
            self.dropped += 1
            self._refusals.refuse(t.DAMPER_STATE, f'dropped (x, y, z) = ({x!r}, {rate!r}, '
                                  f'{force!r}): NaN, inf or beyond the contract limits')
            return None
        return stamp, x, rate, force

    def _guard(self, topic: str, callback: Any) -> Any:
        """Return ``callback`` for a raw subscription, dropping and counting unreadable bytes."""
        def on_malformed(exc: wire.MalformedMessage) -> None:
            self.malformed += 1
            self._refusals.refuse(f'{topic} (malformed)', f'dropped: {exc}')
        return wire.guarded(callback, on_malformed)

    def _offer(self, slot: str, stamp: int, value: Any) -> None:
        """Hand one validated input to the join; answer once the sample is whole."""
        join = self.join
        joined = join.offer(slot, stamp, value)
        if join.unmatched != self._unmatched_seen:
            self._unmatched_seen = join.unmatched
            self._refusals.refuse(f'{self.pair_label} (unmatched)',
                                  'dropped a message whose stamp pairs with no sample (from '
                                  'the past or the future)')
        if joined is None:
            return
        if joined.repeat:
            if self.answered:
                self.repeats += 1
                self._send(self._msg)
            return
        if joined.restarted:
            self.resets += 1
            self._reset_state()
        message = self._answer(stamp, joined.values)
        if message is None:  # a NaN or out-of-range answer is never passed on
            self.bad_output += 1
            return
        self._msg = message
        self._send(message)
        self.answered += 1

    def _reset_state(self) -> None:
        """Forget the state of the run before a plant restart."""
        raise NotImplementedError

    def _answer(self, stamp: int, values: Mapping[str, Any]) -> Any:
        """Return the answer message to a whole sample, or None if the result is unusable."""
        raise NotImplementedError

    # -- reporting -------------------------------------------------------------------------
    def _report_extra(self) -> dict[str, Any]:
        return {}

    def report(self) -> dict[str, Any]:
        return {diag.ROLE_KEY: self.role, **self._report_extra(), 'answered': self.answered,
                'dropped': self.dropped, 'malformed': self.malformed,
                'unmatched': self.join.unmatched,
                'bad_output': self.bad_output,
                'repeats': self.repeats, 'resets': self.resets, **self.faults.report(),
                diag.PUBLISHED_PREFIX + self._pub.topic_name: self._pub.count,
                'level': loop_timing.LEVEL_NAMES[self._level],
                'worst_level': loop_timing.LEVEL_NAMES[self._worst],
                **runner.realtime_report()}

    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        # WARN for a period in which inputs were refused or an answer was unusable. Lone
        # messages that pair with nothing count only in a period the node answered in: an
        # idle inverse (a current law) sees states and no requests, by design.
        now = (self.dropped + self.bad_output + self.malformed, self.join.unmatched,
               self.answered)
        refused, unmatched, answered = (a - b for a, b in zip(now, self._seen))
        self._seen = now
        self._level = (loop_timing.WARN if refused > 0 or (unmatched > 0 and answered > 0)
                       else loop_timing.OK)
        self._worst = max(self._worst, self._level)
        status = diag.diagnostic_status(self.get_fully_qualified_name(), self.hardware_id,
                                        self.report(), level=self._level)
        self._pub_diag.publish(diag.diagnostic_array(self.get_clock().now().to_msg(), [status]))

    def stop_reporting(self) -> None:
        """Stop the periodic diagnostics (the in-process graph, before the recorder closes)."""
        self._diag_timer.cancel()

    def published(self) -> dict[str, int]:
        """Messages published so far, per resolved topic."""
        return {pub.topic_name: pub.count for pub in (self._pub, self._pub_diag)}

    def finish(self) -> None:
        self.get_logger().info(
            f'answered {self.answered}, dropped {self.dropped}, bad output {self.bad_output}, '
            f'repeats {self.repeats}, resets {self.resets}')
