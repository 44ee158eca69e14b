"""Angles as shown (sim/outputs/angles.py): headings in [0, 360) degrees."""

from __future__ import annotations

import numpy as np
import pytest

from sim.outputs.angles import heading_deg


def test_heading_wraps_to_0_360():
    psi = np.radians([350.0, 359.9, 360.1, -0.1, -1e-17, 725.0])
    np.testing.assert_allclose(heading_deg(psi), [350.0, 359.9, 0.1, 359.9, 0.0, 5.0], atol=1e-9)


def test_a_heading_is_the_same_direction_in_degrees():
    psi = np.random.default_rng(0).uniform(-20.0, 20.0, 500)
    deg = heading_deg(psi)
    assert np.all((deg >= 0.0) & (deg < 360.0))
    np.testing.assert_allclose(np.cos(np.radians(deg)), np.cos(psi), atol=1e-12)
    np.testing.assert_allclose(np.sin(np.radians(deg)), np.sin(psi), atol=1e-12)
    assert heading_deg(np.array([np.pi / 2]))[0] == pytest.approx(90.0)  # east
