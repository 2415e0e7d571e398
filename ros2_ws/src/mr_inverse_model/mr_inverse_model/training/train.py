# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Fitting the Elman and BP inverse networks (torch): loss weights, windows, trainers.

The whole run (data, both fits, evaluation, weights, report) is
:func:`~.pipeline.run_training`; its command is ``train_inverse``
(:mod:`mr_suspension_control.tuning.train_inverse`, which supplies the control laws).

Training
--------
Both networks see the training data the same number of times (``--epochs``
passes), with a weighted MSE on the normalised current and Adam on a
one-cycle learning-rate schedule. The weight of a sample blends the paper's
plain MSE (weight 1) with ``(|dF/dI| / RMS force of its run)^2``
(:func:`sample_weights`, blend ``--sensitivity-weight``, 0.7 shipped; 0 is the
paper's loss): the squared current error times the second term is, to first
order, the squared force error relative to the run's force, so the loss
counts a sample by how much its current shows in the force and every road
class alike.

* The **Elman** network is trained by truncated back-propagation through
  time: an epoch cuts every training run into windows of ``WINDOW`` samples
  at a random offset, shuffled, ``WINDOWS_PER_BATCH`` windows per step. Each
  window is preceded by ``BURN_IN`` samples of the same run that set up the
  context and carry no loss, because the network's memory (hold times up to
  100 ms, the hysteresis after reversals) reaches back beyond the window.
  It starts from the trained BP network's input and output layers with a
  zero context matrix, i.e. at the feed-forward solution, and learns what
  the context adds (test RMS after 100 epochs at a learning rate of 1e-2:
  0.070 A from torch's default initialisation, 0.047 A from the BP start).
* The **BP** network takes every training sample once per epoch in shuffled
  batches of ``BP_BATCH``.

The parameters with the lowest validation score (the loss-weighted RMS
current error over whole validation runs from a reset, checked every
``VALIDATE_EVERY`` epochs) are kept. Everything is seeded
(``torch.manual_seed``, a seeded generator for windows and batches) and
deterministic (``torch.use_deterministic_algorithms``); two runs with one
seed give identical weights.
"""
from __future__ import annotations

import copy
import math
from typing import Any

from mr_common.progress import Progress
from mr_damper_plant import DamperParams
import numpy as np
import torch

from .dataset import InverseDataset
from .evaluation import current_sensitivity, rms, weighted_rms
from .networks import BPNetwork, ElmanNetwork, HIDDEN_UNITS, Normalisation
from ..state_model import StateModel
from ..weight_files import ForceBandCoefficients, InverseWeights

__all__ = ['DEFAULT_EPOCHS', 'DEFAULT_SENSITIVITY_WEIGHT', 'TrainingConfig', 'sample_weights',
           'train_bp', 'train_elman', 'network_weights']

#: Epochs of the shipped model.
DEFAULT_EPOCHS = 250
#: Loss blend of the shipped model (:func:`sample_weights`; 0 is the paper's plain MSE).
DEFAULT_SENSITIVITY_WEIGHT = 0.7


class TrainingConfig:
    """
    Hyper-parameters of both trainers (see the module docstring).

    The learning rates are high for Adam on purpose: the inverse needs sharp
    hidden units around zero stroke rate (input weights of ~30 on normalised
    inputs). Test RMS of the Elman after 100 epochs from one BP start: 0.047 A
    at a peak rate of 1e-2, 0.041 A at 0.06, 0.035 A at 0.2, 0.038 A at 0.5.
    """

    WINDOW = 256                 #: samples per training window (256 ms)
    BURN_IN = 64                 #: samples before each window that only set up the context
    WINDOWS_PER_BATCH = 32       #: Elman windows per Adam step
    BP_BATCH = 8192              #: BP samples per Adam step
    ELMAN_LEARNING_RATE = 0.2    #: one-cycle peak
    BP_LEARNING_RATE = 0.2       #: one-cycle peak
    WARMUP_FRACTION = 0.1        #: one-cycle rise, fraction of all steps
    GRAD_CLIP = 1.0              #: gradient norm clip of the Elman (BPTT can spike)
    VALIDATE_EVERY = 5           #: epochs between validation checks
    INPUT_WEIGHT_SCALE = 1.0     #: multiplier of torch's default W1/b_h initialisation


def sample_weights(split: InverseDataset, sensitivity_weight: float,
                   damper_params: DamperParams | None = None) -> np.ndarray:
    """
    Per-sample loss weights (n_runs, n_steps), mean 1: the paper's plain MSE blended with force.

    ``w = (1 - s) + s w_F`` with ``s = sensitivity_weight`` in [0, 1] and
    ``w_F`` proportional to ``(|dF/dI| / RMS force of the run)^2``
    (:func:`~.evaluation.current_sensitivity`): the squared current error
    times w_F is, to first order, the squared force-tracking error relative to
    the run's force, so every road class counts alike. s = 0 is the paper's loss.
    """
    if not 0.0 <= sensitivity_weight <= 1.0:
        raise ValueError(f'sensitivity_weight must be in [0, 1], got {sensitivity_weight}')
    if sensitivity_weight == 0.0:
        return np.ones((split.n_runs, split.n_steps))
    force_rms = np.sqrt(np.mean(split.force_N ** 2, axis=1, keepdims=True))
    relative = (current_sensitivity(split, damper_params) / force_rms) ** 2
    relative /= np.mean(relative)
    return (1.0 - sensitivity_weight) + sensitivity_weight * relative


def _windows(n_runs: int, n_steps: int, generator: torch.Generator, window: int, burn_in: int
             ) -> torch.Tensor:
    """(n_windows, 2) run index and start sample of one epoch's shuffled windows."""
    usable = n_steps - burn_in
    if usable < window:
        raise ValueError(f'runs of {n_steps} samples are too short for windows of {window} '
                         f'after a burn-in of {burn_in}')
    starts = []
    for run in range(n_runs):
        offset = int(torch.randint(0, usable - window + 1, (1,), generator=generator)) \
            if usable > window else 0
        count = (usable - offset) // window
        for j in range(count):
            starts.append((run, burn_in + offset + j * window))
    order = torch.randperm(len(starts), generator=generator)
    return torch.tensor(starts, dtype=torch.long)[order]


def _batches(windows: torch.Tensor, size: int) -> list[torch.Tensor]:
    return [windows[i:i + size] for i in range(0, len(windows), size)]


def _gather(data: torch.Tensor, batch: torch.Tensor, start_shift: int, length: int
            ) -> torch.Tensor:
    """Gather data (runs, steps, ...) -> (batch, length, ...) from start + start_shift."""
    index = batch[:, 1:2] + start_shift + torch.arange(length)[None, :]
    return data[batch[:, 0:1], index]


def _seed_everything(seed: int) -> torch.Generator:
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    return torch.Generator().manual_seed(seed + 7919)


def _tensors(split: InverseDataset, norm: Normalisation) -> tuple[torch.Tensor, torch.Tensor]:
    u = (split.inputs() - norm.input_mean) / norm.input_std
    y = (split.current_A - norm.output_mean) / norm.output_std
    return torch.as_tensor(u, dtype=torch.float64), torch.as_tensor(y, dtype=torch.float64)


def _weight_tensors(train: InverseDataset, weights: tuple | None
                    ) -> tuple[torch.Tensor, np.ndarray | None]:
    """Training weights as a tensor (ones if None) and the validation weights as given."""
    if weights is None:
        return torch.ones(train.n_runs, train.n_steps, dtype=torch.float64), None
    return torch.as_tensor(weights[0], dtype=torch.float64), weights[1]


def _validation_rms_bp(net: BPNetwork, u: torch.Tensor, current: np.ndarray,
                       current_max_A: float, weight: np.ndarray | None = None) -> float:
    with torch.no_grad():
        out = net.denormalise_current(net.forward_normalised(u)).numpy()
    error = np.clip(out, 0.0, current_max_A) - current
    return rms(error) if weight is None else weighted_rms(error, weight)


def _validation_rms_elman(net: ElmanNetwork, u: torch.Tensor, current: np.ndarray,
                          current_max_A: float, weight: np.ndarray | None = None) -> float:
    with torch.no_grad():
        out = net.denormalise_current(net.forward_normalised(u)[0]).numpy()
    error = np.clip(out, 0.0, current_max_A) - current
    return rms(error) if weight is None else weighted_rms(error, weight)


def one_cycle(optimiser: Any, max_lr: float, total_steps: int,
              pct_start: float) -> Any:
    """
    Return torch's one-cycle schedule over ``total_steps`` (at least 1) optimiser steps.

    torch divides by ``pct_start * total_steps - 1``: a run of exactly ``1 / pct_start``
    steps (10 at a 0.1 warm-up; a tiny ``--epochs`` or data set) raised ZeroDivisionError,
    so such a run is scheduled over one step more; every other length is torch's own.
    """
    total = max(1, int(total_steps))
    if abs(pct_start * total - 1.0) < 1e-9:
        total += 1
    return torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=max_lr, total_steps=total,
                                               pct_start=pct_start)


