"""Run-time inverse model in NumPy: force request -> coil current (ROS node, simulator).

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

:func:`elman_step` is exactly this, on plain arrays (``InverseWeights.arrays()``),
for porting into a compiled kernel. The classes evaluate the same thing in
an algebraically equal, cheaper form (normalisation folded into the weights,
sigmoid(a) = (1 + tanh(a/2)) / 2, the state g = 2 h - 1 carried)::

    g_t = tanh(P input_t + Q g_{t-1} + c)      P = W1 / (2 input_std) (column-wise), Q = W2 / 4
                                               c = b_h/2 + W2 1/4 - P input_mean
    y_t = R g_t + d                            R = output_std W3 / 2
                                               d = output_std (b_o + W3 1/2) + output_mean

(:func:`folded_arrays`), which agrees with the torch networks to ~1e-15.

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
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .weight_files import (ForceBandCoefficients, InverseModelError, InverseWeights,
                           default_weights_path, load_weights)

__all__ = [
    'InverseModelError', 'InverseWeights', 'ForceBandCoefficients', 'QuasiStaticForceBand',
    'NetworkInverse', 'ElmanInverse', 'BPInverse', 'load_inverse', 'elman_step', 'bp_step',
    'folded_arrays', 'DECISION_NETWORK', 'DECISION_CLAMPED', 'DECISION_BAND_ZERO',
    'DECISION_BAND_MAX', 'DECISION_NOT_FINITE',
]

#: ``last_decision`` codes: which rule produced a row's current.
DECISION_NETWORK = 0       #: the network's output, inside [0, I_max]
DECISION_CLAMPED = 1       #: the network's output, clamped to 0 or I_max
DECISION_BAND_ZERO = 2     #: the force band: request not reachable above 0 A -> 0 A
DECISION_BAND_MAX = 3      #: the force band: request at/beyond the I_max force -> I_max
DECISION_NOT_FINITE = 4    #: a NaN/inf input -> fail-safe 0 A
#: Inputs are clipped to mean +- this many standard deviations (overflow guard only).
INPUT_CLIP_STD = 1e6
#: Types that take the scalar fast path of ``predict`` when batch == 1.
_SCALAR_TYPES = (float, int, np.floating, np.integer)


def _sigmoid(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Logistic function without overflow warnings (via tanh)."""
    return 0.5 * (1.0 + np.tanh(0.5 * a))


