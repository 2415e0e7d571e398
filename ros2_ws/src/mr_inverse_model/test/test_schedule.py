# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The training's one-cycle schedule: torch's, but for the one length torch divides by zero."""
import warnings

import pytest

torch = pytest.importorskip('torch')


def _rates(make, total):
    net = torch.nn.Linear(2, 1)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    schedule = make(opt, total)
    rates = []
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        for _ in range(total):
            rates.append(opt.param_groups[0]['lr'])
            opt.step()
            if len(rates) < total:
                schedule.step()
    return rates


def test_a_run_of_one_over_the_warmup_fraction_steps_trains():
    from mr_inverse_model.training.train import one_cycle
    with pytest.raises(ZeroDivisionError):  # what torch does (epochs 2 on a tiny data set)
        torch.optim.lr_scheduler.OneCycleLR(torch.optim.Adam(torch.nn.Linear(2, 1).parameters()),
                                            max_lr=1e-3, total_steps=10, pct_start=0.1)
    rates = _rates(lambda opt, n: one_cycle(opt, 1e-3, n, 0.1), 10)
    assert len(rates) == 10 and max(rates) <= 1e-3 and rates[-1] < rates[1]


@pytest.mark.parametrize('total', [1, 9, 11, 137])
def test_every_other_length_is_torchs_own_schedule(total):
    from mr_inverse_model.training.train import one_cycle
    ours = _rates(lambda opt, n: one_cycle(opt, 1e-3, n, 0.1), total)
    theirs = _rates(lambda opt, n: torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=1e-3, total_steps=n, pct_start=0.1), total)
    assert ours == theirs
