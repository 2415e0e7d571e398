# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The law registry: every control law of mrsus, declared once.

Each entry says what a law is called, whether it outputs a coil current or
a force request (which then goes through the inverse model), its gains with
defaults, allowed ranges, search ranges of the optimiser and the paper's
values, how to build it (:class:`~mr_suspension_control.laws.controllers.Controller`)
and which compiled kernel of :mod:`.law_kernels` the fused loop runs for it.
The controller node's parameters (``<law>.<gain>``), the gains file, the
graph runner, the fused loop and the study all derive from this table;
adding a law is one entry here plus its kernel.

=================  =======  ====  =====  ==========================================================
law                output   node  fused  gains
=================  =======  ====  =====  ==========================================================
passive            current  yes   yes    --
skyhook            current  yes   yes    on_current_A
fuzzy              force    yes   yes    k_a, k_v, k_u, skyhook_damping_N_s_per_m
fuzzy_full_range   force    yes   yes    the same; output sets whose ZE means no added force
clipped_optimal    current  no    no     skyhook_damping_N_s_per_m (needs the true z: simulation)
band_skyhook       force    yes   yes    skyhook_damping_N_s_per_m, groundhook_damping_N_s_per_m,
                                         negative_stiffness_N_per_m
=================  =======  ====  =====  ==========================================================

``band_skyhook`` is the project's own law (until 2026-12 called ``ours``;
:data:`ALIASES` keeps that name working for existing configurations and
outputs) and :data:`RECOMMENDED` names it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from mr_damper_plant.damper import BoucWenDamper
import numpy as np

from . import controllers as ctl
from . import kernels as lk
from .fuzzy import full_range_surface

__all__ = ['Gain', 'Law', 'LAWS', 'VEHICLE_LAWS', 'ALIASES', 'RECOMMENDED', 'get_law',
           'canonical_name', 'NODE_LAWS', 'FUSED_LAWS', 'FORCE_LAWS', 'CURRENT_LAWS',
           'make_controller', 'UnknownLawError']


class UnknownLawError(ValueError):
    """A law name that is not in the registry (nor an alias)."""


@dataclass(frozen=True)
class Gain:
    """
    One gain of a law.

    Attributes
    ----------
    name : str
        Key in the gains file and suffix of the node parameter ``<law>.<name>``;
        SI unit in the name where it has one.
    default : float
        Used when neither the gains file nor a parameter gives one.
    range : (float, float)
        Inclusive range a node and the gains file accept.
    description : str
    search : (float, float) or None
        Range the grey wolf optimiser searches (None: not tuned).
    paper : float or None
        The seed paper's value, where it gives one.

    """

    name: str
    default: float
    range: tuple[float, float]  # noqa: A003 - public field of Gain (gain range)
    description: str
    search: tuple[float, float] | None = None
    paper: float | None = None


@dataclass(frozen=True)
class Law:
    """A registry entry (see the module table)."""

    name: str
    output: str                  #: 'current' (A) or 'force' (N, through the inverse)
    description: str
    gains: tuple[Gain, ...]
    build: Callable[..., Any]    #: (damper, installation_ratio, dt_s, **gains) -> Controller
    kernel: int | None = None    #: code of its compiled kernel (law_kernels.law_output)
    in_node: bool = True         #: the controller node can run it (measured signals only)
    #: the fuzzy surface its kernel reads (None: the faithful Table 3 surface)
    surface: Callable[[], Any] | None = None
    scope: str = 'corner'        #: 'corner' (one damper) or 'vehicle' (all four, VEHICLE_LAWS)

    @property
    def force(self) -> bool:
        return self.output == 'force'

    @property
    def gain_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gains)

    def defaults(self) -> dict[str, float]:
        """Every gain at its default."""
        return {g.name: g.default for g in self.gains}

    def paper_gains(self) -> dict[str, float]:
        """Return the paper's gains where it gives them, the defaults elsewhere."""
        return {g.name: g.default if g.paper is None else g.paper for g in self.gains}

    def parameter_name(self, gain: str) -> str:
        """Name of the controller node's parameter for ``gain``: ``<law>.<gain>``."""
        return f'{self.name}.{gain}'

    def check_gains(self, gains: Mapping[str, Any], where: str = '') -> dict[str, float]:
        """``gains`` as floats if they are exactly this law's gains, each within its range."""
        where = where or self.name
        keys = set(gains)
        if keys != set(self.gain_names):
            raise ValueError(f'{where} needs keys {sorted(self.gain_names)}, got {sorted(keys)}')
        out = {}
        for g in self.gains:
            value = gains[g.name]
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not g.range[0] <= value <= g.range[1]):
                raise ValueError(f'{where}.{g.name} must be a number in [{g.range[0]}, '
                                 f'{g.range[1]}], got {value!r}')
            out[g.name] = float(value)
        return out

    def gain_vector(self, gains: Mapping[str, float]) -> np.ndarray:
        """Gains in declaration order: the parameter row the fused loop's kernel reads."""
        return np.array([float(gains[g.name]) for g in self.gains])

    def make(self, damper: BoucWenDamper | None = None, installation_ratio: float = 1.0,
             dt_s: float = 1e-3, **gains: float) -> Any:
        """Build the controller; missing gains take their defaults, unknown ones raise."""
        unknown = sorted(set(gains) - set(self.gain_names))
        if unknown:
            raise TypeError(f'{self.name} takes gains {list(self.gain_names)}, not {unknown}')
        damper = BoucWenDamper() if damper is None else damper
        return self.build(damper, float(installation_ratio), float(dt_s),
                          **{**self.defaults(), **gains})


