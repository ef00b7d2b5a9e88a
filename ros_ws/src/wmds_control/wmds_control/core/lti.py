"""A small linear time-invariant (LTI) toolkit on numpy/scipy for the controller synthesis.

Continuous transfer functions are polynomial ratios in ``s`` with coefficients highest power
first (the numpy/scipy convention). The toolkit offers what the vertical-dynamics synthesis of
the dissertation (ch. 7.4, §8.2.3) needs and nothing more:

* polynomial arithmetic (series, parallel, feedback) with exact cancellation of common factors
  ``s^k`` (so that ``K(s) = K0 s^2 / ...`` times ``1/s^2`` does not leave spurious roots at the
  origin in a characteristic polynomial);
* the Padé approximation of a dead time of any order;
* frequency responses at frequencies in Hz;
* gain and phase margins with all crossover frequencies (multiple crossings are the rule for
  the lightly damped tyre-sprung system, so every crossing is reported and the worst is used);
* closed-loop stability from the roots of the characteristic polynomial ``den + num``;
* discretisation with a named method: ``'bilinear'`` (Tustin, optional prewarp frequency) to
  second-order sections, or ``'zoh'`` (matrix exponential) to a discrete state space.

References
----------
Franklin, Powell, Workman: Digital Control of Dynamic Systems, 3rd ed., 1998 (ch. 6: Tustin with
prewarping, ZOH equivalents). Baker, Graves-Morris: Padé Approximants, 1996.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.signal

__all__ = [
    'DiscreteSOS',
    'DiscreteStateSpace',
    'LtiError',
    'Margins',
    'TransferFunction',
    'c2d_sos',
    'c2d_state_space',
    'margins',
    'pade',
]

_TINY = 1e-300


class LtiError(ValueError):
    """An LTI object or operation is ill-defined (empty polynomial, improper system, bad rate)."""


def _as_poly(coefficients: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    poly = np.atleast_1d(np.asarray(coefficients, dtype=float))
    if poly.ndim != 1 or poly.size == 0:
        msg = f'{name} must be a non-empty 1-D coefficient sequence, got {coefficients!r}'
        raise LtiError(msg)
    if not np.all(np.isfinite(poly)):
        msg = f'{name} must be finite, got {coefficients!r}'
        raise LtiError(msg)
    nonzero = np.flatnonzero(poly)
    if nonzero.size == 0:
        return np.zeros(1)
    return poly[nonzero[0]:].copy()


def _trailing_zeros(poly: np.ndarray) -> int:
    nonzero = np.flatnonzero(poly[::-1])
    return int(nonzero[0]) if nonzero.size else 0


class TransferFunction:
    """Continuous-time SISO transfer function ``num(s) / den(s)``.

    Parameters
    ----------
    num, den
        Polynomial coefficients, highest power first. Leading zeros are removed and common
        factors ``s^k`` are cancelled exactly on construction.
    """

    __slots__ = ('den', 'num')

    def __init__(self, num: Sequence[float] | np.ndarray, den: Sequence[float] | np.ndarray):
        num_poly = _as_poly(num, 'num')
        den_poly = _as_poly(den, 'den')
        if not np.any(den_poly):
            msg = f'den must not be the zero polynomial, got {den!r}'
            raise LtiError(msg)
        if np.any(num_poly):
            common = min(_trailing_zeros(num_poly), _trailing_zeros(den_poly))
            if common:
                num_poly = num_poly[:-common]
                den_poly = den_poly[:-common]
        scale = den_poly[0]
        self.num: np.ndarray = num_poly / scale
        self.den: np.ndarray = den_poly / scale

    # --- construction helpers -------------------------------------------------------------
    @classmethod
    def gain(cls, value: float) -> TransferFunction:
        """A static gain."""
        return cls([value], [1.0])

    @classmethod
    def s(cls) -> TransferFunction:
        """The Laplace variable ``s``."""
        return cls([1.0, 0.0], [1.0])

    @classmethod
    def second_order(cls, frequency_hz: float, damping: float) -> np.ndarray:
        """Normalised polynomial ``s²/ω² + 2 D s/ω + 1`` (unit value at s = 0)."""
        if not frequency_hz > 0.0:
            msg = f'frequency_hz must be > 0 Hz, got {frequency_hz!r} Hz'
            raise LtiError(msg)
        omega = 2.0 * math.pi * frequency_hz
        return np.array([1.0 / omega**2, 2.0 * damping / omega, 1.0])

    # --- arithmetic ------------------------------------------------------------------------
    def _coerce(self, other: TransferFunction | float) -> TransferFunction:
        if isinstance(other, TransferFunction):
            return other
        return TransferFunction.gain(float(other))

    def __mul__(self, other: TransferFunction | float) -> TransferFunction:
        other = self._coerce(other)
        return TransferFunction(np.polymul(self.num, other.num), np.polymul(self.den, other.den))

    __rmul__ = __mul__

    def __truediv__(self, other: TransferFunction | float) -> TransferFunction:
        other = self._coerce(other)
        if not np.any(other.num):
            msg = 'cannot divide by the zero transfer function'
            raise LtiError(msg)
        return TransferFunction(np.polymul(self.num, other.den), np.polymul(self.den, other.num))

    def __add__(self, other: TransferFunction | float) -> TransferFunction:
        other = self._coerce(other)
        num = np.polyadd(np.polymul(self.num, other.den), np.polymul(other.num, self.den))
        return TransferFunction(num, np.polymul(self.den, other.den))

    __radd__ = __add__

    def __neg__(self) -> TransferFunction:
        return TransferFunction(-self.num, self.den)

    def __sub__(self, other: TransferFunction | float) -> TransferFunction:
        return self + (-self._coerce(other))

    def feedback(self, other: TransferFunction | float = 1.0) -> TransferFunction:
        """Negative feedback ``self / (1 + self·other)``."""
        other = self._coerce(other)
        num = np.polymul(self.num, other.den)
        den = np.polyadd(np.polymul(self.den, other.den), np.polymul(self.num, other.num))
        return TransferFunction(num, den)

    # --- properties ------------------------------------------------------------------------
    @property
    def poles(self) -> np.ndarray:
        return np.roots(self.den)

    @property
    def zeros(self) -> np.ndarray:
        return np.roots(self.num)

    @property
    def relative_degree(self) -> int:
        return (self.den.size - 1) - (self.num.size - 1)

    def is_proper(self) -> bool:
        return self.relative_degree >= 0

    def is_stable(self, tolerance: float = 1e-9) -> bool:
        """True if every pole has a real part below ``-tolerance·max(1, |pole|)``."""
        poles = self.poles
        if poles.size == 0:
            return True
        return bool(np.all(poles.real < -tolerance * np.maximum(1.0, np.abs(poles))))

    def dc_gain(self) -> float:
        if self.den[-1] == 0.0:
            return math.inf
        return float(self.num[-1] / self.den[-1])

    # --- frequency response ----------------------------------------------------------------
    def freq_response(self, f_hz: float | np.ndarray) -> np.ndarray:
        """Complex response ``G(j 2π f)`` at the frequencies ``f_hz`` (Hz)."""
        s = 2j * math.pi * np.asarray(f_hz, dtype=float)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def __call__(self, s: complex | np.ndarray) -> np.ndarray:
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def __repr__(self) -> str:
        return f'TransferFunction(num={self.num.tolist()!r}, den={self.den.tolist()!r})'


def closed_loop_stable(open_loop: TransferFunction, tolerance: float = 1e-9) -> bool:
    """Stability of the unity negative-feedback loop from its characteristic polynomial.

    The characteristic polynomial is ``den_L(s) + num_L(s)`` of the open loop ``L``. Pole-zero
    cancellations inside ``L`` (the ideal compensator cancels the MRB zero) stay in it as
    closed-loop roots, which is the conservative, correct treatment.
    """
    characteristic = np.polyadd(open_loop.den, open_loop.num)
    roots = np.roots(characteristic)
    if roots.size == 0:
        return True
    return bool(np.all(roots.real < -tolerance * np.maximum(1.0, np.abs(roots))))


__all__.append('closed_loop_stable')


def pade(dead_time_s: float, order: int) -> TransferFunction:
    """Diagonal ``[order/order]`` Padé approximation of ``exp(-s·dead_time_s)``.

    Coefficients: ``c_k = (2n-k)! n! / ((2n)! k! (n-k)!)``, numerator ``Σ c_k (-sT)^k``,
    denominator ``Σ c_k (sT)^k``. A zero dead time gives the unit gain.
    """
    if not dead_time_s >= 0.0 or not math.isfinite(dead_time_s):
        msg = f'dead_time_s must be finite and >= 0 s, got {dead_time_s!r} s'
        raise LtiError(msg)
    if not isinstance(order, int) or order < 1:
        msg = f'order must be an integer >= 1, got {order!r}'
        raise LtiError(msg)
    if dead_time_s == 0.0:
        return TransferFunction.gain(1.0)
    n = order
    coefficients = [
        math.factorial(2 * n - k) * math.factorial(n)
        / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
        for k in range(n + 1)
    ]
    den = np.array([c * dead_time_s**k for k, c in enumerate(coefficients)])[::-1]
    num = np.array([c * (-dead_time_s) ** k for k, c in enumerate(coefficients)])[::-1]
    return TransferFunction(num, den)


class Margins(NamedTuple):
    """Stability margins of an open loop ``L``; every crossing is listed.

    ``phase_margin_deg`` is the smallest angular distance of ``L(jω)`` from ``-1`` over all gain
    crossovers (|L| = 1); ``gain_margin`` is the smallest ``1/|L|`` over the phase crossovers
    (∠L = ±180°) where ``|L| < 1`` (``inf`` if there is none); ``lower_gain_margin`` the largest
    ``1/|L|`` below one (conditionally stable loops; ``0`` if none).
    """

    phase_margin_deg: float
    gain_margin: float
    lower_gain_margin: float
    gain_crossover_hz: tuple[float, ...]
    phase_crossover_hz: tuple[float, ...]
    stable: bool

    @property
    def gain_margin_db(self) -> float:
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf


def _crossings(f_hz: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Frequencies where ``values`` changes sign, linearly interpolated in log frequency."""
    sign = np.sign(values)
    index = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    if index.size == 0:
        return np.empty(0)
    log_f = np.log(f_hz)
    v0, v1 = values[index], values[index + 1]
    fraction = v0 / (v0 - v1)
    return np.exp(log_f[index] + fraction * (log_f[index + 1] - log_f[index]))


