# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Full vehicle with four MR dampers: 7 degrees of freedom, vectorised over vehicles.

Body heave z (m, up), pitch theta (rad, nose up) and roll phi (rad, left side up) about
the centre of gravity, and four unsprung masses, corner order
:data:`CORNERS` (front_left, front_right, rear_left, rear_right). Corner i sits at
``l_i`` along the car (+a front, -b rear) and ``w_i`` across (+track/2 left, -track/2
right); for small angles the body's vertical position there is::

    x_b,i = z + l_i theta + w_i phi

Each corner is the quarter car of :mod:`~mr_damper_plant.quarter_car` (linear spring and
tyre, a Bouc-Wen damper through an installation ratio r_i, positions from the static
equilibrium), plus optional anti-roll bars that push the two sides of an axle toward the
same deflection. The force on the body at corner i (up positive) is::

    f_i = -k_s,i d_i - r_i F_i - k_arb (d_i - d_other side),   d_i = x_b,i - x_w,i

and the equations of motion are::

    m z''         = sum f_i
    I_pitch th''  = sum l_i f_i
    I_roll phi''  = sum w_i f_i
    m_w,i x_w,i'' = -f_i - k_t,i (x_w,i - x_r,i)

Each damper has its own current, its own parameter set and its own coil lag (the damper
file's ``lag_rate_per_s``). The step is the quarter car's: the current held (zero-order),
classic RK4 on the mechanical states, z by the exact exponential update along each stage's
stroke increment. RK4 commutes with the linear map from (z, theta, phi) to the corner
positions, so with a dynamic index of one (I_pitch = m a b) and no roll input each corner
equals the quarter car with sprung mass m b / (2 L) (front) or m a / (2 L) (rear) to
rounding (test_full_vehicle).

The NumPy code here is the reference; :mod:`.full_vehicle_kernels` is its numba twin, held
equal by a test. No ROS import.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .damper import BoucWenCoefficients, BoucWenDamper, z_update
from .params import _read_yaml, _share_dir, load_damper, ParameterError, QUARTER_CAR_RANGES

__all__ = ['CORNERS', 'N_CORNERS', 'STATE_SIZE', 'FullVehicleParams', 'FullVehicle',
           'FullSample', 'load_full_vehicle', 'default_full_vehicle_path', 'load_corner_dampers',
           'quarter_car_equivalent']

#: Corner names, in the order of every per-corner array; also the ROS namespaces.
CORNERS = ('front_left', 'front_right', 'rear_left', 'rear_right')
N_CORNERS = 4
#: Rows of :attr:`FullVehicle.state`: z, theta, phi, their rates, then per corner x_w, v_w,
#: the Bouc-Wen z and the current in effect.
STATE_SIZE = 6 + 4 * N_CORNERS
_XW, _VW, _ZETA, _CUR = 6, 10, 14, 18

_SCALAR_FIELDS = ('body_mass_kg', 'pitch_inertia_kg_m2', 'roll_inertia_kg_m2',
                  'cg_to_front_axle_m', 'cg_to_rear_axle_m', 'track_front_m', 'track_rear_m')
_CORNER_FIELDS = ('unsprung_mass_kg', 'spring_stiffness_N_per_m', 'tire_stiffness_N_per_m',
                  'installation_ratio')
_OPTIONAL = {'anti_roll_front_N_per_m': 0.0, 'anti_roll_rear_N_per_m': 0.0,
             'seat_x_m': 0.0, 'seat_y_m': 0.0, 'damper_yaml': ''}
#: Physical ranges (SI, inclusive): a small car to a heavy truck, and what the 1 ms
#: integrator handles; the per-corner ones are the quarter car's. Outside them a step gives
#: NaN or meaningless numbers (a 1e-300 kg body, a 1e308 m wheelbase).
FULL_VEHICLE_RANGES = {
    'body_mass_kg': (50.0, 60_000.0),
    'pitch_inertia_kg_m2': (5.0, 1.0e6),
    'roll_inertia_kg_m2': (1.0, 3.0e5),
    'cg_to_front_axle_m': (0.05, 10.0),
    'cg_to_rear_axle_m': (0.05, 10.0),
    'track_front_m': (0.3, 4.0),
    'track_rear_m': (0.3, 4.0),
    'anti_roll_front_N_per_m': (0.0, 5.0e6),
    'anti_roll_rear_N_per_m': (0.0, 5.0e6),
    'seat_x_m': (-10.0, 10.0),
    'seat_y_m': (-3.0, 3.0),
    **{name: QUARTER_CAR_RANGES[name] for name in _CORNER_FIELDS},
}


def default_full_vehicle_path() -> Path:
    """Path of the shipped full-vehicle file (the paper's quarter car on four corners)."""
    return _share_dir() / 'config' / 'full_vehicle.yaml'


@dataclass(frozen=True)
class FullVehicleParams:
    """
    Full-vehicle constants (SI). Per-corner fields are tuples in :data:`CORNERS` order.

    ``damper_yaml`` holds one damper file per corner ('' = the shipped one), resolved to
    absolute paths by :func:`load_full_vehicle`.
    """

    body_mass_kg: float = 1600.0
    pitch_inertia_kg_m2: float = 2500.0
    roll_inertia_kg_m2: float = 550.0
    cg_to_front_axle_m: float = 1.3
    cg_to_rear_axle_m: float = 1.3
    track_front_m: float = 1.55
    track_rear_m: float = 1.55
    unsprung_mass_kg: tuple[float, ...] = (50.0,) * 4
    spring_stiffness_N_per_m: tuple[float, ...] = (35_000.0,) * 4
    tire_stiffness_N_per_m: tuple[float, ...] = (200_000.0,) * 4
    installation_ratio: tuple[float, ...] = (1.0,) * 4
    anti_roll_front_N_per_m: float = 0.0
    anti_roll_rear_N_per_m: float = 0.0
    seat_x_m: float = 0.0
    seat_y_m: float = 0.0
    damper_yaml: tuple[str, ...] = ('',) * 4

    def __post_init__(self) -> None:
        self.validate('FullVehicleParams')

    def validate(self, source: str) -> None:
        """Raise :class:`ParameterError` naming the first missing or non-physical value."""
        for name in _SCALAR_FIELDS:
            value = _number(getattr(self, name), name, source)
            if value <= 0:
                raise ParameterError(f'{source}: {name} must be > 0, got {value:g}')
            _in_range(name, value, source)
            object.__setattr__(self, name, value)
        for name in _CORNER_FIELDS:
            values = _corners(getattr(self, name), name, source, float)
            for corner, value in zip(CORNERS, values):
                if value <= 0:
                    raise ParameterError(f'{source}: {name} must be > 0 at every corner, got '
                                         f'{value:g} at {corner}')
                _in_range(name, value, source, corner)
            object.__setattr__(self, name, values)
        for name in ('anti_roll_front_N_per_m', 'anti_roll_rear_N_per_m'):
            value = _number(getattr(self, name), name, source)
            if value < 0:
                raise ParameterError(f'{source}: {name} must be >= 0 (0 = no bar), got '
                                     f'{value:g}')
            _in_range(name, value, source)
            object.__setattr__(self, name, value)
        for name in ('seat_x_m', 'seat_y_m'):
            value = _number(getattr(self, name), name, source)
            _in_range(name, value, source)
            object.__setattr__(self, name, value)
        object.__setattr__(self, 'damper_yaml',
                           _corners(self.damper_yaml, 'damper_yaml', source, str))

    @property
    def wheelbase_m(self) -> float:
        return self.cg_to_front_axle_m + self.cg_to_rear_axle_m

    @property
    def dynamic_index(self) -> float:
        """I_pitch / (m a b): 1 decouples front and rear."""
        return self.pitch_inertia_kg_m2 / (self.body_mass_kg * self.cg_to_front_axle_m
                                           * self.cg_to_rear_axle_m)

    def lever_x(self) -> NDArray[np.float64]:
        """Corner positions along the car from the centre of gravity, (4,) m (+ forward)."""
        a, b = self.cg_to_front_axle_m, self.cg_to_rear_axle_m
        return np.array([a, a, -b, -b])

    def lever_y(self) -> NDArray[np.float64]:
        """Corner positions across the car, (4,) m (+ left)."""
        f, r = 0.5 * self.track_front_m, 0.5 * self.track_rear_m
        return np.array([f, -f, r, -r])

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = 'full-vehicle parameters'
                     ) -> 'FullVehicleParams':
        """Build from a parsed YAML mapping; refuses missing and unknown keys."""
        required = set(_SCALAR_FIELDS) | set(_CORNER_FIELDS)
        missing = sorted(required - set(data))
        if missing:
            raise ParameterError(f'{source}: missing key(s) {missing}')
        extra = sorted(set(data) - required - set(_OPTIONAL))
        if extra:
            raise ParameterError(f'{source}: unknown key(s) {extra}; expected '
                                 f'{sorted(required | set(_OPTIONAL))}')
        kwargs = {name: data.get(name, _OPTIONAL.get(name)) for name in
                  (*_SCALAR_FIELDS, *_CORNER_FIELDS, *_OPTIONAL)}
        obj = cls.__new__(cls)
        for key, value in kwargs.items():
            object.__setattr__(obj, key, value)
        obj.validate(source)
        return obj


