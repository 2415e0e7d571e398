# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Elman and BP inverse networks of the MR damper in torch (the paper's section 3.2).

Both networks are 3-10-1: inputs stroke (m), stroke rate (m/s) and force (N),
each normalised as ``(u - input_mean) / input_std``; ten sigmoid hidden
units; one linear output, the normalised current, de-normalised as
``y * output_std + output_mean`` (A). Clamping to [0, I_max] is the runtime's
job (:mod:`.runtime`), not the network's, so training sees the raw output.

Elman network, the paper's Eqs (2)-(5), per sample t::

    u_t   = (input_t - input_mean) / input_std                       (3,)
    h_t   = sigmoid(W1 u_t + W2 h_{t-1} + b_h)                       (10,)   Eqs (2), (3), (4)
    y_t   = W3 h_t + b_o                                             (1,)    Eq. (5)
    I_t   = y_t * output_std + output_mean                           A

with the context layer h_{t-1} = the previous hidden state and h_0 = 0 after
a reset. The BP network is the same without the context term ``W2 h_{t-1}``.

Why the Elman is run through ``torch.nn.RNN``: a Python loop over 1 ms
samples costs ~0.2 ms per sample of a training window; the fused tanh RNN
kernel runs the same recurrence five times faster. The sigmoid recurrence
maps onto it exactly: with sigmoid(a) = (1 + tanh(a / 2)) / 2 and
g = 2 h - 1 = tanh(a / 2),

    g_t = tanh(W1/2 u_t + W2/4 g_{t-1} + (b_h/2 + W2 1/4)),    h_t = (1 + g_t) / 2,

