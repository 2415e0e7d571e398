# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Files are untrusted input: every file a console script or node reads, given malformed files.

For each file input (a node's file parameter, a ``--params-file``, a command-line file or
folder) a set of malformed files: a YAML alias bomb, binary bytes, text that is not UTF-8,
deep nesting, a file over the size limit, the wrong top-level type, mixed-type keys, and
the shipped file with every number made huge, tiny, negative or NaN, or every value a
string. Each must give exit status 2, no traceback, one ``error`` line (at most two for the
ROS front ends, which also log), and leave no file behind. The cases of one script run in
one interpreter (``file_fuzz_driver.py``) so the test stays short.
"""
import copy
import json
import os
from pathlib import Path
import subprocess
import sys

from graph_support import ros_env  # noqa: F401 - fixture
from mr_common import safe_yaml
import numpy as np
import pytest
import yaml

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
SHIPPED = {
    'damper': SRC / 'mr_damper_plant' / 'config' / 'paper_damper.yaml',
    'car': SRC / 'mr_damper_plant' / 'config' / 'quarter_car.yaml',
    'vehicle': SRC / 'mr_damper_plant' / 'config' / 'full_vehicle.yaml',
    'gains': SRC / 'mr_suspension_control' / 'config' / 'tuned_gains.yaml',
    'params': SRC / 'mr_damper_plant' / 'config' / 'plant_node.yaml',
}
WEIGHTS = SRC / 'mr_inverse_model' / 'weights' / 'elman_default'


def _map_leaves(value, number, text=None):
    """Copy of a YAML document with every number (and, given ``text``, every scalar) replaced."""
    if isinstance(value, dict):
        return {k: _map_leaves(v, number, text) for k, v in value.items()}
    if isinstance(value, list):
        return [_map_leaves(v, number, text) for v in value]
    if isinstance(value, bool):
        return text if text is not None else value
    if isinstance(value, (int, float)):
        return number if text is None else text
    return text if text is not None else value


def yaml_variants(shipped: Path) -> dict[str, bytes]:
    """Malformed versions of a shipped YAML file, by name."""
    doc = safe_yaml.load(shipped)
    bomb = '\n'.join(['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
                     + [f'{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]'
                        for p, c in zip('abcdefgh', 'bcdefghi')])
    rng = np.random.default_rng(8608)
    out = {
        'alias_bomb': bomb.encode(),
        'binary': bytes(rng.integers(0, 256, 4096, dtype=np.uint8)),
        'not_utf8': b'key: "\xff\xfe\xfa"\n',
        'deep': ('[' * 20000 + ']' * 20000).encode(),
        'oversize': b'# ' + b'x' * (safe_yaml.MAX_BYTES + 10) + b'\n',
        'top_list': b'- 1\n- 2\n',
        'mixed_keys': b'1: one\ntrue: two\n3.5: three\nname: four\n',
        'empty': b'',
    }
    for name, number in (('huge', 1e308), ('tiny', 1e-300), ('negative', -1.0),
                         ('nan', float('nan'))):
        out[name] = yaml.safe_dump(_map_leaves(copy.deepcopy(doc), number)).encode()
    out['strings'] = yaml.safe_dump(_map_leaves(copy.deepcopy(doc), 0, 'abc')).encode()
    return out


def weight_variants(tmp: Path) -> dict[str, str]:
    """Broken copies of the shipped Elman weights (each a stem in its own folder)."""
    meta = json.loads(WEIGHTS.with_suffix('.json').read_text())
    npz = WEIGHTS.with_suffix('.npz').read_bytes()
    rng = np.random.default_rng(11)
    cases = {
        'json_binary': (bytes(rng.integers(0, 256, 2048, dtype=np.uint8)), npz),
        'json_list': (b'[1, 2, 3]', npz),
        'json_deep': (b'[' * 100000 + b']' * 100000, npz),
        'json_strings': (json.dumps(_map_leaves(copy.deepcopy(meta), 0, 'abc')).encode(), npz),
        'json_huge': (json.dumps(_map_leaves(copy.deepcopy(meta), 1e308)).encode(), npz),
        'npz_garbage': (json.dumps(meta).encode(), bytes(rng.integers(0, 256, 4096,
                                                                      dtype=np.uint8))),
        'npz_truncated': (json.dumps(meta).encode(), npz[: len(npz) // 2]),
    }
    stems = {}
    for name, (js, arrays) in cases.items():
        folder = tmp / 'weights' / name
        folder.mkdir(parents=True)
        (folder / 'w.json').write_bytes(js)
        (folder / 'w.npz').write_bytes(arrays)
        stems[name] = str(folder / 'w')
    return stems


def _write(tmp: Path, kind: str, variants: dict[str, bytes]) -> dict[str, str]:
    folder = tmp / 'inputs' / kind
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, data in variants.items():
        path = folder / f'{name}.yaml'
        path.write_bytes(data)
        paths[name] = str(path)
    return paths


def _node(prog, *params):
    argv = [prog, '--ros-args']
    for p in params:
        argv += ['-p', p]
    return argv


#: Per script: its main, and for each file input a function (path, out folder) -> argv.
FILE_INPUTS = {
    'plant_node': ('mr_damper_plant.nodes.plant_node:main', {
        'damper': lambda f, o: _node('plant_node', f'damper_yaml:={f}'),
        'car': lambda f, o: _node('plant_node', f'quarter_car_yaml:={f}'),
        'params': lambda f, o: ['plant_node', '--ros-args', '--params-file', f],
    }),
    'full_vehicle_node': ('mr_damper_plant.nodes.full_vehicle_node:main', {
        'vehicle': lambda f, o: _node('full_vehicle_node', f'full_vehicle_yaml:={f}'),
    }),
    'controller_node': ('mr_suspension_control.nodes.controller_node:main', {
        'damper': lambda f, o: _node('controller_node', f'damper_yaml:={f}'),
        'gains': lambda f, o: _node('controller_node', f'gains_yaml:={f}'),
    }),
    'modal_controller_node': ('mr_suspension_control.nodes.modal_controller_node:main', {
        'vehicle': lambda f, o: _node('modal_controller_node', f'full_vehicle_yaml:={f}'),
    }),
    'inverse_node': ('mr_inverse_model.inverse_node:main', {
        'weights': lambda f, o: _node('inverse_node', f'weights:={f}'),
    }),
    'virtual_ecu': ('mr_damper_bridge.virtual_ecu:main', {
        'damper': lambda f, o: ['--damper-yaml', f, '--link', str(o / 'ecu_link')],
        'car': lambda f, o: ['--quarter-car-yaml', f, '--link', str(o / 'ecu_link')],
    }),
    'damper_bench': ('mr_damper_plant.identification.bench:main', {
        'damper': lambda f, o: ['--damper', f, '--out', str(o / 'bench')],
    }),
    'damper_bench_records': ('mr_damper_plant.identification.bench_records:main', {
        'damper': lambda f, o: ['--damper', f, '--out', str(o / 'records')],
    }),
    'run_graph': ('mr_suspension_control.graph.run_graph:main', {
        'weights': lambda f, o: ['--weights', f, '--laws', 'fuzzy', '--out', str(o / 'graph')],
        'damper': lambda f, o: ['--damper', f, '--laws', 'passive', '--out', str(o / 'graph')],
        'gains': lambda f, o: ['--gains', f, '--laws', 'passive', '--out', str(o / 'graph')],
    }),
    'tune_gwo': ('mr_suspension_control.tuning.tune_gwo:main', {
        'damper': lambda f, o: ['--law', 'skyhook', '--damper', f, '--out', str(o / 'g.yaml')],
        'weights': lambda f, o: ['--law', 'skyhook', '--weights', f, '--out', str(o / 'g.yaml')],
    }),
}


#: Variants that are valid for an input: an empty or comment-only ROS parameter file sets
#: nothing, which rcl accepts (the node then runs on its defaults).
LEGAL = {'params': {'empty', 'oversize'}}


def _run_script(script, tmp_path, files):
    """Run every (input, variant) of ``script``; return {case: result}."""
    target, inputs = FILE_INPUTS[script]
    out = tmp_path / 'out'
    out.mkdir(exist_ok=True)
    cases = [{'name': f'{kind}/{variant}', 'argv': make(path, out)}
             for kind, make in inputs.items() for variant, path in files[kind].items()
             if variant not in LEGAL.get(kind, ())]
    spec = tmp_path / f'{script}.json'
    spec.write_text(json.dumps(cases))
    results = tmp_path / f'{script}.jsonl'
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name('file_fuzz_driver.py')),
                           target, str(spec), str(results)], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {r['name']: r for r in map(json.loads, results.read_text().splitlines())}, out


@pytest.fixture(scope='module')
def malformed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('malformed')
    files = {kind: _write(tmp, kind, yaml_variants(path)) for kind, path in SHIPPED.items()}
    files['weights'] = weight_variants(tmp)
    return files


def test_the_table_covers_every_file_parameter():
    """Every node parameter naming an input file is in :data:`FILE_INPUTS`."""
    import re
    names = {'damper_yaml': 'damper', 'quarter_car_yaml': 'car', 'full_vehicle_yaml': 'vehicle',
             'gains_yaml': 'gains', 'weights': 'weights'}
    for path in SRC.glob('*/*/*_node.py'):
        script = path.stem
        declared = set(re.findall(r"cp\.Param\('(\w+(?:_yaml|weights))'", path.read_text()))
        if not declared or script == 'bridge_node':  # bridge: files load at configure
            continue
        kinds = set(FILE_INPUTS[script][1])
        assert {names[d] for d in declared} <= kinds, (script, declared)


@pytest.mark.parametrize('script', sorted(FILE_INPUTS))
def test_malformed_files_exit_2_in_one_line(script, malformed, tmp_path, ros_env):  # noqa: F811
    results, out = _run_script(script, tmp_path, malformed)
    expected = sum(len(set(malformed[kind]) - LEGAL.get(kind, set()))
                   for kind in FILE_INPUTS[script][1])
    assert len(results) == expected
    problems = []
    for name, r in results.items():
        text = r['stderr']
        errors = [line for line in text.splitlines() if 'error' in line.lower()]
        if r['escaped'] or 'Traceback' in text:
            problems.append(f"{name}: traceback\n{(r['escaped'] or text)[-1500:]}")
        elif r['code'] != 2:
            problems.append(f"{name}: exit {r['code']}\n{text[-800:]}")
        elif not 1 <= len(errors) <= 2 or max(map(len, errors)) > 600:
            problems.append(f'{name}: {len(errors)} error lines\n{text[-800:]}')
    assert not problems, '\n'.join(problems)
    left = sorted(str(p.relative_to(out)) for p in out.rglob('*'))
    assert not left, f'written despite the refusal: {left}'


@pytest.mark.parametrize('variant', ['binary', 'not_utf8', 'deep', 'top_list', 'empty'])
def test_malformed_can_database_is_one_value_error(variant, malformed, tmp_path):
    from mr_damper_bridge.codec import CanCodec
    path = tmp_path / 'bad.dbc'
    path.write_bytes(Path(malformed['damper'][variant]).read_bytes())
    with pytest.raises(ValueError, match='CAN database') as info:
        CanCodec(path)
    assert '\n' not in str(info.value) and len(str(info.value)) < 600
