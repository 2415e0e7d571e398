# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A recorded full-vehicle run read back: per-corner and modal time histories, its figures.

:func:`load_full_vehicle_run` reads a recording of the full-vehicle graph (the topics of
:func:`mr_common.topics.full_vehicle_topics`) into a :class:`FullVehicleRun`: one column
per plant sample (deduplicated by stamp: :func:`~.run_data.read_contract`, the decoding
:func:`~.run_data.load_run` uses for the quarter car), per-corner arrays (4, n) in
:data:`~mr_damper_plant.full_vehicle.CORNERS` order, modal arrays (3, n) (heave, pitch,
roll), the seat-point acceleration (from the modal accelerations and the seat position
the plant reports) and the last diagnostics of
every node. :meth:`FullVehicleRun.metrics` gives the figures ``run_graph --vehicle full``
writes to ``summary.json``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import os
from typing import Any

from mr_common import diagnostics as diag
from mr_common import topics as t
from mr_damper_plant.full_vehicle import CORNERS
import numpy as np

from .run_data import loop_values, read_contract, recorder_counts

__all__ = ['FullVehicleRun', 'load_full_vehicle_run']


@dataclass
class FullVehicleRun:
    """Time histories of one recorded full-vehicle run, one column per plant sample."""

    path: str
    stamp_ns: np.ndarray
    body_velocity: np.ndarray      #: (4, n) sprung-mass velocity at each corner, m/s
    body_acceleration: np.ndarray  #: (4, n) m/s^2
    stroke: np.ndarray             #: (4, n) m
    stroke_rate: np.ndarray        #: (4, n) m/s
    damper_force: np.ndarray       #: (4, n) N
    tire_load: np.ndarray          #: (4, n) N
    current: np.ndarray            #: (4, n) A commanded for the sample; NaN where none
    force_request: np.ndarray      #: (4, n) N; NaN for current laws
    modal_velocity: np.ndarray     #: (3, n) heave m/s, pitch and roll rad/s
    modal_acceleration: np.ndarray  #: (3, n) heave m/s^2, pitch and roll rad/s^2
    plant: dict[str, str]          #: the plant's last diagnostics values
    nodes: dict[str, dict[str, str]]  #: last diagnostics of every node, by name
    recorder: dict[str, str]       #: the recorder's metadata (received / written counts)
    topics: dict[str, dict[str, Any]] = field(default_factory=dict)
    undecodable: dict[str, int] = field(default_factory=dict)

    @property
    def corners(self) -> tuple[str, ...]:
        return CORNERS

    @property
    def dt_s(self) -> float:
        return diag.value_number(self.plant, 'dt_s', 1e-3)

    @property
    def installation_ratio(self) -> np.ndarray:
        """(4,) each corner's ratio, as the plant reported it."""
        return np.array([diag.value_number(self.plant, f'{c}.installation_ratio')
                         for c in self.corners])

    @property
    def deflection(self) -> np.ndarray:
        """(4, n) suspension deflection x_b - x_w (m): recorded stroke / the corner's ratio."""
        return self.stroke / self.installation_ratio[:, None]

    @property
    def seat_acceleration(self) -> np.ndarray:
        """(n,) vertical acceleration at the seat point: heave + x_s pitch + y_s roll."""
        x, y = diag.value_number(self.plant, 'seat_x_m'), diag.value_number(self.plant, 'seat_y_m')
        qdd = self.modal_acceleration
        return qdd[0] + x * qdd[1] + y * qdd[2]

    def loop(self) -> dict[str, Any]:
        """Return the plant's loop statistics, as numbers where they are numbers."""
        return loop_values(self.plant)

    def metrics(self) -> dict[str, Any]:
        """
        RMS heave, pitch, roll acceleration; seat acceleration (RMS, Wk RMS, VDV); corners.

        Per-corner RMS deflection (m) and dynamic tyre load (N) are lists in corner order,
        with their largest corner as ``*_max_corner``.
        """
        from mr_damper_plant.metrics import rms, vdv, wk_weighted
        qdd = self.modal_acceleration
        seat = np.nan_to_num(self.seat_acceleration)
        weighted = wk_weighted(seat, self.dt_s) if seat.size else seat
        deflection = [float(rms(row)) for row in self.deflection]
        tire = [float(rms(row)) for row in self.tire_load]
        return {'rms_heave_accel': float(rms(qdd[0])), 'rms_pitch_accel': float(rms(qdd[1])),
                'rms_roll_accel': float(rms(qdd[2])),
                'rms_seat_accel': float(rms(self.seat_acceleration)),
                'seat_wk_rms_accel': float(rms(weighted)),
                'seat_vdv': float(vdv(weighted, self.dt_s)) if seat.size else math.nan,
                'rms_body_accel_corner': [float(rms(row)) for row in self.body_acceleration],
                'rms_deflection_corner': deflection, 'rms_tire_load_corner': tire,
                'rms_deflection_max_corner': max(deflection),
                'rms_tire_load_max_corner': max(tire)}


def load_full_vehicle_run(path: str | os.PathLike) -> FullVehicleRun:
    """Read a recording of the full-vehicle graph (see the module)."""
    wanted: dict[str, tuple[tuple[int, str], str]] = {}
    for i, corner in enumerate(CORNERS):
        # <corner>/diagnostics: a recording made before every node reported on /diagnostics
        for name in (t.BODY_VELOCITY, t.DAMPER_STATE, t.BODY_ACCELERATION, t.WHEEL_LOAD,
                     t.CURRENT_COMMAND, t.FORCE_REQUEST, t.DIAGNOSTICS):
            wanted[f'/{corner}/{name}'] = ((i, name), name)
    for name in (t.MODAL_VELOCITY, t.MODAL_ACCELERATION, t.DIAGNOSTICS):
        wanted[f'/{name}'] = ((-1, name), name)
    read = read_contract(path, wanted)
    series = read.series
    stamps = np.array(sorted(series[(-1, t.MODAL_ACCELERATION)]), dtype=np.int64)

    def rows(name: str) -> np.ndarray:
        return np.array([[series[(i, name)].get(int(s), math.nan) for s in stamps]
                         for i in range(len(CORNERS))], dtype=float).reshape(len(CORNERS), -1)

    def triples(key: tuple[int, str]) -> np.ndarray:
        return np.array([series[key].get(int(s), (math.nan,) * 3) for s in stamps],
                        dtype=float).reshape(-1, 3).T

    state = np.stack([triples((i, t.DAMPER_STATE)) for i in range(len(CORNERS))])
    recorder, topics = recorder_counts(path)
    return FullVehicleRun(
        path=str(path), stamp_ns=stamps, body_velocity=rows(t.BODY_VELOCITY),
        body_acceleration=rows(t.BODY_ACCELERATION), stroke=state[:, 0],
        stroke_rate=state[:, 1], damper_force=state[:, 2], tire_load=rows(t.WHEEL_LOAD),
        current=rows(t.CURRENT_COMMAND), force_request=rows(t.FORCE_REQUEST),
        modal_velocity=triples((-1, t.MODAL_VELOCITY)),
        modal_acceleration=triples((-1, t.MODAL_ACCELERATION)), plant=read.plant,
        nodes=read.nodes, recorder=recorder, topics=topics, undecodable=read.undecodable)
