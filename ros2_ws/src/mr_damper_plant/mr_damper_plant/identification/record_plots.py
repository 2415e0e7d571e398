# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Plots of a record's held-out fit: force over time, against velocity and displacement."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .records import Record
from ..damper import M_PER_MM

__all__ = ['plot_heldout']


def plot_heldout(path: Path, records: Sequence[Record], traces: Sequence[Any],
                 usable: Sequence[np.ndarray] | None, title: str, window_s: float = 2.0
                 ) -> str:
    """
    Write a PNG of measured against predicted force on the first held-out part.

    Panels: the first ``window_s`` seconds over time; the whole part over time
    with the screened samples shaded; force against velocity and against
    displacement (scored samples only).
    """
    import matplotlib  # heavy optional dependency: only the plots need it
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    r, first, stop, model, mask = traces[0]
    rec = records[r]
    sl = slice(first, stop)
    t = rec.time_s[sl]
    f_meas = rec.force_N[sl]
    x_mm, v = rec.displacement_m[sl] / M_PER_MM, rec.velocity_m_per_s[sl]
    fig, axes = plt.subplots(2, 2, figsize=(15, 9))
    scored_t = t[mask]
    win = mask & (t <= (scored_t[0] if scored_t.size else t[0]) + window_s)
    axes[0, 0].plot(t[win], f_meas[win], 'k', lw=0.8, label='measured')
    axes[0, 0].plot(t[win], model[win], 'r', lw=0.8, label='model')
    axes[0, 0].set(xlabel='time (s)', ylabel='force (N)',
                   title=f'held-out, first {window_s:g} s scored')
    axes[0, 0].legend()
    axes[0, 1].plot(t, f_meas, 'k', lw=0.5, label='measured')
    axes[0, 1].plot(t, model, 'r', lw=0.5, label='model')
    if usable is not None:
        out = ~usable[r][sl]
        if out.any():
            low = float(min(f_meas.min(), model.min()))
            high = float(max(f_meas.max(), model.max()))
            axes[0, 1].fill_between(t, low, high, where=out, color='orange', alpha=0.3,
                                    label='screened out')
    axes[0, 1].set(xlabel='time (s)', ylabel='force (N)', title='whole held-out part')
    axes[0, 1].legend()
    for ax, sig, label in ((axes[1, 0], v[mask], 'velocity (m/s)'),
                           (axes[1, 1], x_mm[mask], 'displacement (mm)')):
        ax.plot(sig, f_meas[mask], 'k.', ms=1, label='measured')
        ax.plot(sig, model[mask], 'r.', ms=0.6, label='model')
        ax.set(xlabel=label, ylabel='force (N)')
        ax.legend()
    axes[1, 0].set_title('force-velocity (scored samples)')
    axes[1, 1].set_title('force-displacement (scored samples)')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return str(path)
