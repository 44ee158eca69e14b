"""The C library's exp over arrays: the function the native sources' exp() links to.

The Python form of the force law and of the actuators' lags is held bit for bit to the native
plugin (tests/world/test_fossen_native.py, test_fossen_plugin.py). numpy's exp is not the C
library's on every machine: on a CPU with AVX-512 it is numpy's own vectorised code, which
differs from glibc's by one ulp on some 5% of arguments (an AMD EPYC, numpy 2.4), and a
servo's state then parts from the plugin's in its last digit. `math.exp` is the C library's.
Where the native sources evaluate exp(), the Python form calls this instead of `np.exp`: it is
slower (about 0.08 us an element against 0.004), on arrays of a vehicle's few actuators."""

from __future__ import annotations

import math

import numpy as np


def exp(x: np.ndarray | float) -> np.ndarray:
    """e**x elementwise (an array of x's shape, float64), each by the C library's exp."""
    a = np.asarray(x, dtype=float)
    return np.fromiter(map(math.exp, a.ravel().tolist()), dtype=float, count=a.size).reshape(
        a.shape
    )
