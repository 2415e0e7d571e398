# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder node: every contract topic to an MCAP file, without rosbag2.

``ros2 run mr_suspension_control recorder_node --ros-args -p output:=run.mcap``

Raw subscriptions (``raw=True``: the CDR bytes as they came off the wire) feed
:class:`~mr_suspension_control.recording.mcap_run.McapWriter`; schemas and encodings as
:mod:`.recording` describes, so rosbags, the mcap readers and Foxglove open the file. The
recorder counts what it received and wrote per topic, stores both in the file's
``mrsus_recorder`` metadata and logs them; they must be equal.

The file is finished (summary and footer written) on SIGINT, SIGTERM and a
normal end. While recording, a chunk is written when it reaches
``chunk_size_kib`` and, whatever its size, every ``flush_period_s`` (then
flushed to the OS), so a recorder killed with SIGKILL loses at most the last
``flush_period_s`` of data; ``recover_mcap IN OUT`` makes such a file readable.

The recording describes itself. Each channel carries ``offered_qos_profiles``
(what its publishers offered, as rosbag2 writes it; the channel is registered
at the topic's first message, when they are known). With ``time_source``
``clock`` (``run_graph`` sets it in lockstep) ``log_time`` is simulated time, as rosbag2
records with ``use_sim_time``, but exact: a sample's own ``header.stamp`` (the latest
``/clock`` lags it by a step on a quarter of them), ``/clock``'s value, the latest
``/clock`` for diagnostics; ``publish_time`` is the wall time. Else both are the wall
time at reception. ``run_metadata`` (JSON from ``run_graph``) goes into the record
``mrsus_run``; every parameter of the nodes it names (asked over their parameter
services) into ``mrsus_parameters``. The finished file gets a ``metadata.yaml`` beside
it (``bag_metadata``: a rosbag2 bag, see :mod:`..recording.bag_metadata`); keep one
recording per folder. A recorder failing (status 1) before any plant sample removes its
file, so no empty bag refuses the retry.

With ``stop_on_complete`` the node ends by itself once the plant's final diagnostics
have arrived and every message the plant says it published has been received (then
``quiet_s`` without traffic), or after ``complete_timeout_s`` (exit status 1 if messages
are missing). Every wait is bounded: a plant that disappears from the graph without a
final report (killed, crashed) ends the recording ``complete_timeout_s`` later, with exit
status 1 and ``missing`` recorded as ``unknown`` (what the plant published is not known,
so no count is claimed).