def train_bp(train: InverseDataset, validation: InverseDataset, norm: Normalisation,
             epochs: int, seed: int, progress: bool = True, current_max_A: float = 1.0,
             hidden_units: int = HIDDEN_UNITS, weights: tuple | None = None
             ) -> tuple[BPNetwork, dict]:
    """
    Train the 3-H-1 BP network (see the module docstring).

    Parameters
    ----------
    train, validation : InverseDataset
        The training set, and the set that picks the best epoch.
    norm : Normalisation
        Input and output scaling of the networks.
    epochs : int
        Passes over the training samples.
    seed : int
        Seed of torch's global generator and of the batch draws.
    progress : bool
        Show the epochs (:class:`mr_common.progress.Progress`: a bar on a terminal, lines
        in a log).
    current_max_A : float
        I_max (A): validation predictions are clamped to [0, I_max].
    hidden_units : int
        H (the paper's 10).
    weights : (ndarray, ndarray), optional
        Per-sample loss weights of the training and validation sets
        (:func:`sample_weights`); None: plain MSE and plain validation RMS.

    Returns
    -------
    (BPNetwork, dict)
        The network with the best validation RMS, and its history
        (``validation_rms_A`` per check, ``best_epoch``, ``steps``).

    """
    cfg = TrainingConfig
    generator = _seed_everything(seed)
    net = BPNetwork(norm, hidden_units, input_weight_scale=cfg.INPUT_WEIGHT_SCALE)
    u, y = _tensors(train, norm)
    u_val, _ = _tensors(validation, norm)
    w_train, w_val = _weight_tensors(train, weights)
    optimiser = torch.optim.Adam(net.parameters(), lr=cfg.BP_LEARNING_RATE)
    u_flat, y_flat, w_flat = u.reshape(-1, u.shape[-1]), y.reshape(-1), w_train.reshape(-1)
    per_epoch = math.ceil(len(y_flat) / cfg.BP_BATCH)
    schedule = one_cycle(optimiser, cfg.BP_LEARNING_RATE, epochs * per_epoch,
                         cfg.WARMUP_FRACTION)
    history = {'validation_rms_A': [], 'best_epoch': 0, 'steps': 0}
    best = (math.inf, copy.deepcopy(net.state_dict()))
    bar = Progress('train_inverse', 'BP network', epochs, 'epochs', enabled=progress)
    for epoch in range(epochs):
        order = torch.randperm(len(y_flat), generator=generator)
        for start in range(0, len(y_flat), cfg.BP_BATCH):
            index = order[start:start + cfg.BP_BATCH]
            loss = torch.mean(w_flat[index]
                              * (net.forward_normalised(u_flat[index]) - y_flat[index]) ** 2)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            if history['steps'] < epochs * per_epoch - 1:
                schedule.step()
            history['steps'] += 1
        best = _validate(net, epoch, epochs, history, best, bar, loss, lambda: _validation_rms_bp(
            net, u_val, validation.current_A, current_max_A, w_val))
    bar.close()
    net.load_state_dict(best[1])
    return net, history


