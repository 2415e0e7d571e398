# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Fuzz: every control law and the inverse run time on arbitrary floats (hypothesis).

Whatever goes in - NaN, +-inf, +-1e308, subnormals, negative zero, anything -
the current that reaches the damper is finite and in [0, I_max], and the next
normal call still gives a finite, in-range current (no NaN got into a state).
Force laws are followed through the inverse model, as in the graph. Runs are
deterministic (``derandomize=True``, no example database) and short.
"""
import math

from graph_support import write_test_weights
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
from mr_common import topics as t
from mr_damper_plant.damper import BoucWenDamper
from mr_inverse_model.runtime import load_inverse
from mr_suspension_control.laws.registry import LAWS, make_controller
import numpy as np
import pytest

FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.7976931348623157e308, 5e-324,
           -5e-324, 2.2250738585072014e-308, 0.0, -0.0, 1e-300, 1e12, -1e12]
#: Any float, with the awkward ones drawn often.
anything = st.one_of(st.sampled_from(SPECIAL),
                     st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))
#: A normal sample: what the plant sends on a road (m/s, m, m/s, N).
NORMAL = (0.12, 0.004, -0.05, 180.0)


@pytest.fixture(scope='module')
def damper():
    return BoucWenDamper()


@pytest.fixture(scope='module')
def inverse_files(tmp_path_factory):
    """
    Write Elman and BP weight files of the shipped format, with random weights.

    A network that was never trained is the harder case for the guards.
    """
    directory = tmp_path_factory.mktemp('fuzz_weights')
    elman = write_test_weights(directory)
    bp = _write_bp_weights(directory)
    return {'elman': elman, 'bp': bp}


def _write_bp_weights(directory):
    import os

    from mr_damper_plant.params import load_damper
    from mr_inverse_model.weight_files import (ForceBandCoefficients, InverseWeights,
                                               save_weights)
    rng = np.random.default_rng(11)
    hidden = 10
    arrays = {'W1': rng.normal(0, 0.8, (hidden, 3)), 'b_h': rng.normal(0, 0.3, hidden),
              'W3': rng.normal(0, 0.8, (1, hidden)), 'b_o': np.zeros(1),
              'input_mean': np.zeros(3), 'input_std': np.array([0.01, 0.1, 500.0]),
              'output_mean': np.array(0.5), 'output_std': np.array(0.3)}
    weights = InverseWeights.from_arrays(
        'bp', arrays, current_max_A=1.0,
        force_band=ForceBandCoefficients.from_band(
            BoucWenDamper(load_damper()).quasi_static_band()))
    stem = os.path.join(str(directory), 'bp_test')
    save_weights(stem, weights)
    return stem


def _in_range(current, i_max):
    current = np.asarray(current, dtype=float)
    return bool(np.all(np.isfinite(current)) and np.all(current >= 0.0)
                and np.all(current <= i_max))


def _apply(law_name, law, inverse, sample):
    """
    Return the current the damper gets for one sample.

    The law, then the inverse for force laws.
    """
    v, x, rate, force = (np.array([value], dtype=float) for value in sample)
    with np.errstate(all='ignore'):
        out = law.compute(v, x, rate, force)
        if law.output == 'force':
            return inverse.predict(x, rate, out), out
        return out, out


@pytest.mark.parametrize('law_name', LAWS)
def test_every_law_gives_a_current_in_range_whatever_it_is_fed(law_name, damper, inverse_files):
    law = make_controller(law_name, damper)
    inverse = load_inverse(inverse_files['elman'], batch=1)
    i_max = damper.current_max_A

    @FUZZ
    @given(st.tuples(anything, anything, anything, anything))
    def check(sample):
        current, raw = _apply(law_name, law, inverse, sample)
        assert current.shape == (1,)
        assert _in_range(current, i_max), (law_name, sample, raw, current)
        # Inside the contract's limits a force law asks for a finite force.
        v, x, rate, force = sample
        if law.output == 'force' and (t.within(v, t.LIMITS['body_velocity_m_per_s'])
                                      and t.within(x, t.LIMITS['stroke_m'])
                                      and t.within(rate, t.LIMITS['stroke_rate_m_per_s'])
                                      and t.within(force, t.LIMITS['force_N'])):
            assert np.all(np.isfinite(raw)), (law_name, sample, raw)
        # The next normal sample: still finite and in range (nothing poisoned).
        after, _ = _apply(law_name, law, inverse, NORMAL)
        assert _in_range(after, i_max), (law_name, sample, after)
        assert np.all(np.isfinite(inverse.context))

    check()


def test_laws_batch_rows_do_not_contaminate_each_other(damper):
    """One bad row in a batch leaves the other rows' outputs exactly as they would be."""
    rows = np.array([NORMAL, (math.nan, 0.0, 0.1, 0.0), (1e308, -1e308, 1e308, math.inf),
                     (-0.3, -0.002, 0.2, -50.0)])
    for law_name in LAWS:
        law = make_controller(law_name, damper)
        with np.errstate(all='ignore'):
            out = law.compute(*rows.T)
            alone = [law.compute(*(np.array([r]) for r in row))[0] for row in rows[[0, 3]]]
        assert out.shape == (4,)
        assert out[0] == alone[0] and out[3] == alone[1], law_name


