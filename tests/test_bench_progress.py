# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""``make bench`` (benchmarks/run_all.py) shows a stage per case, how far and the time left."""
from pathlib import Path
import re
import sys

from mr_common.testing import run_on_terminal

RUN_ALL = Path(__file__).resolve().parents[1] / 'benchmarks' / 'run_all.py'
#: The cheapest case alone (the inverse model's run time, about 5 s a run with --quick).
_TINY = ['--skip', 'graph,live,dds_hop,gwo,full_vehicle,vehicle,headroom,soak']


def test_run_all_shows_each_case_with_the_time_left_and_no_progress_silences_it(tmp_path):
    shown = run_on_terminal([sys.executable, str(RUN_ALL), '--quick', '--repeats', '2', '--out',
                             str(tmp_path / 'a')] + _TINY, timeout_s=600)
    for repeat in (1, 2):
        assert f'run_all: [{repeat}/2] inverse-model run time:' in shown, shown
    # After the first of two cases tqdm knows the time left: '1/2 [00:05<00:05'.
    assert re.search(r'1/2 \[\d\d:\d\d<\d\d:\d\d', shown), shown
    assert '2/2' in shown and 'run_all: wrote' in shown
    quiet = run_on_terminal([sys.executable, str(RUN_ALL), '--quick', '--no-progress', '--out',
                             str(tmp_path / 'b')] + _TINY, timeout_s=600)
    assert 'run_all: [' not in quiet and 'run_all: benchmarks' not in quiet, quiet
    assert 'run_all: wrote' in quiet and (tmp_path / 'b' / 'bench.json').is_file()
