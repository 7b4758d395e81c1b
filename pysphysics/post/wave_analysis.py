"""Wave height and period from a surface-elevation record: the zero up-crossing method.

A wave is the record between two successive up-crossings of the mean level (IAHR/PIANC 1986
definition); its height is the crest-to-trough range inside it and its period the time between
the crossings (located by linear interpolation between samples). Using crest-to-trough ranges
makes the height insensitive to the bound second harmonic of a Stokes wave (which raises crests
and troughs alike) and to a slow drift of the mean level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WaveStatistics:
    height: float  # mean wave height (m)
    period: float  # mean zero up-crossing period (s)
    count: int  # complete waves in the window
    heights: np.ndarray
    periods: np.ndarray


def zero_upcrossing_waves(t, eta, t_start=-np.inf, t_end=np.inf) -> WaveStatistics:
    """Waves of the record ``eta(t)`` inside ``[t_start, t_end]`` (NaN samples are dropped)."""
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    keep = (t >= t_start) & (t <= t_end) & np.isfinite(eta)
    t, eta = t[keep], eta[keep]
    if t.size < 3:
        return WaveStatistics(np.nan, np.nan, 0, np.zeros(0), np.zeros(0))
    e = eta - eta.mean()
    up = np.flatnonzero((e[:-1] < 0) & (e[1:] >= 0))
    tc = t[up] - e[up] * (t[up + 1] - t[up]) / (e[up + 1] - e[up])
    heights, periods = [], []
    for a, b, ta, tb in zip(up[:-1], up[1:], tc[:-1], tc[1:]):
        seg = eta[a + 1: b + 1]
        heights.append(seg.max() - seg.min())
        periods.append(tb - ta)
    heights, periods = np.array(heights), np.array(periods)
    if heights.size == 0:
        return WaveStatistics(np.nan, np.nan, 0, heights, periods)
    return WaveStatistics(float(heights.mean()), float(periods.mean()), int(heights.size),
                          heights, periods)


def harmonic_amplitudes(t, eta, period: float, t_start: float, n_periods: int,
                        harmonics: int = 2) -> np.ndarray:
    """Complex amplitudes c_n of eta(t) = mean + sum_n Re{c_n exp(-i n w t)}, n = 1..harmonics,
    by least squares over ``n_periods`` whole periods from ``t_start`` (NaN samples dropped).

    With this sign convention a wave travelling towards +x, Re{A exp(i(k x - w t))}, has
    c_1(x) = A exp(i k x) at a gauge at x.
    """
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    keep = (t >= t_start) & (t <= t_start + n_periods * period) & np.isfinite(eta)
    t, eta = t[keep], eta[keep]
    w = 2.0 * np.pi / period
    cols = [np.ones_like(t)]
    for n in range(1, harmonics + 1):
        cols += [np.cos(n * w * t), np.sin(n * w * t)]
    coef, *_ = np.linalg.lstsq(np.stack(cols, axis=1), eta, rcond=None)
    return coef[1::2] + 1j * coef[2::2]


def harmonic_height(c, samples: int = 2001) -> float:
    """Crest-to-trough height (m) of the periodic wave sum_n Re{c_n exp(-i n w t)}, n = 1..len(c)
    (:func:`harmonic_amplitudes`), over one period sampled ``samples`` times.

    The height of a record low-passed at its ``len(c)``-th harmonic: what a zero up-crossing
    height would read without the noise above it. Particle-scale noise on an SPH surface gauge
    (a fraction of dx, uncorrelated from sample to sample) biases a crest-to-trough range of raw
    samples upwards and scatters it from wave to wave; the harmonics fitted over the window
    remove the bias and part of the scatter (``tests/test_wave_analysis.py``: noise of 1 % of H
    at T/40 over 2 waves raised the raw height by 1.0 %, the filtered one by 0.02 %), as a
    wave laboratory low-passes its gauges' records."""
    c = np.asarray(c, dtype=complex)
    phase = 2.0 * np.pi * np.arange(samples) / samples
    n = np.arange(1, c.size + 1)
    eta = (c[None, :] * np.exp(-1j * phase[:, None] * n[None, :])).real.sum(axis=1)
    return float(eta.max() - eta.min())


