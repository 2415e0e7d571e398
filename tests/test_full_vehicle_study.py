# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The study's full-vehicle section: its keys, its figures from the fused loop, the plot."""
from __future__ import annotations

from graph_support import make_inverse, weights  # noqa: F401 - fixture
from mr_damper_plant.metrics import rms
from mr_suspension_control.sim.full_vehicle_loop import full_vehicle_roads, FullVehicleLoop
from mr_suspension_control.study.full_vehicle import (FIGURE_KEYS, FULL_VEHICLE_LAWS,
                                                      FULL_VEHICLE_ROADS, full_vehicle_section,
                                                      FullVehicleStudyConfig,
                                                      plot_modal_responses)
import numpy as np


def test_section_keys_and_figures(weights, tmp_path):  # noqa: F811
    cfg = FullVehicleStudyConfig.quick()
    histories: dict = {}
    section = full_vehicle_section(cfg, inverse=make_inverse(weights), histories=histories)
    assert set(section['roads']) == set(FULL_VEHICLE_ROADS)
    for road in FULL_VEHICLE_ROADS:
        entries = section['roads'][road]
        assert list(entries) == list(FULL_VEHICLE_LAWS)
        assert all(v == 0.0 for v in entries['passive']['reduction_pct'].values())
        for law, entry in entries.items():
            assert set(FIGURE_KEYS) <= set(entry) and set(entry['reduction_pct']) == set(
                FIGURE_KEYS)
            assert all(np.isfinite(entry[k]) and entry[k] > 0.0 for k in FIGURE_KEYS), law
        # The passive heave figure is the loop's own history, settle dropped, seed mean.
        loop = FullVehicleLoop(inverse=make_inverse(weights))
        roads = full_vehicle_roads(loop.params, road, cfg.eval_seeds, cfg.duration_s,
                                   section['settings']['speed_m_per_s'])
        _, _, history = loop.run('passive', np.zeros((len(cfg.eval_seeds), 0)), roads,
                                 details=True)
        start = int(round(cfg.settle_s / cfg.dt_s))
        assert entries['passive']['rms_heave_accel'] == float(
            rms(history[:, 0, start:]).mean())
    # The pothole is one-sided (a dip under the left wheels only, on the same base road):
    # relative to heave, it rolls the car more than the class C road alone does.
    c, hole = section['roads']['iso8608_C']['passive'], section['roads']['pothole']['passive']
    assert hole['rms_roll_accel'] / hole['rms_heave_accel'] > (
        c['rms_roll_accel'] / c['rms_heave_accel'])
    gains = section['gains']['modal_skyhook']
    assert set(gains) == {'heave_damping_N_s_per_m', 'pitch_damping_N_m_s_per_rad',
                          'roll_damping_N_m_s_per_rad'}
    plot_modal_responses(histories, tmp_path / 'modal.png', cfg.dt_s)
    assert (tmp_path / 'modal.png').stat().st_size > 10_000


def test_other_profiles_run_at_their_ratio_and_speed(weights):  # noqa: F811
    """A gains profile's section runs the car at that profile's installation ratio and speed."""
    from dataclasses import replace

    from mr_suspension_control.laws.gains import tuned_defaults
    from mr_suspension_control.study.full_vehicle import full_vehicle_study
    cfg = replace(FullVehicleStudyConfig.quick(), other_profiles=('paper_calibrated',))
    study = full_vehicle_study(cfg, inverse=make_inverse(weights))
    default = tuned_defaults(None, None)
    assert study['settings']['gains_profile'] == default.profile
    other = study['other_profiles']['paper_calibrated']
    calibrated = tuned_defaults(None, 'paper_calibrated')
    assert other['settings']['installation_ratio'] == calibrated.installation_ratio
    assert other['settings']['speed_m_per_s'] == calibrated.speed_m_per_s
    assert other['settings']['dynamic_index'] == study['settings']['dynamic_index']
    assert other['gains']['band_skyhook'] == dict(calibrated.laws['band_skyhook'])
    heave = [s['roads']['iso8608_C']['passive']['rms_heave_accel'] for s in (study, other)]
    assert heave[0] != heave[1]
    assert 'other_profiles' not in other
