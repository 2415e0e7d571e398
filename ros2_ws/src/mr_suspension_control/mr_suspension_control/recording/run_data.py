# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A recorded run read back: the contract's fields per sample, diagnostics, the recorder's counts.

:func:`read_contract` is the one decoding of the contract topics of a recording (which
field of which message means what, :mod:`mr_common.topics`), one value per sample stamp
(a repeated sample kept once: the state topics keep the last copy, the answers the
first). :func:`load_run` builds a quarter car's :class:`RunData` on it;
:mod:`.full_vehicle` builds the full vehicle's on the same function.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
import math
import os
from typing import Any, Callable, Hashable, Mapping

from mr_common import diagnostics as diag
from mr_common import topics as t
import numpy as np

from .reader import header_ns, iter_messages, read_summary
from .schema import RecordingError
from .writer import RECORDER_METADATA

__all__ = ['RunData', 'load_run', 'loop_values', 'read_contract', 'ContractSeries',
           'recorder_counts']

#: What a sample of each contract topic carries, by topic name.
_FIELDS: dict[str, Callable[[Any], Any]] = {
    t.DAMPER_STATE: lambda m: (m.vector.x, m.vector.y, m.vector.z),
    t.BODY_VELOCITY: lambda m: m.twist.linear.z,
    t.BODY_ACCELERATION: lambda m: m.accel.linear.z,
    t.WHEEL_LOAD: lambda m: m.wrench.force.z,
    t.CURRENT_COMMAND: lambda m: m.vector.x,
    t.FORCE_REQUEST: lambda m: m.wrench.force.z,
    t.MODAL_VELOCITY: lambda m: (m.twist.linear.z, m.twist.angular.y, m.twist.angular.x),
    t.MODAL_ACCELERATION: lambda m: (m.accel.linear.z, m.accel.angular.y, m.accel.angular.x),
}
#: Answers: the first answer to a sample is the one the plant applied.
_FIRST_WINS = frozenset((t.CURRENT_COMMAND, t.FORCE_REQUEST))


@dataclass
class ContractSeries:
    """What :func:`read_contract` read: values by stamp per key, the last diagnostics."""

    series: dict[Hashable, dict[int, Any]]
    plant: dict[str, str]             #: the plant's last diagnostics values
    nodes: dict[str, dict[str, str]]  #: last diagnostics of every node, by status name
    undecodable: dict[str, int]       #: messages per topic that could not be decoded
    #: status name -> the message of its last report at level ERROR (the cause)
    errors: dict[str, str] = field(default_factory=dict)


def read_contract(path: str | os.PathLike, wanted: Mapping[str, tuple[Hashable, str]],
                  namespace: str = '/') -> ContractSeries:
    """
    Read the contract topics of a recording, one value per sample stamp.

    Parameters
    ----------
    path : path
        The ``.mcap`` file.
    wanted : mapping
        Recorded topic -> (key of its series, its contract topic name); a contract name of
        :data:`mr_common.topics.DIAGNOSTICS` collects the statuses instead.
    namespace : str
        The plant is the status of role plant from a node in this namespace (any plant's
        if the statuses do not name their node).

    """
    home = '/' + namespace.strip('/')
    series: dict[Hashable, dict[int, Any]] = {key: {} for key, name in wanted.values()
                                              if name != t.DIAGNOSTICS}
    nodes: dict[str, dict[str, str]] = {}
    plant: dict[str, str] = {}
    errors: dict[str, str] = {}
    skipped: Counter[str] = Counter()
    for topic, _type, _t, msg in iter_messages(path, wanted, skipped):
        key, name = wanted[topic]
        if name == t.DIAGNOSTICS:
            for status in msg.status:
                values = diag.status_values(status)
                nodes[status.name] = values
                if diag.level_of(status) == 2:
                    errors[status.name] = status.message
                node = values.get(diag.NODE_KEY)
                if (values.get(diag.ROLE_KEY) == t.ROLE_PLANT
                        and (node is None or ('/' + node.rpartition('/')[0].strip('/')) == home)):
                    plant = values
            continue
        value = _FIELDS[name](msg)
        if name in _FIRST_WINS:
            series[key].setdefault(header_ns(msg), value)
        else:
            series[key][header_ns(msg)] = value
    return ContractSeries(series=series, plant=plant, nodes=nodes, undecodable=dict(skipped),
                          errors=errors)


def recorder_counts(path: str | os.PathLike) -> tuple[dict[str, str], dict[str, Any]]:
    """Return the recorder's metadata and the topics of a finished file (empty if cut)."""
    try:
        summary = read_summary(path)
    except RecordingError:
        return {}, {}
    return summary['metadata'].get(RECORDER_METADATA, {}), summary['topics']


def loop_values(plant: Mapping[str, str]) -> dict[str, Any]:
    """Return a plant's diagnostics values as numbers where they are numbers (n/a: NaN)."""
    out: dict[str, Any] = {}
    for key, value in plant.items():
        if value == diag.NOT_AVAILABLE:
            out[key] = math.nan
            continue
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
    #: status name -> message of its last ERROR report (what went wrong)
    errors: dict[str, str] = field(default_factory=dict)

    @property
    def installation_ratio(self) -> float:
        return diag.value_number(self.plant, 'installation_ratio')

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
    ns = '/' + namespace.strip('/')
    prefix = ns if ns != '/' else ''

    def full(name: str) -> str:
        return name if name.startswith('/') else f'{prefix}/{name}'

    wanted = {full(n): (n, n) for n in (t.BODY_VELOCITY, t.DAMPER_STATE, t.BODY_ACCELERATION,
                                        t.WHEEL_LOAD, t.CURRENT_COMMAND, t.FORCE_REQUEST)}
    # Every node reports on the absolute topic; a recording made before that, under ns/.
    statuses = (t.DIAGNOSTICS, t.DIAGNOSTICS)
    wanted[diag.DIAGNOSTICS_TOPIC] = wanted[full(t.DIAGNOSTICS)] = statuses
    read = read_contract(path, wanted, namespace)
    series = read.series
    stamps = np.array(sorted(series[t.BODY_ACCELERATION]), dtype=np.int64)
    state = series[t.DAMPER_STATE]
    triple = np.array([state.get(int(s), (math.nan,) * 3) for s in stamps],
                      dtype=float).reshape(-1, 3)
    recorder, topics = recorder_counts(path)
    return RunData(path=str(path), stamp_ns=stamps,
                   body_velocity=_series(series[t.BODY_VELOCITY], stamps),
                   body_acceleration=_series(series[t.BODY_ACCELERATION], stamps),
                   stroke=triple[:, 0], stroke_rate=triple[:, 1], damper_force=triple[:, 2],
                   tire_load=_series(series[t.WHEEL_LOAD], stamps),
                   current=_series(series[t.CURRENT_COMMAND], stamps),
                   force_request=_series(series[t.FORCE_REQUEST], stamps),
                   plant=read.plant, nodes=read.nodes, recorder=recorder, topics=topics,
                   undecodable=read.undecodable, errors=read.errors)
