# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What ``run_graph`` reports of a run: figures from the recordings, the table and the plots.

:func:`summarise` computes each law's figures from its MCAP file (RMS body acceleration,
deflection = recorded stroke / installation ratio, dynamic tyre load, as reductions against
passive) beside the loop statistics; :func:`table` prints them side by side;
:func:`plot_runs` and :func:`plot_spectra` draw ``runs.png`` and ``spectra.png``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..laws.registry import ALIASES, RECOMMENDED
from ..recording.mcap_run import load_run

__all__ = ['summarise', 'table', 'plot_runs', 'plot_spectra']


def summarise(records: dict[str, Path], meta: dict[str, Any]) -> dict[str, Any]:
    """Figures of each recording (computed from the MCAP files) and the loop statistics."""
    laws: dict[str, Any] = {}
    for law, path in records.items():
        run = load_run(path)
        loop = run.loop()
        rec = run.recorder
        laws[law] = {
            **run.metrics(),
            'samples': int(run.stamp_ns.size),
            'loop': {'achieved_rate_hz': loop.get('achieved_rate_hz'),
                     'stale_fraction': loop.get('stale_fraction'),
                     'rtt_p50_ms': loop.get('rtt_p50_ms'), 'rtt_p99_ms': loop.get('rtt_p99_ms'),
                     'rtt_max_ms': loop.get('rtt_max_ms'), 'steps': loop.get('steps'),
                     'stale': loop.get('stale'), 'fallback': loop.get('fallback'),
                     'dropped': loop.get('dropped'), 'resent': loop.get('resent'),
                     'diagnostics_level': run.diagnostics_level(),
                     'diagnostics_errors': run.errors,  # status -> its last ERROR message
                     'realtime': {k[3:]: v for k, v in loop.items() if k.startswith('rt_')}},
            'recorder': {'received': int(rec.get('received', -1)),
                         'written': int(rec.get('written', -1)),
                         # 'unknown' when the plant's final report never came
                         'missing': (int(rec['missing']) if str(rec.get('missing', '')).isdigit()
                                     else rec.get('missing', 'unknown'))},
            'recording': str(path),
        }
    passive = laws.get('passive')
    if passive:
        for law, entry in laws.items():
            # One sign convention everywhere (README, report, this table): a reduction
            # against passive, positive = better than passive.
            entry['reduction_vs_passive_percent'] = {
                k: 100.0 * (1.0 - entry[k] / passive[k])
                for k in ('rms_body_accel', 'rms_deflection', 'rms_tire_load')}
    out = {**meta, 'recommended_law': RECOMMENDED, 'laws': laws}
    aliases = {alias: name for alias, name in ALIASES.items() if name in laws}
    if aliases:  # existing consumers read the recommended law under its old key
        out['law_aliases'] = aliases
        out['laws_by_alias'] = {alias: laws[name] for alias, name in aliases.items()}
    return out


def table(summary: dict[str, Any]) -> str:
    laws = summary['laws']
    names = list(laws)
    rows = [('RMS body acceleration (m/s^2)', 'rms_body_accel', '{:.4f}'),
            ('RMS suspension deflection (mm)', 'rms_deflection', '{:.3f}'),
            ('RMS dynamic tyre load (N)', 'rms_tire_load', '{:.1f}')]
    width = max(12, *(len(n) + 2 for n in names))
    lines = ['quantity'.ljust(34) + ''.join(n.rjust(width) for n in names)]
    for label, key, fmt in rows:
        scale = 1e3 if key == 'rms_deflection' else 1.0
        lines.append(label.ljust(34) + ''.join(fmt.format(laws[n][key] * scale).rjust(width)
                                               for n in names))
        if 'passive' in laws:
            lines.append('  reduction vs passive (%, + better)'.ljust(34) + ''.join(
                f"{laws[n]['reduction_vs_passive_percent'][key]:+.2f}".rjust(width)
                for n in names))
    loop_rows = [('loop rate achieved (Hz)' if summary['mode'] == 'realtime'
                  else 'lockstep throughput (steps/s)', 'achieved_rate_hz', '{:.0f}'),
                 ('round trip p50 (ms)', 'rtt_p50_ms', '{:.3f}'),
                 ('round trip p99 (ms)', 'rtt_p99_ms', '{:.3f}'),
                 ('stale commands (%)', 'stale_fraction', '{:.2f}'),
                 ('fail-safe fallbacks', 'fallback', '{:d}'),
                 ('worst diagnostics level', 'diagnostics_level', '{}')]
    for label, key, fmt in loop_rows:
        cells = []
        for n in names:
            value = laws[n]['loop'].get(key)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                cells.append('-'.rjust(width))
                continue
            value = 100.0 * value if key == 'stale_fraction' else value
            cells.append(fmt.format(value).rjust(width))
        lines.append(label.ljust(34) + ''.join(cells))
    lines.append('recorder received / written'.ljust(34) + ''.join(
        f"{laws[n]['recorder']['received']}/{laws[n]['recorder']['written']}".rjust(width)
        for n in names))
    return '\n'.join(lines)


