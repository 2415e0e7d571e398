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
    """results/report.md is what report.py writes from results/study.json, word for word."""
    import json
    import tempfile

    from mr_suspension_control.study.report import write_report
    results = ROOT / 'results'
    study = json.loads((results / 'study.json').read_text())
    figures = {p.stem: p.name for p in sorted((results / 'figures').glob('*.png'))}
    with tempfile.TemporaryDirectory() as tmp:
        rendered = Path(tmp) / 'report.md'
        write_report(rendered, study, figures)
        assert rendered.read_text() == (results / 'report.md').read_text(), \
            'results/report.md is out of step with study.json: ' \
            'run_study --report-only --out results'
