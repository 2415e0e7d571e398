# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
MCAP recording of the graph without rosbag2: writer, reader, run summary and recovery.

Files follow what independent readers accept (docs/architecture.md, section 5): profile
``ros2``, schema encoding ``ros2msg``, schema name ``pkg/msg/Type``, schema
text = the type's ``.msg`` file, then each message type it depends on after a
line of 80 ``=`` and ``MSG: pkg/Type`` (built from the ``.msg`` files
installed under ``share/<pkg>/msg``), message encoding ``cdr`` with the bytes
of ``rclpy.serialization.serialize_message`` (what a raw subscription hands
over). ``rosbags.highlevel.AnyReader``, ``mcap_ros2.decoder`` and Foxglove
open them.

* :class:`McapWriter` - write raw CDR or messages, usable in-process;
  :meth:`McapWriter.add_metadata` stores the recorder's counts.
* :func:`read_summary`, :func:`iter_messages`, :func:`load_run` - what a file
  holds; the time histories of a run and the figures computed from them.
* :func:`recover` / ``recover_mcap IN OUT`` - rewrite a readable file from a
  truncated one (a recorder killed with SIGKILL): everything up to the last
  complete chunk.
"""
from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache
import importlib
import io
import json
import math
import os
from pathlib import Path
import re
import sys
from typing import Any, IO, Iterable, Iterator, Mapping

from mr_common.outputs import check_output_file
import numpy as np

__all__ = [
    'message_definition', 'McapWriter', 'read_summary', 'iter_messages', 'RunData',
    'load_run', 'recover', 'recover_main', 'RecordingError', 'message_class', 'header_ns',
    'loop_values',
]

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEPARATOR = '=' * 80
#: Name of the metadata record holding the recorder's counts.
RECORDER_METADATA = 'mrsus_recorder'
#: Name of the metadata record describing the run (parameters, files, revision).
RUN_METADATA = 'mrsus_run'


class RecordingError(ValueError):
    """A recording cannot be read or written; the message names the file."""


# -- schemas ---------------------------------------------------------------------------------
def _split_type(type_name: str) -> tuple[str, str]:
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise RecordingError(f'{type_name!r} is not a message type name (pkg/msg/Type)')


def _share_dirs() -> list[Path]:
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share')
    venv = os.environ.get('VIRTUAL_ENV')
    if venv:
        dirs.append(Path(venv) / 'share')
    dirs.append(Path(sys.prefix) / 'share')
    return dirs


@lru_cache(maxsize=None)
def _msg_text(package: str, name: str) -> str:
    for share in _share_dirs():
        candidate = share / package / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate.read_text()
    try:
        from ament_index_python.packages import get_package_share_directory
        candidate = Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate.read_text()
    except Exception:  # noqa: BLE001 - fall through to the error below
        pass
    raise RecordingError(f'no {package}/msg/{name}.msg under the share directories of '
                         f'AMENT_PREFIX_PATH; is the message package installed?')


def _dependencies(package: str, text: str) -> list[tuple[str, str]]:
    deps = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or '=' in tokens[1] or (len(tokens) > 2 and tokens[2].startswith('=')):
            continue  # a constant
        base = re.sub(r'\[.*\]$', '', tokens[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in _PRIMITIVES:
            continue
        if '/' in base:
            pkg, typ = _split_type(base)
        elif base == 'Header':
            pkg, typ = 'std_msgs', 'Header'
        else:
            pkg, typ = package, base
        deps.append((pkg, typ))
    return deps


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Return the ros2msg schema text of ``pkg/msg/Type`` with all its dependencies."""
    package, name = _split_type(type_name)
    root = _msg_text(package, name)
    order: list[tuple[str, str]] = []
    seen = {(package, name)}

    def visit(pkg: str, text: str) -> None:
        for dep in _dependencies(pkg, text):
            if dep not in seen:
                seen.add(dep)
                order.append(dep)
                visit(dep[0], _msg_text(*dep))

    visit(package, root)
    parts = [root.rstrip('\n')]
    for pkg, typ in order:
        parts.append(f'{_SEPARATOR}\nMSG: {pkg}/{typ}\n{_msg_text(pkg, typ).rstrip(chr(10))}')
    return '\n'.join(parts) + '\n'


@lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """Return the generated Python class of ``pkg/msg/Type``."""
    package, name = _split_type(type_name)
    return getattr(importlib.import_module(f'{package}.msg'), name)


# -- writer ----------------------------------------------------------------------------------
class McapWriter:
    """
    An MCAP file of ROS 2 messages (raw CDR), written as it goes.

    Parameters
    ----------
    output : path or binary stream
    compression : {'zstd', 'lz4', 'none'}
    chunk_size : int
        Bytes per chunk; a file cut short loses at most its last chunk.

    """

    def __init__(self, output: str | os.PathLike | IO[bytes], compression: str = 'zstd',
                 chunk_size: int = 64 * 1024) -> None:
        from mcap.writer import CompressionType, Writer
        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                 'none': CompressionType.NONE}
        if compression not in kinds:
            raise RecordingError(f'compression must be one of {sorted(kinds)}, got '
                                 f'{compression!r}')
        if isinstance(output, (str, os.PathLike)):
            self.path: Path | None = Path(output)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream: IO[bytes] = open(self.path, 'wb')
            self._owns = True
        else:
            self.path = None
            self._stream = output
            self._owns = False
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=kinds[compression])
        self._writer.start(profile='ros2', library='mrsus')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self.written = 0
        self.flushed = 0  #: messages written when :meth:`flush` last ran
        self.per_topic: Counter[str] = Counter()
        self._topic_of: dict[int, str] = {}
        self.types: dict[str, str] = {}
        self.first_ns: int | None = None  #: log time of the first message written
        self.last_ns: int | None = None   #: and of the last
        self.closed = False

    def add_schema(self, type_name: str) -> int:
        """
        Register the schema of ``pkg/msg/Type`` (idempotent); returns its id.

        A recorder does it when it subscribes: the schema text takes about 2 ms a type to
        build, which would otherwise fall on the topic's first message.
        """
        schema = self._schemas.get(type_name)
        if schema is None:
            schema = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode())
            self._schemas[type_name] = schema
        return schema

    def add_channel(self, topic: str, type_name: str,
                    metadata: Mapping[str, str] | None = None) -> int:
        """
        Register ``topic`` of ``pkg/msg/Type``; returns its channel id (idempotent).

        ``metadata`` is the channel's user data (the ros2 profile's
        ``offered_qos_profiles``).
        """
        if topic in self._channels:
            return self._channels[topic]
        schema = self.add_schema(type_name)
        channel = self._writer.register_channel(topic=topic, message_encoding='cdr',
                                                schema_id=schema,
                                                metadata=dict(metadata or {}))
        self.types[topic] = type_name
        self._channels[topic] = channel
        self._sequence[channel] = 0
        self._topic_of[channel] = topic
        return channel

    def write(self, channel_id: int, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one CDR-serialised message."""
        seq = self._sequence[channel_id] = self._sequence[channel_id] + 1
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else publish_time_ns, sequence=seq)
        self.written += 1
        self.per_topic[self._topic_of[channel_id]] += 1
        if self.first_ns is None:
            self.first_ns = log_time_ns
        self.last_ns = log_time_ns

    def write_message(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Serialise and write a message object (registers its channel on first use)."""
        from rclpy.serialization import serialize_message
        module = type(msg).__module__.split('.')[0]
        channel = self.add_channel(topic, f'{module}/msg/{type(msg).__name__}')
        self.write(channel, serialize_message(msg), log_time_ns)

    def flush(self) -> None:
        """
        Write the open chunk (if it holds messages) and flush the file to the OS.

        What was flushed survives the process being killed (``recover`` reads it).
        """
        if self.closed:
            return
        self._writer.flush()
        self.flushed = self.written

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def close(self) -> None:
        """Finish the file (summary, footer); idempotent."""
        if self.closed:
            return
        self.closed = True
        self._writer.finish()
        if self._owns:
            self._stream.close()
        else:
            self._stream.flush()

    def __enter__(self) -> 'McapWriter':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


# -- reading ---------------------------------------------------------------------------------
def _open(path: str | os.PathLike | bytes | IO[bytes]) -> IO[bytes]:
    if isinstance(path, bytes):
        return io.BytesIO(path)
    if isinstance(path, (str, os.PathLike)):
        if not Path(path).is_file():
            raise RecordingError(f'{path}: no such recording')
        return open(path, 'rb')
    return path


def read_summary(path: str | os.PathLike) -> dict[str, Any]:
    """Topics (type, message count), metadata and time span of a finished recording."""
    from mcap.reader import make_reader
    with _open(path) as stream:
        try:
            reader = make_reader(stream)
            summary = reader.get_summary()
        except Exception as exc:  # noqa: BLE001 - mcap raises several kinds on a cut file
            raise RecordingError(f'{path}: not a finished MCAP file ({type(exc).__name__}: '
                                 f'{exc}); run `recover_mcap {path} OUT` first') from None
        if summary is None or summary.statistics is None:
            raise RecordingError(f'{path}: no summary section (truncated?); run '
                                 f'`recover_mcap {path} OUT` first')
        counts = summary.statistics.channel_message_counts
        topics = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topics[channel.topic] = {'type': schema.name if schema else '',
                                     'count': int(counts.get(cid, 0))}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        stats = summary.statistics
        return {'topics': topics, 'metadata': metadata,
                'message_count': int(stats.message_count),
                'start_ns': int(stats.message_start_time), 'end_ns': int(stats.message_end_time)}


def iter_messages(path: str | os.PathLike, topics: Iterable[str] | None = None,
                  skipped: Counter | None = None) -> Iterator[tuple[str, str, int, Any]]:
    """
    Yield (topic, type name, log time ns, deserialised message) in log-time order.

    A message whose bytes do not decode (a hostile peer's garbage, kept by the recorder as
    it came) is skipped and counted per topic in ``skipped``; it never ends the read.
    """
    from mcap.reader import make_reader

    from mr_common.wire import deserialize, MalformedMessage
    wanted = None if topics is None else set(topics)
    with _open(path) as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(topics=None if wanted is None
                                                             else list(wanted),
                                                             log_time_order=True):
            cls = message_class(schema.name)
            try:
                msg = deserialize(message.data, cls)
            except MalformedMessage:
                if skipped is not None:
                    skipped[channel.topic] += 1
                continue
            yield channel.topic, schema.name, message.log_time, msg


def header_ns(msg: Any) -> int:
    """Return a stamped message's header stamp in nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def loop_values(plant: Mapping[str, str]) -> dict[str, Any]:
    """Return a plant's diagnostics values as numbers where they are numbers."""
    out: dict[str, Any] = {}
    for key, value in plant.items():
        try:
            out[key] = int(value)
        except ValueError:
            try:
                out[key] = float(value)
            except ValueError:
                out[key] = {'true': True, 'false': False}.get(value, value)
    return out


@dataclass
class RunData:
    """Time histories of one recorded run, one row per plant sample (deduplicated by stamp)."""

    path: str
    stamp_ns: np.ndarray
    body_velocity: np.ndarray
    body_acceleration: np.ndarray
    stroke: np.ndarray
    stroke_rate: np.ndarray
    damper_force: np.ndarray
    tire_load: np.ndarray
    current: np.ndarray          #: current commanded for the sample (A); NaN if none recorded
    force_request: np.ndarray    #: NaN for current laws or none recorded
    plant: dict[str, str]        #: the plant's last diagnostics values
    nodes: dict[str, dict[str, str]]  #: last diagnostics of every node, by name
    recorder: dict[str, str]     #: the recorder's metadata (received / written counts)
    topics: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: messages per topic that could not be decoded (skipped, not fatal)
    undecodable: dict[str, int] = field(default_factory=dict)

    @property
    def installation_ratio(self) -> float:
        return float(self.plant.get('installation_ratio', 'nan'))

    @property
    def time_s(self) -> np.ndarray:
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9 if self.stamp_ns.size else self.stamp_ns

    @property
    def deflection(self) -> np.ndarray:
        """Suspension deflection x_b - x_w (m): the recorded stroke / the installation ratio."""
        return self.stroke / self.installation_ratio

    def metrics(self) -> dict[str, float]:
        """RMS body acceleration (m/s^2), deflection (m) and dynamic tyre load (N)."""
        from mr_damper_plant.metrics import rms
        return {'rms_body_accel': float(rms(self.body_acceleration)),
                'rms_deflection': float(rms(self.deflection)),
                'rms_tire_load': float(rms(self.tire_load))}

    def diagnostics_level(self) -> str:
        """
        Return the worst diagnostics level any node reported over the run: OK, WARN or ERROR.

        Each loop node carries ``worst_level`` in its diagnostics values; a
        recording from before those existed reads as 'unknown'.
        """
        order = ('OK', 'WARN', 'ERROR')
        levels = [values.get('worst_level') for values in (self.plant, *self.nodes.values())]
        known = [order.index(v) for v in levels if v in order]
        return order[max(known)] if known else 'unknown'

    def loop(self) -> dict[str, Any]:
        """Return the plant's loop statistics, as numbers where they are numbers."""
        return loop_values(self.plant)


def _series(by_stamp: dict[int, Any], stamps: np.ndarray) -> np.ndarray:
    return np.array([by_stamp.get(int(s), math.nan) for s in stamps], dtype=float)


def load_run(path: str | os.PathLike, namespace: str = '/') -> RunData:
    """Read a recording of one plant (topics under ``namespace``) into time histories."""
    from mr_common import diagnostics as diag
    from mr_common import topics as t
    ns = '/' + namespace.strip('/')
    prefix = ns if ns != '/' else ''

    def full(name: str) -> str:
        return name if name.startswith('/') else f'{prefix}/{name}'

    names = {full(n): n for n in (t.BODY_VELOCITY, t.DAMPER_STATE, t.BODY_ACCELERATION,
                                  t.WHEEL_LOAD, t.CURRENT_COMMAND, t.FORCE_REQUEST,
                                  t.DIAGNOSTICS)}
    series: dict[str, dict[int, Any]] = {n: {} for n in names.values()}
    nodes: dict[str, dict[str, str]] = {}
    plant: dict[str, str] = {}
    skipped: Counter[str] = Counter()
    for topic, _type, _t, msg in iter_messages(path, names, skipped):
        name = names[topic]
        if name == t.DIAGNOSTICS:
            for status in msg.status:
                values = diag.status_values(status)
                nodes[status.name] = values
                if values.get(diag.ROLE_KEY) == t.ROLE_PLANT:
                    plant = values
            continue
        stamp = header_ns(msg)
        store = series[name]
        if name == t.DAMPER_STATE:
            store[stamp] = (msg.vector.x, msg.vector.y, msg.vector.z)
        elif name == t.BODY_VELOCITY:
            store[stamp] = msg.twist.linear.z
        elif name == t.BODY_ACCELERATION:
            store[stamp] = msg.accel.linear.z
        elif name == t.WHEEL_LOAD:
            store[stamp] = msg.wrench.force.z
        elif name == t.CURRENT_COMMAND:
            store.setdefault(stamp, msg.vector.x)
        elif name == t.FORCE_REQUEST:
            store.setdefault(stamp, msg.wrench.force.z)
    stamps = np.array(sorted(series[t.BODY_ACCELERATION]), dtype=np.int64)
    state = series[t.DAMPER_STATE]
    triple = np.array([state.get(int(s), (math.nan,) * 3) for s in stamps],
                      dtype=float).reshape(-1, 3)
    try:
        summary = read_summary(path)
        recorder = summary['metadata'].get(RECORDER_METADATA, {})
        topics = summary['topics']
    except RecordingError:
        recorder, topics = {}, {}
    return RunData(path=str(path), stamp_ns=stamps,
                   body_velocity=_series(series[t.BODY_VELOCITY], stamps),
                   body_acceleration=_series(series[t.BODY_ACCELERATION], stamps),
                   stroke=triple[:, 0], stroke_rate=triple[:, 1], damper_force=triple[:, 2],
                   tire_load=_series(series[t.WHEEL_LOAD], stamps),
                   current=_series(series[t.CURRENT_COMMAND], stamps),
                   force_request=_series(series[t.FORCE_REQUEST], stamps),
                   plant=plant, nodes=nodes, recorder=recorder, topics=topics,
                   undecodable=dict(skipped))


# -- recovery --------------------------------------------------------------------------------
@dataclass
class RecoverReport:
    messages: int
    channels: int
    schemas: int
    metadata: int
    complete: bool   #: the input ended properly (its data section was closed)
    error: str = ''

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def recover(src: str | os.PathLike, dst: str | os.PathLike, compression: str = 'zstd'
            ) -> RecoverReport:
    """
    Copy every complete record of ``src`` (possibly truncated) into a finished ``dst``.

    Reads ``src`` front to back without seeking (the summary at the end is not
    needed) and stops at the first record that is cut short or unreadable, so
    the output holds everything up to the last complete chunk.
    """
    from mcap.records import Attachment, Channel, DataEnd, Footer, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    if Path(src).resolve() == Path(dst).resolve():
        raise RecordingError('recover: IN and OUT must be different files')
    schemas: dict[int, Schema] = {}
    channel_ids: dict[int, int] = {}
    out = McapWriter(dst, compression=compression)
    writer = out._writer
    schema_ids: dict[int, int] = {}
    counts = Counter()
    complete = False
    error = ''
    with _open(src) as stream:
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    if record.id in channel_ids:
                        continue
                    sid = 0
                    if record.schema_id:
                        if record.schema_id not in schema_ids:
                            s = schemas[record.schema_id]
                            schema_ids[record.schema_id] = writer.register_schema(
                                name=s.name, encoding=s.encoding, data=s.data)
                            counts['schemas'] += 1
                        sid = schema_ids[record.schema_id]
                    channel_ids[record.id] = writer.register_channel(
                        topic=record.topic, message_encoding=record.message_encoding,
                        schema_id=sid, metadata=dict(record.metadata))
                    counts['channels'] += 1
                elif isinstance(record, Message):
                    if record.channel_id not in channel_ids:
                        continue
                    writer.add_message(channel_id=channel_ids[record.channel_id],
                                       log_time=record.log_time, data=record.data,
                                       publish_time=record.publish_time,
                                       sequence=record.sequence)
                    counts['messages'] += 1
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, dict(record.metadata))
                    counts['metadata'] += 1
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.create_time, record.log_time, record.name,
                                          record.media_type, record.data)
                elif isinstance(record, (DataEnd, Footer)):
                    complete = True
                    break
        except Exception as exc:  # noqa: BLE001 - a cut-short record ends the recovery
            error = f'{type(exc).__name__}: {exc}'
    out.close()
    return RecoverReport(messages=counts['messages'], channels=counts['channels'],
                         schemas=counts['schemas'], metadata=counts['metadata'],
                         complete=complete, error=error)