def margins_from_response(f_hz: np.ndarray, response: np.ndarray, stable: bool) -> Margins:
    """Margins of an open loop given on a dense frequency grid (vectorised, no root finding).

    Crossings are located by sign changes of ``log|L|`` (gain) and ``Im L`` with ``Re L < 0``
    (phase) and refined by interpolation in log frequency; the values at the crossings are
    interpolated from the neighbouring grid points.
    """
    f_hz = np.asarray(f_hz, dtype=float)
    magnitude = np.abs(response)
    log_mag = np.log(np.maximum(magnitude, _TINY))
    gain_cross = _crossings(f_hz, log_mag)
    phase_margin = math.inf
    if gain_cross.size:
        re = np.interp(np.log(gain_cross), np.log(f_hz), response.real)
        im = np.interp(np.log(gain_cross), np.log(f_hz), response.imag)
        angle = np.degrees(np.abs(np.arctan2(im, re)))
        phase_margin = float(np.min(180.0 - angle))
    # Phase crossovers: Im L changes sign while Re L < 0.
    imag = response.imag
    sign = np.sign(imag)
    index = np.flatnonzero((sign[:-1] * sign[1:] < 0) & (response.real[:-1] < 0.0))
    phase_cross: list[float] = []
    inverse_gains: list[float] = []
    log_f = np.log(f_hz)
    for i in index:
        fraction = imag[i] / (imag[i] - imag[i + 1])
        phase_cross.append(float(np.exp(log_f[i] + fraction * (log_f[i + 1] - log_f[i]))))
        mag = math.exp(log_mag[i] + fraction * (log_mag[i + 1] - log_mag[i]))
        inverse_gains.append(1.0 / max(mag, _TINY))
    upper = [g for g in inverse_gains if g >= 1.0]
    lower = [g for g in inverse_gains if g < 1.0]
    return Margins(
        phase_margin_deg=phase_margin,
        gain_margin=min(upper) if upper else math.inf,
        lower_gain_margin=max(lower) if lower else 0.0,
        gain_crossover_hz=tuple(float(f) for f in gain_cross),
        phase_crossover_hz=tuple(phase_cross),
        stable=stable,
    )