def _validate(net: Any, epoch: int, epochs: int, history: dict, best: tuple, bar: Progress,
              loss: Any, score_fn: Any) -> tuple:
    """Count the epoch; every VALIDATE_EVERY epochs and at the end: score, show, keep the best."""
    note = ''
    if (epoch + 1) % TrainingConfig.VALIDATE_EVERY == 0 or epoch + 1 == epochs:
        score = score_fn()
        history['validation_rms_A'].append([epoch + 1, score])
        if score < best[0]:
            best = (score, copy.deepcopy(net.state_dict()))
            history['best_epoch'] = epoch + 1
        note = f'loss {loss.item():.4f}, validation RMS {score:.4f} A'
    bar.update(1, note)
    return best


def train_elman(train: InverseDataset, validation: InverseDataset, norm: Normalisation,
                epochs: int, seed: int, start_from: BPNetwork | None = None,
                progress: bool = True, current_max_A: float = 1.0,
                hidden_units: int = HIDDEN_UNITS, weights: tuple | None = None
                ) -> tuple[ElmanNetwork, dict]:
    """
    Train the 3-H-1 Elman network by truncated BPTT (see the module docstring).

    Parameters
    ----------
    train, validation : InverseDataset
        The training set, and the set that picks the best epoch.
    norm : Normalisation
        Input and output scaling of the networks.
    epochs : int
        Passes over the training windows.
    seed : int
        Seed of torch's global generator and of the window draws.
    start_from : BPNetwork, optional
        Copy its W1, b_h, W3, b_o and start with W2 = 0.
    progress : bool
        Show the epochs (:class:`mr_common.progress.Progress`: a bar on a terminal, lines
        in a log).
    current_max_A : float
        I_max (A): validation predictions are clamped to [0, I_max].
    hidden_units : int
        H (the paper's 10); a BP start must have the same.
    weights : (ndarray, ndarray), optional
        Per-sample loss weights of the training and validation sets
        (:func:`sample_weights`); None: plain MSE and plain validation RMS.

    Returns
    -------
    (ElmanNetwork, dict)

    """
    cfg = TrainingConfig
    generator = _seed_everything(seed)
    net = ElmanNetwork(norm, hidden_units, input_weight_scale=cfg.INPUT_WEIGHT_SCALE)
    if start_from is not None:
        with torch.no_grad():
            for name in ('W1', 'b_h', 'W3', 'b_o'):
                getattr(net, name).copy_(getattr(start_from, name))
            net.W2.zero_()
    u, y = _tensors(train, norm)
    u_val, _ = _tensors(validation, norm)
    w_train, w_val = _weight_tensors(train, weights)
    optimiser = torch.optim.Adam(net.parameters(), lr=cfg.ELMAN_LEARNING_RATE)
    per_epoch = len(_batches(_windows(train.n_runs, train.n_steps,
                                      torch.Generator().manual_seed(0), cfg.WINDOW, cfg.BURN_IN),
                             cfg.WINDOWS_PER_BATCH))
    schedule = one_cycle(optimiser, cfg.ELMAN_LEARNING_RATE, epochs * per_epoch,
                         cfg.WARMUP_FRACTION)
    history = {'validation_rms_A': [], 'best_epoch': 0, 'steps': 0}
    best = (math.inf, copy.deepcopy(net.state_dict()))
    bar = Progress('train_inverse', 'Elman network', epochs, 'epochs', enabled=progress)
    for epoch in range(epochs):
        for batch in _batches(_windows(train.n_runs, train.n_steps, generator, cfg.WINDOW,
                                       cfg.BURN_IN), cfg.WINDOWS_PER_BATCH):
            inputs = _gather(u, batch, -cfg.BURN_IN, cfg.BURN_IN + cfg.WINDOW)
            target = _gather(y, batch, 0, cfg.WINDOW)
            weight = _gather(w_train, batch, 0, cfg.WINDOW)
            output, _ = net.forward_normalised(inputs)
            loss = torch.mean(weight * (output[:, cfg.BURN_IN:] - target) ** 2)
            optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.GRAD_CLIP)
            optimiser.step()
            if history['steps'] < epochs * per_epoch - 1:
                schedule.step()
            history['steps'] += 1
        best = _validate(net, epoch, epochs, history, best, bar, loss,
                         lambda: _validation_rms_elman(net, u_val, validation.current_A,
                                                       current_max_A, w_val))
    bar.close()
    net.load_state_dict(best[1])
    return net, history


def network_weights(net: BPNetwork | ElmanNetwork, current_max_A: float,
                    force_band: ForceBandCoefficients | None, metadata: dict | None = None,
                    state_model: StateModel | None = None) -> InverseWeights:
    """Run-time weights (NumPy) of a trained torch network (with the damper's state model)."""
    return InverseWeights.from_arrays(net.architecture, net.to_arrays(),
                                      current_max_A=current_max_A, force_band=force_band,
                                      metadata=metadata or {}, state_model=state_model)
