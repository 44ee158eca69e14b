"""Controller designs computed once: in this process, and on disk between processes.

A design (the LQ's gain table, the LQG's Kalman filters, the reconfigurable LQ's fault
designs) is a pure function of its inputs (the weights `LQConfig`, the vehicle's coefficients,
the noise, the healths) and of the code that computes it, so its key is a hash of both (and
of the numerical libraries' versions). A run whose designs are on disk imports no
python-control. The cache holds the exact float64 arrays, so a cached run is bit-identical to
one that designs.

The disk is not trusted: every entry holds its key and a digest of its own arrays, both
checked when it is read, and anything that does not match, does not read or has the wrong
shapes is a miss (recomputed and written again). Entries are written with mode 0600 in
folders of mode 0700; a cache folder or an entry that another user owns, or that anyone but
its owner may write (its group, or others), is not used. Where a design came from
(`Provenance`: computed or cached, and a digest of its arrays) is recorded by the runner.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
import stat
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import controllers
from controllers.config import LQConfig, build_controller
from controllers.estimator import KalmanFilter, design_kalman
from controllers.lq import LQController, LQDesign
from controllers.reconfigure import ReconfigurableLQ, build_reconfigurable
from sim.dynamics.faults import Health
from sim.dynamics.params import VehicleParams
from sim.tomlfile import derived

# The modules a design is computed by, and the libraries it calls.
_DESIGN_SOURCES = ("linear.py", "lq.py", "config.py", "estimator.py", "reconfigure.py")
_DESIGN_LIBRARIES = ("control", "numpy", "scipy")
# $AUVSIM_CACHE_DIR: where the cache is; "" switches the disk cache off.
CACHE_ENV = "AUVSIM_CACHE_DIR"
# The entry format; a file of another format is a miss.
_FORMAT = "auvsim.design-cache/2"

Arrays = dict[str, np.ndarray]


@dataclass(frozen=True)
class Provenance:
    """Where a design came from: its kind, its key (the hash of its inputs and code),
    "computed" or "cached" (memory or disk), and the sha256 of its arrays."""

    kind: str
    key: str
    source: str
    digest: str

    def as_json(self) -> dict[str, str]:
        """What summary.json records: the design's kind and the digest of its arrays, the
        same whether it was computed or cached (and whatever the code version that keyed it,
        as long as the arrays are the same)."""
        return {"kind": self.kind, "sha256": self.digest}


# Every design fetched in this process, in order (the runner reads its own designs' entries).
_MEMORY: dict[tuple[str, str], tuple[Arrays, str]] = {}


def design_cache_dir() -> Path | None:
    """Where designs are cached: $AUVSIM_CACHE_DIR, else $XDG_CACHE_HOME/auvsim, else
    ~/.cache/auvsim; AUVSIM_CACHE_DIR="" switches the disk cache off."""
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return Path(env) if env else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "auvsim"


@functools.cache
def _design_code() -> bytes:
    """What, besides its inputs, a design depends on: the code that computes it and the
    libraries' versions (read once per process)."""
    folder = Path(controllers.__file__).parent
    parts = [(folder / name).read_bytes() for name in _DESIGN_SOURCES]
    parts += [importlib.metadata.version(lib).encode() for lib in _DESIGN_LIBRARIES]
    return b"\0".join(parts)


def inputs_key(kind: str, inputs: Any) -> str:
    """The key of a design of `kind` from its JSON-able `inputs` and the design code."""
    h = hashlib.sha256()
    h.update(kind.encode() + b"\0")
    h.update(json.dumps(inputs, sort_keys=True, allow_nan=True).encode())
    h.update(_design_code())
    return h.hexdigest()[:32]


def design_key(config: LQConfig, params: VehicleParams) -> str:
    """The key of the LQ gain table of `config` for a vehicle of `params`."""
    return inputs_key("lq", _lq_inputs(config, params))


def _lq_inputs(config: LQConfig, params: VehicleParams) -> list[Any]:
    return [config.model_dump(mode="json"), params.model_dump(mode="json")]


