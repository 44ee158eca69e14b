"""Run directories (sim/outputs/files.py): the target is checked before the run, a run
directory is replaced whole, `--rrd` is part of the same all-or-nothing, names stay inside
out/, the same scenario gives the same bytes of summary.json however its path was typed, and
summary.json carries the contacts, the sensors and a unit for every number."""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import pytest

import sim.cli.run as cli_run
import sim.outputs.files as files
from controllers.servo import HAT_COLUMNS
from sim import api
from sim.cli import main
from sim.errors import shown_path
from sim.run.parts.sensing import MEAS_COLUMNS
from sim.run.runner import run_scenario
from tests.conftest import MODELS, SCENARIOS, TEST_SCENARIOS, scenario_with
from tests.outputs.remus_runs import remus_run

WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


def test_contacts_are_in_summary_json(tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(WALL_STRIKE), "--out", str(out), "--no-rrd"]) in (0,)
    summary = json.loads((out / "summary.json").read_text())
    kinds = [(e["kind"], e["geom"]) for e in summary["events"]]
    assert ("contact", "basin_wall_east") in kinds
    east = {c["geom"]: c for c in summary["clearance"]["clearances"]}["basin_wall_east"]
    assert east["min_m"] < 0.0 and east["ok"] is False


CRUISE = SCENARIOS / "open_loop_cruise.toml"


SHORT = (
    CRUISE.read_text()
    .replace("duration_s = 30.0", "duration_s = 1.0")
    .replace('name = "open_loop_cruise"', 'name = "short"')
)


