# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The one-page ``report.md`` of ``calibrate_damper`` and its check figure.

:func:`write_report` reads the stages' JSON reports (identification, validation, inverse,
tuning, check) and writes ``DIR/.work/report.md``: what was done, the figures that say
whether the profile is usable (held-out NRMSE, the inverse's force tracking per road class
against the 3 % goal, the check's reductions against passive) and the command that
reproduces it. The figures it links are the stages' PNGs, copied into ``reports/``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ['write_report', 'plot_check', 'FORCE_TRACKING_GOAL']

#: The inverse's force-tracking goal on every road class (RMS error / RMS request).
FORCE_TRACKING_GOAL = 0.03
_CHECK_KEYS = (('rms_body_accel_m_per_s2', 'RMS body acceleration', 'm/s^2', 1.0),
               ('rms_deflection_m', 'RMS suspension deflection', 'mm', 1e3),
               ('rms_tire_load_N', 'RMS dynamic tyre load', 'N', 1.0))


def _load(path: Path) -> dict:
    return json.loads(path.read_text())


def plot_check(figures: dict[str, dict[str, float]], path: Path) -> None:
    """Bar chart of the check's three RMS figures per law (matplotlib, Agg)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.2))
    laws = list(figures)
    for ax, (key, label, unit, scale) in zip(axes, _CHECK_KEYS):
        ax.bar(laws, [figures[law][key] * scale for law in laws], color=['0.6', 'C0', 'C2'])
        ax.set_title(label, fontsize=9)
        ax.set_ylabel(unit)
        ax.tick_params(axis='x', labelsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _pct(value: float | None) -> str:
    return 'n/a' if value is None else f'{100.0 * value:.2f} %'


def write_report(out: Path, identify: Path, validate: Path, inverse: Path, tune: Path,
                 check: Path, record: Path, record_sha: str, stages: dict[str, str],
                 timings: dict[str, float], wall_s: float, budget: Any) -> dict:
    """
    Write ``out/.work/report.md`` from the stages' outputs; return its figures as a dict.

    Parameters
    ----------
    out : Path
        The profile folder.
    identify, validate, inverse, tune, check : Path
        The stages' output folders.
    record : Path
        The record.
    record_sha : str
        Its SHA-256.
    stages, timings : dict
        What each stage did this run (ran / skipped) and its wall time (s).
    wall_s : float
        Wall time of this run so far (s).
    budget : Budget
        The budget the stages ran with.

    """
    ident = _load(identify / 'damper_report.json')
    val = _load(validate / 'validate.json')
    inv = _load(inverse / 'report.json')
    tun = _load(tune / 'tune.json')
    chk = _load(check / 'check.json')
    by_class = inv['elman']['force_tracking_relative_by_class']
    laws = chk['laws']
    recommended = tun['law']
    quick = ' --quick' if budget.epochs < 250 else ''
    command = f'calibrate_damper --record {record} --out {out}{quick}'
    figures = {
        'family': ident['model'], 'command': ident['command'],
        'command_max': ident['command_max'],
        'heldout_nrmse': ident['holdout']['nrmse_rms'],
        'validate_nrmse': val['holdout']['nrmse_rms'],
        'inverse_force_tracking_relative_by_class': by_class,
        'inverse_meets_goal_every_class': all(v <= FORCE_TRACKING_GOAL
                                              for v in by_class.values()),
        'recommended_law': recommended, 'gains': tun['gains'],
        'check': {law: {k: entry[k] for k, *_ in _CHECK_KEYS} for law, entry in laws.items()},
        'check_reduction_vs_passive_pct': {law: entry['reduction_vs_passive_pct']
                                           for law, entry in laws.items()},
    }
    rec, sky, pas = laws[recommended], laws['skyhook'], laws['passive']
    beats = (rec['rms_body_accel_m_per_s2'] < min(sky['rms_body_accel_m_per_s2'],
                                                  pas['rms_body_accel_m_per_s2'])
             and rec['rms_deflection_m'] <= pas['rms_deflection_m']
             and rec['rms_tire_load_N'] <= pas['rms_tire_load_N'])
    figures['recommended_beats_passive_and_skyhook'] = bool(beats)
    lines = [
        f'# Damper profile from `{record.name}`', '',
        f'`{command}` (record SHA-256 `{record_sha[:16]}...`); {wall_s:.0f} s this run '
        f'({", ".join(f"{k} {v} {timings.get(k, 0):.0f} s" for k, v in stages.items())}). '
        f'Run it: `run_graph --profile {out} --laws passive,skyhook,{recommended}`.', '',
        '## Damper', '',
        f'Family **{ident["model"]}**, command {ident["command"]} up to '
        f'{ident["command_max"]:g}; held-out NRMSE (last 30 %) '
        f'**{_pct(figures["heldout_nrmse"])}**'
        f' ({_pct(ident["holdout"]["with_screened"]["nrmse_rms"])} with the '
        f'{ident["holdout"]["screened_samples"]} screened samples); on the whole record '
        f'(validate_damper) {_pct(figures["validate_nrmse"])}.', '',
        "## Inverse (Elman, trained on this damper's plant)", '',
        'Force tracking, RMS error / RMS request, per ISO 8608 class (goal '
        f'{100 * FORCE_TRACKING_GOAL:.0f} %):', '',
        '| class | ' + ' | '.join(by_class) + ' |',
        '|---|' + '---|' * len(by_class),
        '| Elman | ' + ' | '.join(_pct(v) for v in by_class.values()) + ' |', '',
        f'{inv["epochs"]} epochs, recipe {inv["dataset"]["recipe"]}, '
        f'{inv["dataset"]["train_samples"]} training samples; '
        + ('every class meets the goal.' if figures['inverse_meets_goal_every_class']
           else '**not every class meets the goal**.'),
        '', f'## Tuned {recommended}', '',
        ', '.join(f'`{k}` = {v:.6g}' for k, v in tun['gains'].items())
        + f' ({tun["wolves"]} wolves x {tun["iterations"]} iterations, deflection and tyre '
        "load held to passive's).", '',
        '## Check (fused loop, the inverse in the loop)', '',
        f'Class C, {chk["speed_m_per_s"]:g} m/s, installation ratio '
        f'{chk["installation_ratio"]:g}, seeds {chk["seeds"][0]}-{chk["seeds"][-1]}, '
        f'{chk["duration_s"]:g} s each:', '',
        '| law | ' + ' | '.join(f'{label} ({unit})' for _, label, unit, _ in _CHECK_KEYS)
        + ' |', '|---|---|---|---|']
    for law, entry in laws.items():
        red = entry['reduction_vs_passive_pct']
        lines.append(f'| {law} | ' + ' | '.join(
            f'{entry[k] * scale:.4g} ({red[k]:+.1f} %)' for k, _, _, scale in _CHECK_KEYS)
            + ' |')
    lines += ['', f'{recommended} '
              + ('beats passive and skyhook on body acceleration with deflection and tyre load '
                 'no worse than passive.' if beats else
                 '**does not** beat passive and skyhook on body acceleration with deflection '
                 'and tyre load no worse than passive.'), '']
    pictures = sorted(p for d in (identify, inverse, check) for p in d.rglob('*.png'))
    if pictures:
        lines += ['## Figures', '']
        for p in pictures:
            name = p.relative_to(p.parents[1] if p.parent.name == 'plots' else p.parent)
            name = name.as_posix().replace('/', '_')
            lines.append(f'![{name}](reports/{name})')
        lines.append('')
    (out / '.work' / 'report.md').write_text('\n'.join(lines))
    return {'command': command, 'figures': figures, 'stages': stages, 'wall_s': wall_s,
            'timings_s': timings}