_SKY = 'skyhook damping c_sky (N s/m)'

LAWS: dict[str, Law] = {law.name: law for law in (
    Law('passive', 'current', "0 A always: the damper at its least damping (the paper's "
        'passive case)', (), lambda d, r, dt: ctl.PassiveController(), kernel=lk.PASSIVE),
    Law('skyhook', 'current', "on-off skyhook, the paper's Eq. (7): on_current_A when "
        'V_s V_rel >= 0, else 0 A',
        (Gain('on_current_A', 1.0, (0.0, 100.0), 'current when V_s V_rel >= 0 (A)',
              paper=1.0),),
        lambda d, r, dt, on_current_A: ctl.SkyhookController(on_current_A),
        kernel=lk.SKYHOOK),
    Law('fuzzy', 'force', "fuzzy skyhook of the paper's section 4.2: F_0A + k_u u c_sky "
        'V_rel with u from the Table 3 rules',
        (Gain('k_a', ctl.PAPER_GAINS[0], (1e-6, 1e4), 'body-velocity quantisation factor K_a',
              search=(1.0, 10.0), paper=ctl.PAPER_GAINS[0]),
         Gain('k_v', ctl.PAPER_GAINS[1], (1e-6, 1e4),
              'relative-velocity quantisation factor K_v', search=(1.0, 10.0),
              paper=ctl.PAPER_GAINS[1]),
         Gain('k_u', ctl.PAPER_GAINS[2], (1e-6, 1e4), 'output scale factor K_u',
              search=(1.0, 10.0), paper=ctl.PAPER_GAINS[2]),
         Gain('skyhook_damping_N_s_per_m', ctl.DEFAULT_SKYHOOK_DAMPING, (1e-3, 1e6), _SKY,
              paper=ctl.DEFAULT_SKYHOOK_DAMPING)),
        lambda d, r, dt, **g: ctl.FuzzySkyhookController(d, **g), kernel=lk.FUZZY),
    Law('fuzzy_full_range', 'force', 'the fuzzy skyhook with its defect repaired: output sets '
        'whose ZE means no added force, so u spans 0-1 (tuned like the faithful one)',
        (Gain('k_a', ctl.PAPER_GAINS[0], (1e-6, 1e4), 'body-velocity quantisation factor K_a',
              search=(1.0, 10.0)),
         Gain('k_v', ctl.PAPER_GAINS[1], (1e-6, 1e4),
              'relative-velocity quantisation factor K_v', search=(1.0, 10.0)),
         Gain('k_u', ctl.PAPER_GAINS[2], (1e-6, 1e4), 'output scale factor K_u',
              search=(1.0, 10.0)),
         Gain('skyhook_damping_N_s_per_m', ctl.DEFAULT_SKYHOOK_DAMPING, (1e-3, 1e6), _SKY)),
        lambda d, r, dt, **g: ctl.FuzzySkyhookController(d, surface=full_range_surface(), **g),
        kernel=lk.FUZZY, surface=full_range_surface),
    Law('clipped_optimal', 'current', 'reference: ideal skyhook force clipped to the band one '
        'step ahead, with the true hysteretic state (simulation only)',
        (Gain('skyhook_damping_N_s_per_m', 6000.0, (0.0, 1e6), _SKY),),
        lambda d, r, dt, **g: ctl.ClippedOptimalController(d, installation_ratio=r, dt_s=dt,
                                                           **g),
        in_node=False),
    Law('band_skyhook', 'force', 'continuous sky/groundhook force request less a '
        "negative-stiffness stroke term, held inside the damper's quasi-static band (the "
        "project's law)",
        (Gain('skyhook_damping_N_s_per_m', 4000.0, (0.0, 1e6), _SKY, search=(0.0, 30000.0)),
         Gain('groundhook_damping_N_s_per_m', 0.0, (0.0, 1e6),
              'groundhook damping c_gnd (N s/m)', search=(0.0, 6000.0)),
         Gain('negative_stiffness_N_per_m', 0.0, (0.0, 1e6),
              'negative stiffness k_neg: k_neg x taken off the request, cancelling part of '
              'the spring force (N/m at the damper; 0: plain sky/groundhook)',
              search=(0.0, 150000.0))),
        lambda d, r, dt, **g: ctl.BandSkyhookController(d, installation_ratio=r, **g),
        kernel=lk.BAND_SKYHOOK),
)}


