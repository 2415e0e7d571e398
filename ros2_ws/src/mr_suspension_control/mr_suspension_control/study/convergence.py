# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
r"""
The clairvoyant reference against its window: whether the study's figure stops moving.

The study's clairvoyant trajectory (:func:`..sim.references.clairvoyant_currents`, run
by the study's own :func:`.cells.clairvoyant_cell`) is solved by IPOPT over windows of
``clairvoyant_window`` samples committed every ``clairvoyant_commit``. This module reruns
that cell on the committed study's plant (``results/study.json``: the profile's fitted
speed, installation ratio and c0 scale, its pothole fit and its causal-MPC settings, whose
trajectory is the solver's start, as in the study) for several window/commit pairs, the
last of which may cover the whole road in one window, and records for every road, seed
and window the RMS body acceleration, its reduction against the study's passive run of
that seed (%, positive is better) and the solver's statistics with each solve's wall time.

Usage (repository root, after ``. scripts/env.sh``)::

    nice -n 10 python -m mr_suspension_control.study.convergence \\
        --roads iso8608_C pothole --seeds 100 101 \\
        --windows 600:300 1200:600 2400:1200 11000:11000

writes ``results/clairvoyant_convergence.json`` and
``results/figures/clairvoyant_convergence.png``. Entries already in the JSON (same
profile, road, seed, window, commit and terminal weight) are kept, so a run may be
continued; ``--figure-only`` redraws the plot from the JSON. :func:`report_section`
renders the JSON into ``results/report.md`` (called by :mod:`.report`).
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
from pathlib import Path
import platform
import sys
import time
from typing import Any, Sequence

__all__ = ['study_plant', 'run_convergence', 'plot_convergence', 'summarise',
           'report_section', 'reproduce_commands', 'CONVERGED_PT', 'main']

#: A road's figure has stopped moving when its seed-mean reduction changes by at most this
#: many percentage points between the two longest windows measured: a tenth of a point,
#: the precision at which the report gives every reduction.
CONVERGED_PT = 0.1
FILE = 'clairvoyant_convergence.json'
#: IPOPT's iteration limit per window in the study (:class:`.config.StudyConfig`).
STUDY_MAX_ITER = 200


def study_plant(study: dict[str, Any], profile: str):
    """Return the committed study's :class:`.config.Plant` of ``profile`` (its fitted values)."""
    from mr_damper_plant.damper import BoucWenDamper
    from mr_damper_plant.params import load_damper, load_quarter_car

    from .config import Plant
    from ..sim.references import with_c0_scale

    entry = study['profiles'][profile]
    scale = float(entry['c0_scale'])
    damper = BoucWenDamper(load_damper())
    if scale != 1.0:
        damper = with_c0_scale(damper, scale)
    car = replace(load_quarter_car(), installation_ratio=float(entry['installation_ratio']))
    return Plant(float(entry['speed_m_per_s']), car, damper.params, scale)


def plant_record(study: dict[str, Any], profile: str) -> dict[str, Any]:
    """Return what of ``study.json`` the solves depend on: plant, pothole fit, MPC settings."""
    e = study['profiles'][profile]
    return {'speed_m_per_s': e['speed_m_per_s'], 'installation_ratio': e['installation_ratio'],
            'c0_scale': e['c0_scale'], 'pothole_fit': e['pothole_fit'],
            'causal_mpc_settings': e['causal_mpc_tuning']['settings']}


def _config(study: dict[str, Any], seeds: Sequence[int], window: int, commit: int,
            max_iter: int, terminal_weight: float):
    """Return the study's :class:`.config.StudyConfig` on ``seeds`` with this window/commit."""
    from .config import StudyConfig
    c = study['config']
    return StudyConfig(duration_s=c['duration_s'], settle_s=c['settle_s'], dt_s=c['dt_s'],
                       eval_seeds=tuple(seeds), clairvoyant_window=window,
                       clairvoyant_commit=commit, clairvoyant_tol=c['clairvoyant_tol'],
                       clairvoyant_max_iter=max_iter,
                       clairvoyant_terminal_weight=terminal_weight)


