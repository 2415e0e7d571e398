# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The law registry: one declaration per law, and everything else derived from it."""
from mr_damper_plant.damper import BoucWenDamper
from mr_suspension_control.laws import registry as laws
from mr_suspension_control.laws.gains import tuned_defaults
from mr_suspension_control.nodes.controller_node import gain_parameters
import numpy as np
import pytest


def test_registry_is_the_one_list_of_laws():
    assert set(laws.NODE_LAWS) | {'clipped_optimal'} == set(laws.LAWS)
    assert set(laws.FORCE_LAWS) == {'fuzzy', 'fuzzy_full_range', 'band_skyhook'}
    assert laws.get_law('ours') is laws.LAWS[laws.RECOMMENDED]
    with pytest.raises(laws.UnknownLawError, match='unknown law'):
        laws.get_law('sky-hook')


def test_node_parameters_derive_from_the_registry():
    names = {p.name for p in gain_parameters(tuned_defaults())}
    expected = {f'{name}.{g.name}' for name in laws.NODE_LAWS for g in laws.LAWS[name].gains}
    assert expected <= names
    assert 'fuzzy.k_a' in names and 'band_skyhook.groundhook_damping_N_s_per_m' in names
    assert 'band_skyhook.negative_stiffness_N_per_m' in names


def test_each_entry_builds_its_law_with_defaults_and_refuses_unknown_gains():
    damper = BoucWenDamper()
    for name, law in laws.LAWS.items():
        controller = law.make(damper)
        assert controller.output == law.output
    with pytest.raises(TypeError, match='takes gains'):
        laws.make_controller('skyhook', damper, k_a=1.0)
    with pytest.raises(ValueError, match='must be a number in'):
        laws.LAWS['skyhook'].check_gains({'on_current_A': -1.0})


@pytest.mark.parametrize('name', list(laws.NODE_LAWS))
def test_one_sample_path_equals_the_vectorised_law(name):
    damper = BoucWenDamper()
    controller = laws.make_controller(name, damper, installation_ratio=0.7)
    rng = np.random.default_rng(5)
    v_s, stroke, rate = rng.normal(0.0, 0.3, (3, 300))
    stroke *= 0.05
    batch = controller.compute(v_s, stroke, rate, 0 * v_s)
    one = [controller.compute_one(a, b, c) for a, b, c in zip(v_s, stroke, rate)]
    np.testing.assert_allclose(one, batch, rtol=1e-12, atol=1e-9)


def test_fused_laws_differ_in_kernel_or_surface():
    """Two compiled laws may share a kernel only if they read different fuzzy surfaces."""
    keys = [(laws.LAWS[n].kernel, laws.LAWS[n].surface) for n in laws.FUSED_LAWS]
    assert len(set(keys)) == len(keys)
    assert laws.LAWS['fuzzy_full_range'].kernel == laws.LAWS['fuzzy'].kernel
    assert laws.LAWS['fuzzy_full_range'].surface is not None


def test_gains_change_on_a_running_controller_at_a_sample_boundary():
    """ros2 param set on the controller: validated, applied before the next sample, counted."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from mr_suspension_control.nodes.controller_node import ControllerNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(__import__('os').environ['ROS_DOMAIN_ID']))
    try:
        node = ControllerNode(context=ctx, parameter_overrides=[Parameter('law', value='fuzzy')])
        sample = {'v': 0.3, 's': (0.004, 0.2, 150.0)}
        before = node._answer(1, sample)
        assert node.gain_updates == 0
        ok = node.set_parameters([Parameter('fuzzy.k_u', value=2.5)])[0]
        assert ok.successful
        assert node.gains['k_u'] != 2.5  # staged, not applied inside the callback
        after = node._answer(2, sample)
        assert node.gains['k_u'] == 2.5 and node.gain_updates == 1
        assert after != before
        expected = laws.make_controller('fuzzy', node._damper, **node.gains)
        assert node.report()['gain:k_u'] == 2.5
        from mr_common import wire
        assert wire.decode_wrench_force_z(after)[1] == expected.compute_one(0.3, 0.004, 0.2)
        # Refused: out of its range, a non-gain that shapes the node, beyond I_max.
        bad = node.set_parameters([Parameter('fuzzy.k_a', value=-1.0)])[0]
        assert not bad.successful
        fixed = node.set_parameters([Parameter('law', value='skyhook')])[0]
        assert not fixed.successful and 'read-only' in fixed.reason.lower()
        high = node.set_parameters([Parameter('skyhook.on_current_A', value=5.0)])[0]
        assert not high.successful and 'I_max' in high.reason
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_node_runs_band_skyhook_with_its_negative_stiffness():
    """The controller node's answer is the registry law's one-sample request, k_neg included."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from mr_common import wire
    from mr_suspension_control.nodes.controller_node import ControllerNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(__import__('os').environ['ROS_DOMAIN_ID']))
    try:
        node = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('law', value='band_skyhook'), Parameter('installation_ratio', value=1.0),
            Parameter('band_skyhook.skyhook_damping_N_s_per_m', value=3000.0),
            Parameter('band_skyhook.groundhook_damping_N_s_per_m', value=0.0),
            Parameter('band_skyhook.negative_stiffness_N_per_m', value=0.0)])
        # Body 0.2 m/s, stroke 10 mm, rate 0.1 m/s: the skyhook's 600 N lies inside the
        # damper's band there (about 442-724 N), and so does 600 N - 10 kN/m x 10 mm.
        sample = {'v': 0.2, 's': (0.01, 0.1, 500.0)}
        plain = wire.decode_wrench_force_z(node._answer(1, sample))[1]
        assert plain == pytest.approx(600.0, rel=1e-12)
        assert node.set_parameters([Parameter('band_skyhook.negative_stiffness_N_per_m',
                                              value=10000.0)])[0].successful
        stiff = wire.decode_wrench_force_z(node._answer(2, sample))[1]
        assert node.gains['negative_stiffness_N_per_m'] == 10000.0
        expected = laws.make_controller('band_skyhook', node._damper, installation_ratio=1.0,
                                        **node.gains)
        assert stiff == expected.compute_one(0.2, 0.01, 0.1)
        assert stiff == pytest.approx(500.0, rel=1e-12)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
