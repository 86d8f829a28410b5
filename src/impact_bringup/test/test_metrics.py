"""Impact metrics on sampled signals with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_bringup.metrics import impact_metrics


def _sampled(omega: float, amplitude: float, t_end: float, offset: float = 0.0):
    """Approach at speed v, half a sine in the wall, leave at speed v (x < 0 is outside)."""
    t = np.arange(0.0, t_end, 1e-3)
    v, t_sep = amplitude * omega, offset + math.pi / omega
    x = amplitude * np.sin(omega * (t - offset))
    x = np.where(t < offset, v * (t - offset), x)
    x = np.where(t > t_sep, -v * (t - t_sep), x)
    return t, x, 1e5 * np.clip(x, 0.0, None)


def test_half_sine_impact():
    omega, amp = 150.0, 5e-4
    t, x, f = _sampled(omega, amp, 0.05, offset=0.0003)
    m = impact_metrics(t, x, f)
    assert m.peak_penetration == pytest.approx(amp, rel=2e-3)
    assert m.time_of_peak == pytest.approx(0.0003 + math.pi / (2 * omega), abs=5e-5)
    assert m.separated
    # Linear interpolation of the crossings on a 1 ms grid.
    assert m.contact_duration == pytest.approx(math.pi / omega, abs=5e-5)
    # The largest force sample lies within half a sample period of the pulse's peak K_e A.
    k_amp = 1e5 * amp
    assert k_amp * math.cos(0.5e-3 * omega) <= m.peak_force <= k_amp


def test_half_sine_impact_with_within_step_peaks():
    """Given each step's exact peak (as the simulator reports it), the analytic pulse's."""
    omega, amp, offset, wall = 150.0, 5e-4, 0.0003, 1e5
    t, x, f = _sampled(omega, amp, 0.05, offset=offset)
    t_peak = offset + math.pi / (2 * omega)
    # each step (t[i-1], t[i]]: its largest penetration, where, and the force there
    step_t = np.clip(t_peak, np.concatenate(([0.0], t[:-1])), t)
    inside = (step_t >= offset) & (step_t <= offset + math.pi / omega)
    step_x = np.where(inside, amp * np.sin(omega * (step_t - offset)), x)
    m = impact_metrics(t, x, f, step_peaks=(step_x, step_t, wall * np.clip(step_x, 0.0, None)))
    assert m.peak_penetration == pytest.approx(amp, rel=1e-12)
    assert m.time_of_peak == pytest.approx(t_peak, abs=1e-12)
    assert m.peak_force == pytest.approx(wall * amp, rel=1e-12)


def test_stays_in_contact():
    t = np.arange(0, 0.05, 1e-3)
    x = 1e-4 * (1 - np.exp(-t / 0.005)) + 1e-9
    m = impact_metrics(t, x, 1e5 * x)
    assert not m.separated and math.isnan(m.contact_duration)
    assert m.as_dict()["contact_duration"] is None


def test_no_contact_or_bad_input_raises():
    t = np.arange(0, 0.01, 1e-3)
    with pytest.raises(ValueError, match="never touched"):
        impact_metrics(t, -np.ones_like(t), np.zeros_like(t))
    with pytest.raises(ValueError, match="aligned"):
        impact_metrics(t, t[:-1], t)
