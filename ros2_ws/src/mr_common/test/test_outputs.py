# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Outputs are never overwritten unasked; a repeating I/O failure is throttled, then ends."""
from mr_common.outputs import check_output_dir, check_output_file, FailureThrottle, OutputExists
import pytest


def test_output_file_refused_when_it_exists(tmp_path):
    target = tmp_path / 'a' / 'run.mcap'
    assert check_output_file(target, overwrite=False) == target  # parent made later
    target.parent.mkdir()
    target.write_bytes(b'earlier run')
    with pytest.raises(OutputExists, match=r'run\.mcap exists; pass --force'):
        check_output_file(target, overwrite=False)
    with pytest.raises(OutputExists, match='overwrite:=true'):
        check_output_file(target, overwrite=False, how='-p overwrite:=true')
    assert check_output_file(target, overwrite=True) == target
    assert target.read_bytes() == b'earlier run'  # a check writes nothing
    with pytest.raises(ValueError, match='is a folder'):
        check_output_file(tmp_path, overwrite=True)
    (tmp_path / 'plain').write_text('x')
    with pytest.raises(ValueError, match='is not a folder'):
        check_output_file(tmp_path / 'plain' / 'out.json', overwrite=True)


def test_output_dir_refuses_only_its_own_products(tmp_path):
    products = ('summary.json', '*/*.mcap')
    assert check_output_dir(tmp_path / 'new', False, products) == tmp_path / 'new'
    (tmp_path / 'notes.txt').write_text('the user keeps this here')
    assert check_output_dir(tmp_path, False, products) == tmp_path
    for law in ('fuzzy', 'passive', 'skyhook', 'ours'):
        (tmp_path / law).mkdir()
        (tmp_path / law / f'{law}.mcap').write_bytes(b'')
    with pytest.raises(OutputExists, match=r'already holds fuzzy/fuzzy\.mcap, ours/ours\.mcap, '
                       r'passive/passive\.mcap and 1 more; pass --force'):
        check_output_dir(tmp_path, False, products)
    assert check_output_dir(tmp_path, True, products) == tmp_path
    with pytest.raises(ValueError, match='is not a folder'):
        check_output_dir(tmp_path / 'notes.txt', True, products)


def test_failure_throttle_reports_once_a_period_then_gives_up():
    now = [0.0]
    throttle = FailureThrottle(period_s=1.0, give_up_s=5.0, clock=lambda: now[0])
    verdicts = []
    for _ in range(40):  # 40 failures in 4 s: one report a second, the rest counted
        verdicts.append(throttle.failed())
        now[0] += 0.1
    assert verdicts.count('report') == 4 and verdicts.count('quiet') == 36
    assert throttle.failures == 40 and throttle.take_suppressed() == 36
    assert throttle.take_suppressed() == 0
    throttle.ok()  # a success ends the run of failures: the give-up clock restarts
    now[0] += 4.9
    assert throttle.failed() == 'report'  # a new run of failures starts here
    now[0] += 0.5
    assert throttle.failed() == 'quiet'
    now[0] += 4.4
    assert throttle.failed() == 'report'  # 4.9 s into the run: still trying
    now[0] += 0.2
    assert throttle.failed() == 'give_up'  # 5.1 s of failures without a success
