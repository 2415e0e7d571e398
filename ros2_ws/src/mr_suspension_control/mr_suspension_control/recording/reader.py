# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Reading a recording: its summary (topics, counts, metadata, time span) and its messages.

:func:`read_summary` needs a finished file (``recover_mcap`` first for a cut one);
:func:`iter_messages` decodes in log-time order and skips (counting) what does not decode.
"""
from __future__ import annotations

from collections import Counter
import io
import os
from pathlib import Path
from typing import Any, IO, Iterable, Iterator

from .schema import message_class, RecordingError

__all__ = ['read_summary', 'iter_messages', 'header_ns', 'open_recording']


def open_recording(path: str | os.PathLike | bytes | IO[bytes]) -> IO[bytes]:
    """Open a recording by path (RecordingError if there is none), bytes or a stream."""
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
    with open_recording(path) as stream:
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
    with open_recording(path) as stream:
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
