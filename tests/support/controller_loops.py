"""What the controller's closed-loop tests share: the 1 kHz grid, the test road, the weighting.

The road is the synthesis' excitation (eq. 7.25): amplitude 1/f from 0.5 to 80 Hz on a 0.1 Hz
grid with seeded random phases, so 10 s is one period and every frequency of the design band
is present.
"""

from __future__ import annotations

import numpy as np
import scipy.signal
from wmds_eval.core.weighting import digital_sos

RATE = 1000.0
DT = 1.0 / RATE


def road(duration_s: float, amplitude_m: float, seed: int = 1, shift_s: float = 0.0,
         derivative: bool = True) -> np.ndarray:
    """The road's rate (or, ``derivative=False``, its height) at ``t + shift_s`` on the grid."""
    f = np.arange(0.5, 80.0 + 1e-9, 0.1)
    phase = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, f.size)
    t = np.arange(round(duration_s * RATE)) * DT + shift_s
    out = np.zeros_like(t)
    for chunk in np.array_split(np.arange(f.size), 20):
        fk = f[chunk][:, None]
        argument = 2 * np.pi * fk * t + phase[chunk][:, None]
        if derivative:
            out += np.sum(-amplitude_m * 2 * np.pi * np.sin(argument), axis=0)
        else:
            out += np.sum(amplitude_m / fk * np.cos(argument), axis=0)
    return out


def weighted_rms(acc: np.ndarray, skip: int, weighting: str) -> float:
    """R.m.s. after the evaluation's ISO 2631-1 weighting (``Wk`` heave, ``We`` rotation),
    leaving out the first ``skip`` samples (settling)."""
    weighted = scipy.signal.sosfilt(digital_sos(weighting, RATE), acc)
    return float(np.sqrt(np.mean(weighted[skip:] ** 2)))
