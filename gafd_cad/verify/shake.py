"""The shake's profile: a sine under a Hann window (smooth start and end), and its peaks against a
plain sine's, which scale the amplitude so the shake peaks at the settings' acceleration and angle."""

from __future__ import annotations

import numpy as np


def window(u: np.ndarray, periods: int) -> np.ndarray:
    """A windowed sine over [0, 1): ``periods`` periods under a Hann window (smooth ends)."""
    return np.sin(2 * np.pi * periods * u) * np.sin(np.pi * u) ** 2


def _peaks(periods: int) -> tuple[float, float]:
    """The windowed sine's peak acceleration and peak value, per unit amplitude, relative to a
    plain sine of the same frequency."""
    u = np.linspace(0, 1, 20001)
    x = window(u, periods)
    a = np.gradient(np.gradient(x, u), u) / (2 * np.pi * periods) ** 2
    return float(np.abs(a).max()), float(np.abs(x).max())


PEAK = {n: _peaks(n)[0] for n in (1, 2, 3)}  # peak acceleration, per shake_periods
AMP_PEAK = {n: _peaks(n)[1] for n in (1, 2, 3)}  # peak value

__all__ = ["AMP_PEAK", "PEAK", "window"]
