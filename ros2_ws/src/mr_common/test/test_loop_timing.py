# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free loop scheduler: hold, watchdog, stale and late accounting, lockstep gate."""
import math
import sys

from mr_common import loop_timing as lt
import numpy as np
import pytest

MS = 1_000_000


def test_loop_timing_imports_no_ros():
    import subprocess
    code = ('import sys, mr_common.loop_timing; '
            "assert not any(m.startswith('rclpy') for m in sys.modules), 'rclpy imported'")
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_realtime_hold_fresh_stale_and_watchdog():
    stats = lt.LoopStats(16)
    hold = lt.RealtimeHold(stats, timeout_ns=20 * MS, failsafe_current=0.1)
    # No command yet: fail-safe, counted as fallback and stale.
    hold.sample_sent(1000, 0)
    assert hold.current_for_step(1 * MS) == 0.1
    assert (stats.fallback, stats.stale) == (1, 1)
    # The answer to the last sample: fresh, applied, round trip measured.
    hold.sample_sent(2000, 1 * MS)
    assert hold.offer(2000, 0.7, 1 * MS + 300_000)
    assert hold.current_for_step(2 * MS) == 0.7
    assert (stats.fallback, stats.stale, stats.n_rtt) == (1, 1, 1)
    assert stats.rtt_ns[0] == 300_000
    # A new sample went out but its answer is missing: the old command is held, stale.
    hold.sample_sent(3000, 2 * MS)
    assert hold.current_for_step(3 * MS) == 0.7
    assert stats.stale == 2 and stats.fallback == 1
    # An answer older than the one held, and one for an unknown sample, are late.
    assert not hold.offer(1000, 0.9, 3 * MS)
    assert not hold.offer(999_999, 0.9, 3 * MS)
    assert stats.late == 2 and hold.current == 0.7
    # The watchdog: no valid command for longer than the timeout.
    assert hold.current_for_step(2 * MS + 300_000 + 21 * MS) == 0.1
    assert stats.fallback == 2 and stats.stale == 3


def test_realtime_stamps_strictly_increase_and_memory_is_bounded():
    hold = lt.RealtimeHold(lt.LoopStats(4), timeout_ns=MS, failsafe_current=0.0, memory=3)
    stamps = []
    for clock in (5, 5, 4, 9):
        stamp = hold.next_stamp(clock)
        hold.sample_sent(stamp, 0)
        stamps.append(stamp)
    assert stamps == [5, 6, 7, 9]
    assert not hold.offer(5, 0.5, 1)  # forgotten (memory 3): late, not applied
    assert hold.offer(7, 0.5, 1)


def test_lockstep_gate_answer_resend_and_fallback():
    stats = lt.LoopStats(8)
    gate = lt.LockstepGate(stats, timeout_ns=10 * MS, failsafe_current=0.2)
    gate.sample_sent(0, 0)
    assert gate.poll(1 * MS) is None
    assert not gate.offer(5, 2 * MS)          # answers another sample: late
    assert gate.offer(0, 2 * MS)              # the awaited answer
    assert not gate.offer(0, 3 * MS)          # a duplicate after stepping: late
    assert stats.late == 2 and stats.rtt_ns[0] == 2 * MS
    gate.sample_sent(1, 10 * MS)
    assert gate.poll(14 * MS) is None
    assert gate.poll(15 * MS) == lt.RESEND
    assert gate.poll(16 * MS) is None         # resent once only
    assert gate.poll(20 * MS) == lt.FALLBACK
    assert gate.poll(30 * MS) is None         # nothing awaited any more
    assert (stats.resent, stats.fallback, stats.stale) == (1, 1, 1)


def test_stats_report():
    stats = lt.LoopStats(4)
    stats.first_tick_ns = 0
    for k in range(1, 6):
        stats.stepped(k * MS)
        stats.add_rtt(k * 100_000)
    report = stats.as_dict()
    assert report['steps'] == 5 and report['achieved_rate_hz'] == pytest.approx(1000.0)
    # Every round trip counts (the fifth too), whatever the one-by-one capacity of 4.
    assert report['rtt_max_ms'] == pytest.approx(0.5)
    assert stats.n_rtt == 5 and list(stats.rtt_ns) == [100_000, 200_000, 300_000, 400_000]
    assert report['stale_fraction'] == 0.0


