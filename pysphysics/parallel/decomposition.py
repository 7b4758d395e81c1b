"""Slabs: the domain cut across its longest horizontal axis into one slab per rank, each holding
about the same number of particles.

Slabs (not recursive bisection) because every gauge of a free-surface run reads a vertical line
or a point: cutting only horizontally keeps each line on one rank, and a tank, a flume or a
harbour is long, not tall. The cost of slabs is a halo that does not shrink with the number of
ranks (the cut's cross-section); docs/performance.md models it against bisection.

Balance: the cuts are the quantiles of a histogram of the particles along the axis, summed over
the ranks (no particle is gathered). The first cut counts the fluid particles (the pair loop's
work is mostly the fluid's: a wall particle's row only gathers its fluid neighbours). After that
the ranks time their passes over the particles: when, over at least ``BALANCE_STEPS`` steps, the
slowest rank spent more than ``1 + REBALANCE_IMBALANCE`` times the mean, the slabs are cut again,
each particle weighted by its rank's time per particle. That follows the water (a dam break
carries most of it downstream in its first second) and what a particle costs where it is (walls
with or without fluid beside them, a splash's sparse neighbourhoods), as measured, not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: re-cut when the slowest rank's compute time (at first: fluid particles) over the mean exceeds
#: 1 + this: at 10 % the slowest rank costs the run at most 10 % of its time, and a re-cut (one
#: histogram, one migration) is cheaper than a hundred steps of that loss
REBALANCE_IMBALANCE = 0.10
#: steps of timing before the balance is judged by time (fewer: too noisy a clock)
BALANCE_STEPS = 20
#: bins of the balancing histogram over the axis: the cut lands within (length / bins) of the
#: exact quantile, a fraction of a particle spacing at any resolution a run would be split at
HISTOGRAM_BINS = 16384


def cut_axis(lower, upper) -> int:
    """The longest horizontal axis of the box ``lower``-``upper`` (x in 2D; x or y in 3D)."""
    extent = np.asarray(upper, dtype=float) - np.asarray(lower, dtype=float)
    horizontal = extent[:-1]
    return int(np.argmax(horizontal))


def histogram(coordinate, lo: float, hi: float, bins: int = HISTOGRAM_BINS,
              weights: float | None = None) -> np.ndarray:
    """Counts of ``coordinate`` in ``bins`` equal bins over [lo, hi] (outside: the end bins),
    each counted ``weights`` times when given (a cost per particle: float counts)."""
    idx = ((np.asarray(coordinate, dtype=float) - lo) * (bins / (hi - lo))).astype(np.int64)
    np.clip(idx, 0, bins - 1, out=idx)
    counts = np.bincount(idx, minlength=bins)
    return counts.astype(np.int64) if weights is None else counts * float(weights)


def balanced_cuts(counts, lo: float, hi: float, ranks: int) -> np.ndarray:
    """The ``ranks - 1`` cut coordinates that split the histogram ``counts`` over [lo, hi] into
    equal totals (linear within a bin)."""
    counts = np.asarray(counts, dtype=float)
    bins = counts.size
    cum = np.concatenate([[0.0], np.cumsum(counts)])
    total = cum[-1]
    edges = np.linspace(lo, hi, bins + 1)
    targets = total * np.arange(1, ranks) / ranks
    cuts = np.interp(targets, cum, edges) if total > 0 else edges[0] + (hi - lo) * np.arange(
        1, ranks) / ranks
    return np.maximum.accumulate(cuts)


def imbalance(counts) -> float:
    """max / mean - 1 of the particles per rank (0: perfectly balanced)."""
    counts = np.asarray(counts, dtype=float)
    mean = counts.mean()
    return float(counts.max() / mean - 1.0) if mean > 0 else 0.0


@dataclass
class Slabs:
    """``ranks`` slabs along ``axis``: rank r owns ``cuts[r-1] <= x < cuts[r]`` (the first and
    last are open to the outside)."""

    axis: int
    cuts: np.ndarray  # (ranks - 1,) m, increasing
    lower: float  # the domain along the axis (m): the histogram's range
    upper: float

    @property
    def ranks(self) -> int:
        return self.cuts.size + 1

    def owner(self, coordinate) -> np.ndarray:
        """The rank owning each coordinate along the axis."""
        return np.searchsorted(self.cuts, coordinate, side="right")

    def bounds(self, rank: int) -> tuple[float, float]:
        """The slab of ``rank`` along the axis (-inf / inf at the ends)."""
        lo = -np.inf if rank == 0 else float(self.cuts[rank - 1])
        hi = np.inf if rank == self.ranks - 1 else float(self.cuts[rank])
        return lo, hi

    def widths(self) -> np.ndarray:
        """The inner slabs' widths (m; the end slabs reach to the domain's ends)."""
        edges = np.concatenate([[self.lower], self.cuts, [self.upper]])
        return np.diff(edges)

    @classmethod
    def balanced(cls, counts, axis: int, lower: float, upper: float, ranks: int) -> Slabs:
        return cls(axis, balanced_cuts(counts, lower, upper, ranks), float(lower), float(upper))
