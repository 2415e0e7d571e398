# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
One damper, every tool: a damper file or a profile folder through each command.

train_inverse, tune_gwo, calibrate_damper (interrupted and resumed) and run_graph; the
shipped paper profile; the mistakes, one line each.
"""
import gzip
import json
from pathlib import Path
import signal
import subprocess
import time

from graph_support import ros_env  # noqa: F401 - fixture
from mr_common.damper_profile import read_profile
from mr_damper_plant.params import default_damper_path, load_damper
from mr_inverse_model.weight_files import default_weights_path
from mr_suspension_control.laws.gains import default_gains_path, DEFAULT_PROFILE
import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT.parent / 'shared' / 'data' / 'real' / 'dyke_ransim_u.csv.gz'
PAPER_PROFILE = ROOT / 'ros2_ws/src/mr_suspension_control/config/damper_profiles/paper'
#: Hang bounds only (seconds), far above what each command needs here.
HANG_S = 900


def _one_error_line(result, prog):
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert 'Traceback' not in result.stderr
    assert lines[-1].startswith(f'{prog}: error: '), result.stderr
    return lines[-1]


def _run(*argv, timeout=HANG_S):
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope='module')
def record_slice(tmp_path_factory):
    """Write the first 4 s of the shared record (real, short enough for a test)."""
    if not RECORD.is_file():
        pytest.skip(f'{RECORD} is not here (the shared real record)')
    lines = gzip.open(RECORD, 'rt').read().splitlines()
    path = tmp_path_factory.mktemp('record') / 'slice.csv'
    path.write_text('\n'.join(lines[:int(4 * 3004.8) + 1]) + '\n')
    return path


@pytest.fixture(scope='module')
def quick_profile(record_slice, tmp_path_factory):
    """calibrate_damper --quick, interrupted once a stage is done, then resumed."""
    out = tmp_path_factory.mktemp('calibrated') / 'profile'
    argv = ['calibrate_damper', '--record', str(record_slice), '--out', str(out), '--quick',
            '--no-progress']
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stamp = out / '.work' / 'identify.json'
    deadline = time.monotonic() + HANG_S
    while not stamp.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, first_err = proc.communicate(timeout=HANG_S)
    resumed = _run(*argv)
    return out, proc.returncode, first_err, resumed


def test_calibrate_resumes_after_an_interruption(quick_profile):
    out, first_rc, first_err, resumed = quick_profile
    assert first_rc in (0, 130), first_err  # 0 only if it finished before the signal landed
    if first_rc == 130:
        assert 'interrupted' in first_err and 'Traceback' not in first_err
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert 'identify skipped (inputs unchanged)' in resumed.stdout
    again = _run('calibrate_damper', '--record', out.parent.parent / 'x', '--out', out)
    _one_error_line(again, 'calibrate_damper')  # a missing record: one line
    rerun = _run('calibrate_damper', '--record', *resumed.args[2:], '--no-progress')
    assert rerun.returncode == 0 and rerun.stdout.count('skipped (inputs unchanged)') == 5


def test_calibrate_writes_a_verified_profile_and_its_report(quick_profile):
    out = quick_profile[0]
    profile = read_profile(out)
    assert profile.gains_profile == 'damper'
    names = set(profile.manifest['files'])
    assert {'damper.yaml', 'inverse.npz', 'inverse.json', 'gains.yaml', 'report.md',
            'reports/damper_report.json', 'reports/validate.json', 'reports/report.json',
            'reports/tune.json', 'reports/check.json'} <= names
    assert not any(n.startswith('.work') for n in names)
    report = (out / 'report.md').read_text()
    for words in ('Family **spencer**', 'held-out NRMSE', '| Elman |', 'Tuned band_skyhook',
                  '| band_skyhook |', f'run_graph --profile {out}'):
        assert words in report, words
    check = json.loads((out / 'reports' / 'check.json').read_text())
    assert set(check['laws']) == {'passive', 'skyhook', 'band_skyhook'}
    gains = (out / 'gains.yaml').read_text()
    assert 'on_current_A: 2.7' in gains  # skyhook on at the damper's largest command (V)


def test_run_graph_runs_a_spencer_profile_through_the_graph(quick_profile, tmp_path,
                                                            ros_env):  # noqa: F811
    out = quick_profile[0]
    run = _run('run_graph', '--profile', out, '--composed', '--duration', '0.4', '--laws',
               'passive,skyhook,band_skyhook', '--out', tmp_path / 'g')
    assert run.returncode == 0, run.stderr[-3000:]
    summary = json.loads((tmp_path / 'g' / 'summary.json').read_text())
    assert set(summary['laws']) == {'passive', 'skyhook', 'band_skyhook'}
    assert summary['damper'] == str(out / 'damper.yaml') and summary['profile'] == str(out)
    for entry in summary['laws'].values():
        assert entry['loop']['fallback'] == 0 and entry['loop']['steps'] == 400
        assert entry['samples'] > 0 and entry['rms_body_accel'] > 0
    # A changed file of the profile is refused before any node starts.
    (out / 'inverse.json').write_text((out / 'inverse.json').read_text() + ' ')
    try:
        line = _one_error_line(_run('run_graph', '--profile', out, '--out', tmp_path / 'h'),
                               'run_graph')
    finally:
        (out / 'inverse.json').write_text((out / 'inverse.json').read_text()[:-1])
    assert 'inverse.json' in line and 'does not match the manifest' in line
    assert not (tmp_path / 'h').exists()


def test_train_inverse_and_tune_gwo_take_a_damper_file(quick_profile, tmp_path):
    damper = quick_profile[0] / 'damper.yaml'
    train = _run('train_inverse', '--out', tmp_path / 'w', '--damper', damper, '--epochs', '5',
                 '--duration-s', '2', '--class-duration-s', '1', '--no-plots', '--no-progress')
    assert train.returncode == 0, train.stderr[-2000:]
    report = json.loads((tmp_path / 'w' / 'report.json').read_text())
    assert report['damper']['model'] == 'spencer' and report['damper']['file'] == str(damper)
    assert set(report['elman']['force_tracking_relative_by_class']) == set('ABCDE')
    assert report['closed_loop_loss_vs_exact_inverse_points'] is None  # bouc_wen only
    meta = json.loads((tmp_path / 'w' / 'elman_default.json').read_text())
    assert 'force_band' in meta and meta['state_model']['family'] == 'spencer'
    assert meta['state_model']['damper'] == load_damper(damper).to_mapping()
    assert report['state_model'].startswith('spencer')
    tune = _run('tune_gwo', '--law', 'band_skyhook', '--damper', damper, '--weights',
                tmp_path / 'w' / 'elman_default', '--population', '4', '--iterations', '2',
                '--duration', '2', '--tune-seeds', '0', '--out', tmp_path / 'g.yaml',
                '--no-progress')
    assert tune.returncode == 0, tune.stderr[-2000:]
    assert 'on_current_A: 2.7' in (tmp_path / 'g.yaml').read_text()


def test_the_shipped_paper_profile_is_the_shipped_files():
    profile = read_profile(PAPER_PROFILE)
    assert profile.gains_profile == DEFAULT_PROFILE
    weights = Path(default_weights_path('elman'))
    for mine, original in ((profile.damper, default_damper_path()),
                           (profile.gains, default_gains_path()),
                           (profile.weights.with_suffix('.npz'), weights.with_suffix('.npz')),
                           (profile.weights.with_suffix('.json'), weights.with_suffix('.json'))):
        assert mine.read_bytes() == Path(original).read_bytes(), (
            f'{mine} differs from {original}: run python scripts/paper_profile.py')


@pytest.mark.parametrize('argv, prog, words', [
    (['train_inverse', '--out', '{tmp}/w', '--damper', '{tmp}/none.yaml'], 'train_inverse',
     'not found'),
    (['train_inverse', '--out', '{tmp}/w', '--damper', '{tmp}/warp.yaml'], 'train_inverse',
     'model must be one of'),
    (['tune_gwo', '--law', 'band_skyhook', '--damper', '{tmp}/warp.yaml'], 'tune_gwo',
     'model must be one of'),
    (['run_graph', '--damper', '{tmp}/none.yaml', '--out', '{tmp}/g'], 'run_graph',
     'not found'),
    (['run_graph', '--profile', '{tmp}', '--out', '{tmp}/g'], 'run_graph', 'manifest'),
    (['run_graph', '--profile', str(PAPER_PROFILE), '--weights', 'x', '--out', '{tmp}/g'],
     'run_graph', 'drop --damper, --weights and --gains'),
    (['calibrate_damper', '--record', '{tmp}/none.csv', '--out', '{tmp}/p'],
     'calibrate_damper', 'no such file'),
])
def test_damper_mistakes_are_one_line(tmp_path, ros_env, argv, prog, words):  # noqa: F811
    (tmp_path / 'warp.yaml').write_text(default_damper_path().read_text()
                                        + 'model: warp\n')
    line = _one_error_line(_run(*(a.replace('{tmp}', str(tmp_path)) for a in argv),
                                timeout=120), prog)
    assert words in line, line
    assert not (tmp_path / 'g').exists()


def test_the_paper_profile_runs_as_the_defaults_do(tmp_path, ros_env):  # noqa: F811
    """run_graph --profile (the shipped paper folder) = run_graph with its defaults."""
    figures = {}
    for name, extra in (('default', []), ('profile', ['--profile', PAPER_PROFILE])):
        run = _run('run_graph', '--composed', '--duration', '0.4', '--laws', 'band_skyhook',
                   '--out', tmp_path / name, *extra)
        assert run.returncode == 0, run.stderr[-3000:]
        entry = json.loads((tmp_path / name / 'summary.json').read_text())['laws']
        keys = ('rms_body_accel', 'rms_deflection', 'rms_tire_load')
        figures[name] = [entry['band_skyhook'][k] for k in keys]
    assert figures['profile'] == figures['default'] and figures['default'][0] > 0
