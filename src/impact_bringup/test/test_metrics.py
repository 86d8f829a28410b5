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
    assert m.peak_force == pytest.approx(1e5 * x.max())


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
