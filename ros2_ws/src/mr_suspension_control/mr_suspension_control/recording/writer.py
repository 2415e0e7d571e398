# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The MCAP writer of the recorder: raw CDR (or message objects) to a ``ros2``-profile file.

Schemas as :mod:`.schema` builds them, message encoding ``cdr`` with the bytes of
``rclpy.serialization.serialize_message`` (what a raw subscription hands over), so
``rosbags.highlevel.AnyReader``, ``mcap_ros2.decoder`` and Foxglove open the files.
"""
from __future__ import annotations

from collections import Counter
import os
from pathlib import Path
from typing import Any, IO, Mapping

from .schema import message_definition, RecordingError

__all__ = ['McapWriter', 'RECORDER_METADATA', 'RUN_METADATA']

#: Name of the metadata record holding the recorder's counts.
RECORDER_METADATA = 'mrsus_recorder'
#: Name of the metadata record describing the run (parameters, files, revision).
RUN_METADATA = 'mrsus_run'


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
        #: earliest and latest log time written (ns): the bag's starting time and end. In
        #: lockstep the messages come in slightly out of log-time order, so not first/last.
        self.start_ns: int | None = None
        self.end_ns: int | None = None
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
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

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
