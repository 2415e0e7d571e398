# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Synthetic characterisation records, as labs publish them: one long broadband record.

:func:`synthetic_record` drives a damper of either family
(:func:`~mr_damper_plant.spencer.damper_for`) with

* a band-limited Gaussian ("white-noise") displacement, flat spectrum from
  ``band_hz[0]`` to ``band_hz[1]``, scaled to a peak of ``amplitude_mm``; the
  upper band edge is lowered until the peak rate is at most ``v_max_m_per_s``;
  the exact (spectral) velocity is recorded; the record does not start at x = 0;
* a command that switches at random: levels uniform on [0, command_max] (or at
  either end, ``p_end`` each), held for a time uniform on ``hold_s``; it reaches
  the damper through the first-order driver lag of ``params.lag_rate_per_s``;
  the recorded command carries reading noise (``command_noise``), so readings
  around 0 go slightly negative;
* an unknown initial state (z0 uniform on +-``z0_fraction`` of saturation);
* Gaussian force noise of ``noise_fraction`` times the RMS of the clean force.

Every random draw comes from one ``numpy.random.default_rng(seed)``.

:func:`spencer_1997_params` and :func:`paper_damper_in_volts` are the two
hidden truths of the tests and the benchmark.

``damper_bench_records --out DIR [--damper YAML | --truth spencer|bouc_wen] [--duration-s 30]
[--rate-hz 3000] ...`` writes one such record as a CSV (and a manifest with the truth).
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
from pathlib import Path
import sys
from typing import Sequence

from mr_common.outputs import check_output_dir
import numpy as np
from numpy.typing import NDArray

from .records import Record, write_record_csv
from ..damper import M_PER_MM
from ..params import DamperParams, load_damper, ParameterError
from ..spencer import driver_lag, simulate_record_force

__all__ = ['spencer_1997_params', 'paper_damper_in_volts', 'broadband_stroke',
           'switching_command', 'synthetic_record', 'main']


def spencer_1997_params(lag_rate_per_s: float = 190.0) -> DamperParams:
    """
    Spencer et al. (1997)'s identified damper, in mm and N, command in V (0-2.25 V).

    Their z (cm) is taken as 1 cm times a dimensionless z: alpha (N/cm) -> N,
    A = 301 -> 30.1 1/mm, gamma = beta = 363 cm^-2 -> 36.3 1/mm (n = 2). beta is
    taken 1 % below gamma: with gamma = beta exactly the unloading rate gamma - beta
    is 0 and the exact z update (:func:`~mr_damper_plant.kernels.z_step`) divides by it.
    """
    return DamperParams(
        c0_N_s_per_mm=(0.35, 2.1), A=(30.1,), alpha_N=(695.0, 140.0), beta=(35.937,),
        gamma=(36.3,), n=(2.0,), k0_N_per_mm=(4.69,), x0_mm=(143.0,), current_max_A=2.25,
        model='spencer', command='voltage_V', lag_rate_per_s=lag_rate_per_s,
        c1_N_s_per_mm=(0.295, 28.3), k1_N_per_mm=(0.5,))


def paper_damper_in_volts(volts_max: float = 2.25, lag_rate_per_s: float = 150.0
                          ) -> DamperParams:
    """Return the paper's Table 2 damper driven by a voltage: I = V I_max / volts_max, exact."""
    base = load_damper()
    scale = base.current_max_A / volts_max

    def sub(poly):
        degree = len(poly) - 1
        return tuple(float(c) * scale ** (degree - j) for j, c in enumerate(poly))

    return DamperParams(
        c0_N_s_per_mm=sub(base.c0_N_s_per_mm), A=sub(base.A), alpha_N=sub(base.alpha_N),
        beta=sub(base.beta), gamma=sub(base.gamma), n=sub(base.n),
        k0_N_per_mm=sub(base.k0_N_per_mm), x0_mm=sub(base.x0_mm), current_max_A=volts_max,
        command='voltage_V', lag_rate_per_s=lag_rate_per_s)


