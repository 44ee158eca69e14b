"""Acoustic position fixes, as pure functions over vehicles (docs/navigation.md).

Two kinds, each from the scenario's `[navigation]` (where the beacons or the transceiver are)
and the sensors file's `[lbl]` / `[usbl]` at the run's grade (how good they are):

- **LBL**: every cycle (1 / rate_hz) the vehicle gets the slant range to each beacon,
  `|p - b| + n`, n white with `range_noise_std`; with `outlier_probability` a range is a
  multipath arrival, longer by a uniform draw in (0, outlier_max_m]; with
  `dropout_probability` it is missing.
- **USBL**: every cycle a transceiver at s measures the slant range `|p - s|` and the
  horizontal bearing atan2(east, north) of the vehicle from it, each with its white noise;
  an outlier lengthens the range; a dropout loses the fix.

The ranges of a cycle are the truth at the sample instant: the travel time (tens of ms in a
basin) and the vehicle's motion over it are not modelled, nor is a sound-speed error.

Randomness: each vehicle has its own generator (the navigation's stream of its run seed,
sim/run/parts/navigation.py) and draws a fixed number of values per fix, so a batch of N
vehicles equals N single runs bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import ValidationError

from sim.errors import InputError
from sim.run.instruments import LBLParams, USBLParams, sensors_file_with_grade
from sim.tomlfile import input_error_from

Kind = Literal["lbl", "usbl"]
# Times on the control grid are compared with this slack (s).
_TIME_SLACK_S = 1e-9
# Which grade factor scales which acoustic value (as sim/run/instruments.py's _SCALED).
_SCALED = {
    "noise": ("range_noise_std", "bearing_noise_std"),
    "dropouts": ("outlier_probability", "dropout_probability"),
}


@dataclass(frozen=True)
class LoadedAcoustics:
    """One kind's instrument values at a grade, with a scenario's replacements, and each
    value's provenance."""

    kind: Kind
    params: LBLParams | USBLParams
    update_rates: bool
    provenance: dict[str, str]


def load_acoustics(
    path: str | Path,
    grade: str,
    kind: Kind,
    *,
    overrides: Mapping[str, Any] | None = None,
    overrides_source: str | Path | None = None,
) -> LoadedAcoustics:
    """The sensors file's `[lbl]` or `[usbl]` scaled by the factors of `grade`, then the
    scenario's `navigation.<kind>` values (each the value used). Errors are `InputError`s
    naming the file and the key (a grade or a table the file lacks)."""
    path = Path(path)
    file, provenance, source = sensors_file_with_grade(
        path, grade, overrides_source, "sensors.grade"
    )
    table = getattr(file, kind)
    if table is None:
        raise InputError(path, kind, f"missing: [navigation] fixes = {kind!r} needs it")
    scales = file.grades[grade]
    values = table.model_dump()
    for factor, keys in _SCALED.items():
        for key in keys:
            if key in values:
                values[key] *= getattr(scales, factor)
    prov = {f"{kind}.{k}": f"{provenance[f'{kind}.{k}']} (grade {grade})" for k in values}
    for key, value in (overrides or {}).items():
        if value is not None:
            values[key] = value
            prov[f"{kind}.{key}"] = f"override: {source}"
    model = LBLParams if kind == "lbl" else USBLParams
    try:
        params = model.model_validate(values)
    except ValidationError as exc:
        raise input_error_from(exc, source, prefix=("navigation", kind)) from None
    return LoadedAcoustics(kind, params, scales.update_rates, prov)


@dataclass(frozen=True)
class AcousticModel:
    """What `acoustics_step` needs of one kind of fix: the beacons (LBL, (B, 3)) or the
    transceiver (USBL, (1, 3)), NED m, and the instrument's values at the control sample."""

    kind: Kind
    sites: np.ndarray
    range_std: float
    bearing_std: float  # rad (USBL)
    period_s: float  # 0: a fix at every control sample
    dt: float
    outlier_p: float
    outlier_max_m: float
    dropout_p: float

    @property
    def n_values(self) -> int:
        """Values per fix: one range per beacon, or a USBL's range and bearing."""
        return self.sites.shape[0] if self.kind == "lbl" else 2


