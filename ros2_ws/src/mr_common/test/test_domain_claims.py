# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Concurrent test sessions never share a ROS domain id; a dead session's ids are free."""
import subprocess
import sys

from mr_common import testing

_CLAIM = ('import sys, time; from mr_common import testing; '
          'print(*testing.claim_domains(range(200, 210), 3), flush=True); time.sleep(60)')


def _claimer():
    proc = subprocess.Popen([sys.executable, '-c', _CLAIM], stdout=subprocess.PIPE, text=True)
    return proc, [int(d) for d in proc.stdout.readline().split()]


def test_live_sessions_get_disjoint_ids_and_a_killed_ones_are_free_again():
    first, ids_a = _claimer()
    second, ids_b = _claimer()
    try:
        assert ids_a == [200, 201, 202] and ids_b == [203, 204, 205]
        mine = testing.claim_domains(range(200, 210), 3)
        assert mine == [206, 207, 208]
        # An id this process holds is not handed out twice, even to itself.
        assert testing.claim_domains(range(200, 210), 1) == [209]
        first.kill()
        first.wait(timeout=30)
        third, ids_c = _claimer()
        third.kill()
        third.wait(timeout=30)
        assert ids_c == [200, 201, 202]
    finally:
        for proc in (first, second):
            proc.kill()
            proc.wait(timeout=30)


def test_an_exhausted_pool_still_answers_with_ids_of_the_pool():
    held = testing.claim_domains(range(220, 222), 2)
    assert held == [220, 221]
    again = testing.claim_domains(range(220, 222), 2)
    assert sorted(again) == [220, 221]
