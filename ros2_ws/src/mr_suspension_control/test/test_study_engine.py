# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The study on Dask.

A two-worker local cluster (``--scheduler``) gives what the cells give in-process,
study.json carries the keys the checks read, and the pothole fit reports its own residual
truthfully.
"""
import json

from mr_damper_plant import BoucWenDamper, load_damper
from mr_damper_plant.metrics import ride_metrics  # noqa: F401  (the plant package imports)
from mr_suspension_control.laws.registry import RECOMMENDED
from mr_suspension_control.study import cells, config, pipeline
import numpy as np
import pytest

pytestmark = pytest.mark.filterwarnings('ignore::DeprecationWarning')


@pytest.fixture(scope='module')
def distributed_study(tmp_path_factory):
    from dask.distributed import LocalCluster
    out = tmp_path_factory.mktemp('study')
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    try:
        study = pipeline.run_study(out, config.StudyConfig.tiny_config(), progress=False,
                                   write_gains=False, log=lambda *_: None,
                                   scheduler=cluster.scheduler_address)
    finally:
        cluster.close()
    return out, study


def test_keys_the_checks_read(distributed_study):
    out, study = distributed_study
    saved = json.loads((out / 'study.json').read_text())
    assert saved['engine']['workers'] == 2 and saved['engine']['kind'].startswith('existing')
    entry = saved['profiles']['paper_calibrated']
    for road in ('iso8608_C', 'pothole'):
        cells = entry['roads'][road]
        # 'headline' names the project's law by its registry name; its old key stays too.
        assert cells['headline'] == RECOMMENDED and cells['headline'] in cells
        assert cells[RECOMMENDED] == cells[config.HEADLINE_LAW]
        for law in ('passive', 'clairvoyant', 'causal_mpc', 'fuzzy_gwo_full_range', 'ours',
                    RECOMMENDED):
            for key in ('rms_body_accel', 'rms_deflection', 'rms_tire_load', 'wk_rms_accel',
                        'vdv', 'reduction_pct'):
                assert key in cells[law], (road, law, key)
    assert 'causal_mpc' not in entry['roads']['pothole_class_c']
    report = (out / 'report.md').read_text()
    assert 'ceiling' not in report.lower()
    assert 'Dask workers' in report


def test_distributed_equals_in_process(distributed_study):
    _, study = distributed_study
    cfg = config.StudyConfig.tiny_config()
    entry = study['profiles']['paper_calibrated']
    fitted = cells.fit_profile_cell('paper_calibrated', cfg)
    assert fitted['plant'].speed_m_per_s == entry['speed_m_per_s']
    assert fitted['plant'].car.installation_ratio == entry['installation_ratio']
    pothole = cells.fit_pothole_cell(fitted, cfg)
    assert pothole == entry['pothole_fit']
    for law in ('skyhook', 'ours'):
        cell = cells.eval_cell(fitted, pothole, 'pothole', law, entry['gains'], cfg)
        assert cell['per_seed']['rms_body_accel'].tolist() == \
            entry['roads']['pothole'][law]['per_seed']['rms_body_accel']
    mpc = cells.mpc_eval_cell(fitted, pothole, 'iso8608_C', entry['causal_mpc_tuning'], cfg)
    assert mpc['per_seed']['vdv'].tolist() == \
        entry['roads']['iso8608_C']['causal_mpc']['per_seed']['vdv']


def test_pothole_fit_reports_its_residual(distributed_study):
    _, study = distributed_study
    cfg = config.StudyConfig.tiny_config()
    entry = study['profiles']['paper_calibrated']
    fitted = cells.fit_profile_cell('paper_calibrated', cfg)
    spec = entry['pothole_fit']
    roads = cells.study_roads('pothole', fitted['plant'].speed_m_per_s, cfg.tune_seeds, cfg, spec)
    from mr_suspension_control.laws.registry import make_controller
    from mr_suspension_control.sim.closed_loop import simulate_closed_loop
    plant = fitted['plant']
    m = simulate_closed_loop(make_controller('passive'), roads, plant.car, plant.damper,
                             dt_s=cfg.dt_s).metrics(cfg.settle_s)
    figures = [np.mean(m.rms_body_accel), np.mean(m.rms_deflection), np.mean(m.rms_tire_load)]
    paper = config.PAPER_TABLES['pothole']['passive']
    for value, target, key in zip(figures, paper, ('rms_body_accel', 'rms_deflection',
                                                   'rms_tire_load')):
        assert value / target - 1 == pytest.approx(spec['relative_error_vs_paper_passive'][key],
                                                   abs=1e-6)


def test_c0_calibration_scales_only_c0():
    cfg = config.StudyConfig.tiny_config()
    fitted = cells.fit_profile_cell('paper_calibrated_c0', cfg)
    plant = fitted['plant']
    assert plant.car.installation_ratio == 1.0 and plant.exact_inverse
    lo, hi = cfg.fit_c0_scale_bounds
    assert lo <= plant.c0_scale <= hi and plant.c0_scale != 1.0
    base = BoucWenDamper(load_damper())
    for current in (0.0, 0.5, 1.0):
        a, b = plant.damper.coefficients(current), base.coefficients(current)
        assert a.c0_N_s_per_m == pytest.approx(plant.c0_scale * b.c0_N_s_per_m)
        assert a.alpha_N == b.alpha_N and a.k0_N_per_m == b.k0_N_per_m
    assert fitted['fit']['fitted'] == ['speed_m_per_s', 'c0_scale']
