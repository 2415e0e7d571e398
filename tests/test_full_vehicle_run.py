# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""``run_graph --vehicle full``: recordings equal the offline car, both forms, bad input."""
from __future__ import annotations

import json

from graph_support import ros_env, weights  # noqa: F401 - fixtures
from mr_damper_plant.full_vehicle import CORNERS, FullVehicle, load_full_vehicle
from mr_damper_plant.metrics import rms
from mr_damper_plant.two_track import make_two_track_road
from mr_suspension_control.graph import run_graph
from mr_suspension_control.recording.full_vehicle import load_full_vehicle_run
import numpy as np
import pytest
import yaml

_RUN = ['--vehicle', 'full', '--duration', '0.3', '--seed', '3', '--speed', '20',
        '--start-timeout', '20']


def _offline(duration_s: float = 0.3) -> dict[str, np.ndarray]:
    """Return the offline passive FullVehicle's measurements at every sample, (4 or 3, n)."""
    p = load_full_vehicle()
    road = make_two_track_road('iso8608_C', 20.0, duration_s, 1e-3, 3,
                               0.5 * (p.track_front_m + p.track_rear_m), p.wheelbase_m)
    car = FullVehicle(p)
    samples = []
    for k in range(road.shape[1]):
        samples.append(car.measure())
        if k + 1 < road.shape[1]:
            car.step_one((0.0,) * 4, road[:, k], road[:, k + 1])
    return {key: np.concatenate([m[key] for m in samples], axis=-1) for key in samples[0]}


def test_composed_recording_equals_the_offline_car_and_the_summary_reads_it(
        ros_env, weights, tmp_path):  # noqa: F811
    out = tmp_path / 'demo'
    code = run_graph.main(_RUN + ['--composed', '--laws', 'passive,modal_skyhook',
                                  '--weights', weights, '--out', str(out)])
    assert code == 0
    run = load_full_vehicle_run(out / 'passive' / 'passive.mcap')
    ref = _offline()
    assert run.stamp_ns.size == 301 and np.all(np.diff(run.stamp_ns) == 1_000_000)
    # Every recorded sample is the offline car's, bit for bit (float64 through CDR).
    for name in ('body_velocity', 'body_acceleration', 'stroke', 'stroke_rate',
                 'damper_force', 'tire_load'):
        assert np.array_equal(getattr(run, name), ref[name]), name
    assert np.array_equal(run.modal_acceleration, ref['modal_acceleration'])
    assert np.array_equal(run.modal_velocity, ref['modal_velocity'])
    np.testing.assert_allclose(run.seat_acceleration, ref['seat_acceleration'],
                               rtol=1e-12, atol=1e-12)
    assert np.all(run.current[:, :-1] == 0.0)  # every sample answered by its corner (0 A)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['vehicle'] == 'full' and set(summary['laws']) == {'passive', 'modal_skyhook'}
    passive = summary['laws']['passive']
    assert passive['rms_heave_accel'] == pytest.approx(float(rms(ref['modal_acceleration'][0])))
    assert passive['rms_tire_load_max_corner'] == pytest.approx(
        max(float(rms(row)) for row in ref['tire_load']))
    assert all(v == 0.0 for v in passive['reduction_vs_passive_percent'].values())
    for law, entry in summary['laws'].items():
        assert entry['recorder']['received'] == entry['recorder']['written'] > 0
        assert entry['recorder']['missing'] == 0
        assert entry['loop']['fallback'] == 0 and entry['loop']['steps'] == 300
        assert entry['loop']['stale_fraction_max_corner'] == 0.0
        assert len(entry['rms_deflection_corner']) == 4
    modal = load_full_vehicle_run(out / 'modal_skyhook' / 'modal_skyhook.mcap')
    assert np.isfinite(modal.force_request[:, :-1]).all()  # the modal law answered each corner
    assert (out / 'modal.png').stat().st_size > 0
    topics = set(run.topics)
    assert {f'/{c}/damper/current_command' for c in CORNERS} <= topics
    assert {'/body/modal_velocity', '/body/modal_acceleration', '/clock', '/diagnostics'} <= topics


def test_separate_processes_record_what_the_composed_graph_does(ros_env, tmp_path):  # noqa: F811
    out = tmp_path / 'sep'
    assert run_graph.main(_RUN + ['--laws', 'passive', '--out', str(out)]) == 0
    run = load_full_vehicle_run(out / 'passive' / 'passive.mcap')
    ref = _offline()
    assert np.array_equal(run.body_acceleration, ref['body_acceleration'])
    assert np.array_equal(run.modal_acceleration, ref['modal_acceleration'])
    # Each corner's controller ran as a process under /<corner> and answered every sample.
    for c in CORNERS:
        assert run.topics[f'/{c}/damper/current_command']['count'] >= 300
        assert int(run.plant[f'{c}.commands']) >= 300


