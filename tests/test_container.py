# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""mrsus_container: its command line, its merged realtime options, a run with it."""
from graph_support import ros_env, weights  # noqa: F401 - fixtures
from mr_suspension_control.graph import container
from mr_suspension_control.graph.in_process import GraphConfig, run_in_process
from mr_suspension_control.graph.separate import run_separate
from mr_suspension_control.recording.mcap_run import load_run
import numpy as np
import pytest
import yaml


@pytest.mark.parametrize('argv,words', [
    (['mrsus_container'], 'no node named'),
    (['mrsus_container', 'controller_node', 'talker'], "unknown node(s) ['talker']"),
    (['mrsus_container', 'inverse_node', 'inverse_node'], 'a node named twice'),
])
def test_a_bad_command_line_is_one_line_and_status_2(argv, words, capsys):
    assert container.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err and 'controller_node' in err


def test_help_names_the_nodes(capsys):
    assert container.main(['mrsus_container', '--help']) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in container.NODES)


def test_the_strongest_realtime_options_of_its_nodes_apply(tmp_path):
    path = tmp_path / 'nodes.yaml'
    path.write_text(yaml.safe_dump({
        'controller_node': {'ros__parameters': {'realtime_priority': 40,
                                                'cpu_dma_latency_us': 50}},
        'inverse_node': {'ros__parameters': {'realtime_priority': 30, 'lock_memory': True,
                                             'cpu_dma_latency_us': 0, 'nice': -5}}}))
    read = container.merged_options(['controller_node', 'inverse_node'])
    options = read(['mrsus_container', '--ros-args', '--params-file', str(path)], 'x')
    assert options.realtime_priority == 40 and options.lock_memory
    assert options.cpu_dma_latency_us == 0 and options.cpu_affinity == ()
    assert options.nice == -5
    alone = container.merged_options(['controller_node'])(
        ['mrsus_container', '--ros-args', '--params-file', str(path)], 'x')
    assert alone.realtime_priority == 40 and not alone.lock_memory and alone.nice == 0


def test_controller_and_inverse_in_one_container_answer_as_two_processes_do(
        tmp_path, ros_env, weights):  # noqa: F811
    """Lockstep: plant and recorder alone, controller + inverse in one container process."""
    runs = {}
    for name, compose in (('container', ('controller_node', 'inverse_node')),
                          # all four: the container ends when the recording is complete
                          ('all', ('plant_node', 'controller_node', 'inverse_node',
                                   'recorder_node')),
                          ('composed', None)):
        cfg = GraphConfig(law='fuzzy', mode='lockstep', duration_s=0.3, seed=5, settle_s=0.2,
                          record=str(tmp_path / name / f'{name}.mcap'),
                          weights=weights or None, compose=compose or ())
        if compose:
            codes = run_separate(cfg, ros_env, tmp_path / 'logs', timeout_s=90,
                                 log=lambda *a: None)
            assert codes.get('container') == 0 and set(codes).isdisjoint(compose), codes
        else:
            run_in_process(cfg, timeout_s=90)
        runs[name] = load_run(cfg.record)
    a, b = runs['container'], runs['composed']
    assert a.stamp_ns.size == b.stamp_ns.size == runs['all'].stamp_ns.size == 301
    for run in (a, runs['all']):
        np.testing.assert_array_equal(run.current, b.current)
        np.testing.assert_array_equal(run.body_acceleration, b.body_acceleration)
    assert runs['all'].recorder['missing'] in (0, '0')
    assert len(set(a.current.tolist())) > 10  # the currents vary: the check has teeth
