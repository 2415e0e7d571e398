# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The training report's figures: the paper's Figs 11 and 12, and force tracking."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .dataset import InverseDataset

__all__ = ['plot_report']


def plot_report(out: Path, test: InverseDataset, results: dict) -> list[str]:
    """Plot the paper's Figs 11 and 12 (and a force-tracking plot) for the first test run."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    dt = test.dt_s
    n = test.n_steps
    start = min(int(10.0 / dt), max(0, n - int(2.0 / dt)))
    stop = min(n, start + int(2.0 / dt))
    t = np.arange(start, stop) * dt
    scenario = test.scenarios[0]
    run_label = (f'test run: ISO 8608 class {scenario.road_class}, '
                 f'{scenario.speed_m_per_s:g} m/s, '
                 f'installation ratio {scenario.installation_ratio:g}')
    true = test.current_A[0, start:stop]
    elman = results['elman']['arrays']['current'][0, start:stop]
    bp = results['bp']['arrays']['current'][0, start:stop]
    files = []

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, true, 'k-', lw=1.5, label='original current')
    ax.plot(t, elman, 'r--', lw=1.0,
            label=f"Elman (test RMS {results['elman']['rms_current_error_A']:.4f} A)")
    ax.plot(t, bp, 'b:', lw=1.0,
            label=f"BP (test RMS {results['bp']['rms_current_error_A']:.4f} A)")
    ax.set(xlabel='time (s)', ylabel='current (A)',
           title=f'Predicted current (cf. paper Fig. 11)\n{run_label}')
    ax.legend(loc='upper right', fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'fig11_current_prediction.png', dpi=110)
    plt.close(fig)
    files.append('fig11_current_prediction.png')

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, elman - true, 'r-', lw=0.8, label='Elman error')
    ax.plot(t, bp - true, 'b-', lw=0.8, alpha=0.7, label='BP error')
    ax.set(xlabel='time (s)', ylabel='current error (A)',
           title=f'Current error (cf. paper Fig. 12)\n{run_label}')
    ax.legend(loc='upper right', fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'fig12_current_error.png', dpi=110)
    plt.close(fig)
    files.append('fig12_current_error.png')

    short = slice(start, min(stop, start + int(0.5 / dt)))
    ts = np.arange(short.start, short.stop) * dt
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(9, 6), sharex=True,
                                     gridspec_kw={'height_ratios': [2, 1]})
    requested = test.force_N[0, short]
    ax.plot(ts, requested, 'k-', lw=1.5, label='requested force')
    for name, style in (('elman', 'r--'), ('bp', 'b:')):
        produced = results[name]['arrays']['force'][0, short]
        label = f"{'Elman' if name == 'elman' else 'BP'} current -> damper"
        ax.plot(ts, produced, style, lw=1.0,
                label=f"{label} (test RMS error {results[name]['force_tracking_rms_N']:.1f} N)")
        ax_err.plot(ts, produced - requested, style[0] + '-', lw=0.8, label=label)
    ax.set(ylabel='damper force (N)', title=f'Force tracking\n{run_label}')
    ax.legend(loc='upper right', fontsize=8)
    ax.grid(alpha=0.3)
    ax_err.set(xlabel='time (s)', ylabel='produced - requested (N)')
    ax_err.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'force_tracking.png', dpi=110)
    plt.close(fig)
    files.append('force_tracking.png')
    return files
