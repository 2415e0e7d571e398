"""Figures and the Markdown report of the study (``results/report.md``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .study import CONTROLLERS

__all__ = ['write_figures', 'write_report']

_LABELS = {
    'passive': 'Passive (0 A)', 'skyhook': 'On-off skyhook', 'fuzzy_paper_gains':
    'Fuzzy skyhook, paper gains', 'fuzzy_gwo': 'Fuzzy skyhook, GWO gains (here)',
    'clipped_optimal': 'Clipped optimal (heuristic reference)',
    'band_skyhook': 'Band skyhook (ours)',
}
_ROAD_TITLES = {'iso8608_C': 'ISO 8608 class C road', 'pothole': 'potholed road'}
_METRIC_ROWS = (('rms_body_accel', 'Vertical acceleration (m/s²)', '{:.4f}'),
                ('rms_deflection', 'Suspension dynamic deflection (m)', '{:.4f}'),
                ('rms_tire_load', 'Tire dynamic load (N)', '{:.1f}'),
                ('wk_rms_accel', 'Wk-weighted acceleration (m/s²)', '{:.4f}'),
                ('vdv', 'VDV (m/s^1.75)', '{:.3f}'))


def write_figures(directory: Path, study: dict[str, Any], extras: dict[str, Any]
                  ) -> dict[str, str]:
    """Time histories (paper's Figs. 16-22), GWO convergence, fuzzy surface; returns names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .fuzzy import default_surface

    directory.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    shown = ('passive', 'skyhook', 'fuzzy_gwo', 'band_skyhook')
    for profile, extra in extras.items():
        for road, runs in extra['runs'].items():
            fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
            for name in shown:
                result = runs[name]
                t = result.time_s
                for ax, series in zip(axes, (result.body_acceleration, result.deflection,
                                             result.tire_load)):
                    ax.plot(t, series[0], lw=0.8, label=_LABELS[name])
            for ax, label in zip(axes, ('body acceleration (m/s²)', 'deflection (m)',
                                        'dynamic tyre load (N)')):
                ax.set_ylabel(label)
                ax.grid(alpha=0.3)
            axes[0].legend(loc='upper right', fontsize=8, ncol=2)
            axes[-1].set_xlabel('time (s)')
            fig.suptitle(f'{_ROAD_TITLES[road]}, profile {profile}, first road seed')
            fig.tight_layout()
            name = f'time_{profile}_{road}.png'
            fig.savefig(directory / name, dpi=110)
            plt.close(fig)
            files[f'time_{profile}_{road}'] = name
    fig, ax = plt.subplots(figsize=(7, 4))
    for profile, entry in study['profiles'].items():
        ax.plot(entry['gwo']['history'], label=f'{profile}: fuzzy K_a, K_v, K_u')
    ax.set_xlabel('iteration')
    ax.set_ylabel('best RMS body acceleration (m/s²)')
    ax.set_title('Grey wolf optimiser convergence')
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(directory / 'gwo_convergence.png', dpi=110)
    plt.close(fig)
    files['gwo_convergence'] = 'gwo_convergence.png'
    surface = default_surface()
    fig = plt.figure(figsize=(6.5, 5))
    ax = fig.add_subplot(projection='3d')
    grid_x, grid_y = np.meshgrid(surface.grid, surface.grid, indexing='ij')
    ax.plot_surface(grid_x, grid_y, surface.values, cmap='viridis', linewidth=0)
    ax.set_xlabel('K_a V_s (scaled)')
    ax.set_ylabel('K_v V_rel (scaled)')
    ax.set_zlabel('damping factor u')
    ax.set_title('Fuzzy skyhook control surface (Table 3 rules)')
    fig.tight_layout()
    fig.savefig(directory / 'fuzzy_surface.png', dpi=110)
    plt.close(fig)
    files['fuzzy_surface'] = 'fuzzy_surface.png'
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, (profile, entry) in zip(axes, study['profiles'].items()):
        names = [c for c in CONTROLLERS if c != 'passive']
        x = np.arange(len(names))
        for offset, road in ((-0.2, 'iso8608_C'), (0.2, 'pothole')):
            cells = entry['roads'][road]
            means = [cells[c]['reduction_pct']['rms_body_accel'] for c in names]
            stds = [cells[c]['reduction_spread_pct']['rms_body_accel']['std'] for c in names]
            ax.bar(x + offset, means, 0.4, yerr=stds, capsize=3, label=_ROAD_TITLES[road])
        ax.axhline(0, color='k', lw=0.8)
        ax.set_xticks(x)
        ax.set_xticklabels([_LABELS[c] for c in names], rotation=30, ha='right', fontsize=8)
        ax.set_title(profile)
        ax.grid(alpha=0.3, axis='y')
    axes[0].set_ylabel('RMS body acceleration reduction vs passive (%)')
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(directory / 'reductions.png', dpi=110)
    plt.close(fig)
    files['reductions'] = 'reductions.png'
    return files


def _paper_table(entry: dict[str, Any], road: str, paper: dict[str, Any]) -> list[str]:
    cells = {c: entry['roads'][road][c] for c in CONTROLLERS}  # aliases and 'headline' aside
    paper_cells = paper[road]
    lines = ['| RMS value | ' + ' | '.join(_LABELS[c] for c in cells) + ' |',
             '|---|' + '---|' * len(cells)]
    for index, (metric, label, fmt) in enumerate(_METRIC_ROWS):
        row = [label]
        for controller, cell in cells.items():
            text = fmt.format(cell[metric])
            reduction = cell['reduction_pct'][metric]
            spread = cell['reduction_spread_pct'][metric]['std']
            if controller != 'passive':
                text += f' ({reduction:+.1f} ± {spread:.1f} %)'
            if index < 3 and controller in paper_cells:
                text += f'<br>paper {fmt.format(paper_cells[controller][index])}'
                if controller != 'passive':
                    p = 100 * (1 - paper_cells[controller][index] / paper_cells['passive'][index])
                    text += f' ({p:+.1f} %)'
            row.append(text)
        lines.append('| ' + ' | '.join(row) + ' |')
    return lines


def write_report(path: Path, study: dict[str, Any], figures: dict[str, str]) -> None:
    """The paper's Tables 4 and 5 layout, ours beside the paper's, and the account of the gap."""
    paper = study['paper']
    cfg = study['config']
    lines = ['# mrsus study: the paper\'s Tables 4 and 5, reproduced and explained', '',
             f'Generated by `run_study` in {study["wall_s"]:.0f} s. '
             f'{len(cfg["eval_seeds"])} road seeds per cell (the same for every controller), '
             f'{cfg["duration_s"] - cfg["settle_s"]:.0f} s of each {cfg["duration_s"]:.0f} s run '
             f'counted (the first {cfg["settle_s"]:.0f} s dropped), 1 ms steps. Reductions are '
             'the mean over seeds of the paired reduction against passive on the same seed, '
             '± its standard deviation; positive is better. Figures come from the NumPy '
             'reference loop; the grey wolf optimiser used the compiled loop '
             '(their difference is listed per profile).', '']
    if cfg.get('quick'):
        lines += ['**This is a `--quick` run (short roads, tiny optimiser): its numbers are '
                  'not the study\'s.**', '']
    for profile, entry in study['profiles'].items():
        fit = entry['fit']['relative_error_vs_paper_passive']
        lines += [f'## Profile `{profile}`', '',
                  f'Vehicle speed {entry["speed_m_per_s"]:.2f} m/s, damper installation ratio '
                  f'{entry["installation_ratio"]:.3f} (fitted: '
                  f'{", ".join(entry["fit"]["fitted"])}). Passive on the tuning seeds against '
                  'the paper\'s passive row: ' + ', '.join(
                      f'{k} {100 * v:+.1f} %' for k, v in fit.items()) + '.', '',
                  f'GWO ({entry["gwo"]["population"]} wolves × {entry["gwo"]["iterations"]} '
                  f'iterations, {entry["gwo"]["wall_s"]:.0f} s): K_a = {entry["gwo"]["k_a"]:.3f}, '
                  f'K_v = {entry["gwo"]["k_v"]:.3f}, K_u = {entry["gwo"]["k_u"]:.3f} '
                  f'(paper: 9.82, 3.11, 1.10). Ours: c_sky = '
                  f'{entry["band_skyhook_tuning"]["skyhook_damping_N_s_per_m"]:.0f} N·s/m, c_gnd = '
                  f'{entry["band_skyhook_tuning"]["groundhook_damping_N_s_per_m"]:.0f} N·s/m. '
                  'Compiled vs reference loop, relative difference of the GWO fuzzy RMS '
                  'acceleration: ' + ', '.join(
                      f'{r} {v:.1e}' for r, v in entry['fast_loop_relative_difference'].items())
                  + '.', '']
        for road, table in (('iso8608_C', 'Table 4'), ('pothole', 'Table 5')):
            lines += [f'### {table} layout: {_ROAD_TITLES[road]}', '']
            lines += _paper_table(entry, road, paper)
            key = f'time_{profile}_{road}'
            if key in figures:
                lines += ['', f'![{key}](figures/{figures[key]})']
            lines += ['']
    lines += _account(study)
    lines += ['## Figures', '', '![GWO convergence](figures/gwo_convergence.png)', '',
              '![fuzzy surface](figures/fuzzy_surface.png)', '',
              '![reductions](figures/reductions.png)', '']
    path.write_text('\n'.join(lines))


def _account(study: dict[str, Any]) -> list[str]:
    """Where and why our numbers differ from the paper's, from the study's own figures."""
    prof = study['profiles']
    printed = prof['as_printed']
    calibrated = prof['paper_calibrated']

    def red(entry, road, controller, metric='rms_body_accel'):
        return entry['roads'][road][controller]['reduction_pct'][metric]

    diag = calibrated['fuzzy_diagnostics']
    lines = ['## Where and why the numbers differ from the paper', '',
             '1. **Passive as printed.** At 0 A the paper\'s damper is a 3620 N·s/m viscous '
             'damper with about 50 N of Bouc-Wen friction: a body damping ratio of about '
             '0.48 before any control. With the damper acting on the wheel travel one to '
             'one (as printed) no speed reproduces the three passive figures of Table 4 '
             'together: the best speed leaves ' + ', '.join(
                 f'{k} {100 * v:+.0f} %' for k, v in
                 printed['fit']['relative_error_vs_paper_passive'].items())
             + '. A damper installation ratio fitted with the speed (`paper_calibrated`) '
             'brings them to ' + ', '.join(
                 f'{k} {100 * v:+.1f} %' for k, v in
                 calibrated['fit']['relative_error_vs_paper_passive'].items()) + '.',
             '',
             '2. **What a semi-active damper can reach here.** A semi-active damper can '
             'only add to the 0 A force. The clipped-optimal reference, an ideal skyhook '
             'force clipped to the band [F(0 A), F(1 A)] with the true hysteretic state and an '
             'exact numerical inverse, reduces the RMS body acceleration by '
             f'{red(printed, "iso8608_C", "clipped_optimal"):.1f} % (as printed) and '
             f'{red(calibrated, "iso8608_C", "clipped_optimal"):.1f} % (calibrated) on the '
             'class C road. The paper\'s 14.1 % lies beyond that ceiling, so no semi-active '
             'law on this damper as printed can give it.',
             '',
             '3. **The fuzzy law as described.** Its output floor is the centroid of the ZE '
             'set, u ≥ 0.11, so it always adds damping, even in the quadrant where skyhook '
             'wants the least: on the calibrated class C runs it asked for more than the '
             '0 A force while V_s V_rel < 0 in '
             f'{100 * diag["paper_gains"]["fraction_off_quadrant_with_extra_damping"]:.0f} % '
             'of samples at the paper\'s gains, and beyond the 1 A force in '
             f'{100 * diag["paper_gains"]["fraction_requests_beyond_I_max_force"]:.0f} % '
             f'(at the GWO gains: '
             f'{100 * diag["gwo_gains"]["fraction_off_quadrant_with_extra_damping"]:.0f} % and '
             f'{100 * diag["gwo_gains"]["fraction_requests_beyond_I_max_force"]:.0f} %; '
             'the design notes\' probe counted a third of requests beyond the 1 A force, but with '
             'the request read as F_0A + K_u u c_sky V_rel the semi-active term, at most '
             '1.1 × 0.89 × 2000 = 1958 N·s/m, hardly exceeds the rise of c0 from 0 to 1 A, '
             '1870 N·s/m, plus the friction rise). '
             'At the paper\'s gains it gives '
             f'{red(calibrated, "iso8608_C", "fuzzy_paper_gains"):+.1f} %; tuned here, '
             f'{red(calibrated, "iso8608_C", "fuzzy_gwo"):+.1f} %.',
             '',
             '4. **Ours.** A continuous sky/groundhook force request held inside the damper\'s '
             'quasi-static band, through the same Elman inverse, tuned by the same GWO with '
             'deflection and tyre load held at passive or better: '
             f'{red(calibrated, "iso8608_C", "band_skyhook"):+.1f} % (calibrated, class C), '
             f'{red(calibrated, "pothole", "band_skyhook"):+.1f} % (pothole), '
             f'{red(printed, "iso8608_C", "band_skyhook"):+.1f} % (as printed, class C); '
             'deflection ' + f'{red(calibrated, "iso8608_C", "band_skyhook", "rms_deflection"):+.1f} % '
             'and tyre load ' + f'{red(calibrated, "iso8608_C", "band_skyhook", "rms_tire_load"):+.1f} %'
             ' against passive (calibrated, class C).',
             '',
             '5. **Comfort as ISO 2631-1 weighs it.** Every law that adds damping trades '
             'low-frequency body motion for more 4-8 Hz content, where the Wk weighting '
             'peaks: on the calibrated class C road the reduction of the Wk-weighted RMS is '
             + ', '.join(f'{c} {red(calibrated, "iso8608_C", c, "wk_rms_accel"):+.1f} %'
                         for c in ('skyhook', 'fuzzy_gwo', 'clipped_optimal', 'band_skyhook'))
             + ' (negative: worse than passive). The paper\'s unweighted RMS hides this; '
             'ours and the clipped-optimal ceiling are the only laws that lower the unweighted '
             'RMS without raising the weighted one by more than a few tenths of a per cent.',
             '',
             '6. **The potholed road.** The paper gives no dimensions for Figure 19; ours is the '
             'class C road with one (1 − cos) pothole, 60 mm deep and 0.6 m long, at 2 s.',
             '']
    return lines