def elman_step(inputs: ArrayLike, context: ArrayLike, arrays: dict[str, NDArray[np.float64]]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One Elman step, the paper's Eqs (2)-(5), on plain arrays (the reference to port).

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
    """The BP network on plain arrays: inputs (batch, 3) -> current (batch,) (A), not clamped."""
    u = (np.asarray(inputs, dtype=float) - arrays['input_mean']) / arrays['input_std']
    hidden = _sigmoid(u @ arrays['W1'].T + arrays['b_h'])
    return (hidden @ arrays['W3'].T + arrays['b_o'])[:, 0] * arrays['output_std'] \
        + arrays['output_mean']


def folded_arrays(weights: InverseWeights) -> dict[str, NDArray[np.float64]]:
    """The tanh form of the module docstring: P (H, 3), Q (H, H), c (H, 1), R (1, H), d (1, 1).

    ``Q`` is zero for a BP network. The state is g = 2 h - 1 (-1 after a reset).
    """
    P = weights.W1 / (2.0 * weights.input_std)[None, :]
    W2 = weights.W2 if weights.W2 is not None else np.zeros((weights.hidden_units,) * 2)
    c = 0.5 * weights.b_h + 0.25 * W2.sum(axis=1) - P @ weights.input_mean
    R = 0.5 * weights.output_std * weights.W3
    d = weights.output_std * (weights.b_o + 0.5 * weights.W3.sum(axis=1)) + weights.output_mean
    return {'P': np.ascontiguousarray(P), 'Q': np.ascontiguousarray(0.25 * W2),
            'c': c.reshape(-1, 1).copy(), 'R': np.ascontiguousarray(R), 'd': d.reshape(1, 1)}


class QuasiStaticForceBand:
    """The damper's quasi-static force at 0 A and at I_max, and the band rules.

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
    def from_damper_params(cls, params: Any, rate_scale_m_per_s: float = 0.0
                           ) -> 'QuasiStaticForceBand':
        """From :class:`mr_damper_plant.DamperParams` (or its mapping)."""
        get = params.__getitem__ if isinstance(params, dict) else lambda n: getattr(params, n)
        return cls(ForceBandCoefficients.from_damper_params(params), float(get('current_max_A')),
                   rate_scale_m_per_s)

    def _hysteresis_shape(self, speed: NDArray[np.float64]) -> NDArray[np.float64]:
        """h(|rate|) for |rate| >= 0: 1 (sign) or tanh(|rate| / scale); 0 at rate 0."""
        if self.rate_scale_m_per_s == 0.0:
            return (speed > 0.0).astype(float)
        return np.tanh(speed / self.rate_scale_m_per_s)

    def bounds(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Quasi-static force (N) at 0 A and at I_max.

        Parameters
        ----------
        stroke_m, stroke_rate_m_per_s : array_like, shape (batch,)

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
        v = stroke_rate_m_per_s
        s = np.sign(v)
        # In the frame where the rate is positive the force grows with the current.
        work = s * force_request_N
        speed = np.abs(v)
        spring = s * stroke_m
        shape = self._hysteresis_shape(speed)
        low = self._c_lo * speed + self._k_lo * spring + self._f_lo * shape
        high = self._c_hi * speed + self._k_hi * spring + self._f_hi * shape
        zero = (work <= 0.0) | (work <= low)
        full = (work >= high) & ~zero
        return zero, full

    def decide_scalar(self, stroke_m: float, stroke_rate_m_per_s: float, force_request_N: float
                      ) -> int:
        """Scalar twin of :meth:`decide`: 0 network, 1 -> 0 A, 2 -> I_max."""
        v = stroke_rate_m_per_s
        s = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        work = s * force_request_N
        if work <= 0.0:  # includes rate 0 (s = 0): nothing to dissipate
            return 1
        speed = s * v
        spring = s * stroke_m
        scale = self.rate_scale_m_per_s
        shape = 1.0 if scale == 0.0 else math.tanh(speed / scale)
        if work <= self._c_lo * speed + self._k_lo * spring + self._f_lo * shape:
            return 1
        if work >= self._c_hi * speed + self._k_hi * spring + self._f_hi * shape:
            return 2
        return 0


class NetworkInverse:
    """Run time shared by the Elman and BP inverses (use :class:`ElmanInverse`, :class:`BPInverse`).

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
        folded = folded_arrays(weights)
        # One product per step: a = M [input; g; 1] with M = [P | Q | c], and the output
        # y = r [input; g; 1] with r = [0 0 0 | R | d]. The state g lives inside that stack.
        self._M = np.ascontiguousarray(np.hstack([folded['P'], folded['Q'], folded['c']]))
        self._r = np.concatenate([np.zeros(3), folded['R'][0], folded['d'][0]])
        bound = INPUT_CLIP_STD * weights.input_std
        self._input_low = (weights.input_mean - bound).reshape(3, 1)
        self._input_high = (weights.input_mean + bound).reshape(3, 1)
        self._low_scalar = tuple(float(b) for b in self._input_low[:, 0])
        self._high_scalar = tuple(float(b) for b in self._input_high[:, 0])
        self._allocate(1 if batch is None else int(batch))

    def _allocate(self, batch: int) -> None:
        """State buffers for ``batch`` rows, context reset."""
        self.batch = int(batch)
        hidden = self.weights.hidden_units
        self._stack = np.zeros((3 + hidden + 1, self.batch))
        self._stack[3 + hidden] = 1.0
        self._g = self._stack[3:3 + hidden]          # view: the tanh-form state
        self._g[:] = -1.0
        self._inputs = self._stack[:3]               # view: this call's (clipped) inputs
        self._flat = self._stack.reshape(-1) if self.batch == 1 else None
        # What the last call did, kept raw so the per-call cost stays low; see last_decision.
        # (arrays of shape (batch,), or Python scalars after a batch-1 call)
        self._last_raw: Any = np.zeros(self.batch)
        self._last_current: Any = np.zeros(self.batch)
        self._last_zero: Any = None
        self._last_full: Any = None
        self._last_bad: Any = None

    # -- state -------------------------------------------------------------------------------
    def reset(self, rows: ArrayLike | None = None) -> None:
        """Clear the context (h = 0) of all rows, or of ``rows`` (indices or a boolean mask)."""
        if rows is None:
            self._g[:] = -1.0
        else:
            self._g[:, np.asarray(rows)] = -1.0

    @property
    def context(self) -> NDArray[np.float64]:
        """Context h_{t-1} of the next call, the paper's form, shape (batch, H) (a copy)."""
        return (0.5 * (self._g + 1.0)).T.copy()

    @context.setter
    def context(self, value: ArrayLike) -> None:
        h = np.broadcast_to(np.asarray(value, dtype=float),
                            (self.batch, self.weights.hidden_units))
        self._g[:] = (2.0 * h - 1.0).T

    @property
    def last_raw_output(self) -> NDArray[np.float64]:
        """Network output (A) of the last call before clamping and band rules (0 for bad rows)."""
        raw = np.array(np.broadcast_to(self._last_raw, (self.batch,)), dtype=float)
        if self._last_bad is not None:
            raw[np.broadcast_to(self._last_bad, (self.batch,))] = 0.0
        return raw

    @property
    def last_decision(self) -> NDArray[np.int8]:
        """``DECISION_*`` code of every row of the last call, shape (batch,)."""
        shape = (self.batch,)
        current = np.broadcast_to(self._last_current, shape)
        decision = np.where(current != np.broadcast_to(self._last_raw, shape), DECISION_CLAMPED,
                            DECISION_NETWORK).astype(np.int8)
        if self._last_zero is not None:
            decision[np.broadcast_to(self._last_zero, shape)] = DECISION_BAND_ZERO
            decision[np.broadcast_to(self._last_full, shape)] = DECISION_BAND_MAX
        if self._last_bad is not None:
            decision[np.broadcast_to(self._last_bad, shape)] = DECISION_NOT_FINITE
        return decision

    # -- the paper-form arrays, under the names the compiled closed loop reads ---------------
    # (mr_suspension_control.fast_loop.inverse_arrays: h = sigmoid(w_in u + w_ctx h + b_h),
    # u = (input - in_offset) / in_scale, I = (w_out h + b_out) out_scale + out_offset.)
    @property
    def w_in(self) -> NDArray[np.float64]:
        """W1, shape (H, 3)."""
        return self.weights.W1

    @property
    def w_ctx(self) -> NDArray[np.float64]:
        """W2, shape (H, H); zeros for the BP network (no context)."""
        W2 = self.weights.W2
        return W2 if W2 is not None else np.zeros((self.weights.hidden_units,) * 2)

    @property
    def b_h(self) -> NDArray[np.float64]:
        """Hidden bias, shape (H,)."""
        return self.weights.b_h

    @property
    def w_out(self) -> NDArray[np.float64]:
        """W3, shape (1, H)."""
        return self.weights.W3

    @property
    def b_out(self) -> NDArray[np.float64]:
        """Output bias, shape (1,)."""
        return self.weights.b_o

    @property
    def in_offset(self) -> NDArray[np.float64]:
        """input_mean, shape (3,)."""
        return self.weights.input_mean

    @property
    def in_scale(self) -> NDArray[np.float64]:
        """input_std, shape (3,)."""
        return self.weights.input_std

    @property
    def out_offset(self) -> float:
        """output_mean (A)."""
        return self.weights.output_mean

    @property
    def out_scale(self) -> float:
        """output_std (A)."""
        return self.weights.output_std

    @property
    def gate(self) -> bool:
        """Whether the force-band rules are on (``enforce_force_band``)."""
        return self.enforce_force_band

    # -- inference ---------------------------------------------------------------------------
    def predict(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike,
                force_request_N: ArrayLike) -> NDArray[np.float64]:
        """Current (A) answering a force request, one sample per call.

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
            if (isinstance(stroke_m, _SCALAR_TYPES)
                    and isinstance(stroke_rate_m_per_s, _SCALAR_TYPES)
                    and isinstance(force_request_N, _SCALAR_TYPES)):
                return self._predict_one(float(stroke_m), float(stroke_rate_m_per_s),
                                         float(force_request_N))
            x = np.asarray(stroke_m, dtype=float)
            v = np.asarray(stroke_rate_m_per_s, dtype=float)
            f = np.asarray(force_request_N, dtype=float)
            if x.size == 1 and v.size == 1 and f.size == 1:
                return self._predict_one(float(x.reshape(-1)[0]), float(v.reshape(-1)[0]),
                                         float(f.reshape(-1)[0]))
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
        u = self._inputs
        try:
            u[0] = stroke_m
            u[1] = stroke_rate_m_per_s
            u[2] = force_request_N
        except (ValueError, TypeError) as exc:
            raise ValueError(f'predict expects stroke, stroke rate and force request of shape '
                             f'({self.batch},) or scalars: {exc}') from None
        finite = np.isfinite(u).all(axis=0)
        bad = None
        if not finite.all():
            bad = ~finite
            u[:, bad] = 0.0
            kept_context = self._g[:, bad].copy()
        np.minimum(u, self._input_high, out=u)
        np.maximum(u, self._input_low, out=u)
        a = self._M @ self._stack
        np.tanh(a, out=self._g)
        raw = self._r @ self._stack
        current = np.minimum(np.maximum(raw, 0.0), self.current_max_A)
        zero = full = None
        if self.enforce_force_band:
            zero, full = self.force_band.decide(u[0], u[1], u[2])
            current = np.where(zero, 0.0, np.where(full, self.current_max_A, current))
        if bad is not None:
            self._g[:, bad] = kept_context
            current[bad] = 0.0
        self._last_raw, self._last_current = raw, current
        self._last_zero, self._last_full, self._last_bad = zero, full, bad
        return current

    def _predict_one(self, x: float, v: float, f: float) -> NDArray[np.float64]:
        """Batch-1 path: Python floats around one matrix-vector product (the ROS node)."""
        if not (math.isfinite(x) and math.isfinite(v) and math.isfinite(f)):
            self._last_raw = self._last_current = 0.0
            self._last_zero = self._last_full = None
            self._last_bad = True
            return np.zeros(1)
        lo, hi = self._low_scalar, self._high_scalar
        x = min(max(x, lo[0]), hi[0])
        v = min(max(v, lo[1]), hi[1])
        f = min(max(f, lo[2]), hi[2])
        flat = self._flat
        flat[0] = x
        flat[1] = v
        flat[2] = f
        np.tanh(self._M @ self._stack, out=self._g)
        raw = float(self._r.dot(flat))
        current = min(max(raw, 0.0), self.current_max_A)
        self._last_zero = self._last_full = None
        if self.enforce_force_band:
            band = self.force_band.decide_scalar(x, v, f)
            self._last_zero = band == 1
            self._last_full = band == 2
            if band == 1:
                current = 0.0
            elif band == 2:
                current = self.current_max_A
        self._last_raw = raw
        self._last_current = current
        self._last_bad = None
        return np.array([current])


class ElmanInverse(NetworkInverse):
    """Elman (3-10-1, context = previous hidden state) inverse of the MR damper. See the module."""

    architecture = 'elman'


class BPInverse(NetworkInverse):
    """BP (3-10-1 feed-forward) inverse of the MR damper; memoryless, ``reset`` is a no-op."""

    architecture = 'bp'


def load_inverse(path: str | Path | None = None, batch: int | None = None,
                 enforce_force_band: bool = True,
                 force_band: QuasiStaticForceBand | None = None) -> NetworkInverse:
    """Load a weight file into its run-time model.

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