def _vehicle_only(*_args: Any, **_kwargs: Any) -> Any:
    raise ValueError('modal_skyhook is a full-vehicle law: it reads all four corners; run it '
                     'with modal_controller_node or mr_suspension_control.sim.full_vehicle_loop')


#: Laws of the whole vehicle (all four corners at once), apart from LAWS so that every
#: per-corner consumer (controller node, fused loop, quarter-car study) keeps its list.
#: Arithmetic: :mod:`.modal` (NumPy reference and numba twin).
VEHICLE_LAWS: dict[str, Law] = {law.name: law for law in (
    Law('modal_skyhook', 'force', 'heave/pitch/roll skyhook: modal rates from the four corner '
        'body velocities, modal forces -c qdot spread over the corners (least norm), each '
        "request held in its damper's quasi-static band and sent through its inverse",
        (Gain('heave_damping_N_s_per_m', 12000.0, (0.0, 1e6), 'heave skyhook damping (N s/m)',
              search=(0.0, 40000.0)),
         Gain('pitch_damping_N_m_s_per_rad', 12000.0, (0.0, 1e6),
              'pitch skyhook damping (N m s/rad)', search=(0.0, 40000.0)),
         Gain('roll_damping_N_m_s_per_rad', 3000.0, (0.0, 1e6),
              'roll skyhook damping (N m s/rad)', search=(0.0, 15000.0))),
        _vehicle_only, in_node=False, scope='vehicle'),
)}
#: Old names that still resolve.
ALIASES = {'ours': 'band_skyhook'}
#: The project's recommended law.
RECOMMENDED = 'band_skyhook'
NODE_LAWS = tuple(name for name, law in LAWS.items() if law.in_node)
FUSED_LAWS = tuple(name for name, law in LAWS.items() if law.kernel is not None)
FORCE_LAWS = tuple(name for name, law in LAWS.items() if law.force)
CURRENT_LAWS = tuple(name for name, law in LAWS.items() if not law.force)


def canonical_name(name: str) -> str:
    """Return the registry name of ``name`` (aliases resolved); raise :class:`UnknownLawError`."""
    name = ALIASES.get(name, name)
    if name not in LAWS and name not in VEHICLE_LAWS:
        raise UnknownLawError(f'unknown law {name!r}; choose one of '
                              f'{list(LAWS) + list(VEHICLE_LAWS)}')
    return name


def get_law(name: str) -> Law:
    """Return the registry entry of ``name`` (or of its alias), per-corner or vehicle law."""
    name = canonical_name(name)
    return LAWS[name] if name in LAWS else VEHICLE_LAWS[name]


def make_controller(law: str, damper: BoucWenDamper | None = None,
                    installation_ratio: float = 1.0, dt_s: float = 1e-3,
                    **gains: float) -> Any:
    """Make a controller by name with its gains as keyword arguments (see :meth:`Law.make`)."""
    return get_law(law).make(damper, installation_ratio, dt_s, **gains)