def _one_error_line(capfd) -> str:
    """Return the one line run_graph printed (the composed nodes' own INFO log lines aside)."""
    lines = [line for line in capfd.readouterr().err.splitlines()
             if line.strip() and not line.startswith('[INFO]')]
    assert len(lines) == 1, lines
    assert lines[0].startswith('run_graph: error:')
    return lines[0]


def test_bad_input_is_one_line_exit_2_and_nothing_written(
        ros_env, tmp_path, capfd):  # noqa: F811
    from mr_damper_plant.full_vehicle import default_full_vehicle_path
    data = yaml.safe_load(default_full_vehicle_path().read_text())
    (tmp_path / 'foreign.yaml').write_text('sprung_mass_kg: 400.0\n')
    missing = dict(data)
    missing.pop('pitch_inertia_kg_m2')
    cases = [(dict(data, unsprung_mass_kg=[50.0, 50.0, -1.0, 50.0]),
              'unsprung_mass_kg must be > 0 at every corner, got -1 at rear_left'),
             (missing, "missing key(s) ['pitch_inertia_kg_m2']"),
             (dict(data, damper_yaml=['', '', '', 'foreign.yaml']), 'rear_right damper')]
    for i, (content, words) in enumerate(cases):
        path = tmp_path / f'fv{i}.yaml'
        path.write_text(yaml.safe_dump(content))
        out = tmp_path / f'out{i}'
        assert run_graph.main(_RUN + ['--composed', '--full-vehicle-yaml', str(path),
                                      '--out', str(out)]) == 2
        assert words in _one_error_line(capfd)
        assert not out.exists()
    # A corner with no controller: the plant waits, then names it; the recording is removed.
    # The wait must outlast the other corners' matching on a slow, loaded host (0.5 s did
    # not: every corner was named), so it is a bound, not a race.
    out = tmp_path / 'missing'
    assert run_graph.main(_RUN[:-1] + ['5', '--composed', '--laws', 'passive', '--corners',
                                       'front_left,front_right,rear_left',
                                       '--out', str(out)]) == 2
    line = _one_error_line(capfd)
    assert "no controller for corner(s) ['rear_right']" in line
    assert not out.exists()


def test_recorder_accepts_corner_and_modal_topics_only(ros_env, tmp_path):  # noqa: F811
    import rclpy
    from mr_common.params import NodeParameterError
    from mr_suspension_control.nodes.recorder_node import RecorderNode
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    context = Context()
    rclpy.init(context=context)
    try:
        good = ['rear_left/damper/state', 'diagnostics', 'body/modal_velocity',
                '/clock', 'damper/state']
        node = RecorderNode(context=context, parameter_overrides=[
            Parameter('topics', value=good), Parameter('output', value=str(tmp_path / 'a.mcap'))])
        assert sorted(node.received) == sorted(
            ['/rear_left/damper/state', '/diagnostics', '/body/modal_velocity',
             '/clock', '/damper/state'])
        node.finish()
        node.destroy_node()
        for bad in ('middle/damper/state', 'front_left//clock', 'front_left/body/modal_velocity'):
            with pytest.raises(NodeParameterError, match='front_left'):
                RecorderNode(context=context, parameter_overrides=[
                    Parameter('topics', value=[bad]),
                    Parameter('output', value=str(tmp_path / 'b.mcap'))])
    finally:
        rclpy.try_shutdown(context=context)


def test_realtime_composed_run_is_recorded_whole(ros_env, tmp_path):  # noqa: F811
    out = tmp_path / 'rt'
    assert run_graph.main(_RUN + ['--composed', '--mode', 'realtime', '--laws', 'passive',
                                  '--out', str(out)]) == 0
    entry = json.loads((out / 'summary.json').read_text())['laws']['passive']
    assert entry['loop']['steps'] == 300 and entry['samples'] >= 301
    assert entry['recorder']['received'] == entry['recorder']['written'] > 0
    assert entry['recorder']['missing'] == 0
    # No bound on stale here: the machine is shared (the bench measures it).
    assert 0.0 <= entry['loop']['stale_fraction_max_corner'] <= 1.0
    assert entry['loop']['fallback'] == sum(entry['loop']['fallback_corner'])
    run = load_full_vehicle_run(out / 'passive' / 'passive.mcap')
    assert np.all(np.diff(run.stamp_ns) > 0)  # wall-clock stamps, strictly increasing
    assert int(run.plant['warmup_samples']) >= 0 and run.plant['mode'] == 'realtime'
    assert np.isfinite(run.modal_acceleration).all()