def test_rtt_percentiles_in_fixed_memory_match_numpy():
    """A million round trips: the histogram's percentiles within 0.1 % above the exact ones."""
    rng = np.random.default_rng(3)
    rtt = np.concatenate([rng.lognormal(np.log(3e5), 0.4, 1_000_000).astype(np.int64),
                          [500, 2_000_000_000]])  # below the first bin, a 2 s outlier
    stats = lt.LoopStats(10 ** 7)
    size = stats.rtt_ns.nbytes + memoryview(stats._rtt_hist).nbytes
    for ns in rtt:
        stats.add_rtt(int(ns))
    assert stats.rtt_ns.size == lt.RTT_KEPT and size < 200_000  # not 8 bytes per sample
    ordered = np.sort(rtt)
    for q in (1, 50, 90, 99, 99.9):
        exact = float(ordered[int(np.ceil(q / 100 * rtt.size)) - 1])  # nearest rank
        got = stats.rtt_percentile_ns(q)
        assert exact <= got <= exact * 1.001 + 1, (q, exact, got)
    assert stats.rtt_percentile_ns(100) == 2_000_000_000 == stats.as_dict()['rtt_max_ms'] * 1e6
    assert math.isnan(lt.LoopStats(4).rtt_percentile_ns(50))


def test_health_levels_per_period():
    stats = lt.LoopStats(4)
    health = lt.LoopHealth()
    hold = lt.RealtimeHold(stats, timeout_ns=MS, failsafe_current=0.0)
    hold.sample_sent(1, 0)
    hold.current_for_step(0)          # before any command: a start-up fallback
    stats.stepped(0)
    assert stats.startup_fallback == 1 and stats.fallback == 1
    assert health.update(stats) == lt.OK   # the start does not make the loop unhealthy
    stats.commands = 1                 # then the first command comes (none ever: ERROR)
    for _ in range(98):
        stats.stepped(0)
    stats.stale += 2                   # 2 % stale in this period
    assert health.update(stats) == lt.WARN
    for _ in range(100):
        stats.stepped(0)
    stats.stale += 11                  # 11 %
    assert health.update(stats) == lt.ERROR
    for _ in range(100):
        stats.stepped(0)
    assert health.update(stats) == lt.OK and health.worst == lt.ERROR
    stats.fallback += 1                # a watchdog fallback after the start
    stats.stepped(0)
    assert health.update(stats) == lt.ERROR


def test_startup_gate_settles_restarts_and_gives_up():
    gate = lt.StartupGate(settle_ns=10 * MS, timeout_ns=100 * MS, now_ns=0)
    assert gate.poll(False, 50 * MS) is None
    assert gate.poll(True, 60 * MS) is None            # matched: the settle time begins
    assert gate.poll(False, 65 * MS) is None           # a match that breaks restarts it
    assert gate.poll(True, 66 * MS) is None
    assert gate.poll(True, 76 * MS) == lt.START
    assert gate.poll(False, 101 * MS) == lt.GIVE_UP
    gate.restart(200 * MS)                             # a lifecycle node activated anew
    assert gate.poll(False, 250 * MS) is None and gate.poll(False, 301 * MS) == lt.GIVE_UP


def test_rate_limit_holds_the_mean_rate_whatever_comes():
    limit = lt.RateLimit(period_ns=MS, burst=8)
    admitted = sum(limit.admit(0) for _ in range(100))  # a flood at one instant
    assert admitted == 8 and limit.refused == 92
    # 10 000 events 0.1 ms apart (ten times the rate) over 1 s: about 1000 pass
    admitted = sum(limit.admit(MS + i * MS // 10) for i in range(10_000))
    assert 995 <= admitted <= 1009
    # events at the rate itself, with jitter: none refused
    limit = lt.RateLimit(period_ns=int(0.95 * MS), burst=8)
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.5, 1.5, 5000) * MS).astype(np.int64)
    assert all(limit.admit(int(t)) for t in times)


def test_the_longest_stall_and_the_worst_round_trip_are_placed_in_the_run():
    stats = lt.LoopStats()
    stats.started(5 * MS)
    for t_ms in (6, 7, 8, 12, 13):  # a 4 ms stall ending at 12 ms
        stats.stepped(t_ms * MS)
    stats.add_rtt(300_000, 7 * MS)
    stats.add_rtt(2_000_000, 12 * MS)
    stats.add_rtt(500_000, 13 * MS)
    d = stats.as_dict()
    assert d['step_gap_max_ms'] == 4.0 and d['step_gap_max_at_s'] == 7e-3
    assert d['rtt_max_ms'] == 2.0 and d['rtt_max_at_s'] == 7e-3
    empty = lt.LoopStats().as_dict()
    assert all(math.isnan(empty[k]) for k in ('step_gap_max_ms', 'step_gap_max_at_s',
                                              'rtt_max_at_s'))
