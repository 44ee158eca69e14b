"""A user's own controller (controllers/protocol.py, sim/run/user_controller.py): from a
scenario's `[controller] type = "python"` and from Python, in single runs and batches, through
`auvsim run`, `check` and `sweep`; what it sees (the measurement and the command) and what
happens when it fails."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from controllers.protocol import MEASURED, Command, ControllerSpec, Measurement
from sim.api import run_batch, run_scenario, sweep_plan
from sim.cli import main
from sim.errors import InputError
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS

OPEN_LOOP = SCENARIOS / "open_loop_manoeuvre.toml"
TANK = SCENARIOS / "tank_test.toml"

# Replays open_loop_manoeuvre's schedule: the same propeller speeds at the same times.
REPLAY = """
import numpy as np

STEPS = [(0.0, [5.2, 5.2, 5.2, 5.2]), (10.0, [5.2, 3.0, 5.2, 3.0]),
         (20.0, [5.2, 5.2, 2.0, 2.0]), (30.0, [-2.6, 5.2, -2.6, 5.2]),
         (40.0, [4.0, 4.0, 4.0, 4.0])]

def make(spec):
    assert spec.params == {"label": "replay", "gain": 2.0}, spec.params
    def controller(measurement, command):
        t = float(measurement.t[0])
        speeds = [s for t0, s in STEPS if t0 <= t + 1e-9][-1]
        return np.tile(speeds, (spec.n_vehicles, 1))
    return controller
