# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Full-vehicle graph: lockstep equals the offline model, modal law runs, bad input exits 2."""
from __future__ import annotations

import os
import shutil
import subprocess

from graph_support import make_inverse, ros_env, weights  # noqa: F401 - fixtures
from mr_damper_plant.full_vehicle import FullVehicle, load_full_vehicle
from mr_damper_plant.two_track import make_two_track_road
from mr_suspension_control.graph.full_vehicle import run_full_vehicle_in_process
import numpy as np
import yaml


def test_lockstep_passive_equals_the_offline_full_vehicle(ros_env):  # noqa: F811
    report = run_full_vehicle_in_process('passive', 'lockstep', duration_s=0.5, seed=3)
    assert report['complete'] and report['steps'] == 500 and report['fallback'] == 0
    p = load_full_vehicle()
    road = make_two_track_road('iso8608_C', 20.0, 0.5, 1e-3, 3,
                               0.5 * (p.track_front_m + p.track_rear_m), p.wheelbase_m)
    car = FullVehicle(p)
    for k in range(road.shape[1] - 1):
        car.step_one((0.0,) * 4, road[:, k], road[:, k + 1])
    assert np.array_equal(np.array(report['state']), car.state[:, 0])


def test_lockstep_modal_law_through_four_inverses(ros_env, weights):  # noqa: F811
    report = run_full_vehicle_in_process('modal_skyhook', 'lockstep', duration_s=0.3,
                                         inverse_factory=lambda: make_inverse(weights))
    assert report['complete'] and report['steps'] == 300
    assert report['fallback'] == 0 and report['stale_fraction_max_corner'] == 0.0
    for corner in ('front_left', 'front_right', 'rear_left', 'rear_right'):
        assert report[f'{corner}.commands'] >= 300  # every sample answered by its inverse


def _node(args, timeout=60):
    return subprocess.run([shutil.which('full_vehicle_node'), '--ros-args', *args],
                          capture_output=True, text=True, timeout=timeout, env=dict(os.environ))


def test_a_corner_without_controller_is_named(ros_env, tmp_path):  # noqa: F811
    stats = tmp_path / 's.json'
    out = _node(['-p', 'start_timeout_s:=0.5', '-p', f'stats_file:={stats}'])
    assert out.returncode == 2
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith('full_vehicle_node: error: no controller for corner(s)')
    assert "'rear_right'" in last and not stats.exists()


def test_bad_full_vehicle_files_exit_2_with_one_line(ros_env, tmp_path):  # noqa: F811
    from mr_damper_plant.full_vehicle import default_full_vehicle_path
    data = yaml.safe_load(default_full_vehicle_path().read_text())
    cases = []
    negative = dict(data, roll_inertia_kg_m2=-5.0)
    cases.append((negative, 'roll_inertia_kg_m2 must be > 0'))
    missing = dict(data)
    missing.pop('body_mass_kg')
    cases.append((missing, 'missing key'))
    (tmp_path / 'foreign.yaml').write_text('sprung_mass_kg: 400.0\n')
    cases.append((dict(data, damper_yaml=['', 'foreign.yaml', '', '']), 'front_right damper'))
    for i, (content, words) in enumerate(cases):
        path = tmp_path / f'fv{i}.yaml'
        path.write_text(yaml.safe_dump(content))
        out = _node(['-p', f'full_vehicle_yaml:={path}'])
        lines = [line for line in out.stderr.splitlines() if line.strip()]
        assert out.returncode == 2 and len(lines) == 1, out.stderr
        assert words in lines[0] and lines[0].startswith('full_vehicle_node: error:')
