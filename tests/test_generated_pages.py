# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The generated pages are in step with their JSON, and the README's figures come from them."""
from __future__ import annotations

import importlib.util
from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location('generated_pages',
                                               ROOT / 'scripts' / 'generated_pages.py')
pages = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(pages)

#: A measured figure: a percentage, a time in ms/us, a throughput, a duration in minutes.
FIGURE = re.compile(r'\d[\d.,]*\s?(%|ms\b|us\b|µs\b|k? ?steps/s|minutes?\b|MB\b)')


def test_pages_are_in_step_with_their_json():
    for path, text in pages.expected().items():
        assert path.read_text() == text, \
            f'{path.relative_to(ROOT)} is out of date: python scripts/generated_pages.py --write'


def test_readme_figures_come_only_from_the_generated_block():
    readme = (ROOT / 'README.md').read_text()
    head, _, rest = readme.partition(pages.BEGIN)
    block, _, tail = rest.partition(pages.END)
    assert block, 'README.md has no generated block'
    outside = [m.group(0) for m in FIGURE.finditer(head + tail)]
    assert not outside, f'measured figures in README.md outside the generated block: {outside}'
    assert FIGURE.search(block), 'the generated block carries no figure'
    assert len(readme.splitlines()) < 200


def test_headline_follows_the_study(tmp_path):
    """Changing a figure in study.json changes the block (it is read, not copied)."""
    import json
    study = json.loads(pages.STUDY.read_text())
    cell = study['profiles']['paper_calibrated']['roads']['iso8608_C']['band_skyhook']
    before = pages.headline_block(study)
    cell['reduction_pct']['rms_body_accel'] = 42.0
    after = pages.headline_block(study)
    assert before != after and '+42.0 %' in after


def test_worst_run_is_the_largest_stale_and_the_smallest_rate():
    stale = {'median': 0.002, 'min': 0.001, 'max': 0.009, 'runs': [0.001, 0.002, 0.009],
             'unit': 'fraction'}
    rate = {'median': 999.0, 'min': 900.0, 'max': 1000.0, 'runs': [999.0, 900.0, 1000.0],
            'unit': 'Hz'}
    assert '| **0.9** |' in pages._row('case', 'stale_fraction', stale)
    assert '| **900.0** |' in pages._row('case', 'achieved_rate_hz', rate)


def test_the_study_report_is_study_json_rendered():
    """
    Check that results/report.md is what report.py writes, word for word.

    From results/study.json and results/clairvoyant_convergence.json.
    """
    import json
    import tempfile

    from mr_suspension_control.study.report import write_report
    results = ROOT / 'results'
    study = json.loads((results / 'study.json').read_text())
    convergence = json.loads((results / 'clairvoyant_convergence.json').read_text())
    figures = {p.stem: p.name for p in sorted((results / 'figures').glob('*.png'))}
    with tempfile.TemporaryDirectory() as tmp:
        rendered = Path(tmp) / 'report.md'
        write_report(rendered, study, figures, convergence)
        assert rendered.read_text() == (results / 'report.md').read_text(), \
            'results/report.md is out of step with study.json: ' \
            'run_study --report-only --out results (or write_report as this test does)'


def _perturbed(node, path=''):
    """Every float of a JSON tree moved by a factor 1.5-2.5 and an offset (path-seeded)."""
    import zlib
    if isinstance(node, bool):
        return node
    if isinstance(node, float):
        u = (zlib.crc32(path.encode()) % 1000) / 1000.0
        return node * (1.5 + u) + 0.01 * (1.0 + u)
    if isinstance(node, dict):
        return {k: _perturbed(v, f'{path}/{k}') for k, v in node.items()}
    if isinstance(node, list):
        return [_perturbed(v, f'{path}/{i}') for i, v in enumerate(node)]
    return node


#: A percentage (or percentage points) as the report writes it.
PERCENT = re.compile(r'[-+−]?\d+(?:\.\d+)?(?= ?(?:%|pt\b))')


def _render(study, convergence):
    import tempfile

    from mr_suspension_control.study.report import write_report
    with tempfile.TemporaryDirectory() as tmp:
        rendered = Path(tmp) / 'report.md'
        write_report(rendered, study, {}, convergence)
        return rendered.read_text()


def test_every_report_percentage_comes_from_the_json():
    """
    Move every float of study.json and clairvoyant_convergence.json.

    Every percentage of the report (prose and tables) of magnitude 0.5 or more must move
    with them; one that stays is typed into report.py, not read from the JSON.
    """
    import json

    from mr_suspension_control.study.convergence import plant_record
    results = ROOT / 'results'
    study = json.loads((results / 'study.json').read_text())
    convergence = json.loads((results / 'clairvoyant_convergence.json').read_text())
    moved_study = _perturbed(study)
    # the measurements move; the settings that name a solve (window, weights) stay
    moved_convergence = dict(convergence, entries=[
        dict(e, **_perturbed({k: e[k] for k in ('reduction_pct', 'causal_mpc_reduction_pct',
                                                'wall_s')}, str(n)))
        for n, e in enumerate(convergence['entries'])])
    profile = convergence['entries'][0]['profile']
    moved_convergence['plant'] = plant_record(moved_study, profile)
    before = _render(study, convergence).splitlines()
    after = _render(moved_study, moved_convergence).splitlines()
    assert len(before) == len(after)
    typed = []
    for old, new in zip(before, after):
        a, b = PERCENT.findall(old), PERCENT.findall(new)
        if len(a) != len(b):
            continue  # the line changed its shape: it follows the JSON
        typed += [f'{x} in: {old[:120]}' for x, y in zip(a, b)
                  if x == y and abs(float(x.replace('−', '-'))) >= 0.5]
    assert not typed, f'report percentages that do not follow the JSON: {typed}'
    assert sum(len(PERCENT.findall(line)) for line in before) > 100


def test_a_report_sentence_follows_its_figure():
    """One figure moved in a copy of study.json changes the sentence that quotes it."""
    import json
    results = ROOT / 'results'
    study = json.loads((results / 'study.json').read_text())
    convergence = json.loads((results / 'clairvoyant_convergence.json').read_text())
    cell = study['profiles']['paper_calibrated']['roads']['pothole']['ours']
    before = _render(study, convergence)
    cell['reduction_pct']['rms_body_accel'] = 42.0
    after = _render(study, convergence)
    sentence = next(line for line in after.splitlines() if line.startswith('4. **Ours.**'))
    assert '+42.0 % (fitted pothole' in sentence and '+42.0 % (fitted pothole' not in before


def test_the_convergence_section_follows_its_json():
    """The clairvoyant window table is read from clairvoyant_convergence.json."""
    import json
    results = ROOT / 'results'
    study = json.loads((results / 'study.json').read_text())
    convergence = json.loads((results / 'clairvoyant_convergence.json').read_text())
    convergence['entries'][0]['reduction_pct'] = 42.424242
    assert '| +42.42 |' in _render(study, convergence)
    convergence['plant'] = dict(convergence['plant'], speed_m_per_s=1.0)
    assert 'was computed on another plant' in _render(study, convergence)