def bound_and_free(x, c2, k_bound: float, k_free: float) -> tuple[complex, complex, float]:
    """Split second-harmonic amplitudes c2(x) measured at gauges x into a bound wave travelling at
    2k and a free one at k_free: c2(x) = B exp(i k_bound x) + F exp(i k_free x), least squares.

    Returns (B, F, residual rms). The two are told apart by their phase drift over the gauges:
    the gauges should span a good part of the beat length 2 pi / (k_free - k_bound).
    """
    x = np.asarray(x, dtype=float)
    return _two_wave_fit(np.exp(1j * k_bound * x), np.exp(1j * k_free * x), c2)


def free_second_harmonic(x, c1, c2, k_free: float) -> tuple[complex, complex, float]:
    """Split second-harmonic amplitudes into a bound part that follows the local first harmonic
    and a free wave: c2(x) = beta c1(x)^2 + F exp(i k_free x), least squares over the gauges.

    A bound harmonic is forced by the first harmonic where it stands, so it goes as c1^2 even where
    a1 drifts along the flume (dissipation, a few per cent of reflection): a constant-amplitude
    bound model (``bound_and_free``) would read that drift as a free wave. Returns
    (beta, F, residual rms); the bound amplitude is |beta| a1^2.
    """
    c1 = np.asarray(c1)
    return _two_wave_fit(c1 * c1, np.exp(1j * k_free * np.asarray(x, dtype=float)), c2)


def incident_and_reflected(x, c1, k: float) -> tuple[complex, complex, float]:
    """Split first-harmonic amplitudes c1(x) at gauges x into the wave travelling towards +x and
    the one reflected back: c1(x) = A exp(i k x) + R exp(-i k x), least squares over the gauges
    (the array method of Mansard & Funke 1980, Proc. 17th ICCE, for one frequency).

    Returns (A, R, residual rms); |R|/|A| is the reflection coefficient. The gauges should not be
    spaced by a multiple of half a wavelength, where the two shapes cannot be told apart.
    """
    x = np.asarray(x, dtype=float)
    return _two_wave_fit(np.exp(1j * k * x), np.exp(-1j * k * x), c1)


def _two_wave_fit(first_shape, second_shape, c) -> tuple[complex, complex, float]:
    """Least squares c = a first_shape + b second_shape over the gauges: (a, b, residual rms)."""
    m = np.stack([first_shape, second_shape], axis=1)
    c = np.asarray(c)
    sol, *_ = np.linalg.lstsq(m, c, rcond=None)
    resid = float(np.sqrt(np.mean(np.abs(m @ sol - c) ** 2)))
    return complex(sol[0]), complex(sol[1]), resid


def height_decay(x, heights, wavelength: float) -> tuple[float, float, float]:
    """Exponential decay of wave heights along a flume: the least-squares fit of
    ln H(x) = ln H0 - mu x to the gauges' heights, returned as (the loss per wavelength
    1 - exp(-mu L), H0, the fit's RMS residual in ln H). Over a flat bed a linear wave damped by
    a uniform dissipation loses a fixed fraction of its height per wavelength (Lamb 1932,
    sec. 348: H ~ exp(-mu x) with mu = 2 nu k^2 / c_g for a viscosity nu); a negative loss is
    growth."""
    x = np.asarray(x, dtype=float)
    ln_h = np.log(np.asarray(heights, dtype=float))
    slope, intercept = np.polyfit(x, ln_h, 1)
    residual = float(np.sqrt(np.mean((ln_h - (intercept + slope * x)) ** 2)))
    return float(1.0 - np.exp(slope * wavelength)), float(np.exp(intercept)), residual