def arrays_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """sha256 of named arrays: their names, dtypes, shapes and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _usable_dir(folder: Path) -> bool:
    """A cache folder this process may trust: it does not exist yet, or it is a real
    folder owned by this user that neither the group nor others may write."""
    try:
        st = folder.lstat()
    except FileNotFoundError:
        return True
    except OSError:
        return False
    if not stat.S_ISDIR(st.st_mode):
        return False
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return False
    return not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _entry_dir(kind: str) -> Path | None:
    base = design_cache_dir()
    if base is None:
        return None
    for folder in (base, base / kind):
        if not _usable_dir(folder):
            return None
    return base / kind


def _read_entry(path: Path, key: str, check: Callable[[Arrays], bool]) -> Arrays | None:
    try:
        st = path.lstat()
        if not stat.S_ISREG(st.st_mode) or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return None
        if hasattr(os, "getuid") and st.st_uid != os.getuid():
            return None
        with np.load(path, allow_pickle=False) as f:
            stored = {name: f[name] for name in f.files}
    except (OSError, ValueError, KeyError, EOFError):
        return None
    meta = stored.pop("__meta__", None)
    if meta is None:
        return None
    try:
        fmt, stored_key, digest = (str(x) for x in meta.tolist())
    except (TypeError, ValueError):
        return None
    if fmt != _FORMAT or stored_key != key or digest != arrays_digest(stored):
        return None
    try:
        ok = check(stored)
    except (KeyError, ValueError, TypeError, IndexError):
        ok = False
    return stored if ok else None


def _write_entry(folder: Path, path: Path, key: str, arrays: Arrays) -> None:
    try:
        for f in (folder.parent, folder):
            f.mkdir(mode=0o700, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as out:
            meta = np.array([_FORMAT, key, arrays_digest(arrays)])
            np.savez(out, __meta__=meta, **arrays)
        os.replace(tmp, path)
    except OSError:
        pass  # a cache that cannot be written is only slower


def cached(
    kind: str,
    inputs: Any,
    compute: Callable[[], Arrays],
    check: Callable[[Arrays], bool],
    *,
    key: str | None = None,
) -> tuple[Arrays, Provenance]:
    """The arrays of a design of `kind` with `inputs`: from this process's memory, from the
    disk cache (if its entry is whole, its own and `check` accepts it), or `compute()`d
    (and stored). Returns them with their provenance. `key`: `inputs_key(kind, inputs)`
    when the caller has it already."""
    key = inputs_key(kind, inputs) if key is None else key
    if (kind, key) in _MEMORY:
        arrays, digest = _MEMORY[(kind, key)]
        return arrays, Provenance(kind, key, "cached", digest)
    folder = _entry_dir(kind)
    path = None if folder is None else folder / f"{key}.npz"
    arrays = None if path is None else _read_entry(path, key, check)
    source = "cached"
    if arrays is None:
        arrays = {name: np.asarray(v) for name, v in compute().items()}
        source = "computed"
        if folder is not None and path is not None:
            _write_entry(folder, path, key, arrays)
    digest = arrays_digest(arrays)
    _MEMORY[(kind, key)] = (arrays, digest)
    return arrays, Provenance(kind, key, source, digest)


# --- the LQ's gain table -------------------------------------------------------------------
_SCALARS = ("dt", "u0", "n0", "u_low", "n_min", "n_max")


def controller_arrays(ctrl: LQController) -> Arrays:
    return {k: np.asarray(v, dtype=float) for k, v in vars(ctrl).items()}


def _controller_of(a: Arrays) -> LQController:
    return LQController(
        speeds=a["speeds"], Kx=a["Kx"], Ki=a["Ki"], **{k: float(a[k]) for k in _SCALARS}
    )


def _controller_ok(a: Arrays) -> bool:
    s = a["speeds"]
    n = s.shape[0] if s.ndim == 1 else -1
    finite = all(np.isfinite(a[k]).all() for k in ("speeds", "Kx", "Ki", *_SCALARS))
    return (
        n >= 1
        and a["Kx"].shape == (n, 4, 6)
        and a["Ki"].shape == (n, 4, 3)
        and all(a[k].shape == () for k in _SCALARS)
        and finite
        and bool(np.all(np.diff(s) > 0))
    )


def cached_controller(config: LQConfig, params: VehicleParams) -> LQController:
    """The gain-scheduled controller of `config` for `params` (memoised, cached on disk).
    A design that fails raises `build_controller`'s ValueError."""
    return controller_with_provenance(config, params)[0]


def controller_with_provenance(
    config: LQConfig, params: VehicleParams
) -> tuple[LQController, Provenance]:
    # The key of the same (frozen) weights and coefficients objects worked out once: a
    # batch's alike vehicles share them (sim.tomlfile.derived).
    key = derived((config, params), "lq design key", lambda: design_key(config, params))
    arrays, prov = cached(
        "lq",
        None,
        lambda: controller_arrays(build_controller(config, params)[0]),
        _controller_ok,
        key=key,
    )
    return _controller_of(arrays), prov


_DESIGN_LISTS: dict[str, list[LQDesign]] = {}


def cached_designs(config: LQConfig, params: VehicleParams) -> tuple[str, list[LQDesign]]:
    """(the design's key, the LQ designs of its gain table), once per process: what a filter
    or a reconfiguration that is not cached is designed from."""
    key = design_key(config, params)
    if key not in _DESIGN_LISTS:
        _, _DESIGN_LISTS[key] = build_controller(config, params)
    return key, _DESIGN_LISTS[key]


