"""Realtime graph at 1 kHz in one process: the loop lives, commands arrive, counters add up.

No timing thresholds (the machine is shared); only that every step happened,
commands answered the samples and every count matches another.
"""
from mr_suspension_control.graph import GraphConfig, run_in_process
from test_graph_support import make_inverse, ros_env  # noqa: F401 - fixture


def test_realtime_loop_at_1khz_counts_add_up(tmp_path, ros_env):  # noqa: F811
    path = tmp_path / 'rt.mcap'
    cfg = GraphConfig(law='fuzzy', mode='realtime', loop_rate_hz=1000.0, duration_s=1.5,
                      record=str(path), settle_s=0.0, command_timeout_ms=50.0)
    nodes = []
    result = run_in_process(cfg, inverse=make_inverse(), timeout_s=60, nodes_out=nodes)
    plant = result.plant
    n_steps = 1500
    assert plant['complete'] is True
    assert plant['steps'] == n_steps
    # Commands arrived and answered samples: round trips were measured.
    assert plant['commands'] > n_steps // 2
    assert plant['rtt_p50_ms'] > 0 and plant['rtt_p99_ms'] >= plant['rtt_p50_ms']
    assert plant['achieved_rate_hz'] > 0
    # Stale steps are a subset of the steps, fallbacks a subset of the stale ones.
    assert 0 <= plant['fallback'] <= plant['stale'] <= plant['steps']
    assert plant['stale_fraction'] == plant['stale'] / plant['steps']
    assert plant['dropped'] == 0
    # The chain: every sample reached the controller, every request the inverse, every
    # current the plant (reliable QoS, one process: nothing lost).
    published = result.published
    samples = n_steps + 1
    for topic in ('/body/velocity', '/damper/state', '/body/acceleration',
                  '/wheel/dynamic_load'):
        assert published[topic] == samples
    assert result.controller['answered'] == samples
    assert result.controller['dropped'] == 0
    assert result.inverse['answered'] == published['/damper/force_request'] == samples
    assert plant['commands'] == published['/damper/current_command'] == samples
    # Realtime publishes no /clock.
    assert published.get('/clock', 0) == 0
    # The recorder got and wrote everything that was published.
    rec = result.recorder
    assert rec['received'] == rec['written'] == sum(published.values())
    for topic, count in published.items():
        assert rec[f'received:{topic}'] == count, topic