def _key(e: dict[str, Any]) -> tuple:
    return (e['profile'], e['road'], e['seed'], e['window'], e['commit'], e['terminal_weight'],
            e.get('max_iter', STUDY_MAX_ITER))


def run_convergence(study: dict[str, Any], out: Path, profile: str, roads: Sequence[str],
                    seeds: Sequence[int], windows: Sequence[tuple[int, int]],
                    command: str, terminal_weight: float = 0.0,
                    max_iter: int = STUDY_MAX_ITER, log=print) -> dict[str, Any]:
    """
    Solve every (road, window, seed) not yet in ``out``; rewrite ``out`` after each solve.

    Parameters
    ----------
    study : dict
        The committed ``study.json`` (plant, pothole fit, MPC settings, passive per seed).
    out : Path
        The JSON to continue and write.
    profile : str
        Vehicle profile of the study.
    roads, seeds : sequence
        Reference roads (``iso8608_C``, ``pothole``) and evaluation seeds of the study.
    windows : sequence of (int, int)
        (window, commit) pairs in samples of ``dt_s``; a window at least the road's length
        solves the whole road at once.
    command : str
        The command line recorded in the JSON (``commands``: every one that added entries).
    terminal_weight : float
        Price on the body velocity left at a window's end ((m/s)^-2 relative to the sum of
        squared accelerations, (m/s^2)^2); the study's is 0.
    max_iter : int
        IPOPT's iteration limit per window; the study's is :data:`STUDY_MAX_ITER`.
    log : callable
        Receives one line per solve.

    Returns
    -------
    dict
        The JSON: ``entries`` (one per solve, ``wall_s`` in s), ``commands``, ``machine``,
        ``plant`` (:func:`plant_record`) and ``study_config``.

    """
    from .cells import clairvoyant_cell, mpc_eval_cell

    data = json.loads(out.read_text()) if out.is_file() else {'entries': []}
    done = {_key(e) for e in data['entries']}
    plant = study_plant(study, profile)
    entry = study['profiles'][profile]
    eval_seeds = study['config']['eval_seeds']
    for road in roads:
        cells = entry['roads'][road]
        mpc = None
        for window, commit in windows:
            for i, seed in enumerate(seeds):
                record = {'profile': profile, 'road': road, 'seed': seed, 'window': window,
                          'commit': commit, 'terminal_weight': terminal_weight,
                          'max_iter': max_iter}
                if _key(record) in done:
                    continue
                cfg = _config(study, seeds, window, commit, max_iter, terminal_weight)
                if mpc is None:  # the solver's start: the causal MPC's currents, as in the study
                    mpc = mpc_eval_cell({'plant': plant}, entry['pothole_fit'], road,
                                        entry['causal_mpc_tuning'], cfg)
                t0 = time.perf_counter()
                cv = clairvoyant_cell({'plant': plant}, entry['pothole_fit'], road, i, mpc, cfg)
                wall = time.perf_counter() - t0
                rms = float(cv['per_seed']['rms_body_accel'][0])
                k = eval_seeds.index(seed)
                passive = float(cells['passive']['per_seed']['rms_body_accel'][k])
                record.update({
                    'rms_body_accel': rms, 'passive_rms_body_accel': passive,
                    'reduction_pct': 100.0 * (1.0 - rms / passive),
                    'causal_mpc_reduction_pct':
                        100.0 * (1.0 - float(mpc['per_seed']['rms_body_accel'][i]) / passive),
                    'study_causal_mpc_rms_body_accel':
                        float(cells['causal_mpc']['per_seed']['rms_body_accel'][k]),
                    'solver': cv['stats'], 'wall_s': wall})
                data['entries'].append(record)
                done.add(_key(record))
                log(f'{road} seed {seed} window {window}/{commit}: '
                    f'{record["reduction_pct"]:+.2f} % in {wall:.0f} s '
                    f'({cv["stats"]["ipopt_failures"]} of {cv["stats"]["windows"]} windows '
                    'without IPOPT success)')
                if command not in data.setdefault('commands', []):
                    data['commands'].append(command)
                data['machine'] = {'python': platform.python_version(),
                                   'processor': platform.processor() or platform.machine()}
                data['plant'] = plant_record(study, profile)
                data['study_config'] = {k: study['config'][k] for k in (
                    'duration_s', 'settle_s', 'dt_s', 'clairvoyant_window',
                    'clairvoyant_commit', 'clairvoyant_tol')}
                out.write_text(json.dumps(data, indent=1) + '\n')
    return data


