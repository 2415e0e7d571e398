# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Realtime graph at 1 kHz in one process: the loop lives, commands arrive, counters add up.

No timing thresholds (the machine is shared); only that every step happened,
commands answered the samples and every count matches another.
"""
from graph_support import ros_env, weights  # noqa: F401 - fixtures
from mr_suspension_control.graph.in_process import GraphConfig, run_in_process


def test_realtime_loop_at_1khz_counts_add_up(tmp_path, ros_env, weights):  # noqa: F811
    path = tmp_path / 'rt.mcap'
    cfg = GraphConfig(law='fuzzy', mode='realtime', loop_rate_hz=1000.0, duration_s=1.5,
                      record=str(path), settle_s=0.0, command_timeout_ms=50.0,
                      weights=weights or None)
    nodes = []
    result = run_in_process(cfg, timeout_s=60, nodes_out=nodes)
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
    # n_steps + 1 samples, plus sample 0 republished until the loop first answered it.
    samples = n_steps + 1 + plant['warmup_samples']
    assert 0 <= plant['warmup_samples'] < 2000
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


def test_watchdog_falls_back_to_the_failsafe_current(ros_env):  # noqa: F811
    """
    No controller: both modes step on the fail-safe current and never hang.

    Realtime steps every tick on the fail-safe current; lockstep resends the state once,
    then steps on the fail-safe current, so it never hangs.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from mr_damper_plant.nodes.plant_node import PlantNode

    for mode, extra in (('realtime', [Parameter('duration_s', value=0.2)]),
                        ('lockstep', [Parameter('duration_s', value=0.01),
                                      Parameter('lockstep_timeout_ms', value=2.0)])):
        ctx = Context()
        rclpy.init(context=ctx)
        executor = EventsExecutor(context=ctx)
        plant = PlantNode(context=ctx, parameter_overrides=[
            Parameter('mode', value=mode), Parameter('min_subscribers', value=0),
            Parameter('settle_s', value=0.0), Parameter('failsafe_current_A', value=0.25),
            *extra])
        try:
            executor.add_node(plant)
            while not plant.done.done():
                executor.spin_until_future_complete(plant.done, timeout_sec=0.2)
            s = plant.stats
            assert s.steps == plant.n_steps
            assert plant.car.state[5, 0] == 0.25  # the current in effect is the fail-safe one
            if mode == 'realtime':
                assert s.fallback == s.stale == s.steps
            else:
                assert s.fallback == s.steps + 1  # every sample, the last one too
                assert s.resent == s.steps + 1
            assert plant.report()['complete'] is True
        finally:
            plant.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown(context=ctx)
