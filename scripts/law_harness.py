#!/usr/bin/env python3
# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Quick evaluation harness for a per-corner force law against passive and the causal MPC.

For a study profile (``paper_calibrated``, ``paper_calibrated_c0``, ...) it
rebuilds the study's plant and fitted pothole from ``results/study.json``,
makes the study's roads (class C and the fitted pothole, evaluation seeds
100-111, 11 s, 1 s settle) and runs a registry law with given gains through
the study's compiled loop (:class:`~mr_suspension_control.sim.fast_loop.LoopModel`
with the shipped Elman inverse, or the exact-inverse
:class:`~mr_suspension_control.sim.references.ExactLoopModel` for the c0-scaled
damper, as ``cells.loop_model`` picks). The causal MPC (study's tuned
settings) is run once per (profile, road) and cached under ``.cache/law_harness``.

Figures are the study's: paired mean over seeds of 100 (1 - law / passive) in %
for RMS body acceleration, deflection and tyre load.

Usage::

    . scripts/env.sh
    python scripts/law_harness.py --profile paper_calibrated   # study's and shipped gains
    python scripts/law_harness.py --law band_skyhook --gains 7033.82,17.65,57518.93 \
        --profile paper_calibrated_c0
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
from pathlib import Path
import sys
from typing import Sequence

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_damper, load_quarter_car
from mr_suspension_control.laws.registry import get_law
from mr_suspension_control.sim.references import MpcSettings, run_mpc, with_c0_scale
from mr_suspension_control.study import cells, config
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / '.cache' / 'law_harness'
ROADS = ('iso8608_C', 'pothole')
#: Figures compared: RMS body acceleration, deflection, tyre load.
NAMES = ('accel', 'defl', 'tire')


def study_json(path: Path = ROOT / 'results' / 'study.json') -> dict:
    """Return the committed study (plants, pothole fits, MPC settings, tuned gains)."""
    return json.loads(Path(path).read_text())


def plant_of(entry: dict) -> config.Plant:
    """Rebuild a profile's plant (:class:`~mr_suspension_control.study.config.Plant`)."""
    car = replace(load_quarter_car(), installation_ratio=float(entry['installation_ratio']))
    damper = BoucWenDamper(load_damper())
    scale = float(entry.get('c0_scale', 1.0))
    if scale != 1.0:
        damper = with_c0_scale(damper, scale)
    return config.Plant(float(entry['speed_m_per_s']), car, damper.params, scale)


class Harness:
    """One profile: its plant, roads, loop model, passive and MPC figures per seed."""

    def __init__(self, profile: str, seeds: Sequence[int] | None = None,
                 cfg: config.StudyConfig | None = None, data: dict | None = None) -> None:
        self.cfg = cfg or config.StudyConfig()
        self.seeds = tuple(self.cfg.eval_seeds if seeds is None else seeds)
        self.profile = profile
        self.entry = (data or study_json())['profiles'][profile]
        self.plant = plant_of(self.entry)
        self.model = cells.loop_model(self.plant, self.cfg)
        self.roads = {road: cells.study_roads(road, self.plant.speed_m_per_s, self.seeds,
                                              self.cfg, self.entry['pothole_fit'])
                      for road in ROADS}
        self.passive = {road: self.per_seed('passive', np.zeros(0), road) for road in ROADS}

    def per_seed(self, law: str, gains: np.ndarray, road: str) -> np.ndarray:
        """Figures (seeds, 3) of ``law`` with gain vector ``gains`` on ``road``."""
        roads = self.roads[road]
        params = np.tile(np.asarray(gains, dtype=float), (roads.shape[0], 1))
        return self.model.run(get_law(law).name, params, roads, self.cfg.settle_s)[:, :3]

    def reduction(self, figures: np.ndarray, road: str) -> np.ndarray:
        """Return the paired mean reductions in % against passive (accel, deflection, tyre)."""
        return np.mean(100.0 * (1.0 - figures / self.passive[road]), axis=0)

    def law(self, law: str, gains: np.ndarray) -> dict[str, np.ndarray]:
        """Reductions (%) per road of a law."""
        return {road: self.reduction(self.per_seed(law, gains, road), road) for road in ROADS}

    def mpc(self) -> dict[str, np.ndarray]:
        """Reductions (%) per road of the causal MPC at the study's tuned settings (cached)."""
        settings = MpcSettings(**self.entry['causal_mpc_tuning']['settings'])
        out = {}
        for road in ROADS:
            key = f'{self.profile}_{road}_{"-".join(map(str, self.seeds))}_' \
                  f'{self.cfg.duration_s}.npy'
            path = CACHE / key
            if path.is_file():
                figures = np.load(path)
            else:
                run = run_mpc(self.roads[road], self.plant.car, self.plant.damper, settings,
                              self.cfg.dt_s)
                m = cells.run_metrics(run, self.cfg)
                figures = np.column_stack([m['rms_body_accel'], m['rms_deflection'],
                                           m['rms_tire_load']])
                CACHE.mkdir(parents=True, exist_ok=True)
                np.save(path, figures)
            out[road] = self.reduction(figures, road)
        return out


def table(rows: dict[str, dict[str, np.ndarray]], mpc: dict[str, np.ndarray]) -> str:
    """Text table of reductions, and % of the MPC's acceleration reduction."""
    lines = []
    for road in ROADS:
        lines.append(f'{road}:')
        for name, red in {**rows, 'causal_mpc': mpc}.items():
            r = red[road]
            lines.append(f'  {name:28s} accel {r[0]:+6.2f} %  defl {r[1]:+6.2f} %  '
                         f'tire {r[2]:+6.2f} %  ({100 * r[0] / mpc[road][0]:5.1f} % of MPC)')
    return '\n'.join(lines)


def study_gains(entry: dict) -> np.ndarray:
    """Return the study's band_skyhook gains of a profile (registry defaults for missing)."""
    law = get_law('band_skyhook')
    return law.gain_vector({**law.defaults(), **{k: v for k, v in entry['gains']['ours'].items()
                                                 if k in law.gain_names}})


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--profile', default='paper_calibrated')
    parser.add_argument('--law', default='band_skyhook')
    parser.add_argument('--gains', default=None,
                        help='comma-separated gains in registry order (default: band_skyhook '
                             "at the study's gains of results/study.json and at the shipped "
                             'gains of config/tuned_gains.yaml where it has the profile)')
    args = parser.parse_args(argv)
    h = Harness(args.profile)
    if args.gains is not None:
        candidates = {args.law: (args.law, np.array([float(v) for v in args.gains.split(',')]))}
    else:
        from mr_suspension_control.laws.gains import load_gains_file
        law = get_law('band_skyhook')
        candidates = {'band_skyhook (study.json)': (law.name, study_gains(h.entry))}
        shipped = load_gains_file()['profiles'].get(args.profile)
        if shipped is not None:
            candidates['band_skyhook (tuned_gains)'] = (
                law.name, law.gain_vector(shipped['laws'][law.name]))
    rows = {}
    for label, (law, gains) in candidates.items():
        print(f'{args.profile}: {label}: {law} {gains.tolist()}')
        rows[label] = h.law(law, gains)
    print(table(rows, h.mpc()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
