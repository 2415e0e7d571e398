# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
One Foxglove server for a whole ``run_graph --live`` invocation, fed by each law's recorder.

``run_graph --live`` starts a :class:`LiveHub`: the Foxglove WebSocket server the client
connects to, once, plus a feed socket on 127.0.0.1. Each law's recorder (``recorder_node``
``live_feed`` = that socket's ``HOST:PORT``) sends it, through a :class:`LiveFeed`, what
its own server would have served: it names its topics, then the newest message per topic
at most ``live_max_rate_hz`` a second (the recorder's own subscriptions: the loop gains no
reader). The hub's channels outlive the laws: one per topic, made at the start for the
``topics`` given (the run's recorded ones) and at its first feed for any other, so a client
connected once keeps its subscriptions and sees every law of the invocation, one after the
other on the same channels. (Made while a client is connected, a channel was, in about one
case in three here, not yet known to the server when the client subscribed at once to its
advertisement: foxglove-sdk 0.30.3 logs 'attempted to subscribe to unknown channel' and
the client gets nothing on it. Channels made before any client connects have no such
race.)

The hub answers what needs a live graph through a ROS node of its own (service clients
only, no topic): Foxglove's parameters capability (the controllers', :class:`~.\
foxglove_parameters.ParameterBridge`) and, with ``lifecycle_node`` (``run_graph --plant
bridge``), the services capability: ``<node>/configure``, ``/activate``, ``/deactivate``
and ``/cleanup`` each send that transition (:func:`mr_damper_bridge.lifecycle_drive.\
change_state`, JSON request ``{}``, JSON answer ``{"success": ..., "state": ...}``).

