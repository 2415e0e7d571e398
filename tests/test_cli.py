# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Every console script: --help answers with exit 0; a user mistake is one line and exit 2."""
import os
from pathlib import Path
import re
import subprocess

from graph_support import ros_env  # noqa: F401 - fixture
from mr_suspension_control.nodes.parameter_reference import render
import pytest

#: Every console script of the workspace (setup.py entry points), by package.
SCRIPTS = {
    'mr_damper_plant': ('damper_bench', 'damper_bench_records', 'identify_damper',
                        'validate_damper', 'plant_node', 'full_vehicle_node'),
    'mr_inverse_model': ('inverse_node',),
    'mr_damper_bridge': ('bridge_node', 'virtual_ecu', 'lifecycle_drive'),
    'mr_suspension_control': ('controller_node', 'modal_controller_node', 'recorder_node',
                              'run_graph', 'run_study', 'tune_gwo', 'train_inverse',
                              'calibrate_damper', 'recover_mcap',
                              'live_view', 'mrsus_container'),
}

#: A wrong argument for each, and a piece of the one-line message it must give.
MISTAKES = {
    'damper_bench': (['--currents-A', '5', '--out', '{tmp}/bench'], 'outside [0, 1'),
    'damper_bench_records': (['--out', '{tmp}/rec', '--duration-s', '-1'], 'duration'),
    'identify_damper': (['--data', '{tmp}/missing', '--out', '{tmp}/d.yaml'], 'not found'),
    'validate_damper': (['--damper', '{tmp}/missing.yaml', '--data', '{tmp}/missing',
                         '--out', '{tmp}/v'], 'not found'),
    'plant_node': (['--ros-args', '-p', 'mode:=warp'], "'mode'"),
    'full_vehicle_node': (['--ros-args', '-p', 'mode:=warp'], "'mode'"),
    'modal_controller_node': (['--ros-args', '-p', 'no_such_gain:=1.0'], 'no_such_gain'),
    'bridge_node': (['--ros-args', '-p', 'no_such_param:=1'], 'no_such_param'),
    'virtual_ecu': (['--rate', '-5'], '--rate'),
    'lifecycle_drive': (['/bridge_node', 'fly'], 'invalid choice'),
    'inverse_node': (['--ros-args', '-p', 'weights:={tmp}/none'], "'weights'"),
    'train_inverse': (['--epochs', '-1', '--out', '{tmp}/w'], '--epochs'),
    'calibrate_damper': (['--record', '{tmp}/missing.csv', '--out', '{tmp}/p'], 'no such file'),
    'controller_node': (['--ros-args', '-p', 'fuzzy.k_a:=-1.0'], "'fuzzy.k_a'"),
    'recorder_node': (['--ros-args', '-p', 'topics:=[warp]'], "'topics'"),
    'run_graph': (['--gains-profile', 'nope', '--out', '{tmp}/g'], 'nope'),
    'run_study': (['--out', '{tmp}/s', '--bogus'], 'unrecognized'),
    'tune_gwo': (['--law', 'fuzzy', '--population', '0'], '--population'),
    'recover_mcap': (['{tmp}/none.mcap', '{tmp}/out.mcap'], 'no such file'),
    'live_view': (['--ros-args', '-p', 'port:=70000'], "'port'"),
    'mrsus_container': (['controller_node', 'talker'], "unknown node(s) ['talker']"),
}


def _executable(script):
    """Where ``ros2 run PKG SCRIPT`` finds it: PREFIX/lib/PKG/SCRIPT on the ament path."""
    package = next(p for p, scripts in SCRIPTS.items() if script in scripts)
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = Path(prefix) / 'lib' / package / script
        if prefix and path.is_file():
            return str(path)
    raise AssertionError(f'{script} not installed under lib/{package}: run make setup')


def _run(script, args, timeout=90):
    return subprocess.run([_executable(script), *args], capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ))


def test_the_table_covers_every_console_script():
    declared = set()
    src = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
    for package in SCRIPTS:
        setup = (src / package / 'setup.py').read_text()
        declared |= set(re.findall(r"'(\w+) = [\w.]+:\w+'", setup))
    listed = {s for scripts in SCRIPTS.values() for s in scripts}
    assert declared == listed == set(MISTAKES)


@pytest.mark.parametrize('script', sorted(MISTAKES))
def test_help_exits_0(script, ros_env):  # noqa: F811
    out = _run(script, ['--help'])
    assert out.returncode == 0, out.stderr
    assert 'usage' in out.stdout.lower()


@pytest.mark.parametrize('script', sorted(MISTAKES))
def test_a_wrong_argument_is_one_line_and_exit_2(script, tmp_path, ros_env):  # noqa: F811
    args, expected = MISTAKES[script]
    args = [a.replace('{tmp}', str(tmp_path)) for a in args]
    out = _run(script, args)
    assert out.returncode == 2, (out.returncode, out.stdout[-500:], out.stderr[-1500:])
    assert 'Traceback' not in out.stderr + out.stdout
    errors = [line for line in out.stderr.splitlines() if 'error' in line.lower()
              or script in line]
    assert errors and expected in out.stderr, out.stderr
    # Nothing was written where the mistake was made.
    assert not any(p.is_file() and p.suffix in ('.mcap', '.yaml', '.csv', '.npz')
                   for p in tmp_path.rglob('*')), sorted(tmp_path.rglob('*'))


def test_run_graph_refuses_a_domain_id_out_of_range_before_starting(tmp_path):
    out = _run('run_graph', ['--domain-id', '300', '--out', str(tmp_path / 'g')], timeout=30)
    assert out.returncode == 2 and 'outside 0-232' in out.stderr
    assert not (tmp_path / 'g').exists()


def test_run_graph_refuses_a_recorder_niceness_out_of_range_before_starting(tmp_path):
    out = _run('run_graph', ['--recorder-nice', '-30', '--out', str(tmp_path / 'g')],
               timeout=30)
    assert out.returncode == 2 and '--recorder-nice = -30' in out.stderr
    assert len(out.stderr.strip().splitlines()[-1]) < 300
    assert not (tmp_path / 'g').exists()
    # composed, the recorder shares run_graph's process: no niceness of its own to set
    out = _run('run_graph', ['--composed', '--recorder-nice', '-5', '--out', str(tmp_path / 'g')],
               timeout=30)
    assert out.returncode == 2 and '--recorder-nice' in out.stderr and '--composed' in out.stderr
    assert not (tmp_path / 'g').exists()


def test_parameter_reference_is_up_to_date():
    doc = Path(__file__).resolve().parents[1] / 'docs' / 'parameters.md'
    assert doc.is_file(), \
        f'{doc} missing: run python -m mr_suspension_control.nodes.parameter_reference'
    assert doc.read_text() == render(), (
        'docs/parameters.md is out of date: run python -m '
        'mr_suspension_control.nodes.parameter_reference --write docs/parameters.md')
