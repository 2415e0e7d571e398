# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Run-time inverse model in NumPy: force request -> coil current (ROS node, simulator).

Common interface (what the controller, the simulator and the ROS node call)::

    model = load_inverse()                     # shipped Elman; batch from the first call
    current_A = model.predict(stroke_m, stroke_rate_m_per_s, force_request_N)  # (batch,)
    model.reset()                              # or model.reset(rows)

``predict`` takes arrays of shape (batch,) (or scalars, broadcast), carries
the Elman context from call to call (one call per 1 ms sample, the rate it
was trained at) and returns currents in [0, I_max]. No torch is imported.

Equations (the paper's Eqs 2-5), per batch row::

    u_t = (input_t - input_mean) / input_std           input_t = (stroke, rate, force)
    h_t = sigmoid(W1 u_t + W2 h_{t-1} + b_h)           h_{-1} = 0 after reset; BP: no W2 term
    y_t = (W3 h_t + b_o) * output_std + output_mean    A, the network output
    I_t = clip(y_t, 0, I_max)

These equations are written twice, as they should be: :func:`elman_step`
(and :meth:`QuasiStaticForceBand.decide`) is the vectorised NumPy reference,
used for batches; :func:`mr_inverse_model.kernels.network_current` (with
:func:`~mr_inverse_model.kernels.band_decision`) is its compiled one-sample
twin, used for a batch of one (the ROS node) and by the fused closed loop of
``mr_suspension_control``. A test holds the two equal, and both agree with
the torch networks to ~1e-15.

Guards
------
* A row whose inputs are not all finite gets the fail-safe 0 A, and its
  context is left as it was (the bad sample does not enter the memory).
* Finite inputs are clipped to ``input_mean +- 1e6 input_std`` before the
  product, so absurdly large values cannot overflow into inf - inf = NaN.
* With ``enforce_force_band`` (default on) the quasi-static force band of the
  damper decides the requests the network should not answer:

  - a request that does not ask the damper to dissipate (F * rate <= 0,
    which includes 0 N and a stroke rate of exactly 0) or that lies on the
    far side of the 0 A force (``sign(rate) F <= sign(rate) F(0 A)``) -> exactly 0 A;
  - a request at or beyond the I_max force -> exactly I_max.

  The band is ``F(I) = c0(I) rate + k0(I) stroke + alpha(I) z_sat(I) sign(rate)``,
  the Bouc-Wen force once z has saturated (a few hundredths of a mm of
  stroke after a reversal), from the damper parameters stored with the
  weights. The run time sees only stroke, rate and request, not z, so the
  true band differs from it just after a reversal, where the real 0 A force
  is lower. On the shipped model's test set (requests the damper did give)
  the rules override 6 % of the samples with 0 A; the force-tracking error
  goes from 14.1 N to 15.3 N RMS, since there the force hardly depends on the
  current. A tanh-smoothed band (rate scales of 5-40 mm/s) was worse
  (15.5-20 N): it also lowers the I_max force and sends valid requests to I_max.

Network outputs outside [0, I_max] are clamped; ``last_raw_output`` and
``last_decision`` tell which rows were clamped or decided by the band.

State model
-----------
Weights trained for a Spencer damper carry that damper
(:class:`~.state_model.StateModel`): each row then also carries the
damper's internal state (z, w, previous stroke), advanced with its own
commands, and answers with the command whose force at that state is the
request (:mod:`.state_model`; ``DECISION_MODEL``). The network still steps
every sample; its answer (band rules included) is kept where the force
hardly depends on the command. A request beyond the damper's force at 0 or
at the maximum gets that end (``DECISION_BAND_ZERO`` / ``DECISION_BAND_MAX``).
The state model supersedes the quasi-static band rules, which stand in for
the state the network does not see. ``reset`` resets that state to rest.
Both paths run the compiled step (:func:`.kernels.inverse_current` for one
damper, :func:`.kernels.state_model_rows` for a batch); its NumPy reference,
:func:`~.state_model.state_model_step`, is held equal to it by a test.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kernels
from .state_model import MODEL_NEAREST, MODEL_TIE, STATE_SIZE
from .weight_files import (default_weights_path, ForceBandCoefficients, InverseModelError,
                           InverseWeights, load_weights)

__all__ = [
    'InverseModelError', 'InverseWeights', 'ForceBandCoefficients', 'QuasiStaticForceBand',
    'NetworkInverse', 'ElmanInverse', 'BPInverse', 'load_inverse', 'elman_step', 'bp_step',
    'DECISION_NETWORK', 'DECISION_CLAMPED', 'DECISION_BAND_ZERO',
    'DECISION_BAND_MAX', 'DECISION_NOT_FINITE', 'DECISION_MODEL',
]

#: ``last_decision`` codes: which rule produced a row's current.
DECISION_NETWORK = 0       #: the network's output, inside [0, I_max]
DECISION_CLAMPED = 1       #: the network's output, clamped to 0 or I_max
DECISION_BAND_ZERO = 2     #: the force band: request not reachable above 0 A -> 0 A
DECISION_BAND_MAX = 3      #: the force band: request at/beyond the I_max force -> I_max
DECISION_NOT_FINITE = 4    #: a NaN/inf input -> fail-safe 0 A
DECISION_MODEL = 5         #: the state model's command at the reconstructed state
#: Inputs are clipped to mean +- this many standard deviations (overflow guard only).
INPUT_CLIP_STD = 1e6


def _sigmoid(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Logistic function without overflow warnings (via tanh)."""
    return 0.5 * (1.0 + np.tanh(0.5 * a))


def elman_step(inputs: ArrayLike, context: ArrayLike, arrays: dict[str, NDArray[np.float64]]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    One Elman step, the paper's Eqs (2)-(5), on plain arrays (the reference to port).

    Parameters
    ----------
    inputs : array_like, shape (batch, 3)
        Stroke (m), stroke rate (m/s), force (N).
    context : array_like, shape (batch, H)
        h_{t-1}, the previous hidden state (zeros after a reset).
    arrays : dict
        ``InverseWeights.arrays()``: W1 (H, 3), W2 (H, H), b_h (H,), W3 (1, H),
        b_o (1,), input_mean (3,), input_std (3,), output_mean (), output_std ().

    Returns
    -------
    current : ndarray, shape (batch,)
        Network output (A), *not* clamped.
    hidden : ndarray, shape (batch, H)
        h_t, the next step's context.

    """
    u = (np.asarray(inputs, dtype=float) - arrays['input_mean']) / arrays['input_std']
    hidden = _sigmoid(u @ arrays['W1'].T + np.asarray(context, dtype=float) @ arrays['W2'].T
                      + arrays['b_h'])
    output = hidden @ arrays['W3'].T + arrays['b_o']
    return output[:, 0] * arrays['output_std'] + arrays['output_mean'], hidden


def bp_step(inputs: ArrayLike, arrays: dict[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    """Run the BP network on plain arrays: inputs (batch, 3) -> current (batch,) (A), unclamped."""
    u = (np.asarray(inputs, dtype=float) - arrays['input_mean']) / arrays['input_std']
    hidden = _sigmoid(u @ arrays['W1'].T + arrays['b_h'])
    return (hidden @ arrays['W3'].T + arrays['b_o'])[:, 0] * arrays['output_std'] \
        + arrays['output_mean']


class QuasiStaticForceBand:
    """
    The damper's quasi-static force at 0 A and at I_max, and the band rules.

    ``F(I) = c0(I) rate + k0(I) stroke + friction(I) h(rate)`` with
    ``h = sign(rate)`` (``rate_scale_m_per_s = 0``) or ``h = tanh(rate / rate_scale)``,
    which lowers the hysteretic part near a reversal, where z has not settled yet
    and the real 0 A force lies below the settled one.

    Parameters
    ----------
    coefficients : ForceBandCoefficients
    current_max_A : float
    rate_scale_m_per_s : float
        0 for a sharp sign(rate), else the tanh rate scale (m/s).

    """

    def __init__(self, coefficients: ForceBandCoefficients, current_max_A: float,
                 rate_scale_m_per_s: float = 0.0) -> None:
        if not (math.isfinite(rate_scale_m_per_s) and rate_scale_m_per_s >= 0.0):
            raise ValueError(f'rate_scale_m_per_s must be >= 0, got {rate_scale_m_per_s}')
        self.coefficients = coefficients
        self.current_max_A = float(current_max_A)
        self.rate_scale_m_per_s = float(rate_scale_m_per_s)
        (self._c_lo, self._c_hi) = coefficients.viscous_N_s_per_m
        (self._k_lo, self._k_hi) = coefficients.stiffness_N_per_m
        (self._f_lo, self._f_hi) = coefficients.friction_N

    @classmethod
    def from_band(cls, band: ArrayLike, current_max_A: float, rate_scale_m_per_s: float = 0.0
                  ) -> 'QuasiStaticForceBand':
        """From a damper's band vector (``BoucWenDamper.quasi_static_band()``, shape (6,))."""
        return cls(ForceBandCoefficients.from_band(band), current_max_A, rate_scale_m_per_s)

    def vector(self) -> NDArray[np.float64]:
        """Return the (7,) band vector of :mod:`.kernels`: the damper's six numbers, the scale."""
        return np.append(self.coefficients.vector(), self.rate_scale_m_per_s)

    def _hysteresis_shape(self, speed: NDArray[np.float64]) -> NDArray[np.float64]:
        """h(|rate|) for |rate| >= 0: 1 (sign) or tanh(|rate| / scale); 0 at rate 0."""
        if self.rate_scale_m_per_s == 0.0:
            return (speed > 0.0).astype(float)
        return np.tanh(speed / self.rate_scale_m_per_s)

    def bounds(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Quasi-static force (N) at 0 A and at I_max.

        Parameters
        ----------
        stroke_m, stroke_rate_m_per_s : array_like, shape (batch,)
            Stroke (m) and stroke rate (m/s).

        Returns
        -------
        force_0A_N, force_max_N : ndarray, shape (batch,)

        """
        x = np.asarray(stroke_m, dtype=float)
        v = np.asarray(stroke_rate_m_per_s, dtype=float)
        h = np.sign(v) * self._hysteresis_shape(np.abs(v))
        return (self._c_lo * v + self._k_lo * x + self._f_lo * h,
                self._c_hi * v + self._k_hi * x + self._f_hi * h)

    def decide(self, stroke_m: NDArray[np.float64], stroke_rate_m_per_s: NDArray[np.float64],
               force_request_N: NDArray[np.float64]
               ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Rows the band sets to 0 A and rows it sets to I_max (disjoint), shape (batch,)."""
        force_0A, force_max = self.bounds(stroke_m, stroke_rate_m_per_s)
        # In the frame where the rate is positive the force grows with the current; a sign
        # flip is exact, so these are the edges :func:`.kernels.band_decision` computes.
        s = np.sign(stroke_rate_m_per_s)
        work = s * force_request_N
        low = s * force_0A
        high = s * force_max
        # Within BAND_EDGE_TOLERANCE_N of an edge counts as on it: a law that clips its request
        # to the band computes the edge with its own rounding, and a 1e-13 N miss must not
        # hand a request the law meant as "0 A" to the network.
        zero = (work <= 0.0) | (work <= low + kernels.BAND_EDGE_TOLERANCE_N)
        full = (work >= high - kernels.BAND_EDGE_TOLERANCE_N) & ~zero
        return zero, full

    def decide_scalar(self, stroke_m: float, stroke_rate_m_per_s: float, force_request_N: float
                      ) -> int:
        """
        Decide one request through the compiled twin of :meth:`decide`.

        Returns 0 (network), 1 (-> 0 A) or 2 (-> I_max).
        """
        return int(kernels.band_decision(self.vector(), float(stroke_m),
                                         float(stroke_rate_m_per_s), float(force_request_N)))


class NetworkInverse:
    """
    Run time shared by the Elman and BP inverses (use :class:`ElmanInverse`, :class:`BPInverse`).

    Parameters
    ----------
    weights : InverseWeights
    batch : int or None
        Number of dampers served by one call (rows of the inputs). ``None``
        (the default): taken from the first call, and a later call with a
        different number of rows starts a new batch of that size from a reset
        context (a new set of dampers). An int is strict: other sizes raise.
    enforce_force_band : bool
        Apply the quasi-static band rules of the module docstring (needs the
        band in the weights or ``force_band``).
    force_band : QuasiStaticForceBand, optional
        Overrides the band stored with the weights (another damper's parameters).

    """

    architecture = ''

    def __init__(self, weights: InverseWeights, batch: int | None = None,
                 enforce_force_band: bool = True,
                 force_band: QuasiStaticForceBand | None = None) -> None:
        if weights.architecture != self.architecture:
            raise InverseModelError(f'{weights.source}: holds a {weights.architecture} network, '
                                    f'not {self.architecture}')
        if batch is not None and int(batch) < 1:
            raise ValueError(f'batch must be >= 1 or None, got {batch}')
        self.weights = weights
        self.auto_batch = batch is None
        self.current_max_A = float(weights.current_max_A)
        if force_band is None and weights.force_band is not None:
            force_band = QuasiStaticForceBand(weights.force_band, self.current_max_A)
        if enforce_force_band and force_band is None:
            raise InverseModelError(f'{weights.source}: enforce_force_band needs a force band; '
                                    f'the weights carry none, pass force_band=')
        self.force_band = force_band
        self.enforce_force_band = bool(enforce_force_band)
        self._paper = weights.arrays()
        hidden = weights.hidden_units
        self._paper.setdefault('W2', np.zeros((hidden, hidden)))  # BP: no context term
        bound = INPUT_CLIP_STD * weights.input_std
        self._input_low = weights.input_mean - bound
        self._input_high = weights.input_mean + bound
        band = force_band.vector() if force_band is not None else np.zeros(7)
        self.state_model = weights.state_model
        self.arrays = kernels.NetworkArrays(
            w_in=np.ascontiguousarray(self._paper['W1']),
            w_ctx=np.ascontiguousarray(self._paper['W2']),
            b_h=np.ascontiguousarray(weights.b_h), w_out=np.ascontiguousarray(weights.W3[0]),
            b_out=float(weights.b_o[0]), in_offset=np.ascontiguousarray(weights.input_mean),
            in_scale=np.ascontiguousarray(weights.input_std),
            in_low=np.ascontiguousarray(self._input_low),
            in_high=np.ascontiguousarray(self._input_high),
            out_offset=float(weights.output_mean), out_scale=float(weights.output_std),
            current_max=self.current_max_A, gate=self.enforce_force_band,
            band=np.ascontiguousarray(band),
            model=(kernels.NO_MODEL if self.state_model is None else self.state_model.vector()))
        self._packed = kernels.pack(self.arrays)  # what predict_one passes (one argument)
        self._allocate(1 if batch is None else int(batch))
        # Compile (or load from the cache) the one-sample kernel now, not in the first sample.
        kernels.inverse_current_packed(self._packed, np.zeros(hidden), np.zeros(hidden),
                                       np.zeros(STATE_SIZE), 0.0, 0.0, 0.0)

    def _allocate(self, batch: int) -> None:
        """State buffers for ``batch`` rows, context reset."""
        self.batch = int(batch)
        hidden = self.weights.hidden_units
        self._h = np.zeros((self.batch, hidden))     # the context h_{t-1}, paper's form
        self._h_one = self._h[0]                      # view: the batch-1 path's context
        self._h_new = np.zeros(hidden)                # scratch of the compiled step
        self._s = np.zeros((self.batch, STATE_SIZE))  # state model: z, w (mm), last stroke (m)
        self._s_one = self._s[0]
        # What the last call did; see last_decision (arrays of shape (batch,)).
        self._last_raw = np.zeros(self.batch)
        self._last_decision = np.zeros(self.batch, dtype=np.int8)

    # -- state -------------------------------------------------------------------------------
    def reset(self, rows: ArrayLike | None = None) -> None:
        """
        Clear the context (h = 0) and the state model's state of all rows, or of ``rows``.

        ``rows``: indices or a boolean mask. The state model's state goes back to rest.
        """
        if rows is None:
            self._h[:] = 0.0
            self._s[:] = 0.0
        else:
            self._h[np.asarray(rows)] = 0.0
            self._s[np.asarray(rows)] = 0.0

    @property
    def context(self) -> NDArray[np.float64]:
        """Context h_{t-1} of the next call, the paper's form, shape (batch, H) (a copy)."""
        return self._h.copy()

    @context.setter
    def context(self, value: ArrayLike) -> None:
        self._h[:] = np.broadcast_to(np.asarray(value, dtype=float), self._h.shape)

    @property
    def last_raw_output(self) -> NDArray[np.float64]:
        """Network output (A) of the last call before clamping and band rules (0 for bad rows)."""
        return self._last_raw.copy()

    @property
    def last_decision(self) -> NDArray[np.int8]:
        """``DECISION_*`` code of every row of the last call, shape (batch,)."""
        return self._last_decision.copy()

    @property
    def gate(self) -> bool:
        """Whether the force-band rules are on (``enforce_force_band``)."""
        return self.enforce_force_band

    # -- inference ---------------------------------------------------------------------------
    def predict(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike,
                force_request_N: ArrayLike) -> NDArray[np.float64]:
        """
        Return the current (A) answering a force request, one sample per call.

        Parameters
        ----------
        stroke_m : array_like, shape (batch,) or scalar
            Damper extension x_b - x_w (m).
        stroke_rate_m_per_s : array_like, shape (batch,) or scalar
            Its rate (m/s).
        force_request_N : array_like, shape (batch,) or scalar
            Desired damper force resisting extension (N).

        Returns
        -------
        ndarray, shape (batch,)
            Coil current in [0, I_max] (A); 0 A for rows with a non-finite input.

        """
        if self.batch == 1:
            x = np.asarray(stroke_m, dtype=float)
            v = np.asarray(stroke_rate_m_per_s, dtype=float)
            f = np.asarray(force_request_N, dtype=float)
            if x.size == 1 and v.size == 1 and f.size == 1:
                return np.array([self.predict_one(float(x.reshape(-1)[0]),
                                                  float(v.reshape(-1)[0]),
                                                  float(f.reshape(-1)[0]))])
        if self.auto_batch:
            rows = int(np.prod(np.broadcast_shapes(
                np.shape(stroke_m), np.shape(stroke_rate_m_per_s), np.shape(force_request_N))))
            if rows != self.batch and rows >= 1:
                self._allocate(rows)
                if rows == 1:
                    return self.predict(stroke_m, stroke_rate_m_per_s, force_request_N)
        return self._predict_batch(stroke_m, stroke_rate_m_per_s, force_request_N)

    __call__ = predict

    def _predict_batch(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike,
                       force_request_N: ArrayLike) -> NDArray[np.float64]:
        """
        Run the NumPy reference path.

        That is :func:`elman_step` and :meth:`QuasiStaticForceBand.decide`.
        """
        try:
            u = np.empty((self.batch, 3))
            u[:, 0] = stroke_m
            u[:, 1] = stroke_rate_m_per_s
            u[:, 2] = force_request_N
        except (ValueError, TypeError) as exc:
            raise ValueError(f'predict expects stroke, stroke rate and force request of shape '
                             f'({self.batch},) or scalars: {exc}') from None
        bad = ~np.isfinite(u).all(axis=1)
        u[bad] = 0.0
        np.clip(u, self._input_low, self._input_high, out=u)
        raw, hidden = elman_step(u, self._h, self._paper)
        self._h[~bad] = hidden[~bad]  # a bad sample does not enter the memory
        current = np.minimum(np.maximum(raw, 0.0), self.current_max_A)
        decision = np.where(current != raw, DECISION_CLAMPED, DECISION_NETWORK).astype(np.int8)
        if self.enforce_force_band:
            zero, full = self.force_band.decide(u[:, 0], u[:, 1], u[:, 2])
            current = np.where(zero, 0.0, np.where(full, self.current_max_A, current))
            decision[zero] = DECISION_BAND_ZERO
            decision[full] = DECISION_BAND_MAX
        if self.state_model is not None:
            current, decision = self._state_model_rows(u, bad, current, decision)
        current[bad] = 0.0
        raw[bad] = 0.0
        decision[bad] = DECISION_NOT_FINITE
        self._last_raw, self._last_decision = raw, decision
        return current

    def _state_model_rows(self, u: NDArray[np.float64], bad: NDArray[np.bool_],
                          current: NDArray[np.float64], decision: NDArray[np.int8]
                          ) -> tuple[NDArray[np.float64], NDArray[np.int8]]:
        """
        Overrule the network with the state model on the finite rows.

        By the compiled rows loop (:func:`.kernels.state_model_rows`): the NumPy reference
        :func:`~.state_model.state_model_step`, held equal to it by a test, takes ~4 ms a
        call on a batch of six, too slow for the evaluation's 10^4-sample runs.
        """
        good = ~bad
        state = np.ascontiguousarray(self._s[good])
        rows = state.shape[0]
        command, how = np.empty(rows), np.empty(rows, dtype=np.int8)
        kernels.state_model_rows(self.arrays.model, state, *(np.ascontiguousarray(u[good, i])
                                                             for i in range(3)),
                                 np.ascontiguousarray(current[good]), command, how)
        self._s[good] = state
        model_code = np.where(how == MODEL_NEAREST, np.where(
            command == 0.0, DECISION_BAND_ZERO, np.where(
                command == self.state_model.current_max, DECISION_BAND_MAX, DECISION_MODEL)),
            DECISION_MODEL)
        keep = how == MODEL_TIE
        current = current.copy()
        decision = decision.copy()
        current[good] = np.where(keep, current[good], command)
        decision[good] = np.where(keep, decision[good], model_code).astype(np.int8)
        return current, decision

    def predict_one(self, stroke_m: float, stroke_rate_m_per_s: float,
                    force_request_N: float) -> float:
        """One sample on floats (batch 1; what the ROS node calls), by the compiled kernel."""
        if self.batch != 1:
            raise ValueError(f'predict_one serves a batch of one; this model has {self.batch}')
        current, raw, code = kernels.inverse_current_packed(self._packed, self._h_one,
                                                            self._h_new, self._s_one, stroke_m,
                                                            stroke_rate_m_per_s, force_request_N)
        self._last_raw[0] = raw
        self._last_decision[0] = _DECISIONS[code] if code != kernels.BAND_NETWORK or \
            current == raw else DECISION_CLAMPED
        return current


#: Kernel decision code -> ``DECISION_*``.
_DECISIONS = {kernels.BAND_NETWORK: DECISION_NETWORK, kernels.BAND_ZERO: DECISION_BAND_ZERO,
              kernels.BAND_MAX: DECISION_BAND_MAX, kernels.NOT_FINITE: DECISION_NOT_FINITE,
              kernels.MODEL: DECISION_MODEL}


class ElmanInverse(NetworkInverse):
    """Elman (3-10-1, context = previous hidden state) inverse of the MR damper. See the module."""

    architecture = 'elman'


class BPInverse(NetworkInverse):
    """BP (3-10-1 feed-forward) inverse of the MR damper; memoryless, ``reset`` is a no-op."""

    architecture = 'bp'


def load_inverse(path: str | Path | None = None, batch: int | None = None,
                 enforce_force_band: bool = True,
                 force_band: QuasiStaticForceBand | None = None) -> NetworkInverse:
    """
    Load a weight file into its run-time model.

    Parameters
    ----------
    path : str or Path, optional
        Stem, ``.npz`` or ``.json`` of a model (default: the shipped Elman,
        ``weights/elman_default``). The architecture comes from the metadata.
    batch : int or None
        Rows per call; None: from the first call (see :class:`NetworkInverse`).
    enforce_force_band : bool
        The band rules (exact 0 A / I_max for requests outside the band); default on.
    force_band : QuasiStaticForceBand, optional
        Overrides the band stored with the weights (see :class:`NetworkInverse`).

    Returns
    -------
    ElmanInverse or BPInverse

    Raises
    ------
    InverseModelError
        If the file is missing, corrupt, truncated or foreign.

    """
    weights = load_weights(default_weights_path('elman') if path is None else path)
    cls = ElmanInverse if weights.architecture == 'elman' else BPInverse
    return cls(weights, batch=batch, enforce_force_band=enforce_force_band, force_band=force_band)