def _variant(e: dict[str, Any]) -> str:
    """Return '' for the study's solver settings, else what differs (e.g. 'max_iter 1000')."""
    parts = [f"terminal weight {e['terminal_weight']:g}"] if e['terminal_weight'] else []
    if e.get('max_iter', STUDY_MAX_ITER) != STUDY_MAX_ITER:
        parts.append(f"max_iter {e['max_iter']}")
    return ', '.join(parts)


def reproduce_commands(data: dict[str, Any]) -> list[str]:
    """Return commands that recompute every entry of ``data`` into an empty JSON."""
    out = []
    groups: dict[tuple, list] = {}
    for e in data['entries']:
        groups.setdefault((e['profile'], e['terminal_weight'],
                           e.get('max_iter', STUDY_MAX_ITER)), []).append(e)
    for (profile, weight, max_iter), entries in groups.items():
        roads = sorted({e['road'] for e in entries}, key=('iso8608_C', 'pothole').index)
        by_window: dict[tuple, set] = {}
        for e in entries:
            by_window.setdefault((e['window'], e['commit']), set()).add((e['road'], e['seed']))
        # one command per set of (road, seed) solved at the same windows
        sets: dict[frozenset, list] = {}
        for pair, cells in sorted(by_window.items()):
            sets.setdefault(frozenset(cells), []).append(pair)
        for cells, pairs in sets.items():
            for road in roads:
                seeds = sorted(seed for r, seed in cells if r == road)
                if not seeds:
                    continue
                out.append('nice -n 10 python -m mr_suspension_control.study.convergence '
                           f'--profile {profile} --roads {road} --seeds '
                           f"{' '.join(map(str, seeds))} --windows "
                           + ' '.join(f'{w}:{c}' for w, c in pairs)
                           + (f' --terminal-weight {weight:g}' if weight else '')
                           + (f' --max-iter {max_iter}' if max_iter != STUDY_MAX_ITER else ''))
    return out


def _whole(data: dict[str, Any], window: int) -> bool:
    cfg = data.get('study_config', {})
    n = int(round(cfg.get('duration_s', 0.0) / cfg.get('dt_s', 1.0)))
    return bool(n) and window >= n - 1


def _label(data: dict[str, Any], window: int, commit: int) -> str:
    return 'whole road' if _whole(data, window) else f'{window}/{commit}'


