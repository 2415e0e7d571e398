# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Semi-active control laws for the MR damper, vectorised over plants.

Every controller sees what the ROS graph carries (docs/architecture.md, section 2): the
sprung-mass velocity and the damper state (stroke, stroke rate, force), each
an array of shape (batch,), SI units, and returns either a coil current (A)
or a damper force request (N) for the inverse model, as ``output`` says.

Sign convention (as in :mod:`mr_damper_plant.damper`): the stroke is the
extension x_b - x_w, the stroke rate is the paper's V_rel = V_s - V_w (at the
damper), and a damper force is positive when it resists extension.

=================  =========  ===========================================================
law                output     what it does
=================  =========  ===========================================================
passive            current    0 A always
skyhook            current    on-off skyhook, the paper's Eq. (7): I_on if V_s V_rel >= 0
fuzzy              force      fuzzy skyhook of section 4.2 (Fig. 14): F_0A + K_u u c_sky V_rel
clipped_optimal    current    ideal skyhook force clipped to the damper's band (reference)
band_skyhook       force      continuous sky/groundhook request, less k_neg x, in the band
=================  =========  ===========================================================

The registry of :mod:`.laws` declares each law once (name, output, gains)
and builds these classes; this module holds only their arithmetic.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Protocol

from mr_damper_plant.damper import BoucWenDamper
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .fuzzy import default_surface, FuzzySurface
from .kernels import band_request, band_vector, fuzzy_request

__all__ = [
    'Controller', 'PassiveController', 'SkyhookController', 'FuzzySkyhookController',
    'ClippedOptimalController', 'BandSkyhookController', 'DEFAULT_SKYHOOK_DAMPING',
    'PAPER_GAINS', 'passive_force_estimate',
]

#: Skyhook damping coefficient of the paper's section 4.2 (N s/m).
DEFAULT_SKYHOOK_DAMPING = 2000.0
#: The paper's GWO-tuned fuzzy gains K_a, K_v, K_u.
PAPER_GAINS = (9.82, 3.11, 1.10)


class Controller(Protocol):
    """What the closed loop, the ROS node and the optimiser need of a law."""

    output: str  #: 'current' (A) or 'force' (N, goes through an inverse model)

    def compute(self, body_velocity: NDArray[np.float64], stroke: NDArray[np.float64],
                stroke_rate: NDArray[np.float64], damper_force: NDArray[np.float64]
                ) -> NDArray[np.float64]:
        ...

    def reset(self) -> None:
        ...

    def compute_one(self, body_velocity: float, stroke: float, stroke_rate: float) -> float:
        """One sample on floats (what a node calls every step)."""
        ...


def passive_force_estimate(damper: BoucWenDamper, stroke: ArrayLike, stroke_rate: ArrayLike
                           ) -> NDArray[np.float64]:
    """
    Quasi-static 0 A damper force (N): c0 v + k0 x + alpha z_sat tanh(v / 5 mm/s).

    The basic damping force that the paper adds to the fuzzy request. The
    hysteretic part is taken saturated in the direction of motion, smoothed
    near zero rate so the request has no jump there.
    """
    return damper.quasi_static_force(False, stroke, stroke_rate)


def _finite(*arrays: ArrayLike) -> NDArray[np.bool_]:
    ok = np.ones(np.broadcast_shapes(*(np.shape(a) for a in arrays)), dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a)
    return ok


@dataclass
class PassiveController:
    """0 A: the damper's least damping, the paper's passive case."""

    output: str = field(default='current', init=False)

    def compute(self, body_velocity, stroke, stroke_rate, damper_force):
        return np.zeros(np.shape(body_velocity))

    def compute_one(self, body_velocity: float, stroke: float, stroke_rate: float) -> float:
        return 0.0

    def reset(self) -> None:
        pass


