# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What the study runs: the paper's tables, the profiles, roads and laws, the settings, a plant.

:class:`StudyConfig` holds every setting of a run (``quick_config()`` and
``tiny_config()`` are reduced versions); :class:`Plant` is one profile's vehicle and
damper. The cells (:mod:`.cells`) and the pipeline (:mod:`.pipeline`) take them.
"""
from __future__ import annotations

from dataclasses import dataclass

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import DamperParams, QuarterCarParams

from ..laws.registry import get_law
from ..sim.references import MpcSettings


__all__ = ['PAPER_TABLES', 'PROFILES', 'ROADS', 'REFERENCE_ROADS', 'CONTROLLERS',
           'REFERENCES', 'HEADLINE_LAW', 'METRICS', 'StudyConfig', 'Plant']

#: The paper's Table 4 (class C) and Table 5 (pothole): RMS accel (m/s^2), deflection (m),
#: dynamic tyre load (N) for passive, traditional skyhook and GWO fuzzy skyhook.
PAPER_TABLES = {
    'iso8608_C': {'passive': (1.3816, 0.0111, 751.1950), 'skyhook': (1.3241, 0.0091, 713.3522),
                  'fuzzy_gwo': (1.1846, 0.0090, 705.3631)},
    'pothole': {'passive': (1.3388, 0.0110, 737.9775), 'skyhook': (1.2352, 0.0092, 695.6184),
                'fuzzy_gwo': (1.0356, 0.0093, 680.7965)},
}
PROFILES = ('as_printed', 'paper_calibrated', 'paper_calibrated_c0')
#: ``pothole`` is fitted to Table 5; ``pothole_class_c`` is the former, harsher road.
ROADS = ('iso8608_C', 'pothole', 'pothole_class_c')
#: Roads the two references (causal MPC, clairvoyant) are computed on.
REFERENCE_ROADS = ('iso8608_C', 'pothole')
CONTROLLERS = ('passive', 'skyhook', 'fuzzy_paper_gains', 'fuzzy_gwo', 'fuzzy_gwo_full_range',
               'clipped_optimal', 'ours')
REFERENCES = ('causal_mpc', 'clairvoyant')
#: The project's recommended law (its name in study.json).
HEADLINE_LAW = 'ours'
METRICS = ('rms_body_accel', 'rms_deflection', 'rms_tire_load', 'wk_rms_accel', 'vdv')
FUZZY_BOUNDS = ((1.0, 1.0, 1.0), (10.0, 10.0, 10.0))
#: Our law's gains in registry order (c_sky, c_gnd, k_neg) and their GWO search box.
OURS_GAINS = get_law(HEADLINE_LAW).gain_names
OURS_BOUNDS = tuple(zip(*(g.search for g in get_law(HEADLINE_LAW).gains)))
CLIPPED_DAMPING_GRID = (2000.0, 4000.0, 6000.0, 9000.0, 13000.0)
#: Causal MPC settings tried on the tuning seeds (horizon 40 ms, 11 current levels).
MPC_GRID = tuple(MpcSettings(40, 11, 1, c, 0, 0.0, 0.0, w)
                 for c in (6000.0, 12000.0) for w in (1e4, 3e4, 1e5))
#: The Table 5 pothole fit: start time (s) and bounds of (base scale, depth m, length m).
POTHOLE_START_S = 2.0
POTHOLE_FIT_BOUNDS = ((0.2, 0.002, 0.1), (1.5, 0.25, 6.0))


@dataclass(frozen=True)
class StudyConfig:
    """What the study runs; ``quick_config()`` and ``tiny_config()`` are reduced versions."""

    duration_s: float = 11.0
    settle_s: float = 1.0
    dt_s: float = 1e-3
    eval_seeds: tuple[int, ...] = tuple(range(100, 112))
    tune_seeds: tuple[int, ...] = (0, 1, 2)
    gwo_population: int = 30
    gwo_iterations: int = 200
    gwo_seed: int = 0
    gwo_restarts: int = 1
    skyhook_on_current_A: float = 1.0
    fit_speed_bounds: tuple[float, float] = (5.0, 40.0)
    fit_ratio_bounds: tuple[float, float] = (0.3, 1.0)
    fit_c0_scale_bounds: tuple[float, float] = (0.1, 1.5)
    fit_max_nfev: int = 40
    profiles: tuple[str, ...] = PROFILES
    clairvoyant_seeds: int | None = None  #: None: every evaluation seed
    clairvoyant_window: int = 600
    clairvoyant_commit: int = 300
    clairvoyant_tol: float = 1e-6
    clairvoyant_max_iter: int = 200  #: IPOPT iterations per window
    clairvoyant_terminal_weight: float = 0.0  #: price on the body velocity at a window's end
    quick: bool = False

    @classmethod
    def quick_config(cls) -> 'StudyConfig':
        return cls(duration_s=4.0, settle_s=1.0, eval_seeds=(100, 101, 102), tune_seeds=(0,),
                   gwo_population=8, gwo_iterations=6, fit_max_nfev=8, clairvoyant_seeds=1,
                   clairvoyant_window=300, clairvoyant_commit=200, quick=True)

    @classmethod
    def tiny_config(cls) -> 'StudyConfig':
        """For the engine test: one profile, 2.5 s roads, two seeds, a token optimiser."""
        return cls(duration_s=2.5, settle_s=0.5, eval_seeds=(100, 101), tune_seeds=(0,),
                   gwo_population=4, gwo_iterations=2, fit_max_nfev=3,
                   profiles=('paper_calibrated',), clairvoyant_seeds=1,
                   clairvoyant_window=100, clairvoyant_commit=100, clairvoyant_tol=1e-4,
                   quick=True)


# --------------------------------------------------------------------------- plant of a profile
@dataclass(frozen=True)
class Plant:
    """A profile's plant: speed, car (with its ratio), damper (with its c0 scale)."""

    speed_m_per_s: float
    car: QuarterCarParams
    damper_params: DamperParams
    c0_scale: float = 1.0

    @property
    def damper(self) -> BoucWenDamper:
        return BoucWenDamper(self.damper_params)

    @property
    def exact_inverse(self) -> bool:
        """
        Return True if the force laws need the exact numerical inverse.

        The Elman network was trained on the unscaled damper only.
        """
        return self.c0_scale != 1.0
