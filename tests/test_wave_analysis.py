"""Gauge-record analysis: zero up-crossing waves, harmonic amplitudes, bound/free separation."""

import numpy as np
import pytest

from pysphysics import waves
from pysphysics.post.wave_analysis import (bound_and_free, free_second_harmonic,
                                           harmonic_amplitudes, harmonic_height,
                                           incident_and_reflected, zero_upcrossing_waves)


def test_zero_upcrossing_ignores_a_bound_harmonic():
    t = np.linspace(0, 10, 4001)
    w = 2 * np.pi / 1.25
    eta = 0.1 + 0.02 * np.cos(w * t) + 0.005 * np.cos(2 * w * t)
    stats = zero_upcrossing_waves(t, eta, 1.0, 9.0)
    assert stats.height == pytest.approx(0.04, rel=1e-3)
    assert stats.period == pytest.approx(1.25, rel=1e-3)


def test_harmonic_amplitudes_of_a_travelling_wave():
    period, k = 1.6, 3.0
    w = 2 * np.pi / period
    t = np.arange(0, 12, 0.02)
    rng = np.random.default_rng(1)
    for x in (0.0, 0.37, 1.2):
        eta = (0.2 + 0.02 * np.cos(k * x - w * t + 0.3) + 0.004 * np.cos(2 * (k * x - w * t) - 1.0)
               + 1e-4 * rng.standard_normal(t.size))
        c = harmonic_amplitudes(t, eta, period, 2.0, 4)
        assert c[0] == pytest.approx(0.02 * np.exp(1j * (k * x + 0.3)), abs=3e-5)
        assert c[1] == pytest.approx(0.004 * np.exp(1j * (2 * k * x - 1.0)), abs=3e-5)


def test_the_filtered_height_is_the_noise_free_crest_to_trough_height():
    """A Stokes-like wave (crests sharper than troughs) sampled at T/40 with noise of 1 % of H,
    as an SPH gauge reads the shipped piston case: the raw zero up-crossing heights over 2 waves
    are biased up by the noise (+1.0 %); the height of the first five fitted harmonics is the
    noise-free wave's to 0.3 % and scatters less, and a wave without noise gives its own
    height."""
    period, height = 1.15, 0.035
    w = 2 * np.pi / period
    t = np.arange(0, 20, period / 40)
    clean = 0.5 * height * np.cos(w * t) + 0.05 * height * np.cos(2 * w * t)
    fine = np.linspace(0, period, 4001)
    true = np.ptp(0.5 * height * np.cos(w * fine) + 0.05 * height * np.cos(2 * w * fine))
    assert harmonic_height(harmonic_amplitudes(t, clean, period, 2.3, 2, 5)) == pytest.approx(
        true, rel=1e-6)
    raw, filtered = [], []
    rng = np.random.default_rng(7)
    for _ in range(200):
        noisy = clean + 0.01 * height * rng.standard_normal(t.size)
        raw.append(zero_upcrossing_waves(t, noisy, 2.3).heights[:2].mean())
        filtered.append(harmonic_height(harmonic_amplitudes(t, noisy, period, 2.3, 2, 5)))
    assert np.mean(raw) > 1.006 * true  # the noise's extremes add to the range
    assert abs(np.mean(filtered) / true - 1) < 0.003
    assert np.std(filtered) < 0.8 * np.std(raw)  # 0.52 % against 0.73 % of H


def test_bound_and_free_separates_two_second_harmonics():
    h, period = 0.2, waves.period_from_kh(0.5, 0.2)
    k, k_free = 0.5 / h, waves.wavenumber(period / 2, h)
    beat = 2 * np.pi / (k_free - 2 * k)
    x = np.linspace(0.6, 0.6 + beat / 4, 9)
    bound, free = 0.003 * np.exp(0.4j), 0.0015 * np.exp(-2.0j)
    c2 = bound * np.exp(2j * k * x) + free * np.exp(1j * k_free * x)
    b, f, resid = bound_and_free(x, c2, 2 * k, k_free)
    assert b == pytest.approx(bound, abs=1e-12) and f == pytest.approx(free, abs=1e-12)
    assert resid < 1e-12
    # noise of 1.5e-4 per component at each gauge (5 % of the bound wave): a quarter of a beat
    # separates the two to about twice that
    rng = np.random.default_rng(3)
    noisy = c2 + 1.5e-4 * (rng.standard_normal(x.size) + 1j * rng.standard_normal(x.size))
    b, f, resid = bound_and_free(x, noisy, 2 * k, k_free)
    assert abs(b - bound) < 4.5e-4 and abs(f - free) < 4.5e-4 and resid > 0


def test_free_second_harmonic_follows_a_drifting_first_harmonic():
    """A first harmonic that decays along the flume, with its bound harmonic, and a free wave: the
    local-bound split recovers the free wave where a constant-bound split cannot."""
    h, period = 0.2, waves.period_from_kh(0.5, 0.2)
    k, k_free = 0.5 / h, waves.wavenumber(period / 2, h)
    x = np.linspace(0.6, 2.9, 9)
    c1 = 0.014 * np.exp(-0.12 * x) * np.exp(1j * k * x)
    beta, free = 15.0 * np.exp(0.2j), 0.0004 * np.exp(1.1j)
    c2 = beta * c1 ** 2 + free * np.exp(1j * k_free * x)
    b, f, resid = free_second_harmonic(x, c1, c2, k_free)
    assert b == pytest.approx(beta, rel=1e-9) and f == pytest.approx(free, rel=1e-9)
    assert resid < 1e-12
    _, f_const, _ = bound_and_free(x, c2, 2 * k, k_free)
    assert abs(f_const - free) > 0.5 * abs(free)


def test_incident_and_reflected_from_gauge_records():
    """A partly standing wave recorded at five gauges over a quarter wavelength: the fit of the
    gauges' first harmonics gives back the incident wave and a 5 % reflection."""
    period, k = 1.98, 2.2222
    w = 2 * np.pi / period
    t = np.arange(0, 12, 0.01)
    x = np.linspace(0.675, 0.675 + 0.25 * 2 * np.pi / k, 5)
    a, r = 0.024 * np.exp(0.7j), 0.05 * 0.024 * np.exp(-1.9j)
    c1 = [harmonic_amplitudes(t, np.real((a * np.exp(1j * k * xg) + r * np.exp(-1j * k * xg))
                                         * np.exp(-1j * w * t)), period, 2.0, 4)[0] for xg in x]
    got_a, got_r, resid = incident_and_reflected(x, c1, k)
    assert got_a == pytest.approx(a, abs=1e-9) and got_r == pytest.approx(r, abs=1e-9)
    assert resid < 1e-9
    # a progressive wave alone has no reflection
    _, none, _ = incident_and_reflected(x, a * np.exp(1j * k * x), k)
    assert abs(none) < 1e-12