@pytest.mark.parametrize('architecture', ['elman', 'bp'])
def test_inverse_runtime_current_in_range_whatever_it_is_fed(architecture, inverse_files):
    scalar_model = load_inverse(inverse_files[architecture], batch=1)
    array_model = load_inverse(inverse_files[architecture], batch=1)
    batch_model = load_inverse(inverse_files[architecture], batch=3)
    fresh = load_inverse(inverse_files[architecture], batch=1)
    i_max = scalar_model.current_max_A
    assert i_max > 0

    @FUZZ
    @given(st.tuples(anything, anything, anything), st.tuples(anything, anything, anything))
    def check(sample, other):
        x, v, f = sample
        with np.errstate(all='ignore'):
            # batch 1, the ROS node's call (float arguments and 1-element arrays)
            got = scalar_model.predict(x, v, f)
            assert got.shape == (1,) and _in_range(got, i_max), (sample, got)
            got = array_model.predict(np.array([x]), np.array([v]), np.array([f]))
            assert _in_range(got, i_max), (sample, got)
            # a batch: this sample, another one, and a normal row
            rows = batch_model.predict(np.array([x, other[0], NORMAL[1]]),
                                       np.array([v, other[1], NORMAL[2]]),
                                       np.array([f, other[2], NORMAL[3]]))
            assert rows.shape == (3,) and _in_range(rows, i_max), (sample, other, rows)
        if not all(math.isfinite(value) for value in sample):
            assert got[0] == 0.0  # non-finite input: the fail-safe current
        # The context stays finite, and the next normal call is finite and in range.
        for model in (scalar_model, array_model, batch_model):
            assert np.all(np.isfinite(model.context))
        normal = scalar_model.predict(NORMAL[1], NORMAL[2], NORMAL[3])
        assert _in_range(normal, i_max)
        assert _in_range(batch_model.predict(*(np.full(3, value) for value in NORMAL[1:])),
                         i_max)

    check()
    # A bad sample leaves the Elman context as it was: after a reset, NaN then a normal
    # sample gives what the normal sample gives alone.
    scalar_model.reset()
    fresh.reset()
    scalar_model.predict(math.nan, 0.0, math.inf)
    assert scalar_model.predict(*NORMAL[1:])[0] == fresh.predict(*NORMAL[1:])[0]


def test_unknown_law_is_refused_with_the_list_of_laws(damper):
    with pytest.raises(ValueError) as err:
        make_controller('bangbang', damper)
    text = str(err.value)
    assert "'bangbang'" in text and all(law in text for law in LAWS)