so the parameters stay the paper's (W1, W2, b_h, W3, b_o) and only the
kernel's weights are derived from them, differentiably.
:meth:`ElmanNetwork.forward_reference` is the plain Eq. (2)-(5) loop; a test
holds the two equal.
"""
from __future__ import annotations

from dataclasses import dataclass
import functools

import numpy as np
from numpy.typing import NDArray
import torch
from torch import nn
from torch.func import functional_call

__all__ = ['HIDDEN_UNITS', 'N_INPUTS', 'Normalisation', 'ElmanNetwork', 'BPNetwork']

#: Hidden units of both networks (the paper's b = 10).
HIDDEN_UNITS = 10
#: Inputs: stroke, stroke rate, force.
N_INPUTS = 3
#: Smallest input/output scale, so a constant column cannot divide by zero.
_MIN_STD = 1e-12


@dataclass(frozen=True)
class Normalisation:
    """
    Affine input and output scaling, fitted on the training set.

    Attributes
    ----------
    input_mean, input_std : ndarray, shape (3,)
        Per-input mean and standard deviation (m, m/s, N).
    output_mean, output_std : float
        Mean and standard deviation of the current (A).

    """

    input_mean: NDArray[np.float64]
    input_std: NDArray[np.float64]
    output_mean: float
    output_std: float

    @classmethod
    def fit(cls, inputs: NDArray[np.float64], current_A: NDArray[np.float64]) -> 'Normalisation':
        """Fit on training inputs of shape (..., 3) and currents of shape (...)."""
        flat = np.asarray(inputs, dtype=float).reshape(-1, N_INPUTS)
        current = np.asarray(current_A, dtype=float).ravel()
        return cls(input_mean=flat.mean(axis=0), input_std=np.maximum(flat.std(axis=0), _MIN_STD),
                   output_mean=float(current.mean()),
                   output_std=float(max(current.std(), _MIN_STD)))


class _InverseNetworkBase(nn.Module):
    """Shared parameters and normalisation of the Elman and BP networks."""

    has_context: bool = False

    def __init__(self, normalisation: Normalisation, hidden_units: int = HIDDEN_UNITS,
                 input_weight_scale: float = 1.0) -> None:
        super().__init__()
        self.hidden_units = int(hidden_units)
        # torch's default Linear initialisation (uniform +-1/sqrt(fan_in)) drawn from the
        # global generator, so torch.manual_seed makes the start reproducible.
        hidden = nn.Linear(N_INPUTS, hidden_units, dtype=torch.float64)
        output = nn.Linear(hidden_units, 1, dtype=torch.float64)
        # input_weight_scale > 1 starts the hidden units in their non-linear range: the current
        # is uncorrelated with every input taken linearly (it depends on sign(rate) * force),
        # so near-linear units start on a plateau where the gradient is almost zero.
        self.W1 = nn.Parameter(input_weight_scale * hidden.weight.detach().clone())  # (H, 3)
        self.b_h = nn.Parameter(input_weight_scale * hidden.bias.detach().clone())   # (H,)
        self.W3 = nn.Parameter(output.weight.detach().clone())      # (1, H)
        self.b_o = nn.Parameter(output.bias.detach().clone())       # (1,)
        self.register_buffer('input_mean', torch.as_tensor(normalisation.input_mean,
                                                           dtype=torch.float64).clone())
        self.register_buffer('input_std', torch.as_tensor(normalisation.input_std,
                                                          dtype=torch.float64).clone())
        self.register_buffer('output_mean', torch.tensor(float(normalisation.output_mean),
                                                         dtype=torch.float64))
        self.register_buffer('output_std', torch.tensor(float(normalisation.output_std),
                                                        dtype=torch.float64))

    @property
    def normalisation(self) -> Normalisation:
        return Normalisation(self.input_mean.numpy().copy(), self.input_std.numpy().copy(),
                             float(self.output_mean), float(self.output_std))

    def normalise_inputs(self, inputs: torch.Tensor) -> torch.Tensor:
        """(..., 3) physical inputs -> normalised inputs."""
        return (inputs - self.input_mean) / self.input_std

    def normalise_current(self, current_A: torch.Tensor) -> torch.Tensor:
        """Map current (A) -> normalised network target."""
        return (current_A - self.output_mean) / self.output_std

    def denormalise_current(self, output: torch.Tensor) -> torch.Tensor:
        """Normalised network output -> current (A), not clamped."""
        return output * self.output_std + self.output_mean

    def to_arrays(self) -> dict[str, NDArray[np.float64]]:
        """Weights and normalisation as plain float64 NumPy arrays (the weight-file layout)."""
        arrays = {name: getattr(self, name).detach().numpy().astype(np.float64).copy()
                  for name in ('W1', 'b_h', 'W3', 'b_o')}
        if self.has_context:
            arrays['W2'] = self.W2.detach().numpy().astype(np.float64).copy()
        arrays.update(input_mean=self.input_mean.numpy().copy(),
                      input_std=self.input_std.numpy().copy(),
                      output_mean=np.asarray(float(self.output_mean)),
                      output_std=np.asarray(float(self.output_std)))
        return arrays


class BPNetwork(_InverseNetworkBase):
    """
    3-10-1 feed-forward (BP) network: sigmoid hidden layer, linear output.

    Parameters
    ----------
    normalisation : Normalisation
    hidden_units : int

    """

    has_context = False
    architecture = 'bp'

    def forward_normalised(self, u: torch.Tensor) -> torch.Tensor:
        """Normalised inputs (..., 3) -> normalised output (...)."""
        hidden = torch.sigmoid(u @ self.W1.T + self.b_h)
        return (hidden @ self.W3.T + self.b_o)[..., 0]

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """Physical inputs (..., 3) -> current (A) of shape (...), not clamped."""
        return self.denormalise_current(self.forward_normalised(self.normalise_inputs(inputs)))


@functools.lru_cache(maxsize=None)
def _rnn_kernel(hidden_units: int) -> nn.RNN:
    """
    Return a tanh ``nn.RNN`` used only as a kernel; its own weights are never used.

    Built under a forked RNG so creating it does not shift the global random
    stream (two trainings with one seed must draw the same numbers whether or
    not the kernel already exists in the process).
    """
    with torch.random.fork_rng(devices=[]):
        kernel = nn.RNN(N_INPUTS, hidden_units, nonlinearity='tanh', batch_first=True,
                        dtype=torch.float64)
    for parameter in kernel.parameters():
        parameter.requires_grad_(False)
    return kernel


class ElmanNetwork(_InverseNetworkBase):
    """
    3-10-1 Elman network, the paper's Eqs (2)-(5) (see the module docstring).

    Parameters
    ----------
    normalisation : Normalisation
    hidden_units : int

    """

    has_context = True
    architecture = 'elman'

    def __init__(self, normalisation: Normalisation, hidden_units: int = HIDDEN_UNITS,
                 input_weight_scale: float = 1.0) -> None:
        super().__init__(normalisation, hidden_units, input_weight_scale)
        recurrent = nn.Linear(hidden_units, hidden_units, bias=False, dtype=torch.float64)
        self.W2 = nn.Parameter(recurrent.weight.detach().clone())   # (H, H)

    def initial_context(self, batch: int) -> torch.Tensor:
        """Context after a reset: h_0 = 0, shape (batch, H)."""
        return torch.zeros(batch, self.hidden_units, dtype=torch.float64)

    def forward_normalised(self, u: torch.Tensor, context: torch.Tensor | None = None
                           ) -> tuple[torch.Tensor, torch.Tensor]:
        """
        Run the recurrence over normalised inputs.

        Parameters
        ----------
        u : Tensor, shape (batch, T, 3)
            Normalised inputs, time along axis 1.
        context : Tensor, shape (batch, H), optional
            h_{-1}, the context before the first sample (default: reset, zeros).

        Returns
        -------
        output : Tensor, shape (batch, T)
            Normalised network output.
        last_hidden : Tensor, shape (batch, H)
            h of the last sample, the context for a following window.

        """
        if context is None:
            context = self.initial_context(u.shape[0])
        weights = {
            'weight_ih_l0': 0.5 * self.W1,
            'weight_hh_l0': 0.25 * self.W2,
            'bias_ih_l0': 0.5 * self.b_h + 0.25 * self.W2.sum(dim=1),
            'bias_hh_l0': torch.zeros_like(self.b_h),
        }
        g, g_last = functional_call(_rnn_kernel(self.hidden_units), weights,
                                    (u, (2.0 * context - 1.0).unsqueeze(0)))
        hidden = 0.5 * (g + 1.0)
        return (hidden @ self.W3.T + self.b_o)[..., 0], 0.5 * (g_last[0] + 1.0)

    def forward(self, inputs: torch.Tensor, context: torch.Tensor | None = None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Physical inputs (batch, T, 3) -> current (A) (batch, T), not clamped, and last h."""
        output, last = self.forward_normalised(self.normalise_inputs(inputs), context)
        return self.denormalise_current(output), last

    def forward_reference(self, inputs: torch.Tensor, context: torch.Tensor | None = None
                          ) -> tuple[torch.Tensor, torch.Tensor]:
        """Run the paper's Eqs (2)-(5) as a plain loop (slow; the reference for tests)."""
        u = self.normalise_inputs(inputs)
        hidden = self.initial_context(u.shape[0]) if context is None else context
        outputs = []
        for t in range(u.shape[1]):
            hidden = torch.sigmoid(u[:, t] @ self.W1.T + hidden @ self.W2.T + self.b_h)
            outputs.append((hidden @ self.W3.T + self.b_o)[:, 0])
        return self.denormalise_current(torch.stack(outputs, dim=1)), hidden
