# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A new user's mistakes and the defaults they meet: one line and exit 2, never a traceback.

One default gains profile everywhere; options checked before any node starts; arguments
a node would ignore refused; an integer taken for a double gain on a running node; live
gain changes applied at most once per diagnostics period, the rest counted.
"""
import subprocess

from graph_support import ros_env  # noqa: F401 - fixtures
from mr_suspension_control.graph import run_graph
from mr_suspension_control.laws.gains import (DEFAULT_PROFILE, load_gains_file,
                                              NODE_DEFAULT_PROFILE, tuned_defaults)
import pytest


def _one_error_line(result, prog):
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert 'Traceback' not in result.stderr
    assert lines[-1].startswith(f'{prog}: error: '), result.stderr
    return lines[-1]


def _run(*argv, cwd=None):
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=120, cwd=cwd)


def test_one_default_profile_the_calibrated_one(tmp_path, monkeypatch, capsys):
    assert DEFAULT_PROFILE == 'paper_calibrated'  # what make demo and the README use
    assert 'paper_calibrated' in run_graph_demo_args()
    # A controller_node started by hand keeps the ratio a plant_node started by hand has.
    assert load_gains_file()['default_profile'] == NODE_DEFAULT_PROFILE
    assert tuned_defaults(None, None).installation_ratio == 1.0
    # run_graph without --gains-profile: the calibrated one, down to the nodes' parameters.
    seen = {}

    def fake_run_laws(args, laws, base, *rest):
        seen.update(profile=args.gains_profile, base=base)
        return 0
    monkeypatch.setattr(run_graph, '_run_laws', fake_run_laws)
    assert run_graph.main(['--out', str(tmp_path / 'o'), '--laws', 'fuzzy']) == 0
    calibrated = tuned_defaults(None, DEFAULT_PROFILE)
    assert seen['profile'] == DEFAULT_PROFILE
    assert seen['base'].installation_ratio == calibrated.installation_ratio != 1.0
    assert seen['base'].speed_m_per_s == calibrated.speed_m_per_s


def run_graph_demo_args():
    from pathlib import Path
    makefile = Path(__file__).resolve().parents[1] / 'Makefile'
    return next(line for line in makefile.read_text().splitlines()
                if line.startswith('DEMO_ARGS'))


@pytest.mark.parametrize('argv, words', [
    (['--road', 'bogus'], "invalid choice: 'bogus'"),
    (['--speed', '-3'], '--speed must lie in'),
    (['--installation-ratio', '9'], '--installation-ratio must lie in'),
])
def test_run_graph_checks_options_before_any_node(tmp_path, ros_env, argv, words):  # noqa: F811
    out = tmp_path / 'out'
    line = _one_error_line(_run('run_graph', '--out', str(out), '--duration', '0.1', *argv),
                           'run_graph')
    assert words in line and not out.exists()  # nothing started, nothing written


def test_a_node_refuses_arguments_it_would_ignore(ros_env):  # noqa: F811
    line = _one_error_line(_run('plant_node', '--rate', '1000'), 'plant_node')
    assert '--rate 1000' in line and '--ros-args -p NAME:=VALUE' in line


def test_report_only_on_an_empty_folder(tmp_path):
    line = _one_error_line(_run('run_study', '--report-only', '--out', str(tmp_path)),
                           'run_study')
    assert 'study.json not found' in line


def test_live_gains_integer_for_double_and_rate_limited(ros_env):  # noqa: F811
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from mr_suspension_control.nodes.controller_node import ControllerNode
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = ControllerNode(context=ctx, parameter_overrides=[Parameter('law', value='fuzzy')])
        sample = {'v': 0.3, 's': (0.004, 0.2, 150.0)}
        # An integer, as `ros2 param set /controller_node fuzzy.k_u 3` sends it.
        assert node.set_parameters([Parameter('fuzzy.k_u', value=3)])[0].successful
        node._answer(1, sample)
        assert node.gains['k_u'] == 3.0 and node.gain_updates == 1
        # Within the same diagnostics period: accepted, staged, not applied; the newest wins.
        for value in (2.0, 2.5):
            assert node.set_parameters([Parameter('fuzzy.k_u', value=value)])[0].successful
            node._answer(2, sample)
        assert node.gains['k_u'] == 3.0 and node.gain_updates == 1
        report = node.report()
        assert (report['gain_sets'], report['gain_sets_merged'], report['gains_pending']) == (
            3, 1, 1)
        node._applied_ns -= node._apply_period_ns  # the period has passed
        node._answer(3, sample)
        assert node.gains['k_u'] == 2.5 and node.gain_updates == 2
        assert node.report()['gains_pending'] == 0
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