def _listing(root: Path) -> dict[str, bytes | None]:
    """Every path under `root` (hidden ones too) with its bytes (None for a directory)."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = None if p.is_dir() else p.read_bytes()
    return out


@pytest.fixture
def short(tmp_path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


@pytest.fixture
def no_run(monkeypatch):
    """Fail if the simulation starts: the targets must be refused before it."""

    def refuse(*args, **kwargs):
        raise AssertionError("the run started before the output target was checked")

    monkeypatch.setattr(cli_run, "run_scenario", refuse)


# --- the target is checked first ----------------------------------------------------------
def _in_the_way(tmp_path: Path, case: str) -> tuple[list[str], str]:
    """Set up an output target that must be refused: (extra CLI args, the message part)."""
    if case == "file":
        (tmp_path / "target").write_text("mine")
        return ["--out", str(tmp_path / "target")], "--out: exists and is not a directory"
    if case == "other-files":
        (tmp_path / "target").mkdir()
        (tmp_path / "target" / "notes.txt").write_text("mine")
        (tmp_path / "target" / "summary.json").write_text("{}")
        return ["--out", str(tmp_path / "target")], "--out: exists and is not a previous run"
    if case == "a-subdirectory":
        (tmp_path / "target" / "data").mkdir(parents=True)
        return ["--out", str(tmp_path / "target")], "--out: exists and is not a previous run"
    if case == "inside-a-file":
        (tmp_path / "target").write_text("mine")
        return ["--out", str(tmp_path / "target" / "run")], "is not a directory"
    if case == "read-only-place":
        return ["--out", "/proc/auvsim-test/run"], "--out: cannot be written"
    if case == "symlink":
        (tmp_path / "real").mkdir()
        (tmp_path / "target").symlink_to(tmp_path / "real")
        return ["--out", str(tmp_path / "target")], "--out: is a symbolic link"
    if case == "rrd-not-a-recording":
        (tmp_path / "target.rrd").write_text("mine")
        return [
            "--out",
            str(tmp_path / "run"),
            "--rrd",
            str(tmp_path / "target.rrd"),
        ], "--rrd: exists and is not a previous Rerun recording"
    if case == "rrd-directory":
        (tmp_path / "target.rrd").mkdir()
        return [
            "--out",
            str(tmp_path / "run"),
            "--rrd",
            str(tmp_path / "target.rrd"),
        ], "--rrd: exists and is not a file"
    raise ValueError(case)


CASES = [
    "file",
    "other-files",
    "a-subdirectory",
    "inside-a-file",
    "read-only-place",
    "symlink",
    "rrd-not-a-recording",
    "rrd-directory",
]


@pytest.mark.parametrize("case", CASES)
def test_a_bad_target_is_exit_2_before_the_run(tmp_path, capsys, short, no_run, case):
    work = tmp_path / "work"
    work.mkdir()
    args, needle = _in_the_way(work, case)
    before = _listing(tmp_path)
    assert main(["run", str(short), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert _listing(tmp_path) == before  # nothing written, nothing removed


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through permission bits")
def test_an_unwritable_directory_is_exit_2(tmp_path, capsys, short, no_run):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert main(["run", str(short), "--out", str(locked / "run")]) == 2
        assert "--out: cannot be written" in capsys.readouterr().err
    finally:
        locked.chmod(0o700)


CWD_OR_PARENT = "is the current directory or one of its parents"
HOME_OR_PARENT = "is the home directory or one of its parents"


@pytest.mark.parametrize(
    ("where", "reason"),
    [
        (".", CWD_OR_PARENT),
        ("..", CWD_OR_PARENT),
        ("../..", CWD_OR_PARENT),
        ("~", HOME_OR_PARENT),
        ("~/..", HOME_OR_PARENT),
    ],
)
def test_the_current_directory_and_home_are_never_replaced(
    tmp_path, tmp_path_factory, capsys, monkeypatch, short, no_run, where, reason
):
    """Each refused for its own reason: the home directory lies apart from the current one
    (neither inside the other, nor under a parent of the current directory's that is
    tested), so that neither rule stands in for the other."""
    cwd = tmp_path / "empty" / "cwd"
    cwd.mkdir(parents=True)
    home = tmp_path_factory.mktemp("elsewhere") / "home"
    home.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("HOME", str(home))
    target = os.path.expanduser(where)
    assert main(["run", str(short), "--out", target]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"auvsim: error: {shown_path(target)}: --out: {reason}: it is never replaced"
    assert cwd.is_dir() and list(cwd.iterdir()) == []
    assert home.is_dir() and list(home.iterdir()) == []


# --- a run directory is replaced whole ------------------------------------------------------
def test_a_no_rrd_run_replaces_the_old_run_directory_whole(tmp_path, short):
    out = tmp_path / "run"
    assert main(["run", str(short), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "recording.rrd",
        "summary.json",
        "trajectory.csv",
    ]
    longer = tmp_path / "longer.toml"
    longer.write_text(SHORT.replace("duration_s = 1.0", "duration_s = 2.0"))
    assert main(["run", str(longer), "--out", str(out), "--no-rrd"]) == 0
    # Only the new run's files: the old recording is gone with the old directory.
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]
    assert json.loads((out / "summary.json").read_text())["rows"] == 21
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_an_empty_directory_is_a_target(tmp_path, short):
    out = tmp_path / "run"
    out.mkdir()
    assert main(["run", str(short), "--out", str(out), "--no-rrd"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]


def test_a_failing_write_leaves_the_old_run_and_no_temporary(tmp_path, short, monkeypatch, capsys):
    """A write that fails (a full disk) is exit 2 naming the option, and leaves the previous
    run as it was and no temporary behind."""
    out = tmp_path / "run"
    assert main(["run", str(short), "--out", str(out), "--no-rrd"]) == 0
    before = _listing(tmp_path)

    def broken(result, path):
        Path(path).write_bytes(b"RRF2 half a recording")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files, "write_recording", broken)
    capsys.readouterr()
    assert main(["run", str(short), "--out", str(out)]) == 2
    assert "--out: cannot be written: No space left on device" in capsys.readouterr().err
    assert _listing(tmp_path) == before


@pytest.mark.parametrize("failing", ["recording", "trajectory"])
def test_rrd_elsewhere_is_part_of_the_same_all_or_nothing(
    tmp_path, short, monkeypatch, capsys, failing
):
    out, rrd = tmp_path / "run", tmp_path / "rec" / "short.rrd"

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    if failing == "recording":
        monkeypatch.setattr(files, "write_recording", broken)
    else:
        monkeypatch.setattr(files, "trajectory_csv", broken)
    assert main(["run", str(short), "--out", str(out), "--rrd", str(rrd)]) == 2
    assert "cannot be written: No space left on device" in capsys.readouterr().err
    assert not out.exists() and not rrd.exists()
    # Nothing: not even the folder made for the recording.
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["short.toml"]


def test_rrd_elsewhere_replaces_a_previous_recording(tmp_path, short):
    out, rrd = tmp_path / "run", tmp_path / "short.rrd"
    assert main(["run", str(short), "--out", str(out), "--rrd", str(rrd)]) == 0
    first = rrd.read_bytes()
    assert first[:3] == b"RRF"
    assert main(["run", str(short), "--out", str(out), "--rrd", str(rrd)]) == 0
    assert rrd.read_bytes()[:3] == b"RRF"
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]


# --- names stay inside out/ ----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["..", "."])
def test_a_scenario_name_cannot_leave_out(tmp_path, capsys, monkeypatch, name, no_run):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "escape.toml"
    path.write_text(SHORT.replace('name = "short"', f'name = "{name}"'))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "escape.toml: name: " in err and "outside out/" in err and len(err.splitlines()) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["escape.toml"]


def test_the_default_run_directory_is_out_slash_name(tmp_path, monkeypatch, short):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(short), "--no-rrd"]) == 0
    assert sorted(p.name for p in (tmp_path / "out" / "short").iterdir()) == [
        "summary.json",
        "trajectory.csv",
    ]


def test_default_run_dir_from_the_api():
    from sim import default_run_dir, load_scenario

    assert default_run_dir(load_scenario(CRUISE)) == Path("out") / "open_loop_cruise"


# --- same scenario, same bytes -----------------------------------------------------------------
def test_summary_bytes_do_not_depend_on_how_the_path_was_typed(tmp_path, monkeypatch):
    """A variant (`extends`) with a relative coefficient path and an override, reached by five
    path strings from two working directories: one summary.json."""
    (tmp_path / "models").symlink_to(MODELS)
    scen = tmp_path / "scen"
    scen.mkdir()
    (scen / "base.toml").write_text(
        SHORT.replace(
            "[initial]\n", '[vehicle]\ncoefficients = "../models/dusauv/dusauv.toml"\n\n[initial]\n'
        )
    )
    (scen / "variant.toml").write_text(
        'extends = "base.toml"\nname = "variant"\n\n'
        "[vehicle.overrides.rigid_body]\nB_over_W = 1.0\n"
    )
    (tmp_path / "link").symlink_to(scen)
    runs = [
        (tmp_path, str(scen / "variant.toml")),
        (tmp_path, "scen/variant.toml"),
        (tmp_path, "scen/../scen/./variant.toml"),
        (tmp_path, "link/variant.toml"),
        (scen, "variant.toml"),
    ]
    summaries = []
    for i, (cwd, typed) in enumerate(runs):
        monkeypatch.chdir(cwd)
        out = tmp_path / "outs" / str(i)
        assert main(["run", typed, "--out", str(out), "--no-rrd"]) == 0
        summaries.append((out / "summary.json").read_bytes())
        # The trajectory too.
        assert (out / "trajectory.csv").read_bytes() == (
            tmp_path / "outs" / "0" / "trajectory.csv"
        ).read_bytes()
    assert all(s == summaries[0] for s in summaries)
    content = json.loads(summaries[0])
    assert content["scenario"]["file"] == str((scen / "variant.toml").resolve())
    assert content["parameters"]["provenance"]["rigid_body.B_over_W"].endswith(
        str((scen / "variant.toml").resolve())
    )


def test_errors_still_name_the_path_as_typed(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("bad.toml").write_text(SHORT.replace("[run]\n", "[run]\nspeed = 3\n"))
    assert main(["run", "bad.toml"]) == 2
    assert capsys.readouterr().err.strip() == "auvsim: error: bad.toml: run.speed: unknown key"


def test_summary_and_csv_carry_the_sensors(tmp_path):
    path = tmp_path / "noisy.toml"
    path.write_text(
        f'extends = "{(SCENARIOS / "tank_test_noisy.toml").as_posix()}"\nname = "short"\n'
        "[run]\nduration_s = 2.0\n[checks]\nsurface_from_s = 0.0\n"
        "[[commands]]\nt_s = 0.0\nspeed_mps = 1.0\ndepth_m = 0.5\nheading_deg = 60.0\n"
        "[[paper_checks]]\nid = 'roll'\nstatement = 'x'\nkind = 'mean_in_window'\n"
        "signal = 'roll'\nwindow_s = [0.0, 2.0]\ntarget = 8.4\nlimit = 5.0\n"
    )
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-rrd"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["sensors"]["values"]["dvl"]["rate_hz"] == 5.0
    header = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[-18:] == [*HAT_COLUMNS, *MEAS_COLUMNS]


CORNER = TEST_SCENARIOS / "corner_chatter.toml"


# --- units ------------------------------------------------------------------------------------
_SUFFIX = re.compile(r"_(s|m|rad|deg|mps|radps|rps|frac)$")


# Counts, indices and dimensionless values (README, "Units").
_BARE = {"steps", "rows", "count", "index", "seed", "B_frac"} | {
    f"{p}{i}" for p in ("uT", "kT") for i in range(1, 5)
}


def _unitless(value, path: str, key: str | None, has_unit: bool) -> list[str]:
    """Paths of the numbers in `value` whose unit is neither in their key nor in a `unit`."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, int | float):
        ok = has_unit or (key is not None and (_SUFFIX.search(key) or key in _BARE))
        return [] if ok else [path]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _unitless(v, f"{path}[{i}]", key, has_unit)]
    has_unit = has_unit or isinstance(value.get("unit"), str)
    return [p for k, v in value.items() for p in _unitless(v, f"{path}.{k}", k, has_unit)]


