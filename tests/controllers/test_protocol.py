"""The controller protocol (controllers/protocol.py): every measured name reads its own row
of the buffer, `fresh` its validity, the copies a controller gets are copies, the command's
rows, and what a controller is built for."""

from __future__ import annotations

import numpy as np

from controllers.protocol import (
    COMMANDED,
    MEASURED,
    Command,
    ControllerSpec,
    LoggingController,
    Measurement,
)


def _numbered(n: int = 3) -> Measurement:
    """A measurement whose row i holds 100 i + vehicle: every value tells where it is."""
    values = 100.0 * np.arange(len(MEASURED))[:, None] + np.arange(n)[None, :]
    valid = np.zeros((len(MEASURED), n), dtype=bool)
    valid[::2, 1] = True  # every other reading fresh for vehicle 1
    return Measurement(values, valid)


def test_every_measured_name_is_its_row_of_the_buffer():
    m = _numbered()
    assert m.n_vehicles == 3
    assert len(set(MEASURED)) == len(MEASURED) == 19
    for i, name in enumerate(MEASURED):
        np.testing.assert_array_equal(getattr(m, name), 100.0 * i + np.arange(3), err_msg=name)
        # A view of the runner's buffer, not a copy: it changes when the buffer does.
        assert np.shares_memory(getattr(m, name), m.values)
    assert MEASURED[:13] == (
        "t",
        "x",
        "y",
        "z",
        "phi",
        "theta",
        "psi",
        "u",
        "v",
        "w",
        "p",
        "q",
        "r",
    )


def test_fresh_is_the_validity_of_each_reading():
    m = _numbered()
    assert list(m.fresh) == list(MEASURED) and len(m.fresh) == len(MEASURED)
    for i, name in enumerate(MEASURED):
        np.testing.assert_array_equal(m.fresh[name], [False, i % 2 == 0, False], err_msg=name)


def test_rows_are_copies_in_the_order_asked():
    m = _numbered()
    rows = m.rows(("psi", "u", "z"))
    np.testing.assert_array_equal(rows[:, 0], m.psi)
    np.testing.assert_array_equal(rows[:, 1], m.u)
    np.testing.assert_array_equal(rows[:, 2], m.z)
    assert rows.shape == (3, 3)
    rows[:] = -1.0
    assert m.psi[0] == 600.0  # the buffer is untouched
    fresh = m.fresh_rows(("t", "x"))
    np.testing.assert_array_equal(fresh, [[False, False], [True, False], [False, False]])


def test_an_empty_measurement_and_command():
    m = Measurement.empty(2)
    assert m.values.shape == (len(MEASURED), 2) and not m.values.any() and m.valid.all()
    c = Command.empty(2)
    assert c.values.shape == (len(COMMANDED), 2) and np.isnan(c.values).all()
    c.values[:] = [[1.0, 1.5], [0.5, 0.6], [0.1, 0.2]]
    np.testing.assert_array_equal(c.u_cmd, [1.0, 1.5])
    np.testing.assert_array_equal(c.z_cmd, [0.5, 0.6])
    np.testing.assert_array_equal(c.psi_cmd, [0.1, 0.2])
    rows = c.rows()
    np.testing.assert_array_equal(rows, [[1.0, 0.5, 0.1], [1.5, 0.6, 0.2]])
    rows[0, 0] = 9.0
    assert c.u_cmd[0] == 1.0
    assert COMMANDED == ("u_cmd", "z_cmd", "psi_cmd")


def test_a_spec_defaults_to_no_seeds_and_no_params():
    spec = ControllerSpec(2, 0.1, np.full(2, -2.6), np.full(2, 5.2))
    assert spec.seeds.shape == (0,) and dict(spec.params) == {}
    other = ControllerSpec(2, 0.1, np.full(2, -2.6), np.full(2, 5.2))
    assert spec.params is not other.params  # each spec its own table


def test_a_logging_controller_is_one_with_columns_and_logged():
    class Logs:
        columns = ("a",)

        def __call__(self, measurement, command):
            return np.zeros((1, 4))

        def logged(self):
            return np.zeros((1, 1))

    class Plain:
        def __call__(self, measurement, command):
            return np.zeros((1, 4))

    assert isinstance(Logs(), LoggingController)
    assert not isinstance(Plain(), LoggingController)
