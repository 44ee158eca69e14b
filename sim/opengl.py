"""MuJoCo's OpenGL backend, which the environment variable MUJOCO_GL chooses.

MuJoCo reads MUJOCO_GL when it is first imported and, given a value it does not know, does
not import at all (`RuntimeError: invalid value for environment variable MUJOCO_GL`). A run,
a check, a sweep or an environment that draws nothing needs no OpenGL, so the package
`sim` sets such a value aside before MuJoCo's first import (`set_aside_invalid`, called by
sim/__init__.py): MuJoCo is imported with rendering off (MUJOCO_GL = "disable" in this
process and the processes it starts), and only what draws refuses, naming MUJOCO_GL
(`problem()`: an `rgb_array` environment, `auvsim mjview`).

Drawing fails in a second way: where a backend is known but no context can be made (glfw
without a display), MuJoCo fails the first time and aborts the interpreter the second
(`__cxa_guard_acquire detected recursive initialization`). `remember_failure` keeps the
first failure's message for the process, so that each later attempt is refused at once.
"""

from __future__ import annotations

import os
import platform
import sys

ENV = "MUJOCO_GL"
# The values MuJoCo accepts (mujoco/rendering/classic/gl_context.py of mujoco 4.0.1), after
# it lower-cases and strips them: these turn rendering off ...
OFF = ("disable", "disabled", "off", "false", "0")
# ... these pick its default (glfw, or cgl on macOS) ...
DEFAULT = ("enable", "enabled", "on", "true", "1", "glfw", "")
# ... and these are a platform's own.
PLATFORM = {"Linux": ("glx", "egl", "osmesa"), "Windows": ("wgl",), "Darwin": ("cgl",)}
# What rendering off is set to when a value is set aside.
DISABLED = "disable"

_set_aside: str | None = None
_failure: str | None = None


def backends(system: str | None = None) -> tuple[str, ...]:
    """The backends MuJoCo knows on `system` (default: this one), besides turning it off."""
    return ("glfw", *PLATFORM.get(system or platform.system(), ()))


def is_valid(value: str, system: str | None = None) -> bool:
    """Whether MuJoCo imports with MUJOCO_GL = `value` on `system`."""
    normal = value.lower().strip()
    own = PLATFORM.get(system or platform.system(), ())
    return normal in OFF or normal in DEFAULT or normal in own


def set_aside_invalid() -> None:
    """Before MuJoCo's first import: a MUJOCO_GL it would refuse to import with is kept for
    `problem()` and replaced by rendering off. Once MuJoCo is imported it is too late, and
    nothing is done (its import succeeded, so the value was valid)."""
    global _set_aside
    value = os.environ.get(ENV)
    if value is None or "mujoco" in sys.modules or is_valid(value):
        return
    _set_aside = value
    os.environ[ENV] = DISABLED


def problem() -> str | None:
    """Why this process cannot draw, in words naming MUJOCO_GL, or None where it may try:
    an invalid MUJOCO_GL was set aside."""
    if _set_aside is None:
        return None
    return (
        f"MUJOCO_GL = {_set_aside!r} is not an OpenGL backend MuJoCo knows "
        f"({', '.join(backends())}, or disable): set MUJOCO_GL=egl or MUJOCO_GL=osmesa "
        "before Python starts"
    )


def failure() -> str | None:
    """The message of this process's failed attempt to draw (`remember_failure`), if any."""
    return _failure


def remember_failure(message: str) -> None:
    """Drawing failed with `message` (naming MUJOCO_GL): every later attempt in this process
    is refused with it, before MuJoCo is asked again."""
    global _failure
    _failure = message
