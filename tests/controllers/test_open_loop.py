"""The open-loop schedule as a controller (controllers/open_loop.py): piecewise-constant
propeller speeds per vehicle, read at the sample time only."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.open_loop import OpenLoop
from controllers.protocol import Command, Measurement


def _at(t: float, n: int = 2) -> tuple[Measurement, Command]:
    m = Measurement.empty(n)
    m.values[0] = t
    return m, Command.empty(n)


@pytest.fixture
def schedule() -> OpenLoop:
    return OpenLoop(
        times=[np.array([0.0, 10.0, 20.0]), np.array([0.0, 5.0])],
        speeds=[
            np.array([[5.2] * 4, [5.2, 3.0, 5.2, 3.0], [-2.6, 5.2, -2.6, 5.2]]),
            np.array([[1.0, 2.0, 3.0, 4.0], [0.0] * 4]),
        ],
    )


@pytest.mark.parametrize(
    ("t", "first", "second"),
    [
        (0.0, [5.2] * 4, [1.0, 2.0, 3.0, 4.0]),
        (4.9, [5.2] * 4, [1.0, 2.0, 3.0, 4.0]),
        (5.0, [5.2] * 4, [0.0] * 4),
        (9.999999, [5.2] * 4, [0.0] * 4),
        (10.0, [5.2, 3.0, 5.2, 3.0], [0.0] * 4),
        (25.0, [-2.6, 5.2, -2.6, 5.2], [0.0] * 4),
    ],
)
def test_each_vehicle_holds_its_last_step(schedule, t, first, second):
    out = schedule(*_at(t))
    assert out.shape == (2, 4)
    np.testing.assert_array_equal(out, [first, second])


def test_a_sample_time_a_rounding_short_of_a_step_is_on_the_step(schedule):
    # 0.1 s added 100 times is 9.99999999999998: the step at 10 s has started.
    t = sum([0.1] * 100)
    assert t < 10.0
    np.testing.assert_array_equal(schedule(*_at(t))[0], [5.2, 3.0, 5.2, 3.0])
    # The measurement's other readings change nothing: only the time is read.
    m, c = _at(12.0)
    m.values[1:] = 123.0
    c.values[:] = 1.0
    np.testing.assert_array_equal(schedule(m, c), schedule(*_at(12.0)))