Feed frames: a header ``<BI`` (kind, payload length); kind 1 names a topic (JSON
``{"topic", "type", "clock"}``, numbered in order), kind 2 a message (``<HQ`` topic
number and log time in ns, then the CDR bytes).
"""
from __future__ import annotations

import json
import socket
import struct
import threading
from typing import Any, Sequence

from mr_common import wire

from .schema import message_definition

__all__ = ['LiveHub', 'LiveFeed', 'LIFECYCLE_SERVICES', 'contract_channels']

_HEADER = struct.Struct('<BI')
_MESSAGE = struct.Struct('<HQ')
_ADVERTISE, _DATA = 1, 2
#: Bytes a feed may hold unsent before it drops new messages (a stalled hub never blocks).
_MAX_PENDING = 1 << 20
#: The lifecycle transitions offered as Foxglove services.
LIFECYCLE_SERVICES = ('configure', 'activate', 'deactivate', 'cleanup')


def contract_channels(sensors: bool = False) -> dict[str, str]:
    """
    Return the channels a quarter-car run's recorder serves: resolved topic -> type.

    The contract topics in the root namespace (``diagnostics`` is ``/diagnostics``), with
    ``sensors`` the bridge's ``sensors/*`` as well (what ``run_graph --plant bridge``
    records).
    """
    from mr_common import topics as t
    names = t.CONTRACT_TOPIC_NAMES + (tuple(x.name for x in t.SENSOR_TOPICS) if sensors
                                      else ())
    return {'/' + name.lstrip('/'): t.TOPIC_BY_NAME[name].type_name for name in names}


def _frame(kind: int, payload: bytes) -> bytes:
    return _HEADER.pack(kind, len(payload)) + payload


def parse_address(address: str) -> tuple[str, int]:
    """Return ``(host, port)`` of ``HOST:PORT``; ValueError (one line) otherwise."""
    host, _, port = address.rpartition(':')
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not host or not 0 < number < 65536:
        raise ValueError(f'{address!r} is not HOST:PORT')
    return host, number


class LiveFeed:
    """
    The recorder's side: its topics named to a :class:`LiveHub`, then their newest messages.

    The interface of :class:`~.live_view.LiveForwarder` (``latest``, ``forwarded``,
    :meth:`forward`, :meth:`stop`, ``host``, ``port``: the hub's WebSocket port, for the
    log and the run's metadata). Sends never block the recorder: what the socket does not
    take at once waits, and beyond :data:`_MAX_PENDING` bytes new messages are dropped
    (``dropped``).

    Raises
    ------
    ValueError
        No hub answers at ``address`` (one line).

    """

    def __init__(self, topics: dict[str, str], address: str, port: int,
                 clock_topic: str | None = None) -> None:
        host, feed_port = parse_address(address)
        try:
            self._sock = socket.create_connection((host, feed_port), timeout=5.0)
        except OSError as exc:
            raise ValueError(f'no live hub at {address} ({exc})') from None
        self.host, self.port = host, int(port)
        self._index = {topic: i for i, topic in enumerate(topics)}
        self._sock.sendall(b''.join(_frame(_ADVERTISE, json.dumps(
            {'topic': topic, 'type': kind, 'clock': topic == clock_topic}).encode())
            for topic, kind in topics.items()))
        self._sock.setblocking(False)
        self._pending = bytearray()
        self.latest: dict[str, tuple[bytes, int]] = {}
        self.forwarded = dict.fromkeys(topics, 0)
        self.dropped = 0
        self.closed = False

    def forward(self) -> None:
        """Send the newest message of each topic that has a new one."""
        latest = self.latest  # the callbacks hold this dict: empty it, do not replace it
        for topic, (data, stamp) in list(latest.items()):
            if self.closed or len(self._pending) > _MAX_PENDING:
                self.dropped += 1
                continue
            self._pending += _frame(_DATA, _MESSAGE.pack(self._index[topic], stamp) + data)
            self.forwarded[topic] += 1
        latest.clear()
        self._flush()

    def _flush(self) -> None:
        while self._pending and not self.closed:
            try:
                sent = self._sock.send(self._pending)
            except BlockingIOError:
                return
            except OSError:
                self.closed = True  # the hub went away: the run goes on without it
                return
            del self._pending[:sent]

    def stop(self) -> None:
        """Send what is left (at most 1 s), then close (the law's end)."""
        try:
            self._sock.settimeout(1.0)
            if self._pending and not self.closed:
                self._sock.sendall(self._pending)
        except OSError:
            pass
        self._sock.close()


class LiveHub:
    """
    The invocation's Foxglove server, fed by one recorder after the other (see the module).

    Parameters
    ----------
    host, port : str, int
        Where the WebSocket server listens (port 0: any free port, then :attr:`port`).
    domain_id : int, optional
        ROS domain of the hub's node; None: no node (no parameters, no services).
    parameter_nodes : sequence of str
        Nodes whose parameters Foxglove's Parameters panel gets and sets.
    lifecycle_node : str, optional
        A managed node whose transitions are offered as Foxglove services.
    simulated_time : bool
        Advertise the ``time`` capability (a lockstep run broadcasts its ``/clock``).
    topics : dict, optional
        Resolved topic name -> ``pkg/msg/Type`` of the channels to make at the start.

    Raises
    ------
    ValueError
        The server cannot listen there (one line).

    """

    def __init__(self, host: str, port: int, domain_id: int | None = None,
                 parameter_nodes: Sequence[str] = (), lifecycle_node: str | None = None,
                 simulated_time: bool = False, topics: dict[str, str] | None = None) -> None:
        import foxglove
        from foxglove.websocket import Capability
        self._foxglove = foxglove
        self._ros: Any = None
        self.bridge = None
        self.lifecycle_node = lifecycle_node
        self.calls: list[tuple[str, bool, str]] = []  #: (service, success, state) answered
        #: topic -> its channel, for the whole invocation (see the module); the given ones
        #: made before the server starts, so no client can race their advertisement
        self.channels: dict[str, Any] = {}
        self._channels_lock = threading.Lock()
        for topic, type_name in (topics or {}).items():
            self._channel(topic, type_name)
        if domain_id is not None and (parameter_nodes or lifecycle_node):
            self._start_ros(domain_id, parameter_nodes)
        capabilities = ([Capability.Parameters] if self.bridge is not None else []) + (
            [Capability.Time] if simulated_time else []) + (
            [Capability.Services] if lifecycle_node else [])
        try:
            self.server = foxglove.start_server(
                name='mrsus', host=host, port=port, capabilities=capabilities,
                server_listener=self.bridge, supported_encodings=['json'],
                services=self._services() if lifecycle_node else None)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            self._stop_ros()
            for channel in self.channels.values():
                channel.close()
            raise ValueError(f"cannot serve on {host}:{port} ({' '.join(str(exc).split())}); "
                             'pick a free port') from None
        self.host, self.port = host, self.server.port
        self._listener = socket.create_server(('127.0.0.1', 0))
        self.feed_address = f'127.0.0.1:{self._listener.getsockname()[1]}'
        self.feeds = 0       #: recorders that connected (one per law)
        self.messages = 0    #: messages logged to the server
        self._stopping = threading.Event()
        self._conns: list[socket.socket] = []
        self._threads = [threading.Thread(target=self._accept, daemon=True)]
        self._threads[0].start()

    # -- the feed --------------------------------------------------------------------------
    def _accept(self) -> None:
        while not self._stopping.is_set():
            try:
                conn, _ = self._listener.accept()
            except OSError:
                return  # closed by stop()
            self.feeds += 1
            self._conns.append(conn)
            thread = threading.Thread(target=self._serve, args=(conn,), daemon=True)
            self._threads.append(thread)
            thread.start()

    def _channel(self, topic: str, type_name: str) -> Any:
        """Return the hub's channel of ``topic`` (made now if new, or if its type changed)."""
        foxglove = self._foxglove
        with self._channels_lock:
            channel = self.channels.get(topic)
            if channel is None or channel.schema_name() != type_name:
                if channel is not None:
                    channel.close()
                channel = self.channels[topic] = foxglove.Channel(
                    topic, schema=foxglove.Schema(
                        name=type_name, encoding='ros2msg',
                        data=message_definition(type_name).encode()), message_encoding='cdr')
            return channel

    def _serve(self, conn: socket.socket) -> None:
        """Relay one recorder's feed until it closes (the channels stay for the next law)."""
        channels: list[tuple[Any, bool]] = []
        stream = conn.makefile('rb')
        try:
            while True:
                header = stream.read(_HEADER.size)
                if len(header) < _HEADER.size:
                    return
                kind, length = _HEADER.unpack(header)
                payload = stream.read(length)
                if len(payload) < length:
                    return
                if kind == _ADVERTISE:
                    info = json.loads(payload)
                    channels.append((self._channel(info['topic'], info['type']),
                                     bool(info.get('clock'))))
                elif kind == _DATA:
                    index, stamp = _MESSAGE.unpack_from(payload)
                    channel, clock = channels[index]
                    data = payload[_MESSAGE.size:]
                    channel.log(data, log_time=stamp)
                    self.messages += 1
                    if clock:
                        try:
                            self.server.broadcast_time(wire.decode_clock(data))
                        except wire.MalformedMessage:
                            pass
        except (OSError, ValueError, IndexError, KeyError, struct.error):
            return  # a broken feed ends that law's channels, never the hub
        finally:
            stream.close()
            conn.close()

    # -- ROS: parameters and lifecycle services --------------------------------------------
    def _start_ros(self, domain_id: int, parameter_nodes: Sequence[str]) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from .foxglove_parameters import ParameterBridge
        context = Context()
        rclpy.init(context=context, domain_id=int(domain_id))
        node = rclpy.create_node('live_hub', context=context)
        executor = SingleThreadedExecutor(context=context)
        if parameter_nodes:
            self.bridge = ParameterBridge(node, parameter_nodes)
        executor.add_node(node)
        # The lifecycle calls spin their own executor (change_state), one call at a time.
        lifecycle = rclpy.create_node('live_hub_lifecycle', context=context)
        lifecycle_executor = SingleThreadedExecutor(context=context)
        lifecycle_executor.add_node(lifecycle)
        thread = threading.Thread(target=self._spin, args=(executor, context), daemon=True)
        self._ros = (context, node, executor, lifecycle, lifecycle_executor, thread,
                     threading.Lock())
        thread.start()

    @staticmethod
    def _spin(executor: Any, context: Any) -> None:
        while context.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: BLE001 - a context shut down under the spin
                return

    def _services(self) -> list[Any]:
        from foxglove import Schema
        from foxglove.websocket import MessageSchema, Service, ServiceSchema
        request = MessageSchema(encoding='json', schema=Schema(
            name='mrsus.LifecycleRequest', encoding='jsonschema',
            data=json.dumps({'type': 'object', 'properties': {}}).encode()))
        response = MessageSchema(encoding='json', schema=Schema(
            name='mrsus.LifecycleResponse', encoding='jsonschema', data=json.dumps(
                {'type': 'object', 'properties': {'success': {'type': 'boolean'},
                                                  'state': {'type': 'string'}}}).encode()))
        name = self.lifecycle_node.strip('/')
        return [Service(name=f'{name}/{verb}', schema=ServiceSchema(
            name='mrsus.LifecycleTransition', request=request, response=response),
            handler=lambda req, verb=verb: self._transition(verb))
            for verb in LIFECYCLE_SERVICES]

    def _transition(self, verb: str) -> bytes:
        """Send ``verb`` to the lifecycle node; return the JSON answer."""
        from mr_damper_bridge.lifecycle_drive import change_state
        if self._ros is None:
            raise RuntimeError('no ROS node in this hub')
        _context, _node, _executor, lifecycle, lifecycle_executor, _thread, lock = self._ros
        with lock:
            # 30 s: a fresh machine compiles the bridge's kernels during configure.
            ok, state = change_state(lifecycle, self.lifecycle_node, [verb], 30.0,
                                     lifecycle_executor)
        self.calls.append((verb, ok, state))
        return json.dumps({'success': bool(ok), 'state': state}).encode()

    def _stop_ros(self) -> None:
        if self._ros is None:
            return
        import rclpy
        context, node, executor, lifecycle, lifecycle_executor, thread, _lock = self._ros
        self._ros = None
        if self.bridge is not None:
            self.bridge.destroy(node)
        rclpy.try_shutdown(context=context)
        thread.join(5.0)
        for ex, n in ((executor, node), (lifecycle_executor, lifecycle)):
            ex.shutdown()
            n.destroy_node()

    def stop(self) -> None:
        """Stop the feed, the server and the hub's node."""
        self._stopping.set()
        self._listener.close()
        for conn in self._conns:
            try:
                conn.shutdown(socket.SHUT_RDWR)  # a feed still open ends its reader
            except OSError:
                pass
        for thread in self._threads:
            thread.join(2.0)
        self.server.stop()  # the clients' connections end; then the channels go
        for channel in self.channels.values():
            channel.close()
        self._stop_ros()
