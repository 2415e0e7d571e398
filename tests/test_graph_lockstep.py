# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Lockstep graph in one process == the offline closed loop, figure for figure.

The plant, controller, inverse and recorder nodes run in one rclpy context on
one EventsExecutor, talking over the intra-process bus (and, once, through DDS
only); the RMS figures are computed from the MCAP the recorder wrote and
compared with simulate_closed_loop on the same road and seed.
"""
import time

from graph_support import make_inverse, ros_env, weights  # noqa: F401 - fixtures
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_quarter_car
from mr_damper_plant.roads import make_road
from mr_suspension_control.graph.in_process import GraphConfig, run_in_process
from mr_suspension_control.laws.registry import make_controller
from mr_suspension_control.recording.mcap_run import load_run
from mr_suspension_control.sim.closed_loop import simulate_closed_loop
import numpy as np
import pytest

DURATION_S = 1.0
SPEED = 16.0
RATIO = 0.63
SEED = 3


@pytest.mark.parametrize('law,intra_process', [('passive', True), ('skyhook', True),
                                               ('fuzzy', True), ('fuzzy', False)])
def test_lockstep_graph_equals_offline_simulation(law, intra_process, tmp_path,
                                                  ros_env, weights):  # noqa: F811
    path = tmp_path / f'{law}.mcap'
    cfg = GraphConfig(law=law, mode='lockstep', duration_s=DURATION_S, speed_m_per_s=SPEED,
                      installation_ratio=RATIO, seed=SEED, record=str(path), settle_s=0.0,
                      weights=weights or None, intra_process=intra_process)
    result = run_in_process(cfg, timeout_s=90)  # the inverse node loads the weights itself
    if intra_process:  # every loop message went on the bus: nothing listened from outside
        topics = result.intra_process['topics']
        assert topics['/damper/current_command']['local'] == result.plant['commands']
        assert all(v['middleware'] == 0 for v in topics.values()), topics
    else:
        assert result.intra_process is None

    n_samples = int(round(DURATION_S * 1000)) + 1
    assert result.plant['steps'] == n_samples - 1
    assert result.plant['fallback'] == 0 and result.plant['stale'] == 0
    assert result.plant['dropped'] == 0 and result.plant['late'] == 0
    assert result.recorder['received'] == result.recorder['written']
    assert result.recorder['missing'] == 0

    run = load_run(path)
    assert run.stamp_ns.size == n_samples
    assert np.all(np.diff(run.stamp_ns) == 1_000_000)

    # The offline reference, with the same law and gains the node used.
    damper = BoucWenDamper()
    controller = _same_controller(law, damper)
    road = make_road('iso8608_C', SPEED, DURATION_S, 1e-3, SEED)
    car = load_quarter_car(installation_ratio=RATIO)
    offline = simulate_closed_loop(controller, road, car, damper,
                                   inverse=make_inverse(weights) if law == 'fuzzy' else None)
    ref = offline.metrics()
    got = run.metrics()
    for key, want in (('rms_body_accel', ref.rms_body_accel), ('rms_deflection',
                                                               ref.rms_deflection),
                      ('rms_tire_load', ref.rms_tire_load)):
        want = float(np.squeeze(want))
        assert got[key] == pytest.approx(want, rel=1e-9, abs=0), (key, got[key], want)
    # Sample by sample, too: the same currents and the same accelerations.
    np.testing.assert_allclose(run.current, offline.current[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.body_acceleration, offline.body_acceleration[0], rtol=1e-12,
                               atol=1e-12)


def _same_controller(law, damper):
    """Return the law with the gains the controller node reports it used (tuned file or paper)."""
    from mr_suspension_control.laws.gains import tuned_defaults
    d = tuned_defaults()
    if law == 'skyhook':
        return make_controller('skyhook', damper, on_current_A=d.gain('skyhook', 'on_current_A'))
    if law == 'fuzzy':
        return make_controller('fuzzy', damper, **{k: d.gain('fuzzy', k) for k in (
            'k_a', 'k_v', 'k_u', 'skyhook_damping_N_s_per_m')})
    return make_controller(law, damper)


def test_restarted_plant_resets_controller_and_inverse(ros_env, weights):  # noqa: F811
    """
    A second plant run (stamps start again at 0) gets the very same answers as the first.

    The Elman context and the law were reset, not carried over.
    """
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from mr_common import topics as t
    from mr_damper_plant.nodes.plant_node import PlantNode
    from mr_inverse_model.inverse_node import InverseNode
    from mr_suspension_control.nodes.controller_node import ControllerNode

    ctx = Context()
    rclpy.init(context=ctx)
    executor = EventsExecutor(context=ctx)
    nodes = []
    try:
        controller = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('law', value='fuzzy')])
        inverse = InverseNode(context=ctx, parameter_overrides=[
            Parameter('weights', value=weights)])
        spy = rclpy.create_node('spy', context=ctx)
        currents = []
        spy.create_subscription(Vector3Stamped, t.CURRENT_COMMAND,
                                lambda m: currents.append(m.vector.x), t.record_qos())
        nodes += [controller, inverse, spy]
        for node in nodes:
            executor.add_node(node)
        runs = []
        for _ in range(2):
            currents.clear()
            plant = PlantNode(context=ctx, parameter_overrides=[
                Parameter('mode', value='lockstep'), Parameter('duration_s', value=0.3),
                Parameter('min_subscribers', value=2), Parameter('settle_s', value=0.0)])
            executor.add_node(plant)
            while not plant.done.done():
                executor.spin_until_future_complete(plant.done, timeout_sec=0.2)
            assert plant.stats.steps == 300 and plant.stats.fallback == 0
            executor.remove_node(plant)
            plant.destroy_node()
            runs.append(list(currents))
        assert inverse.resets == 1 and controller.resets == 1
        assert len(runs[0]) == 301 and runs[0] == runs[1]
        assert len(set(runs[0])) > 10  # the currents do vary: the check has teeth
    finally:
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)


def test_a_listener_outside_the_composed_graph_hears_every_sample(ros_env, weights):  # noqa: F811
    """
    A subscriber in another context (another participant: a second process, ros2 topic echo).

    Its topic goes through DDS from the moment it matched, the others stay on the bus; it
    hears every sample, once, and the loop's figures are those of a run without it.
    """
    import threading

    import rclpy
    from geometry_msgs.msg import AccelStamped
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from mr_common import topics as t
    from mr_common import wire

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_env)
    executor = EventsExecutor(context=ctx)
    node = rclpy.create_node('outside', context=ctx)
    executor.add_node(node)
    heard = []
    node.create_subscription(AccelStamped, t.BODY_ACCELERATION, heard.append, t.record_qos(),
                             raw=True)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        cfg = GraphConfig(law='skyhook', mode='lockstep', duration_s=0.5, speed_m_per_s=SPEED,
                          installation_ratio=RATIO, seed=SEED, settle_s=0.5)
        result = run_in_process(cfg, timeout_s=90)
        deadline = time.monotonic() + 10.0
        while len(heard) < 501 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)  # a duplicate would land now
    finally:
        stop.set()
        spinner.join(5)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)
    stamps = [wire.decode_accel(data)[0] for data in heard]
    assert stamps == [k * 1_000_000 for k in range(501)]
    topics = result.intra_process['topics']
    assert topics['/body/acceleration'] == {'local': 0, 'middleware': 501}
    assert topics['/damper/state']['middleware'] == 0
    assert topics['/damper/state']['local'] == 501
    alone = run_in_process(cfg, timeout_s=90).plant
    assert result.plant['steps'] == alone['steps'] == 500
    assert result.plant['fallback'] == alone['fallback'] == 0