@dataclass
class SkyhookController:
    """
    Classic on-off skyhook (the paper's Eq. 7) with a fixed on-current.

    On (``on_current_A``) when V_s V_rel >= 0, the quadrant where the skyhook
    force c_sky V_rel can be made by a damper; otherwise 0 A. Non-finite
    inputs give 0 A.
    """

    on_current_A: float = 1.0
    skyhook_damping_N_s_per_m: float = DEFAULT_SKYHOOK_DAMPING
    output: str = field(default='current', init=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.on_current_A) and self.on_current_A >= 0):
            raise ValueError(f'on_current_A must be >= 0 A, got {self.on_current_A}')

    def compute(self, body_velocity, stroke, stroke_rate, damper_force):
        v_s = np.asarray(body_velocity, dtype=float)
        v_rel = np.asarray(stroke_rate, dtype=float)
        on = (v_s * v_rel >= 0.0) & _finite(v_s, v_rel)
        return np.where(on, self.on_current_A, 0.0)

    def compute_one(self, body_velocity: float, stroke: float, stroke_rate: float) -> float:
        return self.on_current_A if body_velocity * stroke_rate >= 0.0 else 0.0

    def reset(self) -> None:
        pass


class _ForceLaw:
    """
    What the two force laws share: masking bad input, and a compiled one-sample path.

    A subclass gives ``_request`` (vectorised NumPy, the reference) and
    ``_request_one`` (its compiled twin of :mod:`.law_kernels`); a call with
    one sample takes the compiled path, which is what a node does every step.
    """

    _band: NDArray[np.float64] | None

    def compute(self, body_velocity, stroke, stroke_rate, damper_force):
        if np.size(body_velocity) == 1 and np.size(stroke) == 1 and np.size(stroke_rate) == 1:
            return np.array([self.compute_one(float(np.ravel(body_velocity)[0]),
                                              float(np.ravel(stroke)[0]),
                                              float(np.ravel(stroke_rate)[0]))])
        v_s = np.asarray(body_velocity, dtype=float)
        v_rel = np.asarray(stroke_rate, dtype=float)
        x = np.asarray(stroke, dtype=float)
        ok = _finite(v_s, v_rel, x)
        v_s, v_rel, x = (np.where(ok, a, 0.0) for a in (v_s, v_rel, x))
        # A non-finite measurement asks for nothing: the inverse then gives 0 A.
        return np.where(ok, self._request(v_s, x, v_rel), 0.0)

    def compute_one(self, body_velocity: float, stroke: float, stroke_rate: float) -> float:
        """One sample (floats), compiled; 0 N for a non-finite input."""
        if not (math.isfinite(body_velocity) and math.isfinite(stroke)
                and math.isfinite(stroke_rate)):
            return 0.0
        if self._band is None:
            self._band = band_vector(self.damper)
        return self._request_one(self._band, body_velocity, stroke, stroke_rate)

    def reset(self) -> None:
        pass


@dataclass
class FuzzySkyhookController(_ForceLaw):
    """
    Fuzzy skyhook of the paper's section 4.2 and Figure 14.

    u = fuzzy(clip(k_a V_s), clip(k_v V_rel)) in [0, 1]; the request is
    F = F_0A(x, V_rel) + k_u u c_sky V_rel, the skyhook-shaped semi-active
    force on top of the damper's basic (0 A) force, for the inverse model.
    """

    damper: BoucWenDamper
    k_a: float = PAPER_GAINS[0]
    k_v: float = PAPER_GAINS[1]
    k_u: float = PAPER_GAINS[2]
    skyhook_damping_N_s_per_m: float = DEFAULT_SKYHOOK_DAMPING
    surface: FuzzySurface | None = None
    output: str = field(default='force', init=False)
    _band: NDArray[np.float64] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ('k_a', 'k_v', 'k_u', 'skyhook_damping_N_s_per_m'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value}')
        if self.surface is None:
            self.surface = default_surface()

    def damping_factor(self, body_velocity: ArrayLike, stroke_rate: ArrayLike
                       ) -> NDArray[np.float64]:
        """Return the defuzzified factor u in [0, 1]."""
        return self.surface(self.k_a * np.asarray(body_velocity, dtype=float),
                            self.k_v * np.asarray(stroke_rate, dtype=float))

    def _request(self, v_s, stroke, v_rel):
        u = self.damping_factor(v_s, v_rel)
        return (passive_force_estimate(self.damper, stroke, v_rel)
                + self.k_u * u * self.skyhook_damping_N_s_per_m * v_rel)

    def _request_one(self, band, v_s, stroke, v_rel):
        return fuzzy_request(self.surface.values, band, self.k_a, self.k_v, self.k_u,
                             self.skyhook_damping_N_s_per_m, v_s, stroke, v_rel)


