# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""``make bench``'s statistics: the worst run judges a goal, a failed run is kept and fails it."""
from __future__ import annotations

from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'benchmarks'))

import bench_figures as bf  # noqa: E402
import run_all  # noqa: E402


def test_worst_is_the_largest_stale_and_the_smallest_rate():
    stale = bf.stat([0.001, 0.009, 0.002], 'fraction', 'realtime_3proc_1khz_rt.stale_fraction')
    rate = bf.stat([999.0, 900.0, 1000.0], 'Hz', 'realtime_3proc_1khz_rt.achieved_rate_hz')
    share = bf.stat([0.9, 0.7], 'fraction', 'lockstep_3proc_share_of_bare_hops')
    assert stale['worst'] == 0.009 and stale['median'] == 0.002
    assert rate['worst'] == 900.0
    assert share['worst'] == 0.7  # a share of a floor is better when larger
    assert bf.stat([None, float('nan')], 'us')['worst'] is None


def test_a_goal_is_judged_on_the_worst_run_not_the_median():
    figures = {'realtime_3proc_1khz_rt': {
        'stale_fraction': bf.stat([0.001, 0.002, 0.12], 'fraction', 'stale_fraction'),
        'rtt_p99_ms': bf.stat([0.3, 0.4, 0.5], 'ms')}}
    judged = bf.goals(figures)
    assert judged['realtime_3proc_1khz_rt stale <= 0.5 %'] is False  # median 0.2 % would pass
    assert judged['realtime_3proc_1khz_rt RTT p99 <= 0.7 ms'] is True
    assert judged['realtime_inproc_1khz stale <= 1 %'] is None  # not measured: not judged


def test_a_failed_run_fails_its_goal_even_with_good_figures():
    entry = bf.stat([0.001, 0.001], 'fraction', 'stale_fraction', failed_runs=1)
    figures = {'realtime_3proc_1khz_rt': {'stale_fraction': entry}}
    assert bf.goals(figures)['realtime_3proc_1khz_rt stale <= 0.5 %'] is False


def test_cpu_per_step_and_fallback_after_start_are_derived_per_run():
    case = {'cpu_cores': 0.5, 'achieved_rate_hz': 1000.0, 'fallback': 7, 'startup_fallback': 7}
    assert bf.case_value(case, 'cpu_us_per_step') == 500.0
    assert bf.case_value(case, 'fallback_after_start') == 0
    assert bf.case_value({'cpu_cores': None}, 'cpu_us_per_step') is None


def test_case_stat_counts_a_failed_case_and_keeps_its_figures():
    runs = [{'cases': {'rt': {'stale_fraction': 0.001}}},
            {'cases': {'rt': {'stale_fraction': 0.3, 'failed': 'recorder: missing 12'}}},
            {'cases': {}}]
    entry = run_all.case_stat(runs, 'rt', 'stale_fraction', failed_processes=1)
    assert entry['runs'] == [0.001, 0.3] and entry['failed_runs'] == 3


def test_a_failing_benchmark_process_is_recorded_and_the_bench_goes_on(tmp_path):
    stages = run_all.Stages()
    failing = [sys.executable, '-c', 'import sys; print("the ECU went silent"); sys.exit(3)']
    got = stages.run('graph', 0, failing, 77, tmp_path / 'graph_0.log',
                     tmp_path / 'graph_0.json', 60)
    assert got is None
    assert stages.failed == {'graph': 1}
    (failure,) = stages.failures
    assert failure['status'] == 3 and 'the ECU went silent' in failure['reason']
    result = tmp_path / 'ok.json'
    ok = [sys.executable, '-c', f'open({str(result)!r}, "w").write(\'{{"cases": {{}}}}\')']
    assert stages.run('graph', 1, ok, 77, tmp_path / 'ok.log', result, 60) == {'cases': {}}
    assert len(stages.failures) == 1
    figures = run_all.aggregate({name: [] for name in run_all.STAGES}, stages.failed)
    assert figures['realtime_3proc_1khz_rt']['stale_fraction']['failed_runs'] == 1
    figures['failures'] = stages.failures
    assert 'FAILED: graph (repeat 0, status 3)' in bf.table({**figures, 'machine': {
        'cpu_model': '-', 'cpu_cores': 2, 'python': '3', 'platform': '-',
        'load_average_start': []}})


def test_vehicle_goals_take_every_run():
    def run(stale, graph='ok', missing='0'):
        return {'variant': 'composed_all_tcp', 'graph': graph, 'stale_fraction': stale,
                'rtt_p99_ms': 0.5, 'fallback': 3, 'startup_fallback': 3, 'cpu_cores': 0.09,
                'achieved_rate_hz': 1000.0, 'recorder': {'missing': missing}}
    runs = [run(0.001) for _ in range(9)] + [run(0.02)]
    vehicle = run_all.vehicle_figures(runs)
    judged = bf.vehicle_goals(vehicle)
    assert judged['vehicle layout, loaded, options on: worst of 10 stale <= 0.5 %'] is False
    assert judged['vehicle layout: 10 of 10 recordings complete'] is True
    assert judged['vehicle layout: CPU per step <= 100 us'] is True  # 90 us
    assert judged['vehicle layout: no fail-safe fallback after the first command'] is True
    runs[0] = run(0.001, missing='unknown')
    assert bf.vehicle_goals(run_all.vehicle_figures(runs))[
        'vehicle layout: 10 of 10 recordings complete'] is False