def summarise(data: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """
    Per road, with the study's solver settings: seed-mean reduction (%) per window.

    The seeds are those solved both at the study's window and at the longest; a window
    enters the means only if it was solved on all of them (the table has every solve).
    Returns, per road, ``seeds``, ``windows`` ([(window, commit, mean reduction %,
    mean wall s)] by window length), ``step_pt`` (the change between the two longest
    windows, percentage points), ``converged`` (``step_pt`` <= :data:`CONVERGED_PT`),
    ``settles_at`` ((window, commit), the shortest from which on every window is within
    :data:`CONVERGED_PT` of the longest) and ``gap_pt`` (longest window less the study's
    window, percentage points), ``longer_spread_pt`` (largest less smallest mean of the
    windows longer than the study's).
    """
    study_window = data.get('study_config', {}).get('clairvoyant_window')
    out: dict[str, dict[str, Any]] = {}
    main = [e for e in data['entries'] if not _variant(e)]
    roads = sorted({e['road'] for e in main}, key=('iso8608_C', 'pothole').index)
    for road in roads:
        entries = [e for e in main if e['road'] == road]
        longest = max(e['window'] for e in entries)
        seeds = sorted({e['seed'] for e in entries if e['window'] == longest}
                       & {e['seed'] for e in entries if e['window'] == study_window})
        if not seeds:
            seeds = sorted({e['seed'] for e in entries if e['window'] == longest})
        rows = []
        for window, commit in sorted({(e['window'], e['commit']) for e in entries}):
            chosen = [e for e in entries if (e['window'], e['commit']) == (window, commit)
                      and e['seed'] in seeds]
            if len(chosen) == len(seeds):
                rows.append((window, commit, sum(e['reduction_pct'] for e in chosen) / len(seeds),
                             sum(e['wall_s'] for e in chosen) / len(seeds)))
        step = abs(rows[-1][2] - rows[-2][2]) if len(rows) > 1 else None
        base = [r for r in rows if r[0] == study_window]
        settles = None
        for n in range(len(rows) - 1, -1, -1):  # the shortest window from which on all agree
            if abs(rows[n][2] - rows[-1][2]) > CONVERGED_PT:
                break
            settles = rows[n][:2]
        later = [r[2] for r in rows if study_window is not None and r[0] > study_window]
        out[road] = {'seeds': seeds, 'windows': rows, 'step_pt': step,
                     'converged': step is not None and step <= CONVERGED_PT,
                     'settles_at': settles,
                     'gap_pt': rows[-1][2] - base[0][2] if base else None,
                     'longer_spread_pt': max(later) - min(later) if len(later) > 1 else None}
    return out


def plot_convergence(data: dict[str, Any], path: Path) -> None:
    """Draw the reduction against the window length: one line per road and seed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.5, 4.5))
    series: dict[tuple, list] = {}
    for e in data['entries']:
        series.setdefault((e['road'], e['seed'], _variant(e)), []).append(
            (e['window'], e['reduction_pct']))
    colours: dict[tuple, str] = {}
    for (road, seed, variant), points in sorted(series.items()):
        points.sort()
        colour = colours.setdefault((road, seed), f'C{len(colours)}')
        ax.plot([p[0] for p in points], [p[1] for p in points],
                marker='x' if variant else 'o', ls=':' if variant else
                ('-' if road == 'iso8608_C' else '--'), color=colour,
                label=f'{road}, seed {seed}' + (f', {variant}' if variant else ''))
    study_window = data.get('study_config', {}).get('clairvoyant_window')
    if study_window:
        ax.axvline(study_window, color='0.6', lw=0.8, ls=':', label="the study's window")
    ax.set_xscale('log')
    ax.set_xlabel('window (samples of 1 ms; committed: half of it; longest: the whole road)')
    ax.set_ylabel('RMS body accel. reduction vs passive (%)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='center left', bbox_to_anchor=(1.01, 0.5))
    if data['entries']:
        ax.set_title(f"Clairvoyant reference against its window ({data['entries'][0]['profile']})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _reproduction(data: dict[str, Any], study: dict[str, Any]) -> str:
    """Say how closely the solves at the study's window give study.json's own figures."""
    cv_gap, mpc_gap = [], []
    cfg = data['study_config']
    for e in data['entries']:
        cell = study['profiles'].get(e['profile'], {}).get('roads', {}).get(e['road'], {})
        mpc_gap.append(abs(e['passive_rms_body_accel'] * (1 - e['causal_mpc_reduction_pct']
                                                          / 100.0)
                           / e['study_causal_mpc_rms_body_accel'] - 1.0))
        cv = cell.get('clairvoyant')
        if (cv and e['seed'] in cv['seeds'] and not _variant(e)
                and (e['window'], e['commit']) == (cfg['clairvoyant_window'],
                                                   cfg['clairvoyant_commit'])):
            study_rms = cv['per_seed']['rms_body_accel'][cv['seeds'].index(e['seed'])]
            cv_gap.append(abs(e['rms_body_accel'] / study_rms - 1.0))
    text = ("The causal-MPC start gives the study's causal-MPC RMS body acceleration on every "
            f'seed to a relative {max(mpc_gap):.0e}')
    if cv_gap:
        text += (f"; the {len(cv_gap)} solves at the study's window give study.json's "
                 f'clairvoyant figures to a relative {max(cv_gap):.0e}')
    return text + '.'


def _variants(data: dict[str, Any]) -> list[str]:
    """Compare each solve with other solver settings to the same solve at the study's."""
    lines = []
    base = {(e['road'], e['seed'], e['window'], e['commit']): e
            for e in data['entries'] if not _variant(e)}
    for e in data['entries']:
        b = base.get((e['road'], e['seed'], e['window'], e['commit']))
        if not _variant(e) or b is None:
            continue
        lines.append(f"- `{e['road']}` seed {e['seed']}, {_label(data, e['window'], e['commit'])}"
                     f" with {_variant(e)}: {e['reduction_pct']:+.2f} % (IPOPT not successful in "
                     f"{e['solver']['ipopt_failures']} of {e['solver']['windows']} windows), "
                     f"against {b['reduction_pct']:+.2f} % ({b['solver']['ipopt_failures']} of "
                     f"{b['solver']['windows']}) with the study's settings.")
    statuses: dict[str, int] = {}
    for e in data['entries']:
        for k, v in e['solver'].get('ipopt_failure_statuses', {}).items():
            statuses[k] = statuses.get(k, 0) + v
    if statuses:
        lines.append("- IPOPT's return status of the unsuccessful windows, where the solve "
                     'recorded it: ' + ', '.join(f'{k} {v}' for k, v in sorted(statuses.items()))
                     + '.')
    return lines


def report_section(data: dict[str, Any] | None, study: dict[str, Any]) -> list[str]:
    """Return the report's section on the clairvoyant reference's window (Markdown lines)."""
    if not data or not data.get('entries'):
        return []
    summary = summarise(data)
    cfg = data['study_config']
    profile = data['entries'][0]['profile']
    lines = ['## The clairvoyant reference against its window', '']
    if profile not in study['profiles'] or data.get('plant') != plant_record(study, profile):
        lines += [f"**`{FILE}` was computed on another plant than this study's `{profile}` "
                  '(speed, ratio, c0 scale, pothole fit or MPC settings differ): rerun its '
                  'command below before reading it.**', '']
    lines += ["The study's clairvoyant figures come from windows of "
              f"{cfg['clairvoyant_window']} samples committed every "
              f"{cfg['clairvoyant_commit']}. Rerun by the study's own cell on the committed "
              f'plant of `{profile}` with longer windows (commit half the window; the longest '
              'solves the whole road in one window, no commit), from the same causal-MPC '
              'start (`python -m mr_suspension_control.study.convergence`, '
              f'`{FILE}`, figure `figures/clairvoyant_convergence.png`; every entry is '
              'reproduced by ' + ', '.join(f'`{c}`' for c in reproduce_commands(data))
              + '). RMS body acceleration reduction '
              'against passive (%) per seed; IPOPT windows without success / windows; wall '
              'time of the solve (s, on a 2-core machine shared with other work).', '',
              '| road | seed | window/commit | reduction (%) | causal MPC (%) | IPOPT not '
              'successful | wall (s) |', '|---|---|---|---|---|---|---|']
    for e in sorted(data['entries'], key=lambda e: (('iso8608_C', 'pothole').index(e['road']),
                                                    e['seed'], e['window'], _variant(e))):
        s = e['solver']
        variant = _variant(e)
        lines.append(f"| {e['road']} | {e['seed']} | {_label(data, e['window'], e['commit'])}"
                     + (f' ({variant})' if variant else '') + ' | '
                     f"{e['reduction_pct']:+.2f} | {e['causal_mpc_reduction_pct']:+.2f} | "
                     f"{s['ipopt_failures']} of {s['windows']} | {e['wall_s']:.0f} |")
    lines += ['', _reproduction(data, study), '']
    for road, s in summary.items():
        means = ', '.join(f'{_label(data, w, c)} {r:+.2f} %' for w, c, r, _ in s['windows'])
        text = f'- `{road}`, mean over seeds {", ".join(map(str, s["seeds"]))}: {means}. '
        if s['step_pt'] is None:
            text += 'One window length only: no convergence is measured.'
        elif s['converged']:
            text += (f'The figure stops moving from window '
                     f'{_label(data, *s["settles_at"])} on (every longer window within '
                     f'{CONVERGED_PT:g} pt of the longest; the two longest differ by '
                     f'{s["step_pt"]:.2f} pt)')
            if s['gap_pt'] is not None:
                text += (f"; the study's {cfg['clairvoyant_window']}/"
                         f"{cfg['clairvoyant_commit']} figure is "
                         + (f"conservative by {s['gap_pt']:.2f} pt" if s['gap_pt'] > 0 else
                            f"not below it ({s['gap_pt']:+.2f} pt)"))
            text += '.'
        else:
            text += (f'The figure has not stopped moving: the two longest windows differ by '
                     f'{s["step_pt"]:.2f} pt (more than {CONVERGED_PT:g} pt)')
            text += ('' if s['gap_pt'] is None else
                     f"; the longest window found {s['gap_pt']:+.2f} pt more than the study's")
            text += ('' if s['longer_spread_pt'] is None else
                     f"; the windows longer than the study's lie within "
                     f"{s['longer_spread_pt']:.2f} pt of each other")
            text += '.'
        lines.append(text)
    lines += _variants(data)
    gaps = [s['gap_pt'] for s in summary.values() if s['gap_pt'] is not None]
    lines += ['', ("The study's clairvoyant figure is therefore a conservative reference: a "
                   'trajectory found, which a longer window improves by the gap above. '
                   if gaps and min(gaps) > 0 else
                   "The study's clairvoyant figure is a trajectory found; longer windows do not "
                   'improve it on every road (above). ')
              + "Even the whole-road solve is a local optimum of IPOPT on the optimiser's "
              'model (n = 1, branch rate gamma), rerun through the exact plant: it is not a '
              'bound on what a semi-active law could reach.', '',
              '![clairvoyant reference against its window](figures/clairvoyant_convergence.png)',
              '']
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run the convergence measurement, or redraw its figure from the JSON."""
    parser = argparse.ArgumentParser(prog='convergence',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--results', type=Path, default=Path('results'),
                        help='reads RESULTS/study.json, writes RESULTS/' + FILE)
    parser.add_argument('--profile', default='paper_calibrated')
    parser.add_argument('--roads', nargs='+', default=['iso8608_C', 'pothole'])
    parser.add_argument('--seeds', nargs='+', type=int, default=[100, 101])
    parser.add_argument('--windows', nargs='+',
                        default=['600:300', '1200:600', '2400:1200', '11000:11000'],
                        help='window:commit pairs in samples')
    parser.add_argument('--terminal-weight', type=float, default=0.0)
    parser.add_argument('--max-iter', type=int, default=STUDY_MAX_ITER,
                        help="IPOPT's iteration limit per window (the study's: %(default)s)")
    parser.add_argument('--figure-only', action='store_true', help='only redraw the plot')
    args = parser.parse_args(argv)
    out = args.results / FILE
    if args.figure_only:
        data = json.loads(out.read_text())
    else:
        study = json.loads((args.results / 'study.json').read_text())
        windows = [tuple(int(v) for v in w.split(':')) for w in args.windows]
        command = 'nice -n 10 python -m mr_suspension_control.study.convergence ' + \
            ' '.join(argv if argv is not None else sys.argv[1:])
        data = run_convergence(study, out, args.profile, args.roads, args.seeds, windows,
                               command, args.terminal_weight, args.max_iter,
                               log=lambda m: print(m, flush=True))
    plot_convergence(data, args.results / 'figures' / 'clairvoyant_convergence.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
