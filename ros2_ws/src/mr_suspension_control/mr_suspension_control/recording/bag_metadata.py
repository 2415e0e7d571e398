# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What rosbag2 (Jazzy, metadata version 9) writes besides the messages: QoS and metadata.yaml.

A recording the recorder finishes is a rosbag2 bag directory: the ``.mcap`` file and a
``metadata.yaml`` beside it, so ``ros2 bag info DIR`` and ``ros2 bag play DIR`` on a full
ROS 2 install take it. Each MCAP channel carries ``offered_qos_profiles`` (the QoS its
publishers offered, as rosbag2 serialises them) so a player can republish with them.

``starting_time`` and ``duration`` span the earliest to the latest log time written. In
lockstep that is simulated time from 0 (``ros2 bag info`` prints a date in 1970, as for
any bag recorded with ``use_sim_time``); ``custom_data`` says which time it is
(``mrsus.time``). rosbag2's metadata has no field that keeps a topic out of a replay, so
``mrsus.replay`` says how to replay a bag that holds ``/clock``: ``ros2 bag play
--clock`` publishes its own clock, and the recorded one played beside it would be a
second ``/clock`` publisher.
"""
from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

__all__ = ['ROSBAG2_VERSION', 'qos_profiles_yaml', 'qos_dict', 'write_metadata_yaml',
           'INFINITE_DURATION', 'time_note', 'clock_replay_note']

#: rosbag2's metadata version of ROS 2 Jazzy.
ROSBAG2_VERSION = 9
#: RMW_DURATION_INFINITE as rosbag2 writes it.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}

_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic'}


def _duration(value: Any) -> dict[str, int]:
    ns = getattr(value, 'nanoseconds', None)
    if ns is None or ns <= 0 or ns >= 9223372036854775807:
        return dict(INFINITE_DURATION)
    return {'sec': int(ns // 1_000_000_000), 'nsec': int(ns % 1_000_000_000)}


def qos_dict(qos: Any) -> dict[str, Any]:
    """One ``rclpy.qos.QoSProfile`` as rosbag2 writes it (string policies, version >= 9)."""
    return {
        'history': _HISTORY.get(int(qos.history), 'unknown'),
        'depth': int(qos.depth),
        'reliability': _RELIABILITY.get(int(qos.reliability), 'unknown'),
        'durability': _DURABILITY.get(int(qos.durability), 'unknown'),
        'deadline': _duration(qos.deadline),
        'lifespan': _duration(qos.lifespan),
        'liveliness': _LIVELINESS.get(int(qos.liveliness), 'unknown'),
        'liveliness_lease_duration': _duration(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def qos_profiles_yaml(profiles: Iterable[Any]) -> str:
    """Return the ``offered_qos_profiles`` string of an MCAP channel (a YAML list)."""
    items = [qos_dict(p) for p in profiles]
    return _profiles_yaml(json.dumps(items)) if items else ''


@functools.lru_cache(maxsize=64)
def _profiles_yaml(items_json: str) -> str:
    # A recorder registers its channels at their first messages, in the loop's thread when
    # composed: yaml.safe_dump took 2 ms a channel (50 ms for the full vehicle's 26), and
    # the profiles repeat (every contract publisher offers the same). JSON keeps the order.
    return yaml.safe_dump(json.loads(items_json), sort_keys=False)


def time_note(simulated: bool) -> str:
    """Say which time the log times of a recording are (``custom_data['mrsus.time']``)."""
    if simulated:
        return ('simulated: log_time is the simulated time of each sample (its header '
                'stamp; /clock and diagnostics: the latest /clock), 0 at the start of the '
                'run, as rosbag2 records with use_sim_time; publish_time is the wall time')
    return 'wall: log_time and publish_time are the wall time (UTC) at reception'


def clock_replay_note(has_clock: bool) -> str:
    """Say how to replay a bag with or without ``/clock`` (``custom_data['mrsus.replay']``)."""
    if has_clock:
        return ('/clock is recorded (the simulated time of the run): replay it as the clock '
                'with `ros2 bag play DIR`, or with `ros2 bag play DIR --clock '
                '--exclude-topics /clock` to let the player publish the clock; never '
                'both, which would make two /clock publishers')
    return 'no /clock recorded: `ros2 bag play DIR --clock` gives replayed nodes a clock'


def write_metadata_yaml(mcap_path: str | Path, topics: Mapping[str, Mapping[str, Any]],
                        start_ns: int, end_ns: int, custom: Mapping[str, str] | None = None
                        ) -> Path:
    """
    Write ``metadata.yaml`` beside ``mcap_path`` (the bag directory is its folder).

    Parameters
    ----------
    mcap_path : str or Path
        The MCAP file of the bag.
    topics : mapping
        Topic name -> ``{'type': 'pkg/msg/Type', 'count': int, 'qos': [QoSProfile, ...]}``.
    start_ns, end_ns : int
        Log times (ns) of the first and last message.
    custom : mapping, optional
        ``custom_data`` string pairs (the run's parameters and provenance).

    """
    path = Path(mcap_path)
    counts = [int(t['count']) for t in topics.values()]
    duration = max(0, int(end_ns) - int(start_ns)) if counts and sum(counts) else 0
    info = {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': int(start_ns)},
        'message_count': int(sum(counts)),
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': t['type'],
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': [qos_dict(q) for q in t['qos']],
                                'type_description_hash': ''},
             'message_count': int(t['count'])}
            for name, t in topics.items()],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [path.name],
        'files': [{'path': path.name,
                   'starting_time': {'nanoseconds_since_epoch': int(start_ns)},
                   'duration': {'nanoseconds': duration},
                   'message_count': int(sum(counts))}],
        'custom_data': {str(k): str(v) for k, v in (custom or {}).items()},
        'ros_distro': 'jazzy',
    }
    out = path.parent / 'metadata.yaml'
    tmp = out.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    tmp.replace(out)  # never a half-written metadata.yaml beside a finished recording
    return out