@dataclass
class ClippedOptimalController:
    """
    Reference heuristic (not a bound): an ideal skyhook force clipped to the damper's band.

    The ideal (active) skyhook wants the body force -c V_s, i.e. a damper
    force F* = c V_s / r. The law asks the forward model which current gives
    the force nearest F* one step ahead (band [F(0 A), F(I_max)] at the
    present stroke and rate), using the true hysteretic state z that only a
    simulation knows; ``set_state`` hands it over each step.
    """

    damper: BoucWenDamper
    skyhook_damping_N_s_per_m: float = 6000.0
    installation_ratio: float = 1.0
    dt_s: float = 1e-3
    output: str = field(default='current', init=False)
    z: NDArray[np.float64] | None = None

    def set_state(self, z: ArrayLike) -> None:
        self.z = np.asarray(z, dtype=float)

    def compute(self, body_velocity, stroke, stroke_rate, damper_force):
        v_s = np.asarray(body_velocity, dtype=float)
        ok = _finite(v_s, stroke, stroke_rate)
        z = np.zeros(np.shape(v_s)) if self.z is None else self.z
        target = self.skyhook_damping_N_s_per_m * v_s / self.installation_ratio
        current = self.damper.invert(np.where(ok, target, 0.0), np.where(ok, stroke, 0.0),
                                     np.where(ok, stroke_rate, 0.0), z, self.dt_s)
        return np.where(ok, current, 0.0)

    def reset(self) -> None:
        self.z = None


@dataclass
class BandSkyhookController(_ForceLaw):
    """
    Our law: a continuous skyhook-groundhook request kept inside the damper's band.

    F* = (c_sky V_s - c_gnd V_w) / r - k_neg x with V_w = V_s - V_rel / r: the
    force a hybrid sky/groundhook would apply, less a negative-stiffness term
    on the stroke x that cancels part of the spring's force on the body (what
    the causal MPC's currents do; k_neg = 0 is the plain sky/groundhook), then
    held between the quasi-static 0 A force (the least the damper can give, so
    the inverse answers 0 A there) and the force at I_max. Unlike the fuzzy law
    it can ask for the least damping when the skyhook force has the wrong sign,
    which is where the fuzzy law's floor (u >= 0.11) costs comfort.

    Attributes
    ----------
    skyhook_damping_N_s_per_m, groundhook_damping_N_s_per_m : float
        c_sky and c_gnd (N s/m).
    negative_stiffness_N_per_m : float
        k_neg (N/m, at the damper).
    installation_ratio : float
        r (stroke = r x wheel travel).

    """

    damper: BoucWenDamper
    skyhook_damping_N_s_per_m: float = 4000.0
    groundhook_damping_N_s_per_m: float = 0.0
    negative_stiffness_N_per_m: float = 0.0
    installation_ratio: float = 1.0
    output: str = field(default='force', init=False)
    _band: NDArray[np.float64] | None = field(default=None, init=False, repr=False)

    def _request(self, v_s, stroke, v_rel):
        r = self.installation_ratio
        v_w = v_s - v_rel / r
        target = (self.skyhook_damping_N_s_per_m * v_s
                  - self.groundhook_damping_N_s_per_m * v_w) / r \
            - self.negative_stiffness_N_per_m * stroke
        low = self.damper.quasi_static_force(False, stroke, v_rel)
        high = self.damper.quasi_static_force(True, stroke, v_rel)
        # Outside the band the nearest feasible force is its edge.
        return np.clip(target, np.minimum(low, high), np.maximum(low, high))

    def _request_one(self, band, v_s, stroke, v_rel):
        return band_request(band, self.skyhook_damping_N_s_per_m,
                            self.groundhook_damping_N_s_per_m, self.negative_stiffness_N_per_m,
                            self.installation_ratio, v_s, stroke, v_rel)