def recover_main(argv: list[str] | None = None) -> int:
    """``recover_mcap IN OUT``: rewrite a readable MCAP from a truncated one."""
    parser = argparse.ArgumentParser(
        prog='recover_mcap', description='Rewrite a readable MCAP file from a truncated one '
        '(for example a recorder killed with SIGKILL): every message up to the last complete '
        'chunk, with a new summary.')
    parser.add_argument('input', type=Path, help='the truncated .mcap')
    parser.add_argument('output', type=Path, help='the .mcap to write')
    parser.add_argument('--compression', default='zstd', choices=('zstd', 'lz4', 'none'))
    parser.add_argument('--force', action='store_true', help='overwrite OUT if it exists')
    args = parser.parse_args(argv)
    if not args.input.is_file():
        print(f'recover_mcap: error: {args.input}: no such file', file=sys.stderr)
        return 2
    try:
        check_output_file(args.output, args.force)
        if args.output.resolve() == args.input.resolve():
            raise ValueError('OUT is IN; write the recovered file beside the damaged one')
    except ValueError as exc:
        print(f'recover_mcap: error: {exc}', file=sys.stderr)
        return 2
    try:
        report = recover(args.input, args.output, args.compression)
    except (RecordingError, OSError) as exc:
        print(f'recover_mcap: error: {exc}', file=sys.stderr)
        return 2
    state = 'complete file' if report.complete else f'truncated ({report.error or "no footer"})'
    print(f'recover_mcap: {args.input} ({state}): wrote {report.messages} messages on '
          f'{report.channels} channels to {args.output}')
    print(json.dumps(report.as_dict()))
    return 0 if report.messages or report.channels else 1
