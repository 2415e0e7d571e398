# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Damper and vehicle parameter sets, loaded from YAML and validated.

The damper file holds the Bouc-Wen parameters of the paper's Table 2 as
polynomials in the coil current (A), highest power first, in the paper's
units (mm, mm/s, N). The vehicle file holds the quarter-car constants in SI.
Every loader names the field and the file when something is wrong, so a user
plugging in their own damper learns what to fix.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from importlib import resources
import math
from pathlib import Path
from typing import Any, Mapping

from mr_common import safe_yaml
import numpy as np
import yaml

__all__ = [
    'ParameterError',
    'DamperParams',
    'QuarterCarParams',
    'default_damper_path',
    'default_quarter_car_path',
    'load_damper',
    'load_quarter_car',
]

#: Fields of the damper YAML, each a polynomial in current (A), highest power first.
DAMPER_POLYNOMIAL_FIELDS = (
    'c0_N_s_per_mm', 'A', 'alpha_N', 'beta', 'gamma', 'n', 'k0_N_per_mm', 'x0_mm',
)
#: Polynomials that must stay non-negative for every current in [0, I_max].
_NON_NEGATIVE_FIELDS = ('c0_N_s_per_mm', 'A', 'alpha_N', 'k0_N_per_mm')
#: Optional keys of the damper YAML and their defaults (the paper's damper when absent):
#: the model family, the command the laws take (coil current or driver voltage), the rate
#: constant of the first-order driver/coil lag (1/s, 0 = none) and the Spencer model's
#: internal damper c1 (N s/mm) and accumulator stiffness k1 (N/mm), polynomials like the rest;
#: the driver's falling-command rate (1/s, 0 = the rising rate), the smooth viscoplastic element
#: F_t(u) tanh(x' / v_t) (polynomial in N and v_t in m/s; 0 = none) and a constant force offset
#: of the bench's load cell (N; in what a record reads, not in the force on a car).
DAMPER_OPTIONAL_DEFAULTS: dict[str, Any] = {
    'model': 'bouc_wen', 'command': 'current_A', 'lag_rate_per_s': 0.0,
    'c1_N_s_per_mm': (0.0,), 'k1_N_per_mm': (0.0,),
    'lag_fall_rate_per_s': 0.0, 'tanh_force_N': (0.0,), 'tanh_velocity_m_per_s': 0.0,
    'force_offset_N': 0.0,
}
#: Optional keys that are one number (the rest of DAMPER_OPTIONAL_DEFAULTS but model and
#: command are polynomials).
_OPTIONAL_SCALARS = ('lag_rate_per_s', 'lag_fall_rate_per_s', 'tanh_velocity_m_per_s',
                     'force_offset_N')
_OPTIONAL_POLYNOMIALS = ('c1_N_s_per_mm', 'k1_N_per_mm', 'tanh_force_N')
DAMPER_MODELS = ('bouc_wen', 'spencer')
DAMPER_COMMANDS = ('current_A', 'voltage_V')
#: Current grid on which the laws are checked, as a fraction of I_max.
_CHECK_GRID = np.linspace(0.0, 1.0, 101)


class ParameterError(ValueError):
    """A parameter set is malformed; the message names the field and the fix."""


def _share_dir() -> Path:
    """Share directory of this package, installed (colcon/pip) or in the source tree."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / 'config',):
        if candidate.is_dir():
            return candidate.parent
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('mr_damper_plant'))
    except Exception:  # noqa: BLE001 - any failure means: not installed with ament
        return Path(str(resources.files('mr_damper_plant'))).parent


def default_damper_path() -> Path:
    """Path of the shipped damper file (the paper's Table 2)."""
    return _share_dir() / 'config' / 'paper_damper.yaml'


def default_quarter_car_path() -> Path:
    """Path of the shipped quarter-car file (the paper's section 4.1)."""
    return _share_dir() / 'config' / 'quarter_car.yaml'


def _finite_float(value: Any, name: str, source: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f'{source}: {name} must be a number, got {value!r}') from None
    if not math.isfinite(number):
        raise ParameterError(f'{source}: {name} must be finite, got {value!r}')
    return number


def _polynomial(value: Any, name: str, source: str) -> tuple[float, ...]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)) or len(value) == 0:
        raise ParameterError(
            f'{source}: {name} must be a non-empty list of polynomial coefficients in the '
            f'current (A), highest power first, e.g. [1.87, 3.62]; got {value!r}')
    return tuple(_finite_float(c, f'{name}[{i}]', source) for i, c in enumerate(value))