@pytest.mark.parametrize("name", ["tank_test_surface", "tank_waypoints", "corner"])
def test_every_number_in_summary_json_names_its_unit(tmp_path, name):
    path = CORNER if name == "corner" else SCENARIOS / f"{name}.toml"
    out = tmp_path / name
    assert main(["run", str(path), "--out", str(out), "--no-rrd"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    missing = []
    for key, value in summary.items():
        if key == "scenario":  # the scenario file as written (its keys name their units)
            continue
        if key in ("parameters", "surface_effects"):
            # Coefficients keep their files' names; `units` gives each one's unit.
            units = value["units"]

            def leaves(v, where):
                if isinstance(v, dict):
                    return [x for k, s in v.items() for x in leaves(s, f"{where}.{k}".lstrip("."))]
                numeric = isinstance(v, int | float) and not isinstance(v, bool)
                return [where] if numeric or isinstance(v, list) else []

            missing += [f"{key}.values.{d}" for d in leaves(value["values"], "") if d not in units]
            rest = {k: v for k, v in value.items() if k not in ("values", "units")}
            missing += _unitless(rest, key, key, False)
        else:
            missing += _unitless(value, key, key, False)
    assert missing == []
    if "paper_checks" in summary:
        assert {c["unit"] for c in summary["paper_checks"]} <= {"m", "m/s", "deg", "s"}


def test_summary_separates_where_it_thought_it_was_from_where_it_was(tmp_path):
    """With [navigation], trajectory.csv has the estimate and its sigmas beside the truth and
    summary.json the navigation record (the largest error with both positions); the units
    of a navigating run list the navigation's entries of the sensors file, those of a
    paper-grade run do not."""
    from sim.run.runner import run_scenario
    from sim.run.scenario import load_scenario, with_overrides

    sc = with_overrides(load_scenario(SCENARIOS / "tank_nav.toml"), {"run": {"duration_s": 3.0}})
    result = run_scenario(sc)
    out = files.write_outputs(result, tmp_path / "nav", recording=False)
    table = files.read_trajectory(out / files.TRAJECTORY_NAME)
    for c in ("x", "y", "x_hat", "y_hat", "x_hat_sd", "y_hat_sd"):
        assert c in table
    summary = json.loads((out / files.SUMMARY_NAME).read_text())
    err = summary["navigation"]["error"]
    assert err["max_m"] == result.navigation.max_error_m > 0.0
    assert len(err["position_m"]) == len(err["estimate_m"]) == 2
    assert summary["final_state"]["x_hat_sd_m"] > 0.0
    assert "lbl.range_noise_std" in summary["sensors"]["units"]
    assert summary["navigation"]["acoustic"]["values"]["range_noise_std"] == 0.05
    paper = with_overrides(
        load_scenario(SCENARIOS / "tank_test_noisy.toml"), {"run": {"duration_s": 1.0}}
    )
    units = files.summary(run_scenario(paper))["sensors"]["units"]
    assert "lbl.range_noise_std" not in units and "dvl.scale_sigma" not in units
    assert not any(k.startswith("grades.navigation") for k in units)


def test_the_readme_lists_every_column_a_run_can_log():
    """README.md's trajectory.csv paragraph names every column of every feature's table of
    columns (a range `a ... b` for a table's first and last), in the table's order."""
    import re

    from controllers.pid import PID_COLUMNS
    from controllers.protocol import COMMANDED
    from controllers.servo import FAULT_COLUMNS, HAT_COLUMNS, UT_COLUMNS
    from sim.dynamics.vehicle import load_vehicle
    from sim.paths import MODELS_DIR
    from sim.run.parts.navigation import NAV_COLUMNS
    from sim.run.parts.sensing import MEAS_COLUMNS
    from sim.run.result import CURRENT_COLUMNS, base_columns, surface_columns
    from tests.conftest import ROOT

    # The README's list is DUSAUV's: its thrusters, as many as its coefficient file's law has.
    K = load_vehicle(MODELS_DIR / "dusauv" / "dusauv.toml").params.thrust.count
    BASE_COLUMNS = base_columns(K)

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    para = text[text.index("`trajectory.csv` has one row") : text.index("`summary.json` holds")]
    named: list[str] = []
    for span in re.findall(r"`([^`]+)`", para):
        names = [n.strip() for n in span.split(",")]
        if all(
            re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*( \.\.\. [A-Za-z_][A-Za-z0-9_]*)?", n)
            for n in names
        ):
            named.extend(names)
    tables = {
        "base": BASE_COLUMNS,
        "commands": COMMANDED,
        "LQ": UT_COLUMNS,
        "PID": PID_COLUMNS,
        "instruments": MEAS_COLUMNS,
        "filter": HAT_COLUMNS,
        "navigation": NAV_COLUMNS,
        "faults": FAULT_COLUMNS,
        "surface": surface_columns(K),
        "current": CURRENT_COLUMNS,
    }
    for what, columns in tables.items():
        listed = []
        for n in named:
            if " ... " in n:
                first, last = n.split(" ... ")
                if first in columns and last in columns:
                    listed.extend(columns[columns.index(first) : columns.index(last) + 1])
            elif n in columns:
                listed.append(n)
        missing = [c for c in columns if c not in listed]
        assert not missing, f"README.md's column list lacks the {what} columns {missing}"
    assert named[: len(BASE_COLUMNS)] == list(BASE_COLUMNS)


def test_summary_json_of_a_run_of_fins_names_each_actuator_with_its_unit(tmp_path):
    """The REMUS 100 (tests/outputs/remus_runs.py): final_state's actuator keys carry the
    vehicle's units (delta_rudder_rad, n_propeller_rps), and `actuators` lists each one's
    kind, column, site, place, axis and limits in its unit, from vehicle.toml."""
    result = remus_run(tmp_path)
    out = files.write_outputs(result, tmp_path / "run", recording=False)
    text = (out / files.SUMMARY_NAME).read_text(encoding="utf-8")
    summary = json.loads(text)
    final = summary["final_state"]
    assert list(final)[-3:] == ["delta_rudder_rad", "delta_stern_planes_rad", "n_propeller_rps"]
    last = result.table[-1]
    assert final["delta_rudder_rad"] == last[result.columns.index("delta_rudder")]
    assert final["delta_rudder_rad"] == pytest.approx(math.radians(15.0), abs=1e-15)
    assert final["n_propeller_rps"] == 20.0
    # Every other key of final_state as before: a unit suffix of the state's.
    assert final["u_mps"] == last[result.columns.index("u")] and "t_s" in final
    rudder, stern, propeller = summary["actuators"]
    assert rudder == {
        "name": "rudder",
        "kind": "fin",
        "column": "delta_rudder",
        "site": "rudder",
        "position_m": [-0.8, 0.0, 0.0],
        "axis": [0.0, 0.0, -1.0],
        "unit": "rad",
        "min": -0.2617993877991494,
        "max": 0.2617993877991494,
    }
    assert stern["axis"] == [0.0, 1.0, 0.0] and stern["unit"] == "rad"
    assert (propeller["kind"], propeller["unit"]) == ("propeller", "rev/s")
    assert propeller["max"] == 1525.0 / 60.0 and propeller["min"] == -1525.0 / 60.0
    assert list(summary).index("actuators") == list(summary).index("parameters") + 1
    [w] = summary["warnings"]
    assert "delta_rudder at ±15 deg (±0.2618 rad)" in w["message"]


def test_a_vehicle_of_numbered_thrusters_lists_no_named_actuators(tmp_path):
    short = scenario_with(SCENARIOS / "open_loop_cruise.toml", run={"duration_s": 1.0})
    summary = files.summary(run_scenario(short))
    assert "actuators" not in summary
    assert [k for k in summary["final_state"] if k.startswith("n")] == [
        "n1_rps",
        "n2_rps",
        "n3_rps",
        "n4_rps",
    ]


def test_the_summary_records_the_overrides_a_run_was_given_and_only_then(tmp_path):
    """`overrides=` (the API's, and `auvsim run --set`'s) are in summary.json's `overrides`:
    the table as given; a run without has no such key, so its bytes are as they were."""
    sc = api.load_scenario(SCENARIOS / "open_loop_cruise.toml")
    over = {"run": {"duration_s": 2.0}, "initial": {"u_mps": 0.5}}
    varied = api.run_scenario(sc, overrides=over)
    plain = api.run_scenario(api.with_overrides(sc, over))
    assert files.summary(varied)["overrides"] == over
    assert "overrides" not in files.summary(plain)
    # The record is the only difference: the same run otherwise, to the last number.
    assert {k: v for k, v in files.summary(varied).items() if k != "overrides"} == files.summary(
        plain
    )
    assert varied.table[-1, 0] == 2.0
    assert varied.table[0, varied.columns.index("u")] == pytest.approx(0.5, abs=1e-12)
    files.write_outputs(varied, tmp_path / "run", recording=False)
    written = json.loads((tmp_path / "run" / files.SUMMARY_NAME).read_text(encoding="utf-8"))
    assert written["overrides"] == over