"""


def _replay_scenario(folder: Path, *, body: str = REPLAY, entry: str = "replay.py:make") -> Path:
    """open_loop_manoeuvre.toml with its `[open_loop]` replaced by a Python controller."""
    (folder / "replay.py").write_text(body, encoding="utf-8")
    path = folder / "replay.toml"
    path.write_text(
        textwrap.dedent(
            f"""
            schema = "auvsim.scenario/1"
            name = "replay"

            [tank]
            kind = "open_water"

            [initial]
            preset = "table1"

            [controller]
            type = "python"
            entry = "{entry}"

            [controller.params]
            label = "replay"
            gain = 2.0

            [[commands]]
            t_s = 0.0
            speed_mps = 1.0
            depth_m = 1.0
            heading_deg = 0.0

            [run]
            duration_s = 60.0
            dt_s = 0.01
            """
        ),
        encoding="utf-8",
    )
    return path


def test_a_toml_controller_that_replays_the_open_loop_schedule_gives_its_trajectory(tmp_path):
    """The runner holds a user's commands exactly as the open-loop schedule's: every state
    and propeller column equal, bit for bit."""
    ours = run_scenario(load_scenario(_replay_scenario(tmp_path)))
    reference = run_scenario(load_scenario(OPEN_LOOP))
    assert ours.status == "ok"
    for c in ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"):
        np.testing.assert_array_equal(ours.column(c), reference.column(c), err_msg=c)
    for i in range(1, 5):
        np.testing.assert_array_equal(ours.column(f"n{i}"), reference.column(f"n{i}"))
    # The commands are logged although the controller ignores them.
    assert np.all(ours.column("u_cmd") == 1.0)


class Recorder:
    """A controller object that holds 3 rev/s on every propeller and keeps what it saw."""

    columns = ("seen_depth",)

    def __init__(self, n: int) -> None:
        self.n = n
        self.seen: list[dict[str, np.ndarray]] = []

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray:
        self.seen.append(
            {name: np.copy(getattr(measurement, name)) for name in MEASURED}
            | {"u_cmd": command.u_cmd.copy(), "psi_cmd": command.psi_cmd.copy()}
        )
        return np.full((self.n, 4), 3.0)

    def logged(self) -> np.ndarray:
        return self.seen[-1]["z"][:, None]


def test_a_python_controller_sees_the_instruments_and_the_commands(tmp_path):
    """With ideal instruments the measurement at each sample is the state the trajectory
    logs for it; the command is the scenario's; the controller's own column is logged."""
    rec = Recorder(1)
    result = run_scenario(load_scenario(TANK), controller=rec)
    assert result.status == "ok" and len(rec.seen) == len(result.column("t"))
    for name in ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"):
        seen = np.array([s[name][0] for s in rec.seen])
        np.testing.assert_allclose(seen, result.column(name), rtol=0, atol=1e-9, err_msg=name)
    # Still water: the water-track readings are the bottom-track ones.
    assert all(np.array_equal(s["u_r"], s["u"]) for s in rec.seen)
    np.testing.assert_array_equal([s["u_cmd"][0] for s in rec.seen], result.column("u_cmd"))
    psi_cmd = np.array([s["psi_cmd"][0] for s in rec.seen])
    np.testing.assert_allclose(np.degrees(psi_cmd[result.column("t") >= 20.0]), 80.0)
    np.testing.assert_array_equal(result.column("seen_depth"), result.column("z"))
    assert np.all(result.column("n1") == 3.0)


def test_a_batch_with_a_user_controller_equals_its_single_runs(tmp_path):
    """Three vehicles that differ in start and coefficients, one controller object for all:
    each equals its run alone, bit for bit."""
    base = read_toml(TANK)
    variants = []
    for i, (psi, z_w) in enumerate([(60.0, None), (70.0, -0.08), (50.0, -0.12)]):
        data = json.loads(json.dumps(base))
        data["name"] = f"v{i}"
        data["initial"]["psi_deg"] = psi
        data["run"]["duration_s"] = 10.0
        data["paper_checks"], data["commands"] = [], data["commands"][:1]
        if z_w is not None:
            data.setdefault("vehicle", {})["overrides"] = {"damping": {"Z_w": z_w}}
        variants.append(parse_scenario(data, TANK))

    class Steer:
        def __init__(self) -> None:
            self.n = None

        def __call__(self, m: Measurement, c: Command) -> np.ndarray:
            # A proportional heading autopilot: port faster to turn to starboard.
            e = np.angle(np.exp(1j * (c.psi_cmd - m.psi)))
            d = np.clip(2.0 * e, -1.0, 1.0)
            common = 2.6 * c.u_cmd
            return np.column_stack([common + d, common - d, common + d, common - d])

    batch = run_batch(variants, controller=Steer())
    for sc, r in zip(variants, batch, strict=True):
        alone = run_scenario(sc, controller=Steer())
        np.testing.assert_array_equal(r.table, alone.table)
    # They differ from one another: the controller drove each on its own state.
    assert not np.array_equal(batch[0].column("psi"), batch[1].column("psi"))


def test_the_spec_gives_the_vehicles_their_ranges_seeds_and_params(tmp_path):
    (tmp_path / "spy.py").write_text(
        textwrap.dedent(
            """
            import json, numpy as np
            def make(spec):
                out = {"n": spec.n_vehicles, "dt": spec.control_dt_s,
                       "lo": spec.n_min_rps.tolist(), "hi": spec.n_max_rps.tolist(),
                       "seeds": spec.seeds.tolist(), "params": dict(spec.params)}
                open(spec.params["out"], "w").write(json.dumps(out))
                return lambda m, c: np.zeros((spec.n_vehicles, 4))
            """
        ),
        encoding="utf-8",
    )
    out = tmp_path / "spec.json"
    data = read_toml(TANK)
    data["controller"] = {"type": "python", "entry": "spy.py:make", "params": {"out": str(out)}}
    data["run"]["duration_s"] = 10.0
    data["run"]["seed"] = 7
    data["paper_checks"], data["commands"] = [], data["commands"][:1]
    run_scenario(parse_scenario(data, tmp_path / "s.toml"))
    spec = json.loads(out.read_text())
    assert spec == {
        "n": 1,
        "dt": 0.1,
        "lo": [-2.6],
        "hi": [5.2],
        "seeds": [7],
        "params": {"out": str(out)},
    }
    assert isinstance(ControllerSpec(1, 0.1, np.zeros(1), np.ones(1)).params, dict)


def test_a_module_entry_runs_a_package_controller(tmp_path, monkeypatch):
    package = tmp_path / "mypilots"
    package.mkdir()
    (package / "__init__.py").write_text("", encoding="utf-8")
    (package / "hold.py").write_text(
        "import numpy as np\n"
        "def make(spec):\n"
        "    return lambda m, c: np.full((spec.n_vehicles, 4), spec.params['n'])\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    data = read_toml(TANK)
    data["controller"] = {"type": "python", "entry": "mypilots.hold:make", "params": {"n": 2.0}}
    data["run"]["duration_s"] = 10.0
    data["paper_checks"], data["commands"] = [], data["commands"][:1]
    r = run_scenario(parse_scenario(data, tmp_path / "s.toml"))
    assert np.all(r.column("n3") == 2.0) and r.column("u")[-1] > 0.2


@pytest.mark.parametrize(
    ("body", "entry", "needle"),
    [
        ("import no_such_module_here\n", "replay.py:make", "failed to import: ModuleNotFoundError"),
        ("x = 1\n", "replay.py:make", "has no 'make'"),
        ("make = 3\n", "replay.py:make", "make is not callable"),
        ("def make(spec):\n    raise ValueError('bad gains')\n", "replay.py:make", "bad gains"),
        ("def make(spec):\n    return 42\n", "replay.py:make", "returned int, not a controller"),
        ("", "gone.py:make", "gone.py: no such file"),
        ("", "replay.py", "is not 'FILE.py:NAME'"),
        # Known at the first sample, before any physics: still bad input.
        (
            "import numpy as np\ndef make(spec):\n    return lambda m, c: np.zeros(4)\n",
            "replay.py:make",
            "returned shape (4,), expected (1, 4)",
        ),
        (
            "def make(spec):\n    return lambda m, c: 1 / 0\n",
            "replay.py:make",
            "raised ZeroDivisionError",
        ),
    ],
)
def test_bad_user_code_before_the_run_is_exit_2_naming_the_entry(
    tmp_path, capsys, body, entry, needle
):
    path = _replay_scenario(tmp_path, body=body, entry=entry)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-rrd"]) == 2
    err = capsys.readouterr().err
    assert "controller.entry" in err and needle in err, err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_controller_that_fails_mid_run_stops_it_with_the_partial_log(tmp_path, capsys):
    body = (
        "import numpy as np\n"
        "def make(spec):\n"
        "    def c(m, cmd):\n"
        "        if m.t[0] >= 2.0:\n"
        "            return np.full((1, 4), np.nan)\n"
        "        return np.full((1, 4), 3.0)\n"
        "    return c\n"
    )
    path = _replay_scenario(tmp_path, body=body)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-rrd"]) == 3
    err = capsys.readouterr().err
    assert "t = 2.000 s" in err and "returned nan for vehicle 0 thruster 1" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["partial"] is True
    assert summary["rows"] == 20  # the samples 0 .. 1.9 s, each held
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 21


def test_check_and_sweep_run_a_user_controller(tmp_path, capsys):
    path = _replay_scenario(tmp_path)
    assert main(["check", str(path)]) == 0, capsys.readouterr()
    assert "clearance check (run)" in capsys.readouterr().out
    spec = tmp_path / "sweep.toml"
    spec.write_text(
        textwrap.dedent(
            f"""
            schema = "auvsim.sweep/1"
            name = "replay_sweep"
            base = "{path.name}"

            [sampling]
            method = "grid"

            [initial]
            psi_deg = {{ values = [0.0, 30.0] }}
            """
        ),
        encoding="utf-8",
    )
    out = tmp_path / "sw"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"]["total"] == summary["runs"]["ok"] == 2
    # The controller's code is part of the sweep's identity: change it, and a resume refuses.
    before = sweep_plan(spec).spec_hash()
    (tmp_path / "replay.py").write_text(REPLAY + "\n# changed\n", encoding="utf-8")
    assert sweep_plan(spec).spec_hash() != before


def test_python_keys_and_lq_keys_do_not_mix(tmp_path):
    data = read_toml(TANK)
    data["controller"] = {"type": "python", "entry": "x.py:f", "Q": {"Z": 1.0}}
    with pytest.raises(InputError, match=r"controller\.Q: applies to type = \"lq\" only"):
        parse_scenario(data, tmp_path / "s.toml")
    data["controller"] = {"type": "lq", "entry": "x.py:f"}
    with pytest.raises(InputError, match=r"controller\.entry: applies to type = \"python\""):
        parse_scenario(data, tmp_path / "s.toml")
    data["controller"] = {"type": "python"}
    with pytest.raises(InputError, match=r"controller\.entry: missing"):
        parse_scenario(data, tmp_path / "s.toml")


class Integrating:
    """A stateful controller: the depth error integrated into a common propeller offset, per
    vehicle; `restart(which)` zeroes those vehicles' integrals (RestartingController)."""

    columns = ("int_z",)

    def __init__(self, n: int, *, restartable: bool = True) -> None:
        self.integral = np.zeros(n)
        self.restarted: list[list[int]] = []
        if not restartable:
            self.restart = None  # type: ignore[assignment]

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray:
        self.integral += 0.1 * (command.z_cmd - measurement.z)
        return np.clip(2.6 + 5.0 * self.integral[:, None] * np.ones((1, 4)), -2.6, 5.2)

    def restart(self, which: np.ndarray) -> None:
        self.restarted.append(which.tolist())
        self.integral[which] = 0.0

    def logged(self) -> np.ndarray:
        return self.integral[:, None].copy()


