# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Parameter files: the shipped values, validation naming the field, YAML round trip, degrees."""
from __future__ import annotations

import math

from mr_damper_plant import BoucWenDamper
from mr_damper_plant.params import (DamperParams, default_damper_path, default_quarter_car_path,
                                    load_damper, load_quarter_car, ParameterError,
                                    QuarterCarParams)
import numpy as np
import pytest
import yaml

#: The paper's Table 2, highest power first.
TABLE_2 = {
    'c0_N_s_per_mm': [1.87, 3.62], 'A': [-18.03, 47.3, 41.96], 'alpha_N': [-15.35, 46.26, 42.56],
    'beta': [0.0071], 'gamma': [35.941], 'n': [1.0013], 'k0_N_per_mm': [2.991],
    'x0_mm': [58.362], 'current_max_A': 1.0,
}


def write_yaml(tmp_path, data, name='damper.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def table_2_with(**changes):
    data = {k: (list(v) if isinstance(v, list) else v) for k, v in TABLE_2.items()}
    data.update(changes)
    return data


# -- shipped files ----------------------------------------------------------------------------
def test_shipped_damper_file_is_the_papers_table_2():
    assert default_damper_path().is_file()
    params = load_damper()
    for key, value in TABLE_2.items():
        got = getattr(params, key)
        assert (list(got) if isinstance(got, tuple) else got) == value, key


def test_shipped_quarter_car_file_is_the_papers_section_4_1():
    assert default_quarter_car_path().is_file()
    p = load_quarter_car()
    assert (p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_N_per_m,
            p.tire_stiffness_N_per_m) == (400.0, 50.0, 35000.0, 200000.0)
    assert p.installation_ratio == 1.0 and p.coil_time_constant_s == 0.0
    assert load_quarter_car(installation_ratio=0.63).installation_ratio == 0.63


# -- damper validation ------------------------------------------------------------------------
@pytest.mark.parametrize('changes, field', [
    ({'c0_N_s_per_mm': [-5.0, 1.0]}, 'c0_N_s_per_mm'),   # negative above 0.2 A
    ({'A': [-100.0, 41.96]}, 'A'),
    ({'alpha_N': [-1.0]}, 'alpha_N'),
    ({'k0_N_per_mm': [-3.0, 2.0]}, 'k0_N_per_mm'),        # negative above 0.67 A
    ({'gamma': [0.001]}, 'gamma'),                        # gamma < |beta| = 0.0071
    ({'beta': [-40.0]}, 'gamma'),                         # |beta| > gamma
    ({'n': [0.5]}, 'n'),
    ({'beta': [float('nan')]}, 'beta'),
    ({'x0_mm': [float('inf')]}, 'x0_mm'),
    ({'A': ['lots']}, r'A\[0\]'),
    ({'A': 'lots'}, 'A'),                                 # not a list
    ({'A': {'a': 1}}, 'A'),
    ({'A': []}, 'A'),
    ({'current_max_A': 0.0}, 'current_max_A'),
    ({'current_max_A': -1.0}, 'current_max_A'),
    ({'current_max_A': 'one'}, 'current_max_A'),
    ({'current_max_A': float('nan')}, 'current_max_A'),
])
def test_bad_damper_file_raises_parameter_error_naming_the_field(tmp_path, changes, field):
    path = write_yaml(tmp_path, table_2_with(**changes))
    with pytest.raises(ParameterError, match=field) as info:
        load_damper(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_current_law_negative_only_past_a_small_imax_is_accepted_below_it(tmp_path):
    """c0 = 1 - 5 I is fine on [0, 0.1 A] and wrong on [0, 1 A]: checked on [0, I_max]."""
    path = write_yaml(tmp_path, table_2_with(c0_N_s_per_mm=[-5.0, 1.0], current_max_A=0.1))
    assert load_damper(path).current_max_A == 0.1


def test_missing_key_is_named(tmp_path):
    data = table_2_with()
    del data['gamma']
    with pytest.raises(ParameterError, match="missing.*'gamma'"):
        load_damper(write_yaml(tmp_path, data))


def test_extra_key_is_named(tmp_path):
    with pytest.raises(ParameterError, match="unknown.*'viscosity'"):
        load_damper(write_yaml(tmp_path, table_2_with(viscosity=[1.0])))


def test_missing_file_raises_parameter_error_with_the_path(tmp_path):
    path = tmp_path / 'nowhere.yaml'
    with pytest.raises(ParameterError, match='not found') as info:
        load_damper(path)
    assert 'nowhere.yaml' in str(info.value)
    with pytest.raises(ParameterError, match='not found'):
        load_quarter_car(path)


def test_malformed_yaml_raises_parameter_error(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('c0_N_s_per_mm: [1.87, 3.62\nA: : :\n')
    with pytest.raises(ParameterError, match='YAML'):
        load_damper(path)


def test_yaml_that_is_not_a_mapping_raises_parameter_error(tmp_path):
    path = tmp_path / 'list.yaml'
    path.write_text('- 1\n- 2\n')
    with pytest.raises(ParameterError, match='mapping'):
        load_damper(path)


def test_direct_construction_is_validated_too():
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in TABLE_2.items()}
    DamperParams(**kwargs)
    with pytest.raises(ParameterError, match='c0_N_s_per_mm'):
        DamperParams(**{**kwargs, 'c0_N_s_per_mm': (-5.0, 1.0)})
    with pytest.raises(ParameterError, match='current_max_A'):
        DamperParams(**{**kwargs, 'current_max_A': 0.0})


# -- quarter-car validation -------------------------------------------------------------------
@pytest.mark.parametrize('field, value', [
    ('sprung_mass_kg', -400.0), ('unsprung_mass_kg', 0.0), ('spring_stiffness_N_per_m', -1.0),
    ('tire_stiffness_N_per_m', float('nan')), ('installation_ratio', 0.0),
    ('coil_time_constant_s', -0.01), ('sprung_mass_kg', 'heavy'),
])
def test_bad_quarter_car_value_raises_parameter_error_naming_the_field(tmp_path, field, value):
    with pytest.raises(ParameterError, match=field):
        QuarterCarParams(**{field: value})
    data = yaml.safe_load(default_quarter_car_path().read_text())
    data[field] = value
    path = write_yaml(tmp_path, data, 'car.yaml')
    with pytest.raises(ParameterError, match=field) as info:
        load_quarter_car(path)
    assert str(path) in str(info.value)


def test_quarter_car_unknown_key_is_named(tmp_path):
    data = yaml.safe_load(default_quarter_car_path().read_text())
    data['wheelbase_m'] = 2.7
    with pytest.raises(ParameterError, match="unknown.*'wheelbase_m'"):
        load_quarter_car(write_yaml(tmp_path, data, 'car.yaml'))
    with pytest.raises(ParameterError, match='sprung_mass_kg'):
        load_quarter_car(sprung_mass_kg=-1.0)


# -- round trip and polynomial degree ---------------------------------------------------------
def test_to_yaml_and_load_damper_round_trip(tmp_path):
    original = load_damper()
    path = tmp_path / 'copy.yaml'
    original.to_yaml(path, header='copy of the paper damper\nsecond line')
    assert path.read_text().startswith('# copy of the paper damper\n# second line\n')
    assert load_damper(path) == original
    # and a non-default set survives too
    changed = DamperParams.from_mapping(table_2_with(A=[1.5, -2.0, 47.3, 41.96],
                                                     current_max_A=2.0))
    changed.to_yaml(path)
    assert load_damper(path) == changed


def test_scalar_coefficient_is_accepted_as_a_constant_law(tmp_path):
    params = load_damper(write_yaml(tmp_path, table_2_with(gamma=35.941, n=1)))
    assert params.gamma == (35.941,) and params.n == (1.0,)


@pytest.mark.parametrize('current', [0.0, 0.3, 0.77, 1.0])
def test_cubic_current_law_is_evaluated_as_a_polynomial(tmp_path, current):
    a3, a2, a1, a0 = 12.0, -30.0, 47.3, 41.96
    path = write_yaml(tmp_path, table_2_with(A=[a3, a2, a1, a0],
                                             alpha_N=[2.0, 1.0, -15.35, 46.26, 42.56]))
    damper = BoucWenDamper(load_damper(path))
    c = damper.coefficients(current)
    i = current
    assert float(c.A_per_mm) == pytest.approx(a3 * i ** 3 + a2 * i ** 2 + a1 * i + a0)
    assert float(c.alpha_N) == pytest.approx(2 * i ** 4 + i ** 3 - 15.35 * i ** 2
                                             + 46.26 * i + 42.56)
    assert float(c.c0_N_s_per_m) == pytest.approx((1.87 * i + 3.62) * 1e3)
    expected_sat = ((a3 * i ** 3 + a2 * i ** 2 + a1 * i + a0) / (35.941 + 0.0071)) ** (1 / 1.0013)
    assert float(c.z_saturation) == pytest.approx(expected_sat)
    assert math.isfinite(float(damper.force(0.0, 0.1, 1.0, c)))


def test_cubic_law_that_dips_negative_inside_the_range_is_refused(tmp_path):
    """Positive at 0 A and 1 A, negative in between: the whole range is checked, not the ends."""
    coeffs = list(np.poly([0.4, 0.6, -5.0]))  # negative between 0.4 and 0.6 A
    assert np.polyval(coeffs, 0.0) > 0 and np.polyval(coeffs, 1.0) > 0
    with pytest.raises(ParameterError, match='A goes negative'):
        DamperParams.from_mapping(table_2_with(A=coeffs))
