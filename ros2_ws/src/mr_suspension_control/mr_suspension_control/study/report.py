# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Figures and the Markdown report of the study (``results/report.md``)."""
from __future__ import annotations

from pathlib import Path
import re
from typing import Any

import numpy as np

from ..laws.registry import RECOMMENDED

__all__ = ['write_figures', 'write_report']

_LABELS = {
    'passive': 'Passive (0 A)', 'skyhook': 'On-off skyhook', 'fuzzy_paper_gains':
    'Fuzzy skyhook, paper gains', 'fuzzy_gwo': 'Fuzzy skyhook, GWO gains (here)',
    'fuzzy_gwo_full_range': 'Fuzzy skyhook, full-range output sets, GWO gains',
    'clipped_optimal': 'Clipped skyhook (heuristic)', 'ours': 'Ours (band skyhook)',
    'causal_mpc': 'Causal MPC, no preview (causal reference)',
    'clairvoyant': 'Clairvoyant trajectory (whole road known)',
}
_ROAD_TITLES = {'iso8608_C': 'ISO 8608 class C road',
                'pothole': 'potholed road fitted to Table 5',
                'pothole_class_c': 'class C road with a 60 mm pothole (former road)'}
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

    from ..laws.fuzzy import default_surface, full_range_surface

    directory.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    # Four traces, not six (they hid each other): passive, the paper's law tuned, ours, and
    # the clairvoyant reference dashed; skyhook and the causal MPC are in the tables.
    shown = {'passive': {'color': '0.45', 'lw': 1.1}, 'fuzzy_gwo': {'color': 'C0', 'lw': 0.8},
             'ours': {'color': 'C3', 'lw': 0.8},
             'clairvoyant': {'color': 'k', 'lw': 0.7, 'ls': '--'}}
    for profile, extra in extras.items():
        for road, runs in extra['traces'].items():
            fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
            for name, style in shown.items():
                if name not in runs:
                    continue
                trace = runs[name]
                t = np.arange(np.size(trace['body_acceleration'])) * extra['dt_s']
                # deflection in mm, as run_graph's and the demo's figures
                for ax, series in zip(axes, (trace['body_acceleration'],
                                             np.asarray(trace['deflection']) * 1e3,
                                             trace['tire_load'])):
                    ax.plot(t, series, label=_LABELS[name], **style)
            for ax, label in zip(axes, ('body acceleration (m/s²)',
                                        'suspension deflection (mm)',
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
        if 'gwo_full_range' in entry:
            ax.plot(entry['gwo_full_range']['history'], ls='--',
                    label=f'{profile}: full-range fuzzy')
    ax.set_xlabel('iteration')
    ax.set_ylabel('best RMS body acceleration (m/s²)')
    ax.set_title('Grey wolf optimiser convergence')
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(directory / 'gwo_convergence.png', dpi=110)
    plt.close(fig)
    files['gwo_convergence'] = 'gwo_convergence.png'
    fig = plt.figure(figsize=(12, 5))
    for index, (surface, title) in enumerate(((default_surface(), "paper's sets (u ≥ 0.11)"),
                                              (full_range_surface(), 'full-range sets'))):
        ax = fig.add_subplot(1, 2, index + 1, projection='3d')
        grid_x, grid_y = np.meshgrid(surface.grid, surface.grid, indexing='ij')
        ax.plot_surface(grid_x, grid_y, surface.values, cmap='viridis', linewidth=0)
        ax.set_xlabel('K_a V_s (scaled)')
        ax.set_ylabel('K_v V_rel (scaled)')
        ax.set_zlabel('damping factor u')
        ax.set_title(f'Fuzzy surface, Table 3 rules, {title}')
    fig.tight_layout()
    fig.savefig(directory / 'fuzzy_surface.png', dpi=110)
    plt.close(fig)
    files['fuzzy_surface'] = 'fuzzy_surface.png'
    n_prof = len(study['profiles'])
    fig, axes = plt.subplots(1, n_prof, figsize=(5 * n_prof, 4.5), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, (profile, entry) in zip(axes, study['profiles'].items()):
        names = [c for c, v in entry['roads']['iso8608_C'].items()
                 if c != 'passive' and isinstance(v, dict) and c != RECOMMENDED]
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
    axes[0].set_ylabel('RMS body acceleration\nreduction vs passive (%)')
    axes[0].legend(fontsize=8)
    seeds = len(study['config']['eval_seeds'])
    fig.text(0.01, 0.01, f'Bars: mean over {seeds} road seeds of the paired reduction against '
             'passive on the same seed; error bars: ± one standard deviation over those seeds.',
             fontsize=8, ha='left', va='bottom')
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(directory / 'reductions.png', dpi=110)
    plt.close(fig)
    files['reductions'] = 'reductions.png'
    return files


def _paper_table(entry: dict[str, Any], road: str, paper: dict[str, Any]) -> list[str]:
    # (the project's law appears once, under its old key; RECOMMENDED is the same cell)
    cells = {c: v for c, v in entry['roads'][road].items()
             if isinstance(v, dict) and c != RECOMMENDED}
    paper_cells = paper.get(road, {})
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


_HEADROOM = ('skyhook', 'fuzzy_paper_gains', 'fuzzy_gwo', 'fuzzy_gwo_full_range',
             'clipped_optimal', 'ours', 'causal_mpc', 'clairvoyant')


def _red(entry: dict[str, Any], road: str, law: str, metric: str = 'rms_body_accel') -> float:
    return entry['roads'][road][law]['reduction_pct'][metric]


def _headroom(study: dict[str, Any]) -> list[str]:
    """Tabulate passive -> the paper's laws -> causal best -> clairvoyant, per profile, road."""
    lines = ["## Headroom: passive → the paper's laws → causal best → clairvoyant", '',
             'Reduction of the RMS body acceleration against passive (%, mean of the paired '
             'per-seed reductions; positive is better). The clairvoyant column is computed on '
             'the seeds it was run on; the causal MPC on those same seeds is given beside it.',
             '', '| profile | road | passive (m/s²) | ' + ' | '.join(_LABELS[c] for c in _HEADROOM)
             + ' |', '|---|---|---|' + '---|' * len(_HEADROOM)]
    for profile, entry in study['profiles'].items():
        for road in ('iso8608_C', 'pothole'):
            cells = entry['roads'][road]
            row = [profile, road, f'{cells["passive"]["rms_body_accel"]:.4f}']
            for c in _HEADROOM:
                if c not in cells:
                    row.append('—')
                    continue
                text = f'{_red(entry, road, c):+.1f}'
                if c == 'clairvoyant':
                    cv = cells[c]
                    text += (f' ({len(cv["seeds"])} seeds; causal MPC there '
                             f'{cv["causal_mpc_reduction_pct_same_seeds"]:+.1f}, not worse than '
                             f'it on {sum(cv["not_worse_than_causal_mpc_per_seed"])}/'
                             f'{len(cv["seeds"])})')
                row.append(text)
            lines.append('| ' + ' | '.join(row) + ' |')
    lines += ['', 'What each reference is:', '',
              '- **Clipped skyhook** (key `clipped_optimal`, kept for compatibility): the ideal '
              "skyhook force c V_s / r clipped to the damper's band with the true hysteretic "
              'state and an exact inverse. A heuristic, not a bound: the causal MPC below '
              'beats it.',
              '- **Causal MPC** (`causal_mpc`): at every 1 ms sample it rolls the plant model '
              "(the simulator's own kernels, true state including z) 40 ms ahead for 11 "
              'constant currents held one sample and then a clipped-skyhook base policy, with '
              'the road held at its present height (no preview), and applies the current of '
              'the cheapest rollout (sum of squared body accelerations plus a terminal price on '
              'the body velocity). Its base-policy damping and terminal weight are chosen on the '
              'tuning seeds. It uses only what a full-state observer has at sample k; it is a '
              'one-step rollout and a reference, not a proven causal optimum.',
              '- **Clairvoyant** (`clairvoyant`): the current trajectory minimising the sum of '
              'squared body accelerations with the whole road known, by direct multiple '
              'shooting in CasADi/IPOPT over windows with overlap, started from the causal '
              "MPC's trajectory; the optimiser's model is the plant with n = 1 and the z "
              'branch rate gamma, and the trajectory found is rerun through the exact plant, so '
              'its figures are exact for it. IPOPT gives a local optimum of each window to its '
              'tolerance, so this is the best trajectory found: it estimates, it does not '
              'prove, what any causal law could hope for on that road and damper.', '']
    cfg = study['config']
    lines += [f'Clairvoyant solver: windows of {cfg["clairvoyant_window"]} samples committed '
              f'every {cfg["clairvoyant_commit"]}, IPOPT tol {cfg["clairvoyant_tol"]:g}; the '
              "largest relative gap between the optimiser's window cost and the exact plant's "
              'was ' + ', '.join(
                  f'{p}/{r} ' + format(max(s['model_max_rel_error']
                                           for s in e['roads'][r]['clairvoyant']['solver']), '.1e')
                  for p, e in study['profiles'].items() for r in ('iso8608_C', 'pothole')
                  if 'clairvoyant' in e['roads'][r]) + '. Windows where IPOPT stopped without '
              'reporting success (their result is still kept only where the exact plant '
              "confirms it lowers the window's cost): " + ', '.join(
                  f'{p}/{r} '
                  f'{sum(s["ipopt_failures"] for s in e["roads"][r]["clairvoyant"]["solver"])}'
                  f' of {sum(s["windows"] for s in e["roads"][r]["clairvoyant"]["solver"])}'
                  for p, e in study['profiles'].items() for r in ('iso8608_C', 'pothole')
                  if 'clairvoyant' in e['roads'][r]) + '.', '']
    return lines


def _calibration(study: dict[str, Any]) -> list[str]:
    lines = ['## Calibration is a finding, not a fact', '',
             "The paper does not give the damper's installation. Each profile fits the "
             "vehicle speed and one installation unknown to the paper's Table 4 passive row "
             '(least squares on log ratios, tuning seeds); both calibrations match it about '
             'equally well, and the headroom of every law depends on which one is true.', '',
             '| profile | fitted | speed (m/s) | ratio | c0 scale | passive vs paper (accel / '
             'deflection / tyre load) | skyhook C | fuzzy GWO C | full-range fuzzy C | ours C | '
             'causal MPC C | clairvoyant C | skyhook pothole | fuzzy GWO pothole | ours pothole '
             '| causal MPC pothole |', '|---|---|---|---|---|---|' + '---|' * 10]
    for profile, e in study['profiles'].items():
        fit = e['fit']['relative_error_vs_paper_passive']
        row = [profile, ' + '.join(e['fit']['fitted']), f'{e["speed_m_per_s"]:.2f}',
               f'{e["installation_ratio"]:.3f}', f'{e.get("c0_scale", 1.0):.3f}',
               ' / '.join(f'{100 * fit[k]:+.1f} %' for k in
                          ('rms_body_accel', 'rms_deflection', 'rms_tire_load'))]
        for road, laws in (('iso8608_C', ('skyhook', 'fuzzy_gwo', 'fuzzy_gwo_full_range', 'ours',
                                          'causal_mpc', 'clairvoyant')),
                           ('pothole', ('skyhook', 'fuzzy_gwo', 'ours', 'causal_mpc'))):
            for law in laws:
                row.append(f'{_red(e, road, law):+.1f}' if law in e['roads'][road] else '—')
        lines.append('| ' + ' | '.join(row) + ' |')
    lines += ['', 'In `paper_calibrated_c0` the force laws run through the exact numerical '
              'inverse (the Elman network was trained on the unscaled damper only); the other '
              'profiles use the shipped Elman 3-10-1.', '']
    return lines


def _pothole(study: dict[str, Any]) -> list[str]:
    paper = study['paper']
    lines = ['## The potholed road', '',
             "The paper's Table 5 passive row (RMS acceleration "
             f'{paper["pothole"]["passive"][0]} m/s², tyre load '
             f'{paper["pothole"]["passive"][2]:.1f} '
             'N) is **lower** than its Table 4 (class C) passive row '
             f'({paper["iso8608_C"]["passive"][0]} m/s², '
             f'{paper["iso8608_C"]["passive"][2]:.1f} N), '
             'so its potholed road cannot be the class C road plus a pothole: adding a pothole '
             "only adds excitation. The paper gives no dimensions for it. The study's "
             "`pothole` road is therefore fitted, like the class C road's speed, to Table 5's "
             'passive row: a class C realisation with its heights scaled by `base_scale` '
             '(G_d(n0) × base_scale²) and one (1 − cos) pothole of fitted depth and length '
             'entered at 2 s.', '',
             '| profile | base scale | base G_d(n0) (m³) | depth (mm) | length (m) | passive vs '
             'Table 5 (accel / deflection / tyre load) | former road passive (m/s², N) |',
             '|---|---|---|---|---|---|---|']
    for profile, e in study['profiles'].items():
        f = e['pothole_fit']
        err = f['relative_error_vs_paper_passive']
        old = e['roads']['pothole_class_c']['passive']
        lines.append(f'| {profile} | {f["base_scale"]:.3f} | {f["base_gd_n0_m3"]:.2e} | '
                     f'{1000 * f["depth_m"]:.1f} | {f["length_m"]:.2f} | ' + ' / '.join(
                         f'{100 * err[k]:+.1f} %' for k in
                         ('rms_body_accel', 'rms_deflection', 'rms_tire_load'))
                     + f' | {old["rms_body_accel"]:.3f}, {old["rms_tire_load"]:.0f} |')
    printed = study['profiles'].get('as_printed', {}).get('fit', {})
    above = printed.get('relative_error_vs_paper_passive', {}).get('rms_body_accel')
    lines += ['', 'In `as_printed` no road can match Table 5 (its passive class C RMS body '
              'acceleration is already '
              + ('' if above is None else f'{100 * above:.0f} % ')
              + "above the paper's), so its pothole fit only goes as far as the "
              'bounds allow and is not a calibration.', '',
              'The former road (`pothole_class_c`: class C plus a 60 mm deep, 0.6 m long '
              'pothole at 2 s) is kept as a documented alternative; it is harsher than the '
              "paper's row, as the last column shows.", '']
    return lines


def _full_range(study: dict[str, Any]) -> list[str]:
    lines = ["## The paper's fuzzy method with its defect repaired", '',
             "The paper's output sets make the centroid of ZE alone 1/9 = 0.11, so the output "
             'never falls below 0.11 and the law always adds damping. The full-range variant '
             'keeps the rules and input sets and uses symmetric triangles centred on 0, 1/3, '
             '2/3 and 1 on the extended universe [−1/3, 4/3] (shouldered sets), so ZE means no '
             'added force; it is GWO-tuned the same way (same bounds, budget and tuning roads).',
             '']
    for profile, e in study['profiles'].items():
        verdicts = []
        for road in ('iso8608_C', 'pothole'):
            fr, sky, faithful = (_red(e, road, c) for c in
                                 ('fuzzy_gwo_full_range', 'skyhook', 'fuzzy_gwo'))
            verdicts.append(f'{road}: full-range {fr:+.1f} % vs faithful {faithful:+.1f} % and '
                            f'on-off skyhook {sky:+.1f} % '
                            f'({"beats" if fr > sky else "does not beat"}'
                            ' skyhook)')
        both = all(_red(e, r, 'fuzzy_gwo_full_range') > _red(e, r, 'skyhook')
                   for r in ('iso8608_C', 'pothole'))
        g = e['gwo_full_range']
        lines.append(f'- `{profile}` (K_a {g["k_a"]:.2f}, K_v {g["k_v"]:.2f}, '
                     f'K_u {g["k_u"]:.2f}): '
                     + '; '.join(verdicts) + f'. **On both roads: {"yes" if both else "no"}.**')
    lines.append('')
    return lines


def _full_vehicle(study: dict[str, Any]) -> list[str]:
    """Write the full-vehicle section: per profile and road, each law against passive."""
    section = study.get('full_vehicle')
    if not section:
        return []
    settings = section['settings']
    inverse = settings.get('inverse', {})
    lines = ['## Full vehicle (7 degrees of freedom, four dampers)', '',
             f"`config/full_vehicle.yaml`, {len(settings['eval_seeds'])} seeds of "
             f"{settings['duration_s']:g} s (the first {settings['settle_s']:g} s dropped); "
             "per-corner laws with the quarter car's gains of a gains profile, the modal law "
             f"GWO-tuned on the full car ({section['modal_search']['population']} wolves x "
             f"{section['modal_search']['iterations']} iterations). Reduction against passive, "
             'positive = better; the loop is the one a test holds bit for bit equal to the '
             'lockstep graph. Figure: `figures/full_vehicle_modal.png`. Inverse weights: '
             f"{inverse.get('weights_file', '?')} (SHA-256 "
             f"{inverse.get('weights_sha256', '?')[:12]}), source "
             f"{inverse.get('source_revision', '?')}"
             + ('.' if 'inverse' in study else
                '; the profile sections above predate the record of the weights they used '
                '(the weights shipped before the widened retraining of the inverse model, whose '
                'closed-loop effect `train_inverse` measures against an exact inverse).'), '']
    for part in (section, *section.get('other_profiles', {}).values()):
        lines += _full_vehicle_tables(part)
    return lines


def _full_vehicle_tables(section: dict[str, Any]) -> list[str]:
    """One gains profile's full-vehicle tables (one per road)."""
    settings = section['settings']
    gains = re.sub(r'\S*/(config/\S+)', r'\1', str(settings['gains']))  # no machine paths
    keys = ('rms_heave_accel', 'rms_pitch_accel', 'rms_roll_accel', 'seat_wk_rms_accel',
            'seat_vdv', 'rms_deflection_max_corner', 'rms_tire_load_max_corner')
    profile = settings.get('gains_profile') or gains.rsplit(' ', 1)[-1]
    lines = [f'### Gains profile `{profile}`', '',
             f"At {settings['speed_m_per_s']:.2f} m/s, gains {gains}"
             + (f", installation ratio {settings['installation_ratio']:.3f} at every corner"
                if 'installation_ratio' in settings else '')
             + (f", dynamic index I_pitch / (m a b) {settings['dynamic_index']:.2f}"
                if 'dynamic_index' in settings else '') + '.', '']
    for road, entries in section['roads'].items():
        lines += [f'#### {road}', '',
                  '| law | ' + ' | '.join(k.replace('rms_', 'RMS ').replace('_', ' ')
                                          for k in keys) + ' |',
                  '|---|' + '---|' * len(keys)]
        for law, entry in entries.items():
            lines.append(f'| {law} | ' + ' | '.join(
                f"{entry[k]:.4g} ({entry['reduction_pct'][k]:+.1f} %)" for k in keys) + ' |')
        lines.append('')
    return lines


def write_report(path: Path, study: dict[str, Any], figures: dict[str, str],
                 convergence: dict[str, Any] | None = None) -> None:
    """
    Write the headroom, calibrations, pothole fit, repaired fuzzy law and the tables.

    ``convergence`` is ``clairvoyant_convergence.json`` (:mod:`.convergence`), rendered
    after the headroom where given.
    """
    from .causal_references import report_section as causal_section
    from .convergence import report_section
    paper = study['paper']
    cfg = study['config']
    engine = study.get('engine', {})
    lines = ["# mrsus study: the paper's Tables 4 and 5, reproduced, explained and compared", '',
             f'Generated by `run_study` in {study["wall_s"]:.0f} s on '
             f'{engine.get("workers", "?")} Dask workers ({engine.get("kind", "?")}). '
             f'{len(cfg["eval_seeds"])} road seeds per cell (the same for every controller), '
             f'{cfg["duration_s"] - cfg["settle_s"]:.0f} s of each {cfg["duration_s"]:.0f} s run '
             f'counted (the first {cfg["settle_s"]:.0f} s dropped), 1 ms steps. GWO '
             f'{cfg["gwo_population"]} wolves × {cfg["gwo_iterations"]} iterations, '
             f'{cfg["gwo_restarts"]} restart(s). Reductions are the mean over seeds of the paired '
             'reduction against passive on the same seed, ± its standard deviation; positive '
             'is better. Figures come from the NumPy reference loop (the references from their '
             'own compiled loops on the same plant kernels); the optimisers used the compiled '
             'loop.', '']
    if cfg.get('quick'):
        lines += ["**This is a reduced (`--quick`) run: its numbers are not the study's.**", '']
    lines += (_headroom(study) + report_section(convergence, study)
              + causal_section(study) + _calibration(study))
    lines += _pothole(study) + _full_range(study)
    lines += _account(study) + _full_vehicle(study)
    for profile, entry in study['profiles'].items():
        fit = entry['fit']['relative_error_vs_paper_passive']
        lines += [f'## Profile `{profile}`', '',
                  f'Vehicle speed {entry["speed_m_per_s"]:.2f} m/s, damper installation ratio '
                  f'{entry["installation_ratio"]:.3f}, c0 scale {entry.get("c0_scale", 1.0):.3f} '
                  f'(fitted: {", ".join(entry["fit"]["fitted"])}); inverse in the loop: '
                  f'{entry.get("inverse_in_closed_loop", "Elman")}. Passive on the tuning seeds '
                  "against the paper's passive row: " + ', '.join(
                      f'{k} {100 * v:+.1f} %' for k, v in fit.items()) + '.', '',
                  f'GWO fuzzy: K_a = {entry["gwo"]["k_a"]:.3f}, K_v = {entry["gwo"]["k_v"]:.3f}, '
                  f'K_u = {entry["gwo"]["k_u"]:.3f} (paper: 9.82, 3.11, 1.10). Ours: c_sky = '
                  f'{entry["ours_tuning"]["skyhook_damping_N_s_per_m"]:.0f} N·s/m, c_gnd = '
                  f'{entry["ours_tuning"]["groundhook_damping_N_s_per_m"]:.0f} N·s/m'
                  + (f', k_neg = {entry["ours_tuning"]["negative_stiffness_N_per_m"]:.0f} N/m'
                     if 'negative_stiffness_N_per_m' in entry['ours_tuning'] else '') + '. '
                  'Compiled vs reference loop, relative difference of the GWO fuzzy RMS '
                  'acceleration: ' + ', '.join(
                      f'{r} {v:.1e}' for r, v in entry['fast_loop_relative_difference'].items())
                  + '.', '']
        for road in entry['roads']:
            table = {'iso8608_C': 'Table 4 layout', 'pothole': 'Table 5 layout'}.get(
                road, 'alternative road')
            lines += [f'### {table}: {_ROAD_TITLES.get(road, road)}', '']
            lines += _paper_table(entry, road, paper)
            key = f'time_{profile}_{road}'
            if key in figures:
                lines += ['', f'![{key}](figures/{figures[key]})']
            lines += ['']
    lines += ['## Not measured by this study', '',
              "- The inverse model's sensitivity-weighted error, force tracking per road class "
              'A-E and its closed-loop loss against an exact inverse are measured by '
              '`train_inverse` (`mr_inverse_model/weights/report.json`, `train_inverse --out '
              'DIR --evaluate-only` on a copy of the shipped weights), not here. The Pareto '
              'front of the tunable laws over grids of their gains comes from '
              '`python -m mr_suspension_control.study.pareto` (`pareto.json`), not from this run.',
              '']
    lines += ['## Figures', '', '![GWO convergence](figures/gwo_convergence.png)', '',
              '![fuzzy surfaces](figures/fuzzy_surface.png)', '',
              '![reductions](figures/reductions.png)', '',
              f'Reductions of RMS body acceleration against passive: bars are the mean over '
              f'the {len(cfg["eval_seeds"])} road seeds of the paired reduction, error bars ± '
              'one standard deviation over those seeds. The time histories above show '
              'passive, the fuzzy law with GWO gains, ours and the clairvoyant reference '
              '(dashed) on the first road seed, deflection in mm.', '']
    path.write_text('\n'.join(lines))


def _paper_damper_at_0A() -> str:
    """Describe the paper's damper at 0 A from its model (Table 2), not typed in."""
    from mr_damper_plant.damper import BoucWenDamper
    c = BoucWenDamper().coefficients(np.array([0.0, 1.0]))
    c0, c1 = (float(v) for v in c.c0_N_s_per_m)
    friction = float(c.alpha_N[0] * c.z_saturation[0])  # alpha z at steady motion
    return (f"At 0 A the paper's damper is a {c0:.0f} N·s/m viscous damper ({c1 - c0:.0f} "
            f'N·s/m more at 1 A) with about {friction:.0f} N of Bouc-Wen friction.')


def _paper_fuzzy_reduction(study: dict[str, Any]) -> float:
    """Return the paper's GWO fuzzy RMS body-acceleration reduction (%), its Table 4."""
    paper = study['paper']['iso8608_C']
    return 100.0 * (1.0 - paper['fuzzy_gwo'][0] / paper['passive'][0])


def _account(study: dict[str, Any]) -> list[str]:
    """Where and why our numbers differ from the paper's, from the study's own figures."""
    prof = study['profiles']
    printed = prof.get('as_printed')
    calibrated = prof.get('paper_calibrated')
    if printed is None or calibrated is None:
        return []
    red = _red

    def share(entry: dict[str, Any], road: str) -> float:
        """Our law's acceleration reduction as a percentage of the causal MPC's."""
        return 100.0 * red(entry, road, 'ours') / red(entry, road, 'causal_mpc')

    diag = calibrated['fuzzy_diagnostics']
    best_causal = max(red(calibrated, 'iso8608_C', c)
                      for c in ('causal_mpc', 'ours', 'clipped_optimal'))
    lines = ['## Where and why the numbers differ from the paper', '',
             f'1. **Passive as printed.** {_paper_damper_at_0A()} '
             'With the damper acting on the wheel travel one to one (as printed) no speed '
             'reproduces the three passive figures of Table 4 together: the best speed leaves '
             + ', '.join(f'{k} {100 * v:+.0f} %' for k, v in
                         printed['fit']['relative_error_vs_paper_passive'].items())
             + '. Either calibration above brings them within a few per cent.',
             '',
             '2. **What a semi-active damper reached here.** A semi-active damper can only add '
             'to the 0 A force. On the calibrated class C road the best causal law measured '
             f'reduces the RMS body acceleration by {best_causal:.1f} % and the clairvoyant '
             'trajectory (whole road known) by '
             f'{red(calibrated, "iso8608_C", "clairvoyant"):.1f} % on its seeds (windows of '
             f'{study["config"]["clairvoyant_window"]} samples: a conservative figure, see '
             '"The clairvoyant reference against its window"); with the '
             "c0 calibration the figures are those of the table above. The paper's "
             f'{_paper_fuzzy_reduction(study):.1f} % (its Table 4, GWO fuzzy against passive) '
             'lies beyond every figure measured here, but that is a measurement of the laws '
             'and trajectories found, not a proof that no semi-active law could give it.',
             '',
             '3. **The fuzzy law as described.** Its output floor is the centroid of the ZE '
             'set, u ≥ 0.11, so it always adds damping, even in the quadrant where skyhook '
             'wants the least: on the calibrated class C runs it asked for more than the '
             '0 A force while V_s V_rel < 0 in '
             f'{100 * diag["paper_gains"]["fraction_off_quadrant_with_extra_damping"]:.0f} % '
             "of samples at the paper's gains (GWO gains: "
             f'{100 * diag["gwo_gains"]["fraction_off_quadrant_with_extra_damping"]:.0f} %, '
             'full-range sets at their GWO gains: '
             + format(100 * diag['gwo_gains_full_range'][
                 'fraction_off_quadrant_with_extra_damping'], '.0f')
             + " %). At the paper's gains it gives "
             f'{red(calibrated, "iso8608_C", "fuzzy_paper_gains"):+.1f} %; tuned here, '
             f'{red(calibrated, "iso8608_C", "fuzzy_gwo"):+.1f} %; repaired and tuned, '
             f'{red(calibrated, "iso8608_C", "fuzzy_gwo_full_range"):+.1f} %.',
             '',
             '4. **Ours.** A continuous sky/groundhook force request less a negative '
             'stiffness on the stroke, (c_sky V_s - c_gnd V_w) / r - k_neg x, held inside '
             "the damper's quasi-static band, through the same inverse, tuned by the same GWO "
             'with deflection and tyre load held at passive or better: '
             f'{red(calibrated, "iso8608_C", "ours"):+.1f} % (calibrated, class C; causal MPC '
             f'{red(calibrated, "iso8608_C", "causal_mpc"):+.1f} %, so '
             f'{share(calibrated, "iso8608_C"):.1f} % of its reduction), '
             f'{red(calibrated, "pothole", "ours"):+.1f} % (fitted pothole; causal MPC '
             f'{red(calibrated, "pothole", "causal_mpc"):+.1f} %, '
             f'{share(calibrated, "pothole"):.1f} %); deflection '
             f'{red(calibrated, "iso8608_C", "ours", "rms_deflection"):+.1f} % and tyre load '
             f'{red(calibrated, "iso8608_C", "ours", "rms_tire_load"):+.1f} % against passive.',
             '',
             '5. **Comfort as ISO 2631-1 weighs it.** Laws that add damping trade low-frequency '
             'body motion for more 4-8 Hz content, where the Wk weighting peaks: on the '
             'calibrated class C road the reduction of the Wk-weighted RMS is '
             + ', '.join(f'{c} {red(calibrated, "iso8608_C", c, "wk_rms_accel"):+.1f} %'
                         for c in ('skyhook', 'fuzzy_gwo', 'fuzzy_gwo_full_range',
                                   'clipped_optimal', 'ours', 'causal_mpc', 'clairvoyant'))
             + ' (negative: worse than passive). The references minimise the unweighted RMS, '
             "the paper's metric; none of them was asked to lower the weighted one.",
             '']
    return lines
