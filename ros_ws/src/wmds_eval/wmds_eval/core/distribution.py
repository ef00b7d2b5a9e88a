"""Whole-run quantiles of a non-negative quantity in fixed memory (log-spaced histogram).

The evaluator node runs for hours; keeping every sample to sort it at the end grows its memory
by 8 bytes per sample and quantity (≈ 40 kB/s for the TVV and the Weber statistics at 1 kHz).
:class:`LogHistogram` counts the samples in geometric bins instead: bin ``i`` (``i >= 1``)
holds ``[floor·(1+r)^(i-1), floor·(1+r)^i)``, bin 0 everything below ``floor``, the last bin
everything from ``ceiling`` up. A quantile is computed as numpy's default (``linear``: the
order statistics at ``floor(h)`` and ``floor(h)+1`` for ``h = q·(n−1)``, interpolated), with
each order statistic replaced by the geometric centre of its bin, clipped to the exact minimum
and maximum, which are kept. Hence

* ``q = 0`` and ``q = 1`` are exact (minimum, maximum);
* otherwise the relative error is at most ``sqrt(1 + r) − 1 ≈ r/2`` for values in
  ``[floor, ceiling)``, the absolute error at most ``floor`` below ``floor``; values from
  ``ceiling`` up are represented by the maximum.

The offline analysis uses the same class on the whole record, so node and bag agree exactly.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

__all__ = ['DistributionError', 'LogHistogram']


class DistributionError(ValueError):
    """Invalid histogram settings or samples."""


class LogHistogram:
    """Counts of a non-negative quantity in log-spaced bins; see the module docstring.

    Parameters
    ----------
    relative_resolution
        Bin width ``r`` as a ratio of consecutive edges (1e-3: bins 0.1 % wide).
    floor, ceiling
        Range of the geometric bins, in the unit of the quantity.
    """

    def __init__(self, relative_resolution: float = 1e-3, *, floor: float = 1e-12,
                 ceiling: float = 1e9) -> None:
        if not (math.isfinite(relative_resolution) and 0.0 < relative_resolution <= 0.5):
            msg = f'relative_resolution: expected a ratio in (0, 0.5], got {relative_resolution!r}'
            raise DistributionError(msg)
        if not (math.isfinite(floor) and math.isfinite(ceiling) and 0.0 < floor < ceiling):
            msg = f'floor, ceiling: expected 0 < floor < ceiling, got {floor!r}, {ceiling!r}'
            raise DistributionError(msg)
        self.relative_resolution = relative_resolution
        self.floor = floor
        self.ceiling = ceiling
        self._log_step = math.log1p(relative_resolution)
        geometric = math.ceil(math.log(ceiling / floor) / self._log_step)
        # Touched once here (fill), so the resident set does not creep up while new bins fill.
        self._counts = np.empty(geometric + 2, dtype=np.int64)
        self._counts.fill(0)
        self.count = 0
        self.minimum = math.inf
        self.maximum = -math.inf

    @property
    def nbytes(self) -> int:
        """Memory of the counts, bytes (fixed for the life of the histogram)."""
        return self._counts.nbytes

    def add(self, values: object) -> None:
        """Count finite, non-negative samples (any shape)."""
        data = np.asarray(values, dtype=float).ravel()
        if data.size == 0:
            return
        if not np.all(np.isfinite(data)):
            msg = 'samples must be finite; drop NaN/Inf before counting'
            raise DistributionError(msg)
        if float(data.min()) < 0.0:
            msg = f'samples must be non-negative, got {float(data.min())!r}'
            raise DistributionError(msg)
        index = np.zeros(data.size, dtype=np.int64)
        above = data >= self.floor
        if np.any(above):
            geometric = np.floor(np.log(data[above] / self.floor) / self._log_step)
            index[above] = np.minimum(geometric.astype(np.int64) + 1, self._counts.size - 1)
        np.add.at(self._counts, index, 1)
        self.count += data.size
        self.minimum = min(self.minimum, float(data.min()))
        self.maximum = max(self.maximum, float(data.max()))

    def _representative(self, bins: np.ndarray) -> np.ndarray:
        """Value standing for a sample of each bin, clipped to the observed range."""
        centre = self.floor * np.exp((bins - 0.5) * self._log_step)
        centre = np.where(bins == 0, 0.5 * self.floor, centre)
        centre = np.where(bins == self._counts.size - 1, self.maximum, centre)
        return np.clip(centre, self.minimum, self.maximum)

    def quantiles(self, levels: Iterable[float]) -> list[float]:
        """Quantiles at ``levels`` (numpy's linear definition); NaN for an empty histogram."""
        wanted = np.asarray(list(levels), dtype=float)
        if np.any(~np.isfinite(wanted)) or np.any((wanted < 0.0) | (wanted > 1.0)):
            msg = f'levels must lie in [0, 1], got {wanted.tolist()}'
            raise DistributionError(msg)
        if self.count == 0:
            return [math.nan] * wanted.size
        rank = wanted * (self.count - 1)
        lower = np.floor(rank).astype(np.int64)
        upper = np.minimum(lower + 1, self.count - 1)
        cumulative = np.cumsum(self._counts)
        values = []
        for order in (lower, upper):
            value = self._representative(np.searchsorted(cumulative, order, side='right'))
            value = np.where(order == 0, self.minimum, value)
            values.append(np.where(order == self.count - 1, self.maximum, value))
        fraction = rank - lower
        result = values[0] + fraction * (values[1] - values[0])
        return [float(v) for v in np.where(fraction == 0.0, values[0], result)]