def _read_yaml(path: str | Path) -> Mapping[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f'{path}: file not found; pass the path of an existing YAML file')
    try:
        data = safe_yaml.load(path)
    except (safe_yaml.YamlFileError, OSError) as exc:
        raise ParameterError(' '.join(str(exc).split())[:300]) from None
    if not isinstance(data, Mapping):
        raise ParameterError(f'{path}: expected a mapping of parameter names to values')
    return data


@dataclass(frozen=True)
class DamperParams:
    """
    Bouc-Wen MR damper parameters, each a polynomial in the current (A).

    Units are the paper's: ``c0`` in N·s/mm, ``k0`` in N/mm, ``x0`` in mm,
    ``alpha`` in N, ``A``, ``beta`` and ``gamma`` in 1/mm (z is dimensionless),
    ``n`` dimensionless. Coefficients are highest power first (``numpy.polyval``).

    Optional (absent = the paper's damper): ``model`` ``'bouc_wen'`` (Eq. 1) or
    ``'spencer'`` (the modified Bouc-Wen model of Spencer et al. 1997, see
    :mod:`~mr_damper_plant.spencer`: ``c1`` the internal damper in N·s/mm,
    ``k1`` the accumulator stiffness in N/mm, the preload ``-k1 x0``);
    ``command`` ``'current_A'`` or ``'voltage_V'``: the unit of the command the
    laws are polynomials in (``current_max_A`` is then the command's maximum in
    that unit); ``lag_rate_per_s`` eta of the first-order driver/coil lag
    u' = eta (command - u) between the command and the effective u (0 = none),
    ``lag_fall_rate_per_s`` its rate while u falls (0 = the same; a driver that
    discharges the coil more slowly than it charges it); ``tanh_force_N`` F_t(u)
    (N, polynomial) and ``tanh_velocity_m_per_s`` v_t of a smooth viscoplastic
    element F_t(u) tanh(x' / v_t) in parallel (spencer model; v_t = 0: none);
    ``force_offset_N`` a constant offset of the bench's load cell (N): in the
    force a record reads (:func:`~mr_damper_plant.spencer.simulate_record_force`),
    not in the force on a car.
    """

    c0_N_s_per_mm: tuple[float, ...]
    A: tuple[float, ...]
    alpha_N: tuple[float, ...]
    beta: tuple[float, ...]
    gamma: tuple[float, ...]
    n: tuple[float, ...]
    k0_N_per_mm: tuple[float, ...]
    x0_mm: tuple[float, ...]
    current_max_A: float = 1.0
    model: str = 'bouc_wen'
    command: str = 'current_A'
    lag_rate_per_s: float = 0.0
    c1_N_s_per_mm: tuple[float, ...] = (0.0,)
    k1_N_per_mm: tuple[float, ...] = (0.0,)
    lag_fall_rate_per_s: float = 0.0
    tanh_force_N: tuple[float, ...] = (0.0,)
    tanh_velocity_m_per_s: float = 0.0
    force_offset_N: float = 0.0

    def __post_init__(self) -> None:
        self.validate('DamperParams')

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = 'damper parameters'
                     ) -> 'DamperParams':
        """Build from a mapping (a parsed YAML file), refusing missing or unknown keys."""
        expected = set(DAMPER_POLYNOMIAL_FIELDS) | {'current_max_A'}
        missing = sorted(expected - set(data))
        extra = sorted(set(data) - expected - set(DAMPER_OPTIONAL_DEFAULTS))
        if missing:
            raise ParameterError(f'{source}: missing key(s) {missing}; expected all of '
                                 f'{sorted(expected)}')
        if extra:
            raise ParameterError(f'{source}: unknown key(s) {extra}; expected only '
                                 f'{sorted(expected)}')
        kwargs: dict[str, Any] = {
            name: _polynomial(data[name], name, source) for name in DAMPER_POLYNOMIAL_FIELDS}
        kwargs['current_max_A'] = _finite_float(data['current_max_A'], 'current_max_A', source)
        for name in ('model', 'command'):
            value = data.get(name, DAMPER_OPTIONAL_DEFAULTS[name])
            allowed = DAMPER_MODELS if name == 'model' else DAMPER_COMMANDS
            if value not in allowed:
                raise ParameterError(f'{source}: {name} must be one of {", ".join(allowed)}; '
                                     f'got {value!r}')
            kwargs[name] = value
        for name in _OPTIONAL_SCALARS:
            kwargs[name] = _finite_float(data.get(name, DAMPER_OPTIONAL_DEFAULTS[name]), name,
                                         source)
        for name in _OPTIONAL_POLYNOMIALS:
            kwargs[name] = _polynomial(data.get(name, DAMPER_OPTIONAL_DEFAULTS[name]), name,
                                       source)
        obj = cls.__new__(cls)
        for key, value in kwargs.items():
            object.__setattr__(obj, key, value)
        obj.validate(source)
        return obj

    def validate(self, source: str) -> None:
        """Raise :class:`ParameterError` naming the first field that is physically wrong."""
        for name in DAMPER_POLYNOMIAL_FIELDS:
            coeffs = getattr(self, name)
            if len(coeffs) == 0 or not all(math.isfinite(c) for c in coeffs):
                raise ParameterError(f'{source}: {name} must be finite coefficients, got {coeffs}')
        if not (math.isfinite(self.current_max_A) and self.current_max_A > 0):
            raise ParameterError(f'{source}: current_max_A must be > 0 A, got '
                                 f'{self.current_max_A}')
        grid = _CHECK_GRID * self.current_max_A
        for name in _NON_NEGATIVE_FIELDS:
            values = np.polyval(getattr(self, name), grid)
            if np.any(values < 0):
                bad = grid[np.argmax(values < 0)]
                raise ParameterError(
                    f'{source}: {name} goes negative ({np.min(values):.4g}) at I = {bad:.3g} A; '
                    f'the current law must stay >= 0 on [0, current_max_A]')
        if self.model not in DAMPER_MODELS:
            raise ParameterError(f'{source}: model must be one of {", ".join(DAMPER_MODELS)}; '
                                 f'got {self.model!r}')
        if self.command not in DAMPER_COMMANDS:
            raise ParameterError(f'{source}: command must be one of '
                                 f'{", ".join(DAMPER_COMMANDS)}; got {self.command!r}')
        if not (math.isfinite(self.lag_rate_per_s) and self.lag_rate_per_s >= 0):
            raise ParameterError(f'{source}: lag_rate_per_s must be >= 0 1/s (0 = no driver '
                                 f'lag), got {self.lag_rate_per_s}')
        if not (math.isfinite(self.lag_fall_rate_per_s) and self.lag_fall_rate_per_s >= 0):
            raise ParameterError(f'{source}: lag_fall_rate_per_s must be >= 0 1/s (0 = the '
                                 f'rising rate), got {self.lag_fall_rate_per_s}')
        if not (math.isfinite(self.tanh_velocity_m_per_s) and self.tanh_velocity_m_per_s >= 0):
            raise ParameterError(f'{source}: tanh_velocity_m_per_s must be >= 0 m/s (0 = no '
                                 f'tanh element), got {self.tanh_velocity_m_per_s}')
        if not math.isfinite(self.force_offset_N):
            raise ParameterError(f'{source}: force_offset_N must be finite, got '
                                 f'{self.force_offset_N}')
        tanh_force = np.polyval(self.tanh_force_N, grid)
        # A law through 0 at one end may read -1e-17 there by rounding: that is 0.
        floor = -1e-9 * (1.0 + float(np.max(np.abs(tanh_force))))
        if not all(math.isfinite(c) for c in self.tanh_force_N) or np.any(tanh_force < floor):
            raise ParameterError(f'{source}: tanh_force_N must stay >= 0 on [0, current_max_A], '
                                 f'got {self.tanh_force_N}')
        if self.model == 'spencer':
            for name in ('c1_N_s_per_mm', 'k1_N_per_mm'):
                coeffs = getattr(self, name)
                if len(coeffs) == 0 or not all(math.isfinite(c) for c in coeffs):
                    raise ParameterError(f'{source}: {name} must be finite coefficients, got '
                                         f'{coeffs}')
                values = np.polyval(coeffs, grid)
                # c1 > 0: the internal dashpot carries the force at low velocity (y' = F / c1).
                if np.any(values < 0) or (name == 'c1_N_s_per_mm' and np.any(values <= 0)):
                    raise ParameterError(f'{source}: {name} must stay '
                                         f'{"> 0" if name.startswith("c1") else ">= 0"} on '
                                         f'[0, current_max_A] for the spencer model, got '
                                         f'{values.min():.4g}')
        n_values = np.polyval(self.n, grid)
        if np.any(n_values < 1.0 - 1e-9) or np.any(n_values > 10):
            raise ParameterError(f'{source}: n must lie in [1, 10] on [0, current_max_A], got '
                                 f'{n_values.min():.4g}..{n_values.max():.4g}')
        beta = np.polyval(self.beta, grid)
        gamma = np.polyval(self.gamma, grid)
        # gamma >= |beta| keeps z bounded and the hysteresis loop dissipative.
        if np.any(gamma < np.abs(beta)) or np.any(gamma + beta <= 0):
            raise ParameterError(
                f'{source}: gamma must be >= |beta| (> 0) on [0, current_max_A] for a bounded, '
                f'dissipative hysteresis; got gamma {gamma.min():.4g}, beta {beta.min():.4g}')

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping, the YAML form (lists of floats)."""
        out: dict[str, Any] = {name: [float(c) for c in getattr(self, name)]
                               for name in DAMPER_POLYNOMIAL_FIELDS}
        out['current_max_A'] = float(self.current_max_A)
        # Optional keys only when they differ from the paper's damper: its YAML stays as it was.
        for name, default in DAMPER_OPTIONAL_DEFAULTS.items():
            value = getattr(self, name)
            if name in ('c1_N_s_per_mm', 'k1_N_per_mm'):
                if self.model == 'spencer':
                    out[name] = [float(c) for c in value]
            elif name == 'tanh_force_N':
                if tuple(value) != tuple(default):
                    out[name] = [float(c) for c in value]
            elif value != default:
                out[name] = float(value) if name in _OPTIONAL_SCALARS else value
        return out

    def to_yaml(self, path: str | Path, header: str = '') -> None:
        """Write the YAML form that :func:`load_damper` reads back."""
        text = ''.join(f'# {line}\n' for line in header.splitlines())
        text += yaml.safe_dump(self.to_mapping(), sort_keys=False, default_flow_style=None)
        Path(path).write_text(text)


#: Physical ranges of the quarter-car constants (SI): a passenger car to a heavy truck
#: corner, and what the 1 ms integrator handles (wheel hop below about 100 Hz).
QUARTER_CAR_RANGES = {
    'sprung_mass_kg': (10.0, 20_000.0),
    'unsprung_mass_kg': (1.0, 2_000.0),
    'spring_stiffness_N_per_m': (100.0, 5.0e6),
    'tire_stiffness_N_per_m': (1_000.0, 1.0e7),
    'installation_ratio': (0.05, 5.0),
    'coil_time_constant_s': (0.0, 10.0),
}


@dataclass(frozen=True)
class QuarterCarParams:
    """
    Quarter-car constants (SI), the paper's Eq. (6).

    ``installation_ratio`` r maps wheel travel to damper stroke
    (stroke = r (x_b - x_w)) and damper force to wheel force (r F).
    ``coil_time_constant_s`` is a first-order lag of the coil current; 0 = none.
    """

    sprung_mass_kg: float = 400.0
    unsprung_mass_kg: float = 50.0
    spring_stiffness_N_per_m: float = 35_000.0
    tire_stiffness_N_per_m: float = 200_000.0
    installation_ratio: float = 1.0
    coil_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        source = 'QuarterCarParams'
        for f in fields(self):
            value = _finite_float(getattr(self, f.name), f.name, source)
            object.__setattr__(self, f.name, value)
            lo, hi = QUARTER_CAR_RANGES[f.name]
            if not lo <= value <= hi:  # beyond these a 1 ms step is meaningless or NaN
                raise ParameterError(f'{source}: {f.name} must lie in [{lo:g}, {hi:g}] '
                                     f'(a physical vehicle), got {value:g}')

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = 'quarter-car parameters'
                     ) -> 'QuarterCarParams':
        known = {f.name for f in fields(cls)}
        extra = sorted(set(data) - known)
        if extra:
            raise ParameterError(f'{source}: unknown key(s) {extra}; expected some of '
                                 f'{sorted(known)}')
        try:
            return cls(**dict(data))
        except ParameterError as exc:
            raise ParameterError(str(exc).replace('QuarterCarParams', source)) from None


def load_damper(path: str | Path | None = None) -> DamperParams:
    """Load a damper YAML file (default: the paper's Table 2)."""
    path = default_damper_path() if path is None else Path(path)
    return DamperParams.from_mapping(_read_yaml(path), source=str(path))


def load_quarter_car(path: str | Path | None = None, **overrides: float) -> QuarterCarParams:
    """Load a quarter-car YAML file (default: the paper's values), then apply overrides."""
    path = default_quarter_car_path() if path is None else Path(path)
    data = dict(_read_yaml(path))
    data.update(overrides)
    return QuarterCarParams.from_mapping(data, source=str(path))