def test_recorder_headroom_stops_at_the_first_loss_and_counts_what_a_short_source_proved():
    import bench_recorder_headroom as hr

    def run(rate, whole=True, achieved=None):
        achieved = 0.999 * rate if achieved is None else achieved  # pacing noise
        return {'rate_hz': rate, 'whole': whole, 'achieved_rate_hz': achieved,
                'source_limited': achieved < 0.98 * rate}
    runs = [run(1000), run(3000), run(3000), run(6000, achieved=4200), run(9000, whole=False),
            run(12000)]
    assert hr.headroom(runs) == 4.2  # the source reached 4200 of 6000; 9000 lost messages
    runs[2] = run(3000, whole=False)  # the worst run of a rate decides
    assert hr.headroom(runs) == 1.0
    assert hr.headroom([run(1000, whole=False)]) == 0.0
    headroom = {h: {'headroom_x_loop': bf.stat([h], 'x', 'headroom_x_loop')}
                for h in (1.0, 3.0)}
    name = "recorder headroom >= 3 x the loop's rate, one core kept busy"
    assert bf.goals({'recorder_headroom': headroom[1.0]})[name] is False
    assert bf.goals({'recorder_headroom': headroom[3.0]})[name] is True
    failed = {'headroom_x_loop': bf.stat([], 'x', 'headroom_x_loop', failed_runs=1)}
    assert bf.goals({'recorder_headroom': failed})[name] is False


def test_the_soak_goal_is_nothing_missing():
    soak = {'rss': {'plant_node': {'growth_MB': 1.0}},
            'recorder': {'received': '10', 'written': '10', 'missing': '0'}}
    assert bf.soak_goals(soak)['soak: nothing missing'] is True
    soak['recorder']['missing'] = 'unknown'
    assert bf.soak_goals(soak)['soak: nothing missing'] is False


def test_a_stall_is_explained_by_the_samples_around_it():
    import sched_probe

    probe = sched_probe.SchedProbe()
    probe.labels = {1: 'mrsus_container/main', 2: 'burner 9/main'}
    ms = 1_000_000
    # (start, end, {tid: (pid, run ns, wait ns)}, steal ms): the loop waits 8 ms while
    # the burner runs, from 10 ms to 20 ms
    probe.samples.extend([
        (0, 1 * ms, {1: (1, 0, 0), 2: (9, 0, 0)}, 100.0),
        (10 * ms, 11 * ms, {1: (1, 2 * ms, 0), 2: (9, 8 * ms, 0)}, 100.0),
        (20 * ms, 21 * ms, {1: (1, 3 * ms, 8 * ms), 2: (9, 17 * ms, 0)}, 110.0),
        (30 * ms, 31 * ms, {1: (1, 9 * ms, 8 * ms), 2: (9, 20 * ms, 0)}, 110.0)])
    cause = sched_probe.stall_cause(probe, 12 * ms, 19 * ms)
    assert cause['window_ms'] == 11.0  # from the start of the sample read before to the end
    assert cause['ran_ms'] == {'burner 9/main': 9.0, 'mrsus_container/main': 1.0}
    assert cause['waited_ms'] == {'mrsus_container/main': 8.0}
    assert cause['steal_ms'] == 10.0
    assert 'waited for a CPU: mrsus_container/main 8.0' in cause['cause']
    assert sched_probe.stall_cause(probe, 25 * ms, 40 * ms) == {'cause': 'not sampled'}


def test_the_vehicle_figures_keep_the_worst_runs_longest_stall():
    def run(stale, cause):
        return {'variant': 'composed_all_tcp', 'graph': 'ok', 'stale_fraction': stale,
                'rtt_p99_ms': 0.5, 'fallback': 0, 'startup_fallback': 0, 'cpu_cores': 0.5,
                'achieved_rate_hz': 1000.0, 'step_gap_max_ms': 3.0, 'repeat': 0,
                'longest_stall': {'ms': 3.0, 'at_s': 1.0, 'cause': cause}}
    vehicle = run_all.vehicle_figures([run(0.001, 'a'), run(0.03, 'b'), run(0.002, 'c')])
    assert vehicle['composed']['worst_run_longest_stall']['cause'] == 'b'
    assert vehicle['composed']['step_gap_max_ms']['worst'] == 3.0
    assert 'longest stall' in bf.table({'machine': {'cpu_model': '', 'cpu_cores': 2,
                                                    'python': '', 'platform': '',
                                                    'load_average_start': []},
                                        'vehicle_1khz_loaded_rt': vehicle})
