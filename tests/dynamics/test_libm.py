"""sim/dynamics/libm.py: exp over arrays by the C library's exp, the function the native
sources' exp() links to, bit for bit and in the argument's shape."""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np
import pytest

from sim.dynamics import libm


def _c_exp():
    """The C library's double exp(double), as the native plugin calls it."""
    name = ctypes.util.find_library("m")
    if name is None:
        pytest.skip("no C maths library to load here")
    c = ctypes.CDLL(name).exp
    c.restype, c.argtypes = ctypes.c_double, [ctypes.c_double]
    return c


def test_each_element_is_the_c_librarys_exp_bit_for_bit():
    """20 000 arguments over the lags' decays exp(-t / tau) (t / tau up to 50) and beyond,
    each equal in every bit to the C library's exp of it (numpy's exp differs from it on some
    5% of them on an AVX-512 CPU)."""
    c_exp = _c_exp()
    rng = np.random.default_rng(5)
    x = np.concatenate([-rng.uniform(0.0, 50.0, 15_000), rng.uniform(-700.0, 700.0, 5_000)])
    got = libm.exp(x)
    want = np.array([c_exp(float(v)) for v in x])
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))


def test_the_shape_is_the_arguments():
    """A vehicle's actuators (K,), a batch's (N, K), one number (a 0-d array), none (0,)."""
    for shape in [(3,), (4, 2), (), (0,)]:
        x = -np.arange(int(np.prod(shape)), dtype=float).reshape(shape) / 7.0
        got = libm.exp(x)
        assert got.shape == shape
        np.testing.assert_allclose(got, np.exp(x), rtol=1e-15, atol=0.0)
    assert libm.exp(0.0) == 1.0
    assert libm.exp([0.0, -np.inf]).tolist() == [1.0, 0.0]
