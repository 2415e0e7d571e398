# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The study's full-vehicle section: four corners, five laws, two roads (offline, fused loop).

:func:`full_vehicle_section` runs, on the 7-DOF car of ``config/full_vehicle.yaml``,
the class C two-track road and the one-sided pothole (``two_track.two_track_pothole``,
left track only: it excites roll), over the evaluation seeds:

* ``passive`` (0 A), per-corner ``skyhook``, per-corner ``fuzzy`` and the project's
  per-corner law (``band_skyhook``, :data:`.laws.RECOMMENDED`), each with the quarter
  car's GWO gains of the gains profile (default ``as_printed``: ratio 1 as the full-vehicle
  file, its speed; a profile with another installation ratio runs the shipped car with
  that ratio at every corner, at the profile's speed), one controller per corner as the
  graph runs them;
* ``modal_skyhook`` with its gains tuned on the full car by :func:`.full_vehicle_sim.tune_modal`
  (class C, tuning seeds), every request through its corner's inverse.

All of it is :func:`.full_vehicle_sim.run_full_batch`, which a test holds bit for bit equal
to the lockstep graph. Per road and law it reports the mean over the seeds of
``rms_heave_accel``, ``rms_pitch_accel``, ``rms_roll_accel`` (m/s^2, rad/s^2),
``seat_wk_rms_accel`` (ISO 2631-1 Wk weighted vertical acceleration at the seat point),
``seat_vdv`` (m/s^1.75), ``rms_deflection_max_corner`` (m), ``rms_tire_load_max_corner``
(N) and ``reduction_pct`` (each figure against passive, positive = better), the first
``settle_s`` dropped (the Wk filter runs over it). ``python -m
mr_suspension_control.study.full_vehicle --out results`` writes
``results/full_vehicle.json`` (``full_vehicle.roads.<road>.<law>.{...}``) and
``results/full_vehicle_modal.png`` (the body's modal responses on the pothole). The
study calls :func:`full_vehicle_section` for ``results/study.json``'s ``full_vehicle`` key.
"""
from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass
import json
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np

__all__ = ['FullVehicleStudyConfig', 'FULL_VEHICLE_LAWS', 'FULL_VEHICLE_ROADS', 'FIGURE_KEYS',
           'full_vehicle_section', 'full_vehicle_study', 'plot_modal_responses', 'main']

#: Laws of the section, in table order.
FULL_VEHICLE_LAWS = ('passive', 'skyhook', 'fuzzy', 'band_skyhook', 'modal_skyhook')
#: Roads of the section (two-track names).
FULL_VEHICLE_ROADS = ('iso8608_C', 'pothole')
#: Figures per road and law (besides ``reduction_pct``).
FIGURE_KEYS = ('rms_heave_accel', 'rms_pitch_accel', 'rms_roll_accel', 'seat_wk_rms_accel',
               'seat_vdv', 'rms_deflection_max_corner', 'rms_tire_load_max_corner')


@dataclass(frozen=True)
class FullVehicleStudyConfig:
    """Lengths, seeds and the modal law's search of the section."""

    duration_s: float = 10.0
    settle_s: float = 1.0
    dt_s: float = 1e-3
    eval_seeds: tuple[int, ...] = tuple(range(100, 106))
    tune_seeds: tuple[int, ...] = (0, 1)
    gains_profile: str | None = None   #: of the gains file (None: its default profile)
    speed_m_per_s: float | None = None  #: None: the profile's speed
    gwo_population: int = 12
    gwo_iterations: int = 20
    gwo_seed: int = 0
    #: gains profiles run as well, each a section of its own (the study's ``profiles``)
    other_profiles: tuple[str, ...] = ('paper_calibrated',)

    @classmethod
    def quick(cls) -> 'FullVehicleStudyConfig':
        """For a test: 2.5 s roads, two seeds, a token search, the default profile only."""
        return cls(duration_s=2.5, settle_s=0.5, eval_seeds=(100, 101), tune_seeds=(0,),
                   gwo_population=4, gwo_iterations=2, other_profiles=())


def _figures(loop: Any, law: str, gains: np.ndarray, roads: np.ndarray,
             cfg: FullVehicleStudyConfig) -> tuple[dict[str, float], np.ndarray]:
    """Mean figures over the roads of one law and the histories (seeds, 4, n)."""
    from mr_damper_plant.metrics import rms, vdv, wk_weighted
    rows = np.tile(gains, (roads.shape[0], 1))
    figures, _, history = loop.run(law, rows, roads, cfg.settle_s, details=True)
    start = int(round(cfg.settle_s / cfg.dt_s))
    weighted = wk_weighted(history[:, 3], cfg.dt_s)[:, start:]
    modal = history[:, 0:3, start:]
    out = {'rms_heave_accel': float(rms(modal[:, 0]).mean()),
           'rms_pitch_accel': float(rms(modal[:, 1]).mean()),
           'rms_roll_accel': float(rms(modal[:, 2]).mean()),
           'seat_wk_rms_accel': float(rms(weighted).mean()),
           'seat_vdv': float(vdv(weighted, cfg.dt_s).mean()),
           'rms_deflection_max_corner': float(figures[:, 4].mean()),
           'rms_tire_load_max_corner': float(figures[:, 5].mean()),
           'mean_current_A': float(figures[:, 6].mean())}
    return out, history


def full_vehicle_section(cfg: FullVehicleStudyConfig | None = None, inverse: Any = None,
                         histories: dict | None = None) -> dict[str, Any]:
    """
    Return the study's ``full_vehicle`` entry (see the module).

    ``inverse``: the run-time inverse of every corner (default the shipped weights).
    ``histories``, if given, receives ``{road: {law: (seeds, 4, n)}}``.
    """
    from ..sim.full_vehicle_loop import full_vehicle_roads, FullVehicleLoop
    from ..tuning.tune_modal import tune_modal
    from ..laws.gains import tuned_defaults
    from ..laws.registry import get_law
    from dataclasses import replace

    from mr_damper_plant.full_vehicle import load_full_vehicle
    cfg = cfg or FullVehicleStudyConfig()
    t0 = time.monotonic()
    defaults = tuned_defaults(None, cfg.gains_profile)
    params = load_full_vehicle()
    if defaults.installation_ratio is not None:
        params = replace(params, installation_ratio=(defaults.installation_ratio,) * 4)
    loop = FullVehicleLoop(params=params, inverse=inverse, dt_s=cfg.dt_s)
    speed = cfg.speed_m_per_s or defaults.speed_m_per_s or 20.0
    tune_roads = full_vehicle_roads(loop.params, 'iso8608_C', cfg.tune_seeds, cfg.duration_s,
                                    speed, cfg.dt_s)
    modal_gains, search = tune_modal(loop, tune_roads, cfg.settle_s, cfg.gwo_population,
                                     cfg.gwo_iterations, cfg.gwo_seed)
    gains = {law: (modal_gains if law == 'modal_skyhook'
                   else dict(defaults.laws.get(law, {}))) for law in FULL_VEHICLE_LAWS}
    roads_out: dict[str, Any] = {}
    for road in FULL_VEHICLE_ROADS:
        roads = full_vehicle_roads(loop.params, road, cfg.eval_seeds, cfg.duration_s, speed,
                                   cfg.dt_s)
        entries: dict[str, Any] = {}
        for law in FULL_VEHICLE_LAWS:
            vector = get_law(law).gain_vector(gains[law])
            entries[law], history = _figures(loop, law, vector, roads, cfg)
            if histories is not None:
                histories.setdefault(road, {})[law] = history
        passive = entries['passive']
        for entry in entries.values():
            entry['reduction_pct'] = {k: 100.0 * (1.0 - entry[k] / passive[k])
                                      for k in FIGURE_KEYS}
        roads_out[road] = entries
    return {'roads': roads_out, 'gains': gains,
            'modal_search': {'best_fitness': float(search.best_fitness),
                             'objective': 'mean of heave, pitch, roll RMS over passive, x (1 + '
                             "20 x excess of the worst corner's deflection and tyre load over "
                             "99.5 % of passive's)", 'population': cfg.gwo_population,
                             'iterations': cfg.gwo_iterations, 'seeds': list(cfg.tune_seeds)},
            'settings': {**asdict(cfg), 'speed_m_per_s': speed, 'gains': defaults.source,
                         'gains_profile': defaults.profile,
                         'vehicle': 'config/full_vehicle.yaml (shipped)',
                         'installation_ratio': float(params.installation_ratio[0]),
                         'dynamic_index': float(params.dynamic_index),
                         'wall_s': round(time.monotonic() - t0, 1)}}


def full_vehicle_study(cfg: FullVehicleStudyConfig | None = None, inverse: Any = None,
                       histories: dict | None = None) -> dict[str, Any]:
    """
    Return the default profile's section with ``other_profiles``: {profile: its section}.

    ``histories`` (see :func:`full_vehicle_section`) is filled for the default profile.
    """
    from dataclasses import replace
    cfg = cfg or FullVehicleStudyConfig()
    section = full_vehicle_section(cfg, inverse, histories)
    section['other_profiles'] = {
        name: full_vehicle_section(replace(cfg, gains_profile=name, other_profiles=()),
                                   inverse)
        for name in cfg.other_profiles if name != section['settings']['gains_profile']}
    return section


def plot_modal_responses(histories: dict, path: Path, dt_s: float, road: str = 'pothole',
                         laws: tuple[str, ...] = ('passive', 'band_skyhook', 'modal_skyhook')
                         ) -> None:
    """Plot heave, pitch, roll and seat acceleration on ``road`` (first seed) per law."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    labels = ('heave acceleration (m/s$^2$)', 'pitch acceleration (rad/s$^2$)',
              'roll acceleration (rad/s$^2$)', 'seat acceleration (m/s$^2$)')
    for law in laws:
        history = histories[road][law][0]
        t = np.arange(history.shape[1]) * dt_s
        for i in range(4):
            axes[i].plot(t, history[i], lw=0.7, label=law)
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel('time (s)')
    axes[0].legend(loc='upper right', ncol=len(laws), fontsize=8)
    axes[0].set_title(f'full vehicle, modal responses on {road} (first evaluation seed)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='full_vehicle_study',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results'))
    parser.add_argument('--quick', action='store_true', help='2.5 s roads, two seeds')
    parser.add_argument('--gains-profile', default=None)
    args = parser.parse_args(argv)
    cfg = FullVehicleStudyConfig.quick() if args.quick else FullVehicleStudyConfig()
    if args.gains_profile:
        from dataclasses import replace
        cfg = replace(cfg, gains_profile=args.gains_profile)
    from mr_damper_plant.params import ParameterError
    histories: dict = {}
    try:
        section = full_vehicle_section(cfg, histories=histories)
    except ParameterError as exc:
        print(f'full_vehicle_study: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / 'full_vehicle.json'
    path.write_text(json.dumps({'full_vehicle': section}, indent=1) + '\n')
    plot_modal_responses(histories, args.out / 'full_vehicle_modal.png', cfg.dt_s)
    for road, entries in section['roads'].items():
        print(f'{road}:')
        print('  ' + 'law'.ljust(15) + ''.join(k.replace('rms_', '')[:14].rjust(15)
                                               for k in FIGURE_KEYS))
        for law, entry in entries.items():
            print('  ' + law.ljust(15) + ''.join(f'{entry[k]:15.4g}' for k in FIGURE_KEYS))
            print('  ' + '  vs passive %'.ljust(15) + ''.join(
                f"{entry['reduction_pct'][k]:+15.2f}" for k in FIGURE_KEYS))
    print(f'full_vehicle_study: wrote {path} and {args.out / "full_vehicle_modal.png"} '
          f"({section['settings']['wall_s']:.0f} s)")
    return 0


if __name__ == '__main__':
    sys.exit(main())
