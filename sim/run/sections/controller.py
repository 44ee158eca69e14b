"""`[controller]`: what drives the vehicle with a feedback (the LQ, the PID, a user's Python
controller; docs/controllers.md), its keys by type, and a Python controller's `entry` parsed
once."""

# pydantic copies a field's mutable default for each instance; ruff knows that only of a
# direct BaseModel subclass, and `Table` is imported from sim/run/sections/base.py.
# ruff: noqa: RUF012

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

from pydantic import Field, GetCoreSchemaHandler, StrictBool
from pydantic_core import core_schema

from sim.errors import InputError
from sim.paths import MODELS_DIR
from sim.run.sections.base import Finite, Section, Table
from sim.world.tank import Tank

# How long a Python controller's `entry` may be: a path and a name.
_ENTRY_CHARS = (3, 4096)


@dataclass(frozen=True)
class ControllerEntry:
    """A Python controller's `entry`, parsed once (by the schema): `where` is "FILE.py" (a file
    relative to the scenario) or "package.module", `name` the factory in it. It is written
    back (summary.json's content, a sweep's scenario files, messages) as the text it came
    from, `str(entry)`."""

    where: str
    name: str

    @classmethod
    def parse(cls, text: str) -> ControllerEntry:
        """The text split at its last ':' into WHERE and NAME; ValueError unless both are there
        and NAME is a Python identifier."""
        where, sep, name = text.rpartition(":")
        if not sep or not where or not name.isidentifier():
            raise ValueError(
                "must be 'FILE.py:NAME' (a file relative to the scenario) or 'package.module:NAME'"
            )
        return cls(where, name)

    @property
    def is_file(self) -> bool:
        """It names a Python file (else a module to import)."""
        return self.where.endswith(".py")

    def __str__(self) -> str:
        return f"{self.where}:{self.name}"

    @classmethod
    def __get_pydantic_core_schema__(
        cls, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        # A string in the file (and in any dump of the section), a ControllerEntry once parsed.
        low, high = _ENTRY_CHARS
        return core_schema.no_info_after_validator_function(
            cls.parse,
            core_schema.str_schema(min_length=low, max_length=high),
            serialization=core_schema.to_string_ser_schema(when_used="always"),
        )


class ControllerSection(Table):
    """What drives the vehicle: the LQ servo (`type = "lq"`: its weights file plus
    per-scenario overrides of its tables; with `reconfigure`, the LQ is redesigned for each
    fault when it is detected, controllers/reconfigure.py), the PID autopilot (`type =
    "pid"`: its gains file plus per-scenario overrides of its tables, controllers/pid.py), a
    dynamic-positioning controller of a vehicle that holds a position (`type = "dp_pid"`,
    Fossen's nonlinear PID, or `"fossen_lq"`, the LQ with integral action, each with the thrust
    allocation, controllers/station_keeping.py; `tuning` its file), the depth-and-heading
    autopilot of a vehicle with fins (`type = "depth_heading"`, controllers/depth_heading.py:
    PVS's REMUS 100 autopilot; `tuning` its file, `propeller_rps` its propeller), or a user's own
    controller (`type = "python"`: `entry` names it, `params` is handed to it;
    sim/run/user_controller.py, docs/controllers.md)."""

    type: Literal["lq", "pid", "python", "dp_pid", "fossen_lq", "depth_heading"] = "lq"
    # type = "python": "FILE.py:NAME" (the file relative to the scenario) or
    # "package.module:NAME"; NAME(spec) returns the controller.
    entry: ControllerEntry | None = None
    params: dict[str, Any] = {}
    weights: str = str(MODELS_DIR / "dusauv" / "dusauv_lq.toml")
    # Which surge speed the speed loop holds (and eq. (10)'s inversion uses): through the
    # water (the paper's u: a water-track DVL) or over the ground (a bottom-track DVL).
    # They differ only in a current (docs/scenarios.md, "[current]").
    speed_reference: Literal["water", "ground"] = "water"
    design: dict[str, Any] = {}
    Q: dict[str, Any] = {}
    R: dict[str, Any] = {}
    # The coefficients the gains are designed for: "nominal" (without [vehicle.perturbations],
    # what a real vehicle's controller knows) or "perturbed" (the simulated vehicle's own).
    design_vehicle: Literal["nominal", "perturbed"] = "nominal"
    # What the LQ sees: the readings ("none", the paper's LQ) or a Kalman filter's estimate
    # (the LQG, controllers/estimator.py); [controller.kalman] overrides its process noise.
    estimator: Literal["none", "kalman"] = "none"
    kalman: dict[str, Any] = {}
    # The sensors grade the filter's measurement noise is designed for (default: the run's
    # [sensors], with its overrides); the instruments of the run stay those of [sensors].
    estimator_grade: str | None = Field(
        default=None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$"
    )
    reconfigure: StrictBool = False
    reconfigured_Q: dict[str, Any] = {}
    reconfigured_R: dict[str, Any] = {}
    reconfiguration: dict[str, Any] = {}
    # type = "pid": the gains file and [controller.<table>] overrides of its tables.
    gains: str = str(MODELS_DIR / "dusauv" / "dusauv_pid.toml")
    speed: dict[str, Any] = {}
    depth: dict[str, Any] = {}
    pitch: dict[str, Any] = {}
    heading: dict[str, Any] = {}
    # type = "dp_pid" or "fossen_lq" (a vehicle that holds a position, controllers/
    # station_keeping.py), or "depth_heading" (the REMUS 100's autopilot through its fins,
    # controllers/depth_heading.py): the vehicle's tuning file (None: its folder's
    # controllers.toml).
    tuning: str | None = None
    # type = "depth_heading": the propeller's constant command (rev/s; None: the tuning
    # file's `propeller_rps`).
    propeller_rps: Finite | None = None
    # type = "depth_heading": gains replacing the tuning file's (plain numbers, its units).
    depth_heading: dict[str, Finite] = {}


# The [controller] keys of each type (besides `type`); the others are errors. Every key
# not named here is the LQ's.
_PYTHON_KEYS = ("entry", "params")
_PID_KEYS = ("gains", "speed", "depth", "pitch", "heading")
_STATION_KEEPING_KEYS = ("tuning",)
_AUTOPILOT_KEYS = ("propeller_rps", "depth_heading")
# The speed loop's reference and the vehicle the controller is built for: the LQ's and the PID's.
_LQ_AND_PID_KEYS = ("speed_reference", "design_vehicle")


def _types_of(key: str) -> tuple[str, ...]:
    """The controller types that take the [controller] key `key`."""
    if key in _PYTHON_KEYS:
        return ("python",)
    if key in _PID_KEYS:
        return ("pid",)
    if key in _STATION_KEEPING_KEYS:
        return ("dp_pid", "fossen_lq", "depth_heading")
    if key in _AUTOPILOT_KEYS:
        return ("depth_heading",)
    if key == "design_vehicle":  # which coefficients it knows: every model-based design's
        return ("lq", "pid", "dp_pid", "fossen_lq")
    return ("lq", "pid") if key in _LQ_AND_PID_KEYS else ("lq",)


def _check_keys(c: ControllerSection, path: Path) -> None:
    given = c.model_fields_set - {"type"}
    if c.type == "python":
        if c.entry is None:
            raise InputError(path, "controller.entry", 'missing: type = "python" needs it')
    for key in sorted(given):
        types = _types_of(key)
        if c.type not in types:
            names = " or ".join(f'"{t}"' for t in types)
            raise InputError(path, f"controller.{key}", f"applies to type = {names} only")


class Reads(Protocol):
    """What `check` reads of the scenario (sim/run/scenario.py::Scenario, which composes the
    sections and so is not imported here)."""

    controller: ControllerSection | None


def check(sc: Reads, path: Path, tank: Tank) -> None:
    """A Python controller's entry given, each key of the controller's type only, and the
    estimator's keys only with an estimator."""
    c = sc.controller
    if c is None:
        return
    _check_keys(c, path)
    if c.estimator == "none":
        for key in ("estimator_grade", "kalman"):
            if getattr(c, key):
                raise InputError(path, f"controller.{key}", 'needs estimator = "kalman"')


def rebase(value: ControllerSection | None, table: dict[str, Any], folder: Path) -> dict[str, Any]:
    """A Python controller's "FILE.py:NAME" with the file made absolute against `folder`
    (the scenario file's): the file part of the entry is a path too."""
    entry = value.entry if value is not None else None
    if entry is None or not entry.is_file or Path(entry.where).is_absolute():
        return table
    # absolute, so that a scenario parsed again (`with_overrides`) does not rebase it twice
    return {**table, "entry": f"{folder.absolute() / entry.where}:{entry.name}"}


SECTION = Section(
    "controller",
    ControllerSection | None,
    None,
    check=check,
    paths=("weights", "gains", "tuning"),
    driver=True,
    rebase=rebase,
)