__all__.append('margins_from_response')


def margins(
    open_loop: TransferFunction,
    f_min_hz: float = 1e-3,
    f_max_hz: float = 1e3,
    points: int = 20000,
) -> Margins:
    """Gain and phase margins of the unity-feedback loop with open loop ``open_loop``.

    Parameters
    ----------
    open_loop
        The open-loop transfer function ``L``.
    f_min_hz, f_max_hz, points
        Logarithmic evaluation grid (Hz). 20 000 points over six decades resolve the crossings
        of a loop with 2 % damping (relative half-power bandwidth 4 %) to well under 0.1 %.
    """
    f_hz = np.geomspace(f_min_hz, f_max_hz, points)
    return margins_from_response(f_hz, open_loop.freq_response(f_hz),
                                 closed_loop_stable(open_loop))


# --- discretisation -------------------------------------------------------------------------

def _check_rate(sample_rate_hz: float) -> float:
    if not (isinstance(sample_rate_hz, (int, float)) and math.isfinite(sample_rate_hz)
            and sample_rate_hz > 0.0):
        msg = f'sample_rate_hz must be finite and > 0 Hz, got {sample_rate_hz!r} Hz'
        raise LtiError(msg)
    return float(sample_rate_hz)


def c2d_sos(
    system: TransferFunction,
    sample_rate_hz: float,
    *,
    method: str = 'bilinear',
    prewarp_frequency_hz: float | None = None,
) -> np.ndarray:
    """Discretise a proper transfer function to second-order sections (scipy ``sos`` layout).

    Parameters
    ----------
    method
        ``'bilinear'`` (Tustin). With ``prewarp_frequency_hz`` the continuous and the discrete
        response agree exactly at that frequency (the map ``s = ω_p/tan(ω_p T/2)·(z-1)/(z+1)``).
    """
    rate = _check_rate(sample_rate_hz)
    if method != 'bilinear':
        msg = f"method must be 'bilinear' for second-order sections, got {method!r}"
        raise LtiError(msg)
    if not system.is_proper():
        msg = f'cannot discretise an improper system (relative degree {system.relative_degree})'
        raise LtiError(msg)
    zeros, poles = system.zeros, system.poles
    gain = system.num[0] / system.den[0]
    fs = rate
    if prewarp_frequency_hz is not None:
        if not 0.0 < prewarp_frequency_hz < rate / 2.0:
            msg = (f'prewarp_frequency_hz must be in (0, {rate / 2.0!r}) Hz, '
                   f'got {prewarp_frequency_hz!r} Hz')
            raise LtiError(msg)
        omega = 2.0 * math.pi * prewarp_frequency_hz
        # Tustin with prewarp = plain Tustin at the modified rate fs' = ω/(2 tan(ω T/2)).
        fs = omega / (2.0 * math.tan(omega / (2.0 * rate)))
    zd, pd, kd = scipy.signal.bilinear_zpk(zeros, poles, gain, fs)
    return scipy.signal.zpk2sos(zd, pd, kd)