def acoustic_model(
    loaded: LoadedAcoustics, sites: Sequence[Sequence[float]], *, dt_s: float
) -> AcousticModel:
    """The model of `loaded` with its beacons (or transceiver) at `sites` (NED, m)."""
    p = loaded.params
    period = 1.0 / p.rate_hz
    if not loaded.update_rates or period <= dt_s * (1.0 + 1e-9):
        period = 0.0
    return AcousticModel(
        kind=loaded.kind,
        sites=np.array(sites, dtype=float).reshape(-1, 3),
        range_std=p.range_noise_std,
        bearing_std=getattr(p, "bearing_noise_std", 0.0),
        period_s=period,
        dt=dt_s,
        outlier_p=p.outlier_probability,
        outlier_max_m=p.outlier_max_m,
        dropout_p=p.dropout_probability,
    )


def fix_due(model: AcousticModel, t: float | np.ndarray) -> np.ndarray:
    """Whether a cycle falls in (t - dt, t] (always at t = 0): a bool, or (n,) for the times
    (n,) of vehicles whose runs started apart."""
    if model.period_s == 0.0:
        return np.ones(np.shape(t), dtype=bool)
    t = np.asarray(t, dtype=float)
    now = np.floor((t + _TIME_SLACK_S) / model.period_s)
    before = np.floor((t - model.dt + _TIME_SLACK_S) / model.period_s)
    return (now > before) | (t < _TIME_SLACK_S)


def true_values(model: AcousticModel, position: np.ndarray) -> np.ndarray:
    """(n, n_values) what an exact instrument reports for the vehicles at `position` (n, 3):
    the slant range to each beacon, or the USBL's slant range and bearing (rad, from north
    toward east, in (-pi, pi])."""
    d = np.asarray(position, dtype=float)[:, None, :] - model.sites[None, :, :]
    rng = np.sqrt(np.sum(d**2, axis=2))
    if model.kind == "lbl":
        return rng
    return np.stack([rng[:, 0], np.arctan2(d[:, 0, 1], d[:, 0, 0])], axis=1)


@dataclass(frozen=True)
class Fixes:
    """One sample's fixes of n vehicles: `values` (n, n_values), `valid` (n, n_values) where a
    value arrived, `outlier` (n, n_values) where it is a multipath arrival (the truth, for the
    record: the filter does not know it)."""

    values: np.ndarray
    valid: np.ndarray
    outlier: np.ndarray


def acoustics_step(
    model: AcousticModel,
    position: np.ndarray,
    due: np.ndarray,
    generators: Sequence[np.random.Generator],
) -> Fixes:
    """The fixes of the vehicles at `position` (n, 3) whose cycle is `due` (n,) bool; each
    due vehicle draws 4 * n_values numbers from its own generator (the others none)."""
    n, m = position.shape[0], model.n_values
    values = true_values(model, position)
    valid = np.zeros((n, m), dtype=bool)
    outlier = np.zeros((n, m), dtype=bool)
    for i in np.flatnonzero(due):
        g = generators[i]
        noise = g.standard_normal(m)
        u = g.random((3, m))
        if model.kind == "lbl":
            values[i] += model.range_std * noise
            outlier[i] = u[0] < model.outlier_p
            values[i] += np.where(outlier[i], model.outlier_max_m * (1.0 - u[1]), 0.0)
            valid[i] = u[2] >= model.dropout_p
        else:
            values[i, 0] += model.range_std * noise[0]
            values[i, 1] = _wrap(values[i, 1] + model.bearing_std * noise[1])
            outlier[i, 0] = u[0, 0] < model.outlier_p
            values[i, 0] += model.outlier_max_m * (1.0 - u[1, 0]) if outlier[i, 0] else 0.0
            valid[i] = u[2, 0] >= model.dropout_p
    return Fixes(values, valid, outlier)


def _wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    a = math.remainder(angle, 2.0 * math.pi)
    return math.pi if a == -math.pi else a
