# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Force loops of bench conditions: the last cycle, force against displacement and velocity.

The records are :class:`~mr_damper_plant.identification.bench.BenchRecord`
(any object with their fields).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ..damper import M_PER_MM

__all__ = ['last_cycle', 'plot_force_loops']


def last_cycle(record: Any) -> NDArray[np.bool_]:
    """Mask, shape (n_samples,), of the last full period of a record (all if shorter)."""
    period = 1.0 / record.frequency_hz if record.frequency_hz > 0 else np.inf
    return record.time_s >= record.time_s[-1] - period - 1e-9


def plot_force_loops(records: Sequence[Any], path: str | Path, title: str,
                     fitted_force_N: Sequence[NDArray[np.float64]] | None = None) -> Path:
    """
    Force-displacement and force-velocity loops of the last cycle, one line per record.

    Parameters
    ----------
    records : sequence of BenchRecord
        Measured (or simulated) records, usually one per current at one
        amplitude and frequency.
    path : str or Path
        PNG to write.
    title : str
        Figure title.
    fitted_force_N : sequence of ndarray, optional
        Model force (N) for each record, drawn dotted over the solid measured
        lines (the paper's Figures 7 and 8).

    """
    import matplotlib  # heavy optional dependency: only the plots need it
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax_x, ax_v) = plt.subplots(1, 2, figsize=(11, 4.5))
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for index, record in enumerate(records):
        mask = last_cycle(record)
        color = colors[index % len(colors)]
        label = f'{record.current_level_A:g} A'
        x_mm = record.displacement_m[mask] / M_PER_MM
        v_mm = record.velocity_m_per_s[mask] / M_PER_MM
        measured_label = label if fitted_force_N is None else f'{label} measured'
        ax_x.plot(x_mm, record.force_N[mask], color=color, lw=1.2, label=measured_label)
        ax_v.plot(v_mm, record.force_N[mask], color=color, lw=1.2, label=measured_label)
        if fitted_force_N is not None:
            fitted = np.asarray(fitted_force_N[index])[mask]
            ax_x.plot(x_mm, fitted, color='k', lw=1.0, ls=':',
                      label='model' if index == 0 else None)
            ax_v.plot(v_mm, fitted, color='k', lw=1.0, ls=':')
    ax_x.set_xlabel('displacement (mm)')
    ax_v.set_xlabel('velocity (mm/s)')
    for ax in (ax_x, ax_v):
        ax.set_ylabel('damping force (N)')
        ax.grid(True, alpha=0.3)
    ax_x.legend(fontsize=8)
    ax_x.set_title('(a) force-displacement')
    ax_v.set_title('(b) force-velocity')
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
