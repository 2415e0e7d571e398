# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The full-range fuzzy variant: same rules, an output whose ZE means no added force."""
from mr_suspension_control.laws import fuzzy
from mr_suspension_control.laws.fuzzy import default_surface, full_range_surface, skfuzzy_output
import numpy as np
import pytest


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


def _fresh_surface(monkeypatch, cache, points=21):
    monkeypatch.setenv('XDG_CACHE_HOME', str(cache))
    fuzzy.default_surface.cache_clear()
    try:
        return fuzzy.default_surface(points)
    finally:
        fuzzy.default_surface.cache_clear()


def test_surface_cache_is_verified_before_use(tmp_path, monkeypatch):
    import warnings
    truth = _fresh_surface(monkeypatch, tmp_path).values.copy()
    (npy,) = (tmp_path / 'mrsus').glob('fuzzy_surface_*.npy')
    digest = npy.with_suffix('.sha256')
    assert digest.read_text().strip() and np.array_equal(np.load(npy), truth)
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # an intact cache loads without a word
        np.testing.assert_array_equal(_fresh_surface(monkeypatch, tmp_path).values, truth)

    def tampered(change, expect):
        bad = truth.copy()
        change(bad)
        np.save(npy, bad)
        with pytest.warns(UserWarning, match=expect):
            np.testing.assert_array_equal(_fresh_surface(monkeypatch, tmp_path).values, truth)
        np.testing.assert_array_equal(np.load(npy), truth)  # and the cache is repaired

    # One value edited, digest left alone: the content hash catches it.
    tampered(lambda v: v.__setitem__((3, 4), 0.9), 'does not match its SHA-256')

    def consistent(v):  # every value moved and the digest rewritten to match
        v += 0.05
        digest.write_text(fuzzy._content_sha256(v) + '\n')

    tampered(consistent, 'differs from scikit-fuzzy')
    tampered(lambda v: digest.write_text('nonsense\n'), 'does not match its SHA-256')
    npy.write_bytes(b'\x93NUMPY garbage')
    with pytest.warns(UserWarning, match='unreadable'):
        np.testing.assert_array_equal(_fresh_surface(monkeypatch, tmp_path).values, truth)