# --- the LQG's Kalman filter ---------------------------------------------------------------
_FILTER_FIELDS = ("speeds", "Phi", "Gamma", "Qd", "R", "P_ss", "L_ss", "process_std", "dt")


def _filter_ok(a: Arrays) -> bool:
    n = a["speeds"].shape[0]
    shapes = {
        "Phi": (n, 6, 6),
        "Gamma": (n, 6, 4),
        "Qd": (n, 6, 6),
        "R": (6, 6),
        "P_ss": (n, 6, 6),
        "L_ss": (n, 6, 6),
        "process_std": (6,),
        "dt": (),
    }
    return all(a[k].shape == s for k, s in shapes.items()) and all(
        np.isfinite(a[k]).all() for k in _FILTER_FIELDS
    )


def cached_kalman(
    config: LQConfig,
    params: VehicleParams,
    *,
    process_std: np.ndarray,
    measurement_std: np.ndarray,
) -> tuple[KalmanFilter, Provenance]:
    """The Kalman filter on the LQ designs of `config` for `params` with these noises
    (`controllers.estimator.design_kalman`), memoised and cached on disk."""
    process_std = np.asarray(process_std, dtype=float)
    measurement_std = np.asarray(measurement_std, dtype=float)

    def compute() -> Arrays:
        _, designs = cached_designs(config, params)
        f = design_kalman(designs, process_std=process_std, measurement_std=measurement_std)
        return {k: np.asarray(getattr(f, k), dtype=float) for k in _FILTER_FIELDS}

    inputs = [*_lq_inputs(config, params), process_std.tolist(), measurement_std.tolist()]
    a, prov = cached("kalman", inputs, compute, _filter_ok)
    f = KalmanFilter(**{k: a[k] for k in _FILTER_FIELDS[:-1]}, dt=float(a["dt"]))
    return f, prov


# --- the reconfigurable LQ's fault designs -------------------------------------------------
_HEALTH_FIELDS = ("pinned", "pinned_rps", "scale", "n_lo", "n_hi")
_TABLE_FIELDS = ("Kx", "Ki", "pinned", "pinned_rps", "n_lo", "n_hi", "offset_decay")


def _health_inputs(h: Health) -> list[list[float]]:
    return [
        np.nan_to_num(np.asarray(getattr(h, k), dtype=float), nan=-1e300).tolist()
        for k in _HEALTH_FIELDS
    ]


def _table_ok(a: Arrays) -> bool:
    c, s = a["Kx"].shape[:2]
    return (
        a["Kx"].shape == (c, s, 4, 6)
        and a["Ki"].shape == (c, s, 4, 3)
        and all(a[k].shape == (c, 4) for k in ("pinned", "pinned_rps", "n_lo", "n_hi"))
        and all(a[f"health_{k}"].shape == (c, 4) for k in _HEALTH_FIELDS)
        and np.isfinite(a["Kx"]).all()
        and np.isfinite(a["Ki"]).all()
        and _controller_ok({k[5:]: v for k, v in a.items() if k.startswith("base_")})
    )


def cached_reconfigurable(
    config: LQConfig, params: VehicleParams, healths: Sequence[Health]
) -> tuple[ReconfigurableLQ, Provenance]:
    """The reconfigurable LQ's design table for `healths` (`controllers.reconfigure.
    build_reconfigurable`), memoised and cached on disk. A design that fails raises its
    ValueError."""

    def compute() -> Arrays:
        table, _ = build_reconfigurable(config, params, healths)
        out = {k: np.asarray(getattr(table, k)) for k in _TABLE_FIELDS}
        out["pinned"] = out["pinned"].astype(bool)
        out |= {f"base_{k}": v for k, v in controller_arrays(table.base).items()}
        for k in _HEALTH_FIELDS:
            out[f"health_{k}"] = np.stack([np.asarray(getattr(h, k)) for h in table.healths])
        return out

    inputs = [*_lq_inputs(config, params), [_health_inputs(h) for h in healths]]
    a, prov = cached("reconfigured", inputs, compute, _table_ok)
    healths_out = tuple(
        Health(*(a[f"health_{k}"][i] for k in _HEALTH_FIELDS)) for i in range(a["Kx"].shape[0])
    )
    table = ReconfigurableLQ(
        base=_controller_of({k[5:]: v for k, v in a.items() if k.startswith("base_")}),
        Kx=a["Kx"],
        Ki=a["Ki"],
        pinned=a["pinned"].astype(bool),
        pinned_rps=a["pinned_rps"],
        n_lo=a["n_lo"],
        n_hi=a["n_hi"],
        offset_decay=float(a["offset_decay"]),
        healths=healths_out,
    )
    return table, prov