def plot_runs(records: dict[str, Path], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for law, rec in records.items():
        run = load_run(rec)
        t = run.time_s
        axes[0].plot(t, run.body_acceleration, lw=0.7, label=law)
        axes[1].plot(t, run.deflection * 1e3, lw=0.7, label=law)
        axes[2].plot(t, run.tire_load, lw=0.7, label=law)
    axes[0].set_ylabel('body acceleration (m/s$^2$)')
    axes[1].set_ylabel('suspension deflection (mm)')
    axes[2].set_ylabel('dynamic tyre load (N)')
    axes[2].set_xlabel('time (s)')
    axes[0].legend(loc='upper right', ncol=len(records))
    axes[0].set_title('mrsus graph, recorded runs (from the MCAP files)')
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_spectra(records: dict[str, Path], path: Path) -> None:
    """
    PSD of body acceleration per law with the ISO 2631-1 Wk band, and transmissibility.

    The PSD is Welch's (4 s Hann segments); the Wk weighting is drawn on a second axis and
    the band where it is within 3 dB of its peak is shaded (the band the human body is most
    sensitive to). The transmissibility is |H1| = |P_road,acc| / P_road,road from the road
    each run was driven on (regenerated from the plant's reported road, speed and seed).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from scipy import signal

    from mr_damper_plant.metrics import wk_weighting_magnitude
    from mr_damper_plant.roads import make_road

    fig, (ax_psd, ax_tr) = plt.subplots(1, 2, figsize=(12, 4.5))
    freq_wk = np.logspace(-1, 2, 400)
    wk = wk_weighting_magnitude(freq_wk)
    band = freq_wk[wk >= wk.max() / np.sqrt(2.0)]
    for ax in (ax_psd, ax_tr):
        ax.axvspan(band.min(), band.max(), color='0.85', zorder=0,
                   label=f'Wk within 3 dB of its peak ({band.min():.1f}-{band.max():.1f} Hz)')
    for law, rec in records.items():
        run = load_run(rec)
        dt = float(run.plant.get('dt_s', 1e-3))
        fs = 1.0 / dt
        acc = np.nan_to_num(run.body_acceleration)
        nper = min(acc.size, int(4 * fs))
        f, p_acc = signal.welch(acc, fs=fs, nperseg=nper)
        ax_psd.loglog(f[1:], p_acc[1:], lw=0.9, label=law)
        try:
            road = make_road(run.plant['road'], float(run.plant['speed_m_per_s']),
                             (acc.size - 1) * dt, dt, int(run.plant['seed']))
        except (KeyError, ValueError):
            continue
        n = min(road.size, acc.size)
        f, p_rr = signal.welch(road[:n], fs=fs, nperseg=nper)
        _, p_ra = signal.csd(road[:n], acc[:n], fs=fs, nperseg=nper)
        keep = (f > 0.3) & (f < 30.0) & (p_rr > 0)
        ax_tr.loglog(f[keep], np.abs(p_ra[keep]) / p_rr[keep], lw=0.9, label=law)
    ax_w = ax_psd.twinx()
    ax_w.semilogx(freq_wk, wk, 'k--', lw=0.8)
    ax_w.set_ylabel('ISO 2631-1 Wk weighting (dashed)')
    ax_psd.set_xlim(0.3, 50)
    ax_psd.set_xlabel('frequency (Hz)')
    ax_psd.set_ylabel('PSD of body acceleration ((m/s$^2$)$^2$/Hz)')
    ax_psd.legend(loc='lower left', fontsize=8)
    ax_tr.set_xlim(0.3, 30)
    ax_tr.set_xlabel('frequency (Hz)')
    ax_tr.set_ylabel('|body acceleration / road height| ((m/s$^2$)/m)')
    ax_tr.set_title('transmissibility (H1 estimate)')
    ax_tr.legend(loc='lower left', fontsize=8)
    for ax in (ax_psd, ax_tr):
        ax.grid(alpha=0.3, which='both')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
