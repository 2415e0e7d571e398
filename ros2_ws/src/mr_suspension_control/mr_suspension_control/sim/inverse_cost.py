# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What an inverse model costs in closed loop: its law's reduction against an exact inverse's.

:func:`closed_loop_loss` runs the project's recommended law
(:data:`~mr_suspension_control.laws.registry.RECOMMENDED`, a force law) with its tuned gains
on the calibrated vehicle (``paper_calibrated`` profile of
``config/tuned_gains.yaml``: speed and installation ratio fitted to the
paper's Table 4) over ISO 8608 class C roads, the study's evaluation seeds
and duration, twice through the compiled closed loop:

* with the inverse under test (:class:`~mr_suspension_control.sim.fast_loop.LoopModel`,
  the network's compiled one-sample step, force band on as in the node), and
* with the exact inverse of the damper model
  (:class:`~mr_suspension_control.sim.references.ExactLoopModel`: the current whose
  one-step-ahead force equals the request, from the true hysteretic state).

Both reductions of RMS body acceleration are against passive (0 A) on the
same roads; the loss is their difference in percentage points (exact minus
network), so a positive loss means the network gives away comfort.

It lives here, beside the loops it runs, and reaches the inverse's training
(``train_inverse``, :mod:`mr_suspension_control.tuning.train_inverse`) as a function
argument: the inverse package never imports the control package, which depends on it.
"""
from __future__ import annotations

from dataclasses import dataclass

from mr_damper_plant import BoucWenDamper, DamperParams, load_damper, load_quarter_car
from mr_damper_plant.roads import iso8608_road
from mr_inverse_model.runtime import BPInverse, ElmanInverse
from mr_inverse_model.weight_files import InverseWeights
import numpy as np

from .fast_loop import LoopModel
from .references import ExactLoopModel
from ..laws.gains import tuned_defaults
from ..laws.registry import get_law, RECOMMENDED

__all__ = ['ClosedLoopSettings', 'closed_loop_loss', 'reduction_pct']


@dataclass(frozen=True)
class ClosedLoopSettings:
    """
    The closed-loop comparison's set-up (defaults: the study's evaluation cell).

    Attributes
    ----------
    profile : str
        Gains-file profile giving speed, installation ratio and the law's gains.
    road_class : str
        ISO 8608 class of the roads.
    seeds : tuple of int
        Road seeds (the study's evaluation seeds 100-111).
    duration_s, settle_s, dt_s : float
        Road length, samples dropped from the figures, and the loop's step (s).

    """

    profile: str = 'paper_calibrated'
    road_class: str = 'C'
    seeds: tuple[int, ...] = tuple(range(100, 112))
    duration_s: float = 11.0
    settle_s: float = 1.0
    dt_s: float = 1e-3


def reduction_pct(law_rms: np.ndarray, passive_rms: np.ndarray) -> float:
    """Mean reduction (%) of an RMS figure against passive over the roads (as in the study)."""
    return float(np.mean(100.0 * (1.0 - np.asarray(law_rms) / np.asarray(passive_rms))))


def closed_loop_loss(inverse, settings: ClosedLoopSettings = ClosedLoopSettings(),
                     damper_params: DamperParams | None = None) -> dict:
    """
    Closed-loop acceleration reduction with ``inverse`` and with the exact inverse.

    Parameters
    ----------
    inverse : InverseWeights, NetworkInverse, NetworkArrays or None
        The model under test; None runs the exact inverse in its place (the
        loss is then 0 by construction, a check of the comparison itself).
    settings : ClosedLoopSettings
        Profile, roads and durations.
    damper_params : DamperParams, optional
        Damper of the plant and of the exact inverse; default the paper's Table 2.

    Returns
    -------
    dict
        ``loss_points`` (exact minus ``inverse``, percentage points of RMS body
        acceleration reduction), ``reduction_pct`` and ``reduction_pct_exact``,
        ``per_seed_loss_points``, the law, its gains and the set-up.

    """
    tuned = tuned_defaults(profile=settings.profile)
    law = get_law(RECOMMENDED)
    gains = tuned.laws[law.name]
    params = np.array([[gains[g.name] for g in law.gains]])
    car = load_quarter_car(installation_ratio=tuned.installation_ratio)
    damper = BoucWenDamper(load_damper() if damper_params is None else damper_params)
    roads = np.atleast_2d(iso8608_road(settings.road_class, tuned.speed_m_per_s,
                                       settings.duration_s, settings.dt_s, list(settings.seeds)))
    repeated = np.repeat(params, roads.shape[0], axis=0)
    exact = ExactLoopModel(car, damper, settings.dt_s)
    passive = exact.run('passive', np.zeros((roads.shape[0], 0)), roads, settings.settle_s)[:, 0]
    with_exact = exact.run(law.name, repeated, roads, settings.settle_s)[:, 0]
    if inverse is None:
        model = exact
    else:
        if isinstance(inverse, InverseWeights):
            cls = ElmanInverse if inverse.architecture == 'elman' else BPInverse
            inverse = cls(inverse, batch=1)
        model = LoopModel(car, damper, inverse, dt_s=settings.dt_s)
    with_model = model.run(law.name, repeated, roads, settings.settle_s)[:, 0]
    per_seed = 100.0 * (with_model - with_exact) / passive
    return {
        'loss_points': reduction_pct(with_exact, passive) - reduction_pct(with_model, passive),
        'reduction_pct': reduction_pct(with_model, passive),
        'reduction_pct_exact': reduction_pct(with_exact, passive),
        'per_seed_loss_points': [float(v) for v in per_seed],
        'law': law.name,
        'gains': {k: float(v) for k, v in gains.items()},
        'profile': settings.profile,
        'speed_m_per_s': float(tuned.speed_m_per_s),
        'installation_ratio': float(tuned.installation_ratio),
        'road_class': settings.road_class,
        'seeds': list(settings.seeds),
        'duration_s': settings.duration_s,
        'settle_s': settings.settle_s,
    }