def _number(value: Any, name: str, source: str) -> float:
    if isinstance(value, bool) or value is None:
        raise ParameterError(f'{source}: {name} must be a number, got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f'{source}: {name} must be a number, got {value!r}') from None
    if not math.isfinite(number):
        raise ParameterError(f'{source}: {name} must be finite, got {value!r}')
    return number


def _in_range(name: str, value: float, source: str, corner: str = '') -> None:
    lo, hi = FULL_VEHICLE_RANGES[name]
    if not lo <= value <= hi:
        where = f' at {corner}' if corner else ''
        raise ParameterError(f'{source}: {name} must lie in [{lo:g}, {hi:g}] (a physical '
                             f'vehicle), got {value:g}{where}')


def _corners(value: Any, name: str, source: str, kind: type) -> tuple:
    items = list(value) if isinstance(value, (list, tuple)) else [value] * N_CORNERS
    if len(items) != N_CORNERS:
        raise ParameterError(f'{source}: {name} takes one value or a list of 4 '
                             f'({", ".join(CORNERS)}), got {len(items)}')
    if kind is str:
        for item in items:
            if not isinstance(item, str):
                raise ParameterError(f'{source}: {name} must be file paths (strings), got '
                                     f'{item!r}')
        return tuple(items)
    return tuple(_number(v, f'{name}[{c}]', source) for v, c in zip(items, CORNERS))


def load_full_vehicle(path: str | Path | None = None) -> FullVehicleParams:
    """
    Load a full-vehicle YAML file (default: :func:`default_full_vehicle_path`).

    Relative damper paths are taken from the file's folder.
    """
    path = default_full_vehicle_path() if path is None else Path(path)
    params = FullVehicleParams.from_mapping(_read_yaml(path), source=str(path))
    files = tuple('' if f == '' else str((path.parent / f).resolve()) if not Path(f).is_absolute()
                  else f for f in params.damper_yaml)
    object.__setattr__(params, 'damper_yaml', files)
    return params


def load_corner_dampers(params: FullVehicleParams) -> tuple[BoucWenDamper, ...]:
    """Return the four dampers of ``params.damper_yaml``; a bad file names its corner."""
    dampers = []
    for corner, file in zip(CORNERS, params.damper_yaml):
        try:
            dampers.append(BoucWenDamper(load_damper(file or None)))
        except ParameterError as exc:
            raise ParameterError(f'{corner} damper: {exc}') from None
    return tuple(dampers)


class FullSample(NamedTuple):
    """
    One vehicle at sample k as floats (:meth:`FullVehicle.measure_one`), SI units.

    Per-corner entries are tuples of 4 in :data:`CORNERS` order.
    """

    body_velocity: tuple       #: sprung-mass vertical velocity at each corner, m/s
    wheel_velocity: tuple      #: m/s
    stroke: tuple              #: r (x_b - x_w), m
    stroke_rate: tuple         #: m/s
    damper_force: tuple        #: force resisting extension, N
    body_acceleration: tuple   #: sprung-mass vertical acceleration at each corner, m/s^2
    deflection: tuple          #: x_b - x_w, m
    tire_load: tuple           #: k_t (x_w - x_r), N
    current: tuple             #: A
    modal_velocity: tuple      #: heave (m/s), pitch rate, roll rate (rad/s)
    modal_acceleration: tuple  #: heave (m/s^2), pitch, roll (rad/s^2)
    seat_acceleration: float   #: vertical acceleration of the seat point, m/s^2


def quarter_car_equivalent(params: FullVehicleParams, corner: int):
    """
    Return the quarter car that corner ``corner`` equals with a dynamic index of one, no roll.

    Sprung mass m b / (2 L) at the front, m a / (2 L) at the rear, the corner's wheel,
    spring, tyre and ratio (a :class:`~mr_damper_plant.params.QuarterCarParams`).
    """
    from .params import QuarterCarParams
    share = (params.cg_to_rear_axle_m if corner < 2 else params.cg_to_front_axle_m)
    return QuarterCarParams(
        sprung_mass_kg=params.body_mass_kg * share / (2.0 * params.wheelbase_m),
        unsprung_mass_kg=params.unsprung_mass_kg[corner],
        spring_stiffness_N_per_m=params.spring_stiffness_N_per_m[corner],
        tire_stiffness_N_per_m=params.tire_stiffness_N_per_m[corner],
        installation_ratio=params.installation_ratio[corner])


def _stack_coefficients(parts: Sequence[BoucWenCoefficients]) -> BoucWenCoefficients:
    return BoucWenCoefficients(*(np.stack([np.asarray(getattr(c, f), dtype=float)
                                           for c in parts])
                                 for f in BoucWenCoefficients.__dataclass_fields__))


class FullVehicle:
    """
    A batch of full vehicles with four MR dampers (see the module).

    ``state`` has shape (:data:`STATE_SIZE`, batch): z, theta, phi (m, rad, rad), their
    rates, then x_w (4 rows, m), v_w (m/s), the Bouc-Wen z and the current in effect (A).

    Parameters
    ----------
    params : FullVehicleParams, optional
    dampers : sequence of 4 BoucWenDamper, optional
        Default: the files named in ``params.damper_yaml``.
    batch : int
    dt_s : float
    backend : {'numba', 'numpy'}

    """

    def __init__(self, params: FullVehicleParams | None = None,
                 dampers: Sequence[BoucWenDamper] | None = None, batch: int = 1,
                 dt_s: float = 1e-3, backend: str = 'numba') -> None:
        if backend not in ('numba', 'numpy'):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        if batch < 1:
            raise ValueError(f'batch must be >= 1, got {batch}')
        if not (np.isfinite(dt_s) and 0 < dt_s <= 0.01):
            raise ValueError(f'dt_s must lie in (0, 0.01] s for the integrator, got {dt_s}')
        self.params = FullVehicleParams() if params is None else params
        self.dampers = tuple(load_corner_dampers(self.params) if dampers is None else dampers)
        if len(self.dampers) != N_CORNERS:
            raise ValueError(f'need 4 dampers, got {len(self.dampers)}')
        self.backend = backend
        self.batch = int(batch)
        self.dt_s = float(dt_s)
        p = self.params
        self.lx = p.lever_x()
        self.ly = p.lever_y()
        self.m_w = np.array(p.unsprung_mass_kg)
        self.k_s = np.array(p.spring_stiffness_N_per_m)
        self.k_t = np.array(p.tire_stiffness_N_per_m)
        self.ratio = np.array(p.installation_ratio)
        self.k_arb = np.array([p.anti_roll_front_N_per_m, p.anti_roll_front_N_per_m,
                               p.anti_roll_rear_N_per_m, p.anti_roll_rear_N_per_m])
        self.current_max = np.array([d.current_max_A for d in self.dampers])
        self.lag = np.array([math.exp(-self.dt_s * d.params.lag_rate_per_s)
                             if d.params.lag_rate_per_s > 0 else 0.0 for d in self.dampers])
        if backend == 'numba':
            from . import full_vehicle_kernels as kernels
            self._kernels = kernels
            self._consts = kernels.vehicle_vector(self)
            self._tables = kernels.damper_tables(self.dampers)
            self._command = np.zeros((N_CORNERS, self.batch))
            self._measure_out = np.zeros((kernels.N_MEASURE, self.batch))
            self._cmd1 = np.zeros(N_CORNERS)
            self._r0 = np.zeros(N_CORNERS)
            self._r1 = np.zeros(N_CORNERS)
            self._m1 = np.zeros(kernels.N_MEASURE)
        self.state = np.zeros((STATE_SIZE, self.batch))
        self.reset()

    # -- views -----------------------------------------------------------------------------
    @property
    def q(self) -> NDArray[np.float64]:
        """(3, batch): heave (m), pitch (rad), roll (rad)."""
        return self.state[0:3]

    @property
    def qd(self) -> NDArray[np.float64]:
        return self.state[3:6]

    def reset(self, road_height_m: ArrayLike = 0.0) -> None:
        """
        Rest at static equilibrium, 0 A, z = 0, on a level road at ``road_height_m`` (m).

        The corners of a non-level start would not be an equilibrium, so the roads of
        :mod:`.two_track` start at 0 under every wheel.
        """
        height = np.broadcast_to(np.asarray(road_height_m, dtype=float), (self.batch,))
        self.state[:] = 0.0
        self.state[0] = height
        self.state[_XW:_XW + 4] = height
        self._road = np.tile(height, (N_CORNERS, 1))

    # -- NumPy reference -------------------------------------------------------------------
    def _coefficients(self, current: NDArray[np.float64]) -> BoucWenCoefficients:
        return _stack_coefficients([d.coefficients(current[i])
                                    for i, d in enumerate(self.dampers)])

    def _corner_forces(self, q, qd, xw, vw, zeta0, stroke0, coeffs):
        """Return the forces on the body at each corner (4, batch) and the damper forces (N)."""
        lx, ly = self.lx[:, None], self.ly[:, None]
        x_b = q[0] + lx * q[1] + ly * q[2]
        v_b = qd[0] + lx * qd[1] + ly * qd[2]
        d = x_b - xw
        r = self.ratio[:, None]
        stroke = r * d
        zeta = z_update(zeta0, stroke - stroke0, coeffs)
        force = BoucWenDamper.force(stroke, r * (v_b - vw), zeta, coeffs)
        roll_diff = d - d[[1, 0, 3, 2]]  # each side minus the other side of its axle
        f = -self.k_s[:, None] * d - r * force - self.k_arb[:, None] * roll_diff
        return f, force

    def _modal_accelerations(self, f):
        p = self.params
        return (f.sum(axis=0) / p.body_mass_kg,
                (self.lx[:, None] * f).sum(axis=0) / p.pitch_inertia_kg_m2,
                (self.ly[:, None] * f).sum(axis=0) / p.roll_inertia_kg_m2)

    def _rates(self, y, zeta0, stroke0, coeffs, road):
        q, qd, xw, vw = y[0:3], y[3:6], y[6:10], y[10:14]
        f, _ = self._corner_forces(q, qd, xw, vw, zeta0, stroke0, coeffs)
        qdd = np.stack(self._modal_accelerations(f))
        aw = (-f - self.k_t[:, None] * (xw - road)) / self.m_w[:, None]
        return np.concatenate([qd, qdd, vw, aw])

    def step(self, current_command_A: ArrayLike, road_now_m: ArrayLike,
             road_next_m: ArrayLike) -> None:
        """
        Advance one ``dt_s`` holding the four commands.

        Parameters
        ----------
        current_command_A : array_like, shape (4,) or (4, batch)
            Coil currents (A); NaN is the fail-safe 0 A, others clamped to [0, I_max].
        road_now_m, road_next_m : array_like, shape (4,) or (4, batch)
            Road height under each wheel at the start and the end of the step (m).

        """
        shape = (N_CORNERS, self.batch)
        cmd = np.broadcast_to(np.asarray(current_command_A, dtype=float).reshape(
            (N_CORNERS, -1)), shape)
        road0 = np.broadcast_to(np.asarray(road_now_m, dtype=float).reshape((N_CORNERS, -1)),
                                shape)
        road1 = np.broadcast_to(np.asarray(road_next_m, dtype=float).reshape((N_CORNERS, -1)),
                                shape)
        if self.backend == 'numba':
            self._command[:] = cmd
            self._kernels.fv_step(self.state, self._command, np.ascontiguousarray(road0),
                                  np.ascontiguousarray(road1), self._consts, self._tables,
                                  self.dt_s)
            self._road = road1.copy()
            return
        command = np.stack([d.clamp_current(cmd[i]) for i, d in enumerate(self.dampers)])
        cur = self.state[_CUR:_CUR + 4]
        lag = self.lag[:, None]
        # Exact discretisation of tau di/dt = i_cmd - i under a held command (lag 0: none).
        current = np.where(lag > 0, command + (cur - command) * lag, command)
        coeffs = self._coefficients(current)
        h = self.dt_s
        y = self.state[:14].copy()
        zeta0 = self.state[_ZETA:_ZETA + 4].copy()
        q, xw = y[0:3], y[6:10]
        r = self.ratio[:, None]
        stroke0 = r * (q[0] + self.lx[:, None] * q[1] + self.ly[:, None] * q[2] - xw)
        mid = 0.5 * (road0 + road1)
        k1 = self._rates(y, zeta0, stroke0, coeffs, road0)
        k2 = self._rates(y + 0.5 * h * k1, zeta0, stroke0, coeffs, mid)
        k3 = self._rates(y + 0.5 * h * k2, zeta0, stroke0, coeffs, mid)
        k4 = self._rates(y + h * k3, zeta0, stroke0, coeffs, road1)
        new = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.state[:14] = new
        q, xw = new[0:3], new[6:10]
        stroke1 = r * (q[0] + self.lx[:, None] * q[1] + self.ly[:, None] * q[2] - xw)
        self.state[_ZETA:_ZETA + 4] = z_update(zeta0, stroke1 - stroke0, coeffs)
        self.state[_CUR:_CUR + 4] = current
        self._road = road1.copy()

    def measure(self) -> dict[str, NDArray[np.float64]]:
        """
        Return the outputs at the present sample, each (4, batch) per corner or (3, batch) modal.

        Keys: the per-corner fields of :class:`FullSample`, ``modal_velocity``,
        ``modal_acceleration`` and ``seat_acceleration`` (batch,).
        """
        if self.backend == 'numba':
            out = self._measure_out
            self._kernels.fv_measure(self.state, np.ascontiguousarray(self._road),
                                     self._consts, self._tables, out)
            return self._kernels.unpack_measure(out)
        q, qd = self.state[0:3], self.state[3:6]
        xw, vw = self.state[_XW:_XW + 4], self.state[_VW:_VW + 4]
        zeta, current = self.state[_ZETA:_ZETA + 4], self.state[_CUR:_CUR + 4]
        coeffs = self._coefficients(current)
        lx, ly, r = self.lx[:, None], self.ly[:, None], self.ratio[:, None]
        x_b = q[0] + lx * q[1] + ly * q[2]
        v_b = qd[0] + lx * qd[1] + ly * qd[2]
        d = x_b - xw
        stroke, rate = r * d, r * (v_b - vw)
        force = BoucWenDamper.force(stroke, rate, zeta, coeffs)
        f = -self.k_s[:, None] * d - r * force - self.k_arb[:, None] * (d - d[[1, 0, 3, 2]])
        qdd = np.stack(self._modal_accelerations(f))
        a_b = qdd[0] + lx * qdd[1] + ly * qdd[2]
        p = self.params
        return {'body_velocity': v_b, 'wheel_velocity': vw.copy(), 'stroke': stroke,
                'stroke_rate': rate, 'damper_force': force, 'body_acceleration': a_b,
                'deflection': d, 'tire_load': self.k_t[:, None] * (xw - self._road),
                'current': current.copy(), 'z': zeta.copy(), 'modal_velocity': qd.copy(),
                'modal_acceleration': qdd,
                'seat_acceleration': qdd[0] + p.seat_x_m * qdd[1] + p.seat_y_m * qdd[2]}

    # -- one vehicle, floats ---------------------------------------------------------------
    def step_one(self, commands: Sequence[float], road_now: Sequence[float],
                 road_next: Sequence[float]) -> None:
        """One vehicle (batch 1): :meth:`step` with four floats each, no arrays built."""
        if self.batch != 1:
            raise ValueError(f'step_one steps a batch of one; this car has {self.batch}')
        if self.backend != 'numba':
            self.step(np.asarray(commands, float), np.asarray(road_now, float),
                      np.asarray(road_next, float))
            return
        c, r0, r1 = self._cmd1, self._r0, self._r1
        for i in range(N_CORNERS):
            c[i] = commands[i]
            r0[i] = road_now[i]
            r1[i] = road_next[i]
            self._road[i, 0] = road_next[i]
        self._kernels.fv_step_one(self.state, 0, c, r0, r1, self._consts, self._tables,
                                  self.dt_s)

    def measure_one(self) -> FullSample:
        """One vehicle (batch 1): :meth:`measure` as a :class:`FullSample` of floats."""
        if self.batch != 1:
            raise ValueError(f'measure_one measures a batch of one; this car has {self.batch}')
        if self.backend != 'numba':
            m = self.measure()
            return FullSample(*(tuple(float(v) for v in m[name][:, 0])
                                for name in FullSample._fields[:-1]),
                              float(m['seat_acceleration'][0]))
        out = self._m1
        self._kernels.fv_measure_one(self.state, 0, self._road[:, 0], self._consts,
                                     self._tables, out)
        v = out.tolist()
        return FullSample(tuple(v[0:4]), tuple(v[4:8]), tuple(v[8:12]), tuple(v[12:16]),
                          tuple(v[16:20]), tuple(v[20:24]), tuple(v[24:28]), tuple(v[28:32]),
                          tuple(v[32:36]), tuple(v[40:43]), tuple(v[43:46]), v[46])
