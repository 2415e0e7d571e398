# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The full-range fuzzy variant: same rules, an output whose ZE means no added force."""
from mr_suspension_control.fuzzy import default_surface, full_range_surface, skfuzzy_output
import numpy as np


def test_faithful_floor_and_full_range_zero():
    faithful, full = default_surface(), full_range_surface()
    assert faithful.values.min() > 0.11  # the paper's defect: ZE defuzzifies to 1/9
    assert full.values.min() < 1e-4 and full.values.max() > 1 - 1e-4
    assert float(full(0.0, 0.0)) < 1e-4  # ZE alone: no added damping
    assert float(full(1.0, 1.0)) > 1 - 1e-4 and float(full(-1.0, -1.0)) > 1 - 1e-4
    assert np.all((full.values >= 0) & (full.values <= 1))


def test_full_range_surface_is_scikit_fuzzy():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 40)
    np.testing.assert_allclose(full_range_surface()(x, y), skfuzzy_output(x, y, True), atol=0.01)
    # Where the faithful law sits on its floor (only ZE fires) the repaired one adds nothing.
    faithful, full = default_surface().values, full_range_surface().values
    floor = faithful < 0.115
    assert floor.mean() > 0.03
    assert np.all(full[floor] < 1e-3)