class DiscreteSOS:
    """A cascade of biquads (direct form II transposed) stepped sample by sample.

    The state is a small preallocated array; ``step`` does plain float arithmetic only.
    """

    def __init__(self, sos: np.ndarray):
        sos = np.asarray(sos, dtype=float)
        if sos.ndim != 2 or sos.shape[1] != 6:
            msg = f'sos must have shape (n, 6), got {sos.shape!r}'
            raise LtiError(msg)
        self._sections = [tuple(float(v) / float(row[3]) for v in row) for row in sos]
        self._state = [[0.0, 0.0] for _ in self._sections]

    def reset(self, steady_input: float = 0.0) -> None:
        """Zero the state, or set it to the steady state for a constant ``steady_input``."""
        value = steady_input
        for (b0, b1, b2, _a0, a1, a2), state in zip(self._sections, self._state, strict=True):
            den = 1.0 + a1 + a2
            gain = (b0 + b1 + b2) / den if abs(den) > 1e-12 else 0.0
            out = gain * value
            # DF-II transposed steady state: s1 = out - b0·u, s2 = b2·u - a2·out.
            state[1] = b2 * value - a2 * out
            state[0] = out - b0 * value
            value = out

    def step(self, u: float) -> float:
        value = u
        for (b0, b1, b2, _a0, a1, a2), state in zip(self._sections, self._state, strict=True):
            y = b0 * value + state[0]
            state[0] = b1 * value - a1 * y + state[1]
            state[1] = b2 * value - a2 * y
            value = y
        return value

    def filter(self, u: np.ndarray) -> np.ndarray:
        """Filter a whole array from zero state (vectorised; does not touch ``self``'s state)."""
        return scipy.signal.sosfilt(np.array([list(s) for s in self._sections]), u)

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` whose state is exactly the cascade's state (two entries a section).

        Section i (DF-II transposed): ``y = b0 v + s0``, ``s0' = b1 v − a1 y + s1``,
        ``s1' = b2 v − a2 y`` with ``v`` the previous section's output, so stepping the matrices
        and :meth:`step` give the same numbers up to round-off.
        """
        n = 2 * len(self._sections)
        a = np.zeros((n, n))
        b = np.zeros((n, 1))
        c = np.zeros((1, n))
        d = np.ones((1, 1))
        # (c, d): the current signal v = c x + d u entering the next section
        for i, (b0, b1, b2, _a0, a1, a2) in enumerate(self._sections):
            rows = slice(2 * i, 2 * i + 2)
            y_c = b0 * c
            y_c[0, 2 * i] += 1.0
            y_d = b0 * d
            a[rows] = np.vstack([b1 * c - a1 * y_c, b2 * c - a2 * y_c])
            a[2 * i, 2 * i + 1] += 1.0
            b[rows] = np.vstack([b1 * d - a1 * y_d, b2 * d - a2 * y_d])
            c, d = y_c, y_d
        return a, b, c, d


def c2d_state_space(
    system: TransferFunction,
    sample_rate_hz: float,
    *,
    method: str = 'zoh',
    prewarp_frequency_hz: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete state space ``(A, B, C, D)`` of a proper transfer function.

    ``method='zoh'`` uses the exact matrix exponential of the augmented matrix
    ``[[A, B], [0, 0]]·T`` (input held over a sample). ``method='bilinear'`` is Tustin with an
    optional prewarp frequency (via ``scipy.signal.cont2discrete``).
    """
    rate = _check_rate(sample_rate_hz)
    if not system.is_proper():
        msg = f'cannot discretise an improper system (relative degree {system.relative_degree})'
        raise LtiError(msg)
    a, b, c, d = scipy.signal.tf2ss(system.num, system.den)
    n = a.shape[0]
    dt = 1.0 / rate
    if n == 0:
        return a, b, c, d
    if method == 'zoh':
        augmented = np.zeros((n + 1, n + 1))
        augmented[:n, :n] = a * dt
        augmented[:n, n:] = b * dt
        exponential = scipy.linalg.expm(augmented)
        return exponential[:n, :n], exponential[:n, n:], c, d
    if method == 'bilinear':
        if prewarp_frequency_hz is None:
            ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), dt, method='bilinear')
        else:
            omega = 2.0 * math.pi * prewarp_frequency_hz
            alpha = omega / math.tan(omega * dt / 2.0)
            # Tustin with prewarp is plain Tustin at the equivalent sample time 2/alpha.
            ad, bd, cd, dd, _ = scipy.signal.cont2discrete(
                (a, b, c, d), 2.0 / alpha, method='bilinear')
        return ad, bd, cd, dd
    msg = f"method must be 'zoh' or 'bilinear', got {method!r}"
    raise LtiError(msg)


class DiscreteStateSpace:
    """``x[k+1] = A x + B u``, ``y = C x + D u`` with an optional anti-windup correction.

    The observer-based anti-windup of Åström and Rundqwist (1989) adds ``L·(y_applied - y)`` to
    the state update, where ``y_applied`` is the saturated output actually applied. ``L`` is
    placed so that ``A - L C`` has its poles at ``exp(-2π f_aw T)``, a fast, well-damped
    recovery; it is computed once here, never in ``step``.
    """

    def __init__(
        self,
        matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        *,
        sample_rate_hz: float,
        anti_windup_hz: float | None = None,
    ):
        a, b, c, d = (np.atleast_2d(np.asarray(m, dtype=float)) for m in matrices)
        self._a = a
        self._b = b[:, 0].copy() if b.size else np.zeros(0)
        self._c = c[0, :].copy() if c.size else np.zeros(0)
        self._d = float(d.ravel()[0]) if d.size else 0.0
        n = self._a.shape[0] if self._b.size else 0
        self._n = n
        self._x = np.zeros(n)
        self._gain = np.zeros(n)
        if anti_windup_hz is not None and n:
            rate = _check_rate(sample_rate_hz)
            radius = math.exp(-2.0 * math.pi * anti_windup_hz / rate)
            # Distinct real poles near the requested radius (place_poles needs distinct poles
            # for a single output).
            poles = radius * (1.0 - 0.02 * np.arange(n))
            result = scipy.signal.place_poles(self._a.T, self._c.reshape(-1, 1), poles)
            self._gain = result.gain_matrix.ravel().copy()
        self._y = 0.0

    @property
    def order(self) -> int:
        return self._n

    @property
    def feedthrough(self) -> float:
        """``D``: how much the output of this step moves per unit of this step's input."""
        return self._d

    def reset(self) -> None:
        self._x[:] = 0.0
        self._y = 0.0

    def output(self, u: float) -> float:
        """Unsaturated output for input ``u`` (does not advance the state)."""
        self._y = float(self._c @ self._x) + self._d * u if self._n else self._d * u
        return self._y

    def update(self, u: float, y_applied: float | None = None) -> None:
        """Advance the state; ``y_applied`` is the limited output (anti-windup), if any."""
        if not self._n:
            return
        x_next = self._a @ self._x + self._b * u
        if y_applied is not None:
            x_next += self._gain * (y_applied - self._y)
        self._x = x_next

    def step(self, u: float) -> float:
        y = self.output(u)
        self.update(u)
        return y

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of ``(A, B, C, D)`` (``B`` a column, ``C`` a row); the anti-windup correction
        vanishes whenever the applied output is the unsaturated one."""
        n = self._n
        return (self._a[:n, :n].copy(), self._b.reshape(n, 1).copy(),
                self._c.reshape(1, n).copy(), np.array([[self._d]]))

    def freq_response(self, f_hz: np.ndarray, sample_rate_hz: float) -> np.ndarray:
        """``C (zI - A)^-1 B + D`` at ``z = exp(j 2π f / f_s)`` (without anti-windup)."""
        f_hz = np.atleast_1d(np.asarray(f_hz, dtype=float))
        z = np.exp(2j * math.pi * f_hz / _check_rate(sample_rate_hz))
        if not self._n:
            return np.full(f_hz.shape, self._d, dtype=complex)
        identity = np.eye(self._n)
        return np.array([self._c @ np.linalg.solve(zk * identity - self._a, self._b) + self._d
                         for zk in z])
