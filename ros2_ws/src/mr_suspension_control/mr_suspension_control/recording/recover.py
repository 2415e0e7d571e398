# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``recover_mcap IN OUT``: a readable file from a truncated one (a recorder killed with SIGKILL).

Everything up to the last complete chunk is copied into a finished file with a new summary.
"""
from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass
import json
import os
from pathlib import Path
import sys
from typing import Any

from mr_common.outputs import check_output_file

from .reader import open_recording
from .schema import RecordingError
from .writer import McapWriter

__all__ = ['recover', 'recover_main', 'RecoverReport']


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
    with open_recording(src) as stream:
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
