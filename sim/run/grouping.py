"""Which vehicles of a batch share something: the parts and the controller step the vehicles
that share a model (a command schedule, an instrument model, an acoustic model, a Kalman
filter) together, once per group."""

from __future__ import annotations

import numpy as np


def groups(keys: list[str]) -> list[np.ndarray]:
    """Indices of the vehicles that share each key, in first-seen order."""
    seen: dict[str, list[int]] = {}
    for i, key in enumerate(keys):
        seen.setdefault(key, []).append(i)
    return [np.array(v) for v in seen.values()]