def _drive(loop, samples: int, restart_at: int | None = None) -> np.ndarray:
    rows = []
    for k in range(samples):
        if k == restart_at:
            loop.restart(np.array([0]))
        m, c = loop.observe()
        loop.act(loop.control.controller(m, c))
        rows.append(np.concatenate([loop.state(), loop.last_logged()], axis=1))
    return np.stack(rows, axis=1)


def test_a_restarted_vehicle_restarts_its_user_controller_state():
    """Vehicle 0 of two, started again at sample 12: the loop calls the controller's
    restart([0]), so vehicle 0 runs from there as a fresh run does, state and integral alike,
    and vehicle 1's integral is untouched."""
    from sim.run.loop import Loop
    from tests.conftest import short_tank_test

    sc = short_tank_test(2.0)
    ctrl = Integrating(2)
    rows = _drive(Loop([sc, sc], controller=ctrl, log=False), 12 + 20, restart_at=12)
    assert ctrl.restarted == [[0]]
    fresh = _drive(Loop([sc], controller=Integrating(1), log=False), 20)
    np.testing.assert_array_equal(rows[0, 12:], fresh[0])
    np.testing.assert_array_equal(rows[1, :20], fresh[0])
    assert np.abs(fresh[0, -1, -1]) > 1e-3  # the integral is not trivially zero
    # Without restart, the integral carries over: the restarted vehicle is not a fresh run.
    plain = Integrating(2, restartable=False)
    carried = _drive(Loop([sc, sc], controller=plain, log=False), 12 + 20, restart_at=12)
    assert not np.array_equal(carried[0, 12:], fresh[0])


def test_a_failing_restart_or_log_names_the_controller_and_the_time():
    from sim.run.loop import Loop
    from sim.run.user_controller import ControllerError
    from tests.conftest import short_tank_test

    class Bad(Integrating):
        def restart(self, which):
            raise RuntimeError("no")

        def logged(self):
            return np.zeros((3, 1))

    loop = Loop([short_tank_test(2.0)], controller=Bad(1), log=False)
    m, c = loop.observe()
    with pytest.raises(ControllerError, match=r"t = 0\.000 s: .*logged shape \(3, 1\)"):
        loop.act(loop.control.controller(m, c))
        loop.last_logged()
    with pytest.raises(ControllerError, match="restart raised RuntimeError: no"):
        loop.restart(np.array([0]))