With ``live_port`` >= 0 the recorder also serves what it records to Foxglove
(:class:`~mr_suspension_control.recording.live_view.LiveForwarder`, or with ``live_feed``
run_graph's one server: :mod:`~mr_suspension_control.recording.live_hub`), from its own
subscriptions: a live view this way adds no reader to the loop's topics.

An existing ``output`` (or the ``metadata.yaml`` beside it) is refused unless
``overwrite`` is true. Write and flush errors (a full disk, a removed folder) are
logged at most once a second with the number suppressed; failing for
``io_give_up_s`` without a success ends the node with exit status 1, the file
finished as far as the sink allows.
"""
from __future__ import annotations

from datetime import datetime
import json
from pathlib import Path
import sys
import time
from typing import Any, Callable

from mr_common import diagnostics as diag
from mr_common import outputs
from mr_common import params as cp
from mr_common import publishing
from mr_common import runner
from mr_common import topics as t
from mr_common import transport
from mr_common import wire
from mr_damper_plant.full_vehicle import CORNERS
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from ..recording.bag_metadata import (clock_replay_note, qos_profiles_yaml, time_note,
                                      write_metadata_yaml)
from ..recording.node_parameters import own_parameters, ParameterSnapshot
from ..recording.recorder_status import RecorderStatus
from ..recording.schema import RecordingError
from ..recording.writer import McapWriter, RECORDER_METADATA, RUN_METADATA

#: Metadata record of every node's full parameter set (name -> JSON object).
PARAMETERS_METADATA = 'mrsus_parameters'

__all__ = ['RecorderNode', 'RECORDER_PARAMS', 'main']

RECORDER_PARAMS = (
    cp.Param('output', '', "MCAP file to write ('' = mrsus_<date>_<time>.mcap here)"),
    cp.Param('topics', list(t.CONTRACT_TOPIC_NAMES),
             'contract topics to record (relative names resolve in the node namespace)'),
    cp.Param('compression', 'zstd', 'chunk compression', choices=('zstd', 'lz4', 'none')),
    # 768 KiB: at the graph's ~0.7 MB/s the 0.5 s flush closes a chunk before it fills, so
    # the writer keeps about 2 chunk indexes a second for the summary (64 KiB: 11, which
    # was most of the recorder's memory growth over a 10-minute soak).
    cp.Param('chunk_size_kib', 768, 'chunk size (KiB, uncompressed); a killed recorder loses '
             'at most one chunk or flush_period_s of data', range=(1, 65536)),
    cp.Param('flush_period_s', 0.5, 'write the open chunk and flush the file at least this '
             'often (s); 0 = only when a chunk is full', range=(0.0, 3600.0)),
    cp.Param('transient_local', True, 'subscribe TRANSIENT_LOCAL (gets the start of a run if it '
             'joins late); false to record a source that offers only VOLATILE'),
    cp.Param('stop_on_complete', False, 'end by itself after the plant reports complete and '
             'every message it published has arrived'),
    cp.Param('quiet_s', 0.3, 'stop_on_complete: s without data before ending', range=(0.0, 60.0)),
    cp.Param('complete_timeout_s', 10.0, 'stop_on_complete: give up waiting for missing '
             'messages after this long (s)', range=(0.1, 3600.0)),
    cp.Param('time_source', 'wall', "log_time: 'wall' (reception) or 'clock' (the latest "
             '/clock: simulated time, for a lockstep run)', choices=('wall', 'clock')),
    cp.Param('run_metadata', '', "JSON object stored as the metadata record 'mrsus_run' and "
             "in metadata.yaml's custom_data ('' = none)"),
    cp.Param('bag_metadata', True, 'write the rosbag2 metadata.yaml beside the finished MCAP '
             '(the folder becomes a bag)'),
    cp.Param('live_port', -1, 'also serve the recorded topics to Foxglove on this WebSocket '
             'port (-1 = off, 0 = any free port)', range=(-1, 65535)),
    cp.Param('live_host', '127.0.0.1', 'address the live view listens on (127.0.0.1: this '
             'machine only)'),
    cp.Param('live_max_rate_hz', 100.0, 'live view: most messages sent per second and topic',
             range=(0.1, 5000.0)),
    cp.Param('live_feed', '', "live view: send it to run_graph's server at HOST:PORT instead "
             "of serving it ('' = serve on live_port)"),
    cp.Param('wait_for_publishers', [''], 'recorded topics whose publishers must be known '
             "before the recorder subscribes to the plant's topics, so a plant that waits for "
             "its subscribers starts only once they are (['']: none; bounded by "
             'complete_timeout_s)'),
    cp.Param('io_give_up_s', 5.0, 'end the node (exit 1) when writing has failed this long '
             'without a success (s)', range=(0.1, 3600.0)),
    cp.OVERWRITE,
    # A recorder beside a realtime loop on a busy machine: `nice` (run_graph gives -10 with
    # --realtime-priority); its own SCHED_FIFO would compete with the loop's threads.
) + runner.REALTIME_PARAMS
#: Roles of the nodes that only watch the graph: their own reports are not recorded.
_OBSERVER_ROLES = frozenset((t.ROLE_RECORDER, 'live_view'))
#: Period of the recorder's own status on /diagnostics (s).
_STATUS_PERIOD_S = 1.0
#: How often the graph is looked at for the plant while waiting for its final report (s).
_PLANT_WATCH_PERIOD_S = 0.25


class RecorderNode(Node):
    """The recorder as a node. Extra kwargs go to ``Node``."""

    #: In a container with the plant, the process ends when the recording is complete, not
    #: when the plant's run is (:func:`mr_common.runner.run_node`).
    ends_its_process = True

    def __init__(self, node_name: str = 'recorder_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, RECORDER_PARAMS)
        cp.check_unknown_parameters(self)
        self.params = p
        # A quarter car's contract topics, or a full vehicle's (<corner>/<topic>, modal).
        known = {**t.full_vehicle_topics(CORNERS), **t.TOPIC_BY_NAME}
        unknown = [name for name in p['topics'] if name not in known]
        if unknown:
            raise cp.NodeParameterError(
                f"parameter 'topics' = {unknown!r} is not allowed: each one of "
                f"[{', '.join(topic.name for topic in t.TOPICS)}], or <corner>/<one of "
                f"those but /clock> for a corner of [{', '.join(CORNERS)}], or "
                f"{' or '.join(topic.name for topic in t.MODAL_TOPICS)}")
        output = p['output'] or datetime.now().strftime('mrsus_%Y%m%d_%H%M%S.mcap')
        cp.output_file('output', output, p['overwrite'])
        if p['bag_metadata']:
            beside = Path(output).expanduser().parent / 'metadata.yaml'
            if beside.exists() and not p['overwrite']:
                raise cp.NodeParameterError(
                    f"parameter 'output' = {output!r} is not allowed: {beside} exists (another "
                    'bag in this folder); keep one recording per folder, or pass '
                    '-p overwrite:=true')
        try:
            self.writer = McapWriter(output, compression=p['compression'],
                                     chunk_size=p['chunk_size_kib'] * 1024)
        except (OSError, RecordingError) as exc:
            raise cp.NodeParameterError(
                f"parameter 'output' = {output!r} is not allowed: {exc}") from None
        self.output = output
        self.received: dict[str, int] = {}
        self.written: dict[str, int] = {}
        self.failed = 0
        self.malformed = 0  #: messages recorded that could not be read (diagnostics, clock)
        self._last_rx_ns = time.monotonic_ns()
        self._expected: dict[str, int] | None = None
        self._complete_ns: int | None = None
        self._io = outputs.FailureThrottle(period_s=1.0, give_up_s=p['io_give_up_s'])
        self.io_failed = False   #: writing gave up (io_give_up_s of failures)
        # The plant, watched on the graph: seen once, then gone -> stop without its report.
        # (every recorded topic the plant publishes: a full vehicle has no root body/...)
        self._plant_topics = [self.resolve_topic_name(n) for n in p['topics']
                              if known[n].source.startswith(t.ROLE_PLANT)]
        self._plant_seen = False
        self._plant_gone_ns: int | None = None
        self._next_watch_ns = 0
        self.missing_unknown = False  #: ended without the plant's final report
        self.done = Future()
        self.exit_code = 0
        self._finished = False
        try:
            self.run_metadata = json.loads(p['run_metadata']) if p['run_metadata'] else {}
            if not isinstance(self.run_metadata, dict):
                raise ValueError('not a JSON object')
        except ValueError as exc:
            raise cp.NodeParameterError(
                f"parameter 'run_metadata' is not allowed: {str(exc)[:120]}; give a JSON "
                'object') from None
        self._sim_ns = 0      # the latest /clock (time_source 'clock')
        self._use_clock = p['time_source'] == 'clock'
        self.plant_samples = 0  #: messages written on the plant's topics
        # Every parameter of the run's other nodes (run_metadata names them).
        others = [name for name in self.run_metadata.get('parameters', {}) or {}
                  if isinstance(name, str) and name.strip('/') != self.get_name()]
        self._snapshot = ParameterSnapshot(self, others) if others else None
        self._snapshot_timer = None
        if self._snapshot is not None:
            self._snapshot_timer = self.create_timer(
                0.1, self._ask_parameters, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.qos_offered: dict[str, list] = {}
        self.live = None
        if p['live_port'] >= 0:
            from ..recording.live_view import recorder_forwarder  # foxglove: optional, heavy
            try:
                self.live = recorder_forwarder(
                    self, {self.resolve_topic_name(self._source(n)): known[n].type_name
                           for n in p['topics']}, others, self._use_clock)
            except ValueError as exc:
                self.writer.close()
                Path(output).unlink(missing_ok=True)  # made a moment ago; it holds nothing
                raise cp.NodeParameterError(
                    f"parameter 'live_port' = {p['live_port']} is not allowed: {exc}") from None
            self.create_timer(1.0 / p['live_max_rate_hz'], self.live.forward,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(f"live view: ws://{p['live_host']}:{self.live.port}")
        qos = t.record_qos(p['transient_local'])
        self._subs = []
        awaited = [name for name in p['wait_for_publishers'] if name]
        strange = [name for name in awaited if name not in p['topics']]
        if strange:
            raise cp.NodeParameterError(
                f"parameter 'wait_for_publishers' = {strange!r} is not allowed: each must be "
                "one of the recorded 'topics'")
        self._awaited = [self.resolve_topic_name(name) for name in awaited]
        self._deferred = []  # the plant's topics, subscribed once the awaited are known
        for name in p['topics']:
            topic = known[name]
            source = self._source(name)
            resolved = self.resolve_topic_name(source)
            self.received[resolved] = 0
            self.written[resolved] = 0
            callback = self._make_callback(resolved, topic.type_name, name == t.DIAGNOSTICS,
                                           name == t.CLOCK,
                                           topic.source.startswith(t.ROLE_PLANT))
            self.writer.add_schema(topic.type_name)  # now, not at its first message
            if self._awaited and topic.source.startswith(t.ROLE_PLANT):
                self._deferred.append((topic.msg_type, source, callback, qos))
            else:
                self._subs.append(transport.create_subscription(
                    self, topic.msg_type, source, callback, qos, observer=True))
        self._await_timer = None
        if self._deferred:
            self._await_deadline = time.monotonic() + p['complete_timeout_s']
            self._await_timer = self.create_timer(
                0.05, self._subscribe_when_known, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._flush_timer = None
        if p['flush_period_s'] > 0:
            self._flush_timer = self.create_timer(p['flush_period_s'], self._flush,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Its own status, as every node's (not recorded: see _statuses).
        self._pub_diag = publishing.diagnostics_publisher(self)
        self._status = RecorderStatus()
        self._status_timer = self.create_timer(_STATUS_PERIOD_S, self._publish_status,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._timer = None
        if p['stop_on_complete']:
            self._timer = self.create_timer(0.05, self._check_complete,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording {len(self._subs)} topics to {output}')

    @staticmethod
    def _source(name: str) -> str:
        """Return the name to subscribe to: ``diagnostics`` is the graph's absolute one."""
        return diag.DIAGNOSTICS_TOPIC if name == t.DIAGNOSTICS else name

    def _subscribe_when_known(self) -> None:
        """Subscribe to the plant's topics once every awaited publisher is known."""
        unknown = [name for name in self._awaited if self.count_publishers(name) == 0]
        if unknown and time.monotonic() < self._await_deadline:
            return
        if unknown:
            self.get_logger().warning(
                f'publishers of {unknown} still unknown after '
                f"{self.params['complete_timeout_s']:g} s; recording without waiting longer")
        self._await_timer.cancel()
        for msg_type, name, callback, qos in self._deferred:
            self._subs.append(transport.create_subscription(
                self, msg_type, name, callback, qos, observer=True))
        self._deferred = []

    def _channel(self, topic: str, type_name: str) -> int:
        """Register the channel at the topic's first message, with its publishers' QoS."""
        try:
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
        except Exception:  # noqa: BLE001 - the graph may be gone: record without the QoS
            offered = []
        self.qos_offered[topic] = offered
        return self.writer.add_channel(
            topic, type_name, {'offered_qos_profiles': qos_profiles_yaml(offered)})

    def _ask_parameters(self) -> None:
        self._snapshot.poll()
        if self._snapshot.done:
            self._snapshot_timer.cancel()

    def _make_callback(self, topic: str, type_name: str, diagnostics: bool, clock_topic: bool,
                       from_plant: bool = False) -> Callable[[bytes], None]:
        received = self.received
        written = self.written
        write = self.writer.write
        wall = time.time_ns
        channel = [None]
        live = None if self.live is None else self.live.latest
        # Lockstep: a sample's log time is its own stamp (exact); the diagnostics (some
        # nodes stamp them in wall time) and unreadable stamps take the latest /clock.
        own_stamp = self._use_clock and not (diagnostics or clock_topic)

        def on_message(data: bytes) -> None:
            statuses = self._statuses(data) if diagnostics else None
            if statuses is False:
                return  # an observer's own status (a recorder's, a live view's): not the run
            received[topic] += 1
            if not diagnostics:  # quiet_s: on the data (statuses never stop coming)
                self._last_rx_ns = time.monotonic_ns()
            now = wall()
            log_ns = now
            if self._use_clock:
                log_ns = self._sim_ns
                try:
                    if clock_topic:
                        log_ns = wire.decode_clock(data)
                        self._sim_ns = max(self._sim_ns, log_ns)
                    elif own_stamp:
                        log_ns = wire.decode_header_stamp(data)
                except wire.MalformedMessage:
                    log_ns = self._sim_ns  # moves no clock; the bytes are still recorded
                    if clock_topic:
                        self.malformed += 1
            try:
                if channel[0] is None:
                    channel[0] = self._channel(topic, type_name)
                write(channel[0], data, log_ns, now)
            except Exception as exc:  # noqa: BLE001 - count it, keep recording the rest
                self.failed += 1
                self._io_failure(f'{topic}: write failed', exc)
                return
            self._io.ok()
            written[topic] += 1
            if from_plant:
                self.plant_samples += 1
            if live is not None:
                live[topic] = (data, now)
            if statuses:
                self._on_diagnostics(statuses)

        return on_message

    def _statuses(self, data: bytes) -> list | bool | None:
        """
        Return the statuses of a diagnostics message; False for an observer's own report.

        None when the bytes do not decode (recorded as they came, counted malformed).
        """
        try:
            msg = wire.deserialize(data, t.TOPIC_BY_NAME[t.DIAGNOSTICS].msg_type)
        except wire.MalformedMessage:
            self.malformed += 1
            return None
        roles = {diag.status_values(status).get(diag.ROLE_KEY) for status in msg.status}
        if msg.status and roles <= _OBSERVER_ROLES:
            return False
        return list(msg.status)

    def _on_diagnostics(self, statuses: list) -> None:
        namespace = self.get_namespace().rstrip('/')
        for status in statuses:
            values = diag.status_values(status)
            node = values.get(diag.NODE_KEY)
            if node is not None and node.rpartition('/')[0] != namespace:
                continue  # a plant in another namespace: its counts are not this recording's
            if (values.get(diag.ROLE_KEY) == t.ROLE_PLANT
                    and values.get(diag.COMPLETE_KEY) == 'true'):
                self._expected = {k[len(diag.PUBLISHED_PREFIX):]: int(v)
                                  for k, v in values.items()
                                  if k.startswith(diag.PUBLISHED_PREFIX)}
                self._complete_ns = time.monotonic_ns()

    def status(self) -> Any:
        """Return the recorder's status for /diagnostics: what it wrote, and why not if not."""
        level, message = self._status.level_and_message(
            sum(self.written.values()), self.failed, self.malformed, self.io_failed)
        node = self.get_fully_qualified_name()
        values = {diag.ROLE_KEY: t.ROLE_RECORDER, 'output': self.output, **self.counts(),
                  'missing': self.missing_count(), 'plant_samples': self.plant_samples,
                  'live_view_port': self.live.port if self.live is not None else -1,
                  diag.NODE_KEY: node}
        return diag.diagnostic_status(diag.status_name(node, t.ROLE_RECORDER),
                                      f'file:{self.output}', values, message, level)

    def _publish_status(self) -> None:
        if self._finished or not self.context.ok():
            return
        self._pub_diag.publish(diag.diagnostic_array(self.get_clock().now().to_msg(),
                                                     [self.status()]))

    def _flush(self) -> None:
        if self._finished:
            return
        try:
            self.writer.flush()
        except Exception as exc:  # noqa: BLE001 - keep recording; the next flush may work
            self._io_failure('flush failed', exc)
        else:
            self._io.ok()

    def _io_failure(self, what: str, exc: BaseException) -> None:
        verdict = self._io.failed()
        if verdict == 'report':
            quiet = self._io.take_suppressed()
            more = f' ({quiet} more failures since the last report)' if quiet else ''
            self.get_logger().error(f'{what}: {str(exc)[:200]}{more}')
        elif verdict == 'give_up' and not self.done.done():
            self.io_failed = True
            self.exit_code = 1
            self.get_logger().error(
                f"{self.output}: writing has failed for {self.params['io_give_up_s']:g} s "
                f'({self._io.failures} failures, last: {str(exc)[:200]}); stopping. Free the '
                'disk or fix the folder and record again')
            self.done.set_result(1)

    def missing(self) -> dict[str, int]:
        """
        Messages the plant published that have not arrived (after its final report).

        Empty before the final report; see :attr:`missing_unknown` for a run that ended
        without one.
        """
        if self._expected is None:
            return {}
        return {name: n - self.received.get(name, 0) for name, n in self._expected.items()
                if name in self.received and self.received[name] < n}

    def missing_count(self) -> int | str:
        """Messages missing in all, or ``'unknown'`` while no final report has come."""
        return 'unknown' if self._expected is None else sum(self.missing().values())

    def _watch_plant(self, now: int) -> None:
        """Before the final report: end ``complete_timeout_s`` after the plant left."""
        if now < self._next_watch_ns:
            return
        self._next_watch_ns = now + int(_PLANT_WATCH_PERIOD_S * 1e9)
        try:
            present = any(self.count_publishers(name) > 0 for name in self._plant_topics)
        except Exception:  # noqa: BLE001 - the context is going down
            return
        if present:
            self._plant_seen, self._plant_gone_ns = True, None
        elif self._plant_seen and self._plant_gone_ns is None:
            self._plant_gone_ns = now
            self.get_logger().warning(
                f'the plant left the graph ({", ".join(self._plant_topics[:2])} have no '
                'publisher) without a '
                f"final report; stopping in {self.params['complete_timeout_s']:g} s unless it "
                'comes back')
        if (self._plant_gone_ns is not None
                and now - self._plant_gone_ns > self.params['complete_timeout_s'] * 1e9):
            self.missing_unknown = True
            self.exit_code = 1
            self.get_logger().error(
                'the plant is gone and sent no final report: the recording may be incomplete '
                "and how much is missing is unknown ('missing: unknown' in the file)")
            self.done.set_result(1)

    def _check_complete(self) -> None:
        if self.done.done():
            return
        now = time.monotonic_ns()
        if self._complete_ns is None:
            self._watch_plant(now)
            return
        missing = self.missing()
        if not missing and now - self._last_rx_ns >= self.params['quiet_s'] * 1e9:
            # A publisher this recorder knows of but has not heard yet (discovery between
            # processes still matching it, e.g. one corner's controller): its transient-local
            # history is still to come, so wait for it as for a missing message.
            unheard = self._unheard_publishers()
            if not unheard:
                self.done.set_result(0)
                return
            missing = dict.fromkeys(unheard, 'publisher known, nothing received')
        if now - self._complete_ns > self.params['complete_timeout_s'] * 1e9:
            self.get_logger().error(f'plant complete but messages missing: {missing}')
            self.exit_code = 1
            self.done.set_result(1)

    def _unheard_publishers(self) -> list[str]:
        """List the recorded topics with a publisher on the graph and no message yet."""
        unheard = []
        for name, count in self.received.items():
            if count == 0:
                try:
                    if self.count_publishers(name) > 0:
                        unheard.append(name)
                except Exception:  # noqa: BLE001 - the context is going down
                    return []
        return unheard

    def _discard(self) -> None:
        """Remove the file of a failed run with no plant sample, so a retry is not refused."""
        self.writer.close()
        try:
            self.writer.path.unlink(missing_ok=True)
        except OSError as exc:
            self.get_logger().error(f'{self.output}: not removed ({exc})')
            return
        self.get_logger().error(
            f'{self.output}: removed, the run failed before any sample of the plant was '
            f'recorded ({sum(self.written.values())} other messages); nothing to keep')

    def counts(self) -> dict[str, Any]:
        out: dict[str, Any] = {'received': sum(self.received.values()),
                               'written': sum(self.written.values()), 'failed': self.failed,
                               'malformed': self.malformed}
        for topic in self.received:
            out[f'received:{topic}'] = self.received[topic]
            out[f'written:{topic}'] = self.written[topic]
        return out

    def finish(self) -> None:
        """Store the counts and finish the file; idempotent."""
        if self._finished:
            return
        self._finished = True
        if self._flush_timer is not None:
            self._flush_timer.cancel()
        self._status_timer.cancel()
        if self.live is not None:
            self.live.stop()
        if self._snapshot_timer is not None:
            self._snapshot_timer.cancel()
        if (self.exit_code != 0 and self.plant_samples == 0 and self.writer.path is not None
                and self.writer.path.is_file()):  # a regular file: never a device (/dev/full)
            self._discard()
            return
        try:  # whatever fails while the metadata are gathered, the file is closed
            counts = self.counts()
            # Without the plant's final report nothing says what was published: no count.
            counts['missing'] = self.missing_count()
            if self.io_failed:
                counts['io_failed'] = 'true'
            self.writer.add_metadata(RECORDER_METADATA, counts)
            run = {k: v if isinstance(v, str) else json.dumps(v, sort_keys=True)
                   for k, v in self.run_metadata.items()}
            if run:
                self.writer.add_metadata(RUN_METADATA, run)
            parameters = {self.get_name(): own_parameters(self)}
            if self._snapshot is not None:
                parameters.update(self._snapshot.result())
                self._snapshot.destroy()
            parameters = {name: json.dumps(values, sort_keys=True, default=str)
                          for name, values in parameters.items()}
            self.writer.add_metadata(PARAMETERS_METADATA, parameters)
        finally:
            self.writer.close()
        beside = (self.writer.path.parent / 'metadata.yaml'
                  if self.params['bag_metadata'] and self.writer.path is not None else None)
        if beside is not None and beside.exists() and not self.params['overwrite']:
            # Another recorder finished in this folder meanwhile: its bag keeps its metadata.
            self.get_logger().error(f'{beside} appeared while recording (another bag in this '
                                    'folder); not replaced, so this MCAP is not a bag')
        elif beside is not None:
            topics = {topic: {'type': self.writer.types[topic], 'count': n,
                              'qos': self.qos_offered.get(topic, [])}
                      for topic, n in self.writer.per_topic.items()}
            try:
                custom = {'mrsus.time': time_note(self._use_clock),
                          'mrsus.replay': clock_replay_note(t.CLOCK in topics),
                          **{f'{RUN_METADATA}.{k}': v for k, v in run.items()},
                          **{f'{PARAMETERS_METADATA}.{k}': v for k, v in parameters.items()}}
                write_metadata_yaml(self.writer.path, topics, self.writer.start_ns or 0,
                                    self.writer.end_ns or 0, custom)
            except OSError as exc:
                self.get_logger().error(f'metadata.yaml beside {self.output}: {exc}')
        self.get_logger().info(
            f"{self.output}: received {counts['received']}, written {counts['written']}, "
            f"failed {counts['failed']}, missing {counts['missing']}")


def main(args: list[str] | None = None) -> int:
    return runner.run_node('recorder_node', lambda context: RecorderNode(context=context), args,
                           realtime_options=True, help_params=lambda: RECORDER_PARAMS,
                           description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
