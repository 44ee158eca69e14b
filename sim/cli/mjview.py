"""`auvsim mjview SCENARIO.toml`: the scenario in MuJoCo's interactive viewer, with the native
force law loaded: drag the hull with the mouse (Ctrl + right button) and the water pushes back.
Needs a display; nothing is written."""

from __future__ import annotations

import argparse
from pathlib import Path

from sim.api import load_scenario
from sim.cli.base import EXIT_OK, Command
from sim.run.setup import scene_for_export


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")


def _mjview(args: argparse.Namespace) -> int:
    # The interactive viewer needs GLFW and a display; only this command imports it.
    import mujoco
    import mujoco.viewer

    model = scene_for_export(load_scenario(args.scenario)).compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    mujoco.viewer.launch(model, data)
    return EXIT_OK


COMMAND = Command(
    "mjview",
    "open the scenario in MuJoCo's interactive viewer with the native force law (needs a "
    "display); drag the hull and watch the water push back",
    _args,
    _mjview,
)