def broadband_stroke(rng: np.random.Generator, n_samples: int, rate_hz: float,
                     amplitude_mm: float, v_max_m_per_s: float,
                     band_hz: tuple[float, float] = (0.2, 40.0)
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Band-limited Gaussian stroke (m) with peak ``amplitude_mm`` and its exact rate (m/s)."""
    freqs = np.fft.rfftfreq(n_samples, 1.0 / rate_hz)
    spectrum = rng.normal(size=freqs.size) + 1j * rng.normal(size=freqs.size)
    high = band_hz[1]
    while True:
        keep = (freqs >= band_hz[0]) & (freqs <= high)
        x = np.fft.irfft(spectrum * keep, n_samples)
        v = np.fft.irfft(spectrum * keep * 2j * np.pi * freqs, n_samples)
        scale = amplitude_mm * M_PER_MM / np.max(np.abs(x))
        if scale * np.max(np.abs(v)) <= v_max_m_per_s or high <= 2 * band_hz[0]:
            return x * scale, v * scale
        high *= 0.9


def switching_command(rng: np.random.Generator, n_samples: int, rate_hz: float,
                      command_max: float, hold_s: tuple[float, float] = (0.02, 0.4),
                      p_end: float = 0.2) -> NDArray[np.float64]:
    """Piecewise-constant random command on [0, command_max], shape (n_samples,)."""
    out = np.empty(n_samples)
    k = 0
    while k < n_samples:
        hold = max(1, int(round(rng.uniform(*hold_s) * rate_hz)))
        draw = rng.uniform()
        level = (0.0 if draw < p_end else command_max if draw < 2 * p_end
                 else rng.uniform(0.0, command_max))
        out[k:k + hold] = level
        k += hold
    return out


def synthetic_record(params: DamperParams, duration_s: float = 30.0, rate_hz: float = 3000.0,
                     amplitude_mm: float = 8.0, v_max_m_per_s: float = 1.0,
                     noise_fraction: float = 0.01, command_noise: float = 0.01,
                     hold_s: tuple[float, float] = (0.02, 0.4),
                     band_hz: tuple[float, float] = (0.2, 40.0), z0_fraction: float = 0.5,
                     seed: int = 0, name: str = 'record') -> tuple[Record, NDArray[np.float64]]:
    """
    One synthetic record of ``params`` (the hidden truth) and its clean force (N).

    Returns
    -------
    record : Record
        ``command`` is the recorded reading, negatives included, as a file holds it
        (:func:`~mr_damper_plant.identification.records.read_record_csv` and
        :func:`~mr_damper_plant.identification.records.clip_command` clip and count them).
    clean_force_N : ndarray, shape (n_samples,)

    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * rate_hz)) + 1
    time = np.arange(n) / rate_hz
    x, v = broadband_stroke(rng, n, rate_hz, amplitude_mm, v_max_m_per_s, band_hz)
    command = switching_command(rng, n, rate_hz, params.current_max_A, hold_s)
    effective = driver_lag(command, 1.0 / rate_hz, params.lag_rate_per_s,
                           params.lag_fall_rate_per_s)
    z0 = rng.uniform(-z0_fraction, z0_fraction)
    clean = simulate_record_force(params, time, x, v, effective, z0=z0, apply_lag=False)
    force = clean + rng.normal(0.0, noise_fraction * float(np.std(clean)), n)
    reading = command + rng.normal(0.0, command_noise, n)
    return Record(time_s=time, displacement_m=x, velocity_m_per_s=v, command=reading,
                  force_N=force, command_kind=params.command, command_min=float(reading.min()),
                  name=name), clean


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write one synthetic record CSV and its manifest; exit 2 on bad input."""
    parser = argparse.ArgumentParser(prog='damper_bench_records',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', required=True, type=Path, help='output directory')
    parser.add_argument('--force', action='store_true',
                        help='overwrite the files of an earlier run in --out')
    parser.add_argument('--damper', type=Path, default=None, help='damper YAML (the truth)')
    parser.add_argument('--truth', choices=('spencer', 'bouc_wen'), default='spencer',
                        help='built-in truth when no --damper: Spencer 1997 or the paper in V')
    parser.add_argument('--lag-rate', type=float, default=None,
                        help="driver lag rate constant, 1/s (default: the truth's)")
    parser.add_argument('--duration-s', type=float, default=30.0)
    parser.add_argument('--rate-hz', type=float, default=3000.0)
    parser.add_argument('--amplitude-mm', type=float, default=8.0)
    parser.add_argument('--v-max', type=float, default=1.0, help='peak stroke rate, m/s')
    parser.add_argument('--noise', type=float, default=0.01,
                        help='force noise, fraction of the RMS force')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    try:
        if args.damper is not None:
            truth = load_damper(args.damper)
        else:
            truth = spencer_1997_params() if args.truth == 'spencer' else paper_damper_in_volts()
        if args.lag_rate is not None:
            truth = replace(truth, lag_rate_per_s=args.lag_rate)
        for name in ('duration_s', 'rate_hz', 'amplitude_mm', 'v_max'):
            if not getattr(args, name) > 0:
                raise ValueError(f'--{name.replace("_", "-")} must be > 0')
        record, _ = synthetic_record(truth, args.duration_s, args.rate_hz, args.amplitude_mm,
                                     args.v_max, args.noise, seed=args.seed, name='record')
        check_output_dir(args.out, args.force, ('record.csv', 'record_manifest.json'))
        args.out.mkdir(parents=True, exist_ok=True)
        path = write_record_csv(args.out / 'record.csv', record)
        (args.out / 'record_manifest.json').write_text(json.dumps({
            'truth': truth.to_mapping(), 'duration_s': args.duration_s,
            'rate_hz': args.rate_hz, 'amplitude_mm': args.amplitude_mm, 'v_max': args.v_max,
            'noise_fraction': args.noise, 'seed': args.seed}, indent=2) + '\n')
    except (ParameterError, ValueError, OSError) as exc:
        print(f'damper_bench_records: error: {" ".join(str(exc).split())[:500]}',
              file=sys.stderr)
        return 2
    print(f'damper_bench_records: wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
