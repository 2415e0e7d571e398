# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The recording's public names in one import (kept for the callers of the former module).

Each job lives in its own module: :mod:`.schema` (ros2msg schema text, message classes),
:mod:`.writer` (:class:`McapWriter`), :mod:`.reader` (summary, messages in log-time
order), :mod:`.run_data` (a run's time histories and the one decoding of the contract
topics) and :mod:`.recover` (``recover_mcap IN OUT``).
"""
from __future__ import annotations

from .reader import header_ns, iter_messages, open_recording, read_summary
from .recover import recover, recover_main, RecoverReport
from .run_data import load_run, loop_values, read_contract, RunData
from .schema import message_class, message_definition, RecordingError
from .writer import McapWriter, RECORDER_METADATA, RUN_METADATA

__all__ = [
    'message_definition', 'McapWriter', 'read_summary', 'iter_messages', 'RunData',
    'load_run', 'recover', 'recover_main', 'RecordingError', 'message_class', 'header_ns',
    'loop_values', 'read_contract', 'open_recording', 'RecoverReport', 'RECORDER_METADATA',
    'RUN_METADATA',
]
