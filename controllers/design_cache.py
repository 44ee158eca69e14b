"""LQ designs computed once: in this process, and on disk between processes.

A design is a pure function of its weights (`LQConfig`), the vehicle's coefficients and the
code that computes it, so its key is a hash of the three (and of the numerical libraries'
versions). A run whose designs are on disk imports no python-control. The cache holds the
exact float64 gains, so a cached run is bit-identical to one that designs.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
from pathlib import Path

import numpy as np

import controllers
from controllers.config import LQConfig, build_controller
from controllers.lq import LQController, LQDesign
from sim.dynamics.params import VehicleParams

# The modules a design is computed by, and the libraries it calls.
_DESIGN_SOURCES = ("linear.py", "lq.py", "config.py")
_DESIGN_LIBRARIES = ("control", "numpy", "scipy")
# $AUVSIM_CACHE_DIR: where the cache is; "" switches the disk cache off.
CACHE_ENV = "AUVSIM_CACHE_DIR"

_CONTROLLERS: dict[str, LQController] = {}
_DESIGN_LISTS: dict[str, list[LQDesign]] = {}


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


def design_key(config: LQConfig, params: VehicleParams) -> str:
    """The key of the design of `config` for a vehicle of `params`."""
    h = hashlib.sha256()
    h.update(json.dumps([config.model_dump(mode="json"), params.model_dump(mode="json")]).encode())
    h.update(_design_code())
    return h.hexdigest()[:32]


def _load_cached(path: Path) -> LQController | None:
    try:
        with np.load(path) as f:
            return LQController(
                speeds=f["speeds"],
                Kx=f["Kx"],
                Ki=f["Ki"],
                **{k: float(f[k]) for k in ("dt", "u0", "n0", "u_low", "n_min", "n_max")},
            )
    except (OSError, KeyError, ValueError):
        return None


def _store_cached(path: Path, ctrl: LQController) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with tmp.open("wb") as f:
            np.savez(f, **{k: np.asarray(v) for k, v in vars(ctrl).items()})
        os.replace(tmp, path)
    except OSError:
        pass  # a cache that cannot be written is only slower


def cached_controller(config: LQConfig, params: VehicleParams) -> LQController:
    """The gain-scheduled controller of `config` for `params`: memoised, and cached on disk
    under `design_cache_dir()`. A design that fails raises `build_controller`'s ValueError."""
    key = design_key(config, params)
    if key in _CONTROLLERS:
        return _CONTROLLERS[key]
    folder = design_cache_dir()
    path = None if folder is None else folder / "lq" / f"{key}.npz"
    ctrl = None if path is None or not path.is_file() else _load_cached(path)
    if ctrl is None:
        ctrl, _ = build_controller(config, params)
        if path is not None:
            _store_cached(path, ctrl)
    _CONTROLLERS[key] = ctrl
    return ctrl


def cached_designs(config: LQConfig, params: VehicleParams) -> tuple[str, list[LQDesign]]:
    """(the design's key, the LQ designs of its gain table), once per process (the Kalman
    filter is built on them)."""
    key = design_key(config, params)
    if key not in _DESIGN_LISTS:
        _, _DESIGN_LISTS[key] = build_controller(config, params)
    return key, _DESIGN_LISTS[key]
